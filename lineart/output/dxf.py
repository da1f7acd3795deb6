"""Write a :class:`~lineart.drawing.Drawing` as DXF for CAD (ezdxf).

Optional extra: ``pip install 'lineart[dxf]'`` (ezdxf).

* DXF R2010, model space, drawn from the same resolved geometry as the SVG
  (:mod:`lineart.output.resolved`): coordinates are the SVG's document coordinates with the y
  axis turned up for CAD, ``(x, H - y)`` with ``H`` the page (or image) height, so the
  drawing's bottom-left page corner is the origin.
* Units: millimetres in page and sheet mode (``$INSUNITS`` 4, ``$MEASUREMENT`` 1); image
  pixels otherwise (``$INSUNITS`` 0, unitless), stated in the header's custom properties
  (``LINEART_UNITS`` = ``mm`` or ``px``, ``LINEART_TRANSFORM`` = the page transform
  ``s tx ty`` of the SVG metadata).
* One CAD layer per drawing layer, in drawing order, with its colour (true colour, and the
  nearest ACI), line weight (the nearest DXF lineweight to the stroke width in mm; pixels at
  96 per inch) and transparency. Polylines are ``LWPOLYLINE`` (closed ones with the closed
  flag). Dashed layers (hidden lines) keep their polylines whole and get a dashed linetype
  made of the layer's own dash lengths: ``HIDDEN`` for the ``hidden`` layer, ``NAME_DASH``
  otherwise (a linetype has no phase: the style's dash offset is not kept).
* Filled geometry is solid ``HATCH``: the outlines of varying-width strokes, and the tone
  regions (``tone_fills=True``, the default; one hatch per region with its fill colour) on the
  ``tones`` layer. Sheet labels are the ``labels`` layer's single-stroke polylines.
* Deterministic: fixed dates and GUIDs in the header (ezdxf's fixed meta data).
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.atomic import atomic_write_text
from lineart.core.errors import OptionError
from lineart.output.resolved import Resolved, ResolvedLayer, Shapes, resolve, rgb

if TYPE_CHECKING:  # pragma: no cover
    from lineart.drawing import Drawing

#: Millimetres per CSS pixel, for line weights of pixel-mode drawings.
MM_PER_PX = 25.4 / 96.0
#: $INSUNITS codes.
INSUNITS_UNITLESS = 0
INSUNITS_MM = 4


def _ezdxf() -> Any:
    try:
        import ezdxf
    except ImportError:
        raise OptionError("writing DXF needs ezdxf: pip install 'lineart[dxf]'") from None
    return ezdxf


def layer_name(name: str) -> str:
    """A drawing layer's name as a valid DXF layer name (``<>/\\":;?*|=`'`` and controls -> ``_``)."""
    return re.sub(r"[<>/\\\":;?*|=`'\x00-\x1f]", "_", name) or "_"


def _aci(color: tuple[int, int, int]) -> int:
    """The AutoCAD colour index nearest to an RGB colour (7, black/white, for greys near black)."""
    from ezdxf.colors import aci2rgb

    r, g, b = color
    if max(r, g, b) < 40:
        return 7
    palette = np.array([tuple(aci2rgb(i)) for i in range(1, 256)], dtype=np.float64)
    return int(np.argmin(((palette - np.array(color, dtype=np.float64)) ** 2).sum(1))) + 1


def _lineweight(width_mm: float) -> int:
    """The nearest valid DXF lineweight (hundredths of a millimetre) to ``width_mm``."""
    from ezdxf.lldxf.const import VALID_DXF_LINEWEIGHTS

    valid = np.array(VALID_DXF_LINEWEIGHTS, dtype=np.float64)
    return int(valid[np.argmin(np.abs(valid - 100.0 * width_mm))])


def _flip(xy: np.ndarray, height: float) -> np.ndarray:
    out = np.array(xy, dtype=np.float64, copy=True)
    out[:, 1] = height - out[:, 1]
    return out


def _hatch(msp: Any, sh: Shapes, i: int, height: float, dxf_layer: str, color: str, opacity: float) -> None:
    from ezdxf.lldxf.const import BOUNDARY_PATH_EXTERNAL, BOUNDARY_PATH_POLYLINE

    c = rgb(color)
    h = msp.add_hatch(color=_aci(c), dxfattribs={"layer": dxf_layer})
    h.set_solid_fill(color=_aci(c), rgb=c)
    if opacity < 1.0:
        h.transparency = 1.0 - opacity
    a, b = int(sh.shape_offsets[i]), int(sh.shape_offsets[i + 1])
    for r in range(a, b):
        ring = _flip(sh.xy[sh.ring_offsets[r] : sh.ring_offsets[r + 1]], height)
        flags = BOUNDARY_PATH_POLYLINE | (BOUNDARY_PATH_EXTERNAL if sh.exterior[r] else 0)
        h.paths.add_polyline_path(ring.tolist(), is_closed=True, flags=flags)


def _linetype(doc: Any, layer: ResolvedLayer) -> str:
    st = next(st for st in layer.strokes if st.dash)
    dash = st.dash if len(st.dash) % 2 == 0 else st.dash * 2
    name = "HIDDEN" if layer.name == "hidden" else f"{layer_name(layer.name).upper()}_DASH"
    pattern = [float(sum(dash))] + [float(x) if j % 2 == 0 else -float(x) for j, x in enumerate(dash)]
    if name not in doc.linetypes:
        desc = "lineart " + " ".join(f"{x:g}" for x in dash)
        doc.linetypes.add(name, pattern=pattern, description=desc)
    return name


def to_dxf_document(
    drawing: Drawing, *, layers: list[str] | None = None, tone_fills: bool = True, **options: Any
) -> Any:
    """The drawing as an ``ezdxf`` document (see the module docstring). ``options`` as for
    :func:`lineart.output.svg.to_svg` (``page``, ``landscape``, ``margin_mm``, ``fit``,
    ``precision`` (unused: DXF keeps full double precision), ``stroke_widths``, ``style``);
    ``layers``: only these; ``tone_fills``: the tone regions as solid hatches (else left out)."""
    ezdxf = _ezdxf()
    from lineart.core.version import __version__

    res: Resolved = resolve(drawing, layers=layers, **options)
    fr = res.frame
    mm = fr.mm
    doc = ezdxf.new("R2010", setup=False, units=INSUNITS_MM if mm else INSUNITS_UNITLESS)
    doc.header["$MEASUREMENT"] = 1
    doc.header["$LWDISPLAY"] = 1
    doc.header["$EXTMIN"] = (0.0, 0.0, 0.0)
    doc.header["$EXTMAX"] = (float(fr.doc_w), float(fr.doc_h), 0.0)
    doc.header["$LIMMIN"] = (0.0, 0.0)
    doc.header["$LIMMAX"] = (float(fr.doc_w), float(fr.doc_h))
    doc.header.custom_vars.append("LINEART_VERSION", __version__)
    doc.header.custom_vars.append("LINEART_UNITS", "mm" if mm else "px")
    doc.header.custom_vars.append("LINEART_TRANSFORM", f"{fr.s:.12g} {fr.tx:.12g} {fr.ty:.12g}")
    msp = doc.modelspace()
    to_mm = 1.0 if mm else MM_PER_PX
    H = float(fr.doc_h)
    for layer in res.layers:
        if layer.kind == "regions" and not tone_fills:
            continue
        name = layer_name(layer.name)
        first = layer.strokes[0] if layer.strokes else None
        if first is not None:
            color = first.color
        elif layer.outlines is not None:
            color = layer.outlines.fills[0]
        else:  # a tones layer: its darkest fill (each hatch has its own colour)
            color = layer.tones[0][1].fills[0] if layer.tones else "#000000"
        c = rgb(color)
        attrs: dict[str, Any] = {"color": _aci(c)}
        if layer.dashed:
            attrs["linetype"] = _linetype(doc, layer)
        if first is not None:
            attrs["lineweight"] = _lineweight(float(first.widths[0]) * to_mm)
        lay = doc.layers.add(name, **attrs)
        lay.rgb = c
        opacity = first.opacity if first is not None else 1.0
        if opacity < 1.0:
            lay.transparency = 1.0 - opacity
        for _, sh in layer.tones:
            for i in range(len(sh)):
                _hatch(msp, sh, i, H, name, sh.fills[i], sh.opacity)
        if layer.outlines is not None:
            for i in range(len(layer.outlines)):
                _hatch(msp, layer.outlines, i, H, name, layer.outlines.fills[i], layer.outlines.opacity)
        for st in layer.strokes:
            xy = _flip(st.paths.vertices, H)
            off = st.paths.offsets
            lw = _lineweight(float(st.widths[0]) * to_mm) if len(st.widths) else None
            da: dict[str, Any] = {"layer": name}
            if lw is not None and lw != attrs.get("lineweight"):
                da["lineweight"] = lw
            for j in range(len(st.paths)):
                msp.add_lwpolyline(
                    xy[off[j] : off[j + 1]].tolist(), format="xy", close=bool(st.paths.closed[j]), dxfattribs=da
                )
    return doc


def to_dxf_text(drawing: Drawing, **options: Any) -> str:
    """The DXF file's text (see :func:`to_dxf_document`), deterministic."""
    ezdxf = _ezdxf()
    buf = io.StringIO()
    fixed = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True  # no dates or random GUIDs
    try:
        doc = to_dxf_document(drawing, **options)
        _stable_classes(doc)
        doc.write(buf)
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = fixed
    return buf.getvalue()


def _stable_classes(doc: Any) -> None:
    """Put the CLASSES section in a fixed order. ezdxf adds a class per entity type in use
    from a set at write time, so its order follows Python's string hashing (PYTHONHASHSEED)
    and would differ between processes; registered once here, in order, the write keeps it."""
    from collections import OrderedDict

    from ezdxf.sections.classes import REQ_R2004, REQUIRED_CLASSES

    doc.classes.add_required_classes(doc.dxfversion)
    req = list(REQUIRED_CLASSES.get(doc.dxfversion, REQ_R2004))
    rank = {name: i for i, name in enumerate(req)}
    doc.classes.classes = OrderedDict(
        sorted(doc.classes.classes.items(), key=lambda kv: (rank.get(kv[0][0], len(req)), kv[0]))
    )


def write_dxf(drawing: Drawing, path: str | Path, **options: Any) -> None:
    """Write ``drawing`` as a DXF file, atomically; ``options`` as for :func:`to_dxf_document`."""
    atomic_write_text(Path(path), to_dxf_text(drawing, **options))


__all__ = ["to_dxf_document", "to_dxf_text", "write_dxf", "layer_name", "MM_PER_PX"]
