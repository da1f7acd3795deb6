"""lineart studio: a local web page to orbit a mesh, tune the drawing live and export it.

``lineart studio MESH ...`` (see :mod:`lineart.studio.cli`) or, from Python,
:func:`serve` (blocking) and :func:`show` (a background server shown in a Jupyter iframe)::

    import lineart.studio
    lineart.studio.show("examples/nut.ply")          # in a notebook cell

The page draws the cleaned mesh with WebGL through lineart's camera model (``docs/camera.md``) and
lays the SVG lineart renders for that exact camera over it, pixel for pixel.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

from lineart.options import Options

if TYPE_CHECKING:
    from .server import StudioServer, make_server

_BACKGROUND: dict[tuple, StudioServer] = {}


def __getattr__(name: str) -> Any:
    """``make_server`` and ``StudioServer`` on first use: the HTTP server modules are not
    imported by every ``lineart`` command (``lineart.studio.cli`` registers the subcommand)."""
    if name in ("make_server", "StudioServer"):
        from . import server

        return getattr(server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def serve(
    *meshes: Any,
    options: Options | None = None,
    host: str = "127.0.0.1",
    port: int = 0,
    open_browser: bool = True,
    quiet: bool = True,
    **changes: Any,
) -> None:
    """Serve the studio for ``meshes`` (paths or :class:`lineart.Renderer`) until Ctrl-C or
    SIGTERM.
    ``options`` / keyword ``changes`` (:class:`~lineart.options.Options` fields): the start
    camera (``view``, ``size``, ``eye`` ...), the input options and the panel's start values.
    Prints one line with the URL (``http://127.0.0.1:PORT/?token=...``)."""
    from .server import make_server

    opts = Options.from_mapping(changes, base=options) if changes else options
    server = make_server(list(meshes), opts, host=host, port=port, quiet=quiet)
    serve_until_stopped(server, open_browser=open_browser)


def serve_until_stopped(server: StudioServer, open_browser: bool = True) -> None:
    """Print ``server``'s URL, open a browser on it (unless told not to) and serve until Ctrl-C
    (SIGINT) or SIGTERM (``kill``, a service manager; also when the process was started with
    SIGINT ignored, as a shell's background job is), then close the socket and the mesh workers."""
    import signal
    import threading

    print(server.url, flush=True)
    if open_browser:
        import webbrowser

        threading.Thread(target=webbrowser.open, args=(server.url,), daemon=True).start()
    previous = None
    if threading.current_thread() is threading.main_thread():  # handlers live in the main thread
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)  # as Ctrl-C
    try:
        server.serve_forever(poll_interval=0.25)
    except KeyboardInterrupt:
        print("lineart studio: stopped", file=sys.stderr)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        server.server_close()
        server.session.close()


def show(*meshes: Any, width: int = 1200, height: int = 760, options: Options | None = None, **changes: Any) -> Any:
    """Show the studio in Jupyter: an iframe (``width`` x ``height`` CSS pixels) to a
    background server on 127.0.0.1, started once per set of meshes and options and kept for the
    kernel's life (``options`` / ``changes`` as for :func:`serve`). Returns an
    ``IPython.display.IFrame`` (its ``.src`` is the URL), or the URL as a string when IPython
    is not installed."""
    opts = Options.from_mapping(changes, base=options) if changes else (options or Options())
    key = (
        tuple(str(m) if isinstance(m, (str, bytes)) or hasattr(m, "__fspath__") else id(m) for m in meshes),
        repr(opts),
    )
    server = _BACKGROUND.get(key)
    if server is None:
        from .server import make_server

        server = make_server(list(meshes), opts)
        server.start_background()
        _BACKGROUND[key] = server
    try:
        from IPython.display import IFrame
    except ImportError:
        return server.url
    return IFrame(server.url, width=width, height=height)


__all__ = ["serve", "serve_until_stopped", "show", "make_server", "StudioServer"]
