"""Text encodings of OBJ and MTL files, decided by lineart instead of guessed per file.

OBJ and MTL are text formats with no declared encoding. Exporters write UTF-8, or the
Windows code page of the machine (Latin-1/cp1252: ``usemtl Terraindæk``). trimesh decodes
each file on its own, guessing the encoding of non-UTF-8 text from its first 1000 bytes and
dropping what does not fit, so an OBJ and its MTL can be read with different encodings and a
material name then matches in neither direction (the group silently loses its colour).

:func:`decode_text` decodes every file the same way: UTF-8 (a byte-order mark is dropped),
UTF-16/32 when the file starts with their byte-order mark, else Windows-1252 and, for the five
bytes that code page leaves undefined, Latin-1. The OBJ and every MTL it loads are decoded by
it and handed to trimesh as UTF-8 (:func:`load_obj_scene`); the same bytes thus give the same
names in both files. Textures and other assets are passed through untouched.
"""

from __future__ import annotations

import codecs
import io
import os
from pathlib import Path
from typing import Any

#: Byte-order marks of the Unicode encodings recognised at the start of a file (longest first:
#: the UTF-32-LE mark begins with the UTF-16-LE one).
_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF8, "utf-8"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)


def decode_text(data: bytes) -> str:
    """Decode a text file of unknown encoding (see the module docstring); never fails."""
    for bom, name in _BOMS:
        if data.startswith(bom):
            try:
                return data[len(bom) :].decode(name)
            except UnicodeDecodeError:
                break  # not that encoding after all: a Latin-1 file may start with these bytes
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        pass
    try:
        return data.decode("cp1252")
    except UnicodeDecodeError:  # 0x81 0x8d 0x8f 0x90 0x9d are not cp1252: those files are Latin-1
        return data.decode("latin-1")


def _utf8(data: bytes) -> bytes:
    """The text of ``data`` (any encoding :func:`decode_text` reads) as UTF-8 bytes (``data``
    itself when it is UTF-8 already without a byte-order mark: no copy of a large file)."""
    if not data.startswith(tuple(bom for bom, _ in _BOMS)):
        try:
            data.decode("utf-8")
            return data
        except UnicodeDecodeError:
            pass
    return decode_text(data).encode("utf-8")


def _text_resolver(source: str) -> Any:
    """A trimesh file-path resolver for the files beside ``source`` (a file path) that hands
    out ``.mtl`` files re-encoded as UTF-8 (other assets unchanged)."""
    from trimesh.resolvers import FilePathResolver

    class TextResolver(FilePathResolver):
        def get(self, name: str) -> bytes:
            data = super().get(name)
            if str(name).lower().endswith(".mtl") and isinstance(data, bytes):
                return _utf8(data)
            return data

        def namespaced(self, namespace: str) -> FilePathResolver:
            return TextResolver(os.path.join(self.parent, namespace), allow_anywhere=self.allow_anywhere)

    return TextResolver(source)


def load_obj_scene(path: Path, **kwargs: Any) -> Any:
    """``trimesh.load_scene`` of an OBJ file, the OBJ and its MTL files decoded by
    :func:`decode_text`. ``kwargs`` go to trimesh (e.g. ``process=False``)."""
    import trimesh

    resolver = _text_resolver(str(path))
    text = _utf8(Path(path).read_bytes())
    return trimesh.load_scene(io.BytesIO(text), file_type="obj", resolver=resolver, **kwargs)


__all__ = ["decode_text", "load_obj_scene"]
