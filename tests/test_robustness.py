"""Bad and messy input never crashes, never hangs, never corrupts (issue 6).

Table-driven: every kind of bad file, messy geometry, bad camera and failing output, through the
CLI (``lineart render`` / ``lineart info``, in process) and the Python API. Each failure case
checks the exit status (2), the one ``lineart: error: ...`` line (naming the file, saying what is
wrong), that the API raises a :class:`lineart.LineartError` with the same message, that no output
or temporary file is left behind and that nothing printed a traceback. Cases already covered in
``test_cli_core.py`` / ``test_mesh.py`` / ``test_render.py`` are not repeated here.
"""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import trimesh
from lxml import etree

import lineart
from lineart.cli import main
from lineart.core.errors import LineartError, MeshError, OutputError

DATA = Path(__file__).parent / "data"
SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"


class Hang(BaseException):
    """Raised by the alarm: a BaseException, so no ``except Exception`` in the code swallows it."""


@pytest.fixture(autouse=True)
def no_hang():
    """Fail (instead of hanging the suite) when one case takes more than 120 s."""

    def on_alarm(signum, frame):
        raise Hang("case did not finish within 120 s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(120)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def cli(capsys, *args) -> tuple[int, str, str]:
    """Run ``lineart ARGS`` in this process; returns (status, stdout, stderr)."""
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return int(code), out, err


def one_error(code: int, err: str, *needles: str) -> str:
    """Status 2, exactly one ``lineart: error:`` line containing every needle, no traceback."""
    assert code == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("lineart: error: "), err
    for n in needles:
        assert re.search(n, lines[0], re.IGNORECASE), f"{n!r} not in {lines[0]!r}"
    return lines[0]


def leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def svg_coordinates(text: str) -> tuple[etree._Element, np.ndarray]:
    """Parse an SVG (lxml) and return its root and every path coordinate, (N, 2)."""
    root = etree.fromstring(text.encode())
    nums = []
    for p in root.iter(f"{SVG}path"):
        nums += re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf", p.get("d"), re.IGNORECASE)
    return root, np.array([float(x) for x in nums]).reshape(-1, 2)


def assert_valid_in_view(text: str) -> np.ndarray:
    """The SVG parses; every coordinate is finite and inside the viewBox. Returns them."""
    root, xy = svg_coordinates(text)
    x0, y0, w, h = map(float, root.get("viewBox").split())
    assert np.isfinite(xy).all()
    assert (xy[:, 0] >= x0 - 1e-3).all() and (xy[:, 0] <= x0 + w + 1e-3).all()
    assert (xy[:, 1] >= y0 - 1e-3).all() and (xy[:, 1] <= y0 + h + 1e-3).all()
    return xy


def layer_names(text: str) -> list[str]:
    root = etree.fromstring(text.encode())
    return [g.get(f"{INK}label") for g in root.iter(f"{SVG}g") if g.get(f"{INK}groupmode") == "layer"]


# ====================================================================== files that are not meshes

ICO = trimesh.creation.icosphere(3)  # 1,280 faces


def _half(data: bytes) -> bytes:
    return data[: len(data) // 2]


def _write(name: str, data: bytes | str) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        p = d / name
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        return p

    return make


def _random(name: str, seed: int) -> Callable[[Path], Path]:
    return _write(name, np.random.default_rng(seed).bytes(4096))


def _fifo(d: Path) -> Path:
    p = d / "pipe.stl"
    os.mkfifo(p)
    return p


def _directory_named_stl(d: Path) -> Path:
    p = d / "looks_like.stl"
    p.mkdir()
    return p


def _ply_header(vertex: int, face: int, fmt: str = "binary_little_endian") -> bytes:
    return (
        f"ply\nformat {fmt} 1.0\nelement vertex {vertex}\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {face}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()


def _stl_ascii(mesh: trimesh.Trimesh) -> str:
    return trimesh.exchange.stl.export_stl_ascii(mesh)


def _glb(scene_or_mesh) -> bytes:
    return trimesh.Scene(scene_or_mesh).export(file_type="glb")


_EMPTY_GLTF = json.dumps(
    {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "empty"}]}
)
_OBJ_TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
_DXF_LINE = (
    "0\nSECTION\n2\nENTITIES\n0\nLINE\n8\n0\n10\n0.0\n20\n0.0\n30\n0.0\n11\n1.0\n21\n1.0\n31\n0.0\n0\nENDSEC\n0\nEOF\n"
)
_SVG_PATH = '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><path d="M0,0 L5,5 L10,0"/></svg>'


@dataclass
class Case:
    """A bad input: how to make it, what the error line must say, extra CLI / API options."""

    make: Callable[[Path], Path]
    needles: tuple[str, ...]
    cli_args: tuple[str, ...] = ()
    api_kwargs: dict = field(default_factory=dict)


READ_FAILED = r"cannot read|no triangle faces|not an STL"

INPUT_CASES: dict[str, Case] = {
    # truncated files: cut in half
    "truncated-binary-stl": Case(
        _write("half.stl", _half(ICO.export(file_type="stl"))),
        (r"not a complete binary STL", "1,280 triangles", "truncated"),
    ),
    "truncated-binary-ply": Case(
        _write("half.ply", _half(ICO.export(file_type="ply"))),
        (r"not a complete binary PLY", "1,280 faces", "truncated"),
    ),
    "truncated-glb": Case(_write("half.glb", _half(_glb(ICO))), (r"not a complete GLB", "truncated")),
    "truncated-ascii-stl": Case(_write("half_ascii.stl", _half(_stl_ascii(ICO).encode())), ("endsolid", "truncated")),
    "truncated-ascii-ply": Case(
        _write("half_ascii.ply", _half(ICO.export(file_type="ply", encoding="ascii"))), ("1,280 faces", "truncated")
    ),
    "truncated-off": Case(
        _write("half.off", _half(ICO.export(file_type="off").encode())), ("1,280 faces", "truncated")
    ),
    # the content of one format behind the extension of another
    "stl-named-obj": Case(_write("stl.obj", ICO.export(file_type="stl")), ("looks like STL", "wrong extension")),
    "ply-named-stl": Case(_write("ply.stl", ICO.export(file_type="ply")), ("looks like PLY", "wrong extension")),
    "obj-named-ply": Case(_write("obj.ply", ICO.export(file_type="obj")), ("looks like OBJ", "wrong extension")),
    "off-named-glb": Case(_write("off.glb", ICO.export(file_type="off")), ("looks like OFF", "wrong extension")),
    "glb-named-off": Case(_write("glb.off", _glb(ICO)), ("looks like GLB", "wrong extension")),
    "text-named-stl": Case(_write("words.stl", "hello world\n" * 20), ("not an STL file",)),
    "no-extension": Case(_write("noext", ICO.export(file_type="stl")), ("not supported",)),
    "unknown-extension": Case(_write("mesh.qqq", "v 0 0 0\n"), ("not supported",)),
    # random bytes behind every extension
    **{
        f"random-bytes-{ext}": Case(_random(f"random.{ext}", seed), (READ_FAILED,))
        for seed, ext in enumerate(("stl", "ply", "obj", "off", "glb", "gltf", "3mf", "dxf", "svg", "xyz", "dae"))
    },
    # not regular files: must never block on reading
    "fifo": Case(_fifo, ("not a regular file",)),
    "name-too-long": Case(lambda d: d / ("x" * 300 + ".stl"), ("File name too long",)),
    "device": Case(lambda d: Path("/dev/zero"), ("not a regular file",)),
    "directory-named-stl": Case(_directory_named_stl, ("is a directory",)),
    # files without faces
    "scene-without-geometry": Case(_write("empty.gltf", _EMPTY_GLTF), ("no triangle faces",)),
    "point-cloud-glb": Case(
        _write("points.glb", _glb(trimesh.PointCloud(np.random.default_rng(1).random((20, 3))))), ("no triangle faces",)
    ),
    "point-cloud-obj": Case(_write("points.obj", _OBJ_TRI), ("no triangle faces",)),
    "point-cloud-xyz": Case(_write("points.xyz", "0 0 0\n1 0 0\n0 1 0\n1 1 1\n"), ("no triangle faces",)),
    "lines-only-obj": Case(_write("lines.obj", _OBJ_TRI + "l 1 2\nl 2 3\n"), ("no triangle faces",)),
    "lines-only-dxf": Case(_write("lines.dxf", _DXF_LINE), ("no triangle faces",)),
    "path-only-svg": Case(_write("path.svg", _SVG_PATH), (r"no triangle faces|not supported",)),
    "path-only-glb": Case(
        _write("path.glb", _glb(trimesh.load_path(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.0]])))),
        ("no triangle faces",),
    ),
    "degenerate-faces-only-obj": Case(
        _write("degenerate.obj", _OBJ_TRI + "f 1 1 2\nf 2 3 3\n"), ("nothing left after cleaning",)
    ),
    # geometry with nothing to draw
    "zero-area-mesh": Case(
        _write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\nf 1 2 4\n"),
        ("nothing left after cleaning", "degenerate"),
    ),
    "single-point-mesh": Case(_write("point.obj", "v 1 2 3\nv 1 2 3\nv 1 2 3\nf 1 2 3\n"), ("all vertices coincide",)),
    "index-out-of-range": Case(_write("badindex.obj", _OBJ_TRI + "f 1 2 9\n"), ("out of",)),
    "infinite-coordinate": Case(
        _write("inf.obj", _OBJ_TRI + "v 0 0 inf\nf 1 2 3\nf 1 2 4\n"),
        ("1 vertices have NaN or infinite", "1 faces use them", "--drop-nan"),
    ),
    "all-faces-nan-dropped": Case(
        _write("allnan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        ("every face uses a vertex with NaN",),
        ("--drop-nan",),
        {"drop_nan": True},
    ),
    # headers that lie: refused from the header, before any parser allocates for them
    "ply-declares-2e9-faces": Case(
        _write("liar_faces.ply", _ply_header(3, 2_000_000_000, "ascii") + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        ("2,000,000,000 triangles", "limit of 50,000,000", "--max-faces"),
    ),
    "ply-declares-4e9-vertices": Case(
        _write("liar_vertices.ply", _ply_header(4_000_000_000, 1) + bytes(64)),
        ("not a complete binary PLY", "4,000,000,000 vertices"),
    ),
    "off-declares-1e9-faces": Case(
        _write("liar.off", "OFF\n3 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), ("1,000,000,000 triangles",)
    ),
    "stl-declares-4e9-triangles": Case(
        _write("liar.stl", bytes(80) + (4_000_000_000).to_bytes(4, "little") + bytes(100)),
        ("not a complete binary STL", "4,000,000,000 triangles"),
    ),
    # --max-faces: from the header (binary STL, PLY) or after parsing (OBJ), before cleaning
    "max-faces-stl-header": Case(
        _write("ico.stl", ICO.export(file_type="stl")),
        ("1,280 triangles", "its header says", "limit of 1,000", "--max-faces"),
        ("--max-faces", "1000"),
        {"max_faces": 1000},
    ),
    "max-faces-ply-header": Case(
        _write("ico.ply", ICO.export(file_type="ply")),
        ("1,280 triangles", "limit of 1,279"),
        ("--max-faces", "1279"),
        {"max_faces": 1279},
    ),
    "max-faces-obj": Case(
        _write("ico.obj", ICO.export(file_type="obj")),
        ("1,280 triangles", "limit of 100"),
        ("--max-faces", "100"),
        {"max_faces": 100},
    ),
}


@pytest.mark.parametrize("name", list(INPUT_CASES))
def test_bad_input_file(tmp_path, capsys, name):
    """render and info: status 2, one line naming the file, the API raises the same message."""
    case = INPUT_CASES[name]
    src = tmp_path / "src"
    src.mkdir()
    path = case.make(src)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    before = leftovers(src)
    code, out, err = cli(capsys, "render", path, "-o", out_dir / "o.svg", "-q", *case.cli_args)
    line = one_error(code, err, re.escape(path.name), *case.needles)
    assert out == ""
    code, out, err = cli(capsys, "info", path, *case.cli_args)
    assert one_error(code, err) == line and out == ""
    with pytest.raises(LineartError) as exc:
        lineart.Renderer(path, **case.api_kwargs)
    assert isinstance(exc.value, MeshError)
    assert f"lineart: error: {exc.value}" == line
    assert leftovers(out_dir) == [] and leftovers(src) == before  # nothing written, nothing changed


def test_max_faces_on_in_memory_meshes_and_option_values(capsys, tmp_path):
    box = trimesh.creation.box()
    with pytest.raises(MeshError, match="12 triangles, more than the limit of 11"):
        lineart.load(box, max_faces=11)
    mesh = lineart.load(box)
    with pytest.raises(MeshError, match="12 triangles, more than the limit of 5"):
        lineart.Renderer(mesh, max_faces=5)
    with pytest.raises(MeshError, match="limit of 5"):
        lineart.render(box, max_faces=5)
    assert lineart.load(box, max_faces=12).n_faces == 12  # the limit itself is allowed
    assert lineart.load(box, max_faces=None).n_faces == 12
    for bad in (0, -3, 2.5, "10"):
        with pytest.raises(lineart.OptionError, match="max faces"):
            lineart.load(box, max_faces=bad)
    p = tmp_path / "box.stl"
    box.export(p)
    code, _, err = cli(capsys, "render", p, "-o", tmp_path / "o.svg", "--max-faces", "0")
    one_error(code, err, "--max-faces must be 1 or more")
    code, _, err = cli(capsys, "render", p, "-o", tmp_path / "o.svg", "--max-faces", "lots")
    one_error(code, err, "--max-faces", "whole number")
    assert not (tmp_path / "o.svg").exists()


def test_max_faces_is_checked_before_parsing(monkeypatch, tmp_path):
    """A binary STL or PLY over the limit is refused from its header: the parser never runs."""
    p = tmp_path / "ico.ply"
    ICO.export(p)

    def parser_must_not_run(*a, **k):
        raise AssertionError("the file was parsed")

    monkeypatch.setattr(trimesh, "load_scene", parser_must_not_run)
    with pytest.raises(MeshError, match="its header says"):
        lineart.load(p, max_faces=10)


def test_drop_nan_drops_faces_with_a_warning(tmp_path, capsys):
    box = trimesh.creation.box()
    v = box.vertices.copy()
    v[0] = [np.nan, 0, np.inf]
    p = tmp_path / "nan.ply"
    trimesh.Trimesh(v, box.faces, process=False).export(p)
    n_bad = int((box.faces == 0).any(axis=1).sum())
    m = lineart.load(p, drop_nan=True)
    assert m.n_faces == 12 - n_bad and np.isfinite(m.vertices).all()
    note = f"dropped {n_bad} faces using 1 vertices with NaN or infinite coordinates"
    assert note in str(m.report)
    d = lineart.render(p, drop_nan=True, size=(200, 200))
    assert d.warnings[0] == f"nan.ply: {note}"
    assert lineart.render(m, size=(200, 200)).warnings[0] == f"nan.ply: {note}"  # a loaded Mesh keeps it
    out = tmp_path / "o.svg"
    code, _, err = cli(capsys, "render", p, "-o", out, "-q", "--drop-nan")
    assert code == 0 and err.strip() == f"lineart: warning: nan.ply: {note}"
    assert_valid_in_view(out.read_text())
    code, stdout, err = cli(capsys, "info", p, "--drop-nan")
    assert code == 0 and note in stdout and "warning" in err


def test_unreadable_file_via_access_check(tmp_path, capsys, monkeypatch):
    """``os.access`` says no (what chmod 000 does for a normal user; root reads anything)."""
    p = tmp_path / "secret.stl"
    trimesh.creation.box().export(p)
    real = os.access
    monkeypatch.setattr(os, "access", lambda q, mode, **k: False if Path(q) == p else real(q, mode, **k))
    code, _, err = cli(capsys, "render", p, "-o", tmp_path / "o.svg")
    one_error(code, err, "secret.stl: permission denied")
    with pytest.raises(MeshError, match=r"secret\.stl: permission denied"):
        lineart.load(p)
    assert not (tmp_path / "o.svg").exists()


@pytest.mark.parametrize("where", ["header", "parser"])
def test_unreadable_file_via_permission_error_at_open(tmp_path, monkeypatch, where):
    """``os.access`` says yes but opening fails (ACLs, network file systems, root squash)."""
    p = tmp_path / "secret.stl"
    trimesh.creation.box().export(p)
    if where == "header":
        import builtins

        real_open = builtins.open

        def fake_open(file, *a, **k):
            if str(file) == str(p):
                raise PermissionError(errno.EACCES, "Permission denied", str(p))
            return real_open(file, *a, **k)

        monkeypatch.setattr(builtins, "open", fake_open)
    else:

        def fake_load(*a, **k):
            raise PermissionError(errno.EACCES, "Permission denied", str(p))

        monkeypatch.setattr(trimesh, "load_scene", fake_load)
    with pytest.raises(MeshError, match=r"secret\.stl: permission denied"):
        lineart.load(p)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads files whatever their mode (chmod 000 stays readable)")
def test_unreadable_file_for_real(tmp_path, capsys):
    p = tmp_path / "secret.stl"
    trimesh.creation.box().export(p)
    p.chmod(0)
    try:
        code, _, err = cli(capsys, "render", p, "-o", tmp_path / "o.svg")
        one_error(code, err, "secret.stl: permission denied")
    finally:
        p.chmod(0o644)


def test_huge_ascii_stl_loads(tmp_path):
    """A 6 MB ASCII STL (20,480 facets) reads completely and welds into a closed sphere (the
    ~100 MB one is timed and measured in bench/bench_memory.py)."""
    sphere = trimesh.creation.icosphere(5)
    p = tmp_path / "big_ascii.stl"
    p.write_text(_stl_ascii(sphere))
    assert p.stat().st_size > 5_000_000
    m = lineart.load(p)
    assert m.n_faces == 20_480 and len(m.used_vertices) == len(sphere.vertices)
    assert m.summary()["watertight"]


def test_bad_inputs_in_a_real_process(tmp_path):
    """A few of the cases as the user runs them: a separate process, nothing but one line."""
    for make in (
        INPUT_CASES["truncated-binary-stl"].make,
        INPUT_CASES["fifo"].make,
        INPUT_CASES["random-bytes-glb"].make,
    ):
        path = make(tmp_path)
        p = subprocess.run(
            [sys.executable, "-m", "lineart.cli", "render", str(path), "-o", str(tmp_path / "o.svg")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode == 2 and p.stdout == ""
        assert p.stderr.count("\n") == 1 and p.stderr.startswith(f"lineart: error: {path}"), p.stderr
        assert not (tmp_path / "o.svg").exists()


# ====================================================================== messy geometry that draws


def _mobius(n: int = 48) -> trimesh.Trimesh:
    """A Moebius strip: non-orientable, so no winding is consistent everywhere."""
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rows = [
        np.stack([(1 + w * np.cos(u / 2)) * np.cos(u), (1 + w * np.cos(u / 2)) * np.sin(u), w * np.sin(u / 2)], 1)
        for w in (-0.3, 0.3)
    ]
    f = []
    for i in range(n):
        j = (i + 1) % n
        a, b, c, d = (i, j, i + n, j + n) if j else (i, n, i + n, 0)  # the half twist at the seam
        f += [[a, b, d], [a, d, c]]
    return trimesh.Trimesh(np.concatenate(rows), np.array(f), process=False)


def _shuffled_winding_grid() -> trimesh.Trimesh:
    """An open wavy sheet with every other face flipped."""
    x, y = np.meshgrid(np.linspace(-1, 1, 12), np.linspace(-1, 1, 12))
    v = np.stack([x.ravel(), y.ravel(), 0.2 * np.sin(3 * x.ravel()) * np.cos(2 * y.ravel())], 1)
    idx = np.arange(144).reshape(12, 12)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    f = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    f[::2] = f[::2, ::-1]
    return trimesh.Trimesh(v, f, process=False)


def _corner_touching_cubes() -> trimesh.Trimesh:
    a, b = trimesh.creation.box(), trimesh.creation.box()
    b.apply_translation([1, 1, 1])  # one shared corner: a non-manifold vertex
    return trimesh.util.concatenate([a, b])


def _fins() -> trimesh.Trimesh:
    """Three quads on one edge (a non-manifold edge), plus duplicate and degenerate faces."""
    v = np.array(
        [[0, 0, 0], [0, 0, 1], [1, 0, 0], [1, 0, 1], [-0.5, 0.8, 0], [-0.5, 0.8, 1], [-0.5, -0.8, 0], [-0.5, -0.8, 1]],
        float,
    )
    f = [[0, 2, 3], [0, 3, 1], [0, 1, 5], [0, 5, 4], [0, 6, 7], [0, 7, 1], [0, 2, 3], [3, 2, 0], [0, 0, 1]]
    return trimesh.Trimesh(v, np.array(f), process=False)


def _self_intersecting() -> trimesh.Trimesh:
    a = trimesh.creation.box(extents=[2, 1, 1])
    b = trimesh.creation.box(extents=[1, 2, 1])
    b.apply_transform(trimesh.transformations.rotation_matrix(0.3, [0, 0, 1]))
    b.apply_translation([0.2, 0.1, 0.4])
    return trimesh.util.concatenate([a, b])  # one part whose surface passes through itself


def _hemisphere() -> trimesh.Trimesh:
    s = trimesh.creation.icosphere(3)
    keep = s.triangles_center[:, 2] > 0
    return trimesh.Trimesh(s.vertices, s.faces[keep], process=False)


@pytest.mark.parametrize(
    "name, make, args, info, layers",
    [
        ("mobius", _mobius, ["--view", "iso"], r"cleaning: \d+ flipped faces", {"border"}),
        ("shuffled-winding", _shuffled_winding_grid, ["--view", "iso"], "cleaning: 121 flipped faces", {"border"}),
        (
            "corner-touching-cubes",
            _corner_touching_cubes,
            ["--view", "front"],
            "cleaning: 1 welded vertices",
            {"silhouette"},
        ),
        (
            "fins-duplicates-degenerate",
            _fins,
            ["--view", "left"],
            r"non-manifold edges: 1\n(?s:.*)cleaning: 1 degenerate faces, 2 duplicate faces",
            {"border", "crease"},
        ),
        (
            "self-intersecting",
            _self_intersecting,
            ["--view", "iso"],
            "cleaning: nothing to clean",
            {"intersection", "silhouette"},
        ),
        ("open-surface-from-behind", _hemisphere, ["--view", "bottom"], "border edges: 48", {"border"}),
        (
            "open-surface-from-inside",
            _hemisphere,
            ["--eye", "0,0,0.5", "--target", "0,0,-1", "--up", "0,1,0", "--fov", "150"],
            "border edges: 48",
            {"border"},
        ),
    ],
)
def test_messy_geometry_draws(tmp_path, capsys, name, make, args, info, layers):
    """Exit 0, no message, an SVG with finite in-view coordinates and the expected layers, and
    ``info`` says what cleaning changed (e.g. which faces were flipped)."""
    p = tmp_path / f"{name}.ply"
    make().export(p)
    out = tmp_path / "o.svg"
    code, _, err = cli(capsys, "render", p, "-o", out, "-q", "--size", "300x300", *args)
    assert code == 0 and err == "", err
    text = out.read_text()
    assert len(assert_valid_in_view(text)) > 0
    assert layers <= set(layer_names(text))
    code, stdout, err = cli(capsys, "info", p)
    assert code == 0 and err == ""
    assert re.search(info, stdout), stdout


def _write_ply_double(path: Path, v: np.ndarray, f: np.ndarray) -> None:
    """Binary PLY with float64 coordinates (trimesh writes float32)."""
    header = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\nproperty double x\n"
        f"property double y\nproperty double z\nelement face {len(f)}\n"
        f"property list uchar int vertex_indices\nend_header\n"
    )
    rows = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    rows["n"], rows["i"] = 3, f
    path.write_bytes(header.encode() + np.ascontiguousarray(v, dtype="<f8").tobytes() + rows.tobytes())


@pytest.mark.parametrize(
    "scale, offset",
    [
        (1e-9, (0, 0, 0)),
        (1e-6, (0, 0, 0)),
        (1e6, (0, 0, 0)),
        (1e9, (0, 0, 0)),
        (1.0, (1e6, -2e6, 5e5)),
        (1e-3, (1e6, 1e6, 1e6)),
    ],
)
def test_scaled_and_far_off_files_draw_the_same(tmp_path, scale, offset):
    """The same mesh scaled by 1e-9 ... 1e9 or moved 1e6 away, stored as a PLY with double
    coordinates and drawn with the camera moved alike, gives the same paths within 0.01 px."""
    base = trimesh.load(DATA / "pinion.off", process=False)
    ref = lineart.render(base, view="iso", size=(400, 400))
    v = base.vertices * scale + np.asarray(offset, float)
    p = tmp_path / "moved.ply"
    _write_ply_double(p, v, base.faces)
    assert np.array_equal(lineart.load(p, clean=False).vertices, v)  # float64 all the way
    c = ref.camera
    cam = lineart.Camera(
        eye=c.eye * scale + offset,
        target=c.target * scale + offset,
        up=c.up,
        fov_deg=c.fov_deg,
        ortho_height=None,
        width=400,
        height=400,
    )
    d = lineart.render(p, cam)
    for name in ("silhouette", "crease", "border"):
        a, b = ref.paths(name), d.paths(name)
        assert len(a) == len(b)
        if len(a.vertices):  # every vertex of each drawing lies on the other's paths (0.01 px)
            assert _distance_to_paths(a.vertices, b).max() < 0.01
            assert _distance_to_paths(b.vertices, a).max() < 0.01


def _distance_to_paths(points: np.ndarray, paths) -> np.ndarray:
    """(N,) distance in px from each point to the nearest segment of ``paths``."""
    segs = []
    for i in range(len(paths)):
        poly = paths[i] if not paths.closed[i] else np.vstack([paths[i], paths[i][:1]])
        segs.append(np.stack([poly[:-1], poly[1:]], axis=1) if len(poly) > 1 else np.stack([poly, poly], axis=1))
    s = np.concatenate(segs)
    a, ab = s[None, :, 0], s[None, :, 1] - s[None, :, 0]
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0, 1)
    return np.linalg.norm(a + t[..., None] * ab - points[:, None], axis=-1).min(axis=1)


# ====================================================================== cameras


def _cam_file(d: Path, **kw) -> Path:
    cam = {
        "eye": [3, -4, 2],
        "target": [0, 0, 0],
        "up": [0, 0, 1],
        "fov_deg": 30.0,
        "ortho_height": None,
        "width": 200,
        "height": 200,
    }
    cam.update(kw)
    p = d / "cam.json"
    p.write_text(json.dumps(cam))
    return p


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--eye", "3,3,3", "--fov", "0"], ["fov", "got 0"]),
        (["--eye", "3,3,3", "--fov", "-10"], ["fov", "got -10"]),
        (["--eye", "3,3,3", "--fov", "180"], ["fov", "got 180"]),
        (["--fov", "0"], ["fov"]),
        (["--fov", "nan"], ["fov"]),
        (["--eye", "3,3,3", "--ortho-height", "0"], ["ortho_height", "positive"]),
        (["--eye", "3,3,3", "--ortho-height", "-1"], ["ortho_height", "positive"]),
        (["--eye", "nan,0,0"], ["finite"]),
        (["--eye", "1e400,0,0"], ["finite"]),
        (["--eye", "1e300,0,5"], ["within 1e\\+100 of the origin"]),  # was "up ... parallel", a numpy warning
        (["--eye", "0,0,5", "--target", "0,0,0", "--up", "0,0,-2"], ["parallel"]),
        (["--eye", "1,2,3", "--target", "1,2,3"], ["eye equals its target"]),
        (["--eye", "0,0,5", "--up", "0,0,0"], ["up vector is zero"]),
        (["--camera", "{d}/cam.json"], ["fov_deg", "got 0"]),
    ],
)
def test_bad_cameras(tmp_path, capsys, args, needles):
    p = tmp_path / "cube.stl"
    trimesh.creation.box().export(p)
    _cam_file(tmp_path, fov_deg=0)
    out = tmp_path / "o.svg"
    code, _, err = cli(capsys, "render", p, "-o", out, "-q", *[a.format(d=tmp_path) for a in args])
    one_error(code, err, "camera|fov", *needles)
    assert not out.exists()


