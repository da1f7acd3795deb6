"""Which smooth-surface curves a drawing gets: :class:`CurveOptions`, validated from the
front ends' options and drawn by :func:`lineart.curves.contours.curve_lines`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.core.paths import Paths
from lineart.curves.surface import SMOOTH_DEG
from lineart.curves.zerosets import SUGGESTIVE_THRESHOLD
from lineart.mesh.model import Mesh
from lineart.options import DEFAULTS

if TYPE_CHECKING:
    from lineart.lines.visibility import Candidates, Occluder, Pieces


@dataclass(frozen=True)
class CurveOptions:
    """Which smooth-surface curves a drawing gets (see :meth:`build`)."""

    smooth: bool = False
    suggestive: float | None = None
    terminator: tuple[float, ...] | None = None
    terminator_ramp: bool = False
    smooth_deg: float | None = None

    @staticmethod
    def build(
        contours: str = "mesh", suggestive: Any = False, terminator: Any = False, smooth_deg: float | None = None
    ) -> CurveOptions | None:
        """Validated options, or None when nothing is asked. ``contours``: ``"mesh"`` (mesh
        silhouettes) or ``"smooth"``; ``suggestive``: True (threshold
        :data:`SUGGESTIVE_THRESHOLD`) or a threshold >= 0; ``terminator``: True (the tone ramp's
        thresholds, or the 2-tone default) or a sequence of ``n . L`` levels in (-1, 1);
        ``smooth_deg``: the smoothing angle (None: :data:`SMOOTH_DEG` or the drawing's crease
        angle, whichever is smaller: no curve is interpolated across a drawn crease)."""
        mode = str(contours).strip().lower()
        if mode not in ("mesh", "smooth"):
            raise OptionError(f"contours must be 'mesh' or 'smooth', got {contours!r}")
        sug = None
        if suggestive is not None and suggestive is not False:
            sug = SUGGESTIVE_THRESHOLD if suggestive is True else float(suggestive)
            if not (math.isfinite(sug) and sug >= 0):
                raise OptionError(f"suggestive-contour threshold must be 0 or more, got {suggestive!r}")
        term, ramp = None, False
        if terminator is True:
            ramp = True
        elif terminator is not None and terminator is not False:
            try:
                term = tuple(float(t) for t in np.asarray(terminator, dtype=np.float64).reshape(-1))
            except (TypeError, ValueError):
                raise OptionError(f"terminator levels must be numbers, got {terminator!r}") from None
            if not term or not all(math.isfinite(t) and -1.0 < t < 1.0 for t in term):
                raise OptionError(f"terminator levels must lie between -1 and 1, got {terminator!r}")
        if smooth_deg is not None and not (0.0 <= float(smooth_deg) <= 180.0):
            raise OptionError(f"smoothing angle must be between 0 and 180 degrees, got {smooth_deg}")
        if mode == "mesh" and sug is None and term is None and not ramp:
            return None
        return CurveOptions(mode == "smooth", sug, term, ramp, None if smooth_deg is None else float(smooth_deg))

    def smoothing(self, crease_deg: float) -> float:
        """The smoothing angle (degrees) for a drawing with this crease angle."""
        return float(min(SMOOTH_DEG, crease_deg) if self.smooth_deg is None else self.smooth_deg)

    def levels(self, tone_options: Any = None) -> tuple[float, ...] | None:
        """The terminator's ``n . L`` levels: the given ones, else the tone ramp's thresholds."""
        if self.terminator is not None:
            return self.terminator
        if not self.terminator_ramp:
            return None
        if tone_options is not None:
            return tuple(float(t) for t in tone_options.ramp.thresholds)
        from lineart.fills.tones import Ramp

        return tuple(float(t) for t in Ramp.default(2).thresholds)

    def draw(
        self,
        mesh: Mesh,
        camera: Camera,
        occluder: Occluder,
        strokes: Pieces,
        cands: Candidates,
        *,
        crease_deg: float = DEFAULTS.crease_deg,
        tone_options: Any = None,
        light: Any = None,
        light_camera: Any = None,
        max_qi: int = 0,
        hidden: bool = False,
        timings: dict[str, float] | None = None,
    ) -> tuple[Pieces, dict[str, Paths], dict[str, int]]:
        """:func:`curve_lines` with these options; the light is the tones' (``tone_options``) or
        ``light`` / ``light_camera`` (default: the tones' default light)."""
        from lineart.curves.contours import curve_lines

        levels = self.levels(tone_options)
        direction = None
        if levels is not None:
            from lineart.fills.tones import light_direction

            direction = (
                tone_options.light_direction(camera)
                if tone_options is not None
                else light_direction(camera, light, light_camera)
            )
        return curve_lines(
            mesh,
            camera,
            occluder,
            strokes,
            cands,
            smooth=self.smooth,
            suggestive=self.suggestive,
            terminator=levels,
            light=direction,
            max_qi=max_qi,
            hidden=hidden,
            smooth_deg=self.smoothing(crease_deg),
            crease_deg=crease_deg,
            timings=timings,
        )

    def settings(self, tone_options: Any = None, crease_deg: float = DEFAULTS.crease_deg) -> dict[str, Any]:
        """Plain-type description for the SVG metadata."""
        levels = self.levels(tone_options)
        return {
            "contours": "smooth" if self.smooth else "mesh",
            "smooth_deg": self.smoothing(crease_deg),
            "suggestive": self.suggestive,
            "terminator": None if levels is None else [float(t) for t in levels],
        }


__all__ = ["CurveOptions"]
