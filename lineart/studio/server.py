"""The studio's local HTTP server (stdlib ``http.server``).

Security model (issue 17):

* it listens on 127.0.0.1 unless another host is asked for (the CLI warns);
* every request carries the session token: ``?token=`` on the first page load (the server then
  sets an HttpOnly, SameSite=Strict cookie) or the ``X-Lineart-Token`` header the page sends;
  without it: 403;
* a ``Host`` header other than the server's own address and port, or an ``Origin`` other than
  the page's own, is refused with 403 (DNS rebinding, cross-site requests);
* it serves its own files from a table read at start-up, and the meshes named at start-up by
  index: no path from a request is ever opened;
* request bodies are bounded (:data:`MAX_BODY`), image sizes too
  (:data:`lineart.studio.session.MAX_PIXELS`); an error in one render is answered with its
  message and the server keeps serving.

API (JSON unless said): ``GET /api/session`` (meshes, option groups, start camera and options),
``GET /api/mesh/N`` (binary geometry, see :meth:`MeshSlot.geometry`), ``POST /api/view``
(a named view's camera), ``POST /api/render`` (``{"mesh", "camera", "options"}`` -> the SVG
and timings; 409 when a newer request superseded it; 400 with ``error`` and ``field``),
``POST /api/export`` (``kind``: ``svg`` as shown, ``final`` plot-ready, ``png``, ``pdf``,
``dxf``, ``camera``, ``command``). A request's ``options`` are the panel's fields
(:func:`~lineart.studio.session.parse_request`).
"""

from __future__ import annotations

import hmac
import json
import secrets
import sys
import threading
import time
from http.cookies import SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from lineart.core.errors import LineartError, OptionError
from lineart.core.version import __version__
from lineart.options import Options
from lineart.recipe import document_bytes

from .session import MAX_PIXELS, MAX_SIDE, Session, Superseded, camera_from_request, command_line, panel_schema

#: Largest request body accepted, bytes (a style TOML file fits easily).
MAX_BODY = 1 << 20
COOKIE = "lineart_studio"
_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".png": "image/png",
    ".svg": "image/svg+xml",
    ".md": "text/plain; charset=utf-8",
    "": "text/plain; charset=utf-8",
}
_VIEWS = ("front", "back", "left", "right", "top", "bottom", "iso")


def _static_files() -> dict[str, tuple[bytes, str]]:
    """Every file of ``lineart/studio/static`` by its URL (``/static/...``), read once."""
    out: dict[str, tuple[bytes, str]] = {}
    root = resources.files("lineart.studio") / "static"

    def walk(node: Any, prefix: str) -> None:
        for child in node.iterdir():
            if child.is_dir():
                walk(child, f"{prefix}{child.name}/")
            elif child.is_file():
                ext = Path(child.name).suffix.lower() if "." in child.name else ""
                out[f"/static/{prefix}{child.name}"] = (child.read_bytes(), _TYPES.get(ext, "application/octet-stream"))

    walk(root, "")
    return out


class StudioServer(ThreadingHTTPServer):
    """A :class:`ThreadingHTTPServer` holding the studio :class:`Session` and its token."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(
        self, session: Session, host: str = "127.0.0.1", port: int = 0, token: str | None = None, quiet: bool = True
    ) -> None:
        self.session = session
        self.token = token or secrets.token_urlsafe(24)
        self.quiet = quiet
        self.static = _static_files()
        super().__init__((host, port), StudioHandler)
        self.host = host
        self.port = int(self.server_address[1])
        names = {host, "127.0.0.1", "localhost", "[::1]"}
        if ":" in host and not host.startswith("["):
            names.add(f"[{host}]")
        self.allowed_hosts = {f"{n}:{self.port}".lower() for n in names}
        self.allowed_origins = {f"http://{h}" for h in self.allowed_hosts}

    @property
    def url(self) -> str:
        """The page's address with the token: ``http://HOST:PORT/?token=...``."""
        host = self.host if self.host not in ("0.0.0.0", "::", "") else "127.0.0.1"
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        return f"http://{host}:{self.port}/?token={self.token}"

    def start_background(self) -> threading.Thread:
        """Serve on a daemon thread (for notebooks and tests); returns the thread."""
        t = threading.Thread(target=self.serve_forever, name="lineart-studio-http", daemon=True)
        t.start()
        return t

    def stop(self) -> None:
        """Stop serving, close the socket and the mesh workers."""
        self.shutdown()
        self.server_close()
        self.session.close()


