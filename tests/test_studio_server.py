"""lineart studio's HTTP server, through a real HTTP client (http.client over a socket)."""

from __future__ import annotations

import http.client
import json
import shlex
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from common import DATA

import lineart
from lineart import cli
from lineart.options import Options
from lineart.output.svg import read_metadata
from lineart.studio.server import MAX_BODY, make_server

NUT = str(DATA / "nut.ply")
PINION = str(DATA / "pinion.off")


@pytest.fixture(scope="module")
def server():
    srv = make_server([NUT, PINION], Options(view="iso", size=(320, 240)))
    srv.start_background()
    yield srv
    srv.stop()


def request(srv, method, path, body=None, headers=None, token=True, raw_body=None):
    conn = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=60)
    h = {"Host": f"127.0.0.1:{srv.port}"}
    if token:
        h["X-Lineart-Token"] = srv.token
    if body is not None:
        raw_body = json.dumps(body).encode()
        h["Content-Type"] = "application/json"
    h.update(headers or {})
    conn.request(method, path, body=raw_body, headers=h)
    resp = conn.getresponse()
    data = resp.read()
    conn.close()
    return resp, data


def camera(srv, mesh=0, view="iso", size=(320, 240)):
    resp, data = request(srv, "POST", "/api/view", {"mesh": mesh, "view": view, "width": size[0], "height": size[1]})
    assert resp.status == 200, data
    return json.loads(data)["camera"]


def test_token_required(server):
    for path in ("/", "/api/session", "/static/studio.js", "/api/mesh/0"):
        resp, data = request(server, "GET", path, token=False)
        assert resp.status == 403, path
        assert b"token" in data
    resp, _ = request(server, "GET", "/?token=wrong" + server.token[5:], token=False)
    assert resp.status == 403
    resp, _ = request(server, "POST", "/api/render", {"mesh": 0}, token=False)
    assert resp.status == 403


def test_url_token_becomes_a_cookie(server):
    assert server.url == f"http://127.0.0.1:{server.port}/?token={server.token}"
    resp, html = request(server, "GET", f"/?token={server.token}", token=False)
    assert resp.status == 200
    cookie = resp.getheader("Set-Cookie")
    assert cookie.startswith(f"lineart_studio={server.token};") and "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert server.token.encode() in html  # the page's own requests carry it
    resp, data = request(
        server, "GET", "/api/session", token=False, headers={"Cookie": f"lineart_studio={server.token}"}
    )
    assert resp.status == 200
    info = json.loads(data)
    assert [m["name"] for m in info["meshes"]] == ["nut.ply", "pinion.off"]
    # the panel is lineart.options.schema("studio") less the camera, input and sheet groups
    assert [g["name"] for g in info["groups"]] == [
        "lines",
        "curves",
        "tones",
        "hatch",
        "style",
        "page",
        "plot",
        "output",
    ]
    fields = {f["name"]: f for g in info["groups"] for f in g["fields"]}
    assert fields["crease_deg"]["flag"] == "--crease" and fields["crease_deg"]["unit"] == "degrees"
    assert (fields["crease_deg"]["minimum"], fields["crease_deg"]["maximum"], fields["crease_deg"]["default"]) == (
        0,
        180,
        60,
    )
    assert fields["hatch"]["const"] == "default" and "ink" in fields["style"]["presets"]
    assert "view" not in fields and "up_axis" not in fields and "sheet" not in fields
    assert info["camera"]["width"] == 320 and info["camera"]["height"] == 240
    assert info["options"] == {}


def test_foreign_host_and_origin_refused(server):
    for host in (f"evil.example:{server.port}", "127.0.0.1:1", "localhost.evil.example", ""):
        resp, data = request(server, "GET", "/api/session", headers={"Host": host})
        assert resp.status == 403, host
        assert b"Host" in data
    resp, data = request(server, "GET", "/api/session", headers={"Origin": "http://evil.example"})
    assert resp.status == 403 and b"Origin" in data
    resp, _ = request(server, "POST", "/api/view", {"mesh": 0}, headers={"Origin": "null"})
    assert resp.status == 403
    resp, _ = request(
        server,
        "GET",
        "/api/session",
        headers={"Origin": f"http://127.0.0.1:{server.port}", "Host": f"localhost:{server.port}"},
    )
    assert resp.status == 200


