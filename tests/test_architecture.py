"""The package's shape and the small contracts of the architecture issue: layers without cycles,
modules of one concern, one options model, a library that leaves process state alone, and
mistakes that name themselves instead of passing silently."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import lineart
from lineart.options import FIELDS, Options

PACKAGE = Path(lineart.__file__).parent
DATA = Path(__file__).parent / "data"


def _import_graph() -> dict[str, set[str]]:
    """Module -> the lineart modules it imports, function-level and TYPE_CHECKING imports too."""
    mods = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts)
        mods[name.removesuffix(".__init__")] = path
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    parts = parts[: len(parts) - (node.level - 1)]
                    stem = ".".join(parts + ([node.module] if node.module else []))
                else:
                    stem = node.module or ""
                targets = [stem] + [f"{stem}.{a.name}" for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != mod and t != "lineart":
                    graph[mod].add(t)
    return graph


def test_no_import_cycles():
    graph = _import_graph()
    # depth-first search for a back edge
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(m: str, stack: list[str]) -> bool:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycle.extend(stack[stack.index(n) :] + [n] if n in stack else [m, n])
                return True
            if n not in state and visit(n, stack + [n]):
                return True
        state[m] = 2
        return False

    for m in sorted(graph):
        if m not in state and visit(m, [m]):
            break
    assert not cycle, " -> ".join(cycle)


def test_no_module_over_800_lines():
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in PACKAGE.rglob("*.py")
        if (n := p.read_text(encoding="utf-8").count("\n")) > 800
    }
    assert not long


def test_import_layers_hold():
    lint = Path(sys.executable).with_name("lint-imports")
    if not lint.exists():
        pytest.skip("import-linter is not installed (pip install -e '.[dev]')")
    r = subprocess.run([str(lint)], capture_output=True, text=True, cwd=PACKAGE.parent)
    assert r.returncode == 0, r.stdout[-2000:]


def test_every_option_declared_once_with_its_help_and_flag():
    names = [f.name for f in FIELDS]
    flags = [f.flag for f in FIELDS]
    assert len(set(names)) == len(names) and len(set(flags)) == len(flags)
    assert all(f.help and f.flag.startswith("--") for f in FIELDS)
    # the API keywords are the options: an unknown one is refused with the known ones named
    with pytest.raises(lineart.OptionError, match=r"unknown option 'creese'.*crease_deg"):
        lineart.render(DATA / "nut.ply", creese=40)
    # flags are accepted as keys too (jobs files write ``crease = 40``)
    assert Options.from_mapping({"crease": 40, "--smooth-angle": 20}) == Options(crease_deg=40, smooth_deg=20)


def test_importing_lineart_leaves_numpy_process_state_alone():
    code = (
        "import numpy as np; before = np._core.multiarray._get_madvise_hugepage(); import lineart; "
        "print(before == np._core.multiarray._get_madvise_hugepage())"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if "AttributeError" in r.stderr:
        pytest.skip("this numpy has no madvise hugepage switch")
    assert r.stdout.strip() == "True", r.stderr


def test_eye_with_ortho_needs_an_ortho_height():
    # it used to render a perspective view silently
    with pytest.raises(lineart.OptionError, match="--ortho with --eye needs --ortho-height"):
        Options(eye=(3, 3, 3), ortho=True)
    cam = lineart.render(DATA / "nut.ply", eye=(0.1, -0.1, 0.1), ortho_height=0.05, size=(64, 64)).camera
    assert cam.fov_deg is None and cam.ortho_height == 0.05


def test_a_misspelt_layer_names_the_layers():
    d = lineart.render(DATA / "nut.ply", size=(200, 200))
    assert len(d.paths("hidden")) == 0  # a layer lineart makes, absent here
    assert len(d.paths("hatch-shadow")) == 0
    with pytest.raises(lineart.OptionError, match=r"no layer 'silhoutte'.*silhouette"):
        d.paths("silhoutte")


def test_a_page_given_to_a_drawing_already_on_a_page_is_refused():
    d = lineart.render(DATA / "nut.ply", size=(200, 200), plot=True)  # on A4 in mm
    with pytest.raises(lineart.OptionError, match="already laid out on its page"):
        d.svg_string(page="A3")
    assert d.svg_string() == d.svg_string(page=d.page)


def test_front_ends_only_parse_and_print():
    """No front end builds a drawing itself: each calls the recipe."""
    for module in ("cli.py", "vpype_plugin.py"):
        text = (PACKAGE / module).read_text(encoding="utf-8")
        assert "make(" in text
        for engine_call in ("prepare(", ".draw(", "sheet(", "scaled_tone_options("):
            assert engine_call not in text, (module, engine_call)


def test_python_dash_m_lineart_is_the_command():
    r = subprocess.run([sys.executable, "-m", "lineart", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"lineart {lineart.__version__}"
    r = subprocess.run(
        [sys.executable, "-m", "lineart", "render", "no-such.stl", "-o", "x.svg"], capture_output=True, text=True
    )
    assert r.returncode == 2 and r.stderr.startswith("lineart: error: ") and r.stderr.count("\n") == 1
