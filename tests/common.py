"""Helpers shared by the tests and tests/oracle_report.py: the shared meshes, the GL check, a
reference edge topology, a varied set of cameras."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"


def shared_meshes() -> list[str]:
    """Mesh file names relative to tests/data: *.ply, *.off, *.stl, *.glb and regr01/regr01.obj."""
    names = sorted(p.name for ext in ("ply", "off", "stl", "glb") for p in DATA.glob(f"*.{ext}"))
    if (DATA / "regr01" / "regr01.obj").exists():
        names.append("regr01/regr01.obj")
    return names


def require_gl() -> None:
    """Skip (fail with CI=true) unless pyvista can open an offscreen OpenGL context."""
    try:
        from lineart.inspect.preview import new_plotter

        new_plotter(8, 8).close()
    except Exception as exc:  # noqa: BLE001 - missing module or GL, reported as the reason
        msg = f"pyvista / OpenGL unavailable: {exc}"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)


def reference_topology(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``build_topology``'s arrays (edges, offsets, faces, forward, face_edges) of ``faces`` (F, 3),
    by numpy's stable lexsort of the exact (lo, hi) vertex pairs: an independent reference."""
    start = faces.reshape(-1).astype(np.int64)
    end = np.roll(faces, -1, axis=1).reshape(-1).astype(np.int64)
    lo, hi = np.minimum(start, end), np.maximum(start, end)
    order = np.lexsort((np.arange(len(lo)), hi, lo))
    key = np.stack([lo[order], hi[order]], axis=1)
    first = np.flatnonzero(np.concatenate([[True], (key[1:] != key[:-1]).any(axis=1)]))
    face_edges = np.empty(len(lo), dtype=np.int64)
    face_edges[order] = np.cumsum(np.isin(np.arange(len(lo)), first)) - 1
    return key[first], np.append(first, len(lo)), order // 3, (start < end)[order], face_edges.reshape(-1, 3)


def varied_cameras(mesh: Any) -> list[Any]:
    """Four cameras around a mesh: a perspective view, a close-up, an orthographic one and a
    rolled telephoto one (up not along z)."""
    from lineart.core.camera import Camera

    c = (mesh.bounds[0] + mesh.bounds[1]) / 2
    R = mesh.scale
    up = np.array([0.0, 0.0, 1.0])
    return [
        Camera(c + R * np.array([1.2, -1.5, 0.9]), c, up, 35.0, None, 800, 600),
        Camera(c + R * np.array([0.31, 0.42, 0.2]), c, up, 70.0, None, 1500, 900),
        Camera(c + R * np.array([-2.0, 0.7, 1.1]), c, up, None, 0.6 * R, 640, 480),
        Camera(c + R * np.array([0.0, 0.05, 3.0]), c, np.array([0.7, 0.7, 0.1]), 20.0, None, 300, 300),
    ]
