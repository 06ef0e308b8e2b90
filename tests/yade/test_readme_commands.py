"""Every command line README.md shows is run here, made small where the command allows it.

The commands are read from README.md with a Markdown parser (markdown-it-py), so a command added
to the README is a new test case without touching this file:

* every line of a fenced code block tagged ``bash``, ``sh``, ``shell`` or ``console`` (untagged
  blocks are diagrams), with ``\\`` continuations joined and ``#`` comments dropped;
* every inline code span (in prose or in a table) whose first word is a program
  (:data:`PROGRAMS`) and that has at least one argument (a lone ``rockfrag`` is a name).

A line is cut at ``&&`` and ``;`` into parts, each run in README order in one workspace (a
temporary directory with ``data`` and ``.ci`` linked from the repository, the working directory
of every command), so a command finds what the ones before it wrote (``render runs/rf`` the run
of ``run rockfall ... --out runs/rf``). Each ``rockfrag`` part is first parsed by the real parser
(every option given exists and takes its value) and its sub-command's ``--help`` must work; then
it runs in-process through ``workflows.cli.main`` in its small form (:data:`SMALL`: options
added or values replaced, never an option removed) and must exit 0. A sub-command without an
entry in :data:`SMALL` runs exactly as written. The few that are not run say why in
:data:`NOT_RUN` (the measured cost of their smallest form, and the test of that form or of their parts).
``bash .ci/setup`` and ``bash .ci/test`` are what CI runs around this suite: they are checked
for shell syntax (``bash -n``) only.
"""
from __future__ import annotations

import argparse
import os
import shlex
import subprocess
from pathlib import Path

import pytest
from markdown_it import MarkdownIt

from workflows.cli.main import build_parser, main as cli_main

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"
#: the first words that make an inline code span a command line
PROGRAMS = ("rockfrag", ".venv/bin/rockfrag", "bash", "sh", "yade", "python", "python3", ".venv/bin/python",
            "apt-get", "pip", "git", "cd")
SHELL_TAGS = ("bash", "sh", "shell", "console")
ROCKFRAG = ("rockfrag", ".venv/bin/rockfrag")
#: scripts CI runs itself (.ci/run): their syntax is checked, running them here would nest the suite
CI_SCRIPTS = (".ci/setup", ".ci/test")

# ----------------------------------------------------------------------------- reading the README


def readme_command_lines(text: str) -> list[str]:
    """The command lines of a Markdown text, in order (see the module docstring for the rules)."""
    lines = []
    for tok in MarkdownIt("commonmark").enable("table").parse(text):
        if tok.type == "fence" and tok.info.strip().split(" ")[0] in SHELL_TAGS:
            lines += _block_lines(tok.content)
        elif tok.type == "inline":
            for child in tok.children or ():
                words = child.content.split()
                if child.type == "code_inline" and len(words) > 1 and words[0] in PROGRAMS:
                    lines.append(child.content.strip())
    return lines


def _block_lines(content: str) -> list[str]:
    out, pending = [], ""
    for raw in content.splitlines():
        line = pending + raw.lstrip() if pending else raw
        if line.rstrip().endswith("\\"):
            pending = line.rstrip()[:-1].rstrip() + " "
            continue
        pending = ""
        if line.strip().startswith("$ "):
            line = line.strip()[2:]
        if line.strip() and not line.strip().startswith("#"):
            out.append(line.strip())
    return out


def command_parts(line: str) -> list[list[str]]:
    """A command line cut at ``&&`` and ``;`` into argv lists (shell words, ``#`` comments dropped)."""
    lex = shlex.shlex(line, posix=True, punctuation_chars=";&|<>()")
    lex.whitespace_split = True
    lex.commenters = "#"
    parts, cur = [], []
    for word in lex:
        if word in ("&&", ";"):
            parts.append(cur)
            cur = []
        elif set(word) <= set(";&|<>()"):
            raise ValueError(f"README command {line!r}: {word!r} is not run by this test (only && and ;)")
        else:
            cur.append(word)
    return parts + [cur] if cur else parts


COMMAND_LINES = readme_command_lines(README.read_text(encoding="utf-8"))

# ----------------------------------------------------------------------------- small forms