def test_no_path_from_a_request_is_served(server):
    secret = (Path(lineart.__file__).parent / "studio" / "session.py").read_bytes()[:200]
    for path in (
        "/static/../session.py",
        "/static/%2e%2e/session.py",
        "/static/..%2fsession.py",
        "/../../../../etc/passwd",
        "/static//etc/passwd",
        "/api/mesh/../../etc/passwd",
        "/api/mesh/2",
        "/api/mesh/-1",
        "/static/vendor/../../server.py",
        "/" + NUT,
    ):
        resp, data = request(server, "GET", path)
        assert resp.status == 404, path
        assert secret not in data and b"root:" not in data
    resp, data = request(server, "GET", "/static/vendor/LICENSE")
    assert resp.status == 200 and b"three.js authors" in data


def test_bodies_and_images_are_bounded(server):
    def headers_only(extra):
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
        conn.putrequest("POST", "/api/render", skip_host=True, skip_accept_encoding=True)
        conn.putheader("Host", f"127.0.0.1:{server.port}")
        conn.putheader("X-Lineart-Token", server.token)
        for k, v in extra.items():
            conn.putheader(k, v)
        conn.endheaders()  # no body is sent: the server answers from the headers
        resp = conn.getresponse()
        out = resp.status, resp.read()
        conn.close()
        return out

    status, data = headers_only({"Content-Length": str(MAX_BODY + 1)})
    assert status == 413 and b"too large" in data
    assert headers_only({})[0] == 411
    assert headers_only({"Transfer-Encoding": "chunked"})[0] == 411
    resp, data = request(
        server, "POST", "/api/render", raw_body=b"{not json", headers={"Content-Type": "application/json"}
    )
    assert resp.status == 400 and b"not valid JSON" in data
    cam = camera(server)
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": dict(cam, width=9000, height=100)})
    assert resp.status == 400
    err = json.loads(data)
    assert "too large" in err["error"] and err["field"] == "camera"
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": dict(cam, width=4097, height=4097)})
    assert resp.status == 400
    resp, data = request(server, "POST", "/api/render", {"mesh": 5, "camera": cam})
    assert resp.status == 400 and json.loads(data)["field"] == "mesh"


def test_render_is_lineart_render_byte_for_byte(server, tmp_path):
    cam = camera(server)
    options = {"crease": 45, "hidden": True, "tones": 2, "light_camera": [-0.3, 0.5, 0.8]}
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": options})
    assert resp.status == 200, data
    out = json.loads(data)
    assert {layer["name"] for layer in out["layers"]} >= {"silhouette", "hidden", "tones"}
    assert out["seconds"] > 0
    assert out["command"].startswith("lineart render ")
    assert "--camera camera.json" in out["command"] and "--hidden" in out["command"]
    (tmp_path / "camera.json").write_text(out["camera_json"])
    argv = out["command"].split()[1:]
    argv[argv.index("drawing.svg")] = str(tmp_path / "cli.svg")
    argv[argv.index("camera.json")] = str(tmp_path / "camera.json")
    assert cli.main(argv + ["-q"]) == 0
    assert (tmp_path / "cli.svg").read_text() == out["svg"]


