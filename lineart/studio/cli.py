"""``lineart studio MESH [MESH ...] [--port N] [--host H] [--no-browser] [camera and render options]``.

:func:`add_parser` adds the subcommand to the ``lineart`` parser, :func:`run` runs it. The
render options are the ``lineart render`` ones shown in the page's panel (their start values).
"""

from __future__ import annotations

import argparse
import copy
import re
import sys
from typing import Any


def add_parser(subparsers: Any) -> argparse.ArgumentParser | None:
    """Add ``studio`` to ``lineart``'s subparsers; returns the new parser (None while the
    studio itself builds the render parser it copies options from)."""
    from lineart import cli

    from . import session

    if session.building_render_parser():
        return None
    s = subparsers.add_parser("studio", help="a local web page to orbit a mesh, tune the drawing live and export it")
    s.add_argument("mesh", nargs="+", help="mesh files (anything lineart render reads)")
    s.add_argument("--port", type=int, default=0, help="port to listen on (default: any free port)")
    s.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; anything else exposes the studio to the network)")
    s.add_argument("--no-browser", action="store_true", help="do not open a browser, just print the URL")
    s.add_argument("--verbose", action="store_true", help="log every request on stderr")
    cli._add_camera_args(s)
    render_actions = session._panel_actions()
    # let values such as -0.5,0.6,0.8 through, as `lineart render` does
    s._negative_number_matcher = re.compile(r"^-\.?\d[\d.,eE+-]*$")  # type: ignore[attr-defined]
    have = {a.dest for a in s._actions}
    g = s.add_argument_group("render options (start values of the page's panel)")
    for group in session.options_schema():
        for f in group["fields"]:
            if f["name"] not in have:
                g._add_action(copy.copy(render_actions[f["name"]]))
    s.set_defaults(func=run)
    return s


def run(args: argparse.Namespace) -> int:
    """Run ``lineart studio``: load the meshes, print the URL, serve until Ctrl-C."""
    from lineart import cli
    from lineart.errors import OptionError

    from . import serve_until_stopped, session
    from .server import make_server

    if not 0 <= args.port <= 65535:
        raise OptionError(f"--port must be between 0 and 65535, got {args.port}")
    options: dict[str, Any] = {}
    for group in session.options_schema():
        for f in group["fields"]:
            value = getattr(args, f["name"], None)
            if value is not None and value != f["default"] and value is not False:
                options[f["name"]] = value
            elif f["kind"] == "bool" and f["default"] is True and value is False:
                options[f["name"]] = False
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"lineart: warning: studio listening on {args.host}: anyone who can reach it and has the URL "
              "can use it", file=sys.stderr)
    server = make_server(args.mesh, host=args.host, port=args.port, up_axis=args.up_axis,
                         quiet=not args.verbose)
    first = server.session.slots[0]
    size = cli._size(args.size) if args.size else (800, 600)
    if args.size is None:
        args.size = f"{size[0]}x{size[1]}"
    cam = cli._camera_from_args(first.renderer, args)
    session.camera_from_request(cam.to_dict())
    session.plan(first.path, options, server.session.style_dir)  # the CLI's messages for bad start options
    server.session.initial = {"camera": cam.to_dict(), "options": options}
    serve_until_stopped(server, open_browser=not args.no_browser)
    return 0