@pytest.mark.parametrize("fov", [0.0, -1.0, 180.0, 200.0, float("nan"), float("inf")])
def test_bad_fov_in_the_api(fov):
    with pytest.raises(lineart.CameraError, match="fov"):
        lineart.render(trimesh.creation.box(), fov_deg=fov)
    with pytest.raises(lineart.CameraError, match="fov"):
        lineart.Camera(
            eye=(3, 3, 3), target=(0, 0, 0), up=(0, 0, 1), fov_deg=fov, ortho_height=None, width=100, height=100
        )


@pytest.mark.parametrize(
    "name, args, drawn",
    [
        ("inside", ["--eye", "0,0,0", "--target", "1,0.3,0.2", "--fov", "100"], True),
        ("inside-ortho", ["--eye", "0,0,0", "--target", "1,0.3,0.2", "--ortho-height", "20"], True),
        ("partly-behind", ["--eye", "0,-3,0.2", "--target", "0,10,0.2", "--fov", "60"], True),
        ("grazing-wide-fov", ["--eye", "0,-3,0", "--target", "0,0,0", "--fov", "179"], None),
    ],
)
def test_camera_inside_or_partly_behind(tmp_path, capsys, name, args, drawn):
    """Interior views are drawn as seen; geometry behind the eye is clipped, never wrapped."""
    room = trimesh.creation.box(extents=[10, 10, 10]) if "inside" in name else trimesh.creation.box(extents=[1, 40, 1])
    p = tmp_path / "m.stl"
    room.export(p)
    out = tmp_path / "o.svg"
    code, _, err = cli(capsys, "render", p, "-o", out, "-q", "--size", "320x240", *args)
    assert code == 0 and "error" not in err
    xy = assert_valid_in_view(out.read_text())
    if drawn:
        assert len(xy) > 0 and err == ""


