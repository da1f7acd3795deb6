"""The vpype plugin (the ``lineart[plotter]`` extra): a ``lineart`` command for vpype's pipeline.

Registered through vpype's ``vpype.plugins`` entry-point group, so once lineart is installed
with the extra::

    vpype lineart model.stl --view iso --crease 40 linemerge linesort write out.svg
    vpype lineart part.stl --sheet front,top,right,iso --scale 1:2 show

Its options are the ``vpype`` options of :mod:`lineart.options` (the same flags, defaults and
help as ``lineart render``), and it draws with the same recipe (:func:`lineart.recipe.make`)
as ``lineart render --plot``: every lineart layer (line type, hatch tone, or pen with ``--pens``)
becomes one vpype layer with its name, colour and pen width; the page size is set. ``--raw``
skips simplification, deduplication and ordering.
"""

from __future__ import annotations

from typing import Any

from lineart.options import FIELDS, GROUPS, Options


def click_options(command: Any) -> Any:
    """Decorate a click command with the ``vpype`` options of :mod:`lineart.options`: raw text
    values, parsed by :meth:`Options.from_mapping` like every other front end."""
    import click

    for f in reversed([f for key in GROUPS for f in FIELDS if f.group == key and "vpype" in f.commands]):
        dest = f"opt_{f.name}"
        if f.kind == "bool":
            command = click.option(f.flag, dest, flag_value=str(not f.default), default=None, help=f.help)(command)
        elif f.const is not None:
            command = click.option(f.flag, dest, is_flag=False, flag_value=str(f.const), default=None, help=f.help)(
                command
            )
        elif f.kind == "choice":
            command = click.option(f.flag, dest, type=click.Choice(list(f.choices or ())), default=None, help=f.help)(
                command
            )
        else:
            command = click.option(f.flag, dest, default=None, metavar=f.metavar, help=f.help)(command)
    return command


def plugin_options(given: dict[str, Any], raw: bool) -> Options:
    """The options of one ``vpype lineart`` call: always plot-ready (A4 unless ``--page``);
    ``raw``: no simplification, deduplication or ordering."""
    values = {k[4:]: v for k, v in given.items() if k.startswith("opt_") and v is not None}
    values["plot"] = True
    if raw:
        values.update(simplify_mm=0.0, optimize=False, dedupe=False)
    return Options.from_mapping(values)


def _click_command() -> Any:
    import click
    import vpype as vp
    import vpype_cli

    class MeshCommand(click.Command):
        """Options may come before or after MESH (``vpype lineart model.stl --view iso ...``):
        vpype chains commands, where click stops at the first positional argument, so the
        options up to the next command are moved in front of MESH."""

        def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
            takes_value = {}
            for prm in self.params:
                if isinstance(prm, click.Option):
                    for o in prm.opts:
                        takes_value[o] = "optional" if prm.name == "opt_hatch" else (not prm.is_flag)
            opts: list[str] = []
            mesh: list[str] = []
            i = 0
            while i < len(args):
                a = args[i]
                name = a.split("=", 1)[0]
                if name in takes_value:
                    kind = takes_value[name]
                    if "=" in a or kind is False:
                        opts.append(a)
                    elif kind == "optional":  # --hatch [SPEC]: a spec has '=' in it
                        nxt = args[i + 1] if i + 1 < len(args) else ""
                        if "=" in nxt or nxt == "default":
                            opts.append(f"{a}={nxt}")
                            i += 1
                        else:
                            opts.append(f"{a}=default")
                    else:
                        opts.extend(args[i : i + 2])
                        i += 1
                elif a in ("-h", "--help"):
                    opts.append(a)
                elif not mesh and not a.startswith("-"):
                    mesh.append(a)
                else:
                    break  # the next vpype command
                i += 1
            return super().parse_args(ctx, opts + mesh + args[i:])

    @click.command("lineart", cls=MeshCommand)
    @click.argument("mesh", type=click.Path(dir_okay=False))
    @click_options
    @click.option("--raw", is_flag=True, help="no plot preparation at all (no dedupe, simplify or order)")
    @vpype_cli.global_processor
    def lineart(document: vp.Document, mesh: str, raw: bool, **kw: Any) -> vp.Document:
        """Draw a 3D mesh as exact line art (lineart), one layer per line type.

        The geometry is plot-ready, as `lineart render --plot` makes it: on the page in mm,
        no segment drawn twice, chains simplified within --simplify mm, paths ordered for
        short pen-up travel.
        """
        from lineart.core.errors import LineartError
        from lineart.output.vpype import to_document
        from lineart.recipe import Renderer, check, make

        try:
            opts = plugin_options(kw, raw)
            check(opts)
            doc = to_document(make(Renderer(mesh, opts), None, opts))
        except LineartError as exc:
            raise click.BadParameter(str(exc)) from None
        for lid, layer in doc.layers.items():
            document.add(layer, lid, with_metadata=True)
        if document.page_size is None:
            document.page_size = doc.page_size
        return document

    lineart.help_group = "Plugins"  # type: ignore[attr-defined]  # read by vpype's help
    return lineart


def __getattr__(name: str) -> Any:
    # the click command is built on first access, so importing this module needs no vpype
    if name == "lineart":
        cmd = _click_command()
        globals()["lineart"] = cmd
        return cmd
    raise AttributeError(name)


__all__ = ["click_options", "plugin_options"]
