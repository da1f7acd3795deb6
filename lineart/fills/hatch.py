"""Hatching for plotters: each tone's regions filled with parallel lines.

Every tone gets a :class:`HatchStyle` (spacing, angle, optional cross-hatching) or none. Lines
lie on one global grid per angle (offsets ``(k + 1/2) * spacing`` from the image origin, so
neighbouring regions of one tone continue each other), are clipped exactly to the tone's region
(all materials of that tone together) and become separate open paths of two vertices. They are
ordered for little pen travel: polygon by polygon (nearest next polygon first), and inside a
polygon scan line by scan line, alternating direction (boustrophedon).

Spacing is in pixels in pixel mode, or in millimetres on a page (``unit="mm"`` with the page):
the page's scale (mm per pixel, as :mod:`lineart.output.svg` places the image) converts it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.errors import OptionError
from lineart.core.paths import Paths

if TYPE_CHECKING:
    from lineart.core.camera import Camera
    from lineart.core.units import Page
    from lineart.fills.tones import Ramp, Regions


@dataclass(frozen=True)
class HatchStyle:
    """Parallel lines ``spacing`` apart (unit of the :class:`HatchSpec`) at ``angle_deg``
    degrees counter-clockwise from the image's x axis as seen; ``cross`` adds a second family
    at ``angle_deg + 90``."""

    spacing: float
    angle_deg: float = 45.0
    cross: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(float(self.spacing)) and float(self.spacing) > 0):
            raise OptionError(f"hatch spacing must be a positive number, got {self.spacing}")
        if not math.isfinite(float(self.angle_deg)):
            raise OptionError(f"hatch angle must be a number of degrees, got {self.angle_deg}")


#: Default spacing of the darkest tone, per unit; lighter tones get 1.5x, 2x ... of it.
DEFAULT_SPACING = {"px": 4.0, "mm": 0.6}


def default_style(k: int, n: int, unit: str) -> HatchStyle | None:
    """Default style of tone ``k`` of ``n`` (0 darkest): the lightest none, the darkest
    cross-hatched, the others one direction at 45 degrees, wider apart as they get lighter."""
    if k >= n - 1:
        return None
    return HatchStyle(DEFAULT_SPACING[unit] * (1.0 + 0.5 * k), 45.0, cross=(k == 0))


@dataclass(frozen=True)
class HatchSpec:
    """Hatching of every tone: ``styles`` ``((tone name, HatchStyle or None), ...)``
    overrides the defaults (:func:`default_style`); ``unit`` ``"px"`` or ``"mm"``; ``page``
    (a :class:`lineart.core.units.Page`) is required for millimetres."""

    styles: tuple[tuple[str, HatchStyle | None], ...] = ()
    unit: str = "px"
    page: Page | None = None

    def __post_init__(self) -> None:
        if self.unit not in ("px", "mm"):
            raise OptionError(f"hatch unit must be 'px' or 'mm', got {self.unit!r}")
        if self.unit == "mm" and self.page is None:
            raise OptionError("hatch spacing in mm needs the page it is drawn on")

    @staticmethod
    def coerce(value: Any) -> HatchSpec | None:
        """None/False -> None; True -> defaults; a :class:`HatchSpec`; a dict
        ``{tone: HatchStyle | (spacing, angle, cross) | spacing | None}`` (pixels); or the text
        form of :meth:`parse`."""
        if value is None or value is False:
            return None
        if value is True:
            return HatchSpec()
        if isinstance(value, HatchSpec):
            return value
        if isinstance(value, str):
            return HatchSpec.parse(value)
        if isinstance(value, dict):
            styles: list[tuple[str, HatchStyle | None]] = []
            for name, st in value.items():
                if st is None or isinstance(st, HatchStyle):
                    styles.append((str(name), st))
                elif isinstance(st, (int, float)):
                    styles.append((str(name), HatchStyle(float(st))))
                else:
                    styles.append((str(name), HatchStyle(*st)))
            return HatchSpec(tuple(styles))
        raise OptionError(f"hatch must be True, a dict of tone styles or a HatchSpec, got {value!r}")

    @staticmethod
    def parse(text: str, unit: str = "px", page: Page | None = None) -> HatchSpec:
        """``TONE=SPACING[@ANGLE][x]`` or ``TONE=none``, comma-separated (``x``: cross-hatched),
        e.g. ``shadow=4@45x,mid=6@45,highlight=none``; ``""`` or ``default`` for the defaults."""
        styles: list[tuple[str, HatchStyle | None]] = []
        body = text.strip()
        if body and body.lower() != "default":
            for item in body.split(","):
                item = item.strip()
                if not item:
                    continue
                m = re.fullmatch(
                    r"([\w.-]+)\s*=\s*(?:(none)|([0-9]*\.?[0-9]+)(?:@(-?[0-9]*\.?[0-9]+))?(x)?)", item, re.I
                )
                if not m:
                    raise OptionError(f"hatch style must be TONE=SPACING[@ANGLE][x] or TONE=none, got {item!r}")
                if m.group(2):
                    styles.append((m.group(1), None))
                else:
                    styles.append(
                        (m.group(1), HatchStyle(float(m.group(3)), float(m.group(4) or 45.0), bool(m.group(5))))
                    )
        return HatchSpec(tuple(styles), unit, page)

    def resolve(self, ramp: Ramp) -> list[HatchStyle | None]:
        """One style (or None) per tone of ``ramp``, dark to light."""
        given = dict(self.styles)
        unknown = [k for k in given if k not in ramp.names]
        if unknown:
            raise OptionError(f"hatch names unknown tone(s) {', '.join(unknown)}; tones are {', '.join(ramp.names)}")
        return [
            given[name] if name in given else default_style(k, ramp.n_tones, self.unit)
            for k, name in enumerate(ramp.names)
        ]

    def settings(self) -> dict[str, Any]:
        return {
            "unit": self.unit,
            "styles": {n: None if s is None else [s.spacing, s.angle_deg, s.cross] for n, s in self.styles},
        }


def page_scale(page: Page, camera: Camera, bounds: np.ndarray | None) -> float:
    """Millimetres per pixel where :mod:`lineart.output.svg` puts the drawing on ``page``: the image
    rectangle (``fit="image"``) or ``bounds`` (2, 2) pixels (``fit="content"``) scaled
    uniformly into the printable area."""
    if page.fit == "content" and bounds is not None:
        bw, bh = bounds[1] - bounds[0]
    else:
        bw, bh = float(camera.width), float(camera.height)
    bw, bh = max(float(bw), 1e-9), max(float(bh), 1e-9)
    return min((page.width_mm - 2 * page.margin_mm) / bw, (page.height_mm - 2 * page.margin_mm) / bh)


def hatch_paths(geometry: Any, spacing: float, angle_deg: float = 45.0, cross: bool = False) -> Paths:
    """Hatch lines of a shapely (Multi)Polygon in pixels: ``spacing`` px apart at
    ``angle_deg`` (and ``+ 90`` when ``cross``), clipped exactly to it. One open two-vertex
    path per line piece, ordered for little pen travel (see the module docstring)."""
    import shapely

    parts = shapely.get_parts(geometry)
    parts = parts[~shapely.is_empty(parts)] if len(parts) else parts
    if len(parts) == 0:
        return Paths.empty()
    coords = shapely.get_coordinates(parts)
    starts_all, ends_all, part_all, key_all = [], [], [], []
    angles = [angle_deg] + ([angle_deg + 90.0] if cross else [])
    for fam, ang in enumerate(angles):
        a = math.radians(ang)
        u = np.array([math.cos(a), -math.sin(a)])  # along the lines (image y grows downward)
        v = np.array([-u[1], u[0]])  # across them
        pu_all = coords @ u
        umin, umax = float(pu_all.min()) - 1.0, float(pu_all.max()) + 1.0
        # the scan lines each polygon's v-range covers
        b = _part_ranges(parts, v)
        k0 = np.ceil(b[:, 0] / spacing - 0.5).astype(np.int64)
        k1 = np.floor(b[:, 1] / spacing - 0.5).astype(np.int64)
        cnt = np.maximum(k1 - k0 + 1, 0)
        if cnt.sum() == 0:
            continue
        has = np.flatnonzero(cnt > 0)  # polygons that some scan line crosses
        owner = np.repeat(np.arange(len(has)), cnt[has])
        k = np.repeat(k0[has], cnt[has]) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt[has]) - cnt[has], cnt[has]))
        c = (k + 0.5) * spacing
        p0 = c[:, None] * v + umin * u
        p1 = c[:, None] * v + umax * u
        lines = shapely.linestrings(np.stack([p0, p1], axis=1))
        multi = shapely.multilinestrings(lines, indices=owner)
        clipped = shapely.intersection(multi, parts[has])
        pieces, idx = shapely.get_parts(clipped, return_index=True)
        if len(pieces) == 0:
            continue
        is_line = shapely.get_type_id(pieces) == 1
        pieces, idx = pieces[is_line], idx[is_line]
        pieces_ok = shapely.length(pieces) > 1e-9
        pieces, idx = pieces[pieces_ok], idx[pieces_ok]
        s = shapely.get_coordinates(shapely.get_point(pieces, 0))
        e = shapely.get_coordinates(shapely.get_point(pieces, -1))
        # orient every piece along +u, then snake: odd scan lines run backwards
        flip = ((e - s) @ u) < 0
        s, e = np.where(flip[:, None], e, s), np.where(flip[:, None], s, e)
        kk = np.rint(((s + e) / 2.0) @ v / spacing - 0.5).astype(np.int64)
        odd = (kk % 2) == 1
        s, e = np.where(odd[:, None], e, s), np.where(odd[:, None], s, e)
        t = (s @ u) * np.where(odd, -1.0, 1.0)
        starts_all.append(s)
        ends_all.append(e)
        part_all.append(has[idx])
        key_all.append(np.stack([np.full(len(s), fam, dtype=np.float64), kk.astype(np.float64), t], axis=1))
    if not starts_all:
        return Paths.empty()
    s = np.concatenate(starts_all)
    e = np.concatenate(ends_all)
    part = np.concatenate(part_all)
    key = np.concatenate(key_all)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0], part))
    s, e, part = s[order], e[order], part[order]
    # polygons in greedy nearest-first order from the image origin
    first = np.flatnonzero(np.r_[True, part[1:] != part[:-1]])
    last = np.r_[first[1:], len(part)] - 1
    seq = _greedy_order(s[first], e[last])
    sel = np.concatenate([np.arange(first[i], last[i] + 1) for i in seq.tolist()]) if len(seq) else np.zeros(0, int)
    s, e = s[sel], e[sel]
    verts = np.stack([s, e], axis=1).reshape(-1, 2)
    return Paths(verts, np.arange(0, 2 * len(s) + 1, 2, dtype=np.int64), np.zeros(len(s), dtype=bool))


def _part_ranges(parts: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(P, 2) min and max of ``coords . v`` per polygon."""
    import shapely

    coords, idx = shapely.get_coordinates(parts, return_index=True)
    pv = coords @ v
    lo = np.full(len(parts), np.inf)
    hi = np.full(len(parts), -np.inf)
    np.minimum.at(lo, idx, pv)
    np.maximum.at(hi, idx, pv)
    return np.stack([lo, hi], axis=1)


