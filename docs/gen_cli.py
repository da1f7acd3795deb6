"""The command-line reference page, generated from the argparse parser of ``lineart``.

The CLI's options are declared once (``lineart.cli.build_parser()``, itself built from the
options model); this module walks that parser and writes Markdown, so the reference can never
disagree with ``lineart ... --help``. ``docs/hooks.py`` calls :func:`cli_markdown` at every
``mkdocs build``; ``python docs/gen_cli.py`` prints the page.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator

#: Width of the usage blocks, characters (fixed, so the page does not depend on the terminal).
USAGE_WIDTH = 76

_MD_SPECIAL = "\\`*_[]|<>#"


def _escape(text: str) -> str:
    """Plain text -> Markdown that shows it literally (also inside a table cell)."""
    out = []
    for ch in text:
        if ch == "&":
            out.append("&amp;")
        elif ch == "<":
            out.append("&lt;")
        elif ch == ">":
            out.append("&gt;")
        elif ch in _MD_SPECIAL:
            out.append("\\" + ch)
        else:
            out.append(ch)
    return "".join(out)


def _code(text: str) -> str:
    """An inline code span (Python-Markdown's tables do not split cells at pipes inside one)."""
    fence = "``" if "`" in text else "`"
    return f"{fence}{text}{fence}"


def _formatter(prog: str) -> argparse.HelpFormatter:
    return argparse.HelpFormatter(prog, width=USAGE_WIDTH, max_help_position=32)


def _usage(parser: argparse.ArgumentParser) -> str:
    fmt = _formatter(parser.prog)
    fmt.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups, prefix="")
    return fmt.format_help().strip()


def _subcommands(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str, argparse.ArgumentParser]]:
    """(name, one-line help, parser) of each subcommand, in declaration order."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            seen: set[int] = set()
            for name, sub in action.choices.items():
                if id(sub) in seen:  # aliases
                    continue
                seen.add(id(sub))
                yield name, helps.get(name, ""), sub


def _value(action: argparse.Action, parser: argparse.ArgumentParser) -> str:
    """The metavar part of an option as argparse prints it (``SPEC``, ``[SPEC]``, ``{a,b}``)."""
    if action.nargs == 0:
        return ""
    fmt = _formatter(parser.prog)
    default_metavar = action.dest if not action.option_strings else action.dest.upper()
    return fmt._format_args(action, default_metavar)


def _default(action: argparse.Action) -> str:
    # flags made from lineart.options default to None ("not given") and carry the option's default
    d = getattr(action, "option_default", action.default)
    if d is None or d is argparse.SUPPRESS:
        return ""
    if isinstance(action, argparse.BooleanOptionalAction):
        return "on" if d else "off"
    if action.nargs == 0:  # store_true / store_false / count flags: the flag's absence is the default
        return ""
    if isinstance(d, (list, tuple)):
        return ",".join(str(v) for v in d)
    if isinstance(d, float) and d.is_integer():
        return f"{d:g}"
    if isinstance(d, int) and not isinstance(d, bool) and abs(d) >= 10000:
        return f"{d:,}"
    return str(d)


def _help(action: argparse.Action, parser: argparse.ArgumentParser) -> str:
    if not action.help:
        return ""
    text = _formatter(parser.prog)._expand_help(action)  # fills in %(default)s and the like
    text = " ".join(text.split())
    if action.choices and action.metavar is not None and not isinstance(action, argparse._SubParsersAction):
        choices = ", ".join(str(c) for c in action.choices)  # argparse shows them only without a metavar
        if choices not in text:
            text += f" (one of: {choices})"
    return text


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return _code(action.metavar or action.dest)
    return ", ".join(_code(s) for s in action.option_strings)


def _group_table(group: argparse._ArgumentGroup, parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for action in group._group_actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)) or action.help is argparse.SUPPRESS:
            continue
        value = _value(action, parser) if action.option_strings else ""
        default = _default(action)
        rows.append(
            "| {} | {} | {} | {} |".format(
                _flags(action),
                _code(value) if value else "",
                _code(default) if default else "",
                _escape(_help(action, parser)),
            )
        )
    if not rows:
        return []
    return [
        '<div class="lineart-options" markdown>',
        "",
        "| option | value | default | description |",
        "| --- | --- | --- | --- |",
        *rows,
        "",
        "</div>",
        "",
    ]


def _group_title(group: argparse._ArgumentGroup) -> str:
    title = group.title or "options"
    # argparse's built-in group names
    return {"positional arguments": "arguments", "optional arguments": "options"}.get(title, title)


def _command_section(
    name: str, summary: str, parser: argparse.ArgumentParser, level: int, recurse: bool = True
) -> list[str]:
    hashes = "#" * level
    lines = [f"{hashes} `{parser.prog}`" + (" { #" + name.replace(" ", "-") + " }" if name else ""), ""]
    if summary:
        lines += [_escape(summary[0].upper() + summary[1:]) + ".", ""]
    if parser.description:
        lines += [_escape(parser.description), ""]
    lines += ["```text", _usage(parser), "```", ""]
    for group in parser._action_groups:
        table = _group_table(group, parser)
        if table:
            lines += [f"{hashes}# {_escape(_group_title(group))}", "", *table]
    for sub_name, sub_help, sub in _subcommands(parser) if recurse else ():
        lines += _command_section(f"{name} {sub_name}".strip(), sub_help, sub, level + 1)
    return lines


def cli_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The whole reference page (Markdown) for ``parser`` (default: ``lineart.cli.build_parser()``)."""
    if parser is None:
        from lineart.cli import build_parser

        parser = build_parser()
    subs = list(_subcommands(parser))
    lines = [
        "# Command line",
        "",
        "<!-- generated from lineart.cli.build_parser() by docs/gen_cli.py: edit the parser, not this page -->",
        "",
        (
            "This page is generated from the command's own parser when the site is built, so it lists "
            "exactly what `lineart COMMAND --help` prints. Values in pixels, millimetres and degrees "
            "are as the descriptions say; the camera options follow the "
            "[camera convention](camera.md)."
        ),
        "",
        "| command | what it does |",
        "| --- | --- |",
        *(f"| [`{parser.prog} {n}`](#{n}) | {_escape(h)} |" for n, h, _ in subs),
        "",
    ]
    lines += _command_section("", "", parser, 2, recurse=False)  # `lineart` itself: --version
    for name, summary, sub in subs:
        lines += _command_section(name, summary, sub, 2)
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    print(cli_markdown(), end="")
