"""A YADE polyhedron body that is the same in every process (runs inside YADE).

YADE's ``Polyhedra`` computes its hull with CGAL's ``convex_hull_3`` (quickhull), which
chains the horizon edges through a ``std::map`` keyed by vertex *addresses*. When the
hull's vertices span two of CGAL's storage blocks (more than 14 vertices), their relative
address order, and with it the order of the facets and vertices YADE sums the volume,
centroid and inertia over, depends on what the process allocated before. The body then
differs in the last bits from one process to the next (measured: the centroid height of
a 0.2 m block, hence its potential energy, in the last digit), and contacts amplify that.

:func:`polyhedron` builds every body in one dedicated thread that does nothing else:
glibc gives that thread its own malloc arena, whose history is only the builds before
(the same sequence in every process of one scene), so the hull no longer depends on the
main thread's or the step thread's heap (the ports YADE found busy, the environment,
address-space randomisation, the hash seed). One long-lived thread, not a new thread per
body: a new thread may or may not inherit the arena of one that has just exited,
depending on timing. Measured and explained in docs/scenes.md ("Repeatability").
"""
from __future__ import annotations

import queue
import threading

from yade import Vector3, polyhedra_utils

_jobs: queue.Queue = queue.Queue()
_builder = None


def _serve():
    while True:
        job, reply = _jobs.get()
        try:
            reply.put((True, job()))
        except BaseException as exc:  # noqa: BLE001 - carried to the caller's thread
            reply.put((False, exc))


def _in_builder_thread(job):
    """``job()`` run in the builder thread (started at the first call); its result, or its exception raised here."""
    global _builder
    if _builder is None:
        _builder = threading.Thread(target=_serve, name="rockfrag-polyhedra", daemon=True)
        _builder.start()
    reply: queue.Queue = queue.Queue(maxsize=1)
    _jobs.put((job, reply))
    ok, value = reply.get()
    if not ok:
        raise value
    return value


def polyhedron(material, vertices_m, fixed: bool = False, color=(0.8, 0.5, 0.3)):
    """``polyhedra_utils.polyhedra(material, v=vertices_m, seed=0, ...)``, built in the builder thread.

    ``vertices_m``: (k, 3) global vertex positions (m). The body sits at the true centroid,
    rotated to principal axes (YADE's convention).
    """
    verts = [Vector3(*map(float, p)) for p in vertices_m]
    return _in_builder_thread(lambda: polyhedra_utils.polyhedra(material, v=verts, fixed=fixed, seed=0, color=color))
