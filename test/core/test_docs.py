"""The README and the user guide under docs/: what they tell a user to type is what the code takes.

- The README starts with the two commands and stays short.
- Every ```sh block of the README and of docs/ is a set of example commands: each line is checked
  against what it names (the argparse parser for `tether-capture`, the Makefile's targets, the
  node executables of setup.py, importable modules, files of the repository), and the cheap ones
  (`arrival`, `--help`) are run. Output and commands of other tools go in ```text blocks.
- The site builds with MkDocs in strict mode (no broken link or anchor, no page outside the nav),
  and its command-line reference, generated from the parsers, has every command and every flag.
- The project speaks of itself: no issue numbers or development history in the README, docs/,
  the package or the tests.
"""
import ast
import contextlib
import html
import importlib.util
import io
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tether_capture import cli
from tether_capture.cli._common import UsageError
from tether_capture.tools import cli_reference

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
GUIDE_PAGES = sorted(p for p in DOCS.rglob("*.md") if "report" not in p.relative_to(DOCS).parts)
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```\s*$", re.M | re.S)


def _fenced(path):
    return [(info.strip(), body) for info, body in FENCE.findall(path.read_text())]


def _example_lines():
    for path in [README] + GUIDE_PAGES:
        for info, body in _fenced(path):
            if info != "sh":
                continue
            for line in body.replace("\\\n", " ").splitlines():
                line = line.split(" #", 1)[0].strip()
                if line and not line.startswith("#"):
                    yield pytest.param(line, body, id=f"{path.relative_to(ROOT)}: {line[:60]}")


def _node_executables():
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "NODES" for t in node.targets):
            return set(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no NODES")


def _make_targets():
    return set(re.findall(r"^([a-z][a-z-]*):", (ROOT / "Makefile").read_text(), re.M))


def _slug(heading: str) -> str:
    """Python-Markdown's toc slug (what MkDocs makes a heading's id), for links from the README."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def _headings(path):
    in_code = False
    out = set()
    for line in path.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and re.match(r"#{1,6} ", line):
            out.add(_slug(line.lstrip("#").strip()))
    return out


# --- the README -------------------------------------------------------------------------------
def test_the_readme_starts_with_the_two_commands_and_is_short():
    text = README.read_text()
    assert len(text.splitlines()) <= 250
    info, body = _fenced(README)[0]
    assert body.split() == ["make", "demo", "make", "test"]
    assert text.index("```") < text.index("\n## ")   # before anything else is explained


def test_the_readme_names_every_command():
    table = README.read_text().split("## The commands at a glance", 1)[1].split("\n## ", 1)[0]
    for mod in cli.COMMAND_MODULES:
        assert f"`{mod.NAME}" in table, mod.NAME


def test_the_readme_links_reach_files_and_headings():
    links = re.findall(r"\]\(([^)#\s]+)(#[^)\s]+)?\)", README.read_text())
    assert links
    for target, anchor in links:
        if re.match(r"[a-z]+://", target):
            continue
        path = ROOT / target
        assert path.exists(), target
        if anchor:
            assert anchor[1:] in _headings(path), f"{target}{anchor}"


