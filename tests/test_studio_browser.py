"""lineart studio end to end in a real headless browser (Debian's chromium through Playwright).

Skips with the reason when chromium or the playwright package is missing; fails instead when
CI=true. Set LINEART_STUDIO_SCREENSHOT=PATH to also save a screenshot of the page there.
"""

from __future__ import annotations

import io
import json
import os
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest
from common import DATA

from lineart import cli
from lineart.options import Options
from lineart.studio.server import make_server

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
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
W, H = 480, 360


def _unavailable(reason: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(reason)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def page():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("the playwright python package is not installed (pip install playwright)")
    if not Path(CHROMIUM).exists():
        _unavailable("chromium is not installed (apt-get install chromium)")
    srv = make_server([str(DATA / "nut.ply")], Options(view="iso", size=(W, H)))
    srv.start_background()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        # bypass_csp: Playwright's own waiting functions are evaluated strings
        ctx = browser.new_context(viewport={"width": 1200, "height": 800}, bypass_csp=True, accept_downloads=True)
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(srv.url)
        pg.wait_for_function("Number(document.body.dataset.renders) >= 1", timeout=30000)
        pg.errors = errors
        yield pg
        browser.close()
    srv.stop()


def renders(pg) -> int:
    return int(pg.evaluate("document.body.dataset.renders"))


def wait_render(pg, before: int) -> None:
    pg.wait_for_function(
        f"Number(document.body.dataset.renders) > {before} && document.body.dataset.state === 'idle'", timeout=30000
    )


def wait_settled(pg, before: int) -> None:
    """Wait for the drawing of the camera as it is now (under load, the camera may rest, and be
    drawn, in the middle of a drag)."""
    pg.wait_for_function(
        f"Number(document.body.dataset.renders) > {before} && document.body.dataset.state === 'idle'"
        " && studio.state.last && JSON.stringify(studio.state.last.sentCamera) === "
        "JSON.stringify(studio.state.camera)",
        timeout=30000,
    )


def stage_image(pg, mode: str) -> np.ndarray:
    """Screenshot of the stage with only the WebGL view (mesh-only) or only the SVG (lines-only)."""
    from PIL import Image

    pg.evaluate(f"document.getElementById('stage').classList.add('{mode}')")
    box = pg.locator("#stage").bounding_box()
    png = pg.screenshot(clip={"x": round(box["x"]), "y": round(box["y"]), "width": W, "height": H})
    pg.evaluate(f"document.getElementById('stage').classList.remove('{mode}')")
    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=np.float64)


def test_page_orbits_and_the_drawing_matches_the_webgl_silhouette(page):
    from scipy import ndimage

    assert page.evaluate("location.search") == ""  # the token left the address bar
    box = page.locator("#stage").bounding_box()
    assert (round(box["width"]), round(box["height"])) == (W, H)
    eye0 = page.evaluate("studio.state.camera.eye")
    before = renders(page)
    x, y = box["x"] + W / 2, box["y"] + H / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(x + 6 * k, y + 2 * k)
    page.mouse.up()
    wait_settled(page, before)
    cam = page.evaluate("studio.state.camera")
    assert cam["eye"] != eye0 and (cam["width"], cam["height"]) == (W, H)
    assert page.evaluate("studio.state.last.sentCamera.eye") == cam["eye"]
    # silhouette layer only, against the WebGL outline
    layers = [layer["name"] for layer in page.evaluate("studio.state.last.layers")]
    for name in layers:
        page.evaluate(f"studio.setLayer({json.dumps(name)}, {json.dumps(name == 'silhouette')})")
    mesh = stage_image(page, "mesh-only") < 250  # the shaded mesh on white
    lines = stage_image(page, "lines-only") < 160  # dark line pixels
    for name in layers:
        page.evaluate(f"studio.setLayer({json.dumps(name)}, true)")
    assert mesh.shape == (H, W) and 0.05 < mesh.mean() < 0.9
    outline = mesh & ~ndimage.binary_erosion(mesh)
    assert outline.sum() > 200 and lines.sum() > 200
    dist = ndimage.distance_transform_edt(~lines)
    share = float((dist[outline] <= 2.0).mean())
    assert share >= 0.95, f"only {share:.3f} of the WebGL outline is within 2 px of the drawn silhouette"
    # (silhouettes inside the outline, e.g. the nut's bore against its wall, have no outline edge)
    if os.environ.get("LINEART_STUDIO_SCREENSHOT"):
        page.screenshot(path=os.environ["LINEART_STUDIO_SCREENSHOT"])
    assert not page.errors


