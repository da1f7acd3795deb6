"""mkdocs hooks (``hooks:`` in mkdocs.yml): pages generated at build time.

* ``cli.md``: the command-line reference, from ``lineart.cli.build_parser()`` (docs/gen_cli.py);
* ``gallery.md``: the gallery, from the table of commands in docs/make_gallery.py (the
  pictures themselves are made by running that script and are committed in docs/gallery/).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from mkdocs.structure.files import File, Files

HERE = Path(__file__).resolve().parent


def _module(name: str) -> ModuleType:
    if str(HERE.parent) not in sys.path:  # the repository, for `import lineart` from a checkout
        sys.path.insert(0, str(HERE.parent))
    spec = importlib.util.spec_from_file_location(f"lineart_docs_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[spec.name] = module  # dataclasses look their module up while it runs
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def on_files(files: Files, config: Any) -> Files:
    pages = {
        "cli.md": _module("gen_cli").cli_markdown(),
        "gallery.md": _module("make_gallery").gallery_markdown(),
    }
    for name, text in pages.items():
        if files.get_file_from_path(name) is not None:
            raise SystemExit(f"docs/{name} is generated at build time: delete the file")
        files.append(File.generated(config, name, content=text))
    return files
