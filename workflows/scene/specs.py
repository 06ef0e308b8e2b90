"""Scene specifications: read from a dict or a TOML scene file, validated, of any registered kind.

Each scene kind declares its spec class in its own module (``workflows/scene/kinds/<kind>.py``,
registered with ``workflows.scene.kind``); what they share is ``scene/spec_base.py``. This
module turns a flat dict (``scene`` = the kind's name, then the spec's fields) or a TOML scene
file (``rockfrag run --scene FILE``) into a validated spec, with errors that name the key and
the line at fault, and re-exports the built-in kinds' spec classes.
"""
from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

from ..core.inpaths import read_input_text
from ..core.toml_locate import locate
from . import kind as kinds
from .kinds.drop_weight import DropWeightSpec
from .kinds.rockfall import RockfallSpec
from .spec_base import SceneSpec

__all__ = ["DropWeightSpec", "RockfallSpec", "SceneSpec", "SceneKeyError", "scene_from_dict", "load_scene_file",
           "spec_class"]


def spec_class(kind: str):
    """The spec class of a scene kind (ValueError naming the known kinds for any other)."""
    return kinds.get(kind).spec_class


class SceneKeyError(ValueError):
    """A bad scene parameter, with the key path (table, key) it was given at (for the file's line)."""

    def __init__(self, message: str, keypath: tuple = ()):
        super().__init__(message)
        self.keypath = tuple(keypath)


def _flatten(d: dict) -> tuple[dict, dict]:
    """(flat dict, key -> key path) of a scene table whose sub-tables group keys; a key given twice
    (top level and a sub-table, or two sub-tables) is refused, never overridden."""
    flat, where = {}, {}
    for k, v in d.items():
        inner, prefix = (v.items(), (k,)) if isinstance(v, dict) else (((k, v),), ())
        for kk, vv in inner:
            path = prefix + (kk,)
            if isinstance(vv, dict):
                raise SceneKeyError(f"[{'.'.join(path)}]: scene tables group keys one level deep, not more", path)
            if kk in flat:
                def said(p):
                    return "at the top level" if len(p) == 1 else f"in [{p[0]}]"
                raise SceneKeyError(f"{kk} is given twice ({said(where[kk])} and {said(path)}): give it once", path)
            flat[kk], where[kk] = vv, path
    return flat, where


def scene_from_dict(d: dict):
    """A validated spec from a flat dict with ``scene`` = a registered kind's name.

    Sub-tables (e.g. ``[fidelity]`` in a TOML file) group keys: they are merged into the flat
    keys, and a key given twice is refused (:class:`SceneKeyError`, with the key path). Unknown
    keys are refused, naming them.
    """
    if not isinstance(d, dict):
        raise ValueError(f"scene must be a table/dict, got {type(d).__name__}")
    flat, where = _flatten(d)
    kind = flat.pop("scene", None)
    try:
        cls = spec_class(kind)
    except ValueError as exc:
        raise SceneKeyError(str(exc), where.get("scene", ())) from None
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(flat) - names)
    if unknown:
        raise SceneKeyError(f"unknown {kind} scene parameter(s): {', '.join(unknown)}", where[unknown[0]])
    required = [f.name for f in dataclasses.fields(cls)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [n for n in required if n not in flat]
    if missing:
        raise ValueError(f"{kind} scene lacks required parameter(s): {', '.join(missing)}")
    try:
        return cls(**flat).validate()
    except ValueError as exc:   # the parameter the message starts with: where it was given
        first = str(exc).split(" ", 1)[0]
        raise SceneKeyError(str(exc), where.get(first, ())) from None


def load_scene_file(path) -> object:
    """A validated spec from a TOML scene file (keys as in :func:`scene_from_dict`); errors name
    the file and the line of the key at fault."""
    path = Path(path)
    text = read_input_text(path, "scene file", "TOML")
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"scene file {str(path)!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ValueError(f"scene file {str(path)!r}: arrays or tables nested too deeply to be read") from None
    try:
        return scene_from_dict(d)
    except SceneKeyError as exc:
        line = locate(text, exc.keypath) if exc.keypath else None
        raise ValueError(f"scene file {str(path)}{f':{line}' if line else ''}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"scene file {str(path)}: {exc}") from None
