"""Turntable previews: the frames of a turntable (SVG outputs) as one animated, looping SVG."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from lineart.batch.jobs import failure_reason, write_output
from lineart.batch.plan import BatchPlan
from lineart.batch.report import BatchReport
from lineart.core.errors import LineartError, OptionError

SVG_NS = "http://www.w3.org/2000/svg"


def turntable_preview(frames: Sequence[str], fps: float = 12.0) -> str:
    """An animated SVG (SMIL, looping) showing SVG documents ``frames`` one after another at
    ``fps`` frames per second. The first frame's size and viewBox are used; viewers without SMIL
    show the first frame. Deterministic."""
    from xml.etree import ElementTree as ET

    from lineart.output.svg import INKSCAPE_NS, LINEART_NS

    if not frames:
        raise OptionError("a preview needs at least one frame")
    if not (fps > 0 and math.isfinite(fps)):
        raise OptionError(f"fps must be positive, got {fps}")
    for prefix, uri in (
        ("", SVG_NS),
        ("inkscape", INKSCAPE_NS),
        ("lineart", LINEART_NS),
        ("xlink", "http://www.w3.org/1999/xlink"),
        ("ev", "http://www.w3.org/2001/xml-events"),
    ):
        ET.register_namespace(prefix, uri)
    n = len(frames)
    dur = f"{n / fps:g}s"
    first = ET.fromstring(frames[0])
    root = ET.Element(f"{{{SVG_NS}}}svg", {a: v for a in ("width", "height", "viewBox") if (v := first.get(a))})
    for k, text in enumerate(frames):
        doc = first if k == 0 else ET.fromstring(text)
        g = ET.SubElement(
            root, f"{{{SVG_NS}}}g", {"id": f"frame-{k:04d}", "visibility": "visible" if k == 0 else "hidden"}
        )
        for child in doc:
            if child.tag == f"{{{SVG_NS}}}g":
                if child.get("id"):
                    child.set("id", f"frame-{k:04d}-{child.get('id')}")
                g.append(child)
        ET.SubElement(
            g,
            f"{{{SVG_NS}}}animate",
            {
                "attributeName": "visibility",
                "calcMode": "discrete",
                "dur": dur,
                "repeatCount": "indefinite",
                "values": "hidden;visible;hidden",
                "keyTimes": f"0;{k / n:.6g};{(k + 1) / n:.6g}",
            },
        )
    return ET.tostring(root, encoding="unicode")


def write_previews(plan_: BatchPlan, report: BatchReport) -> dict[str, str]:
    """Write the plan's turntable previews from the frame SVGs on disk. Returns path -> "" when
    written, else why not (a frame failed or cannot be read); also kept in ``report.previews``."""
    status: dict[str, str] = {}
    by_index = {r.index: r for r in report.results}
    for pv in plan_.previews:
        bad = [i for i in pv.frames if i not in by_index or by_index[i].status == "failed"]
        if bad:
            status[pv.output] = f"{len(bad)} of {len(pv.frames)} frames failed"
            continue
        try:
            texts = [Path(by_index[i].job.output).read_text(encoding="utf-8") for i in pv.frames]
            write_output(pv.output, turntable_preview(texts, pv.fps))
            status[pv.output] = ""
        except (OSError, LineartError, ValueError) as exc:
            status[pv.output] = failure_reason(exc) if isinstance(exc, LineartError) else f"cannot read a frame: {exc}"
    report.previews.update(status)
    return status
