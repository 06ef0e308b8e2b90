"""The registry of scene kinds: every module that needs to know a kind asks here.

A scene kind is declared once, in its own module ``workflows/scene/kinds/<kind>.py``, as a
:class:`SceneKind` passed to :func:`register`: its spec class, the grid axes of a sweep and
their letters in run names, the options of ``rockfrag run <kind>``, what its ``scene.py``
holds (:class:`ScriptParts`), whether it stands on a settled bed, and how its pictures are
framed and titled. The modules of that folder are imported on the first question
(:func:`get`, :func:`names`, :func:`all_kinds`), so a new kind is one module there (plus,
for YADE, its body builders in ``yade_scripts/``); docs/architecture.md shows a minimal one.
"""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from typing import Callable

#: the kind of a run whose params.json names none (runs written before ``scene`` was recorded)
LEGACY_KIND = "rockfall"


@dataclass(frozen=True)
class Option:
    """One option of ``rockfrag run <kind>`` that sets a spec field (an axis, usually)."""

    flag: str                 # "--block-size"
    field: str                # the spec field it sets, "block_size_m"
    help: str
    metavar: str = "M"
    integer: bool = False     # an integer (else a decimal number); the command line reads it so


@dataclass(frozen=True)
class ScriptParts:
    """What a kind puts into its ``scene.py``; ``scene/scriptgen.py`` writes everything else.

    ``bodies`` are the lines of ``main()`` (indented four spaces) that add the kind's bodies
    and set ``rock_id``; the three id expressions are evaluated in ``main()`` after them;
    ``monitor`` builds the object whose ``update()`` ends the run and whose ``summary`` goes
    into completed.json. ``functors`` are YADE's functors the kind's own bodies need in
    contact (the fragments' are added by scriptgen). The other fields are optional hooks, each
    a piece of ``main()`` at its place (empty: nothing there): names that PyRunner commands look
    up (``globals``), lines after the rock contact law is made (``after_contacts``) and after the
    monitor (``after_monitor``), a condition on the per-check time step (``timestep_guard``),
    lines of the step loop's check after the monitor's update (``step_lines``, 12 spaces, an
    ``elif`` of it allowed), lines adding engines after the monitor's runner (``engines``), lines
    after the breakage callback's last call and before the final VTK frame (``before_outputs``),
    and lines that write fragments.csv instead of the plain writer (``outputs``).
    """

    modules: tuple            # yade_scripts modules the scene imports for this kind
    bodies: str
    monitor: str
    functors: frozenset
    impactor_ids: str = "[]"  # energy.csv's impactor columns
    sphere_ids: str = "[]"    # non-rock spheres of the VTK series (the ball, the bed)
    bed_ids: str = "[]"       # energy.csv's bed columns
    imports: str = ""         # any other import lines of the scene (after the yade_scripts import)
    globals: tuple = ()
    after_contacts: str = ""
    after_monitor: str = ""
    timestep_guard: str = ""  # e.g. "not sleep.active": the time step is set at a check only then
    step_lines: str = ""
    engines: str = ""
    before_outputs: str = ""
    outputs: str = ""


@dataclass(frozen=True)
class SceneKind:
    """One scene kind (module docstring). ``name`` is the ``scene`` of a spec, a params.json and a sweep file."""

    name: str
    spec_class: type
    help: str                                 # one line of ``rockfrag run --help``
    axes: tuple                               # a sweep's grid axes (spec fields), in run-name order
    axis_letters: dict                        # axis -> its letter in run names
    name_prefix: str                          # run names start with it
    options: tuple                            # :class:`Option` of ``rockfrag run <kind>`` (required)
    script: Callable                          # params -> :class:`ScriptParts`
    headline: Callable                        # params -> the title of its pictures
    size_field: str                           # params.json key of the rock's size (m)
    zero_axes: tuple = ()                     # axes that may be 0 in a sweep (a height); others > 0
    settled_bed: bool = False                 # params["bed"] is settled once and cached by the runner
    frame_on_bed: bool = False                # pictures centred on the bed top and no wider than the bed

    def __post_init__(self):
        if self.spec_class.kind != self.name:
            raise ValueError(f"scene kind {self.name!r}: its spec class says kind = {self.spec_class.kind!r}")
        missing = [a for a in self.axes if a not in self.axis_letters]
        if missing:
            raise ValueError(f"scene kind {self.name!r}: axes without a run-name letter: {missing}")

    def rock_size_m(self, params: dict) -> float:
        """The rock's size of a run's params.json (m)."""
        return float(params[self.size_field])


_KINDS: dict = {}
_LOADED = False


def register(kind: SceneKind) -> SceneKind:
    """Add ``kind`` to the registry (a kind module does this once, at import); returns it."""
    old = _KINDS.get(kind.name)
    if old is not None and old is not kind:
        raise ValueError(f"scene kind {kind.name!r} is registered twice (by {old.spec_class.__module__} "
                         f"and {kind.spec_class.__module__})")
    _KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove a kind (a test that registered its own)."""
    _KINDS.pop(name, None)


def _load() -> None:
    """Import every module of ``workflows/scene/kinds/`` (each registers its kind), once."""
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    package = importlib.import_module(__package__ + ".kinds")
    for m in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        importlib.import_module(f"{package.__name__}.{m.name}")


def names() -> tuple:
    """The registered kinds' names, in name order (whatever imported a kind module first)."""
    _load()
    return tuple(sorted(_KINDS))


def all_kinds() -> tuple:
    """The registered kinds, in name order."""
    return tuple(_KINDS[n] for n in names())


def get(name) -> SceneKind:
    """The kind called ``name``; ValueError naming the known ones for any other value."""
    _load()
    if not isinstance(name, str) or name not in _KINDS:
        raise ValueError(f"scene must be one of {', '.join(names())}, got {name!r}")
    return _KINDS[name]


def of_params(params: dict) -> SceneKind:
    """The kind of a run from its params.json (:data:`LEGACY_KIND` when it names none)."""
    return get(params.get("scene", LEGACY_KIND))


def format_length(x_m: float) -> str:
    """A length for titles: millimetres below 0.1 m, else metres.

    >>> format_length(0.02), format_length(1.0)
    ('20 mm', '1 m')
    """
    return f"{x_m * 1000:g} mm" if x_m < 0.1 else f"{x_m:g} m"
