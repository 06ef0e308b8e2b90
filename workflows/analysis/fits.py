"""Scaling fits with uncertainty: saturation law, master curve, Weibull (linearised and MLE).

* Saturation per lithology (paper, Fig. "quantif"): Br(l) = a (1 - exp(-b l)),
  non-linear least squares (``scipy.optimize.curve_fit``).
* Master curve across lithologies (paper Eq. 13): eta = k1 l^k2, non-linear least squares
  on the linear scale (the paper: "non-linear regression", k1 = 0.32, k2 = -0.15,
  R^2 > 0.9877).
* Weibull of Br per lithology (paper Eqs. 14-17): F(Br) = 1 - exp[-(Br/lambda)^m];
  linearised ln ln(1/Ps) = m ln Br - m ln Br0 with Bernard's median-rank plotting position
  F_i = (i - 0.3)/(n + 0.4) on the ascending sample, least squares (``scipy.stats.linregress``);
  and the maximum-likelihood fit ``scipy.stats.weibull_min.fit(Br, floc=0)``.

Every constant gets a 95 % interval by a nonparametric bootstrap over runs (resampling
the (x, y) pairs, or the Br sample, with replacement; percentile interval; seeded
``numpy.random.default_rng``). Where a closed form exists it is reported beside it
(``ci95_cov``: t-interval from the least-squares covariance; for the Weibull MLE the
asymptotic standard errors se(m) = m sqrt(0.608/n), se(lambda) = lambda/m sqrt(1.109/n)).
R^2 = 1 - SS_res/SS_tot on the scale of the fitted quantity.

Too few points, non-finite data or data that cannot be fitted (all zero, one distinct x)
raise ``ValueError`` with the reason; :func:`try_fit` turns that into a record saying
"fit not possible: <reason>".
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import stats
from scipy.optimize import curve_fit

__all__ = ["Fit", "fit_saturation", "fit_power_law", "fit_weibull_linearised", "fit_weibull_mle",
           "fit_linear", "weibull_plotting_positions", "saturation", "power_law", "try_fit", "PAPER",
           "DEFAULT_N_BOOT"]

DEFAULT_N_BOOT = 1000

# What the paper states (shared/seed/000_*.txt, Results): nothing else is given numerically.
PAPER = {
    "saturation": {"note": "a and b per lithology are shown in Fig. 'quantif' but not given numerically"},
    "master_curve": {"k1": 0.32, "k2": -0.15, "r2_min": 0.9877},
    "weibull_linearised": {"r2_min": 0.9664, "note": "m per lithology shown only in the inset of Fig. 'weib'"},
}


def saturation(l, a, b):
    """Br = a (1 - exp(-b l)) (paper, Fig. 'quantif')."""
    return a * -np.expm1(-b * np.asarray(l, dtype=float))


def power_law(l, k1, k2):
    """eta = k1 l^k2 (paper Eq. 13)."""
    return k1 * np.asarray(l, dtype=float) ** k2


@dataclass
class Fit:
    """A fitted model: constants with 95 % intervals, R^2, and how the intervals were made."""

    model: str
    params: dict  # name -> dict(value, ci95=[lo, hi], ci95_cov=[lo, hi] or None)
    r2: float
    n: int
    interval_method: str
    extra: dict = field(default_factory=dict)

    def value(self, name: str) -> float:
        return self.params[name]["value"]

    def to_dict(self) -> dict:
        return dict(ok=True, model=self.model, n=self.n, r2=_f(self.r2), interval_method=self.interval_method,
                    params={k: {kk: (_f(vv) if not isinstance(vv, (list, tuple)) else [_f(x) for x in vv])
                                for kk, vv in v.items()} for k, v in self.params.items()},
                    **self.extra)


def _f(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def try_fit(func, *args, **kwargs) -> dict:
    """``func(*args, **kwargs).to_dict()``, or ``{"ok": False, "reason": ...}`` when it cannot be fitted."""
    try:
        return func(*args, **kwargs).to_dict()
    except ValueError as exc:
        return {"ok": False, "reason": str(exc)}


# --------------------------------------------------------------------------- helpers
def _as_xy(x, y, xname, yname, min_n):
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"{xname} and {yname} differ in length ({x.size} vs {y.size})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError(f"{xname} or {yname} holds NaN or infinite values")
    if x.size < min_n:
        raise ValueError(f"too few points: {x.size} (need at least {min_n})")
    if np.all(y == 0):
        raise ValueError(f"all {yname} are zero: nothing to fit")
    if np.unique(x).size < 2:
        raise ValueError(f"all {xname} are equal ({float(x[0])!r}): the curve is not determined")
    return x, y


def _r2(y, yhat):
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    ss_res = float(np.sum((y - yhat) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


def _percentile_ci(samples, n_total):
    samples = np.asarray(samples, dtype=float)
    if samples.shape[0] < max(10, 0.5 * n_total):
        return None
    lo, hi = np.percentile(samples, [2.5, 97.5], axis=0)
    return lo, hi


def _bootstrap(n, refit, n_boot, seed):
    """Refit on ``n_boot`` resamples of the n indices; returns (array of successful fits, n_ok)."""
    rng = np.random.default_rng(seed)
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(int(n_boot)):
            idx = rng.integers(0, n, n)
            try:
                p = refit(idx)
            except (RuntimeError, ValueError, FloatingPointError, np.linalg.LinAlgError):
                continue
            if p is not None and np.all(np.isfinite(p)):
                out.append(p)
    return np.array(out), len(out)


def _check_n_boot(n_boot):
    if int(n_boot) != n_boot or n_boot < 0:
        raise ValueError(f"n_boot={n_boot!r} must be a non-negative integer")


def _curve_fit(f, x, y, p0, bounds):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        popt, pcov = curve_fit(f, x, y, p0=p0, bounds=bounds, maxfev=20000)
    return popt, pcov


def _ls_fit(model, f, x, y, p0, bounds, names, n_boot, seed, extra=None):
    _check_n_boot(n_boot)
    try:
        popt, pcov = _curve_fit(f, x, y, p0, bounds)
    except RuntimeError as exc:
        raise ValueError(f"least squares did not converge: {exc}") from None
    n, k = x.size, len(popt)
    yhat = f(x, *popt)
    r2 = _r2(y, yhat)
    dof = n - k
    tq = stats.t.ppf(0.975, dof) if dof > 0 else float("nan")
    se = np.sqrt(np.diag(pcov)) if np.all(np.isfinite(pcov)) else np.full(k, np.nan)

    def refit(idx):
        xi, yi = x[idx], y[idx]
        if np.unique(xi).size < k or np.all(yi == 0):
            return None
        pi = _curve_fit(f, xi, yi, popt, bounds)[0]
        return np.append(pi, _r2(yi, f(xi, *pi)))     # the resample's R^2 too (its interval)

    boot, n_ok = _bootstrap(n, refit, n_boot, seed) if n_boot else (np.zeros((0, k + 1)), 0)
    ci = _percentile_ci(boot, n_boot) if n_boot else None
    extra = {**(extra or {}), "r2_ci95": [_f(ci[0][k]), _f(ci[1][k])] if ci is not None else [None, None]}
    params = {}
    for j, name in enumerate(names):
        params[name] = dict(value=popt[j],
                            ci95=[ci[0][j], ci[1][j]] if ci is not None else [None, None],
                            ci95_cov=[popt[j] - tq * se[j], popt[j] + tq * se[j]], stderr_cov=se[j])
    method = (f"bootstrap over runs: {n_boot} resamples of the (x, y) pairs with replacement, percentile "
              f"interval, numpy default_rng(seed={seed}); {n_ok} refits succeeded. ci95_cov: t-interval "
              f"from the curve_fit covariance ({dof} degrees of freedom)")
    if ci is None:
        method += ". Bootstrap interval not available (too few successful refits)"
    return Fit(model, params, r2, n, method, extra)


# --------------------------------------------------------------------------- models
def fit_saturation(l, br, n_boot: int = DEFAULT_N_BOOT, seed: int = 0) -> Fit:
    """Fit Br(l) = a (1 - exp(-b l)) per lithology (at least 3 runs, 2 distinct l)."""
    x, y = _as_xy(l, br, "l", "Br", 3)
    if np.any(x < 0):
        raise ValueError("l must be >= 0")
    p0 = [max(float(y.max()), 1e-6), 1.0 / float(np.median(x[x > 0])) if np.any(x > 0) else 1.0]
    return _ls_fit("Br = a (1 - exp(-b l))", saturation, x, y, p0, ([0.0, 0.0], [np.inf, np.inf]),
                   ["a", "b"], n_boot, seed)


def fit_power_law(l, eta, n_boot: int = DEFAULT_N_BOOT, seed: int = 0) -> Fit:
    """Fit the master curve eta = k1 l^k2 (paper Eq. 13) by non-linear least squares."""
    x, y = _as_xy(l, eta, "l", "eta", 3)
    if np.any(x <= 0):
        raise ValueError("l must be > 0 for a power law (a run with h = 0 cannot be on the master curve)")
    pos = y > 0
    if pos.sum() >= 2 and np.unique(x[pos]).size >= 2:
        k2, lk1 = np.polyfit(np.log(x[pos]), np.log(y[pos]), 1)
        p0 = [math.exp(lk1), k2]
    else:
        p0 = [float(np.mean(y)), 0.0]
    return _ls_fit("eta = k1 l^k2", power_law, x, y, p0, ([-np.inf, -np.inf], [np.inf, np.inf]),
                   ["k1", "k2"], n_boot, seed, extra={"paper": PAPER["master_curve"]})


def fit_linear(x, y, xname="x", yname="y") -> Fit:
    """Straight line y = c0 + c1 x (``scipy.stats.linregress``); t-intervals from its standard errors."""
    x, y = _as_xy(x, y, xname, yname, 3)
    res = stats.linregress(x, y)
    tq = stats.t.ppf(0.975, x.size - 2)
    params = {"c0": dict(value=res.intercept, ci95=[res.intercept - tq * res.intercept_stderr,
                                                    res.intercept + tq * res.intercept_stderr]),
              "c1": dict(value=res.slope, ci95=[res.slope - tq * res.stderr, res.slope + tq * res.stderr])}
    return Fit(f"{yname} = c0 + c1 {xname}", params, res.rvalue ** 2, x.size,
               f"t-interval from the least-squares standard errors ({x.size - 2} degrees of freedom)")


def weibull_plotting_positions(n: int) -> np.ndarray:
    """Bernard's median rank F_i = (i - 0.3) / (n + 0.4), i = 1..n (ascending sample)."""
    if int(n) != n or n < 1:
        raise ValueError(f"n={n!r} must be a positive integer")
    i = np.arange(1, int(n) + 1)
    return (i - 0.3) / (n + 0.4)


