"""One version, written in lineart/core/version.py: the package metadata, ``lineart --version``,
``lineart.__version__``, the SVG metadata and the changelog all agree with it."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import lineart
from lineart.core import version
from lineart.output.svg import read_metadata

ROOT = Path(__file__).parent.parent
DATA = Path(__file__).parent / "data"


def test_version_is_written_once():
    assert re.fullmatch(r"\d+\.\d+\.\d+", version.__version__)
    assert lineart.__version__ == version.__version__
    project = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))
    assert "version" not in project["project"] and project["project"]["dynamic"] == ["version"]
    dynamic = project["tool"]["setuptools"]["dynamic"]["version"]
    assert dynamic == {"attr": "lineart.core.version.__version__"}


def test_installed_metadata_has_the_version():
    """The installed distribution's version is the one in lineart/core/version.py (reinstall
    the package, e.g. ``pip install -e .``, if this fails after a version change)."""
    assert metadata.version("lineart") == lineart.__version__


def test_command_line_version():
    out = subprocess.run([sys.executable, "-m", "lineart", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout == f"lineart {lineart.__version__}\n"


def test_svg_metadata_version():
    svg = lineart.render(DATA / "nut.ply", size=(64, 48)).svg_string()
    assert read_metadata(svg)["version"] == lineart.__version__


def test_changelog_has_the_version():
    changelog = (ROOT / "CHANGELOG.md").read_text("utf-8")
    headings = re.findall(r"^## \[([^\]]+)\]", changelog, re.M)
    assert headings[0] == lineart.__version__  # the newest entry is this version
    assert headings == sorted(headings, key=lambda v: tuple(int(x) for x in v.split(".")), reverse=True)
