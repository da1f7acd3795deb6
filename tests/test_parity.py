"""One recipe under every front end: the same job through ``lineart render``, ``lineart batch``,
the Python API and the vpype plugin gives the same drawing.

Render, batch and API outputs are compared byte for byte; the vpype plugin (always plot-ready)
is compared with ``lineart render --plot`` by layers, path counts and pen-down lengths.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lineart
from lineart.cli import main

DATA = Path(__file__).parent / "data"
MESH = DATA / "nut.ply"
SIZE = ["--size", "320x240"]

#: (id, command-line flags, the same options as API keywords)
CASES = [
    ("plain", [], {}),
    ("crease-hidden", ["--crease", "40", "--hidden"], {"crease_deg": 40, "hidden": True}),
    ("plot", ["--plot"], {"plot": True}),
    (
        "plot-hatch-hidden",
        ["--plot", "--hatch", "--tones", "3", "--hidden"],
        {"plot": True, "hatch": "default", "tones": 3, "hidden": True},
    ),
    (
        "tones-hatch",
        ["--tones", "3", "--hatch", "shadow=4@45x,mid=6@30"],
        {"tones": 3, "hatch": "shadow=4@45x,mid=6@30"},
    ),
    (
        "smooth",
        ["--contours", "smooth", "--suggestive", "--terminator"],
        {"contours": "smooth", "suggestive": True, "terminator": True},
    ),
    ("style", ["--style", "sketch", "--seed", "7"], {"style": "sketch", "seed": 7}),
    ("sheet", ["--sheet", "front,top,iso", "--hidden"], {"sheet": "front,top,iso", "hidden": True}),
    (
        "page",
        ["--page", "A5", "--landscape", "--margin", "5", "--stroke-width", "silhouette=0.5"],
        {"page": "A5", "landscape": True, "margin_mm": 5, "stroke_widths": {"silhouette": 0.5}},
    ),
]


@pytest.mark.parametrize(("flags", "kwargs"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_render_batch_and_api_write_the_same_bytes(tmp_path, flags, kwargs):
    single = tmp_path / "single.svg"
    assert main(["render", str(MESH), "-o", str(single), "-q", *SIZE, *flags]) == 0
    out = tmp_path / "batch"
    assert (
        main(
            ["batch", "--glob", str(MESH), "-o", str(out / "{stem}-{view}.svg"), "--workers", "1", "-q", *SIZE, *flags]
        )
        == 0
    )
    api = tmp_path / "api.svg"
    lineart.render(MESH, size=(320, 240), **kwargs).to_svg(api)
    reference = single.read_bytes()
    assert b"<path" in reference
    assert (out / "nut-iso.svg").read_bytes() == reference
    assert api.read_bytes() == reference


def _document_summary(doc) -> dict[str, tuple[int, float]]:
    import vpype as vp

    out = {}
    for _lid, layer in sorted(doc.layers.items()):
        name = layer.property(vp.METADATA_FIELD_NAME)
        out[name] = (len(layer), round(float(layer.length()), 6))
    return out


@pytest.mark.parametrize(
    ("flags", "kwargs"), [c[1:] for c in CASES if c[0] != "page"], ids=[c[0] for c in CASES if c[0] != "page"]
)
def test_vpype_plugin_draws_what_render_plot_draws(flags, kwargs):
    vpype_cli = pytest.importorskip("vpype_cli")
    from lineart.output.vpype import to_document

    doc = vpype_cli.execute(" ".join(["lineart", str(MESH), *SIZE, *flags]))
    drawing = lineart.render(MESH, size=(320, 240), **dict(kwargs, plot=True))
    expected = _document_summary(to_document(drawing))
    got = _document_summary(doc)
    assert got == expected
    assert sum(n for n, _ in got.values()) > 0
    assert np.isclose(
        sum(length for _, length in got.values()), sum(layer.paths.length() for layer in drawing.layers) * 96 / 25.4
    )


def test_plugin_plots_with_the_plotter_style_like_render():
    """The copies of the recipe used to disagree: ``vpype lineart`` plotted without the
    ``plotter`` style that ``lineart render --plot`` applies."""
    vpype_cli = pytest.importorskip("vpype_cli")
    from lineart.output.vpype import to_document

    doc = vpype_cli.execute(f"lineart {MESH} --size 320x240 --hidden")
    plotted = lineart.render(MESH, size=(320, 240), hidden=True, plot=True)
    assert plotted.settings["style"] == "plotter"
    assert _document_summary(doc) == _document_summary(to_document(plotted))


def test_options_are_declared_once_for_every_front_end():
    """Every flag of ``lineart render`` and ``lineart batch`` that draws comes from the options
    model, with one help text and one default."""
    from lineart.cli import build_parser
    from lineart.options import FIELDS

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for command in ("render", "batch"):
        flags = {s for a in sub.choices[command]._actions for s in a.option_strings}
        declared = {f.flag for f in FIELDS if command in f.commands}
        assert declared <= flags, declared - flags
    assert len({f.flag for f in FIELDS}) == len(FIELDS)
    assert len({f.name for f in FIELDS}) == len(FIELDS)
