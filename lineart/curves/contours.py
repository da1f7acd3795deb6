"""Lines of the smooth surface a mesh stands for: smooth contours, suggestive contours and the
light terminator, each with a visibility of its own. :func:`curve_lines` runs the steps:

1. the smooth surface: normals interpolated per smooth vertex, curvature
   (:mod:`lineart.curves.surface`);
2. the curves as zero sets of per-corner fields, one segment per crossed face, with node ids
   that :func:`lineart.lines.chains.join` chains exactly (:mod:`lineart.curves.zerosets`);
3. their visibility: cusps, cuts at occluding lines, a majority of rays per piece
   (:mod:`lineart.curves.visibility`);
4. with smooth contours, the mesh outline kept where no smooth contour is, hand-over bridges
   and ticks (:mod:`lineart.curves.outline`);
5. the visible pieces chained into the drawing's paths (pixels).

Silhouettes that are also creases (or material lines) keep that role: they are drawn in the
crease layer except where the sharp contour runs along them (drawn once, as contour).
:class:`lineart.curves.options.CurveOptions` says which curves a drawing gets.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from lineart.core.camera import Camera
from lineart.core.clipping import clip_to_view
from lineart.core.pathops import path_lengths, select_paths
from lineart.core.paths import Paths
from lineart.core.tolerances import COVER_PX
from lineart.curves.outline import (
    FILL_STEP_PX,
    FILL_YIELD_PX,
    _alongside,
    _gap_fill,
    _handover_bridges,
    _split_keep,
    _subtract_edge_intervals,
    _ticks,
)
from lineart.curves.surface import SMOOTH_DEG, smooth_surface
from lineart.curves.visibility import CONTOUR_RING, SHARP_RING, SURFACE_RING, CurvePieces, resolve_curves
from lineart.curves.zerosets import contour_segments, suggestive_segments, terminator_segments
from lineart.lines.chains import join, merge_collinear
from lineart.lines.edges import DRAWN_TYPES, OCCLUDING_TYPES, EdgeType, primary_layer
from lineart.mesh.model import Mesh
from lineart.options import DEFAULTS

if TYPE_CHECKING:
    from lineart.lines.visibility import Candidates, Occluder, Pieces

#: Visible suggestive-contour chains shorter than this (pixels) are dropped.
SUGGESTIVE_MIN_PX = 6.0
#: Hairpin spikes of the contour shorter than this (pixels) are removed (by the renderer).
SPIKE_PX = COVER_PX


# ---------------------------------------------------------------------------------- drawing
def _splitters(camera: Camera, cands: Candidates, replaced: np.ndarray, near: float) -> np.ndarray:
    """(M, 2, 2) images of the occluding mesh lines (borders, non-manifold edges, silhouettes not
    replaced by smooth contours, intersection curves), near-clipped."""
    occ = ((cands.types & int(OCCLUDING_TYPES | EdgeType.INTERSECTION)) != 0) & ~replaced
    w = cands.world[occ]
    if len(w) == 0:
        return np.zeros((0, 2, 2))
    keep, lo, hi = clip_to_view(camera, w, near)
    w = w[keep]
    d = w[:, 1] - w[:, 0]
    a = camera.project(w[:, 0] + lo[:, None] * d)[0]
    b = camera.project(w[:, 0] + hi[:, None] * d)[0]
    return np.stack([a, b], axis=1)


def _next_id(strokes: Pieces, at_least: int) -> int:
    """The first node id above every node of ``strokes`` and not below ``at_least``."""
    return max(int(at_least), int(strokes.nodes.max()) + 1 if len(strokes) else 0)


def _pieces_to_strokes(p: CurvePieces, types: int, layer: int) -> Pieces:
    from lineart.lines.visibility import Pieces

    n = len(p)
    return Pieces(
        source=np.full(n, -1, dtype=np.int64),
        edge=np.full(n, -1, dtype=np.int64),
        types=np.full(n, types, dtype=np.uint8),
        layer=np.full(n, layer, dtype=np.int8),
        lam=np.tile(np.array([[0.0, 1.0]]), (n, 1)),
        world=p.world,
        px=p.px,
        qi=p.qi.astype(np.int16),
        nodes=p.nodes,
    )


def _paths(p: CurvePieces, min_px: float = 0.0, hidden_qi: int | bool = False) -> Paths:
    """Visible pieces chained into polylines; chains shorter than ``min_px`` (pixels) dropped.
    ``hidden_qi``: the hidden pieces instead (True: all; N: those behind at most N surfaces)."""
    if hidden_qi is False:
        vis = p.qi == 0
    else:
        vis = (p.qi >= 1) & (True if hidden_qi is True else p.qi <= int(hidden_qi))
    paths = join(p.nodes[vis], p.px[vis])
    if min_px > 0 and len(paths):
        keep = path_lengths(paths) >= min_px
        if not keep.all():
            paths = select_paths(paths, keep)
    return merge_collinear(paths)


def curve_lines(
    mesh: Mesh,
    camera: Camera,
    occluder: Occluder,
    strokes: Pieces,
    cands: Candidates,
    *,
    smooth: bool = False,
    suggestive: float | None = None,
    terminator: Sequence[float] | None = None,
    light: np.ndarray | None = None,
    max_qi: int = 0,
    hidden: bool = False,
    smooth_deg: float = SMOOTH_DEG,
    crease_deg: float = DEFAULTS.crease_deg,
    timings: dict[str, float] | None = None,
) -> tuple[Pieces, dict[str, Paths], dict[str, int]]:
    """Add the smooth-surface curves to a drawing's pieces.

    ``strokes`` and ``cands``: the mesh lines as :func:`lineart.lines.visibility.resolve` decided them
    and the candidates they came from. ``smooth``: smooth contours (and the contour along sharp
    edges) replace the mesh silhouettes and folds of manifold edges; they become pieces of the
    first line layer (named ``contour`` by the renderer), with the mesh outline kept
    where no smooth contour is near, bridged and cleaned (module docstring, steps 4-5).
    ``suggestive``: the threshold ``t`` of suggestive contours (None: none); ``terminator``: the
    ``n . L`` levels (None: none) for the world ``light`` direction (3,). ``max_qi``, ``hidden``
    as for :func:`lineart.lines.visibility.resolve`; ``crease_deg`` for the per-pixel test of the sharp
    contour. Returns the strokes, the extra line layers' paths by name (``terminator``, ``suggestive``
    in draw order, and with ``hidden`` the ``hidden`` paths of their hidden pieces) and counts."""
    import time

    from lineart.lines.visibility import Pieces

    clock = time.perf_counter()
    surf = smooth_surface(mesh, smooth_deg)
    stats: dict[str, int] = {}
    sil_fold = int(EdgeType.SILHOUETTE | EdgeType.FOLD)
    other = int(DRAWN_TYPES) & ~sil_fold  # a silhouette's other roles (crease, material...)
    replaced = np.zeros(len(cands), dtype=bool)  # the silhouette role goes to the smooth contour
    if smooth:
        is_edge = cands.edge >= 0
        ce = cands.edge[is_edge]
        pairs = mesh.edge_pairs
        replaced[is_edge] = (pairs.f1[ce] >= 0) & pairs.consistent[ce] & (mesh.edge_valence[ce] == 2)
        replaced &= (cands.types & sil_fold) != 0
    # replaced candidates with another drawn type (a crease that is also a silhouette) stay in
    # that type's layer; the rest are dropped (and may come back where no smooth contour is)
    other_role = replaced & ((cands.types & other) != 0)
    near = mesh.near_depth
    mesh_split = _splitters(camera, cands, replaced, near)
    base = int(strokes.nodes.max()) + 1 if len(strokes) else 0
    splitters = mesh_split
    c_segs = None
    if smooth:
        c_segs, c_sign = contour_segments(mesh, camera, surf)
        kc, lo, hi = clip_to_view(camera, c_segs.world, near)
        w = c_segs.world[kc]
        d = w[:, 1] - w[:, 0]
        cpx = (
            np.stack(
                [camera.project(w[:, 0] + lo[:, None] * d)[0], camera.project(w[:, 0] + hi[:, None] * d)[0]], axis=1
            )
            if len(kc)
            else np.zeros((0, 2, 2))
        )
        self_row = np.full(len(c_segs), -1, dtype=np.int64)
        self_row[kc] = len(mesh_split) + np.arange(len(kc))
        splitters = np.concatenate([mesh_split, cpx])
        on_edge = c_segs.edge[:, 0] == c_segs.edge[:, 1]  # the sharp contour's segments
        ring = np.where(on_edge, SHARP_RING, CONTOUR_RING)
        pieces = resolve_curves(
            mesh,
            camera,
            occluder,
            c_segs,
            ring=ring,
            splitters=splitters,
            splitter_self=self_row,
            sign=c_sign,
            max_qi=max_qi,
            hidden=hidden,
            node_base=base,
            clipped=(kc, lo, hi),
        )
        src = np.maximum(strokes.source, 0)
        is_replaced = replaced[src] & (strokes.source >= 0)
        relayer = is_replaced & other_role[src]
        kept = strokes.select(~is_replaced)
        cs = _pieces_to_strokes(pieces, int(EdgeType.SILHOUETTE), 0)
        free_id = max(base, int(pieces.nodes.max()) + 1 if len(pieces) else 0)
        # the sharp contour lies on mesh edges: the per-pixel test applies as to mesh lines
        sharp = on_edge[pieces.seg]
        if sharp.any():
            from lineart.lines.perceptual import perceptible

            tested = perceptible(mesh, camera, occluder, cs.select(sharp), crease_deg, node_base=free_id)
            cs = Pieces.concatenate([cs.select(~sharp), tested])
            free_id = _next_id(cs, free_id)
        # replaced silhouettes that are creases (or material lines) too: without the stretches
        # of sharp contour on them; where no smooth contour is near they stay outline (as the
        # replaced plain silhouettes do), elsewhere they are drawn in their other layer
        sharp_edge, sharp_lam = c_segs.edge[on_edge, 0], c_segs.lam[on_edge]
        cut_ids = free_id  # ends cut from here on are new
        both = _subtract_edge_intervals(camera, strokes.select(relayer), sharp_edge, sharp_lam, free_id)
        free_id = _next_id(both, free_id)
        filled = _gap_fill(camera, Pieces.concatenate([strokes.select(is_replaced & ~relayer), both]), cs, free_id)
        free_id = _next_id(filled, free_id)
        back = (filled.source >= 0) & other_role[np.maximum(filled.source, 0)]
        moved = _subtract_edge_intervals(camera, both, filled.edge[back], np.sort(filled.lam[back], axis=1), free_id)
        free_id = _next_id(moved, free_id)
        moved.types[:] &= ~np.uint8(sil_fold)
        moved.layer[:] = primary_layer(moved.types)
        if len(filled):
            # where the mesh outline comes back, a smooth contour running alongside it yields
            yielded = _split_keep(camera, cs, lambda m: _alongside(m, filled.px, FILL_YIELD_PX), free_id, FILL_STEP_PX)
            cs = Pieces.concatenate([yielded, cs.select(cs.qi != 0)])
        strokes = Pieces.concatenate([kept, moved, cs, filled])
        bridges = _handover_bridges(strokes, camera)
        strokes = Pieces.concatenate([strokes, bridges])
        tick = _ticks(strokes)
        # what the sharp contour leaves of a crease (or material line) may be a stub at its end
        cut = np.zeros(len(strokes), dtype=bool)
        cut[len(kept) : len(kept) + len(moved)] = (moved.nodes >= cut_ids).any(axis=1)
        for layer in np.unique(moved.layer).tolist():
            tick |= _ticks(strokes, int(layer), cut)
        strokes = strokes.select(~tick)
        stats["handover_bridges"] = len(bridges)
        stats["dropped_ticks"] = int(tick.sum())
        stats["filled_silhouettes"] = len(filled)
        stats["contour_segments"] = len(c_segs)
        stats["replaced_silhouettes"] = int(replaced.sum())
        base = int(strokes.nodes.max()) + 1 if len(strokes) else base
    layers: dict[str, Paths] = {}  # the curve layers' paths, in drawing order
    hidden_parts: list[Paths] = []
    if terminator is not None:
        levels = [float(t) for t in terminator]
        assert light is not None, "terminator levels need the light direction"
        t_segs = terminator_segments(mesh, camera, surf, light, levels, hidden=hidden)
        tp = resolve_curves(
            mesh,
            camera,
            occluder,
            t_segs,
            ring=SURFACE_RING,
            splitters=splitters,
            node_base=0,
            max_qi=max_qi,
            hidden=hidden,
        )
        layers["terminator"] = _paths(tp)
        hidden_parts.append(_paths(tp, hidden_qi=max_qi or True))
        stats["terminator_segments"] = len(t_segs)
    if suggestive is not None:
        s_segs = suggestive_segments(mesh, camera, surf, float(suggestive))
        sp = resolve_curves(
            mesh,
            camera,
            occluder,
            s_segs,
            ring=SURFACE_RING,
            splitters=splitters,
            node_base=0,
            max_qi=max_qi,
            hidden=hidden,
        )
        layers["suggestive"] = _paths(sp, SUGGESTIVE_MIN_PX)
        hidden_parts.append(_paths(sp, SUGGESTIVE_MIN_PX, hidden_qi=max_qi or True))
        stats["suggestive_segments"] = len(s_segs)
    if hidden:  # merged into the drawing's hidden layer by the renderer
        layers["hidden"] = Paths.concatenate(hidden_parts)
    if timings is not None:
        timings["curves"] = timings.get("curves", 0.0) + time.perf_counter() - clock
    return strokes, layers, stats


__all__ = ["curve_lines", "SUGGESTIVE_MIN_PX", "SPIKE_PX"]