def test_mesh_entirely_outside_the_view(tmp_path, capsys):
    """Exit 0, a valid SVG with no layer, one warning line."""
    p = tmp_path / "cube.stl"
    trimesh.creation.box().export(p)
    out = tmp_path / "o.svg"
    code, _, err = cli(capsys, "render", p, "-o", out, "--eye", "0,-5,0", "--target", "0,-10,0", "-q")
    assert code == 0
    assert err.splitlines() == ["lineart: warning: nothing of the mesh is visible from this camera (empty drawing)"]
    text = out.read_text()
    root, xy = svg_coordinates(text)
    assert root.tag == f"{SVG}svg" and len(xy) == 0 and layer_names(text) == []
    assert lineart.output.svg.read_metadata(text)["camera"]["eye"] == [0.0, -5.0, 0.0]


# ====================================================================== output


@pytest.fixture
def cube(tmp_path) -> Path:
    p = tmp_path / "cube.stl"
    trimesh.creation.box().export(p)
    return p


def test_output_parent_is_a_file(tmp_path, capsys, cube):
    code, _, err = cli(capsys, "render", cube, "-o", tmp_path / "cube.stl" / "o.svg")
    one_error(code, err, "cannot write .*cube.stl/o.svg", "cube.stl is not a directory")


def test_output_name_too_long(tmp_path, capsys, cube):
    out = tmp_path / ("x" * 300 + ".svg")
    code, _, err = cli(capsys, "render", cube, "-o", out)
    one_error(code, err, "cannot write .*xxx.svg: File name too long")
    assert leftovers(tmp_path) == ["cube.stl"]


