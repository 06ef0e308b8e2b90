"""Fits recover known constants from noisy synthetic data, within their stated intervals."""
import math

import numpy as np
import pytest
from scipy import stats

from workflows.analysis import fits as F


def _inside(p, true):
    lo, hi = p["ci95"]
    return lo <= true <= hi


def test_saturation_recovers_constants():
    rng = np.random.default_rng(42)
    l = np.repeat([0.25, 0.5, 1, 2, 5, 10, 25, 50, 100, 200, 400], 4).astype(float)
    a, b, sigma = 0.6, 0.05, 0.02
    br = F.saturation(l, a, b) + rng.normal(0, sigma, l.size)
    fit = F.fit_saturation(l, br, n_boot=300, seed=1)
    d = fit.to_dict()
    assert d["ok"] and d["n"] == l.size and d["r2"] > 0.97
    pa, pb = d["params"]["a"], d["params"]["b"]
    assert _inside(pa, a) and _inside(pb, b)
    assert _inside({"ci95": pa["ci95_cov"]}, a) and _inside({"ci95": pb["ci95_cov"]}, b)
    assert abs(pa["value"] - a) < 3 * pa["stderr_cov"] and abs(pb["value"] - b) < 3 * pb["stderr_cov"]
    assert "bootstrap" in d["interval_method"] and "seed=1" in d["interval_method"]


def test_saturation_bootstrap_is_seeded():
    rng = np.random.default_rng(3)
    l = np.repeat([1.0, 5, 25, 100], 3)
    br = F.saturation(l, 0.5, 0.03) + rng.normal(0, 0.02, l.size)
    one = F.fit_saturation(l, br, n_boot=50, seed=7).to_dict()
    two = F.fit_saturation(l, br, n_boot=50, seed=7).to_dict()
    assert one == two


def test_power_law_recovers_master_curve():
    rng = np.random.default_rng(5)
    l = np.geomspace(0.25, 400, 40)
    eta = F.power_law(l, 0.32, -0.15) * np.exp(rng.normal(0, 0.03, l.size))
    d = F.fit_power_law(l, eta, n_boot=300, seed=2).to_dict()
    assert d["ok"] and d["r2"] > 0.9
    assert _inside(d["params"]["k1"], 0.32) and _inside(d["params"]["k2"], -0.15)
    assert d["paper"]["k1"] == 0.32 and d["paper"]["k2"] == -0.15


def test_plotting_position_is_bernard():
    np.testing.assert_allclose(F.weibull_plotting_positions(4), (np.arange(1, 5) - 0.3) / 4.4)


@pytest.mark.parametrize("m, lam, seed", [(3.0, 0.4, 11), (1.5, 0.2, 12)])
def test_weibull_mle_recovers_known_sample(m, lam, seed):
    n = 200
    sample = stats.weibull_min.rvs(m, scale=lam, size=n, random_state=np.random.default_rng(seed))
    d = F.fit_weibull_mle(sample, n_boot=200, seed=0).to_dict()
    pm, pl = d["params"]["m"], d["params"]["lambda"]
    # within 3 asymptotic standard errors: se(m) = m sqrt(0.608/n), se(lambda) = lambda/m sqrt(1.109/n)
    assert abs(pm["value"] - m) < 3 * m * math.sqrt(0.608 / n)
    assert abs(pl["value"] - lam) < 3 * lam / m * math.sqrt(1.109 / n)
    assert pm["stderr_asymptotic"] == pytest.approx(pm["value"] * math.sqrt(0.608 / n))
    assert _inside(pm, m) and _inside(pl, lam)
    assert d["r2"] > 0.95 and d["ks_pvalue"] > 0.01


def test_weibull_linearised_recovers_known_sample():
    m, lam, n = 2.5, 0.3, 150
    sample = stats.weibull_min.rvs(m, scale=lam, size=n, random_state=np.random.default_rng(21))
    d = F.fit_weibull_linearised(sample, n_boot=300, seed=0).to_dict()
    assert d["r2"] > 0.95
    assert _inside(d["params"]["m"], m) and _inside(d["params"]["Br0"], lam)
    assert "Bernard" in d["plotting_position"] and d["n_nonpositive"] == 0


def test_weibull_linearised_drops_zeros_and_says_so():
    sample = np.array([0.0, 0.0, 0.1, 0.2, 0.3, 0.35, 0.5])
    d = F.fit_weibull_linearised(sample, n_boot=0).to_dict()
    assert d["n"] == 5 and d["n_nonpositive"] == 2


def test_linear_fit():
    x = np.array([10.0, 20, 30, 40])
    d = F.fit_linear(x, 1 + 0.5 * x, "E", "m").to_dict()
    assert d["params"]["c1"]["value"] == pytest.approx(0.5) and d["r2"] == pytest.approx(1.0)


@pytest.mark.parametrize("func, args, match", [
    (F.fit_saturation, ([1.0, 2.0], [0.1, 0.2]), "too few points"),
    (F.fit_saturation, ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0]), "all Br are zero"),
    (F.fit_saturation, ([1.0, 2.0, np.nan], [0.1, 0.2, 0.3]), "NaN"),
    (F.fit_saturation, ([2.0, 2.0, 2.0], [0.1, 0.2, 0.3]), "all l are equal"),
    (F.fit_power_law, ([0.0, 1.0, 2.0], [0.1, 0.2, 0.3]), "l must be > 0"),
    (F.fit_weibull_mle, ([0.0, 0.0, 0.0],), "all Br are zero"),
    (F.fit_weibull_mle, ([0.1, 0.2],), "too few"),
    (F.fit_weibull_linearised, ([0.1, np.nan, 0.3, 0.4],), "NaN"),
    (F.fit_weibull_linearised, ([0.2, 0.2, 0.2, 0.2],), "equal"),
])
def test_unfittable_data_is_refused(func, args, match):
    with pytest.raises(ValueError, match=match):
        func(*args, n_boot=10) if func is not F.fit_linear else func(*args)
    rec = F.try_fit(func, *args, n_boot=10)
    assert rec["ok"] is False and rec["reason"]


def test_r2_has_a_bootstrap_interval_around_it():
    rng = np.random.default_rng(3)
    l = np.repeat([1.0, 2.0, 5.0, 10.0, 20.0, 50.0], 4)
    br = F.saturation(l, 0.8, 0.1) + rng.normal(0, 0.03, l.size)
    for fit in (F.fit_saturation(l, br, n_boot=200), F.fit_weibull_linearised(np.abs(br) + 0.01, n_boot=200)):
        d = fit.to_dict()
        lo, hi = d["r2_ci95"]
        assert lo < hi <= 1.0 and lo <= d["r2"] + 0.05     # the interval is around the fit's R^2 (bootstrap: not centred)
    assert F.fit_saturation(l, br, n_boot=0).to_dict()["r2_ci95"] == [None, None]
