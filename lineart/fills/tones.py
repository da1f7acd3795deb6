"""Cel shading: flat tone regions as exact, non-overlapping vector polygons.

Every visible point of the mesh gets a tone from a 1D ramp, as in classic toon shading:
``i = clip(n . L, 0, 1)`` with ``n`` the normal turned towards the viewer (two-sided lighting)
and ``L`` the unit direction towards the light; the tone is the number of ramp thresholds at or
below ``i`` (0 = darkest). Flat tones use the face normal; smooth tones (``smooth=True``)
interpolate ``n . L`` linearly across each face from the area-weighted vertex normals
(Gouraud), so tone boundaries are straight iso-lines inside faces and a smooth sphere gets round
boundaries instead of staircase ones.

The regions are the planar map of ``DESIGN.md``, built so that a missing line cannot happen:

1. **Potential boundaries.** The visible label ``(material, tone)`` can change in the image only
   across the image of a silhouette, border or non-manifold edge, a mesh edge whose two faces
   differ in label, an intersection curve, a smooth-tone iso-line or the near-plane cut. All of
   them are taken, hidden or not, except those lying only on back faces of closed components
   (never visible). An extra line only splits a region in two; it never merges two labels.
2. **Arrangement.** Their images (clipped to the near plane and to the image rectangle, whose
   sides are added) are noded and polygonized: cells on which the visible label is constant.
   Lines that end on another line (iso-lines and intersection curves on mesh edges) split that
   edge at the very same point; should rounding still leave a gap (a free line end next to
   another line), noding is redone with snap rounding (:func:`arrangement`).
3. **One ray per cell** through an interior point (from the near plane, the Renderer's Embree
   scene) gives the cell's label; cells that hit nothing are background.
4. **Merge.** Cells of one label are dissolved (a coverage union: the cells share their edges
   exactly), giving one (Multi)Polygon with holes per (material, tone). Regions never overlap
   and together tile the visible silhouette inside the image.

Colours follow the classic cel shader: ``fill = Ai*Ac*C + C*Di*Cel`` with ``C`` the material's
base colour (encoded to sRGB: the formula works on display values, as the classic shader did
on its textures), ``Ai`` ambient intensity, ``Ac`` ambient colour, ``Di`` diffuse intensity and
``Cel`` the tone's cel colour (a grey, or the ramp texel's colour); the result is clipped to
[0, 1] and written as ``#rrggbb``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.camera import Camera
from lineart.core.clipping import camera_xyz, clip_project
from lineart.core.errors import OptionError
from lineart.core.timing import Clock
from lineart.lines.edges import front_facing
from lineart.mesh.model import Mesh

if TYPE_CHECKING:
    from lineart.lines.intersections import IntersectionSegments, PierceEvents
    from lineart.lines.visibility import Occluder

#: Snap-rounding grid of the arrangement, pixels (far below anything visible, far above float
#: noise on image coordinates of a few thousand pixels).
GRID_PX = 1e-5
#: Coverage simplification tolerance, pixels: drops the collinear vertices that noding leaves on
#: straight boundaries, never moves a boundary by more than this; shared edges stay shared.
SIMPLIFY_PX = 1e-3
#: Default light, camera frame of ``docs/camera.md`` (x right, y up, z towards the viewer).
DEFAULT_LIGHT_CAMERA = (-0.5, 0.6, 0.8)
#: Default thresholds for 2 and 3 tones.
DEFAULT_THRESHOLDS = {2: (0.5,), 3: (0.25, 0.75)}
#: Default cel colours (greys) for 2 and 3 tones, dark to light.
DEFAULT_CEL = {2: (0.4, 1.0), 3: (0.4, 0.7, 1.0)}
#: Tone names for 2 and 3 tones (more tones, or a ramp texture: ``tone-1`` ... ``tone-N``).
TONE_NAMES = {2: ("shadow", "highlight"), 3: ("shadow", "mid", "highlight")}
#: Most tones a ramp may have.
MAX_TONES = 8

RGB = tuple[float, float, float]


# ---------------------------------------------------------------------------------- ramp
@dataclass(frozen=True)
class Ramp:
    """A 1D ramp: ``N`` tones, dark to light.

    ``thresholds`` (N-1,) strictly increasing in (0, 1): tone = how many are <= ``i``;
    ``names`` (N,) layer names; ``cel_colors`` (N,) RGB display colours in [0, 1]."""

    thresholds: tuple[float, ...]
    names: tuple[str, ...]
    cel_colors: tuple[RGB, ...]

    def __post_init__(self) -> None:
        n = len(self.names)
        if not (2 <= n <= MAX_TONES):
            raise OptionError(f"a ramp needs 2 to {MAX_TONES} tones, got {n}")
        if len(self.thresholds) != n - 1 or len(self.cel_colors) != n:
            raise OptionError(f"{n} tones need {n - 1} thresholds and {n} cel colours")
        t = np.asarray(self.thresholds, dtype=np.float64)
        if not (np.all(np.isfinite(t)) and np.all((t > 0.0) & (t < 1.0)) and np.all(np.diff(t) > 0)):
            raise OptionError(f"thresholds must increase strictly between 0 and 1, got {list(self.thresholds)}")
        if len(set(self.names)) != n:
            raise OptionError(f"tone names must be distinct, got {list(self.names)}")

    @property
    def n_tones(self) -> int:
        return len(self.names)

    def tone(self, intensity: np.ndarray) -> np.ndarray:
        """(N,) intensities (clipped to [0, 1] here) -> (N,) int64 tone index."""
        i = np.clip(np.asarray(intensity, dtype=np.float64), 0.0, 1.0)
        return np.searchsorted(np.asarray(self.thresholds), i, side="right").astype(np.int64)

    def index(self, tone: int | str) -> int:
        """Tone index from an index or a name."""
        if isinstance(tone, str):
            if tone not in self.names:
                raise KeyError(tone)
            return self.names.index(tone)
        if not 0 <= int(tone) < self.n_tones:
            raise KeyError(tone)
        return int(tone)

    @staticmethod
    def default(tones: int | None = None, thresholds: Any = None, cel_colors: Any = None) -> Ramp:
        """``tones`` tones (2 or 3 named ``shadow`` [``mid``] ``highlight``; 4 to 8 named
        ``tone-1`` ...) at ``thresholds`` (default 0.5 for 2, 0.25 and 0.75 for 3, else evenly
        spaced) with ``cel_colors`` (greys or RGB triples; default 0.4 [0.7] 1.0, else evenly
        spaced greys from 0.4 to 1.0)."""
        th = (
            None
            if thresholds is None
            else tuple(float(x) for x in np.asarray(thresholds, dtype=np.float64).reshape(-1))
        )
        if tones is None:
            tones = 3 if th is None else len(th) + 1
        if isinstance(tones, bool) or int(tones) != tones or not 2 <= int(tones) <= MAX_TONES:
            raise OptionError(f"tones must be a whole number from 2 to {MAX_TONES}, got {tones}")
        n = int(tones)
        if th is None:
            th = DEFAULT_THRESHOLDS.get(n, tuple(k / n for k in range(1, n)))
        elif len(th) != n - 1:
            raise OptionError(f"{n} tones need {n - 1} threshold{'s' if n > 2 else ''}, got {len(th)}")
        if cel_colors is None:
            cel = DEFAULT_CEL.get(n, tuple(float(g) for g in np.linspace(0.4, 1.0, n)))
        else:
            cel = tuple(cel_colors)
            if len(cel) != n:
                raise OptionError(f"{n} tones need {n} cel colours, got {len(cel)}")
        names = TONE_NAMES.get(n, tuple(f"tone-{k + 1}" for k in range(n)))
        return Ramp(th, names, tuple(_rgb(c, "cel colour") for c in cel))

    @staticmethod
    def from_image(path: str | Path) -> Ramp:
        """A ramp from a 1D texture (e.g. the classic shader's 32x1 cel map, PNG): the first row
        (or the single column) has ``T`` texels; ``i`` picks texel ``min(floor(i*T), T-1)``;
        runs of equal texels are the tones (dark to light = first to last run), named
        ``tone-1`` ... ``tone-N``, with the run's colour as cel colour. Needs Pillow."""
        try:
            from PIL import Image
        except ImportError:  # pragma: no cover - Pillow is in the 'ramp' and 'dev' extras
            raise OptionError("--ramp needs Pillow: pip install 'lineart[ramp]'") from None
        p = Path(path)
        try:
            with Image.open(p) as img:
                arr = np.asarray(img.convert("RGB"), dtype=np.float64) / 255.0
        except (OSError, ValueError) as exc:
            raise OptionError(f"cannot read ramp image {p}: {exc}") from None
        h, w = arr.shape[:2]
        texels = arr[:, 0] if (w == 1 and h > 1) else arr[0]
        t = len(texels)
        change = np.flatnonzero(np.any(texels[1:] != texels[:-1], axis=1)) + 1
        n = len(change) + 1
        if n < 2:
            raise OptionError(f"ramp image {p} has a single colour: it needs 2 to {MAX_TONES} runs of texels")
        if n > MAX_TONES:
            raise OptionError(f"ramp image {p} has {n} runs of texels, at most {MAX_TONES} tones are allowed")
        starts = np.concatenate([[0], change])
        return Ramp(
            tuple(float(k) / t for k in change),
            tuple(f"tone-{k + 1}" for k in range(n)),
            tuple(tuple(float(c) for c in texels[s]) for s in starts),  # type: ignore[misc]
        )


def _rgb(value: Any, what: str) -> RGB:
    """A grey (one number) or an RGB triple in [0, 1] (or ``#rrggbb``) -> RGB tuple."""
    if isinstance(value, str) and value.startswith("#") and len(value) == 7:
        try:
            return tuple(int(value[k : k + 2], 16) / 255.0 for k in (1, 3, 5))  # type: ignore[return-value]
        except ValueError:
            pass
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"{what} must be a grey, an RGB triple or #rrggbb, got {value!r}") from None
    if arr.size == 1:
        arr = np.repeat(arr, 3)
    if arr.size != 3 or not np.all(np.isfinite(arr)) or np.any(arr < 0) or np.any(arr > 1):
        raise OptionError(f"{what} must be a grey, an RGB triple (each in [0, 1]) or #rrggbb, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


# ---------------------------------------------------------------------------------- colours
@dataclass(frozen=True)
class Shading:
    """The classic cel shader's constants: ``ambient`` (Ai), ``ambient_color`` (Ac, RGB),
    ``diffuse`` (Di). ``fill = Ai*Ac*C + C*Di*Cel`` (display values, clipped to [0, 1])."""

    ambient: float = 0.8
    ambient_color: RGB = (0.075, 0.075, 0.2)
    diffuse: float = 1.0

    def __post_init__(self) -> None:
        for name in ("ambient", "diffuse"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise OptionError(f"{name} intensity must be a number >= 0, got {getattr(self, name)}")
        object.__setattr__(self, "ambient_color", _rgb(self.ambient_color, "ambient colour"))

    def fill(self, base_linear: RGB, cel: RGB) -> str:
        """Fill colour ``#rrggbb`` for a material's linear base colour and a cel colour."""
        c = _srgb_encode(np.asarray(base_linear, dtype=np.float64))
        ac = np.asarray(self.ambient_color)
        rgb = np.clip(self.ambient * ac * c + c * self.diffuse * np.asarray(cel), 0.0, 1.0)
        return "#" + "".join(f"{int(round(v * 255)):02x}" for v in rgb)


def _srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear RGB in [0, 1] -> sRGB-encoded display values in [0, 1]."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


# ---------------------------------------------------------------------------------- regions
@dataclass(frozen=True)
class Regions:
    """Visible tone regions in image pixels, one entry per (material, tone) present.

    * ``geometry`` (R,) object array of shapely ``Polygon``/``MultiPolygon`` (with holes),
      pairwise non-overlapping, their union the visible silhouette inside the image;
    * ``material`` (R,) int64 index into ``material_names``; ``tone`` (R,) int64 tone index;
    * ``fill`` (R,) ``#rrggbb`` fill colours; ``ramp`` the :class:`Ramp` (tone names).

    Entries are sorted by (tone, material)."""

    geometry: np.ndarray
    material: np.ndarray
    tone: np.ndarray
    fill: tuple[str, ...]
    ramp: Ramp
    material_names: tuple[str, ...]
    stats: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.geometry)

    @property
    def tone_names(self) -> tuple[str, ...]:
        return self.ramp.names

    def get(self, material: int | str, tone: int | str) -> Any:
        """The region of one material (index or name) and tone (index or name); an empty
        polygon when that pair is not visible."""
        import shapely

        m = self.material_names.index(material) if isinstance(material, str) else int(material)
        k = self.ramp.index(tone)
        sel = np.flatnonzero((self.material == m) & (self.tone == k))
        return self.geometry[sel[0]] if len(sel) else shapely.Polygon()

    def tone_geometry(self, tone: int | str) -> Any:
        """The region of one tone over all materials (a (Multi)Polygon, possibly empty)."""
        import shapely

        k = self.ramp.index(tone)
        parts = self.geometry[self.tone == k]
        if len(parts) == 0:
            return shapely.Polygon()
        return parts[0] if len(parts) == 1 else _dissolve(parts)

    def as_dict(self) -> dict[tuple[str, str], Any]:
        """``{(material name, tone name): geometry}`` for the pairs present."""
        return {
            (self.material_names[m], self.ramp.names[t]): g
            for g, m, t in zip(self.geometry, self.material.tolist(), self.tone.tolist())
        }

    @property
    def area(self) -> float:
        """Total area, square pixels."""
        import shapely

        return float(shapely.area(self.geometry).sum()) if len(self) else 0.0

    @property
    def bounds(self) -> np.ndarray | None:
        """(2, 2) ``[[xmin, ymin], [xmax, ymax]]`` pixels, or None when empty."""
        import shapely

        if len(self) == 0:
            return None
        b = shapely.bounds(self.geometry)
        b = b[np.isfinite(b).all(axis=1)]
        if len(b) == 0:
            return None
        return np.array([[b[:, 0].min(), b[:, 1].min()], [b[:, 2].max(), b[:, 3].max()]])


def _dissolve(polys: np.ndarray) -> Any:
    """Union of polygons that share edges exactly (a coverage); falls back to a full union."""
    import shapely

    try:
        return shapely.coverage_union_all(polys)
    except shapely.errors.GEOSException:  # pragma: no cover - defensive: invalid coverage
        return shapely.union_all(polys, grid_size=GRID_PX)


def light_direction(camera: Camera, light: Any = None, light_camera: Any = None) -> np.ndarray:
    """(3,) unit world direction towards the light: ``light`` (world) or ``light_camera``
    (camera frame of ``docs/camera.md``; default :data:`DEFAULT_LIGHT_CAMERA`)."""
    if light is not None and light_camera is not None:
        raise OptionError("give the light in world terms or in camera terms, not both")
    if light is not None:
        v = np.asarray(light, dtype=np.float64).reshape(-1)
        if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.linalg.norm(v) > 0:
            raise OptionError(f"light must be a non-zero direction x,y,z, got {light!r}")
        return v / np.linalg.norm(v)
    v = np.asarray(DEFAULT_LIGHT_CAMERA if light_camera is None else light_camera, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.linalg.norm(v) > 0:
        raise OptionError(f"light-camera must be a non-zero direction x,y,z, got {light_camera!r}")
    return camera.camera_direction(v)


def _never_visible(mesh: Mesh, camera: Camera, front: np.ndarray) -> np.ndarray:
    """(F,) bool: faces never seen from ``camera`` (:func:`lineart.lines.edges.never_visible`)."""
    from lineart.lines.edges import never_visible

    return never_visible(mesh, camera, front)


@dataclass(frozen=True)
class IsoLines:
    """Segments where a per-corner linear field crosses a level, one per crossed face:
    ``world`` (M, 2, 3), ``face`` (M,), and per end the mesh ``edge`` (M, 2) it lies on and its
    parameter ``lam`` (M, 2) along that edge from ``edges[e, 0]`` (the lower vertex id)."""

    world: np.ndarray
    face: np.ndarray
    edge: np.ndarray
    lam: np.ndarray

    def __len__(self) -> int:
        return len(self.face)

    def select(self, mask: np.ndarray) -> IsoLines:
        return IsoLines(self.world[mask], self.face[mask], self.edge[mask], self.lam[mask])


def _edge_point(mesh: Mesh, edge: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """(N, 3) points at parameter ``lam`` (N,) on mesh edges ``edge`` (N,): ``p0 + lam (p1 - p0)``
    with ``p0`` the lower vertex id (elementwise, so equal inputs give bit-equal points)."""
    e = mesh.edges[edge]
    p0, p1 = mesh.vertices[e[:, 0]], mesh.vertices[e[:, 1]]
    return np.where((lam == 1.0)[:, None], p1, p0 + lam[:, None] * (p1 - p0))


def iso_lines(mesh: Mesh, faces: np.ndarray, values: np.ndarray, level: float) -> IsoLines:
    """Where the linear interpolation of per-corner ``values`` (K, 3) over ``faces`` (K,)
    crosses ``level`` (a corner is above when ``value >= level``). Crossing points are computed
    per edge in its canonical direction, so two faces with equal values along a shared edge
    produce the very same point."""
    above = values >= level
    tri = mesh.faces[faces]
    fe = mesh.face_edges[faces]
    lams, has = [], []
    for j, k in ((0, 1), (1, 2), (2, 0)):
        swap = tri[:, j] > tri[:, k]  # canonical: from the lower vertex id
        lo_x = np.where(swap, values[:, k], values[:, j])
        hi_x = np.where(swap, values[:, j], values[:, k])
        cross = above[:, j] != above[:, k]
        den = np.where(cross, hi_x - lo_x, 1.0)
        lams.append(np.clip((level - lo_x) / den, 0.0, 1.0))
        has.append(cross)
    has_a = np.stack(has, axis=1)
    lam_a = np.stack(lams, axis=1)
    # a crossed face has exactly two crossed edges: the first and the last True of its row
    idx = np.flatnonzero(has_a.sum(axis=1) == 2)
    s0 = np.argmax(has_a[idx], axis=1)
    s1 = 2 - np.argmax(has_a[idx, ::-1], axis=1)
    edge = np.stack([fe[idx, s0], fe[idx, s1]], axis=1)
    lam = np.stack([lam_a[idx, s0], lam_a[idx, s1]], axis=1)
    world = _edge_point(mesh, edge.reshape(-1), lam.reshape(-1)).reshape(-1, 2, 3)
    return IsoLines(world, faces[idx], edge, lam)


def _split_edges(mesh: Mesh, ids: np.ndarray, at_edge: np.ndarray, at_lam: np.ndarray) -> np.ndarray:
    """World segments (S, 2, 3) of mesh edges ``ids`` (sorted), each split at the parameters
    ``at_lam`` of the points ``(at_edge, at_lam)`` lying on it (T-junctions made explicit)."""
    e = mesh.edges[ids]
    plain = mesh.vertices[e]
    on = np.isin(at_edge, ids)
    if not on.any():
        return plain
    at_edge, at_lam = at_edge[on], at_lam[on]
    inner = (at_lam > 0.0) & (at_lam < 1.0)
    at_edge, at_lam = at_edge[inner], at_lam[inner]
    split = np.unique(at_edge)
    rest = ids[~np.isin(ids, split)]
    ee = np.concatenate([split, split, at_edge])
    ll = np.concatenate([np.zeros(len(split)), np.ones(len(split)), at_lam])
    order = np.lexsort((ll, ee))
    ee, ll = ee[order], ll[order]
    nxt = np.flatnonzero((ee[1:] == ee[:-1]) & (ll[1:] > ll[:-1]))
    pts = _edge_point(mesh, ee, ll)
    pts = np.where((ll == 0.0)[:, None], mesh.vertices[mesh.edges[ee, 0]], pts)
    pieces = np.stack([pts[nxt], pts[nxt + 1]], axis=1)
    return np.concatenate([mesh.vertices[mesh.edges[rest]], pieces])


def boundary_segments(
    mesh: Mesh,
    camera: Camera,
    face_key: np.ndarray,
    *,
    segments: IntersectionSegments | None = None,
    events: PierceEvents | None = None,
    iso: list[IsoLines] | None = None,
    front: np.ndarray | None = None,
    near: float | None = None,
) -> np.ndarray:
    """Every line across which the visible label can change, in pixels: (S, 2, 2).

    ``face_key`` (F,) int64 per-face label (faces of equal key and facing shade alike);
    ``segments`` intersection curves with the ``events`` they end at; ``iso`` smooth-tone
    iso-lines. Mesh edges are split where those end on them, at the very same points (exact
    T-junctions). Lines only on never-visible faces are left out; the image rectangle's sides
    are included."""
    if front is None:
        front = front_facing(mesh, camera)
    if near is None:
        near = mesh.near_depth
    hidden = _never_visible(mesh, camera, front)
    off = mesh.edge_face_offsets
    val = mesh.edge_valence
    pairs = mesh.edge_pairs  # view-independent, cached on the mesh
    two = pairs.f1 >= 0
    f0, f1 = pairs.f0, np.where(two, pairs.f1, pairs.f0)
    sil = np.where(pairs.consistent, front[f0] != front[f1], front[f0] == front[f1])
    need = two & (sil | (face_key[f0] != face_key[f1])) & ~(hidden[f0] & hidden[f1])
    man = np.flatnonzero(need)
    other = np.flatnonzero(~two)  # borders and non-manifold edges: always
    if len(other):
        # drop only those all of whose faces are never visible (closed components have none)
        cnt = val[other]
        inc = np.repeat(off[other], cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))
        vis = np.zeros(len(other), dtype=bool)
        np.logical_or.at(vis, np.repeat(np.arange(len(other)), cnt), ~hidden[mesh.edge_faces[inc]])
        other = other[vis]
    ids = np.sort(np.concatenate([man, other]))
    iso = [lines.select(~hidden[lines.face]) for lines in (iso or [])]
    at_edge = np.concatenate([lines.edge.reshape(-1) for lines in iso] + [np.zeros(0, np.int64)])
    at_lam = np.concatenate([lines.lam.reshape(-1) for lines in iso] + [np.zeros(0)])
    world = [lines.world for lines in iso]
    if segments is not None and len(segments):
        ok = ~(hidden[segments.faces[:, 0]] | hidden[segments.faces[:, 1]])
        if events is not None and len(events):
            ev = segments.events[ok].reshape(-1)
            e_edge, e_lam = events.edge[ev], events.lam[ev]
            world.append(_edge_point(mesh, e_edge, e_lam).reshape(-1, 2, 3))
            at_edge = np.concatenate([at_edge, e_edge])
            at_lam = np.concatenate([at_lam, e_lam])
        else:
            world.append(segments.world[ok])
    world.insert(0, _split_edges(mesh, ids, at_edge, at_lam))
    # the near-plane cut of faces that straddle it (only when the box reaches the near plane)
    lo, hi = mesh.bounds
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    if (corners - camera.eye).dot(camera.forward).min() < near:
        fd = camera_xyz(camera, mesh.vertices)[:, 2][mesh.faces]
        straddle = np.flatnonzero((fd.min(axis=1) < near) & (fd.max(axis=1) >= near) & ~hidden)
        if len(straddle):
            world.append(iso_lines(mesh, straddle, fd[straddle], near).world)
    px = clip_project(camera, np.concatenate(world), near)
    w, h = float(camera.width), float(camera.height)
    rect = np.array([[[0, 0], [w, 0]], [[w, 0], [w, h]], [[w, h], [0, h]], [[0, h], [0, 0]]], dtype=np.float64)
    return np.concatenate([px, rect])


#: A free line end closer than this (pixels) to another line is a gap left by rounding.
GAP_PX = 1e-6


def arrangement(segments_px: np.ndarray, stats: dict[str, Any] | None = None) -> np.ndarray:
    """Node (S, 2, 2) pixel segments and polygonize them: (C,) object array of shapely
    Polygons, the bounded cells (non-overlapping, sharing their edges exactly).

    Floating-point noding first. Lines that should meet end to side (T-junctions) can miss
    each other by rounding, leaving a gap through which two labels would merge: if any free
    line end (a node of degree 1) lies within :data:`GAP_PX` of another line, or noding fails,
    the arrangement is redone with snap rounding on a :data:`GRID_PX` grid, which closes such
    gaps. (Free ends far from every line are open curves and do no harm.)"""
    import shapely

    keep = np.linalg.norm(segments_px[:, 1] - segments_px[:, 0], axis=1) > 0
    lines = shapely.linestrings(segments_px[keep])
    mode = "float"
    try:
        noded = shapely.get_parts(shapely.union_all(lines))
        clean = not _has_gap(noded)
    except shapely.errors.GEOSException:
        clean = False
    if not clean:
        mode = "snap"
        noded = shapely.get_parts(shapely.union_all(lines, grid_size=GRID_PX))
    polys = shapely.polygonize(noded)
    if stats is not None:
        stats["noding"] = mode
    cells = shapely.get_parts(polys)
    return cells[~shapely.is_empty(cells) & (shapely.area(cells) > 0)]


def _has_gap(noded: np.ndarray) -> bool:
    """Whether a free end of the noded lines (N,) lies within :data:`GAP_PX` of another line."""
    import shapely

    n = len(noded)
    ends = np.concatenate(
        [shapely.get_coordinates(shapely.get_point(noded, 0)), shapely.get_coordinates(shapely.get_point(noded, -1))]
    )
    owner = np.concatenate([np.arange(n), np.arange(n)])
    key = ends[:, 0] + 1j * ends[:, 1]  # exact: equal points have equal keys
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    free = np.flatnonzero(cnt[inv] == 1)
    if len(free) == 0:
        return False
    tree = shapely.STRtree(noded)
    qi, ti = tree.query(shapely.points(ends[free]), predicate="dwithin", distance=GAP_PX)
    return bool(np.any(ti != owner[free][qi]))


def _cell_rays(
    camera: Camera, occluder: Occluder, mesh: Mesh, pts: np.ndarray, near: float
) -> tuple[np.ndarray, np.ndarray]:
    """Rays from the near plane through pixel points (N, 2): ``(face (N,), hit point (N, 3))``."""
    o, d = camera.pixel_rays(pts)
    o = o + d * (near / np.maximum(d @ camera.forward, 1e-12))[:, None]
    far = np.full(len(o), 1e3 * mesh.scale + float(np.linalg.norm(camera.eye - occluder.centre)))
    face, t = occluder.intersect(o, d, far)
    hit = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    return face, hit


def regions(
    mesh: Mesh,
    camera: Camera,
    occluder: Occluder,
    light: np.ndarray,
    ramp: Ramp,
    *,
    smooth: bool = False,
    segments: IntersectionSegments | None = None,
    events: PierceEvents | None = None,
    shading: Shading = Shading(),
    timings: dict[str, float] | None = None,
) -> Regions:
    """The visible tone regions of ``mesh`` for ``camera`` (see the module docstring).

    ``occluder``: the mesh's Embree scene (:attr:`lineart.renderer.Renderer.occluder`); ``light``
    (3,) world direction towards the light; ``ramp``: thresholds, names, cel colours;
    ``smooth``: Gouraud-interpolated tones with iso-line boundaries; ``segments``: the mesh's
    intersection curves and their pierce ``events`` (:attr:`lineart.renderer.Renderer.intersections`),
    needed where surfaces pass through each other; ``timings``: seconds per sub-step are added (``tones_*``)."""
    import shapely

    clock = Clock(timings)
    L = np.asarray(light, dtype=np.float64)
    L = L / np.linalg.norm(L)
    front = front_facing(mesh, camera)
    side = np.where(front, 1.0, -1.0)  # two-sided: normals turned towards the viewer
    n_tones = ramp.n_tones
    mat = mesh.face_material.astype(np.int64)
    near = mesh.near_depth
    iso: list[IsoLines] = []
    if smooth:
        vdot = mesh.vertex_normals @ L
        corner = vdot[mesh.faces] * side[:, None]  # (F, 3) unclipped n.L at the corners
        key = mat
        hidden = _never_visible(mesh, camera, front)
        cand = np.flatnonzero(~hidden)
        cmin, cmax = corner[cand].min(axis=1), corner[cand].max(axis=1)
        for t in ramp.thresholds:
            sel = cand[(cmin < t) & (cmax >= t)]
            iso.append(iso_lines(mesh, sel, corner[sel], t))
        face_tone = None
    else:
        intensity = (mesh.face_normals @ L) * side
        face_tone = ramp.tone(intensity)
        key = mat * n_tones + face_tone
        corner = None
    segs = boundary_segments(mesh, camera, key, segments=segments, events=events, iso=iso, front=front, near=near)
    clock("tones_edges")
    stats: dict[str, Any] = {"boundary_segments": len(segs)}
    cells = arrangement(segs, stats)
    clock("tones_arrangement")
    pts = shapely.get_coordinates(shapely.point_on_surface(cells))
    face, hit = _cell_rays(camera, occluder, mesh, pts, near)
    ok = face >= 0
    label = np.full(len(cells), -1, dtype=np.int64)
    f = face[ok]
    if corner is not None:  # smooth
        tone = ramp.tone(_interpolate(mesh, f, hit[ok], corner[f]))
    else:
        assert face_tone is not None  # flat
        tone = face_tone[f]
    label[ok] = mat[f] * n_tones + tone
    clock("tones_rays")
    labels = np.unique(label[label >= 0])
    geoms = np.empty(len(labels), dtype=object)
    order = np.argsort(label, kind="stable")
    sl = label[order]
    starts = np.searchsorted(sl, labels, side="left")
    ends = np.searchsorted(sl, labels, side="right")
    for k, (a, b) in enumerate(zip(starts.tolist(), ends.tolist())):  # one per (material, tone)
        geoms[k] = _dissolve(cells[order[a:b]])
    if len(geoms) and SIMPLIFY_PX > 0 and hasattr(shapely, "coverage_simplify"):  # shapely >= 2.1
        geoms = shapely.coverage_simplify(geoms, SIMPLIFY_PX)
    geoms = shapely.normalize(geoms)
    clock("tones_merge")
    r_mat, r_tone = labels // n_tones, labels % n_tones
    by = np.lexsort((r_mat, r_tone))
    r_mat, r_tone, geoms = r_mat[by], r_tone[by], geoms[by]
    materials = mesh.materials
    fills = tuple(
        shading.fill(materials[m].color if m < len(materials) else (0.8, 0.8, 0.8), ramp.cel_colors[t])
        for m, t in zip(r_mat.tolist(), r_tone.tolist())
    )
    names = tuple(m.name for m in materials) or ("default",)
    stats.update(
        {
            "cells": len(cells),
            "regions": len(geoms),
            "polygons": int(shapely.get_num_geometries(geoms).sum()) if len(geoms) else 0,
            "vertices": int(shapely.get_num_coordinates(geoms).sum()) if len(geoms) else 0,
        }
    )
    return Regions(geoms, r_mat.astype(np.int64), r_tone.astype(np.int64), fills, ramp, names, stats)


def _interpolate(mesh: Mesh, faces: np.ndarray, points: np.ndarray, corner: np.ndarray) -> np.ndarray:
    """Linear interpolation of per-corner values (N, 3) at world ``points`` (N, 3) on ``faces``."""
    tri = mesh.vertices[mesh.faces[faces]]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    q = points - tri[:, 0]
    d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    q1, q2 = (q * e1).sum(1), (q * e2).sum(1)
    den = np.where(np.abs(d11 * d22 - d12 * d12) > 0, d11 * d22 - d12 * d12, 1.0)
    u = (d22 * q1 - d12 * q2) / den
    v = (d11 * q2 - d12 * q1) / den
    return (1.0 - u - v) * corner[:, 0] + u * corner[:, 1] + v * corner[:, 2]


__all__ = [
    "Ramp",
    "Shading",
    "Regions",
    "regions",
    "light_direction",
    "boundary_segments",
    "arrangement",
    "iso_lines",
    "IsoLines",
    "DEFAULT_LIGHT_CAMERA",
]
