"""Per-mesh caches of view-independent arrays (the per-view stages, the smooth surface).

A new camera on a kept :class:`lineart.Renderer` should cost only what depends on the camera:
the stages keep what does not (per-edge flags, static type bits, candidate lists) here, keyed
weakly by the mesh, so that the arrays go when the mesh goes. Entries are small (a byte or an
index per edge, a float32 per face).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

from lineart.mesh.model import Mesh

T = TypeVar("T")

_CACHE: weakref.WeakKeyDictionary[Mesh, dict[Hashable, Any]] = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()
#: Entries kept per mesh (the least recently used goes first): a few crease angles' worth (each costs a byte
#: per edge), so that scrubbing the crease angle in the studio cannot pile them up.
MAX_ENTRIES = 12


def cached(mesh: Mesh, key: Hashable, make: Callable[[], T]) -> T:
    """``make()`` for ``(mesh, key)``, computed once and kept while ``mesh`` lives."""
    with _LOCK:
        per = _CACHE.get(mesh)
        if per is not None and key in per:
            per[key] = value = per.pop(key)  # the most recently used goes last
            return value
    value = make()
    with _LOCK:
        per = _CACHE.setdefault(mesh, {})
        per[key] = value
        while len(per) > MAX_ENTRIES:
            del per[next(iter(per))]
    return value


__all__ = ["cached", "MAX_ENTRIES"]
