"""One rockfall run under two versions of the code, side by side: CPU ratio and byte-identical outputs.

    .venv/bin/python bench/bench_code_ab.py --base REV [--rounds 3] [--height 60] [--out DIR]
        [--set KEY=VALUE ...]

REV (a commit, e.g. ``HEAD~1``) is checked out into a temporary git worktree; the same point
(default: the quick study's ground, limestone D = 0.5 m, h = 60 m, seed 1: the block breaks and
its fragments settle on the bed, the phase where the per-step Python costs most) runs with this
tree's ``rockfrag run`` and the base's, alternating ``--rounds`` times (base, new, base, new, ...:
a load that drifts hits both alike). Printed per run: the step loop's CPU seconds
(completed.json ``loop_cpu_s``) and steps; then the median of the back-to-back pair ratios
new / base, and whether fragments.csv, ledger.csv, events.csv and energy.csv are byte-identical
between the two versions (a speed change that changes results is not a speed change).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COMPARED = ("fragments.csv", "ledger.csv", "events.csv", "energy.csv")


def _run(tree: Path, out: Path, a) -> dict:
    cmd = [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(tree)!r}); from workflows.cli import main; "
           "sys.exit(main())", "run", "rockfall", "--lithology", a.lithology, "--block-size", str(a.block_size),
           "--height", str(a.height), "--seed", str(a.seed), "--set", "bed_size_ratio=4.0", "--set", "vtk_frames=0",
           "--out", str(out)]
    for kv in a.set or []:
        cmd += ["--set", kv]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tree)
    loop = json.loads((out / "completed.json").read_text()).get("loop") or {}
    return {"cpu_s": float(loop["loop_cpu_s"]), "steps": int(loop["loop_steps"])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the commit to compare against (git rev)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--lithology", default="limestone")
    ap.add_argument("--block-size", type=float, default=0.5)
    ap.add_argument("--height", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--set", action="append", help="KEY=VALUE for both runs (rockfrag run --set)")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {a.rounds}")
    out = a.out or Path(tempfile.mkdtemp(prefix="bench_code_ab_"))
    base_tree = out / "base_tree"
    if not base_tree.is_dir():
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(base_tree), a.base], check=True,
                       stdout=subprocess.DEVNULL)
    try:
        ratios, identical = [], True
        for r in range(a.rounds):
            res = {}
            for name, tree in (("base", base_tree), ("new", REPO)):
                run_dir = out / f"{name}_r{r}"
                res[name] = _run(tree, run_dir, a)
                print(f"round {r}  {name:4s}  loop CPU {res[name]['cpu_s']:8.1f} s  {res[name]['steps']:>8,} steps",
                      flush=True)
            ratios.append(res["new"]["cpu_s"] / res["base"]["cpu_s"])
            same = [f for f in COMPARED if (out / f"base_r{r}" / f).read_bytes() == (out / f"new_r{r}" / f).read_bytes()]
            identical &= len(same) == len(COMPARED)
            print(f"round {r}  new / base CPU {ratios[-1]:.3f}; byte-identical: {', '.join(same) or 'none'}", flush=True)
        print(f"median new / base CPU over {a.rounds} round(s): {statistics.median(ratios):.3f} "
              f"(range {min(ratios):.3f}-{max(ratios):.3f}); outputs byte-identical in every round: {identical}")
        return 0 if identical else 1
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(base_tree)], check=False)


if __name__ == "__main__":
    sys.exit(main())
