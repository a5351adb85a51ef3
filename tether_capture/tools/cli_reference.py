"""The command-line reference, written from the argparse parsers themselves.

``commands()`` walks ``cli.build_parser()`` down to every leaf command (``bag info``, ``map
contour``, ...), ``markdown()`` renders each with its usage line, its help and a table of its
arguments. The docs site builds its reference page from it at build time (``mkdocs_hooks.py``,
the hook mkdocs.yml names, adds the page), so a command or flag added to a ``cli/<command>.py``
module appears with no edit to the docs, and the reference cannot drift.

``python -m tether_capture.tools.cli_reference`` prints the page. Standard library only at load
time, like the command line.
"""
from __future__ import annotations

import argparse
import re

PAGE = "reference/cli.md"   # where the page is in the site (docs/ holds no copy of it)
USAGE_WIDTH = 96

_MD_SPECIAL = re.compile(r"([\\`*_\[\]<>|#])")


def _escape(text: str) -> str:
    """Plain text in a Markdown table cell: nothing taken for markup, one line."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def _subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:   # argparse offers no public walk of its tree
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, sub, helps.get(name)


def commands(parser: argparse.ArgumentParser | None = None, path: tuple = ()):
    """(path of names, parser, help) for every leaf command, in the order ``--help`` lists them."""
    if parser is None:
        from ..cli import build_parser
        parser = build_parser()
    for name, sub, help_ in _subparsers(parser):
        children = list(_subparsers(sub))
        if children:
            yield from commands(sub, path + (name,))
        else:
            yield path + (name,), sub, help_


def arguments(parser: argparse.ArgumentParser):
    """The documented arguments of one command: (names, metavar, default, choices, help, required)."""
    rows = []
    for a in parser._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)) or a.help == argparse.SUPPRESS:
            continue
        names = list(a.option_strings) or [a.metavar or a.dest]
        takes_value = a.nargs != 0
        metavar = ""
        if a.option_strings and takes_value:
            metavar = a.metavar or (("{" + ",".join(map(str, a.choices)) + "}") if a.choices else a.dest.upper())
            metavar = {"?": f"[{metavar}]", "*": f"[{metavar} ...]", "+": f"{metavar} [...]"}.get(a.nargs, metavar)
        help_ = a.help or ""
        if "%" in help_:
            help_ = help_ % dict(vars(a), prog=parser.prog)
        default = a.default if (takes_value and a.default not in (None, argparse.SUPPRESS)) else None
        rows.append({"names": names, "metavar": metavar, "default": default,
                     "choices": list(a.choices) if a.choices else None, "help": help_,
                     "required": bool(a.required) or not a.option_strings})
    return rows


def _section(path, parser, help_) -> list[str]:
    title = "tether-capture " + " ".join(path)
    out = [f"## {title}", ""]
    if help_:
        out += [_escape(help_[:1].upper() + help_[1:]) + ".", ""]
    fmt = argparse.HelpFormatter(parser.prog, width=USAGE_WIDTH)
    fmt.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups, prefix="")
    out += ["```text", fmt.format_help().strip("\n"), "```", ""]
    if parser.epilog:
        out += [_escape(parser.epilog), ""]
    rows = arguments(parser)
    if rows:
        out += ["| argument | default | what |", "|---|---|---|"]
        for r in rows:
            arg = ", ".join(f"`{n}`" for n in r["names"]) + (f" `{r['metavar']}`" if r["metavar"] else "")
            default = "(required)" if r["required"] and r["names"][0].startswith("-") else (
                "" if r["default"] is None else f"`{r['default']}`")
            what = _escape(r["help"])
            if r["choices"] and "{" not in r["metavar"]:
                what += (" " if what else "") + "One of " + ", ".join(f"`{c}`" for c in r["choices"]) + "."
            out.append(f"| {arg} | {default} | {what} |")
        out.append("")
    return out


def markdown() -> str:
    from ..cli import build_parser

    parser = build_parser()
    lines = ["# Command-line reference", "",
             "Generated from the argparse parsers of `tether_capture/cli/` each time the site is built "
             "(`tether_capture/tools/cli_reference.py`): it lists every command and every flag the installed "
             "`tether-capture` takes. `tether-capture COMMAND --help` prints the same. Every command also "
             "takes `--json` (one JSON object on stdout); the exit statuses and the error line are on the "
             "[command line](../command_line.md) page.", ""]
    lines += ["| command | what |", "|---|---|"]
    for path, _sub, help_ in commands(parser):
        name = " ".join(path)
        anchor = "tether-capture-" + "-".join(path)
        lines.append(f"| [`{name}`](#{anchor}) | {_escape(help_ or '')} |")
    lines.append("")
    for path, sub, help_ in commands(parser):
        lines += _section(path, sub, help_)
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown())
