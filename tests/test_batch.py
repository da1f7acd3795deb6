"""Batch rendering (``lineart batch``, :mod:`lineart.batch`): identity with single renders,
failure isolation, resume, manifests, turntables, jobs files, Dask."""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import math
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from lineart import batch
from lineart.cli import main
from lineart.core.camera import named_view
from lineart.core.errors import MeshError, OptionError
from lineart.output.svg import read_metadata

DATA = Path(__file__).parent / "data"
MESHES = ("nut.ply", "pinion.off", "openscad_example001.stl")
VIEWS = ("front", "iso", "top")
SIZE = "160x120"


def _need(module: str):
    """Import an optional dependency: skip without it on a bare machine, fail in CI."""
    try:
        return importlib.import_module(module)
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{module} is not installed (CI installs the lineart[dask] extra)")
        pytest.skip(f"{module} is not installed: pip install 'lineart[dask]'")


def _layer_path_counts(svg: str) -> dict[str, int]:
    """Number of <path> elements in each Inkscape layer of an SVG written by lineart."""
    out = {}
    for m in re.finditer(r'<g [^>]*id="layer-([^"]+)"[^>]*>(.*?)</g>', svg, re.S):
        out[m.group(1)] = m.group(2).count("<path ")
    return out


def _load_error(path: Path) -> str:
    """The one-line reason lineart gives for a mesh it cannot load."""
    from lineart.recipe import Renderer

    with pytest.raises(MeshError) as info:
        Renderer(str(path))
    return str(info.value)


@pytest.fixture(scope="module")
def glob_batch(tmp_path_factory):
    """One `lineart batch` over three meshes and a truncated (corrupt) PLY x 3 views, 2 workers."""
    root = tmp_path_factory.mktemp("batch")
    parts = root / "parts"
    parts.mkdir()
    for name in MESHES:
        shutil.copy(DATA / name, parts / name)
    (parts / "broken.ply").write_bytes((DATA / "nut.ply").read_bytes()[:3000])
    out = root / "out"
    argv = [
        "batch",
        "--glob",
        str(parts / "*.*"),
        "--views",
        ",".join(VIEWS),
        "--size",
        SIZE,
        "-o",
        str(out / "{stem}-{view}.svg"),
        "--workers",
        "2",
        "--manifest",
        str(out / "manifest.json"),
        "-q",
    ]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(argv)
    return root, parts, out, argv, (rc, err.getvalue())


def test_batch_is_byte_identical_to_single_renders(glob_batch, tmp_path):
    _root, parts, out, _argv, _rc = glob_batch
    for name in MESHES:
        for view in VIEWS:
            single = tmp_path / f"{name}-{view}.svg"
            assert main(["render", str(parts / name), "-o", str(single), "--view", view, "--size", SIZE, "-q"]) == 0
            made = out / f"{Path(name).stem}-{view}.svg"
            assert made.read_bytes() == single.read_bytes(), made.name
            meta = read_metadata(made.read_text())
            assert re.fullmatch(r"[0-9a-f]{64}", meta["settings"]["job_hash"])


def test_corrupt_file_fails_alone_with_its_reason(glob_batch):
    _root, parts, out, _argv, (rc, stderr) = glob_batch
    assert rc == 1  # a job failed
    manifest = json.loads((out / "manifest.json").read_text())
    status = {(Path(j["input"]).name, j["view"]): j for j in manifest["jobs"]}
    assert len(status) == 4 * len(VIEWS)
    for view in VIEWS:
        bad = status[("broken.ply", view)]
        assert bad["status"] == "failed"
        assert bad["reason"] == _load_error(parts / "broken.ply")
        assert bad["reason"].startswith(f"{parts / 'broken.ply'}: ")
        assert (
            f"lineart: failed: {out / f'broken-{view}.svg'} ({parts / 'broken.ply'}, {view}): {bad['reason']}" in stderr
        )
        assert not (out / f"broken-{view}.svg").exists()
        for name in MESHES:
            assert status[(name, view)]["status"] == "done"
    assert manifest["summary"].startswith("9 done, 3 failed, 0 skipped")
    assert stderr.splitlines()[-1].startswith("lineart batch: 9 done, 3 failed, 0 skipped in ")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["manifest.json"] + [f"{Path(n).stem}-{v}.svg" for n in MESHES for v in VIEWS]
    )  # no partial files


