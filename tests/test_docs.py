"""The documentation's generated parts: the CLI reference, the gallery table, the README's
examples and the links between pages (``mkdocs build --strict`` in CI checks the site itself)."""

from __future__ import annotations

import argparse
import importlib.util
import re
import shlex
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from lineart.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def _docs_module(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"lineart_docs_test_{name}", DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


gen_cli = _docs_module("gen_cli")
make_gallery = _docs_module("make_gallery")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _section(page: str, command: str) -> str:
    """The part of the CLI page about one subcommand."""
    start = page.index(f"## `lineart {command}`")
    nxt = page.find("\n## `lineart ", start + 1)
    return page[start:] if nxt < 0 else page[start:nxt]


def test_cli_reference_lists_every_option_of_every_command():
    page = gen_cli.cli_markdown()
    subs = _subparsers(build_parser())
    assert set(subs) == {"render", "preview", "compare", "batch", "info", "studio"}
    for name, sub in subs.items():
        section = _section(page, name)
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for flag in action.option_strings or [action.dest]:
                assert f"`{flag}`" in section, f"lineart {name}: {flag} missing from the CLI reference"


def test_cli_reference_rows_show_metavar_default_and_escaped_help():
    section = _section(gen_cli.cli_markdown(), "render")
    rows = {line.split(" | ")[0].lstrip("| "): line for line in section.splitlines() if line.startswith("| `")}
    assert rows["`--crease`"] == (
        "| `--crease` | `CREASE` | `60` | crease angle between face normals "
        "(Blender's Line Art 120 is 60 here) (degrees, default 60) |"
    )
    assert rows["`--hatch`"].startswith("| `--hatch` | `[SPEC]` |  | hatch-&lt;tone&gt; layers")
    assert rows["`--no-intersections`"].startswith("| `--no-intersections` |  |  | leave out the lines where")
    assert "`--fit` | `{image,content}` | `image` |" in rows["`--fit`"]
    assert "hatch-\\*=3" in rows["`--pens`"]  # Markdown emphasis escaped


def test_cli_reference_follows_the_parser():
    """A parser built elsewhere (as the options model will build it) is documented as it is."""
    p = argparse.ArgumentParser(prog="tool")
    sub = p.add_subparsers()
    r = sub.add_parser("go", help="do it")
    g = r.add_argument_group("look")
    g.add_argument("--width", type=float, default=1.5, metavar="PX", help="line width, px (default %(default)s)")
    g.add_argument("--mode", choices=("a", "b"), default="a", help="a mode | the other")
    page = gen_cli.cli_markdown(p)
    assert "## `tool go` { #go }" in page
    assert "### look" in page
    assert "| `--width` | `PX` | `1.5` | line width, px (default 1.5) |" in page
    assert "| `--mode` | `{a,b}` | `a` | a mode \\| the other |" in page
    assert "| [`tool go`](#go) | do it |" in page


def test_gallery_commands_parse_and_pictures_exist():
    parser = build_parser()
    names = [pic.name for pic in make_gallery.GALLERY]
    assert len(names) == len(set(names))
    total = 0
    from PIL import Image

    for pic in make_gallery.GALLERY:
        args = parser.parse_args(shlex.split(pic.command)[1:])  # exits (SystemExit) on a renamed option
        assert args.command == "render" and Path(args.mesh).suffix and (ROOT / args.mesh).is_file()
        assert shlex.split(pic.shell_lines().replace("\\\n", " ")) == shlex.split(pic.command)
        path = DOCS / "gallery" / f"{pic.name}.png"
        total += path.stat().st_size
        with Image.open(path) as img:
            assert 500 <= max(img.size) <= 900, (pic.name, img.size)
            grey = np.asarray(img.convert("L"))
        ink = (grey < 200).mean()
        assert 0.002 < ink < 0.5, f"{pic.name}: {ink:.4f} of the picture is drawn"
    assert total < 3 * 1024 * 1024
    stray = {p.stem for p in (DOCS / "gallery").glob("*.png")} - set(names)
    assert not stray, f"pictures no gallery entry makes: {sorted(stray)}"


def test_gallery_page_shows_every_picture_with_its_command():
    page = make_gallery.gallery_markdown()
    for pic in make_gallery.GALLERY:
        assert f"![{pic.title}](gallery/{pic.name}.png)" in page
        assert pic.shell_lines() in page


def test_readme_examples_are_gallery_commands():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    examples = readme[readme.index("## Three examples") : readme.index("## Documentation")]
    commands = [line for line in examples.splitlines() if line.startswith("lineart ")]
    pictures = re.findall(r'src="docs/gallery/([\w-]+)\.png"', examples)
    gallery = {pic.name: pic.command for pic in make_gallery.GALLERY}
    assert len(commands) == len(pictures) == 3
    for command, name in zip(commands, pictures):
        assert gallery[name] == command


@pytest.mark.parametrize("page", ["README.md", *sorted(p.relative_to(ROOT).as_posix() for p in DOCS.glob("*.md"))])
def test_relative_links_point_to_files(page):
    path = ROOT / page
    text = path.read_text(encoding="utf-8")
    generated = {"cli.md", "gallery.md"}  # made at build time by docs/hooks.py
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text) + re.findall(r'src="([^"]+)"', text)
    for target in targets:
        if "://" in target:
            continue
        if path.parent == DOCS and target in generated:
            continue
        assert (path.parent / target).exists(), f"{page}: link to missing {target}"


def test_nav_names_every_page():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8").split("\nnav:", 1)[1]
    in_nav = set(re.findall(r":\s*([\w-]+\.md)\s*$", nav, flags=re.M))
    pages = {p.name for p in DOCS.glob("*.md")} | {"cli.md", "gallery.md"}
    assert in_nav == pages
