"""One exception family for everything lineart refuses to do.

The library raises these with a message meant for a person; only the CLI turns them
into a single ``error: ...`` line and exit status 2.
"""

from __future__ import annotations


class LineartError(Exception):
    """Base class of every error lineart raises on purpose (bad input, not a bug)."""


class MeshError(LineartError):
    """The mesh file is missing, unreadable, not a mesh, or empty after cleaning."""


class CameraError(LineartError):
    """The camera is invalid (eye on target, up parallel to the view, bad size or fov)."""


class OutputError(LineartError):
    """The output cannot be written (missing or read-only directory, disk error)."""


class OptionError(LineartError):
    """An option value is out of range or malformed."""
