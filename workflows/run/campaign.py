"""Run one chunk of drop-weight trials (``campaign.py`` in a chunk directory) until it completes.

A chunk is many trials in one YADE process (``yade_scripts/drop_weight_campaign.py``);
it resumes at the first missing trial, so a crashed (seen: ``malloc(): unaligned fastbin
chunk``) or hung chunk is relaunched, at most ``max_launches`` times (``run.retry``, the one
retry policy). A trial that took the process down twice is recorded as failed by the campaign
script itself.
"""
from __future__ import annotations

from pathlib import Path

from .launcher import launch, yade_command, yade_env
from .retry import CHUNK_LAUNCHES, relaunch_chunk

#: what a chunk writes when every trial is done
CAMPAIGN_DONE = "campaign_done.json"
#: a log silent for this long means a hung trial (the scenes print at least every 5 s while stepping;
#: seen: YADE stuck inside O.run after a reset)
STALL_S = 180.0


def run_chunk(task: dict, sweep_dir=None, stop_event=None) -> dict:
    """Run the chunk ``task["chunk_dir"]`` (time limit ``task["timeout_s"]`` per launch); its outcome.

    The signature is that of a sweep executor's task (``sweep.executors``); ``sweep_dir``
    and ``stop_event`` are not used. Outcome keys: chunk, ok, exit_code, wall_s, message, launches.
    """
    chunk_dir = Path(task["chunk_dir"])
    timeout_s = task.get("timeout_s")
    max_launches = int(task.get("max_launches", CHUNK_LAUNCHES))
    yade_cmd = task.get("yade_cmd", "yade")
    launches = 1
    out = _launch_once(chunk_dir, timeout_s, yade_cmd)
    while relaunch_chunk(out["ok"], out["timed_out"], launches, max_launches):
        launches += 1
        out = _launch_once(chunk_dir, timeout_s, yade_cmd)
    out["launches"] = launches
    return out


def _launch_once(chunk_dir: Path, timeout_s: float | None, yade_cmd: str, stall_s: float = STALL_S) -> dict:
    """Run ``campaign.py`` in ``chunk_dir`` once (appending to log.txt)."""
    res = launch(yade_command("campaign.py", 1, yade_cmd), chunk_dir, chunk_dir / "log.txt", env=yade_env(1),
                 timeout_s=timeout_s, stall_s=stall_s, append_log=True)
    rc = res.exit_code
    ok = rc == 0 and (chunk_dir / CAMPAIGN_DONE).is_file() and not (res.timed_out or res.stalled)
    msg = "completed" if ok else (f"timed out after {timeout_s} s" if res.timed_out else
                                  f"stalled: no progress for {stall_s:g} s (killed)" if res.stalled else
                                  f"exit code {rc}; see {chunk_dir / 'log.txt'}")
    return {"chunk": chunk_dir.name, "ok": ok, "exit_code": rc, "wall_s": res.wall_s, "message": msg,
            "timed_out": res.timed_out}
