"""A griffe extension for the API reference: Sphinx roles in docstrings become cross-references.

lineart's docstrings use reST roles (``:class:`~lineart.drawing.Drawing```, ``:func:`render```,
``:mod:`lineart.tones```). Markdown would show them verbatim, so this turns each into an
optional autorefs link: a link where the target is on the site, plain code where it is not
(an optional reference never fails a strict build). A docstring can link to a page's heading
the same way, e.g. ``[camera convention][camera-convention]``.
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const):`(~?)([^`]+)`")


def _reference(match: re.Match[str]) -> str:
    short, target = match.group(1) == "~", match.group(2).strip()
    if target.startswith("."):
        target = target.lstrip(".")
    title = target.rsplit(".", 1)[-1] if short else target
    identifier = target if target.startswith("lineart") else f"lineart.{target}"
    return f'<autoref identifier="{html.escape(identifier)}" optional><code>{html.escape(title)}</code></autoref>'


#: ``CAMERA.md`` (the convention's old file name) in a docstring links to the camera page.
_CAMERA = re.compile(r"``CAMERA\.md``|`CAMERA\.md`")
_CAMERA_LINK = '<autoref identifier="camera-convention" optional><code>CAMERA.md</code></autoref>'


def convert(text: str) -> str:
    """Docstring text with its Sphinx roles replaced (see the module docstring)."""
    return _CAMERA.sub(_CAMERA_LINK, _ROLE.sub(_reference, text))


class SphinxRoles(griffe.Extension):
    """Rewrites the docstring of every object griffe loads."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = convert(obj.docstring.value)
