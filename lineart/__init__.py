"""lineart: exact vector line art from triangle meshes.

>>> import lineart
>>> drawing = lineart.render("examples/nut.ply", view="iso")     # doctest: +SKIP
>>> drawing.to_svg("nut.svg")                                     # doctest: +SKIP

The package is layered like the pipeline, arrows pointing down only (``docs/architecture.md``):
``core`` (errors, paths, units, camera) -> ``mesh`` -> ``lines`` (classification, visibility,
chains) -> ``fills`` (tones, hatching) -> ``curves`` (smooth contours) -> ``drawing`` (the
document of layers) -> ``style`` -> ``renderer`` -> ``output`` (SVG, PNG, ...) -> ``plot``
-> ``recipe`` -> front ends (``cli``, ``batch``, ``vpype_plugin``, ``studio``).
"""

import lineart.output  # noqa: F401  (registers the output formats: Drawing.save)
from lineart.core.camera import Camera, named_view
from lineart.core.errors import CameraError, LineartError, MeshError, OptionError, OutputError
from lineart.core.paths import Paths
from lineart.core.version import __version__
from lineart.drawing import Drawing, Layer
from lineart.lines.edges import EdgeType
from lineart.mesh.io import load
from lineart.mesh.model import Mesh, Tolerances
from lineart.options import Options
from lineart.recipe import Renderer, make, render
from lineart.renderer import make_camera

load_mesh = load

__all__ = [
    "__version__",
    "render",
    "make",
    "Renderer",
    "Options",
    "make_camera",
    "Camera",
    "named_view",
    "Paths",
    "Drawing",
    "Layer",
    "EdgeType",
    "LineartError",
    "MeshError",
    "CameraError",
    "OptionError",
    "OutputError",
    "Mesh",
    "Tolerances",
    "load",
    "load_mesh",
]