class _HTTPError(Exception):
    def __init__(self, status: int, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.field = field


class StudioHandler(BaseHTTPRequestHandler):
    server: StudioServer
    protocol_version = "HTTP/1.1"
    server_version = "lineart-studio"
    sys_version = ""

    def log_message(self, format: str, *args: Any) -> None:
        if not self.server.quiet:
            sys.stderr.write(f"lineart studio: {self.address_string()} {format % args}\n")

    # ------------------------------------------------------------------ checks
    def _check_host(self) -> None:
        host = (self.headers.get("Host") or "").strip().lower()
        if host not in self.server.allowed_hosts:
            raise _HTTPError(403, f"refused: foreign Host header {host!r}")
        origin = self.headers.get("Origin")
        if origin is not None and origin.strip().lower() not in self.server.allowed_origins:
            raise _HTTPError(403, f"refused: foreign Origin {origin!r}")

    def _token_ok(self, query: dict[str, list[str]]) -> bool:
        token = self.server.token
        given = [*query.get("token", []), self.headers.get("X-Lineart-Token") or ""]
        cookie = SimpleCookie()
        try:
            cookie.load(self.headers.get("Cookie") or "")
        except Exception:  # noqa: BLE001 - a malformed cookie header is just no cookie
            pass
        if COOKIE in cookie:
            given.append(cookie[COOKIE].value)
        return any(g and hmac.compare_digest(g.encode(), token.encode()) for g in given)

    # ------------------------------------------------------------------ replies
    def _send(self, status: int, body: bytes, ctype: str, extra: dict[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.send_header(
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
            "connect-src 'self'; frame-ancestors 'self' http://localhost:* http://127.0.0.1:*",
        )
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, data: Any, extra: dict[str, str] | None = None) -> None:
        self._send(status, json.dumps(data).encode("utf-8"), "application/json", extra)

    def _error(self, exc: _HTTPError) -> None:
        if self.command == "POST":  # its body may be unread: do not read it as the next request
            self.close_connection = True
        self._json(exc.status, {"error": str(exc), "field": exc.field})

    def _body(self) -> Any:
        length = self.headers.get("Content-Length")
        if self.headers.get("Transfer-Encoding"):
            self.close_connection = True
            raise _HTTPError(411, "chunked request bodies are not accepted: send Content-Length")
        if length is None:
            self.close_connection = True
            raise _HTTPError(411, "request body needs a Content-Length")
        try:
            n = int(length)
        except ValueError:
            self.close_connection = True
            raise _HTTPError(400, "bad Content-Length") from None
        if n < 0 or n > MAX_BODY:
            self.close_connection = True
            raise _HTTPError(413, f"request body too large ({n} bytes; at most {MAX_BODY})")
        raw = self.rfile.read(n)
        try:
            return json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise _HTTPError(400, "request body is not valid JSON") from None

    # ------------------------------------------------------------------ dispatch
    def do_HEAD(self) -> None:
        self.do_GET()

    def do_GET(self) -> None:
        self._dispatch("GET")

    def do_POST(self) -> None:
        self._dispatch("POST")

    def do_PUT(self) -> None:
        self._dispatch("PUT")

    def do_DELETE(self) -> None:
        self._dispatch("DELETE")

    def _dispatch(self, method: str) -> None:
        try:
            parts = urlsplit(self.path)
            query = parse_qs(parts.query)
            self._check_host()
            if not self._token_ok(query):
                if method == "POST":
                    self.close_connection = True
                raise _HTTPError(
                    403, "forbidden: this page needs the session token (open the URL lineart studio printed)"
                )
            route = parts.path
            if method == "GET" and route in ("/", "/index.html"):
                return self._index(query)
            if method == "GET" and route in self.server.static:
                body, ctype = self.server.static[route]
                return self._send(200, body, ctype)
            if method == "GET" and route == "/api/session":
                return self._json(200, self._session_info())
            if method == "GET" and route.startswith("/api/mesh/"):
                return self._mesh(route[len("/api/mesh/") :])
            if method == "POST" and route == "/api/view":
                return self._view(self._body())
            if method == "POST" and route == "/api/render":
                return self._render(self._body())
            if method == "POST" and route == "/api/export":
                return self._export(self._body())
            if method not in ("GET", "POST"):
                raise _HTTPError(405, f"method {method} not allowed")
            raise _HTTPError(404, "not found")
        except _HTTPError as exc:
            self._error(exc)
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except Exception as exc:  # noqa: BLE001 - never let one request take the server down
            import traceback

            traceback.print_exc()
            self.close_connection = True
            try:
                self._json(500, {"error": f"internal error: {type(exc).__name__}: {exc}", "field": None})
            except OSError:
                pass

    # ------------------------------------------------------------------ routes
    def _index(self, query: dict[str, list[str]]) -> None:
        body, ctype = self.server.static["/static/index.html"]
        token = self.server.token
        html = body.decode("utf-8").replace("__LINEART_TOKEN__", token)
        extra = {}
        if query.get("token"):
            extra["Set-Cookie"] = f"{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/"
        self._send(200, html.encode("utf-8"), ctype, extra)

    def _session_info(self) -> dict[str, Any]:
        s = self.server.session
        return {
            "version": __version__,
            "meshes": [slot.info() for slot in s.slots],
            "groups": panel_schema(),
            "views": list(_VIEWS),
            "camera": s.start_camera.to_dict(),
            "options": s.start_values,
            "limits": {"max_side": MAX_SIDE, "max_pixels": MAX_PIXELS, "max_body": MAX_BODY},
        }

    def _mesh(self, index_text: str) -> None:
        if not index_text.isdigit():
            raise _HTTPError(404, "not found")
        try:
            slot = self.server.session.slot(int(index_text))
        except OptionError:
            raise _HTTPError(404, "no such mesh") from None
        self._send(200, slot.geometry(), "application/octet-stream")

    def _slot(self, data: Any) -> Any:
        if not isinstance(data, dict):
            raise _HTTPError(400, "request body must be a JSON object")
        try:
            return self.server.session.slot(data.get("mesh", 0))
        except OptionError as exc:
            raise _HTTPError(400, str(exc), "mesh") from None

    def _view(self, data: Any) -> None:
        slot = self._slot(data)
        name = data.get("view", "iso")
        if name not in _VIEWS:
            raise _HTTPError(400, f"unknown view {name!r}: use one of {', '.join(_VIEWS)}", "view")
        try:
            size = (int(data.get("width", 800)), int(data.get("height", 600)))
            fov = data.get("fov_deg")
            cam = slot.view(name, size, ortho=bool(data.get("ortho")), fov_deg=None if fov is None else float(fov))
        except (TypeError, ValueError) as exc:
            raise _HTTPError(400, f"bad view request: {exc}") from None
        except LineartError as exc:
            raise _HTTPError(400, str(exc), "camera") from None
        self._json(200, {"camera": cam.to_dict()})

    def _prepare(self, data: Any) -> tuple[Any, Any, Options]:
        slot = self._slot(data)
        try:
            cam = camera_from_request(data.get("camera"))
        except LineartError as exc:
            raise _HTTPError(400, str(exc), "camera") from None
        try:
            opts = self.server.session.parse(data.get("options") or {})
        except LineartError as exc:
            raise _HTTPError(400, str(exc), getattr(exc, "field", None)) from None
        return slot, cam, opts

    def _render(self, data: Any) -> None:
        slot, cam, opts = self._prepare(data)
        t = time.perf_counter()
        try:
            result = slot.render(cam, opts)
        except Superseded:
            return self._json(409, {"superseded": True, "error": "superseded by a newer request"})
        except LineartError as exc:
            raise _HTTPError(400, str(exc), getattr(exc, "field", None)) from None
        except Exception as exc:  # noqa: BLE001 - a failing render is reported, the server stays up
            raise _HTTPError(500, str(exc)) from None
        d = result.drawing
        self._json(
            200,
            {
                "svg": result.svg,
                "seconds": result.seconds,
                "request_seconds": time.perf_counter() - t,
                "generation": result.generation,
                "camera": cam.to_dict(),
                "camera_json": cam.to_json() + "\n",
                "command": command_line(opts, slot.path),
                "layers": [{"name": layer.name, "kind": layer.kind, "count": len(layer)} for layer in d.layers],
                "warnings": list(d.warnings),
            },
        )

    def _export(self, data: Any) -> None:
        slot, cam, opts = self._prepare(data)
        kind = data.get("kind")
        stem = Path(slot.path).stem
        if kind == "camera":
            return self._download(cam.to_json().encode() + b"\n", "application/json", f"{stem}-camera.json")
        if kind == "command":
            text = command_line(opts, slot.path, f"{stem}-camera.json", f"{stem}.svg")
            return self._download(text.encode() + b"\n", "text/plain; charset=utf-8", f"{stem}-command.txt")
        if kind not in ("svg", "final", "png", *DOCUMENT_FORMATS):
            raise _HTTPError(
                400, f"unknown export kind {kind!r}: use svg, final, png, pdf, dxf, camera or command", "kind"
            )
        if kind == "final":  # plot-ready: what `lineart render --plot` writes for this camera
            opts = opts.replace(plot=True)
        result = slot.cached(cam, opts, final=kind == "final")
        if result is None:
            try:
                result = slot.render(cam, opts, final=kind == "final")
            except Superseded:
                return self._json(409, {"superseded": True, "error": "superseded by a newer request"})
            except LineartError as exc:
                raise _HTTPError(400, str(exc), getattr(exc, "field", None)) from None
        if kind == "svg":
            return self._download(result.svg.encode(), "image/svg+xml", f"{stem}.svg")
        if kind == "final":
            return self._download(result.svg.encode(), "image/svg+xml", f"{stem}-plot.svg")
        if kind in DOCUMENT_FORMATS:  # what `lineart render -o STEM.pdf` (or .dxf) writes
            try:
                body = document_bytes(result.drawing, opts, kind)
            except LineartError as exc:
                raise _HTTPError(400, str(exc)) from None
            return self._download(body, DOCUMENT_FORMATS[kind], f"{stem}.{kind}")
        from lineart.output.raster import svg_to_png

        try:
            png = svg_to_png(result.svg)
        except LineartError as exc:
            raise _HTTPError(400, str(exc)) from None
        return self._download(png, "image/png", f"{stem}.png")

    def _download(self, body: bytes, ctype: str, filename: str) -> None:
        self._send(200, body, ctype, {"Content-Disposition": f'attachment; filename="{filename}"'})


#: Export formats written by the drawing's own writers, with their media types.
DOCUMENT_FORMATS = {"pdf": "application/pdf", "dxf": "image/vnd.dxf"}


def make_server(
    meshes: list[Any],
    options: Options | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 0,
    token: str | None = None,
    quiet: bool = True,
    style_dir: Path | None = None,
) -> StudioServer:
    """Load ``meshes`` (paths or :class:`lineart.recipe.Renderer`) with the input ``options``,
    build their Embree scenes and bind the server (``port`` 0: any free port). ``options``: the
    start options (see :class:`~lineart.studio.session.Session`: start camera and panel values)."""
    import tempfile

    if style_dir is None:
        style_dir = Path(tempfile.mkdtemp(prefix="lineart-studio-"))
    session = Session(meshes, options, style_dir=style_dir)
    try:
        return StudioServer(session, host=host, port=port, token=token, quiet=quiet)
    except OSError as exc:
        session.close()
        raise OptionError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
