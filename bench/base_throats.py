"""The pore throats of a run's bed, layer by layer: which pieces can pass into the base.

    .venv/bin/python bench/base_throats.py RUN_DIR [RUN_DIR ...]

For each layer of the run's bed (the ground's grains; the base's, told apart by radius): the throat
diameters' median and 90th percentile / D, the share of faces a sphere of the run's smallest
simulated fragment (``min_fragment_size_m``) passes, and whether it percolates down through the
layer (workflows/analysis/bed_throats.py). A 1 D layer is too thin for the path test (its flat top
and bottom open one). Read by docs/convergence.md, "Where the pieces go".
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from workflows.analysis.bed_throats import bed_layers, layer_throats  # noqa: E402


def describe(run_dir: Path) -> str:
    params = json.loads((run_dir / "params.json").read_text())
    D, bed = float(params["block_size_m"]), params["bed"]
    piece_d_m = float(params["fidelity"]["min_fragment_size_m"])
    xyzr = np.load(run_dir / "bed.npz")["xyzr"]
    lines = [f"{run_dir}: D {D:g} m, piece {piece_d_m / D:.3g} D"]
    for name, xs in bed_layers(xyzr, bed).items():
        t = layer_throats(xs, 0.5 * float(bed["extent_m"]), piece_d_m)
        lines.append(f"  {name}: {t['n_grains']} grains of {t['grain_d_m'] / D:.3f} D; throats / D median "
                     f"{t['throat_median_m'] / D:.3f}, p90 {t['throat_p90_m'] / D:.3f}; passable by the piece "
                     f"{100 * t['share_passable']:.1f} % of faces; a path down through the layer: "
                     f"{'yes' if t['percolates'] else 'no'}")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for arg in sys.argv[1:]:
        print(describe(Path(arg)))
