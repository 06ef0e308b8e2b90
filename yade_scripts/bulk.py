"""Coordinates of many bodies in one C++ pass (runs inside YADE).

A Python loop over ``O.bodies[i].state.pos`` costs about 2 us a body (the 700 spheres of the D/4
ground: 1.6 ms for their m g z at every monitor check); YADE's
``_utils.coordsAndDisplacements(axis)`` walks the bodies in C++ (0.04 ms for the same 700) and
returns one coordinate of every existing body in id order, erased ids skipped. The coordinates of
``ids`` are then its items at the same indices as long as no body of a lower id than theirs has
been erased: true of the bed, whose walls and spheres are the scene's first bodies and are never
erased (only rock bodies are, yade_scripts/breakage/replace.py, and they come after it).
:class:`Coordinates` checks that at every call on the highest of ``ids`` (an erased body below
it would shift its item to the next body's coordinate) and otherwise reads the bodies one by one:
the values are the same floats either way.
"""
from __future__ import annotations

from yade import _utils


class Coordinates:
    """One coordinate (axis 0, 1, 2: x, y, z in m) of the bodies ``ids`` of ``O``, in their order."""

    def __init__(self, O, ids):
        self.O = O
        self.ids = [int(i) for i in ids]
        self._last = max(self.ids) if self.ids else -1
        # every body up to the highest id exists now (the bulk read relies on it; checked per call)
        self._bulk = all(O.bodies[k] is not None for k in range(self._last + 1))

    def axis(self, k: int) -> list:
        """Coordinate ``k`` of every body of ``ids`` (floats, m)."""
        if not self.ids:
            return []
        if self._bulk:
            column = _utils.coordsAndDisplacements(k)[0]
            last = self.O.bodies[self._last]
            if len(column) > self._last and last is not None and column[self._last] == last.state.pos[k]:
                return [column[i] for i in self.ids]
            self._bulk = False     # a body below them was erased: read them one by one from now on
        bodies = self.O.bodies
        return [bodies[i].state.pos[k] for i in self.ids]
