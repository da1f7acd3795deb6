"""Plot output of the shared meshes (iso view, A4, the ``plotter`` style): few fragments, about one
path per chain, each stroke's passes one pen-down path, no ink drawn twice (tests/plotcheck.py),
and the visible lines as before preparation cut and joined anything.

Targets not met yet on some meshes are marked xfail (strict: they fail once they pass) with the
measured figure, so the gap stays visible."""

from __future__ import annotations

import os
import sys
from functools import cache

import pytest

import lineart
from lineart.plot.prepare import prepare

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oracle
import plotcheck
from common import DATA, shared_meshes

MESHES = shared_meshes()

#: Measured on this branch (fragments < 0.5 mm / paths, paths / chains, double-inked mm).
OPEN: dict[str, dict[str, str]] = {
    "fragments": {},
    "paths": {},
    "double": {},
    # near-coincident lines 0.15 mm (0.8 px) apart, cut: 1,130 px of the raster, nearly all on a
    # reference line, so the share of wrong ones rises
    "visible": {"regr01/regr01.obj": "precision -0.0021"},
}


def cases(kind: str) -> list:
    return [
        pytest.param(m, marks=pytest.mark.xfail(strict=True, reason=f"measured {OPEN[kind][m]}"))
        if m in OPEN[kind]
        else m
        for m in MESHES
    ]


@cache
def drawings(name: str) -> tuple:
    d = lineart.render(DATA / name, view="iso")
    return d, lineart.render(DATA / name, view="iso", plot=True, page="A4")


@pytest.mark.parametrize("name", cases("fragments"))
def test_few_fragments(name: str) -> None:
    f = plotcheck.fragments(drawings(name)[1], 0.5)
    assert f["fragments"] <= 0.05 * f["paths"], f


@pytest.mark.parametrize("name", cases("paths"))
def test_about_one_path_per_chain(name: str) -> None:
    d, p = drawings(name)
    chains = sum(len(layer.paths) for layer in d.layers if layer.kind == "lines")
    assert plotcheck.pen_downs(p) <= 1.15 * chains


@pytest.mark.parametrize("name", cases("double"))
def test_no_double_ink(name: str) -> None:
    res = plotcheck.double_ink(drawings(name)[1], step=0.05)
    assert res["length_mm"] == 0.0, res


@pytest.mark.parametrize("name", MESHES)
def test_passes_are_one_pen_down_per_stroke(name: str) -> None:
    from lineart.style.apply import for_plot

    d, _ = drawings(name)
    styled = for_plot(d, "plotter", mm_per_px=0.2)
    info = styled.stats["style"]["layers"]
    assert sum(v["extra_passes"] for v in info.values()) > 0  # outlines drawn with passes
    for name, v in info.items():
        assert len(styled.paths(name)) == v["paths"]  # one path a stroke, its passes included


@pytest.mark.parametrize("name", cases("visible"))
def test_cutting_and_joining_keep_the_visible_lines(name: str) -> None:
    d, p = drawings(name)
    ref = oracle.reference_lines(oracle.load_mesh(DATA / name), d.camera.to_dict(), crease_deg=60.0)
    plain = prepare(d, "A4", style="plotter", coincide_mm=0.0, min_stroke_mm=0.0)
    before = plotcheck.plot_precision_recall(plain, d, ref)
    after = plotcheck.plot_precision_recall(p, d, ref)
    assert after["recall"] >= before["recall"] - 0.002 and after["precision"] >= before["precision"] - 0.002, (
        before,
        after,
    )
    assert p.stats["plot"]["coincident_mm_removed"] >= 0.0


def test_double_ink_check_sees_a_near_duplicate() -> None:
    """The checker itself: two 10 mm lines 0.1 mm apart in two layers overlap over 10 mm; the
    preparation keeps the first layer's whole and cuts the other."""
    import numpy as np

    from lineart.core.paths import Paths
    from lineart.drawing import Drawing, Layer

    d, _ = drawings("nut.ply")
    a = Paths(np.array([[10.0, 10.0], [20.0, 10.0]]), np.array([0, 2]), np.zeros(1, dtype=bool))
    b = Paths(np.array([[12.0, 10.1], [25.0, 10.1]]), np.array([0, 2]), np.zeros(1, dtype=bool))
    from lineart.core.units import Page

    page = Page.parse("A4")
    two = Drawing(
        camera=d.camera,
        layers=[Layer("crease", a, style={"width_mm": 0.3}), Layer("border", b, style={"width_mm": 0.3})],
        page=page,
    )
    res = plotcheck.double_ink(two)
    assert res["length_mm"] == pytest.approx(2 * 8.0, abs=0.1)  # 8 mm each way
    from lineart.core.overlap import cut_coincident

    (ka, kb), removed, _ = cut_coincident([a, b], 0.15)
    assert ka.vertices.tolist() == a.vertices.tolist() and removed == pytest.approx(8.0, abs=1e-6)
    assert kb.vertices.min(axis=0)[0] == pytest.approx(20.0, abs=1e-6)
