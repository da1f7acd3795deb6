"""The jobs of a batch: :class:`View` (the camera a job asks for, turntable frames included),
:class:`Job` (one mesh, one view, one set of options, one output), the job hash, and the small
helpers every part of the batch shares (numbers, one-line failure reasons, atomic writes).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import lineart.recipe as recipe
from lineart.core.camera import DEFAULT_FOV_DEG, DEFAULT_SIZE, NAMED_VIEWS, Camera, up_axis_rotation
from lineart.core.errors import LineartError, OptionError, OutputError
from lineart.core.units import parse_number
from lineart.options import DEFAULTS, Options
from lineart.recipe import file_digest

#: Default camera elevation of turntable frames above the horizon, degrees.
TURNTABLE_ELEVATION_DEG = 30.0


@dataclass(frozen=True)
class View:
    """The camera a job asks for; resolved against the (cleaned) mesh by :meth:`resolve`.

    One of three kinds: a named view of ``CAMERA.md`` (``name``), an explicit camera
    (``camera``, a ``CAMERA.md`` dict) or a turntable frame (``frame`` of ``frames``). ``label``
    names it in output patterns (``{view}``). ``size`` is (width, height) in pixels (None: the
    explicit camera's own size, else 1024x1024); ``fov_deg`` the vertical field of view in
    degrees (None: 30); ``elevation_deg`` the turntable camera's height above the horizon.
    """

    label: str
    name: str | None = "iso"
    camera: Mapping[str, Any] | None = None
    frame: int | None = None
    frames: int | None = None
    elevation_deg: float = TURNTABLE_ELEVATION_DEG
    ortho: bool = False
    size: tuple[int, int] | None = None
    fov_deg: float | None = None

    @staticmethod
    def named(
        name: str, *, ortho: bool = False, size: tuple[int, int] | None = None, fov_deg: float | None = None
    ) -> View:
        """A named view (``front back left right top bottom iso``), auto-framed."""
        key = str(name).strip().lower()
        if key not in NAMED_VIEWS:
            raise OptionError(f"unknown view {name!r}: use one of {', '.join(NAMED_VIEWS)} or a camera name")
        return View(key, name=key, ortho=bool(ortho), size=size, fov_deg=_fov(fov_deg))

    @staticmethod
    def explicit(
        camera: Camera | Mapping[str, Any], label: str = "camera", size: tuple[int, int] | None = None
    ) -> View:
        """A fixed camera (``size`` overrides its image size, as ``--camera`` with ``--size``)."""
        cam = camera if isinstance(camera, Camera) else Camera.from_dict(dict(camera))
        if size is not None:
            cam = Camera(cam.eye, cam.target, cam.up, cam.fov_deg, cam.ortho_height, size[0], size[1])
        return View(label, name=None, camera=cam.to_dict())

    @staticmethod
    def turntable(
        frames: int,
        *,
        elevation_deg: float = TURNTABLE_ELEVATION_DEG,
        ortho: bool = False,
        size: tuple[int, int] | None = None,
        fov_deg: float | None = None,
    ) -> list[View]:
        """``frames`` views around the world up axis, labelled ``turn000``, ``turn001``, ...

        Frame ``k`` looks from the front view's direction turned by ``360 k / frames`` degrees
        about the up axis (counter-clockwise seen from above: front, then right, back, left),
        raised by ``elevation_deg``. All frames share one framing, the bounding-sphere framing of
        ``CAMERA.md`` (same target, same distance or ``ortho_height``), so nothing zooms.
        """
        n = int(parse_number(frames, "turntable frames", integer=True))
        if n < 1:
            raise OptionError(f"a turntable needs at least 1 frame, got {frames}")
        el = parse_number(elevation_deg, "turntable elevation")
        if not -90.0 < el < 90.0:
            raise OptionError(f"turntable elevation must be between -90 and 90 degrees (exclusive), got {el:g}")
        digits = max(3, len(str(n - 1)))
        return [
            View(
                f"turn{k:0{digits}d}",
                name=None,
                frame=k,
                frames=n,
                elevation_deg=el,
                ortho=bool(ortho),
                size=size,
                fov_deg=_fov(fov_deg),
            )
            for k in range(n)
        ]

    @property
    def kind(self) -> str:
        """``named``, ``camera`` or ``turntable``."""
        if self.camera is not None:
            return "camera"
        return "turntable" if self.frame is not None else "named"

    def request(self) -> dict[str, Any]:
        """What an explicit camera or a turntable frame depends on besides the mesh, canonical
        (for the job hash); a named view's request is the recipe's (:meth:`Job.camera_request`)."""
        if self.camera is not None:
            return {"camera": dict(self.camera)}
        if self.frame is None:
            raise ValueError("a named view's camera request comes from its options: Job.camera_request")
        w, h = self.size or DEFAULT_SIZE
        return {
            "ortho": self.ortho,
            "fov_deg": None if self.ortho else (self.fov_deg or DEFAULT_FOV_DEG),
            "width": int(w),
            "height": int(h),
            "turntable": {"frame": self.frame, "frames": self.frames, "elevation_deg": self.elevation_deg},
        }

    def resolve(self, renderer: Any) -> Camera:
        """The :class:`Camera` of this view for ``renderer``'s mesh (a :class:`~lineart.api.Renderer`)."""
        if self.camera is not None:
            return Camera.from_dict(dict(self.camera))
        if self.frame is None or self.frames is None:  # named (a turntable frame has both)
            return renderer.camera(view=self.name, ortho=self.ortho, size=self.size, fov_deg=self.fov_deg)
        base = renderer.camera(view="front", ortho=self.ortho, size=self.size, fov_deg=self.fov_deg)
        return turntable_camera(base, renderer.mesh.up_axis, self.frame, self.frames, self.elevation_deg)


def _fov(fov_deg: float | None) -> float | None:
    if fov_deg is None:
        return None
    fov = parse_number(fov_deg, "fov")
    if not 0.0 < fov < 180.0:
        raise OptionError(f"fov must be between 0 and 180 degrees (exclusive), got {fov:g}")
    return fov


def turntable_camera(front: Camera, up_axis: str, frame: int, frames: int, elevation_deg: float) -> Camera:
    """Frame ``frame`` of ``frames`` of a turntable around ``front``'s target (see
    :meth:`View.turntable`). ``front`` is the auto-framed front view: its target and its eye
    distance (or ``ortho_height``) are kept for every frame; ``up_axis`` is the world's up."""
    up = up_axis_rotation(up_axis) @ np.array([0.0, 0.0, 1.0])
    d0 = front.eye - front.target
    dist = float(np.linalg.norm(d0))
    d0 = d0 / dist
    a = 2.0 * math.pi * frame / frames
    el = math.radians(elevation_deg)
    around = math.cos(a) * d0 + math.sin(a) * np.cross(up, d0)  # Rodrigues' rotation, d0 is normal to up
    direction = math.cos(el) * around + math.sin(el) * up
    return Camera(
        front.target + dist * direction, front.target, up, front.fov_deg, front.ortho_height, front.width, front.height
    )


@dataclass(frozen=True)
class Job:
    """One drawing: ``mesh`` (file path), ``view``, ``options`` (:class:`~lineart.options.Options`:
    everything but the camera), ``output`` (SVG path) and ``style`` (the name of the jobs file's
    option set, for ``{style}`` and the manifest)."""

    mesh: str
    output: str
    view: View = field(default_factory=lambda: View.named("iso"))
    options: Options = DEFAULTS
    style: str = "default"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mesh", os.fspath(self.mesh))
        object.__setattr__(self, "output", os.fspath(self.output))

    @property
    def mesh_key(self) -> tuple[str, str | None, float | None]:
        """Jobs with the same key share one loaded mesh and Embree scene."""
        return (os.path.abspath(self.mesh), self.options.up_axis, self.options.seam_tol)

    @property
    def format(self) -> str:
        """The output format: the output's suffix (``svg``, ``pdf``, ... :func:`lineart.drawing.writer_formats`)."""
        return Path(self.output).suffix.lstrip(".").lower()

    def drawing_options(self) -> Options:
        """The options of the drawing: a named view goes into them, as ``--view`` would; an
        ``.hpgl`` output is plot-ready, as with ``lineart render -o x.hpgl``."""
        opts = self.options
        if self.format == "hpgl" and not opts.plot:
            opts = opts.replace(plot=True)
        if self.view.kind != "named":
            return opts
        return opts.replace(view=self.view.name, ortho=self.view.ortho, size=self.view.size, fov_deg=self.view.fov_deg)

    def camera_request(self) -> dict[str, Any]:
        """What the job hash records of the camera: for a named view exactly what
        ``lineart render --view`` records (:func:`lineart.recipe.camera_request`)."""
        if self.view.kind == "named":
            return recipe.camera_request(self.drawing_options())
        return self.view.request()


def job_hash(job: Job, digest: str | None = None) -> str:
    """The hash kept in a job's SVG metadata (``settings.job_hash``, :func:`lineart.recipe.job_hash`):
    equal to ``lineart render``'s for the same input, camera and options."""
    return recipe.job_hash(
        job.drawing_options(), job.camera_request(), digest or file_digest(job.mesh), Path(job.mesh).name
    )


def failure_reason(exc: BaseException) -> str:
    """The one-line reason of a failed job: a lineart error's message, else the exception type."""
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, LineartError):
        return msg or type(exc).__name__
    return f"unexpected {type(exc).__name__}" + (f": {msg[:300]}" if msg else "")


def write_output(path: str, text: str | bytes) -> None:
    """Write an output (text or bytes) atomically, creating its folder."""
    from lineart.core.atomic import atomic_write_bytes, atomic_write_text

    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder of {path}: {exc.strerror or exc}") from None
    if isinstance(text, bytes):
        atomic_write_bytes(path, text)
    else:
        atomic_write_text(path, text)