def test_option_errors_are_the_cli_messages(server, capsys):
    cam = camera(server)
    cases = [
        ({"tones": 12}, "tones"),
        ({"crease": "abc"}, "crease_deg"),
        ({"page": "B17"}, "page"),
        ({"hatch": "shadow=x"}, "hatch"),
        ({"lines": False}, "lines"),
        ({"pens": "silhouette"}, "pens"),
        ({"hidden": True, "max_qi": -1}, "max_qi"),
    ]
    for options, field in cases:
        resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": options})
        assert resp.status == 400, options
        err = json.loads(data)
        assert err["field"] == field, (options, err)
        argv = ["render", NUT, "-o", "/nonexistent-dir/x.svg"]
        for flag_and_value in _flags(options):
            argv += flag_and_value
        assert _cli(argv) == 2
        assert capsys.readouterr().err.strip() == f"lineart: error: {err['error']}"
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": {"bogus": 1}})
    assert resp.status == 400 and json.loads(data) == {"error": "unknown option 'bogus'", "field": None}
    # camera and input options are the start-up's; the server opens no file a request names
    for options, field in (
        ({"view": "top"}, None),
        ({"up_axis": "y"}, None),
        ({"sheet": "front,top"}, None),
        ({"style": "/etc/passwd"}, "style"),
        ({"ramp": "/etc/passwd"}, "ramp"),
    ):
        resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": options})
        err = json.loads(data)
        assert resp.status == 400 and err["field"] == field, (options, err)
        assert "is not one of the studio's panel options" in err["error"] or "only opens the files" in err["error"]
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": {"style": "ink"}})
    assert resp.status == 200 and read_metadata(json.loads(data)["svg"])["settings"]["style"] == "ink"


def test_an_uploaded_style_is_used_and_a_bad_one_named(server, tmp_path):
    cam = camera(server)
    from lineart.style.presets import PRESETS

    text = PRESETS["ink"].replace('name = "ink"', 'name = "mine"')
    assert 'name = "mine"' in text
    resp, data = request(
        server,
        "POST",
        "/api/render",
        {"mesh": 0, "camera": cam, "options": {"style": {"name": "mine.toml", "toml": text}}},
    )
    assert resp.status == 200, data
    assert read_metadata(json.loads(data)["svg"])["settings"]["style"] == "mine"
    resp, data = request(
        server,
        "POST",
        "/api/render",
        {"mesh": 0, "camera": cam, "options": {"style": {"name": "bad.toml", "toml": "[[[ not toml"}}},
    )
    err = json.loads(data)
    assert resp.status == 400 and err["field"] == "style" and err["error"].startswith("style bad.toml: ")


def _cli(argv):
    try:
        return cli.main(argv)
    except SystemExit as exc:  # argparse's own errors exit
        return exc.code


def _flags(options):
    from lineart.options import canonical_name, field

    for k, v in options.items():
        f = field(canonical_name(k))
        yield [f.flag] if f.kind == "bool" else [f.flag, str(v)]


def _gate(slot, first_only=True):
    """Hold the mesh's next render until the returned event is set (the render then runs)."""
    started, release = threading.Event(), threading.Event()
    original = slot.renderer.draw

    def draw(*args, **kwargs):
        slot.renderer.draw = original
        started.set()
        release.wait(30)
        return original(*args, **kwargs)

    slot.renderer.draw = draw
    return started, release


def test_newer_request_supersedes_older(server):
    slot = server.session.slots[1]
    cams = [camera(server, 1, v) for v in ("front", "left", "top")]
    started, release = _gate(slot)
    results = {}

    def post(i):
        results[i] = request(server, "POST", "/api/render", {"mesh": 1, "camera": cams[i], "options": {"crease": 50}})

    threads = [threading.Thread(target=post, args=(0,))]
    threads[0].start()
    assert started.wait(20)  # request 0 is being drawn
    threads.append(threading.Thread(target=post, args=(1,)))
    threads[1].start()
    deadline = time.time() + 10
    while slot._pending is None and time.time() < deadline:
        time.sleep(0.01)
    threads.append(threading.Thread(target=post, args=(2,)))
    threads[2].start()
    threads[1].join(10)
    assert results[1][0].status == 409  # waiting, replaced at once by request 2
    release.set()
    for t in threads:
        t.join(60)
    assert results[0][0].status == 409  # finished after request 2 came: discarded
    assert results[2][0].status == 200
    out = json.loads(results[2][1])
    assert out["camera"] == cams[2]
    assert read_metadata(out["svg"])["camera"] == cams[2]