def _positive_sample(br, min_n=3):
    b = np.asarray(br, dtype=float).ravel()
    if not np.all(np.isfinite(b)):
        raise ValueError("Br holds NaN or infinite values")
    if b.size and np.all(b == 0):
        raise ValueError("all Br are zero: no Weibull distribution to fit")
    pos = b[b > 0]
    if pos.size < min_n:
        raise ValueError(f"too few positive Br values: {pos.size} of {b.size} (need at least {min_n})")
    if np.unique(pos).size < 2:
        raise ValueError(f"all positive Br are equal ({float(pos[0])!r}): the Weibull modulus is not determined")
    return pos, int(b.size - pos.size)


def _weibull_line(b):
    b = np.sort(b)
    F = weibull_plotting_positions(b.size)
    x, y = np.log(b), np.log(-np.log1p(-F))
    res = stats.linregress(x, y)
    m = res.slope
    br0 = math.exp(-res.intercept / m) if m != 0 else float("nan")
    return m, br0, res, x, y


def fit_weibull_linearised(br, n_boot: int = DEFAULT_N_BOOT, seed: int = 0) -> Fit:
    """Linearised Weibull fit ln ln(1/Ps) = m ln Br - m ln Br0 (paper Eq. 17).

    Plotting position: Bernard's median rank on the ascending sample. Br <= 0 cannot be
    placed on the plot and are left out (their number is recorded as ``n_nonpositive``).
    """
    _check_n_boot(n_boot)
    b, n_zero = _positive_sample(br)
    m, br0, res, x, y = _weibull_line(b)

    def refit(idx):
        s = b[idx]
        if np.unique(s).size < 2:
            return None
        mm, bb, rr, *_ = _weibull_line(s)
        return np.array([mm, bb, rr.rvalue ** 2])

    boot, n_ok = _bootstrap(b.size, refit, n_boot, seed) if n_boot else (np.zeros((0, 3)), 0)
    ci = _percentile_ci(boot, n_boot) if n_boot else None
    tq = stats.t.ppf(0.975, b.size - 2) if b.size > 2 else float("nan")
    params = {"m": dict(value=m, ci95=[ci[0][0], ci[1][0]] if ci is not None else [None, None],
                        ci95_cov=[m - tq * res.stderr, m + tq * res.stderr]),
              "Br0": dict(value=br0, ci95=[ci[0][1], ci[1][1]] if ci is not None else [None, None], ci95_cov=None)}
    method = (f"bootstrap over runs: {n_boot} resamples of the Br sample with replacement, percentile interval, "
              f"numpy default_rng(seed={seed}); {n_ok} refits succeeded. ci95_cov (m only): t-interval from the "
              f"regression slope's standard error")
    return Fit("ln ln(1/Ps) = m ln Br - m ln Br0", params, res.rvalue ** 2, b.size, method,
               extra={"r2_ci95": [_f(ci[0][2]), _f(ci[1][2])] if ci is not None else [None, None],
                      "plotting_position": "Bernard median rank (i - 0.3)/(n + 0.4), ascending Br",
                      "n_nonpositive": n_zero, "paper": PAPER["weibull_linearised"]})