def test_manifest_records_camera_timings_and_counts(glob_batch):
    _root, _parts, out, _argv, _rc = glob_batch
    jobs = json.loads((out / "manifest.json").read_text())["jobs"]
    done = [j for j in jobs if j["status"] == "done"]
    for j in done:
        svg = Path(j["output"]).read_text()
        meta = read_metadata(svg)
        assert j["camera"] == meta["camera"]
        assert j["job_hash"] == meta["settings"]["job_hash"]
        counts = _layer_path_counts(svg)
        assert {k: v for k, v in j["lines"].items() if v} == counts
        assert j["lines_total"] == sum(counts.values()) > 0
        assert {"classify", "visibility", "chain", "svg", "write", "total", "cpu"} <= set(j["seconds"])
        assert not set(batch.MESH_STAGES) & set(j["seconds"])
    # 4 meshes for 2 workers: no mesh is split, so each good mesh is loaded exactly once
    for name in MESHES:
        paid = [j for j in done if Path(j["input"]).name == name and j["mesh_seconds"]]
        assert len(paid) == 1 and set(paid[0]["mesh_seconds"]) == set(batch.MESH_STAGES)


def test_resume_does_no_work_the_second_time(tmp_path):
    parts = tmp_path / "parts"
    parts.mkdir()
    for name in ("nut.ply", "pinion.off"):
        shutil.copy(DATA / name, parts / name)
    out = tmp_path / "out"
    argv = [
        "batch",
        "--glob",
        str(parts / "*"),
        "--views",
        "front,top",
        "--size",
        SIZE,
        "-o",
        str(out / "{stem}-{view}.svg"),
        "--workers",
        "2",
        "-q",
        "--resume",
    ]
    csv_path = tmp_path / "m.csv"
    assert main(argv + ["--manifest", str(csv_path)]) == 0
    assert csv_path.read_text().count("\n") == 1 + 4 and ",done," in csv_path.read_text()
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()}

    plan = batch.plan(
        {
            "meshes": [str(parts / "*")],
            "views": ["front", "top"],
            "size": SIZE,
            "output": str(out / "{stem}-{view}.svg"),
        }
    )
    calls = []
    report = batch.run(plan.jobs, workers=2, resume=True, on_result=calls.append)
    assert [r.status for r in report.results] == ["skipped"] * 4 and len(calls) == 4
    assert report.backend == "local" and report.done == []
    assert {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in out.iterdir()} == before

    # an incomplete output (cut short by anything but lineart) is made again
    cut = out / "nut-front.svg"
    cut.write_bytes(before["nut-front.svg"][1][:500])
    report = batch.run(plan.jobs, workers=2, resume=True)
    assert [(Path(r.job.output).name, r.status) for r in report.results if r.status != "skipped"] == [
        ("nut-front.svg", "done")
    ]
    assert cut.read_bytes() == before["nut-front.svg"][1]

    # a changed input re-renders its own jobs only; a changed setting re-renders everything
    with open(parts / "pinion.off", "a") as fh:
        fh.write("\n")
    report = batch.run(plan.jobs, workers=2, resume=True)
    assert {(Path(r.job.mesh).name, r.status) for r in report.results} == {
        ("nut.ply", "skipped"),
        ("pinion.off", "done"),
    }
    assert main(argv + ["--crease", "45"]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert all(after[k] != before[k][0] for k in before)


def test_unwritable_output_fails_its_jobs_only(tmp_path):
    (tmp_path / "pinion").write_text("a file where a folder should be")
    plan = batch.plan(
        {
            "meshes": [str(DATA / "nut.ply"), str(DATA / "pinion.off")],
            "views": ["iso", "top"],
            "size": SIZE,
            "output": str(tmp_path / "{stem}" / "{view}.svg"),
        }
    )
    report = batch.run(plan.jobs, workers=1)
    assert [(Path(r.job.mesh).name, r.status) for r in report.results] == [
        ("nut.ply", "done"),
        ("nut.ply", "done"),
        ("pinion.off", "failed"),
        ("pinion.off", "failed"),
    ]
    assert report.failed[0].reason.startswith(f"cannot create the folder of {tmp_path / 'pinion' / 'iso.svg'}")
    assert sorted(p.name for p in (tmp_path / "nut").iterdir()) == ["iso.svg", "top.svg"]


def _crash_on_pinion_top(task, mode, emit):
    """A task function whose worker process dies on one job (as on a segfault or an OOM kill)."""
    for item in task:
        if Path(item[1].mesh).name == "pinion.off" and item[1].view.label == "top":
            emit(("start", item[0]))
            os._exit(3)
        batch.run_task([item], mode, emit)


def test_worker_crash_fails_only_its_job(glob_batch, tmp_path):
    _root, parts, out, _argv, _rc = glob_batch
    plan = batch.plan(
        {
            "meshes": [str(parts / n) for n in MESHES],
            "views": list(VIEWS),
            "size": SIZE,
            "output": str(tmp_path / "{stem}-{view}.svg"),
        }
    )
    report = batch.run(plan.jobs, workers=2, task_fn=_crash_on_pinion_top)
    failed = [(Path(r.job.mesh).name, r.job.view.label) for r in report.failed]
    assert failed == [("pinion.off", "top")]
    assert report.failed[0].reason.startswith("worker process crashed")
    assert len(report.done) == 8
    for r in report.done:
        assert Path(r.job.output).read_bytes() == (out / Path(r.job.output).name).read_bytes()


def test_dask_local_cluster_matches_local_processes(glob_batch, tmp_path):
    _need("distributed")
    _root, parts, out, _argv, _rc = glob_batch
    plan = batch.plan(
        {
            "meshes": [str(parts / "*.*")],
            "views": list(VIEWS),
            "size": SIZE,
            "output": str(tmp_path / "{stem}-{view}.svg"),
        }
    )
    for results in ("stream", "write"):
        for p in tmp_path.glob("*.svg"):
            p.unlink()
        report = batch.run(plan.jobs, dask="local", workers=2, results=results)
        assert report.backend == "dask" and len(report.done) == 9 and len(report.failed) == 3
        assert {Path(r.job.mesh).name for r in report.failed} == {"broken.ply"}
        assert report.failed[0].reason == _load_error(parts / "broken.ply")
        for r in report.done:
            assert Path(r.job.output).read_bytes() == (out / Path(r.job.output).name).read_bytes()


def test_turntable_frames_share_one_framing(tmp_path):
    plan = batch.plan(
        {
            "meshes": [str(DATA / "pinion.off")],
            "turntable": 4,
            "elevation": 30,
            "size": "120x100",
            "output": str(tmp_path / "{stem}-{view}.svg"),
            "preview": str(tmp_path / "{stem}-turn.svg"),
            "fps": 2,
        }
    )
    assert [j.view.label for j in plan.jobs] == ["turn000", "turn001", "turn002", "turn003"]
    report = batch.run(plan.jobs, workers=2)
    assert len(report.done) == 4
    assert batch.write_previews(plan, report) == {str(tmp_path / "pinion-turn.svg"): ""}

    from lineart.recipe import Renderer

    renderer = Renderer(DATA / "pinion.off")
    front = named_view("front", renderer.mesh.vertices[np.unique(renderer.mesh.faces)], width=120, height=100)
    dist = np.linalg.norm(front.eye - front.target)
    up = np.array([0.0, 0.0, 1.0])
    for k, r in enumerate(report.results):
        cam = r.camera
        assert cam == read_metadata(Path(r.job.output).read_text())["camera"]
        np.testing.assert_allclose(cam["target"], front.target, rtol=0, atol=1e-12)
        d = np.array(cam["eye"]) - front.target
        assert np.linalg.norm(d) == pytest.approx(dist, rel=1e-12)  # no zoom between frames
        a = math.radians(90.0 * k)
        expect = math.cos(math.radians(30)) * (math.cos(a) * np.array([0, -1, 0]) + math.sin(a) * np.array([1, 0, 0]))
        np.testing.assert_allclose(d / dist, expect + math.sin(math.radians(30)) * up, atol=1e-12)
        assert cam["up"] == [0.0, 0.0, 1.0] and cam["fov_deg"] == 30.0
    anim = (tmp_path / "pinion-turn.svg").read_text()
    assert anim.count("<animate ") == 4 and 'dur="2s"' in anim
    assert anim.count('visibility="visible"') == 1 and anim.count('visibility="hidden"') == 3
    assert 'keyTimes="0;0.25;0.5"' in anim
    frame1 = Path(report.results[1].job.output).read_text()
    assert anim.count("<path ") == sum(Path(r.job.output).read_text().count("<path ") for r in report.results)
    assert _layer_path_counts(frame1)  # frames have lines


def test_jobs_file_with_cameras_and_styles_matches_single_renders(tmp_path):
    camera = {
        "eye": [-60.0, -40.0, 200.0],
        "target": [80.0, -80.0, -80.0],
        "up": [0.0, 0.0, 1.0],
        "fov_deg": 35.0,
        "ortho_height": None,
        "width": 150,
        "height": 100,
    }
    (tmp_path / "cam.json").write_text(json.dumps(camera))
    shutil.copy(DATA / "nut.ply", tmp_path / "nut.ply")
    (tmp_path / "jobs.toml").write_text(
        'output = "out/{stem}-{view}-{style}.svg"\n'
        'views = ["iso", "side"]\n'
        'size = "140x100"\n'
        'meshes = ["nut.ply"]\n'
        '[cameras]\nside = "cam.json"\n'
        "[styles.plain]\n"
        '[styles.print]\npage = "A5"\nlandscape = true\nhidden = true\nstroke-width = "silhouette=0.5"\nprecision = 2\n'
    )
    assert main(["batch", str(tmp_path / "jobs.toml"), "--workers", "2", "-q"]) == 0
    made = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert made == ["nut-iso-plain.svg", "nut-iso-print.svg", "nut-side-plain.svg", "nut-side-print.svg"]
    base = ["render", str(tmp_path / "nut.ply"), "--size", "140x100", "-q"]
    singles = {
        "nut-iso-plain.svg": ["--view", "iso"],
        "nut-side-plain.svg": ["--camera", str(tmp_path / "cam.json")],
        "nut-iso-print.svg": [
            "--view",
            "iso",
            "--page",
            "A5",
            "--landscape",
            "--hidden",
            "--stroke-width",
            "silhouette=0.5",
            "--precision",
            "2",
        ],
        "nut-side-print.svg": [
            "--camera",
            str(tmp_path / "cam.json"),
            "--page",
            "A5",
            "--landscape",
            "--hidden",
            "--stroke-width",
            "silhouette=0.5",
            "--precision",
            "2",
        ],
    }
    for name, extra in singles.items():
        single = tmp_path / ("single-" + name)
        assert main(base + extra + ["-o", str(single)]) == 0
        assert (tmp_path / "out" / name).read_bytes() == single.read_bytes(), name
    side = read_metadata((tmp_path / "out" / "nut-side-plain.svg").read_text())["camera"]
    assert side == dict(camera, width=140, height=100)  # --size overrides the camera file's size


def test_jobs_file_with_curves_tones_and_line_styles_matches_single_renders(tmp_path):
    shutil.copy(DATA / "blobby-shuffled.off", tmp_path / "blob.off")
    (tmp_path / "fat.toml").write_text('[default]\nwidth = "2.5px"\n')
    (tmp_path / "jobs.toml").write_text(
        'output = "out/{stem}-{style}.svg"\n'
        'size = "200x150"\n'
        'meshes = ["blob.off"]\n'
        '[styles.smooth]\ncontours = "smooth"\nsuggestive = true\nterminator = true\nsmooth-angle = 30\n'
        '[styles.cel]\ntones = 2\nstyle = "ink"\n'
        '[styles.fat]\nstyle = "fat.toml"\n'
        "[styles.plot]\nplot = true\nhatch = true\npen-layers = true\nsimplify = 0.1\n"
        '[styles.plota5]\nplot = true\npage = "A5"\nhatch = "shadow=1.5@45x,mid=3@45"\n'
        'pens = "silhouette=1,hatch-*=2"\n'
    )
    assert main(["batch", str(tmp_path / "jobs.toml"), "--workers", "1", "-q"]) == 0
    base = ["render", str(tmp_path / "blob.off"), "--size", "200x150", "-q"]
    singles = {
        "blob-smooth.svg": ["--contours", "smooth", "--suggestive", "--terminator", "--smooth-angle", "30"],
        "blob-cel.svg": ["--tones", "2", "--style", "ink"],
        "blob-fat.svg": ["--style", str(tmp_path / "fat.toml")],
        "blob-plot.svg": ["--plot", "--hatch", "--pen-layers", "--simplify", "0.1"],
        "blob-plota5.svg": [
            "--plot",
            "--page",
            "A5",
            "--hatch",
            "shadow=1.5@45x,mid=3@45",
            "--pens",
            "silhouette=1,hatch-*=2",
        ],
    }
    for name, extra in singles.items():
        single = tmp_path / ("single-" + name)
        assert main(base + extra + ["-o", str(single)]) == 0
        assert (tmp_path / "out" / name).read_bytes() == single.read_bytes(), name
    smooth = (tmp_path / "out" / "blob-smooth.svg").read_text()
    assert 'inkscape:label="contour"' in smooth and 'inkscape:label="terminator"' in smooth
    assert 'inkscape:label="tones"' in (tmp_path / "out" / "blob-cel.svg").read_text()
    plotted = (tmp_path / "out" / "blob-plot.svg").read_text()
    assert re.search(r'inkscape:label="\d-silhouette"', plotted) and "hatch-shadow" in plotted
    assert 'width="210mm"' in plotted
    assert 'inkscape:label="tones"' not in plotted  # plotters cannot fill: the hatching draws the tones
    # the style file's text is part of the job hash: a changed file re-renders with --resume
    before = (tmp_path / "out" / "blob-fat.svg").read_bytes()
    (tmp_path / "fat.toml").write_text('[default]\nwidth = "0.5px"\n')
    assert main(["batch", str(tmp_path / "jobs.toml"), "--workers", "1", "-q", "--resume"]) == 0
    assert (tmp_path / "out" / "blob-fat.svg").read_bytes() != before
    with pytest.raises(OptionError, match="contours"):
        batch.plan({"meshes": [str(tmp_path / "blob.off")], "contours": "wiggly"})


def test_plan_refuses_malformed_specs(tmp_path):
    nut = str(DATA / "nut.ply")
    cases = [
        ({"meshes": [nut], "colour": "red"}, "unknown option 'colour'"),
        ({"meshes": [nut], "views": ["side"]}, "unknown view 'side'"),
        ({"meshes": [{"path": nut, "styles": ["bold"]}]}, "unknown style 'bold'"),
        ({"meshes": [nut], "views": ["iso", "top"], "output": "x.svg"}, "two jobs would write "),
        ({"meshes": [nut], "output": "{stem}-{camera}.svg"}, "unknown placeholder {camera}"),
        (
            {"meshes": [nut], "output": "{stem}.txt"},
            "output must be a file ending in .dxf, .hpgl, .pdf, .png, .svg, got",
        ),
        ({"meshes": [str(tmp_path / "*.stl")]}, "no files match"),
        ({"meshes": [nut], "size": "big"}, "size must be WIDTHxHEIGHT"),
        ({"meshes": [nut], "crease": 200}, "crease must be between 0 and 180"),
        ({"meshes": [nut], "turntable": 0}, "at least 1 frame"),
        ({"meshes": [nut], "page": "B7"}, "unknown page 'B7'"),
        ({}, "no meshes"),
    ]
    for spec, message in cases:
        with pytest.raises(OptionError, match=re.escape(message)):
            batch.plan(spec, tmp_path)
    (tmp_path / "bad.toml").write_text("meshes = [\n")
    with pytest.raises(OptionError, match="not valid TOML"):
        batch.load_spec(tmp_path / "bad.toml")
    assert main(["batch", str(tmp_path / "bad.toml")]) == 2


def test_plan_orders_jobs_and_merges_settings(tmp_path):
    spec = {
        "meshes": [str(DATA / "nut.ply"), {"path": str(DATA / "pinion.off"), "views": "top", "crease": 30}],
        "views": ["front", "iso"],
        "styles": {"a": {}, "b": {"hidden": True, "size": [64, 48]}},
        "size": "80x60",
        "output": "out/{stem}-{view}-{style}.svg",
    }
    with pytest.raises(OptionError, match="two jobs would write"):
        batch.plan(dict(spec, output="{stem}-{view}.svg"), tmp_path)
    plan = batch.plan(spec, tmp_path, overrides={"precision": 2})
    got = [
        (
            Path(j.mesh).name,
            j.style,
            j.view.label,
            j.view.size,
            j.options.crease_deg,
            j.options.hidden,
            j.options.precision,
        )
        for j in plan.jobs
    ]
    assert got == [
        ("nut.ply", "a", "front", (80, 60), 60.0, False, 2),
        ("nut.ply", "a", "iso", (80, 60), 60.0, False, 2),
        ("nut.ply", "b", "front", (64, 48), 60.0, True, 2),
        ("nut.ply", "b", "iso", (64, 48), 60.0, True, 2),
        ("pinion.off", "a", "top", (80, 60), 30.0, False, 2),
        ("pinion.off", "b", "top", (64, 48), 30.0, True, 2),
    ]
    assert plan.jobs[0].output == str(tmp_path / "out" / "nut-front-a.svg")  # relative to the jobs file's folder


def test_make_tasks_groups_by_mesh_and_splits_for_idle_workers():
    jobs = [
        batch.Job(str(DATA / m), f"{m}-{k}.svg", batch.View.named(v))
        for m in ("nut.ply", "pinion.off")
        for k, v in enumerate(VIEWS)
    ]
    items = [(i, j, "") for i, j in enumerate(jobs)]
    tasks = batch.make_tasks(items, 2)
    assert sorted([i for i, _j, _d in t] for t in tasks) == [[0, 1, 2], [3, 4, 5]]
    tasks = batch.make_tasks(items[:3], 2)  # one mesh, two workers: split in halves
    assert sorted([i for i, _j, _d in t] for t in tasks) == [[0], [1, 2]]
    assert len(batch.make_tasks(items[:1], 8)) == 1


def test_render_options_a_batch_cannot_have_change_the_hash(tmp_path):
    plain, other = tmp_path / "plain.svg", tmp_path / "other.svg"
    base = ["render", str(DATA / "nut.ply"), "--size", SIZE, "-q"]
    assert main(base + ["-o", str(plain)]) == 0
    assert main(base + ["-o", str(other), "--drop-nan"]) == 0
    job = batch.Job(str(DATA / "nut.ply"), str(plain), batch.View.named("iso", size=(160, 120)))
    assert read_metadata(plain.read_text())["settings"]["job_hash"] == batch.job_hash(job)
    assert read_metadata(other.read_text())["settings"]["job_hash"] != batch.job_hash(job)


def test_batch_writes_pdf_and_dxf_like_lineart_render(tmp_path):
    """The jobs file takes the formats of ``lineart render -o``: the same bytes; --resume skips
    an up-to-date PDF (its metadata holds the job hash) and redoes a DXF (which keeps none)."""
    _need("pikepdf")
    _need("ezdxf")
    out = tmp_path / "out"
    for fmt in ("pdf", "dxf"):
        argv = [
            "batch",
            "--glob",
            str(DATA / "nut.ply"),
            "--views",
            "front",
            "--size",
            SIZE,
            "-o",
            str(out / f"{{stem}}-{{view}}.{fmt}"),
            "--workers",
            "1",
            "-q",
        ]
        assert main(argv) == 0
        single = tmp_path / f"single.{fmt}"
        assert main(["render", str(DATA / "nut.ply"), "-o", str(single), "--view", "front", "--size", SIZE, "-q"]) == 0
        assert (out / f"nut-front.{fmt}").read_bytes() == single.read_bytes()
        plan = batch.plan(
            {
                "meshes": [str(DATA / "nut.ply")],
                "views": ["front"],
                "size": SIZE,
                "output": str(out / f"{{stem}}-{{view}}.{fmt}"),
            }
        )
        report = batch.run(plan.jobs, workers=1, resume=True)
        assert [r.status for r in report.results] == (["skipped"] if fmt == "pdf" else ["done"])
    with pytest.raises(OptionError, match=r"a turntable preview is made of \.svg frames"):
        batch.plan(
            {"meshes": [str(DATA / "nut.ply")], "turntable": 4, "preview": "x.svg", "output": "{stem}-{view}.pdf"}
        )


def test_output_options_of_dxf_and_hpgl_match_lineart_render(tmp_path):
    """``dxf_tone_fills = false`` in a jobs file is ``--no-dxf-fills``: the DXF keeps the lines and
    drops the tone hatches; a ``.hpgl`` output is plot-ready, with ``device``, as with render."""
    ezdxf = _need("ezdxf")
    _need("vpype")
    nut = str(DATA / "nut.ply")
    out = tmp_path / "out"
    spec = {
        "meshes": [nut],
        "views": ["front"],
        "size": SIZE,
        "tones": 3,
        "styles": {"filled": {}, "lines": {"dxf_tone_fills": False}},
        "output": str(out / "{style}.dxf"),
    }
    assert [r.status for r in batch.run(batch.plan(spec).jobs, workers=1).results] == ["done", "done"]
    base = ["render", nut, "--view", "front", "--size", SIZE, "--tones", "3", "-q", "-o"]
    assert main(base + [str(tmp_path / "lines.dxf"), "--no-dxf-fills"]) == 0
    assert main(base + [str(tmp_path / "filled.dxf")]) == 0
    for name in ("lines", "filled"):
        assert (out / f"{name}.dxf").read_bytes() == (tmp_path / f"{name}.dxf").read_bytes()
    layers = {n: [e.dxf.layer for e in ezdxf.readfile(out / f"{n}.dxf").modelspace()] for n in ("lines", "filled")}
    assert "tones" in layers["filled"] and "tones" not in layers["lines"]
    assert [x for x in layers["filled"] if x != "tones"] == layers["lines"]

    spec = {"meshes": [nut], "views": ["front"], "size": SIZE, "device": "hp7475a", "output": str(out / "{stem}.hpgl")}
    assert [r.status for r in batch.run(batch.plan(spec).jobs, workers=1).results] == ["done"]
    assert main(["render", nut, "--view", "front", "--size", SIZE, "-q", "-o", str(tmp_path / "nut.hpgl")]) == 0
    hpgl = (out / "nut.hpgl").read_text()
    assert hpgl == (tmp_path / "nut.hpgl").read_text() and hpgl.startswith("IN;") and "PD" in hpgl
