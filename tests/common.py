"""Helpers shared by the tests and tests/oracle_report.py: the shared meshes, the GL check."""

from __future__ import annotations

import os
from pathlib import Path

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
