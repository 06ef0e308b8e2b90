"""The one retry policy of crashed runs: which launches are relaunched, and how often.

YADE 2023.02a dies at random on a signal (:data:`launcher.CRASH_SIGNALS`: heap corruption in
its CGAL polyhedra intersection, docs/scenes.md). That is no property of the inputs, so a
crashed launch is relaunched; a time-out, a stall or an error the scene reports is final.
Only the two callers of the launcher that start engines for runs ask this module:

* :func:`relaunch_scene` (``runner.run_scene``): a scene is relaunched after a crash, at most
  :data:`SCENE_CRASH_RETRIES` times (three launches in all);
* :func:`relaunch_chunk` (``campaign.run_chunk``): a chunk of drop-weight trials resumes at its
  first missing trial, so it is relaunched after any failure but a time-out, at most
  :data:`CHUNK_LAUNCHES` launches (a trial that took the process down twice is recorded as
  failed by the campaign script itself, so the chunk moves on).

Every layer above (sweeps, studies, commands) passes a failed run through as failed; it is run
again only when asked (``--retry-failed``).
"""
from __future__ import annotations

from .launcher import Launch

#: relaunches of a scene whose YADE process died on a crash signal
SCENE_CRASH_RETRIES = 2
#: launches of a campaign chunk at most (the first and five resumptions)
CHUNK_LAUNCHES = 6


def check_retries(crash_retries) -> int:
    """``crash_retries`` if it is an integer >= 0, else ValueError naming it."""
    if isinstance(crash_retries, bool) or not isinstance(crash_retries, int) or crash_retries < 0:
        raise ValueError(f"crash_retries must be a non-negative integer, got {crash_retries!r}")
    return crash_retries


def relaunch_scene(launch: Launch, crashes_so_far: int, crash_retries: int = SCENE_CRASH_RETRIES) -> bool:
    """Whether a scene's launch that ended as ``launch`` is launched again (module docstring).

    >>> relaunch_scene(Launch(exit_code=-6), crashes_so_far=0)      # SIGABRT: a crash
    True
    >>> relaunch_scene(Launch(exit_code=-6), crashes_so_far=2)      # the retries are used up
    False
    >>> relaunch_scene(Launch(exit_code=1), crashes_so_far=0)       # the scene failed: final
    False
    >>> relaunch_scene(Launch(exit_code=-9, timed_out=True), 0)     # killed on its time limit: final
    False
    """
    return launch.crashed and crashes_so_far < crash_retries


def relaunch_chunk(ok: bool, timed_out: bool, launches_so_far: int, max_launches: int = CHUNK_LAUNCHES) -> bool:
    """Whether a campaign chunk is launched again after a launch that was ``ok`` or not (module docstring).

    >>> relaunch_chunk(ok=False, timed_out=False, launches_so_far=1)
    True
    >>> relaunch_chunk(ok=False, timed_out=True, launches_so_far=1)
    False
    """
    return not ok and not timed_out and launches_so_far < max_launches