#: a D/4 bed 4 D square and 0.5 D deep: the quick preset's ratios, whose settled beds are shipped
#: (data/beds), so no run here settles a bed
QUICK_BED = ["--set", "bed_size_ratio=4", "--set", "bed_extent_factor=4", "--set", "bed_depth_factor=0.5", "--set", "bed_base_depth_factor=0"]
#: a rockfall of 0.01 s of simulated time, its intended end (a run to rest takes minutes here)
SHORT_ROCKFALL = ["--set", "end_criterion=max_time", "--set", "max_time_s=0.01"]
#: one tiny block for the field commands (d_eq 0.12 m), in the workspace
TINY_IBSD = "tiny_ibsd.csv"
#: one point of the quick grid, for ``rockfrag sweep`` in place of the README's sweep file
TINY_SWEEP = """[sweep]
name = "readme_tiny"
scene = "rockfall"
lithologies = ["limestone"]
timeout_s = 300
[grid]
block_size_m = [0.5]
height_m = [2.0]
[replicates]
seeds = [1]
[fidelity]
breakage_enabled = true
bed_size_ratio = 4.0
bed_extent_factor = 4.0
bed_depth_factor = 0.5
bed_base_depth_factor = 0.0
end_criterion = "max_time"
max_time_s = 0.01
"""


def _small_run(argv):
    kind = argv[1] if len(argv) > 1 else ""
    if kind == "drop-weight":
        # 0.3 ms: the ball has hit and broken the particle (at 0.27 ms); the README's fragments (spheres of
        # at least 4 mm, the calibration's fidelity) as given
        return [with_options(argv, add=["--set", "max_time_s=0.0003", "--quiet"])]
    if kind == "rockfall":
        return [with_options(argv, replace={"--block-size": "0.5", "--height": "2"},
                             add=QUICK_BED + SHORT_ROCKFALL + ["--quiet"])]
    return [argv]


def _small_sweep(argv):
    """The README's sweep file is read and listed (no engine); a one-point file runs in its place."""
    file_i = next(i for i, a in enumerate(argv[1:], 1) if not a.startswith("-") and argv[i - 1] not in _VALUED)
    Path("readme_tiny.toml").write_text(TINY_SWEEP)
    listed = with_options(argv, add=["--list"])
    ran = list(argv)
    ran[file_i] = "readme_tiny.toml"
    return [listed, with_options(ran, add=["--workers", "1", "--no-progress"])]


_VALUED = ("--out", "--workers", "--scheduler", "--dask-local", "--export-yade-batch", "--engine")

#: sub-command -> argv -> the argv lists to run (each the README's, with options added or values replaced)
SMALL = {
    "study": lambda a: [with_options(a, add=["--max-points", "2", "--set", "end_criterion=max_time",
                                             "--set", "max_time_s=0.01", "--workers", "2", "--no-progress"])],
    "run": _small_run,
    "sweep": _small_sweep,
    # the figures of an analysis are drawn by the study above (its analysis is the same code)
    "analyze": lambda a: [with_options(a, add=["--n-boot", "20", "--no-figures"])],
    "render": lambda a: [with_options(a, add=["--width", "160", "--quiet"])],
    "calibrate": lambda a: [with_options(a, add=["--levels", "1", "--trials", "1", "--max-time", "0.001",
                                                 "--workers", "1"])],
    "stability": lambda a: [with_options(a, add=["--case", "unstable_dt_limestone_D1_h10", "--workers", "1"])],
}

#: sub-command -> (why it is parsed here but not run, the test of its small form, a word that test holds).
#: Costs measured on this 2-core machine while other YADE runs shared it.
NOT_RUN = {
    "calibrate-field": ("its smallest form (one 0.12 m block at Vallirana's height on the shipped D/4 bed, "
                        "recorded to the end of its impacts) took 47 s here; no test runs it end to end in YADE, "
                        "its fit and outputs are tested on hand-made records",
                        "tests/host/test_field_calibration.py", "write_outputs"),
    "validate": ("its smallest form (one block, two strength replicates, each followed to rest) ran for more "
                 "than 5 min here", "tests/yade/test_validation.py", '"validate"'),
    "surrogate-check": ("its inputs are a validate and a calibrate-field directory, neither made here",
                        "tests/host/test_surrogate_check.py", '"surrogate-check"'),
    "ensemble-precision": ("its input is a calibrate-field directory, not made here",
                           "tests/host/test_field_calibration.py", '"ensemble-precision"'),
    "t10-rule-offline": ("its input is a calibrate-field directory, not made here",
                         "tests/host/test_field_calibration.py", '"t10-rule-offline"'),
    "accuracy": ("its smallest ladder (one scene, one knob, two seeds) took 25 s here",
                 "tests/yade/test_accuracy_quick.py", '"accuracy"'),
    "guard-check": ("its input is runs that ended at rest; this test's runs end at a fixed time (a quick-study "
                    "point followed to rest takes minutes here)", "tests/yade/test_break_at_strength.py", "guard_x2"),
    "engine-check": ("its smallest case (--case fixed: a sphere drop in both engines) took 38 s here",
                     "tests/liggghts/test_drop_check.py", 'cases=("fixed",)'),
}


