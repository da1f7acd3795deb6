"""What a tone rendering needs besides mesh and camera: the ramp, the light, the shading and the
hatching, resolved from the user's options (:meth:`ToneOptions.build`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.fills.hatch import HatchSpec
from lineart.fills.tones import Ramp, Shading, light_direction


@dataclass(frozen=True)
class ToneOptions:
    """Everything a tone rendering needs besides mesh and camera (see :meth:`build`)."""

    ramp: Ramp
    light: tuple[float, float, float] | None = None
    light_camera: tuple[float, float, float] | None = None
    smooth: bool = False
    shading: Shading = Shading()
    fill: bool = True
    hatch: HatchSpec | None = None
    ramp_source: str | None = None

    @staticmethod
    def build(
        tones: int | bool | None = None,
        *,
        light: Any = None,
        light_camera: Any = None,
        thresholds: Any = None,
        ramp: Ramp | str | Path | None = None,
        smooth: bool = False,
        shading: Shading | None = None,
        cel_colors: Any = None,
        fill: bool = True,
        hatch: Any = None,
    ) -> ToneOptions | None:
        """Validated options, or None when no tones are asked for. Tones are on when any of
        these is given (``tones=True`` or only other options: the default 3 tones, or as many
        as ``thresholds`` or ``ramp`` make); ``fill=False`` keeps the regions out of the
        drawing (for ``hatch`` alone)."""

        if isinstance(tones, ToneOptions):
            if (
                any(v is not None for v in (light, light_camera, thresholds, ramp, shading, cel_colors, hatch))
                or smooth
            ):
                raise OptionError("give either ToneOptions or separate tone options, not both")
            return tones if fill else ToneOptions(**{**tones.__dict__, "fill": False})
        if tones is False or (not isinstance(tones, bool) and tones == 0):
            tones = None
        given = (thresholds, ramp, light, light_camera, shading, cel_colors)
        on = tones is not None or any(v is not None for v in given) or bool(smooth) or hatch not in (None, False)
        if not on:
            return None
        source = None
        if ramp is not None:
            if thresholds is not None or cel_colors is not None:
                raise OptionError(
                    "a ramp texture sets the thresholds and colours: give no thresholds or cel colours with it"
                )
            if not isinstance(ramp, Ramp):
                source = str(ramp)
                ramp = Ramp.from_image(ramp)
            if tones not in (None, True) and int(tones) != ramp.n_tones:
                raise OptionError(f"the ramp has {ramp.n_tones} tones, not {tones}")
        else:
            ramp = Ramp.default(None if tones is True else tones, thresholds, cel_colors)
        light_t = None if light is None else tuple(float(x) for x in np.asarray(light, dtype=np.float64).reshape(-1))
        lc = (
            None
            if light_camera is None
            else tuple(float(x) for x in np.asarray(light_camera, dtype=np.float64).reshape(-1))
        )
        for name, v in (("light", light_t), ("light-camera", lc)):
            if v is not None and (len(v) != 3 or not all(math.isfinite(x) for x in v) or not any(v)):
                raise OptionError(f"{name} must be a non-zero direction x,y,z, got {v!r}")
        if light_t is not None and lc is not None:
            raise OptionError("give the light in world terms or in camera terms, not both")
        spec = HatchSpec.coerce(hatch)
        if spec is not None:
            spec.resolve(ramp)  # unknown tone names fail here, before any work
        vec3 = tuple[float, float, float] | None  # both checked to be three numbers above
        return ToneOptions(
            ramp, cast(vec3, light_t), cast(vec3, lc), bool(smooth), shading or Shading(), bool(fill), spec, source
        )

    def light_direction(self, camera: Camera) -> np.ndarray:
        """(3,) unit world direction towards the light for ``camera``."""
        return light_direction(camera, self.light, self.light_camera)

    def settings(self, camera: Camera) -> dict[str, Any]:
        """Plain-type description for the SVG metadata."""
        return {
            "tones": self.ramp.n_tones,
            "names": list(self.ramp.names),
            "thresholds": [float(t) for t in self.ramp.thresholds],
            "cel_colors": [list(c) for c in self.ramp.cel_colors],
            "ramp": self.ramp_source,
            "light_world": [float(x) for x in self.light_direction(camera)],
            "smooth": self.smooth,
            "fill": self.fill,
            "shading": {
                "ambient": self.shading.ambient,
                "ambient_color": list(self.shading.ambient_color),
                "diffuse": self.shading.diffuse,
            },
            "hatch": None if self.hatch is None else self.hatch.settings(),
        }


__all__ = ["ToneOptions"]
