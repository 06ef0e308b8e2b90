"""Does Br follow l = h/D or h? (workflows/analysis/scaling_variable.py): the test tells the two apart on runs
made by either law, and a report states it."""
import numpy as np
import pytest

from workflows.analysis.scaling_variable import fit_scaling_exponent
from workflows.present.report import scaling_variable_lines

H = np.repeat([2.0, 6.0, 20.0, 60.0, 200.0], 8)
D = np.tile([0.5, 1.0, 2.0, 4.0], 10)


def _noisy(br, seed=1):
    return np.clip(br + np.random.default_rng(seed).normal(0, 0.02, br.size), 0, None)


@pytest.mark.parametrize("law, x, verdict", [("l", H / D, "l"), ("h", H, "h")])
def test_the_scaling_variable_is_recovered_and_the_other_is_rejected(law, x, verdict):
    r = fit_scaling_exponent(H, D, _noisy(0.5 * -np.expm1(-0.03 * x)), n_boot=200)
    lo, hi = r["kappa"]["ci95"]
    assert r["verdict"] == verdict, r
    assert lo <= {"l": -1.0, "h": 0.0}[law] <= hi
    other = r["fixed"]["h" if law == "l" else "l"]["r2"]
    assert r["fixed"][law]["r2"] > other + 0.05        # the wrong scaling explains the runs visibly worse


def test_one_block_size_cannot_tell():
    with pytest.raises(ValueError, match="one block size only"):
        fit_scaling_exponent([2.0, 6.0, 20.0, 60.0], [1.0] * 4, [0.0, 0.1, 0.3, 0.4])


def test_the_report_states_the_verdict():
    r = fit_scaling_exponent(H, D, _noisy(0.5 * -np.expm1(-0.03 * H)), n_boot=100)
    text = "\n".join(scaling_variable_lines({"scaling_variable": {"limestone": r, "granite": {"ok": False,
                                                                                                "reason": "x"}}}))
    assert "follows h alone" in text and "not determined: x" in text


def test_the_size_law_predicts_the_exponent_of_runs_that_follow_it():
    """Runs whose Br follows h g(D) (a tavares size law, d0 = 1 m, at the grid's sizes) give a free
    kappa whose interval holds the size law's; far from d0 the law predicts 0 (d0 << D) and phi
    (d0 >> D)."""
    from breakage_plugin.size_law import SizeLaw
    from workflows.analysis.scaling_variable import size_law_kappa

    law = SizeLaw("tavares", d0_m=1.0, phi=1.0)
    g = law.size_factor(D, 0.01)
    r = fit_scaling_exponent(H, D, _noisy(0.5 * -np.expm1(-0.0004 * H * g)), n_boot=200)
    lo, hi = r["kappa"]["ci95"]
    k = size_law_kappa(D, g)
    assert 0.3 < k < 0.7 and lo <= k <= hi, (k, r["kappa"])
    assert not lo <= -1.0 <= hi                     # and it is not the paper's l
    assert abs(size_law_kappa(D, SizeLaw("tavares", d0_m=1e-4, phi=1.0).size_factor(D, 0.01))) < 1e-3
    assert abs(size_law_kappa(D, SizeLaw("tavares", d0_m=1e3, phi=1.0).size_factor(D, 0.01)) - 1.0) < 1e-2
    assert np.isnan(size_law_kappa([1.0, 1.0], [2.0, 2.0]))
