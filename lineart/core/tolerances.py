"""Tolerances shared by several stages, each defined once (what it means and its unit).

A *pixel footprint* is the world size of one pixel at a given depth
(:meth:`lineart.core.camera.Camera.footprint`); tolerances in footprints follow the resolution
of the drawing, tolerances in pixels are image distances (``docs/camera.md``).
"""

from __future__ import annotations

#: Depth jump that shows as a line, in pixel footprints: the surfaces on the two sides of an
#: image point one pixel apart are discontinuous when each side's hit lies farther than this
#: from the other side's plane. The per-pixel reference uses it (its depth-edge threshold), and
#: so do the per-pixel test of visible lines (:mod:`lineart.lines.perceptual`) and the fold test
#: of the line classification.
DEPTH_JUMP_FOOTPRINTS = 6.0

#: Normals closer than this (degrees) belong to coplanar surfaces: overlapping coplanar copies
#: show no line between them (per-pixel test and reference alike).
COPLANAR_DEG = 0.8

#: Image distance (pixels) within which a line covers another: the per-pixel reference's
#: tolerance for a drawn line. Mesh silhouettes farther than this from every smooth contour are
#: kept, and hairpin spikes of the contour shorter than this are removed.
COVER_PX = 1.5

#: Ray hits this many pixel footprints (or less) in front of a point lying on the surface are
#: grazing hits of its own neighbourhood and ignored (edge and curve visibility).
GRAZE_FOOTPRINTS = 2.0

#: A face whose image is thinner than this (pixels) across is seen edge-on: a ray meeting it runs
#: in its plane, and it adds no sheet to the quantitative invisibility (edge and curve QI).
EDGE_ON_PX = 1e-3


__all__ = ["DEPTH_JUMP_FOOTPRINTS", "COPLANAR_DEG", "COVER_PX", "GRAZE_FOOTPRINTS", "EDGE_ON_PX"]
