"""G-code through the ecosystem: ``vpype lineart ... gwrite --profile grbl_pen`` (the
vpype-gcode plugin, the lineart[gcode] extra) with the example profile
``examples/grbl-pen-plotter.toml``: the moves are the drawing's polylines on the page, in mm
with y up, each drawn between a pen-down and a pen-up.

vpype and vpype-gcode are needed: the tests skip, with the reason, without them, and fail when
CI=true."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parent.parent
DATA = Path(__file__).parent / "data"
PROFILE = ROOT / "examples" / "grbl-pen-plotter.toml"
PX_PER_MM = 96 / 25.4


def need_gcode():
    try:
        import vpype
        import vpype_cli
        import vpype_gcode  # noqa: F401
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("vpype / vpype-gcode are not installed (CI installs the lineart[gcode] extra)")
        pytest.skip("vpype / vpype-gcode are not installed (pip install 'lineart[gcode]')")
    exe = shutil.which("vpype", path=str(Path(sys.executable).parent)) or shutil.which("vpype")
    if exe is None:
        pytest.fail("the vpype command is not on the PATH although vpype is installed")
    return vpype, vpype_cli, exe


PIPELINE = ["lineart", str(DATA / "nut.ply"), "--page", "A4", "--hidden", "--crease", "30"]


def parse(text: str) -> tuple[list[np.ndarray], int, int]:
    """The drawn polylines (mm) of G-code: from each pen-down (M3) to the next pen-up (M5),
    starting at the G0 before it; and the numbers of pen-downs and pen-ups."""
    lines, cur, pos, down = [], None, None, False
    n_down = n_up = 0
    for raw in text.splitlines():
        code = raw.split(";", 1)[0].strip()
        if not code:
            continue
        m = re.fullmatch(r"G([01]) X(-?[0-9.]+) Y(-?[0-9.]+)", code)
        if m:
            xy = (float(m.group(2)), float(m.group(3)))
            if m.group(1) == "0":
                assert not down, "a travel move with the pen down"
            else:
                assert down, "a drawing move with the pen up"
                cur.append(xy)
            pos = xy
        elif code.startswith("M3"):
            assert not down and pos is not None
            down, cur = True, [pos]
            n_down += 1
        elif code == "M5":
            if down:
                lines.append(np.array(cur))
            down = False
            n_up += 1
    assert not down, "the file ends with the pen down"
    return lines, n_down, n_up


def test_vpype_gcode_writes_the_drawing_with_the_example_profile(tmp_path):
    _vp, vpype_cli, exe = need_gcode()
    out = tmp_path / "nut.gcode"
    run = subprocess.run(
        [exe, "--config", str(PROFILE), *PIPELINE, "gwrite", "--profile", "grbl_pen", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    text = out.read_text()
    head = [ln.split(";")[0].strip() for ln in text.splitlines()[:8]]
    assert "G21" in head and "G90" in head  # millimetres, absolute
    assert text.rstrip().endswith("M2")
    drawn, n_down, n_up = parse(text)
    # the same document vpype itself holds after `lineart`: every polyline, in order
    doc = vpype_cli.execute(" ".join(PIPELINE))
    want = [line for lid in sorted(doc.layers) for line in doc.layers[lid]]
    assert n_down == len(drawn) == len(want) > 50
    assert n_up >= n_down
    page_w, page_h = 210.0, 297.0
    allxy = np.concatenate(drawn)
    assert allxy[:, 0].min() >= 0 and allxy[:, 0].max() <= page_w
    assert allxy[:, 1].min() >= 0 and allxy[:, 1].max() <= page_h
    for g, w in zip(drawn, want):
        mm = np.column_stack([w.real / PX_PER_MM, page_h - w.imag / PX_PER_MM])  # vpype px, y down -> mm, y up
        assert g.shape == mm.shape
        assert np.abs(g - mm).max() <= 6e-4  # written with 3 decimals
    # one "; layer N" comment per vpype layer (silhouette, crease, hidden)
    assert len(re.findall(r"^; layer \d+$", text, re.M)) == len(doc.layers) == 3


def test_example_profile_is_a_gwrite_profile():
    import tomllib

    prof = tomllib.loads(PROFILE.read_text())["gwrite"]["grbl_pen"]
    assert prof["unit"] == "mm" and prof["vertical_flip"] is True
    assert "M3" in prof["segment_first"] and "M5" in prof["line_end"]
