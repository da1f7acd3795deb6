"""Plot output of the shared meshes (iso view, A4, the ``plotter`` style): few fragments, about one
path per chain, each stroke's passes one pen-down path, no ink drawn twice (tests/plotcheck.py),
and the visible lines kept: joining and dropping fragments changes the visible-line precision and
recall against the per-pixel reference by at most 0.002 (issue 15, item 3), and cutting
near-coincident ink (item 4) takes away no line the drawing shows (recall within 0.002).

The cut only removes ink, so it can lower precision only by shrinking its denominator: on regr01
it takes 1,122 px of lines drawn twice 0.02-0.12 mm apart (a thin wall's two faces) off the
raster, 97% of them on a reference line against the plot's 95.3%, so precision goes 0.9531 ->
0.9510 while recall stays 0.9990. That is the no-double-ink target at work, and it is not held
to the fragment bound.

Targets not met yet on some meshes are marked xfail (strict: they fail once they pass) with the
measured figure, so the gap stays visible."""

from __future__ import annotations

import os
import sys
from functools import cache
from typing import Any

import numpy as np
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
        assert v["paths"] == len(d.paths(name))  # a chain's outline and inner parts: one stroke


@cache
def _visible(name: str) -> dict[str, dict[str, float]]:
    """Visible-line precision/recall of three plots of one mesh: no cut and no fragment handling,
    the near-coincident cut only, and the default preparation (cut, then fragments)."""
    d, p = drawings(name)
    ref = oracle.reference_lines(oracle.load_mesh(DATA / name), d.camera.to_dict(), crease_deg=60.0)
    plain = prepare(d, "A4", style="plotter", coincide_mm=0.0, min_stroke_mm=0.0)
    cut = prepare(d, "A4", style="plotter", min_stroke_mm=0.0)
    assert cut.stats["plot"]["coincident_mm_removed"] >= 0.0
    return {
        "plain": plotcheck.plot_precision_recall(plain, d, ref),
        "cut": plotcheck.plot_precision_recall(cut, d, ref),
        "full": plotcheck.plot_precision_recall(p, d, ref),
    }


@pytest.mark.parametrize("name", MESHES)
def test_fragment_handling_keeps_the_visible_lines(name: str) -> None:
    r = _visible(name)
    before, after = r["cut"], r["full"]
    assert after["recall"] >= before["recall"] - 0.002 and after["precision"] >= before["precision"] - 0.002, r


@pytest.mark.parametrize("name", MESHES)
def test_coincident_cut_takes_away_no_line_the_drawing_shows(name: str) -> None:
    r = _visible(name)
    assert r["cut"]["recall"] >= r["plain"]["recall"] - 0.002, r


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


def _two_layers(a: np.ndarray, b: np.ndarray, style_a: dict | None = None) -> Any:
    from lineart.core.paths import Paths
    from lineart.core.units import Page
    from lineart.drawing import Drawing, Layer

    d, _ = drawings("nut.ply")

    def one(v: np.ndarray) -> Paths:
        return Paths(np.asarray(v, dtype=float), np.array([0, len(v)]), np.zeros(1, dtype=bool))

    return Drawing(
        camera=d.camera,
        layers=[
            Layer("crease", one(a), style=style_a or {"width_mm": 0.3}),
            Layer("border", one(b), style={"width_mm": 0.3}),
        ],
        page=Page.parse("A4"),
    )


def test_a_stub_at_a_t_junction_goes_and_an_isolated_short_stroke_stays() -> None:
    """A 0.4 mm stroke ending on the middle of another line cannot join it without drawing
    part of it twice: it is dropped; the same stroke on its own (longer than the pen) stays."""
    line = np.array([[10.0, 10.0], [30.0, 10.0]])
    stub = np.array([[20.0, 10.05], [20.0, 10.45]])
    p = prepare(_two_layers(line, stub), "A4", simplify_mm=0.0, optimize=False)
    assert [len(layer.paths) for layer in p.layers] == [1] and p.stats["plot"]["fragments_dropped"] == 1
    alone = prepare(_two_layers(line, stub + [0.0, 5.0]), "A4", simplify_mm=0.0, optimize=False)
    assert [len(layer.paths) for layer in alone.layers] == [1, 1] and alone.stats["plot"]["fragments_dropped"] == 0


def test_a_wide_stroke_keeps_its_passes_in_one_path_and_cuts_a_line_within_their_reach() -> None:
    """A 0.6 mm stroke of a 0.3 mm pen (its centre line with the width per vertex) and a thin
    line 0.25 mm from its centre: within the reach of its side pass plus half a pen, so the thin
    line's overlapping part is cut; the wide stroke stays one path with its passes, which stop
    0.6 pen widths short of its ends."""
    from lineart.core.paths import Paths
    from lineart.style.apply import WIDTH_ATTR

    wide = Paths(np.array([[10.0, 10.0], [30.0, 10.0]]), np.array([0, 2]), np.zeros(1, dtype=bool))
    wide = wide.with_attrs(**{WIDTH_ATTR: np.array([0.6, 0.6])})
    d = _two_layers(wide.vertices, np.array([[15.0, 10.25], [25.0, 10.25]]))
    d.layers[0] = type(d.layers[0])("crease", wide, style={"width_mm": 0.3, "passes": 3, "pass_spacing_mm": 0.3})
    p = prepare(d, "A4", simplify_mm=0.0, optimize=False, merge=False)
    (a,), b = p.layers[0].paths.as_list(), p.layers[1:]
    assert not b  # the thin line lies within the wide stroke's ink all along: cut whole
    assert p.stats["plot"]["coincident_mm_removed"] == pytest.approx(10.0, abs=1e-6)
    ys = np.unique(np.round(a[:, 1], 6))
    assert ys.tolist() == [9.85, 10.0, 10.15]  # centre and two side passes, one path
    side = a[np.abs(a[:, 1] - 10.0) > 0.1]
    assert side[:, 0].min() == pytest.approx(10.18) and side[:, 0].max() == pytest.approx(29.82)
    assert plotcheck.double_ink(p)["length_mm"] == 0.0


def test_path_operations_keep_a_stroke_width_and_simplify_keeps_where_it_steps() -> None:
    """Dedupe, simplification and the coincident cut carry per-vertex attributes with their
    vertices (the plot keeps a wide stroke's width through them); simplification keeps a
    vertex where the width changes although the line is straight there."""
    from lineart.core.overlap import cut_coincident
    from lineart.core.pathops import dedupe, simplify
    from lineart.core.paths import Paths

    v = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    w = np.array([0.6, 0.6, 0.6, 0.3, 0.3])
    p = Paths(v, np.array([0, 5]), np.zeros(1, dtype=bool), {"w": w})
    s = simplify(p, 0.05, attr_tolerance={"w": 0.03})
    assert s.vertices[:, 0].tolist() == [0.0, 2.0, 3.0, 4.0] and s.attrs["w"].tolist() == [0.6, 0.6, 0.3, 0.3]
    assert simplify(p, 0.05).vertices[:, 0].tolist() == [0.0, 4.0]
    earlier = Paths(np.array([[1.0, 0.0], [2.0, 0.0]]), np.array([0, 2]), np.zeros(1, dtype=bool), {"w": np.ones(2)})
    (_, d), n = dedupe([earlier, p])
    assert n == 1 and d.attrs["w"].tolist() == [0.6, 0.6, 0.6, 0.3, 0.3] and len(d) == 2
    (_, c), removed, _ = cut_coincident([earlier, p], 0.1)
    assert removed == pytest.approx(1.0) and c.attrs["w"].tolist() == [0.6, 0.6, 0.6, 0.3, 0.3]