# --- the examples -----------------------------------------------------------------------------
@pytest.mark.parametrize("line, block", list(_example_lines()))
def test_an_example_command_is_what_the_code_takes(line, block):
    words = shlex.split(line.rstrip("&").strip())
    program, args = words[0], words[1:]
    if program == "kill":
        assert args == ["%1"], line                   # the shell's own: stops the job started with &
        return
    if program == "mkdir":
        assert args[0] == "-p" and all(not Path(a).is_absolute() for a in args[1:]), line
        return
    if program == "make":
        assert args and set(args) <= _make_targets(), line
        return
    assert program.startswith(".venv/bin/"), f"an example runs the venv's programs: {line}"
    name = Path(program).name
    for arg in args:                                  # files of the repository it names exist
        if re.match(r"(config|docs|benchmarks|test)/", arg):
            assert (ROOT / arg).exists(), arg
    if name == "tether-capture":
        own, ros_args = cli._split_ros_args(args)
        if "--help" in own:                           # cheap: print it
            with contextlib.redirect_stdout(io.StringIO()) as out, pytest.raises(SystemExit) as stop:
                cli.build_parser().parse_args(own)
            assert stop.value.code == 0 and "usage: tether-capture" in out.getvalue()
            return
        try:
            parsed = cli.build_parser().parse_args(own)
        except UsageError as exc:
            pytest.fail(f"{line}: {exc}")
        assert not ros_args or parsed.command == "run"
        if getattr(parsed, "record", None):           # a bag goes into a directory that exists
            parent = Path(parsed.record).parent
            assert parent == Path(".") or f"mkdir -p {parent}" in block, line
        if parsed.command == "arrival":               # cheap (no numpy): run it
            with contextlib.redirect_stdout(io.StringIO()) as out:
                assert cli.main(own) == 0
            assert "venus" in out.getvalue()
    elif name in _node_executables():
        assert args[:1] == ["--ros-args"], line
        if "--params-file" in args:
            assert (ROOT / args[args.index("--params-file") + 1]).is_file()
    elif name == "python":
        assert args[0] == "-m" and importlib.util.find_spec(args[1]) is not None, line
    elif name == "mkdocs":
        assert args[:1] in (["build"], ["serve"]), line
    else:
        pytest.fail(f"an example names a program the checks do not know: {line}")


# --- the site -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    # not -q: MkDocs then leaves the warnings uncounted and a strict build passes with them
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


def test_the_site_builds_in_strict_mode_with_every_guide_page(site):
    for page in GUIDE_PAGES + [DOCS / "report" / "report.md"]:
        rel = page.relative_to(DOCS).with_suffix("")
        built = site / (rel.parent if rel.name == "index" else rel) / "index.html"
        assert built.is_file(), page


def test_the_reference_has_every_command_and_every_flag(site):
    page = html.unescape((site / Path(cli_reference.PAGE).with_suffix("") / "index.html").read_text())
    parser = cli.build_parser()
    leaves = list(cli_reference.commands(parser))
    assert {path[0] for path, _, _ in leaves} == {mod.NAME for mod in cli.COMMAND_MODULES}
    sections = re.split(r'<h2 id="', page)
    by_id = {s.split('"', 1)[0]: s for s in sections[1:]}
    for path, sub, _help in leaves:
        section = by_id["tether-capture-" + "-".join(path)]
        flags = [o for a in sub._actions for o in a.option_strings if o not in ("-h", "--help")]
        assert flags, path
        for flag in flags:
            assert f"<code>{flag}</code>" in section, (path, flag)


def test_a_new_command_and_flag_reach_the_reference_with_no_edit(monkeypatch):
    class Probe:
        NAME = "probe-command"
        HELP = "a command added after the docs were written"

        @staticmethod
        def add_arguments(p):
            p.add_argument("--probe-flag-m-s", type=float, help="a flag added with it")

        main = staticmethod(lambda args: 0)

    monkeypatch.setattr(cli, "COMMAND_MODULES", cli.COMMAND_MODULES + (Probe,))
    text = cli_reference.markdown()
    assert "## tether-capture probe-command" in text and "`--probe-flag-m-s`" in text


# --- the project speaks of itself ----------------------------------------------------------------
HISTORY = re.compile(r"issue\s*[0-9#]|this\s+pass|\bsess" + r"ions?\b", re.I)
ALLOWED = re.compile(r"test sess" + r"ion|new_sess" + r"ion|a sess" + r"ion of its own", re.I)


def test_no_issue_numbers_or_development_history():
    files = [README] + [p for top in ("docs", "tether_capture", "test", "benchmarks") for p in sorted((ROOT / top).rglob("*"))
                        if p.suffix in (".py", ".md") and "__pycache__" not in p.parts]
    found = []
    for path in files:
        rel = path.relative_to(ROOT)
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if HISTORY.search(line) and not ALLOWED.search(line):
                found.append(f"{rel}:{n}: {line.strip()[:100]}")
    assert not found, "\n".join(found)
