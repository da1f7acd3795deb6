"""``lineart studio MESH [MESH ...] [--port N] [--host H] [--no-browser] [options]``.

:func:`add_parser` adds the subcommand to the ``lineart`` parser (``lineart.cli`` calls it),
:func:`run` runs it. The options are :func:`lineart.options.add_arguments` ``("studio")``: the
camera ones give the start camera, the input ones load the meshes, the others are the start
values of the page's panel.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

from lineart.core.errors import OptionError
from lineart.options import add_arguments, from_namespace

from .session import PANEL_GROUPS


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``studio`` to ``lineart``'s subparsers (an ``add_subparsers()`` action); returns it."""
    s = subparsers.add_parser(
        "studio",
        help="a local web page to orbit a mesh, tune the drawing live and export it",
        description="Serve a local page that shows the mesh in WebGL with lineart's drawing of "
        "the same camera over it. The camera options give the start camera (800x600 unless "
        "--size says otherwise), the input options load the meshes, the others are the start "
        "values of the page's panel.",
    )
    # let values such as -0.5,0.6,0.8 through, as `lineart render` does
    s._negative_number_matcher = re.compile(r"^-\.?\d[\d.,eE+-]*$")
    s.add_argument("mesh", nargs="+", help="mesh files (anything lineart render reads)")
    g = s.add_argument_group("Server")
    g.add_argument("--port", type=int, default=0, help="port to listen on (default: any free port)")
    g.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1; anything else exposes the studio to the network)",
    )
    g.add_argument("--no-browser", action="store_true", help="do not open a browser, just print the URL")
    g.add_argument("--verbose", action="store_true", help="log every request on stderr")
    add_arguments(s, "studio", groups=("camera", "input", *PANEL_GROUPS))
    s.set_defaults(func=run)
    return s


def run(args: argparse.Namespace) -> int:
    """Run ``lineart studio``: load the meshes, print the URL, serve until Ctrl-C."""
    from lineart.recipe import check

    from . import serve_until_stopped
    from .server import make_server

    if not 0 <= args.port <= 65535:
        raise OptionError(f"--port must be between 0 and 65535, got {args.port}")
    options = from_namespace(args)
    check(options)  # the CLI's messages for bad start options, before the meshes are loaded
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"lineart: warning: studio listening on {args.host}: anyone who can reach it and has the URL can use it",
            file=sys.stderr,
        )
    server = make_server(args.mesh, options, host=args.host, port=args.port, quiet=not args.verbose)
    serve_until_stopped(server, open_browser=not args.no_browser)
    return 0