def test_api_output_name_too_long_is_an_output_error(tmp_path, cube):
    with pytest.raises(OutputError, match="File name too long"):
        lineart.render(cube, size=(64, 64)).to_svg(tmp_path / ("y" * 300 + ".svg"))


def test_output_is_a_directory(tmp_path, capsys, cube):
    (tmp_path / "o.svg").mkdir()
    code, _, err = cli(capsys, "render", cube, "-o", tmp_path / "o.svg")
    one_error(code, err, "o.svg: it is a directory")
    assert leftovers(tmp_path / "o.svg") == []


def test_output_directory_not_writable(tmp_path, capsys, cube, monkeypatch):
    """Refused before the mesh is even loaded (``os.access``; root may write anywhere, so the
    check is patched here, and the real case is below)."""
    out_dir = tmp_path / "ro"
    out_dir.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda q, mode, **k: False if Path(q) == out_dir else real(q, mode, **k))
    monkeypatch.setattr(lineart.renderer, "read", lambda *a, **k: pytest.fail("the mesh was loaded"))
    code, _, err = cli(capsys, "render", cube, "-o", out_dir / "o.svg")
    one_error(code, err, "cannot write .*ro/o.svg: directory .*ro is not writable")
    assert leftovers(out_dir) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only directory")
def test_output_directory_not_writable_for_real(tmp_path, capsys, cube):
    out_dir = tmp_path / "ro"
    out_dir.mkdir(mode=0o555)
    try:
        code, _, err = cli(capsys, "render", cube, "-o", out_dir / "o.svg")
        one_error(code, err, "not writable")
        assert leftovers(out_dir) == []
    finally:
        out_dir.chmod(0o755)