#: Above this many polygons the greedy nearest-next order (quadratic) gives way to a row sort.
GREEDY_MAX = 4000


def _greedy_order(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Order of ``P`` groups (each entered at ``starts[i]``, left at ``ends[i]``) that goes to the
    nearest unvisited group next, from the origin (a loop over groups, not over lines)."""
    n = len(starts)
    if n <= 1:
        return np.arange(n)
    if n > GREEDY_MAX:
        return np.lexsort((starts[:, 0], np.floor(starts[:, 1] / 64.0)))
    left = np.ones(n, dtype=bool)
    out = np.empty(n, dtype=np.int64)
    pen = np.zeros(2)
    for i in range(n):
        d = np.where(left, ((starts - pen) ** 2).sum(axis=1), np.inf)
        j = int(np.argmin(d))
        out[i] = j
        left[j] = False
        pen = ends[j]
    return out


def hatch_tone_paths(
    regions: Regions, spec: HatchSpec, camera: Camera, line_paths: list[Paths]
) -> list[tuple[str, Paths]]:
    """``(layer name, hatch paths in pixels)`` for each tone ``spec`` hatches, dark to light:
    ``hatch-<tone>``. ``line_paths`` give the drawing's bounds for ``fit="content"`` pages."""

    styles = spec.resolve(regions.ramp)
    per_px = 1.0
    if spec.unit == "mm":
        assert spec.page is not None
        bounds = _content_bounds(regions, line_paths)
        per_px = page_scale(spec.page, camera, bounds)  # mm per pixel
    out: list[tuple[str, Paths]] = []
    for k, (name, st) in enumerate(zip(regions.ramp.names, styles)):
        if st is None:
            continue
        paths = hatch_paths(regions.tone_geometry(k), st.spacing / per_px, st.angle_deg, st.cross)
        out.append((f"hatch-{name}", paths))
    return out


def _content_bounds(regions: Regions, line_paths: list[Paths]) -> np.ndarray | None:
    """(2, 2) pixel bounds of the lines and regions, or None when both are empty."""
    boxes = [] if regions.bounds is None else [regions.bounds]
    for paths in line_paths:
        v = paths.vertices
        if len(v):
            boxes.append(np.array([v.min(axis=0), v.max(axis=0)]))
    if not boxes:
        return None
    b = np.stack(boxes)
    return np.array([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])


__all__ = ["HatchStyle", "HatchSpec", "hatch_paths", "hatch_tone_paths", "page_scale", "default_style"]