def _mle(b):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m, _, lam = stats.weibull_min.fit(b, floc=0)
    return m, lam


def fit_weibull_mle(br, n_boot: int = DEFAULT_N_BOOT, seed: int = 0) -> Fit:
    """Maximum-likelihood Weibull fit of Br: ``scipy.stats.weibull_min.fit(Br, floc=0)``.

    Returns m (shape) and lambda (scale = Br0) with bootstrap 95 % intervals and the
    asymptotic ones (``ci95_cov``); R^2 is that of the MLE line on the linearised plot
    (Bernard's median rank); ``ks_pvalue`` is the Kolmogorov-Smirnov p-value against the
    fitted law (optimistic, as the parameters come from the same sample).
    """
    _check_n_boot(n_boot)
    b, n_zero = _positive_sample(br)
    m, lam = _mle(b)
    if not (math.isfinite(m) and math.isfinite(lam) and m > 0 and lam > 0):
        raise ValueError(f"maximum-likelihood fit failed (m={m!r}, lambda={lam!r})")
    n = b.size

    def refit(idx):
        s = b[idx]
        if np.unique(s).size < 2:
            return None
        return np.array(_mle(s))

    boot, n_ok = _bootstrap(n, refit, n_boot, seed) if n_boot else (np.zeros((0, 2)), 0)
    ci = _percentile_ci(boot, n_boot) if n_boot else None
    se_m = m * math.sqrt(0.608 / n)
    se_lam = lam / m * math.sqrt(1.109 / n)
    bs = np.sort(b)
    y = np.log(-np.log1p(-weibull_plotting_positions(n)))
    r2 = _r2(y, m * np.log(bs) - m * math.log(lam))
    ks = stats.kstest(b, "weibull_min", args=(m, 0, lam))
    params = {"m": dict(value=m, ci95=[ci[0][0], ci[1][0]] if ci is not None else [None, None],
                        ci95_cov=[m - 1.96 * se_m, m + 1.96 * se_m], stderr_asymptotic=se_m),
              "lambda": dict(value=lam, ci95=[ci[0][1], ci[1][1]] if ci is not None else [None, None],
                             ci95_cov=[lam - 1.96 * se_lam, lam + 1.96 * se_lam], stderr_asymptotic=se_lam)}
    method = (f"bootstrap over runs: {n_boot} resamples of the Br sample with replacement, percentile interval, "
              f"numpy default_rng(seed={seed}); {n_ok} refits succeeded. ci95_cov: asymptotic normal interval, "
              f"se(m) = m sqrt(0.608/n), se(lambda) = lambda/m sqrt(1.109/n)")
    return Fit("F(Br) = 1 - exp[-(Br/lambda)^m], maximum likelihood (loc = 0)", params, r2, n, method,
               extra={"n_nonpositive": n_zero, "ks_pvalue": float(ks.pvalue),
                      "r2_note": "R^2 of the MLE line on the linearised plot (Bernard median rank)"})