def test_permission_error_at_write_time(tmp_path, capsys, cube, monkeypatch):
    """The directory looked writable but creating the file fails (e.g. a race, ACLs)."""
    import tempfile

    def refuse(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    code, _, err = cli(capsys, "render", cube, "-o", tmp_path / "o.svg", "-q")
    one_error(code, err, "cannot write .*o.svg: Permission denied")
    with pytest.raises(OutputError, match="Permission denied"):
        lineart.render(cube).to_svg(tmp_path / "o.svg")
    assert leftovers(tmp_path) == ["cube.stl"]


class _Disk:
    """Stands in for ``os`` inside :mod:`lineart.core.atomic`: files it opens write through ``write``."""

    def __init__(self, write: Callable) -> None:
        self._write = write

    def __getattr__(self, name):
        return getattr(os, name)

    def fdopen(self, fd, mode="r", *a, **k):
        fh = os.fdopen(fd, mode, *a, **k)
        outer = self

        class File:
            def __enter__(self):
                return self

            def __exit__(self, *exc):
                fh.close()

            def write(self, data):
                return outer._write(fh, data)

            def __getattr__(self, name):
                return getattr(fh, name)

        return File()


@pytest.mark.parametrize("kind", ["svg", "png"])
def test_disk_full_keeps_the_old_file_and_leaves_no_partial_one(tmp_path, capsys, cube, monkeypatch, kind):
    import lineart.core.atomic

    out = tmp_path / f"o.{kind}"
    out.write_bytes(b"old")

    def half_then_enospc(fh, data):
        fh.write(data[: len(data) // 2])
        fh.flush()
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(lineart.core.atomic, "os", _Disk(half_then_enospc))
    code, _, err = cli(capsys, "render", cube, "-o", out, "-q")
    one_error(code, err, f"cannot write .*o.{kind}: No space left on device")
    assert out.read_bytes() == b"old"
    assert leftovers(tmp_path) == sorted(["cube.stl", f"o.{kind}"])  # no temporary file left


def test_existing_file_is_replaced_only_when_the_new_one_is_complete(tmp_path, capsys, cube, monkeypatch):
    import lineart.core.atomic

    out = tmp_path / "o.svg"
    out.write_text("old")
    seen = []

    def check_then_write(fh, data):
        seen.append(out.read_text())  # while the new file is being written, the old one is intact
        return fh.write(data)

    monkeypatch.setattr(lineart.core.atomic, "os", _Disk(check_then_write))
    code, _, err = cli(capsys, "render", cube, "-o", out, "-q")
    assert code == 0 and err == ""
    assert seen == ["old"]
    assert_valid_in_view(out.read_text())
    assert leftovers(tmp_path) == ["cube.stl", "o.svg"]


def test_camera_output_into_a_missing_directory_is_refused_before_the_svg(tmp_path, capsys, cube):
    out = tmp_path / "o.svg"
    code, _, err = cli(capsys, "render", cube, "-o", out, "--save-camera", tmp_path / "nodir" / "cam.json")
    one_error(code, err, "cannot write .*nodir/cam.json: directory .*nodir does not exist")
    assert not out.exists()


def test_real_disk_full(tmp_path, capsys):
    """A 16 KiB tmpfs: the SVG does not fit. Needs root and permission to mount (else skipped)."""
    import shutil

    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a small tmpfs needs root and mount(8)")
    small = tmp_path / "small"
    small.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(small)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        out = small / "o.svg"
        out.write_text("old")
        code, _, err = cli(capsys, "render", DATA / "regr01" / "regr01.obj", "-o", out, "--hidden", "-q")
        one_error(code, err, "No space left on device")
        assert out.read_text() == "old" and leftovers(small) == ["o.svg"]
    finally:
        subprocess.run(["umount", str(small)], check=True)


def test_edges_behind_the_eye_raise_no_numpy_warnings():
    """An open box (no lid) off to the side of a perspective eye, some of its edges passing
    behind it: the fold test of lineart.lines.edges projected those edges to NaN pixels and
    numpy printed 'invalid value encountered in divide' on stderr (an error under ``-W error``).
    Nothing of the box is in view: the drawing is empty, with lineart's own warning."""
    import warnings

    box = trimesh.creation.box(extents=[5.0, 5.0, 3.0])
    box.apply_translation([20.0, -10.0, 1.65])
    open_box = trimesh.Trimesh(box.vertices, box.faces[box.face_normals[:, 2] < 0.5], process=False)
    cam = {"eye": [0.0, -25.0, 1.5], "target": [5.0, -30.0, 1.5], "up": [0, 0, 1], "fov_deg": 60.0}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        drawing = lineart.render(open_box, camera={**cam, "ortho_height": None, "width": 512, "height": 512})
    assert sum(len(layer.paths) for layer in drawing.layers if layer.kind == "lines") == 0
    assert any("nothing of the mesh is visible" in w for w in drawing.warnings)