def with_options(argv, replace=None, add=()):
    """``argv`` with the values of the options in ``replace`` changed and the ``add`` words appended
    (an option the README gives is never removed, so its name is still tried)."""
    out = list(argv)
    for opt, value in (replace or {}).items():
        if opt in out:
            out[out.index(opt) + 1] = value
    return out + list(add)


# ----------------------------------------------------------------------------- the tests


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """The directory every README command runs in: like the repository root (``data``, ``.ci``)."""
    ws = tmp_path_factory.mktemp("readme")
    for name in ("data", ".ci"):
        (ws / name).symlink_to(REPO / name)
    (ws / TINY_IBSD).write_text("volume_m3\n0.001\n")
    old = Path.cwd()
    os.chdir(ws)
    yield ws
    os.chdir(old)


def _sub_commands() -> dict:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def _check_parses(argv):
    """Every option given exists and takes its value; the sub-command's --help works."""
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
    except SystemExit as exc:
        pytest.fail(f"README's rockfrag {' '.join(argv)}: refused by the parser (exit {exc.code})")
    assert not extra, f"README's rockfrag {' '.join(argv)}: unknown arguments {extra}"
    assert getattr(args, "func", None), f"README's rockfrag {' '.join(argv)}: no sub-command"
    head = argv[:2] if argv[0] == "run" and len(argv) > 1 and not argv[1].startswith("-") else argv[:1]
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(head + ["--help"])
    assert exc.value.code == 0


def _run_rockfrag(argv, capsys):
    _check_parses(argv)
    sub = argv[0]
    if sub in NOT_RUN:
        why, test, word = NOT_RUN[sub]
        assert (REPO / test).is_file() and word in (REPO / test).read_text(), \
            f"NOT_RUN[{sub!r}] names {test} ({word}): no longer there"
        return f"parsed, not run: {why}; see {test}"
    for small in SMALL.get(sub, lambda a: [a])(argv):
        _check_parses(small)
        rc = cli_main(small)
        out = capsys.readouterr()
        assert rc == 0, f"rockfrag {' '.join(small)} exited {rc}:\n{out.out[-2000:]}\n{out.err[-3000:]}"
    return "ran"


@pytest.mark.parametrize("line", COMMAND_LINES, ids=[f"{i:02d}" for i in range(len(COMMAND_LINES))])
def test_readme_command_runs(line, workspace, capsys):
    for argv in command_parts(line):
        program, args = argv[0], argv[1:]
        if program in ROCKFRAG:
            print(line, "->", _run_rockfrag(args, capsys))
        elif program in ("bash", "sh") and args and args[0] in CI_SCRIPTS:
            proc = subprocess.run(["bash", "-n", str(REPO / args[0])], capture_output=True, text=True)
            assert proc.returncode == 0, f"{args[0]}: {proc.stderr}"
        else:
            pytest.fail(f"README command {line!r}: this test does not know how to run {program!r}; "
                        "add its small form to tests/yade/test_readme_commands.py")


def test_readme_shows_every_sub_command_once_at_least():
    """A sub-command added to the CLI is added to README's command table (and so run here)."""
    shown = {p[1] for line in COMMAND_LINES for p in command_parts(line) if p[0] in ROCKFRAG and len(p) > 1}
    missing = sorted(set(_sub_commands()) - shown)
    assert not missing, f"README.md shows no example of rockfrag {', '.join(missing)}"
    assert set(NOT_RUN) <= shown and set(SMALL) <= shown    # no stale entry here either


def test_the_reader_finds_commands_in_blocks_tables_and_prose():
    text = """
Some prose with `rockfrag`, a name, and `--out DIR`, an option.

```bash
bash .ci/setup && .venv/bin/rockfrag study \\
    --out results/study   # the main job
# a comment
```

```
scene -> run -> analysis
```

| command | example |
| --- | --- |
| export | `rockfrag export runs/rf --format vtu` |

Run `rockfrag render runs/rf --out a.gif` to watch it.
"""
    lines = readme_command_lines(text)
    assert lines == ["bash .ci/setup && .venv/bin/rockfrag study --out results/study   # the main job",
                     "rockfrag export runs/rf --format vtu", "rockfrag render runs/rf --out a.gif"]
    assert command_parts(lines[0]) == [["bash", ".ci/setup"], [".venv/bin/rockfrag", "study", "--out", "results/study"]]
    assert command_parts("rockfrag run rockfall --set bed_far_field='\"fixed\"'") == \
        [["rockfrag", "run", "rockfall", "--set", 'bed_far_field="fixed"']]
