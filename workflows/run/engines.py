"""The registry of simulation engines: how each writes its input into a run directory and launches.

Every engine shares the run directory (``run/rundir.py``): the host writes ``params.json``
and the engine's input (:attr:`Engine.input_name`), the engine writes the same tables, VTK
series and completion record back. An engine is one :class:`Engine` entry here (passed to
:func:`register`) plus its engine-side folder beside ``yade_scripts/``; a spec names its
engine in its ``engine`` field (``"yade"`` by default) and ``--engine`` of the commands that
run scenes sets it (``cli/run_options.add_engine_option``).
"""
from __future__ import annotations

import subprocess
from dataclasses import dataclass
from typing import Callable

from ..scene.scriptgen import scene_script
from ..scene.spec_base import DEFAULT_ENGINE
from ..core.paths import REPO_ROOT
from . import liggghts_engine
from .launcher import yade_command, yade_env
from .rundir import SCENE_PY


@dataclass(frozen=True)
class Engine:
    """One engine (module docstring). The callables take what a run knows; none starts a process
    but :attr:`version` (the runner launches :attr:`command` through ``run.launcher``)."""

    name: str
    input_name: str           # the engine's input in the run directory
    write_input: Callable     # (params, repo_root, monitors) -> the input's text
    command: Callable         # (input_name, threads, yade_cmd) -> argv; yade_cmd: the YADE program asked for
    env: Callable             # threads -> the process environment
    version: Callable         # program -> its version line, or None when it cannot be run
    executable: str           # the engine's program
    label: str = ""           # how messages name it (default: its name)
    check: Callable | None = None     # (spec, monitors) -> None, ValueError for what it does not run
    failure_detail: Callable | None = None   # run_dir -> the engine's own error line of a failed run, or None

    @property
    def title(self) -> str:
        return self.label or self.name


def _yade_version(program: str = "yade") -> str | None:
    try:
        out = subprocess.run([program, "--version"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return out.strip().splitlines()[0] if out.strip() else None


_ENGINES: dict = {}


def register(engine: Engine) -> Engine:
    if engine.name in _ENGINES and _ENGINES[engine.name] is not engine:
        raise ValueError(f"engine {engine.name!r} is registered twice")
    _ENGINES[engine.name] = engine
    return engine


def names() -> tuple:
    return tuple(_ENGINES)


def get(name) -> Engine:
    """The engine called ``name``; ValueError naming the known ones for any other value."""
    if not isinstance(name, str) or name not in _ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, _ENGINES))}, got {name!r}")
    return _ENGINES[name]


#: YADE 2023.02a (Debian's): scene.py from scene/scriptgen.py, run as ``yade -j1 -x -n scene.py``
YADE = register(Engine(
    name=DEFAULT_ENGINE, input_name=SCENE_PY,
    write_input=lambda params, repo_root=None, monitors=(): scene_script(params, repo_root or REPO_ROOT, monitors),
    command=lambda input_name, threads=1, yade_cmd="yade": yade_command(input_name, threads, yade_cmd),
    env=yade_env, version=_yade_version, executable="yade", label="YADE"))

#: LIGGGHTS-PUBLIC 3.8.0 (Debian's): scene.py from run/liggghts_engine.py, run as ``python3.11 scene.py``
#: (``mpirun -np N`` for N > 1 processes); docs/engines.md
LIGGGHTS = register(Engine(
    name=liggghts_engine.NAME, input_name=SCENE_PY,
    write_input=lambda params, repo_root=None, monitors=(): liggghts_engine.scene_script(params, repo_root, monitors),
    command=lambda input_name, threads=1, yade_cmd="yade": liggghts_engine.command(input_name, threads),
    env=liggghts_engine.env, version=liggghts_engine.version, executable="liggghts", label="LIGGGHTS",
    check=liggghts_engine.check_spec, failure_detail=liggghts_engine.last_error))
