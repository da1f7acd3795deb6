"""Clipping world segments to what a camera sees: the near plane and the image rectangle.

Two forms, one Liang-Barsky core: :func:`clip_to_view` returns the surviving parameters along
each segment (the line and curve visibility steps split and ray-cast pieces by parameter);
:func:`clip_project` returns the clipped pixel segments themselves, with unclipped ends kept bit
for bit (the tone regions' boundaries must meet exactly). Pixels follow the image convention of
``docs/camera.md`` (origin top left, y down); depths are camera-frame z, world units.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lineart.core.vectors import finite_rows

if TYPE_CHECKING:
    from lineart.core.camera import Camera


def lam_from_image(mu: np.ndarray, z0: np.ndarray, z1: np.ndarray, perspective: bool) -> np.ndarray:
    """Image parameter ``mu`` on a projected segment -> 3D parameter (depths ``z0``, ``z1``)."""
    if not perspective:
        return mu
    den = (1.0 - mu) * z1 + mu * z0
    return np.where(den > 0, mu * z0 / np.where(den > 0, den, 1.0), mu)


def liang_barsky(q0: np.ndarray, q1: np.ndarray, w: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Clip 2D segments q0->q1 (N, 2) to [0, w] x [0, h]: returns (mu0, mu1); empty if mu0 >= mu1."""
    d = q1 - q0
    mu0 = np.zeros(len(q0))
    mu1 = np.ones(len(q0))
    for p, qv in ((-d[:, 0], q0[:, 0]), (d[:, 0], w - q0[:, 0]), (-d[:, 1], q0[:, 1]), (d[:, 1], h - q0[:, 1])):
        par = p == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            r = qv / p
        mu0 = np.where(~par & (p < 0), np.maximum(mu0, r), mu0)
        mu1 = np.where(~par & (p > 0), np.minimum(mu1, r), mu1)
        outside = par & (qv < 0)
        mu1 = np.where(outside, -1.0, mu1)
    return mu0, mu1


def clip_to_view(
    camera: Camera, world: np.ndarray, near: float, ca: np.ndarray | None = None, cb: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip segments ``world`` (K, 2, 3) to the near plane (depth ``near``, world units) and to
    the image rectangle. Returns ``(index of the surviving segments (M,), parameters lo (M,),
    hi (M,))`` along each segment (0 at ``world[:, 0]``, perspective-correct). ``ca``, ``cb``:
    the ends' camera coordinates, if already known."""
    if ca is None:
        ca = camera.camera_coords(world[:, 0])
    if cb is None:
        cb = camera.camera_coords(world[:, 1])
    za, zb = ca[:, 2], cb[:, 2]
    dz = zb - za
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_near = (near - za) / dz
    lo = np.clip(np.where(za >= near, 0.0, np.where(dz > 0, lam_near, 2.0)), 0.0, 1.0)
    hi = np.clip(np.where(zb >= near, 1.0, np.where(dz < 0, lam_near, -1.0)), 0.0, 1.0)
    alive = hi > lo
    # Liang-Barsky on the projected, near-clipped segment
    c0 = ca + lo[:, None] * (cb - ca)
    c1 = ca + hi[:, None] * (cb - ca)
    q0, q1 = camera.project_camera(c0), camera.project_camera(c1)
    bad = ~(finite_rows(q0) & finite_rows(q1))
    q0[bad] = 0.0
    q1[bad] = 0.0
    alive &= ~bad
    mu0, mu1 = liang_barsky(q0, q1, float(camera.width), float(camera.height))
    alive &= mu1 > mu0
    persp = camera.perspective
    l0 = lo + lam_from_image(mu0, c0[:, 2], c1[:, 2], persp) * (hi - lo)
    l1 = lo + lam_from_image(mu1, c0[:, 2], c1[:, 2], persp) * (hi - lo)
    keep = np.flatnonzero(alive & (l1 > l0))
    return keep, l0[keep], l1[keep]


def camera_xyz(camera: Camera, points: np.ndarray) -> np.ndarray:
    """(N, 3) world points -> camera coordinates, elementwise (no matrix product, whose
    rounding may depend on the row's position): a point gives the same bits wherever it is."""
    d = np.asarray(points, dtype=np.float64) - camera.eye
    out = np.empty_like(d)
    for row, axis in enumerate((camera.right, camera.true_up, camera.forward)):
        out[:, row] = d[:, 0] * axis[0] + d[:, 1] * axis[1] + d[:, 2] * axis[2]
    return out


def clip_project(camera: Camera, world: np.ndarray, near: float) -> np.ndarray:
    """(S, 2, 3) world segments -> (S', 2, 2) pixel segments: clipped to depth >= ``near`` and
    to the image rectangle, empty ones dropped. Unclipped ends keep their exact projection, so
    segments sharing an end point still share it bit for bit."""
    if len(world) == 0:
        return np.zeros((0, 2, 2))
    c0 = camera_xyz(camera, world[:, 0])
    c1 = camera_xyz(camera, world[:, 1])
    z0, z1 = c0[:, 2], c1[:, 2]
    keep = (z0 >= near) | (z1 >= near)
    c0, c1, z0, z1 = c0[keep], c1[keep], z0[keep], z1[keep]
    dz = np.where(z1 != z0, z1 - z0, 1.0)
    lam = ((near - z0) / dz)[:, None]
    c0 = np.where((z0 < near)[:, None], c0 + lam * (c1 - c0), c0)
    c1 = np.where((z1 < near)[:, None], c0 + lam * (c1 - c0), c1)
    q0, q1 = camera.project_camera(c0), camera.project_camera(c1)
    w, h = float(camera.width), float(camera.height)
    d = q1 - q0
    mu0, mu1 = liang_barsky(q0, q1, w, h)
    ok = (mu1 > mu0) & finite_rows(q0) & finite_rows(q1)
    q0, q1, d, mu0, mu1 = q0[ok], q1[ok], d[ok], mu0[ok], mu1[ok]
    # clipped ends land exactly on the rectangle (clip), unclipped ones stay as projected
    a = np.where((mu0 > 0)[:, None], np.clip(q0 + mu0[:, None] * d, 0.0, [w, h]), q0)
    b = np.where((mu1 < 1)[:, None], np.clip(q0 + mu1[:, None] * d, 0.0, [w, h]), q1)
    return np.stack([a, b], axis=1)


__all__ = ["lam_from_image", "liang_barsky", "clip_to_view", "camera_xyz", "clip_project"]
