"""The command line of the core pipeline: render, info, --version; errors and atomic output."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
import trimesh

from lineart.cli import main
from lineart.output.svg import read_metadata

DATA = Path(__file__).parent / "data"
INK = "{http://www.inkscape.org/namespaces/inkscape}"


def run(*args: str) -> tuple[int, str, str]:
    """Run the installed CLI in a subprocess (exactly as a user would)."""
    p = subprocess.run([sys.executable, "-m", "lineart.cli", *args], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def layers_of(svg_text: str) -> list[str]:
    root = ET.fromstring(svg_text)
    return [
        g.get(f"{INK}label") for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get(f"{INK}groupmode") == "layer"
    ]


def test_render_writes_layered_svg_with_metadata(tmp_path):
    out = tmp_path / "nut.svg"
    cam = tmp_path / "cam.json"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--save-camera", str(cam), "-q"]) == 0
    text = out.read_text()
    root = ET.fromstring(text)
    assert root.get("width") == "1024" and root.get("viewBox") == "0 0 1024 1024"
    names = layers_of(text)
    assert names[0] == "silhouette" and "crease" in names
    for g in root.iter("{http://www.w3.org/2000/svg}g"):
        if g.get(f"{INK}groupmode") == "layer":
            assert g.get("id") == f"layer-{g.get(f'{INK}label')}"
            assert g.get("fill") == "none"
    meta = read_metadata(text)
    saved = json.loads(cam.read_text())
    assert meta["camera"] == saved
    assert meta["settings"]["crease_deg"] == 60.0
    # the saved camera reproduces the drawing byte for byte (the metadata records how the
    # camera was asked for, so it differs)
    out2 = tmp_path / "again.svg"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out2), "--camera", str(cam), "-q"]) == 0
    body = lambda t: t.split("</metadata>", 1)[1]  # noqa: E731
    assert body(out2.read_text()) == body(text)
    assert read_metadata(out2.read_text())["camera"] == meta["camera"]


def test_render_is_deterministic_across_processes(tmp_path):
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    for p in (a, b):
        code, _, err = run("render", str(DATA / "regr01" / "regr01.obj"), "-o", str(p), "-q")
        assert code == 0, err
    assert a.read_bytes() == b.read_bytes()


def test_page_mode_in_millimetres(tmp_path):
    out = tmp_path / "p.svg"
    assert (
        main(
            [
                "render",
                str(DATA / "pinion.off"),
                "-o",
                str(out),
                "--page",
                "A4",
                "--landscape",
                "--margin",
                "15",
                "--stroke-width",
                "silhouette=0.5,crease=0.2",
                "-q",
            ]
        )
        == 0
    )
    text = out.read_text()
    root = ET.fromstring(text)
    assert root.get("width") == "297mm" and root.get("height") == "210mm"
    assert root.get("viewBox") == "0 0 297 210"
    widths = {
        g.get(f"{INK}label"): g.get("stroke-width")
        for g in root.iter("{http://www.w3.org/2000/svg}g")
        if g.get(f"{INK}groupmode") == "layer"
    }
    assert widths["silhouette"] == "0.5"
    # every coordinate lies in the printable area (page minus margins)
    nums = []
    for p in root.iter("{http://www.w3.org/2000/svg}path"):
        for pair in p.get("d").replace("M", " ").replace("Z", " ").split():
            x, y = map(float, pair.split(","))
            nums.append((x, y))
    xy = np.array(nums)
    assert xy[:, 0].min() >= 15 - 1e-3 and xy[:, 0].max() <= 297 - 15 + 1e-3
    assert xy[:, 1].min() >= 15 - 1e-3 and xy[:, 1].max() <= 210 - 15 + 1e-3
    # the square image is fitted to the printable height, centred
    meta = read_metadata(text)
    s, tx, _ = meta["page"]["transform"]
    assert s == pytest.approx((210 - 30) / 1024)
    assert tx == pytest.approx((297 - 180) / 2)


def test_fit_content_uses_the_drawing_bounds(tmp_path):
    out = tmp_path / "p.svg"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--page", "A5", "--fit", "content", "-q"]) == 0
    root = ET.fromstring(out.read_text())
    xy = []
    for p in root.iter("{http://www.w3.org/2000/svg}path"):
        pairs = p.get("d").replace("M", " ").replace("Z", " ").split()
        xy.extend(tuple(map(float, pair.split(","))) for pair in pairs)
    xy = np.array(xy)
    w = xy[:, 0].max() - xy[:, 0].min()
    h = xy[:, 1].max() - xy[:, 1].min()
    # the content fills the printable area in one direction
    assert max(w / (148 - 20), h / (210 - 20)) == pytest.approx(1.0, abs=1e-3)


def test_hidden_and_view_flags(tmp_path):
    p = tmp_path / "cube.stl"
    trimesh.creation.box().export(p)
    out = tmp_path / "c.svg"
    assert main(["render", str(p), "-o", str(out), "--hidden", "--view", "iso", "-q"]) == 0
    assert "hidden" in layers_of(out.read_text())
    assert main(["render", str(p), "-o", str(out), "--view", "front", "--ortho", "--size", "300x200", "-q"]) == 0
    root = ET.fromstring(out.read_text())
    assert root.get("width") == "300" and root.get("height") == "200"
    assert layers_of(out.read_text()) == ["silhouette"]


def test_camera_flags(tmp_path):
    out, cam = tmp_path / "c.svg", tmp_path / "c.json"
    assert (
        main(
            [
                "render",
                str(DATA / "nut.ply"),
                "-o",
                str(out),
                "--eye",
                "30,-40,20",
                "--fov",
                "25",
                "--size",
                "640x480",
                "--save-camera",
                str(cam),
                "-q",
            ]
        )
        == 0
    )
    c = json.loads(cam.read_text())
    assert c["eye"] == [30.0, -40.0, 20.0] and c["fov_deg"] == 25.0 and c["width"] == 640
    assert c["up"] == [0.0, 0.0, 1.0]


def test_info_json():
    code, out, err = run("info", str(DATA / "regr01" / "regr01.obj"), "--json")
    assert code == 0, err
    info = json.loads(out)
    assert info["faces"] > 2000 and len(info["materials"]) == 12
    assert info["non_manifold_edges"] > 0
    assert set(info["edge_counts"]) >= {"silhouette", "border", "crease", "material"}
    code, out, _ = run("info", str(DATA / "nut.ply"))
    assert code == 0 and "watertight: yes" in out


def test_version():
    code, out, _ = run("--version")
    assert code == 0 and out.startswith("lineart ")


@pytest.mark.parametrize(
    "make, args, message",
    [
        (None, ["render", "{d}/missing.stl", "-o", "{d}/o.svg"], "no such file"),
        ("empty", ["render", "{d}/empty.stl", "-o", "{d}/o.svg"], "file is empty"),
        ("garbage", ["render", "{d}/garbage.obj", "-o", "{d}/o.svg"], "garbage.obj"),
        ("nan", ["render", "{d}/nan.ply", "-o", "{d}/o.svg"], "NaN"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/nodir/o.svg"], "does not exist"),
        (
            "cube",
            ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--eye", "0,0,0", "--target", "0,0,0"],
            "eye equals its target",
        ),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--eye", "0,0,5", "--up", "0,0,1"], "parallel"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--size", "0x10"], "size"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--fov", "190"], "fov"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--camera", "{d}/nocam.json"], "cannot read camera"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--page", "B99"], "unknown page"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--view", "sideways"], "unknown view"),
        ("cube", ["render", "{d}/cube.stl", "-o", "{d}/o.svg", "--crease", "200"], "crease"),
        (None, ["render", "{d}", "-o", "{d}/o.svg"], "directory"),
    ],
)
def test_bad_input_gives_one_line_and_status_2(tmp_path, make, args, message):
    d = tmp_path
    if make == "empty":
        (d / "empty.stl").write_bytes(b"")
    elif make == "garbage":
        (d / "garbage.obj").write_bytes(os.urandom(3000).replace(b"\n", b" "))
    elif make == "nan":
        box = trimesh.creation.box()
        v = box.vertices.copy()
        v[0, 0] = np.nan
        trimesh.Trimesh(v, box.faces, process=False).export(d / "nan.ply")
    elif make == "cube":
        trimesh.creation.box().export(d / "cube.stl")
    code, _, err = run(*[a.format(d=d) for a in args])
    assert code == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("lineart: error:"), err
    assert message.lower() in lines[0].lower()
    assert "Traceback" not in err
    assert not (d / "o.svg").exists()
    assert not any(p.name.endswith(".tmp") for p in d.iterdir())


def test_failed_write_keeps_the_existing_file(tmp_path):
    out = tmp_path / "o.svg"
    out.write_text("old")
    code, _, _ = run("render", str(tmp_path / "missing.ply"), "-o", str(out))
    assert code == 2
    assert out.read_text() == "old"


def test_plot_mode_uses_the_plotter_style(tmp_path):
    out = tmp_path / "p.svg"
    code, stdout, err = run("render", str(DATA / "pinion.off"), "-o", str(out), "--plot", "--stats", "-q")
    assert code == 0, err
    stats = json.loads(stdout)
    assert stats["style"]["name"] == "plotter"
    text = out.read_text()
    assert "stroke-dasharray" not in text and "<path" in text
    code, stdout, err = run(
        "render", str(DATA / "pinion.off"), "-o", str(out), "--plot", "--style", "technical", "--stats", "-q"
    )
    assert code == 0, err
    assert json.loads(stdout)["style"]["name"] == "technical"
