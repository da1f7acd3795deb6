"""Write a :class:`~lineart.drawing.Drawing` as a layered vector PDF (pikepdf).

Optional extra: ``pip install 'lineart[pdf]'`` (pikepdf, the qpdf library's Python binding).

* One page, sized like the SVG: the ``page`` (``--page``) in millimetres, or the image at
  96 pixels per inch (CSS pixels, 0.75 pt each). The content stream maps the SVG's document
  coordinates (y down) with one ``cm``, so coordinates, widths and dashes are the SVG's own
  numbers (:mod:`lineart.output.resolved`), rounded to ``precision`` decimals.
* Vector only: paths stroked with the layer's width, cap, join, miter limit, dashes, colour and
  opacity (``ExtGState``); the outlines of varying-width strokes filled (non-zero: their union,
  like the SVG's group opacity); tone regions filled even-odd per region. No images, no fonts.
* One optional content group (PDF layer) per drawing layer, in drawing order, all on:
  ``/OCProperties`` in the catalog, each layer's content in ``/OC /Ln BDC ... EMC``; Acrobat,
  Illustrator and Inkscape list and toggle them.
* Deterministic bytes: no dates, the file ID derived from the content; the lineart metadata
  (camera, settings, units, page transform; as in the SVG) in the document information
  dictionary under ``/LineartRender`` (JSON).

Why pikepdf: PDF layers need optional content groups, which neither reportlab nor pycairo can
write (reportlab has no OCG API, cairo none at all); pikepdf builds the PDF's object graph
(catalog, OCGs, resources) directly, writes it compressed and reproducibly (qpdf), and the path
operators themselves are a few lines (``m l h S f f*``).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.atomic import atomic_write_bytes
from lineart.core.errors import OptionError
from lineart.output.resolved import Resolved, ResolvedLayer, Shapes, Strokes, resolve, rgb
from lineart.output.svg import _fmt

if TYPE_CHECKING:  # pragma: no cover
    from lineart.drawing import Drawing

#: PDF points per document unit: per millimetre, per CSS pixel (96 per inch).
PT_PER_MM = 72.0 / 25.4
PT_PER_PX = 72.0 / 96.0
_CAPS = {"butt": 0, "round": 1, "square": 2}
_JOINS = {"miter": 0, "round": 1, "bevel": 2}


def _pikepdf() -> Any:
    try:
        import pikepdf
    except ImportError:
        raise OptionError("writing PDF needs pikepdf: pip install 'lineart[pdf]'") from None
    return pikepdf


def _color_op(color: str, op: str) -> str:
    r, g, b = rgb(color)
    return f"{r / 255:.4g} {g / 255:.4g} {b / 255:.4g} {op}\n"


def _path_ops(xy: np.ndarray, offsets: np.ndarray, closed: np.ndarray, precision: int, end: str) -> str:
    """Path construction operators for ragged polylines: ``x y m``, ``x y l``..., ``h`` when
    closed, then ``end`` after each path (``S``: stroke each on its own; ``""``: one path)."""
    if len(xy) == 0:
        return ""
    xs = _fmt(xy[:, 0], precision)
    ys = _fmt(xy[:, 1], precision)
    n = len(xy)
    op = np.full(n, " l\n", dtype=object)
    op[offsets[:-1][np.diff(offsets) > 0]] = " m\n"
    tok = np.char.add(np.char.add(xs, " "), ys).astype(object) + op
    last = offsets[1:][np.diff(offsets) > 0] - 1
    tail = np.where(np.asarray(closed)[np.diff(offsets) > 0], "h\n", "").astype(object)
    if end:
        tail = tail + f"{end}\n"
    tok[last] = tok[last] + tail
    return "".join(tok.tolist())


def _strokes_ops(st: Strokes, precision: int, gstate: str | None) -> str:
    out = [_color_op(st.color, "RG"), f"{_CAPS[st.cap]} J {_JOINS[st.join]} j {st.miter_limit:g} M\n"]
    if gstate:
        out.append(f"/{gstate} gs\n")
    if st.dash:
        dash = st.dash if len(st.dash) % 2 == 0 else st.dash * 2  # SVG repeats an odd list
        out.append(
            "["
            + " ".join(_fmt(np.array(dash), precision).tolist())
            + "] "
            + str(_fmt(np.array([st.dash_offset]), precision)[0])
            + " d\n"
        )
    else:
        out.append("[] 0 d\n")
    widths = _fmt(st.widths, max(precision, 3))
    p = st.paths
    for w in dict.fromkeys(widths.tolist()):  # constant per Strokes group (SVG order)
        sel = np.flatnonzero(widths == w)
        out.append(f"{w} w\n")
        if len(sel) == len(p):
            out.append(_path_ops(p.vertices, p.offsets, p.closed, precision, "S"))
        else:
            from lineart.output.resolved import _take

            q = _take(p.vertices, p.offsets, p.closed, sel)
            out.append(_path_ops(q.vertices, q.offsets, q.closed, precision, "S"))
    return "".join(out)


def _shapes_ops(sh: Shapes, precision: int, gstate: str | None, union: bool) -> str:
    """Fill ``sh``: ``union`` all shapes as one non-zero path in the first fill colour (the
    varying-width outlines of one layer), else each shape even-odd in its own colour."""
    out = [f"/{gstate} gs\n"] if gstate else []
    closed = np.ones(sh.n_rings, dtype=bool)
    if union:
        out.append(_color_op(sh.fills[0], "rg"))
        out.append(_path_ops(sh.xy, sh.ring_offsets, closed, precision, "") + "f\n")
        return "".join(out)
    ring_ops = _path_ops(sh.xy, sh.ring_offsets, closed, precision, "\x00").split("\x00\n")
    for i in range(len(sh)):
        a, b = int(sh.shape_offsets[i]), int(sh.shape_offsets[i + 1])
        out.append(_color_op(sh.fills[i], "rg"))
        out.append("".join(ring_ops[a:b]) + "f*\n")
    return "".join(out)


def _layer_ops(layer: ResolvedLayer, precision: int, gstates: dict[float, str]) -> str:
    out = []
    for _, sh in layer.tones:
        out.append(_shapes_ops(sh, precision, None, union=False))
    if layer.outlines is not None and len(layer.outlines):
        out.append(_shapes_ops(layer.outlines, precision, _gstate(gstates, layer.outlines.opacity, "ca"), union=True))
    out.extend(_strokes_ops(st, precision, _gstate(gstates, st.opacity, "CA")) for st in layer.strokes)
    return "".join(out)


def _gstate(gstates: dict[Any, str], opacity: float, key: str) -> str | None:
    """The name of an ``ExtGState`` setting stroke (``CA``) or fill (``ca``) opacity, or
    None for opaque (the default state; every layer resets it, see :func:`to_pdf_bytes`)."""
    if opacity >= 1.0:
        return None
    return gstates.setdefault((key, round(float(opacity), 6)), f"G{len(gstates)}")


def to_pdf_bytes(drawing: Drawing, *, layers: list[str] | None = None, **options: Any) -> bytes:
    """The drawing as PDF bytes (see the module docstring). ``options`` as for
    :func:`lineart.output.svg.to_svg` (``page``, ``landscape``, ``margin_mm``, ``fit``,
    ``precision``, ``stroke_widths``, ``style``); ``layers``: only these (default all)."""
    pikepdf = _pikepdf()
    from pikepdf import Array, Dictionary, Name, String

    res: Resolved = resolve(drawing, layers=layers, **options)
    fr = res.frame
    k = PT_PER_MM if fr.mm else PT_PER_PX
    w_pt, h_pt = round(fr.doc_w * k, 4), round(fr.doc_h * k, 4)
    gstates: dict[Any, str] = {}
    body = [f"q {k:.9g} 0 0 {-k:.9g} 0 {h_pt:.9g} cm\n"]
    for i, layer in enumerate(res.layers):
        # each layer starts from the default graphics state (q ... Q): a layer hidden in the
        # viewer cannot leave its colour or dashes to the next
        body.append(f"/OC /L{i} BDC q\n{_layer_ops(layer, fr.precision, gstates)}Q EMC\n")
    body.append("Q\n")
    content = "".join(body).encode("ascii")

    pdf = pikepdf.new()
    ocgs = [
        pdf.make_indirect(Dictionary(Type=Name.OCG, Name=String(layer.name), Intent=Array([Name.View, Name.Design])))
        for layer in res.layers
    ]
    pdf.Root.OCProperties = Dictionary(
        OCGs=Array(ocgs),
        D=Dictionary(
            Name=String("lineart layers"), BaseState=Name.ON, ON=Array(ocgs), Order=Array(ocgs), ListMode=Name.AllPages
        ),
    )
    ext = Dictionary()
    for (key, op), name in gstates.items():
        gs = Dictionary(Type=Name.ExtGState)
        gs[Name("/" + key)] = float(op)
        ext[Name("/" + name)] = gs
    resources = Dictionary(Properties=Dictionary({f"/L{i}": o for i, o in enumerate(ocgs)}))
    if gstates:
        resources.ExtGState = ext
    page = pikepdf.Page(
        Dictionary(
            Type=Name.Page, MediaBox=Array([0, 0, w_pt, h_pt]), Resources=resources, Contents=pdf.make_stream(content)
        )
    )
    pdf.pages.append(page)
    from lineart.core.version import __version__

    pdf.trailer.Info = pdf.make_indirect(
        Dictionary(
            Creator=String(f"lineart {__version__}"),
            Producer=String(f"lineart {__version__} (pikepdf)"),
            LineartRender=String(json.dumps(fr.metadata(drawing), sort_keys=True)),
        )
    )
    buf = io.BytesIO()
    pdf.save(buf, deterministic_id=True, compress_streams=True, object_stream_mode=pikepdf.ObjectStreamMode.generate)
    return buf.getvalue()


def write_pdf(drawing: Drawing, path: str | Path, **options: Any) -> None:
    """Write ``drawing`` as a layered PDF file, atomically; ``options`` as for :func:`to_pdf_bytes`."""
    atomic_write_bytes(Path(path), to_pdf_bytes(drawing, **options))


def read_metadata(pdf: str | Path | bytes) -> dict[str, Any] | None:
    """The lineart metadata embedded by :func:`to_pdf_bytes`, or None."""
    pikepdf = _pikepdf()
    src = io.BytesIO(pdf) if isinstance(pdf, bytes) else pdf
    with pikepdf.open(src) as doc:
        info = doc.trailer.get("/Info")
        if info is None or "/LineartRender" not in info:
            return None
        try:
            return json.loads(str(info.LineartRender))
        except json.JSONDecodeError:
            return None


__all__ = ["to_pdf_bytes", "write_pdf", "read_metadata", "PT_PER_MM", "PT_PER_PX"]