def test_concurrent_requests_on_two_meshes(server):
    cams = [camera(server, 0, "front"), camera(server, 1, "front")]
    results = {}

    def post(i):
        results[i] = request(server, "POST", "/api/render", {"mesh": i, "camera": cams[i], "options": {"crease": 33}})

    threads = [threading.Thread(target=post, args=(i,)) for i in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    for i, name in ((0, "nut.ply"), (1, "pinion.off")):
        assert results[i][0].status == 200
        meta = read_metadata(json.loads(results[i][1])["svg"])
        assert meta["settings"]["mesh"] == name and meta["settings"]["crease_deg"] == 33.0


def test_a_failing_render_leaves_the_server_up(server):
    slot = server.session.slots[0]
    original = slot.renderer.draw

    def broken(*args, **kwargs):
        slot.renderer.draw = original
        raise RuntimeError("simulated crash")

    slot.renderer.draw = broken
    cam = camera(server, 0, "right")
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": {"crease": 61}})
    assert resp.status == 500 and "simulated crash" in json.loads(data)["error"]
    resp, data = request(
        server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": {"hidden": True, "max_qi": -1}}
    )
    assert resp.status == 400
    err = json.loads(data)
    assert err["error"] == "--max-qi must be 0 or more, got -1" and err["field"] == "max_qi"
    resp, data = request(server, "POST", "/api/render", {"mesh": 0, "camera": cam, "options": {"crease": 61}})
    assert resp.status == 200 and json.loads(data)["svg"].startswith("<svg")


def test_exports(server, tmp_path):
    cam = camera(server, 0, "front")
    body = {"mesh": 0, "camera": cam, "options": {"plot": True, "page": "A5"}}
    resp, data = request(server, "POST", "/api/export", dict(body, kind="camera"))
    assert resp.status == 200 and json.loads(data) == lineart.Camera.from_dict(cam).to_dict()
    assert 'filename="nut-camera.json"' in resp.getheader("Content-Disposition")
    resp, data = request(server, "POST", "/api/export", dict(body, kind="command"))
    command = data.decode().strip()
    assert command.endswith("-o nut.svg --page A5 --plot --camera nut-camera.json")
    resp, data = request(server, "POST", "/api/export", dict(body, kind="final"))
    meta = read_metadata(data.decode())
    assert resp.status == 200 and meta["units"] == "mm" and 'width="148mm"' in data.decode()
    # the plot-ready export is what the exported command writes
    (tmp_path / "nut-camera.json").write_text(lineart.Camera.from_dict(cam).to_json() + "\n")
    argv = shlex.split(command)[1:]
    argv[argv.index("nut.svg")] = str(tmp_path / "cli.svg")
    argv[argv.index("nut-camera.json")] = str(tmp_path / "nut-camera.json")
    assert cli.main(argv + ["-q"]) == 0
    assert (tmp_path / "cli.svg").read_bytes() == data
    # without --plot in the panel it is plot-ready all the same; the shown SVG stays in pixels
    resp, data = request(
        server, "POST", "/api/export", {"mesh": 0, "camera": cam, "options": {"page": "A5"}, "kind": "final"}
    )
    meta = read_metadata(data.decode())
    assert resp.status == 200 and meta["units"] == "mm" and meta["settings"]["plot"]
    resp, data = request(server, "POST", "/api/render", body)
    shown = json.loads(data)["svg"]
    assert read_metadata(shown)["units"] == "px" and f'width="{cam["width"]}"' in shown
    resp, data = request(server, "POST", "/api/export", dict(body, kind="png"))
    assert resp.status == 200 and data[:8] == b"\x89PNG\r\n\x1a\n"
    from lineart.output.raster import decode_png

    assert decode_png(data).shape[:2] == (cam["height"], cam["width"])
    resp, data = request(server, "POST", "/api/export", dict(body, kind="tiff"))
    assert resp.status == 400 and json.loads(data)["field"] == "kind"


@pytest.mark.parametrize("fmt", ["pdf", "dxf"])
def test_pdf_and_dxf_exports_are_what_the_command_writes(server, tmp_path, fmt):
    pytest.importorskip("pikepdf" if fmt == "pdf" else "ezdxf")
    cam = camera(server, 0, "iso")
    body = {"mesh": 0, "camera": cam, "options": {"hidden": True, "tones": 3, "page": "A5"}}
    resp, data = request(server, "POST", "/api/export", dict(body, kind=fmt))
    assert resp.status == 200 and f'filename="nut.{fmt}"' in resp.getheader("Content-Disposition")
    assert data.startswith(b"%PDF-") if fmt == "pdf" else b"LWPOLYLINE" in data
    (tmp_path / "cam.json").write_text(lineart.Camera.from_dict(cam).to_json() + "\n")
    out = tmp_path / f"cli.{fmt}"
    argv = [
        "render",
        str(DATA / "nut.ply"),
        "-o",
        str(out),
        "--camera",
        str(tmp_path / "cam.json"),
        "--hidden",
        "--tones",
        "3",
        "--page",
        "A5",
        "-q",
    ]
    assert cli.main(argv) == 0
    assert out.read_bytes() == data


def test_geometry_is_the_cleaned_mesh(server):
    slot = server.session.slots[1]
    resp, data = request(server, "GET", "/api/mesh/1")
    assert resp.status == 200 and data[:4] == b"LAM1"
    nv, nf = np.frombuffer(data[4:12], dtype="<u4")
    mesh = slot.renderer.mesh
    assert (nv, nf) == (len(mesh.vertices), mesh.n_faces)
    pos = np.frombuffer(data[12 : 12 + 12 * nv], dtype="<f4").reshape(-1, 3)
    faces = np.frombuffer(data[12 + 12 * nv :], dtype="<u4").reshape(-1, 3)
    centre = np.asarray(server.session.slots[1].info()["centre"])
    np.testing.assert_allclose(pos + centre, mesh.vertices, atol=1e-4 * np.ptp(mesh.vertices))
    np.testing.assert_array_equal(faces, mesh.faces)


def _default_sigint() -> None:
    """In the child before exec: SIGINT to its default, which Python turns into Ctrl-C (a
    runner started as a shell's background job passes SIGINT on ignored)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("stop", ["SIGINT", "SIGTERM"])
def test_lineart_studio_command(tmp_path, stop):
    """`lineart studio`: the render options are the panel's start values, the input ones load
    the mesh (and reach the command), the camera ones the start camera; Ctrl-C (SIGINT) or
    SIGTERM stops it, cleanly."""
    import os
    import signal
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parent.parent))
    bad = subprocess.run(
        [sys.executable, "-m", "lineart", "studio", NUT, "--tones", "12", "--no-browser"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert bad.returncode == 2 and bad.stderr.strip() == "lineart: error: --tones must be between 2 and 8, got 12"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lineart",
            "studio",
            NUT,
            "--no-browser",
            "--crease",
            "40",
            "--hidden",
            "--view",
            "front",
            "--size",
            "300x200",
            "--up-axis",
            "y",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=_default_sigint,
    )
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:") and "/?token=" in url
        port, token = int(url.split(":")[2].split("/")[0]), url.split("token=")[1]
        srv = type("Srv", (), {"port": port, "token": token})
        resp, data = request(srv, "GET", "/api/session")
        info = json.loads(data)
        assert info["options"] == {"crease_deg": 40.0, "hidden": True}
        assert (info["camera"]["width"], info["camera"]["height"]) == (300, 200)
        assert info["meshes"][0]["up_axis"] == "y"
        resp, data = request(
            srv, "POST", "/api/render", {"mesh": 0, "camera": info["camera"], "options": info["options"]}
        )
        out = json.loads(data)
        assert resp.status == 200 and out["command"].endswith(
            "-o drawing.svg --up-axis y --crease 40 --hidden --camera camera.json"
        )
        (tmp_path / "camera.json").write_text(out["camera_json"])
        argv = shlex.split(out["command"])[1:]
        argv[argv.index("drawing.svg")] = str(tmp_path / "cli.svg")
        argv[argv.index("camera.json")] = str(tmp_path / "camera.json")
        assert cli.main(argv + ["-q"]) == 0
        assert (tmp_path / "cli.svg").read_text() == out["svg"]
    finally:
        proc.send_signal(getattr(signal, stop))
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "lineart studio: stopped" in err
