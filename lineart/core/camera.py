"""The camera: the pinhole (or orthographic) model and pixel convention of ``docs/camera.md``.

Conventions (all of them from ``docs/camera.md``):

* world units for ``eye``, ``target`` and ``ortho_height``; degrees for ``fov_deg``;
* ``f = normalize(target - eye)``, ``r = normalize(f x up)``, ``u = r x f``;
  a point ``p`` has camera coordinates ``x = d.r``, ``y = d.u``, ``z = d.f`` with ``d = p - eye``
  (``z`` is the depth, positive in front of the camera);
* image pixels: origin at the top-left corner of the top-left pixel, x to the right,
  y downward, pixel ``(i, j)`` covers ``[i, i+1) x [j, j+1)``;
* perspective: ``px = W/2 + s x / z``, ``py = H/2 - s y / z`` with ``s = (H/2) / tan(fov/2)``;
  orthographic: ``px = W/2 + s x``, ``py = H/2 - s y`` with ``s = H / ortho_height``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.errors import CameraError
from lineart.core.vectors import row_norm

#: Named views for a +Z-up world: (eye direction from the target, image up).
NAMED_VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "front": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "back": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "left": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "right": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "top": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "bottom": ((0.0, 0.0, -1.0), (0.0, -1.0, 0.0)),
    "iso": ((1.0, -1.0, 1.0), (0.0, 0.0, 1.0)),
}

#: Default field of view of named views, degrees (vertical, full angle).
DEFAULT_FOV_DEG = 30.0
#: Default image size of named views, pixels.
DEFAULT_SIZE = (1024, 1024)
#: Largest camera coordinate magnitude accepted (world units; squares of larger ones overflow).
MAX_COORDINATE = 1e100
#: Framing margin: the bounding sphere leaves this fraction of the shorter side free on each side.
FRAME_MARGIN = 0.05

_UP_AXES = {
    "x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def up_axis_rotation(up_axis: str) -> np.ndarray:
    """(3, 3) float: maps a vector of the +Z-up frame into a world whose up is ``up_axis``.

    ``up_axis`` is one of ``x, y, z, -x, -y, -z``. For ``y`` this is ``(x, y, z) -> (x, z, -y)``
    as ``docs/camera.md`` prescribes; the other axes are the analogous proper rotations.
    """
    key = up_axis.strip().lower()
    if key not in _UP_AXES:
        raise CameraError(f"unknown up axis {up_axis!r}: use one of x, y, z, -x, -y, -z")
    if key == "z":
        return np.eye(3)
    if key == "-z":
        return np.diag([1.0, -1.0, -1.0])
    if key == "y":  # (x, y, z) -> (x, z, -y)
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    if key == "-y":  # (x, y, z) -> (x, -z, y)
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    if key == "x":  # (x, y, z) -> (z, x, y): Z-up becomes X-up, right-handed
        return np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    # "-x": (x, y, z) -> (-z, y, x)
    return np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def _vec3(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise CameraError(f"camera {name} must be three numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise CameraError(f"camera {name} must be three finite numbers, got {value!r}")
    return arr


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Camera:
    """A validated camera (``docs/camera.md``). Exactly one of ``fov_deg`` / ``ortho_height`` is set.

    Attributes: ``eye``, ``target``, ``up`` as (3,) float64 world vectors; ``fov_deg`` the full
    vertical field of view in degrees (perspective) or ``ortho_height`` the world height of the
    image (orthographic); ``width``, ``height`` the image size in pixels.
    """

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_deg: float | None
    ortho_height: float | None
    width: int
    height: int

    def __post_init__(self) -> None:
        eye = _vec3(self.eye, "eye")
        target = _vec3(self.target, "target")
        up = _vec3(self.up, "up")
        for name, arr in (("eye", eye), ("target", target), ("up", up)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        scale = max(1.0, float(np.abs(eye).max()), float(np.abs(target).max()))
        if scale > MAX_COORDINATE:  # squares would overflow: every norm below would be inf
            raise CameraError(f"camera eye and target must lie within {MAX_COORDINATE:g} of the origin")
        view = target - eye
        if np.linalg.norm(view) <= 1e-12 * scale:
            raise CameraError("camera eye equals its target: there is no view direction")
        f = view / np.linalg.norm(view)
        if np.linalg.norm(up) == 0.0:
            raise CameraError("camera up vector is zero")
        if np.linalg.norm(np.cross(f, up / np.linalg.norm(up))) < 1e-9:
            raise CameraError("camera up vector is parallel to the view direction")
        if (self.fov_deg is None) == (self.ortho_height is None):
            raise CameraError("camera needs exactly one of fov_deg (perspective) and ortho_height (orthographic)")
        if self.fov_deg is not None:
            fov = float(self.fov_deg)
            if not (math.isfinite(fov) and 0.0 < fov < 180.0):
                raise CameraError(f"camera fov_deg must be between 0 and 180 degrees (exclusive), got {self.fov_deg}")
            object.__setattr__(self, "fov_deg", fov)
        else:
            oh = float(self.ortho_height)  # type: ignore[arg-type]
            if not (math.isfinite(oh) and oh > 0.0):
                raise CameraError(f"camera ortho_height must be a positive number, got {self.ortho_height}")
            object.__setattr__(self, "ortho_height", oh)
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not float(value).is_integer() or int(value) <= 0 or int(value) > 1 << 16:
                raise CameraError(
                    f"image {name} must be a positive whole number of pixels (at most 65536), got {value}"
                )
            object.__setattr__(self, name, int(value))

    # ----------------------------------------------------------------- frame
    @property
    def perspective(self) -> bool:
        """True for a perspective camera, False for orthographic."""
        return self.fov_deg is not None

    # The frame is computed once per camera (eye, target and up are read-only) and returned as
    # read-only arrays: the per-view stages ask for it hundreds of times.
    @cached_property
    def forward(self) -> np.ndarray:
        """(3,) unit view direction ``f``."""
        v = self.target - self.eye
        return _frozen(v / np.linalg.norm(v))

    @cached_property
    def right(self) -> np.ndarray:
        """(3,) unit image-right vector ``r = normalize(f x up)``."""
        r = np.cross(self.forward, self.up)
        return _frozen(r / np.linalg.norm(r))

    @cached_property
    def true_up(self) -> np.ndarray:
        """(3,) unit image-up vector ``u = r x f``."""
        return _frozen(np.cross(self.right, self.forward))

    @cached_property
    def scale(self) -> float:
        """``s`` of ``docs/camera.md``: pixels per unit of ``x/z`` (perspective) or per world unit (ortho)."""
        if self.fov_deg is not None:
            return (self.height / 2.0) / math.tan(math.radians(self.fov_deg) / 2.0)
        return self.height / float(self.ortho_height)  # type: ignore[arg-type]

    @cached_property
    def rotation(self) -> np.ndarray:
        """(3, 3) world-to-camera rotation; rows are ``r``, ``u``, ``f``."""
        return _frozen(np.stack([self.right, self.true_up, self.forward]))

    def camera_coords(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) camera coordinates ``(x, y, z)``, z = depth.

        The numbers of ``np.einsum("ij,kj->ik", points - eye, rotation)`` (einsum, not ``@``: BLAS
        threads on skinny (N, 3) products are slow and erratic here), computed by columns where
        :func:`_columns_match_einsum` found einsum's rounding on this machine (the array is then
        column-major: each column contiguous)."""
        points = np.asarray(points, dtype=np.float64)
        if not _columns_match_einsum():
            return np.einsum("ij,kj->ik", points - self.eye, self.rotation)
        d = _offsets(points, self.eye)
        out = np.empty((3, len(points)))
        t = np.empty(len(points))
        for k in range(3):
            _rotated(d, self.rotation[k], out[k], t)
        return out.T

    def depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) the depth ``z`` of (N, 3) world points: ``camera_coords(points)[:, 2]``, bit for bit,
        without the other two coordinates."""
        points = np.asarray(points, dtype=np.float64)
        if not _columns_match_einsum():
            return self.camera_coords(points)[:, 2]
        out = np.empty(len(points))
        return _rotated(_offsets(points, self.eye), self.rotation[2], out, np.empty(len(points)))

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) world points. Returns ``(px (N, 2) float64 pixels, depth (N,) float64)``.

        Points with ``depth <= 0`` (perspective) get non-finite or meaningless pixels: callers clip
        at the near plane first.
        """
        c = self.camera_coords(points)
        return self.project_camera(c), c[:, 2]

    def project_camera(self, c: np.ndarray) -> np.ndarray:
        """(N, 3) camera coordinates -> (N, 2) pixels (no clipping)."""
        s = self.scale
        if self.perspective:
            with np.errstate(divide="ignore", invalid="ignore"):
                x = c[:, 0] / c[:, 2]
                y = c[:, 1] / c[:, 2]
        else:
            x, y = c[:, 0], c[:, 1]
        return np.stack([self.width / 2.0 + s * x, self.height / 2.0 - s * y], axis=1)

    def pixel_rays(self, px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rays through (N, 2) pixel positions: ``(origins (N, 3), unit directions (N, 3))`` in world.

        Perspective rays start at the eye; orthographic rays start on the eye's image plane.
        """
        px = np.asarray(px, dtype=np.float64)
        s = self.scale
        x = (px[:, 0] - self.width / 2.0) / s
        y = (self.height / 2.0 - px[:, 1]) / s
        R = self.rotation
        if self.perspective:
            if _columns_match_einsum():  # by columns, einsum's bits: no (N, 3) product and norm
                cols = [_ray_column(x, y, R[:, k]) for k in range(3)]
                n = np.sqrt((cols[0] * cols[0] + cols[1] * cols[1]) + cols[2] * cols[2])
                d = np.stack([np.divide(c, n, out=c) for c in cols], axis=1)
            else:
                d = np.einsum("ij,jk->ik", np.stack([x, y, np.ones_like(x)], axis=1), R)
                d /= np.linalg.norm(d, axis=1, keepdims=True)
            o = np.broadcast_to(self.eye, d.shape).copy()
        else:
            o = self.eye + np.einsum("ij,jk->ik", np.stack([x, y, np.zeros_like(x)], axis=1), R)
            d = np.broadcast_to(self.forward, o.shape).copy()
        return o, d

    def rays_to(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rays from the viewer to world ``points`` (N, 3): ``(origins (N, 3), unit directions
        (N, 3), distance (N,) along the ray to the point)``. Perspective rays start at the eye;
        orthographic rays on the eye's plane (the distance is then signed depth)."""
        points = np.asarray(points, dtype=np.float64)
        if self.perspective:
            vec = points - self.eye
            dist = row_norm(vec)
            dirs = vec / np.maximum(dist, 1e-300)[:, None]
            return np.broadcast_to(self.eye, points.shape).copy(), dirs, dist
        dirs = np.broadcast_to(self.forward, points.shape).copy()
        dist = np.einsum("ij,j->i", points - self.eye, self.forward)
        return points - dist[:, None] * dirs, dirs, dist

    def view_vectors(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) vectors from world points towards the viewer (``eye - p``, or ``-f`` for ortho)."""
        points = np.asarray(points, dtype=np.float64)
        if self.perspective:
            return self.eye - points
        return np.broadcast_to(-self.forward, points.shape)

    def footprint(self, depth: np.ndarray | float) -> np.ndarray | float:
        """World size of one pixel at ``depth`` (``depth / s`` perspective, ``1 / s`` ortho)."""
        if self.perspective:
            return np.asarray(depth) / self.scale
        return np.ones_like(np.asarray(depth, dtype=np.float64)) / self.scale

    def camera_direction(self, v: np.ndarray) -> np.ndarray:
        """A direction in the camera frame of ``docs/camera.md`` (x right, y up, z towards the viewer)
        -> the same direction in world coordinates, (3,) unit."""
        v = _vec3(v, "direction")
        w = v[0] * self.right + v[1] * self.true_up - v[2] * self.forward
        n = np.linalg.norm(w)
        if n == 0:
            raise CameraError("direction must not be zero")
        return w / n

    # ----------------------------------------------------------------- I/O
    def to_dict(self) -> dict[str, Any]:
        """The camera as the JSON object of ``docs/camera.md`` (plain Python types)."""
        return {
            "eye": [float(v) for v in self.eye],
            "target": [float(v) for v in self.target],
            "up": [float(v) for v in self.up],
            "fov_deg": None if self.fov_deg is None else float(self.fov_deg),
            "ortho_height": None if self.ortho_height is None else float(self.ortho_height),
            "width": int(self.width),
            "height": int(self.height),
        }

    def to_json(self) -> str:
        """``to_dict`` as indented JSON text (deterministic)."""
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Camera:
        """Build from a ``docs/camera.md`` JSON object; raises ``CameraError`` on missing or bad keys."""
        if not isinstance(data, dict):
            raise CameraError("camera must be a JSON object")
        missing = [k for k in ("eye", "target", "up", "width", "height") if k not in data]
        if missing:
            raise CameraError(f"camera is missing {', '.join(missing)}")
        fov = data.get("fov_deg")
        oh = data.get("ortho_height")
        try:
            return cls(
                eye=data["eye"],
                target=data["target"],
                up=data["up"],
                fov_deg=None if fov is None else float(fov),
                ortho_height=None if oh is None else float(oh),
                width=data["width"],
                height=data["height"],
            )
        except (TypeError, ValueError) as exc:
            raise CameraError(f"camera has a malformed value: {exc}") from None

    @classmethod
    def from_file(cls, path: str | Path) -> Camera:
        """Read a camera JSON file (``docs/camera.md``)."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise CameraError(f"cannot read camera file {p}: {exc.strerror or exc}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CameraError(f"camera file {p} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
        return cls.from_dict(data)

    def save(self, path: str | Path) -> None:
        """Write the camera JSON atomically."""
        from lineart.core.atomic import atomic_write_text

        atomic_write_text(Path(path), self.to_json() + "\n")


def _offsets(points: np.ndarray, eye: np.ndarray) -> list[np.ndarray]:
    """The columns of ``points - eye`` (each (N,) contiguous)."""
    return [np.subtract(points[:, j], eye[j]) for j in range(3)]


def _rotated(d: list[np.ndarray], row: np.ndarray, out: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``d . row`` into ``out`` (N,), summed as ``np.einsum("ij,kj->ik")`` sums on this machine's
    vector unit (two lanes: ``(d0 r0 + d2 r2) + d1 r1``, added to a zero start: never -0)."""
    np.multiply(d[0], row[0], out=out)
    out += np.multiply(d[2], row[2], out=t)
    out += np.multiply(d[1], row[1], out=t)
    out += 0.0
    return out


def _ray_column(x: np.ndarray, y: np.ndarray, col: np.ndarray) -> np.ndarray:
    """One column of ``np.einsum("ij,jk->ik", [x, y, 1], R)`` (``col`` = ``R[:, k]``), summed as
    einsum sums it here: ``(x r0 + y r1) + r2``, added to a zero start."""
    out = x * col[0]
    out += y * col[1]
    out += col[2]
    out += 0.0
    return out


@cache
def _columns_match_einsum() -> bool:
    """Whether :func:`_rotated` gives ``np.einsum("ij,kj->ik")``'s bits, :func:`_ray_column`
    ``np.einsum("ij,jk->ik")``'s and a sum of three squares ``np.linalg.norm(axis=1)``'s
    (checked once per process on random rows over a wide range of magnitudes, signed zeros, infinities and NaN, against
    rotations with and without zero entries): einsum's summation order depends on the vector
    unit numpy dispatches to, so where it differs the einsum itself is used."""
    rng = np.random.default_rng(20260)
    rows = rng.normal(size=(1024, 3)) * np.exp2(rng.integers(-60, 60, size=(1024, 3)))
    special = np.array([0.0, -0.0, 1.0, -1.0, 0.5, -3.0, np.inf, -np.inf, np.nan])
    grid = np.stack(np.meshgrid(special, special, special, indexing="ij"), -1).reshape(-1, 3)
    pts = np.concatenate([rows, grid, rows[:7]])
    # an oblique rotation (Rodrigues, axis (1, 2, 3), 0.7 rad; np.linalg.qr would cost a
    # LAPACK start-up of about 10 ms in every process) and two with exact zeros
    k = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rots = [
        np.cos(0.7) * np.eye(3) + np.sin(0.7) * cross + (1.0 - np.cos(0.7)) * np.outer(k, k),
        np.array([[-1.0, 0.0, 0.0], [0.0, -0.0, 1.0], [0.0, 1.0, 0.0]]),
    ]
    rots.append(np.array([[0.0, -0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    ok = True
    with np.errstate(all="ignore"):
        for R in rots:
            want = np.einsum("ij,kj->ik", pts, R)
            d = [np.ascontiguousarray(pts[:, j]) for j in range(3)]
            got = np.stack([_rotated(d, R[k], np.empty(len(pts)), np.empty(len(pts))) for k in range(3)], axis=1)
            xy1 = np.stack([pts[:, 0], pts[:, 1], np.ones(len(pts))], axis=1)
            ray = np.einsum("ij,jk->ik", xy1, R)
            by_columns = np.stack([_ray_column(pts[:, 0], pts[:, 1], R[:, k]) for k in range(3)], axis=1)
            n = np.sqrt((ray[:, 0] * ray[:, 0] + ray[:, 1] * ray[:, 1]) + ray[:, 2] * ray[:, 2])
            for w, g in ((want, got), (ray, by_columns), (np.linalg.norm(ray, axis=1), n)):
                nan = np.isnan(w)
                ok &= bool(np.array_equal(nan, np.isnan(g)))
                ok &= bool(np.array_equal(w[~nan], g[~nan]))
                ok &= bool(np.array_equal(np.signbit(w[~nan]), np.signbit(g[~nan])))
    return ok


def bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Framing sphere of ``docs/camera.md``: centre = bounding-box centre, radius = largest vertex
    distance from it. ``vertices`` (N, 3) world. Returns ``(centre (3,), radius)``."""
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.sqrt(((v - centre) ** 2).sum(axis=1).max()))
    return centre, radius


def named_view(
    name: str,
    vertices: np.ndarray,
    *,
    up_axis: str = "z",
    ortho: bool = False,
    width: int = DEFAULT_SIZE[0],
    height: int = DEFAULT_SIZE[1],
    fov_deg: float = DEFAULT_FOV_DEG,
    sphere: tuple[np.ndarray, float] | None = None,
) -> Camera:
    """A named view (``front back left right top bottom iso``), auto-framed on ``vertices``.
    ``sphere``: their :func:`bounding_sphere` if already known (then ``vertices`` is unused).

    The target is the bounding-box centre; the eye lies along the view direction so that the
    bounding sphere fits the shorter image side with a 5% margin on each side (90% of the side).
    ``up_axis`` is the world's up (``z`` for STL/PLY/OFF, ``y`` for glTF/OBJ).
    """
    key = name.strip().lower()
    if key not in NAMED_VIEWS:
        raise CameraError(f"unknown view {name!r}: use one of {', '.join(NAMED_VIEWS)}")
    rot = up_axis_rotation(up_axis)
    direction, up = (rot @ np.asarray(v) for v in NAMED_VIEWS[key])
    direction = direction / np.linalg.norm(direction)
    centre, radius = bounding_sphere(vertices) if sphere is None else sphere
    if not (radius > 0.0 and math.isfinite(radius)):
        radius = 1.0
    fill = 1.0 - 2.0 * FRAME_MARGIN  # share of the shorter side the sphere's image spans
    aspect_short = min(width, height) / float(height)  # shorter side / height
    if ortho:
        # the shorter side spans 2r / fill world units; ortho_height spans the image height
        ortho_height = (2.0 * radius / fill) / aspect_short
        eye = centre + direction * (3.0 * radius)
        return Camera(
            eye=eye, target=centre, up=up, fov_deg=None, ortho_height=ortho_height, width=width, height=height
        )
    if not (0.0 < fov_deg < 180.0):
        raise CameraError(f"fov must be between 0 and 180 degrees (exclusive), got {fov_deg}")
    half_short = math.tan(math.radians(fov_deg) / 2.0) * aspect_short  # tan of the half-angle of the shorter side
    t = fill * half_short  # the sphere's tangent cone must have this half-angle tangent
    distance = radius * math.sqrt(1.0 + 1.0 / (t * t))
    eye = centre + direction * distance
    return Camera(eye=eye, target=centre, up=up, fov_deg=fov_deg, ortho_height=None, width=width, height=height)
