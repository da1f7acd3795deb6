"""Generate the benchmark meshes into ``bench/data/`` (deterministic, seeded, on demand).

Two families cover the two hard cases of the pipeline:

* **bumpy spheres** (silhouette-heavy): a trimesh icosphere whose vertices are pushed along
  their radius by a smooth sum of sinusoids, so that the silhouette from any view folds into
  many loops. An icosphere of subdivision ``s`` has ``20 * 4**s`` faces: 5, 6, 7 and 8 give
  20,480, 81,920, 327,680 and 1,310,720 faces (the ``10k``, ``100k``, ``300k`` and ``1m``
  size classes); 9 and 10 give 5,242,880 and 20,971,520 (``5m`` and ``20m``, built on request).
* **a CAD-like part** (crease-heavy): a plate carrying a grid of cells, each a pedestal box, a
  cylindrical boss, a washer (annulus) and four ribs, slightly rotated at random and simply
  concatenated (no booleans, so the solids interpenetrate: edges pierce faces). About 100k faces,
  almost every edge of the boxes and the cylinder caps is a crease.

* **soups** of the same spheres: binary STL, which stores every triangle with its own three
  corners, so lineart has to weld every vertex back (size classes ``100k-stl`` to ``5m-stl``).

Every other mesh is written as binary PLY. Run ``python bench/make_meshes.py`` (``--force`` to
rebuild, ``--list`` to see the names). The benchmark scripts call :func:`ensure_in_subprocess`,
which builds missing meshes in a child process: trimesh and the mesh arrays then never enter
the benchmark parent, whose memory would otherwise leak into its children's ``ru_maxrss``
(Linux carries the parent's peak over into a child across ``fork``/``exec``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy and trimesh are imported where meshes are built, not on import
    import trimesh

#: Where the meshes go (gitignored).
DATA_DIR = Path(__file__).resolve().parent / "data"

#: One seed for everything random here (phases, rotations, sizes).
SEED = 20261213


def bumpy_sphere(subdivisions: int, seed: int = SEED) -> trimesh.Trimesh:
    """An icosphere of ``subdivisions`` with smooth radial bumps.

    Each unit vertex ``p = (x, y, z)`` moves to ``r(p) * p`` with ::

        r = 1 + 0.08 sin(7x + a) sin(9y + b) sin(8z + c)
              + 0.05 sin(5x + 11y - 4z + d)
              + 0.03 sin(17x + e) sin(15y + f) sin(19z + g)

    (phases ``a..g`` drawn from ``seed``). The slopes of these terms add up to about one, so
    near the limb the surface folds over itself from every direction: the silhouette splits
    into many loops and many of its pieces hide each other.
    """
    import numpy as np
    import trimesh

    rng = np.random.default_rng(seed)
    ph = rng.uniform(0.0, 2.0 * np.pi, size=7)
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    p = np.asarray(sphere.vertices, dtype=np.float64)
    p = p / np.linalg.norm(p, axis=1, keepdims=True)
    x, y, z = p.T
    r = (
        1.0
        + 0.08 * np.sin(7 * x + ph[0]) * np.sin(9 * y + ph[1]) * np.sin(8 * z + ph[2])
        + 0.05 * np.sin(5 * x + 11 * y - 4 * z + ph[3])
        + 0.03 * np.sin(17 * x + ph[4]) * np.sin(15 * y + ph[5]) * np.sin(19 * z + ph[6])
    )
    return trimesh.Trimesh(vertices=p * r[:, None], faces=np.asarray(sphere.faces), process=False)


def _placed(mesh: trimesh.Trimesh, rotation_z: float, translation: Iterable[float]) -> trimesh.Trimesh:
    """``mesh`` rotated about z by ``rotation_z`` radians, then translated."""
    import numpy as np
    import trimesh

    T = trimesh.transformations.rotation_matrix(rotation_z, [0.0, 0.0, 1.0])
    T[:3, 3] = np.asarray(list(translation), dtype=np.float64)
    out = mesh.copy()
    out.apply_transform(T)
    return out


def cad_part(target_faces: int = 100_000, sections: int = 48, seed: int = SEED) -> trimesh.Trimesh:
    """A crease-heavy CAD-like mesh of about ``target_faces`` faces (see module docstring).

    Cells are laid on a square grid over a base plate; each cell (a pedestal box, a boss
    cylinder of ``sections`` sides sunk into the pedestal, a washer around the boss and four
    ribs) gets a random rotation about z and random proportions from ``seed``.
    """
    import numpy as np
    import trimesh

    rng = np.random.default_rng(seed)
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    cyl = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=sections)
    ring = trimesh.creation.annulus(r_min=0.7, r_max=1.0, height=1.0, sections=sections)
    per_cell = len(box.faces) * 5 + len(cyl.faces) + len(ring.faces)
    n = max(1, int(round(np.sqrt(max(target_faces - len(box.faces), per_cell) / per_cell))))
    pitch = 1.0
    parts: list[trimesh.Trimesh] = []
    half = n * pitch / 2.0
    plate = box.copy()
    plate.apply_scale((n * pitch + 0.2, n * pitch + 0.2, 0.1))
    plate.apply_translation((0.0, 0.0, -0.05))
    parts.append(plate)
    for i in range(n):
        for j in range(n):
            cx, cy = -half + (i + 0.5) * pitch, -half + (j + 0.5) * pitch
            angle = rng.uniform(-0.35, 0.35)
            ped_w, ped_h = rng.uniform(0.55, 0.8), rng.uniform(0.15, 0.35)
            boss_r, boss_h = rng.uniform(0.12, 0.2), rng.uniform(0.2, 0.5)
            pedestal = box.copy()
            pedestal.apply_scale((ped_w, ped_w * rng.uniform(0.7, 1.0), ped_h))
            parts.append(_placed(pedestal, angle, (cx, cy, ped_h / 2.0 - 0.01)))
            boss = cyl.copy()
            boss.apply_scale((boss_r, boss_r, boss_h))
            parts.append(_placed(boss, angle, (cx, cy, ped_h + boss_h / 2.0 - 0.02)))
            washer = ring.copy()
            washer.apply_scale((boss_r * 1.6, boss_r * 1.6, 0.04))
            parts.append(_placed(washer, angle, (cx, cy, ped_h + 0.015)))
            for k in range(4):  # ribs from the boss to the pedestal edges
                a = angle + k * np.pi / 2.0
                rib = box.copy()
                length = ped_w / 2.0 - boss_r
                rib.apply_scale((length, 0.03, boss_h * 0.6))
                d = boss_r + length / 2.0 - 0.01
                parts.append(_placed(rib, a, (cx + d * np.cos(a), cy + d * np.sin(a), ped_h + boss_h * 0.3 - 0.01)))
    out = trimesh.util.concatenate(parts)
    assert isinstance(out, trimesh.Trimesh)
    return out


@dataclass(frozen=True)
class MeshSpec:
    """A benchmark mesh: file name, size class (``10k``/``100k``/``1m``), kind, builder."""

    name: str
    size: str
    kind: str
    build: Callable[[], trimesh.Trimesh]

    @property
    def path(self) -> Path:
        return DATA_DIR / self.name


#: Every benchmark mesh, smallest first.
MESHES: tuple[MeshSpec, ...] = (
    MeshSpec("bumpy_sphere_20k.ply", "10k", "silhouette-heavy", lambda: bumpy_sphere(5)),
    MeshSpec("bumpy_sphere_80k.ply", "100k", "silhouette-heavy", lambda: bumpy_sphere(6)),
    MeshSpec("cad_100k.ply", "100k", "crease-heavy", lambda: cad_part(100_000)),
    MeshSpec("bumpy_sphere_330k.ply", "300k", "silhouette-heavy", lambda: bumpy_sphere(7)),
    MeshSpec("bumpy_sphere_1m.ply", "1m", "silhouette-heavy", lambda: bumpy_sphere(8)),
    MeshSpec("bumpy_sphere_5m.ply", "5m", "silhouette-heavy", lambda: bumpy_sphere(9)),
    MeshSpec("bumpy_sphere_20m.ply", "20m", "silhouette-heavy", lambda: bumpy_sphere(10)),
    MeshSpec("bumpy_sphere_80k.stl", "100k-stl", "soup (STL)", lambda: bumpy_sphere(6)),
    MeshSpec("bumpy_sphere_330k.stl", "300k-stl", "soup (STL)", lambda: bumpy_sphere(7)),
    MeshSpec("bumpy_sphere_1m.stl", "1m-stl", "soup (STL)", lambda: bumpy_sphere(8)),
    MeshSpec("bumpy_sphere_5m.stl", "5m-stl", "soup (STL)", lambda: bumpy_sphere(9)),
)


#: Size classes built only when asked for by name (minutes and gigabytes to build, or soups).
BIG_SIZES = ("5m", "20m", "100k-stl", "300k-stl", "1m-stl", "5m-stl")


def spec(name: str) -> MeshSpec:
    """The :class:`MeshSpec` called ``name`` (``.ply`` may be left out)."""
    for s in MESHES:
        if name in (s.name, s.name.removesuffix(".ply")):
            return s
    raise KeyError(f"unknown benchmark mesh {name!r}; known: {', '.join(s.name for s in MESHES)}")


def select(sizes: Iterable[str]) -> list[MeshSpec]:
    """The meshes of the given size classes (``10k``, ``100k``, ``300k``, ``1m``) or names."""
    out: list[MeshSpec] = []
    for item in sizes:
        item = item.strip().lower()
        if not item:
            continue
        found = [s for s in MESHES if s.size == item] or [spec(item)]
        out.extend(s for s in found if s not in out)
    return out


def ensure(specs: Iterable[MeshSpec], force: bool = False, verbose: bool = True) -> list[Path]:
    """Write the meshes of ``specs`` that are missing (all of them with ``force``)."""
    DATA_DIR.mkdir(parents=True, exist_ok=True)
    paths = []
    for s in specs:
        if force or not s.path.exists():
            t = time.perf_counter()
            mesh = s.build()
            kind = s.path.suffix.lstrip(".")
            tmp = s.path.with_suffix(f".{kind}.tmp")
            if kind == "stl":
                mesh.export(str(tmp), file_type="stl")  # binary STL: three corners per triangle
            else:
                mesh.export(str(tmp), file_type="ply", encoding="binary")
            tmp.replace(s.path)
            if verbose:
                print(
                    f"wrote {s.path} ({len(mesh.faces):,} faces, {s.path.stat().st_size / 1e6:.1f} MB, "
                    f"{time.perf_counter() - t:.1f} s)",
                    file=sys.stderr,
                )
        paths.append(s.path)
    return paths


def ensure_in_subprocess(specs: Iterable[MeshSpec]) -> list[Path]:
    """:func:`ensure` run in a child Python process (see the module docstring)."""
    specs = list(specs)
    missing = [s.name for s in specs if not s.path.exists()]
    if missing:
        subprocess.run([sys.executable, str(Path(__file__).resolve()), *missing], check=True)
    return [s.path for s in specs]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument(
        "meshes",
        nargs="*",
        help="size classes (10k, 100k, 300k, 1m, 5m, 20m) or mesh names (default: all but 5m and 20m)",
    )
    p.add_argument("--force", action="store_true", help="rebuild even if the file exists")
    p.add_argument("--list", action="store_true", help="list the meshes and exit")
    args = p.parse_args(argv)
    if args.list:
        for s in MESHES:
            print(f"{s.name:24s} {s.size:5s} {s.kind:17s} {'present' if s.path.exists() else 'missing'}")
        return 0
    specs = select(args.meshes) if args.meshes else [s for s in MESHES if s.size not in BIG_SIZES]
    ensure(specs, force=args.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