def test_option_change_redraws(page):
    before = renders(page)
    page.locator('.field[data-name="hidden"] input').check()
    wait_render(page, before)
    names = [layer["name"] for layer in page.evaluate("studio.state.last.layers")]
    assert "hidden" in names
    assert page.locator("#overlay svg #layer-hidden").count() == 1
    assert "--hidden" in page.locator("#command").input_value()
    before = renders(page)
    page.fill('.field[data-name="tones"] input', "12")
    page.locator('.field[data-name="tones"] input').dispatch_event("change")
    page.wait_for_function("document.body.dataset.state === 'error'", timeout=30000)
    err = page.locator('.field[data-name="tones"] .err').inner_text()
    assert err == "--tones must be between 2 and 8, got 12"
    page.fill('.field[data-name="tones"] input', "")
    page.locator('.field[data-name="tones"] input').dispatch_event("change")
    wait_render(page, before)
    assert page.locator(".field.invalid").count() == 0


def test_panel_fields_follow_the_options_model(page):
    # a bool that is on by default is labelled by what it turns on; unchecked, its flag is used
    row = page.locator('.field[data-name="intersections"]')
    assert row.locator(".name").inner_text() == "intersections" and row.locator("input.value").is_checked()
    assert row.locator(".help").inner_text().startswith("unchecked (--no-intersections): ")
    assert page.locator('.field[data-name="crease_deg"] .unit').inner_text() == "°"
    # --hatch alone (the field's const): the checkbox turns it on with the default spec
    page.locator('details[data-group="hatch"] summary').click()  # a closed group, opened as a person would
    before = renders(page)
    page.locator('.field[data-name="hatch"] input.on').check()
    wait_render(page, before)
    names = [layer["name"] for layer in page.evaluate("studio.state.last.layers")]
    assert any(n.startswith("hatch-") for n in names), names
    assert "--hatch default" in page.locator("#command").input_value()
    before = renders(page)
    page.locator('.field[data-name="intersections"] input.value').uncheck()
    wait_render(page, before)
    assert "--no-intersections" in page.locator("#command").input_value()
    for name, sel in (("hatch", "input.on"), ("intersections", "input.value")):
        before = renders(page)
        locator = page.locator(f'.field[data-name="{name}"] {sel}')
        locator.uncheck() if name == "hatch" else locator.check()
        wait_render(page, before)
    assert "--hatch" not in page.locator("#command").input_value()


def test_exported_camera_renders_to_the_shown_svg(page, tmp_path):
    with page.expect_download() as dl:
        page.click("#export-camera")
    cam_file = tmp_path / "camera.json"
    dl.value.save_as(cam_file)
    with page.expect_download() as dl:
        page.click("#export-svg")
    shown_file = tmp_path / "shown.svg"
    dl.value.save_as(shown_file)
    shown = page.evaluate("studio.state.last.svg")
    assert shown_file.read_text() == shown
    assert json.loads(cam_file.read_text()) == page.evaluate("studio.state.last.camera")
    argv = shlex.split(page.locator("#command").input_value())
    assert argv[:2] == ["lineart", "render"]
    argv = argv[1:]
    argv[argv.index("drawing.svg")] = str(tmp_path / "cli.svg")
    argv[argv.index("camera.json")] = str(cam_file)
    assert cli.main(argv + ["-q"]) == 0
    assert (tmp_path / "cli.svg").read_bytes() == shown.encode("utf-8")
