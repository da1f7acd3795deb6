"""Screenshot of lineart studio into docs/studio.png (headless chromium through Playwright).

    python docs/make_studio_screenshot.py [MESH] [-o docs/studio.png]

Starts a studio server in this process on the mesh (default tests/data/pinion.off) with
3 tones, orbits a little with the mouse, waits for the drawing and saves the page.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-gl=angle",
    "--use-angle=swiftshader",
]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mesh", nargs="?", default=str(ROOT / "tests" / "data" / "pinion.off"))
    p.add_argument("-o", "--output", default=str(ROOT / "docs" / "studio.png"))
    args = p.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from lineart.options import Options
    from lineart.studio.server import make_server

    srv = make_server([args.mesh], Options(view="iso", size=(860, 640), tones=3))
    srv.start_background()
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=shutil.which("chromium") or "/usr/bin/chromium", args=ARGS)
            page = browser.new_context(viewport={"width": 1240, "height": 720}, bypass_csp=True).new_page()
            page.goto(srv.url)
            page.wait_for_function("Number(document.body.dataset.renders) >= 1", timeout=60000)
            box = page.locator("#stage").bounding_box()
            x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            n = int(page.evaluate("document.body.dataset.renders"))
            page.mouse.move(x, y)
            page.mouse.down()
            for k in range(1, 9):
                page.mouse.move(x - 5 * k, y + 2 * k)
            page.mouse.up()
            page.wait_for_function(
                f"Number(document.body.dataset.renders) > {n} && document.body.dataset.state === 'idle'", timeout=60000
            )
            page.wait_for_timeout(500)  # the overlay fades in
            page.screenshot(path=args.output)
            browser.close()
    finally:
        srv.stop()
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
