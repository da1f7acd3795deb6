"""lineart: exact vector line art from triangle meshes.

>>> import lineart
>>> drawing = lineart.render("examples/nut.ply", view="iso")     # doctest: +SKIP
>>> drawing.to_svg("nut.svg")                                     # doctest: +SKIP

The pipeline, one module per stage: :mod:`lineart.mesh` (load, clean, topology),
:mod:`lineart.camera`, :mod:`lineart.edges` (classification), :mod:`lineart.visibility`
(splitting and rays), :mod:`lineart.chains`, :mod:`lineart.svg`; :mod:`lineart.api` ties them
together and :mod:`lineart.cli` is the command line over it.
"""

__version__ = "0.1.0"

import os as _os

import numpy as _np

# numpy asks the kernel for transparent huge pages on large arrays; on virtual machines the first
# touch of such pages is slow (measured here: 5x slower allocation of the large temporary arrays
# the pipeline makes). Turn it off unless the user chose explicitly with NUMPY_MADVISE_HUGEPAGE.
if "NUMPY_MADVISE_HUGEPAGE" not in _os.environ:
    try:
        _np._core.multiarray._set_madvise_hugepage(False)
    except AttributeError:  # pragma: no cover - other numpy layouts
        pass

from .api import Renderer, make_camera, render
from .camera import Camera, named_view
from .chains import Paths
from .drawing import Drawing, Layer
from .edges import EdgeType
from .errors import CameraError, LineartError, MeshError, OptionError, OutputError
from .mesh import Mesh, Tolerances, load

load_mesh = load

__all__ = [
    "__version__", "render", "Renderer", "make_camera", "Camera", "named_view", "Paths",
    "Drawing", "Layer", "EdgeType", "LineartError", "MeshError", "CameraError", "OptionError",
    "OutputError", "Mesh", "Tolerances", "load", "load_mesh",
]
