"""Fit the breakage parameters S, Emin,ref and A to the user's drop-weight data (host side).

S and Emin,ref: binomial maximum likelihood of the breakage counts under paper Eqs. 6-8
(grid, then Nelder-Mead over ln S, ln Emin,ref), 95% profile-likelihood intervals (the
likelihood is not smooth in Emin,ref). A: least squares of the passing fractions under
Eqs. 9-10, its interval conditional on S and Emin,ref. Reference files are CSV (one header
line, ``#`` comments); every error names the file, the row and the column. Columns, method
and outputs: docs/calibration.md.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

import breakage_plugin as bp
from breakage_plugin import Material, SizeLaw, as_material

from ..core.tables import fail_row, numeric_column, read_csv_table, require_columns


__all__ = [
    "PbData",
    "PsdData",
    "PbFit",
    "AFit",
    "read_reference_pb",
    "read_reference_psd",
    "wilson_interval",
    "pb_negative_log_likelihood",
    "fit_pb",
    "fit_t10_max",
]

#: chi-square quantile for a 95% profile-likelihood interval with one parameter
_CHI2_95 = float(stats.chi2.ppf(0.95, 1))
#: probabilities are clipped to [_EPS, 1 - _EPS] in the likelihood (a break below Emin costs ~27.6 nats)
_EPS = 1e-12


# --------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class PbData:
    """Breakage counts per energy level (arrays of equal length)."""

    specific_energy_j_per_kg: np.ndarray
    trials: np.ndarray
    breaks: np.ndarray
    particle_size_m: np.ndarray
    source: str = "<memory>"

    def __post_init__(self):
        n = len(self.specific_energy_j_per_kg)
        for name in ("trials", "breaks", "particle_size_m"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"PbData.{name} has {len(getattr(self, name))} entries, expected {n}")


@dataclass(frozen=True)
class PsdData:
    """Cumulative mass passing of the progeny at one energy and one particle size."""

    size_ratio: np.ndarray          # x = sieve size / d_parent, in (0, 1]
    passing_fraction: np.ndarray    # in [0, 1]
    specific_energy_j_per_kg: float
    particle_size_m: float
    source: str = "<memory>"


def read_reference_pb(path, particle_size_m: float | None = None) -> PbData:
    """Read breakage counts per energy level from a CSV (columns in the module docstring).

    ``particle_size_m`` gives the particle size when the file has no
    ``particle_size_m`` column (an error if both are missing; the column wins
    if both are given and they differ).
    """
    src = str(path)
    df = read_csv_table(path, "reference file")
    require_columns(df, ("specific_energy_j_per_kg", "trials", "breaks"), src)
    e = numeric_column(df, "specific_energy_j_per_kg", src)
    if (e <= 0).any():
        fail_row(src, "specific_energy_j_per_kg", e, e <= 0, "specific energy must be > 0")
    counts = {}
    for col in ("trials", "breaks"):
        v = numeric_column(df, col, src)
        if (v < 0).any():
            fail_row(src, col, v, v < 0, "a count cannot be negative")
        if (v != np.round(v)).any():
            fail_row(src, col, v, v != np.round(v), "a count must be a whole number")
        counts[col] = v.astype(int)
    if (counts["trials"] < 1).any():
        fail_row(src, "trials", counts["trials"].astype(float), counts["trials"] < 1, "trials must be >= 1")
    over = counts["breaks"] > counts["trials"]
    if over.any():
        i = int(np.flatnonzero(over)[0])
        raise ValueError(
            f"{src}: row {i + 1}, column 'breaks': breaks ({counts['breaks'][i]}) exceed "
            f"trials ({counts['trials'][i]})"
        )
    if "particle_size_m" in df.columns:
        d = numeric_column(df, "particle_size_m", src)
        if (d <= 0).any():
            fail_row(src, "particle_size_m", d, d <= 0, "particle size must be > 0")
    elif particle_size_m is not None:
        d_one = float(particle_size_m)
        if not (math.isfinite(d_one) and d_one > 0):
            raise ValueError(f"particle_size_m must be finite and > 0, got {particle_size_m!r}")
        d = np.full(len(df), d_one)
    else:
        raise ValueError(
            f"{src}: no column 'particle_size_m' and no particle size given "
            f"(add the column, or pass --particle-sizes with one size / particle_size_m=)"
        )
    return PbData(e, counts["trials"], counts["breaks"], d, source=src)


def _constant_or_given(df, col, given, src, positive=True) -> float:
    if col in df.columns:
        v = numeric_column(df, col, src)
        if positive and (v <= 0).any():
            fail_row(src, col, v, v <= 0, "must be > 0")
        if not np.allclose(v, v[0], rtol=1e-9, atol=0):
            fail_row(src, col, v, ~np.isclose(v, v[0], rtol=1e-9, atol=0),
                      f"must be the same on every row (row 1 has {v[0]:g})")
        return float(v[0])
    if given is None:
        raise ValueError(f"{src}: no column {col!r} and no {col} given by the caller")
    g = float(given)
    if not (math.isfinite(g) and (g > 0 or not positive)):
        raise ValueError(f"{col} must be finite and > 0, got {given!r}")
    return g


def read_reference_psd(path, specific_energy_j_per_kg: float | None = None,
                       particle_size_m: float | None = None) -> PsdData:
    """Read a progeny size distribution at one energy (columns in the module docstring)."""
    src = str(path)
    df = read_csv_table(path, "reference file")
    require_columns(df, ("passing_fraction",), src)
    if "size_m" not in df.columns and "size_ratio" not in df.columns:
        raise ValueError(f"{src}: missing column 'size_m' or 'size_ratio' (one of them is needed)")
    frac = numeric_column(df, "passing_fraction", src)
    bad = (frac < 0) | (frac > 1)
    if bad.any():
        fail_row(src, "passing_fraction", frac, bad, "passing fraction must be in [0, 1]")
    energy = _constant_or_given(df, "specific_energy_j_per_kg", specific_energy_j_per_kg, src)
    d = _constant_or_given(df, "particle_size_m", particle_size_m, src)
    if "size_ratio" in df.columns:
        ratio = numeric_column(df, "size_ratio", src)
        bad = (ratio <= 0) | (ratio > 1)
        if bad.any():
            fail_row(src, "size_ratio", ratio, bad, "size ratio size/d_parent must be in (0, 1]")
    else:
        size = numeric_column(df, "size_m", src)
        if (size <= 0).any():
            fail_row(src, "size_m", size, size <= 0, "sieve size must be > 0")
        if (size > d).any():
            fail_row(src, "size_m", size, size > d, f"sieve size must not exceed the particle size {d:g} m")
        ratio = size / d
    return PsdData(ratio, frac, energy, d, source=src)


# --------------------------------------------------------------------------- Wilson
def wilson_interval(breaks, trials, confidence: float = 0.95):
    """Wilson score interval of a binomial proportion (arrays in, (lo, hi) arrays out).

    Uses ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``.
    """
    k = np.atleast_1d(np.asarray(breaks, dtype=int))
    n = np.atleast_1d(np.asarray(trials, dtype=int))
    lo = np.empty(k.shape, dtype=float)
    hi = np.empty(k.shape, dtype=float)
    for i, (ki, ni) in enumerate(zip(k, n)):
        if ni < 1 or ki < 0 or ki > ni:
            raise ValueError(f"wilson_interval: need 0 <= breaks <= trials and trials >= 1, got {ki}/{ni} (at index {i})")
        ci = stats.binomtest(int(ki), int(ni)).proportion_ci(confidence_level=confidence, method="wilson")
        lo[i], hi[i] = ci.low, ci.high
    return lo, hi


# --------------------------------------------------------------------------- Pb fit
def _with_params(material: Material, s=None, emin_ref=None, a=None, name=None) -> Material:
    kw = {}
    if s is not None:
        kw["selection_s_kg_per_j"] = float(s)
    if emin_ref is not None:
        kw["e_min_ref_j_per_kg"] = float(emin_ref)
    if a is not None:
        kw["t10_max"] = float(a)
    if name is not None:
        kw["name"] = name
    return dataclasses.replace(material, **kw)


def model_pb(data: PbData, material: Material, s: float, emin_ref: float, emin_scaling: str) -> np.ndarray:
    """Model Pb at each level for given S and Emin,ref (paper Eqs. 6-8, no prior damage)."""
    mat = _with_params(material, s=s, emin_ref=emin_ref)
    return np.asarray(
        bp.breakage_probability(data.specific_energy_j_per_kg, data.particle_size_m, mat, emin_scaling=emin_scaling),
        dtype=float,
    )


def pb_negative_log_likelihood(data: PbData, material: Material, s: float, emin_ref: float,
                               emin_scaling: str = "vogel_peukert") -> float:
    """-ln L of the binomial counts under Pb(E, d; S, Emin,ref) (constant binomial terms dropped)."""
    p = np.clip(model_pb(data, material, s, emin_ref, emin_scaling), _EPS, 1 - _EPS)
    k = data.breaks
    n = data.trials
    return float(-(k * np.log(p) + (n - k) * np.log1p(-p)).sum())


@dataclass
class PbFit:
    """Result of :func:`fit_pb` (95% profile-likelihood intervals)."""

    s_kg_per_j: float
    s_interval: tuple
    e_min_ref_j_per_kg: float
    e_min_ref_interval: tuple
    d_ref_m: float
    emin_scaling: str
    neg_log_likelihood: float
    n_levels: int
    n_trials: int
    method: str = "binomial maximum likelihood over (ln S, ln Emin,ref); 95% profile-likelihood intervals"
    warnings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["s_interval"] = list(self.s_interval)
        d["e_min_ref_interval"] = list(self.e_min_ref_interval)
        return d


def _log_bounds(data: PbData, material: Material, emin_scaling: str):
    """Search box in (ln S, ln Emin,ref): wide enough for any sensible data set."""
    ratio = data.particle_size_m / material.d_ref_m
    e = data.specific_energy_j_per_kg
    # Emin(d) = Emin,ref * g(d), g from the size law: bounds on Emin,ref that map Emin(d) to [1e-3 min E, 10 max E]
    g = np.asarray(SizeLaw(emin_scaling).min_energy(data.particle_size_m, material.d_ref_m, 1.0))
    lo_emin = 1e-3 * float(np.min(e / g))
    hi_emin = 10.0 * float(np.max(e / g))
    # S * ratio * E spans [1e-4, 1e3] over the data
    lo_s = 1e-4 / float(np.max(ratio * e))
    hi_s = 1e3 / float(np.min(ratio * e))
    return np.log([lo_s, hi_s]), np.log([lo_emin, hi_emin])


def _multistart(nll, gs, ge, starts: int = 5):
    """Nelder-Mead from the ``starts`` best points of the grid ``gs`` x ``ge``; the best result."""
    vals = np.array([[nll((a, b)) for b in ge] for a in gs])
    best = None
    for flat in np.argsort(vals, axis=None)[:starts]:
        i, j = np.unravel_index(flat, vals.shape)
        res = optimize.minimize(nll, x0=[gs[i], ge[j]], method="Nelder-Mead",
                                options=dict(xatol=1e-7, fatol=1e-10, maxiter=4000))
        if best is None or res.fun < best.fun:
            best = res
    return best


def _profile_interval(profile, x_hat, lo, hi, label, nll_hat, warnings) -> tuple:
    """The 95% profile-likelihood interval (exp of its ends) of a parameter on the log scale.

    Walks outwards from ``x_hat`` until 2 (profile - nll_hat) exceeds the chi-square quantile,
    then brackets and root-finds; an end not found before the search bound ``lo`` / ``hi`` is
    open (0 or inf) and says so in ``warnings``.
    """
    def excess(x):
        return 2.0 * (profile(x) - nll_hat) - _CHI2_95
    out = []
    for bound, sign in ((lo, -1), (hi, +1)):
        x_prev = x_hat
        found = None
        for step in np.geomspace(1e-3, abs(bound - x_hat) + 1e-12, 40):
            x = x_hat + sign * step
            if (sign < 0 and x <= bound) or (sign > 0 and x >= bound):
                break
            if excess(x) > 0:
                found = x
                break
            x_prev = x
        if found is None:
            warnings.append(f"{label}: 95% interval open towards the search bound ({math.exp(bound):.3g})")
            out.append(0.0 if sign < 0 else math.inf)
            continue
        a, b = sorted((x_prev, found))
        try:
            root = optimize.brentq(excess, a, b, xtol=1e-9) if excess(a) * excess(b) < 0 else found
        except ValueError:
            root = found
        out.append(math.exp(root))
    return tuple(out)


def fit_pb(data: PbData, material, emin_scaling: str = "vogel_peukert", grid: int = 41) -> PbFit:
    """Fit S and Emin,ref by binomial maximum likelihood (paper Eqs. 6-8); see module docstring.

    ``material``: the base lithology (its d_ref_m is kept). Raises ValueError on
    data that cannot identify the parameters (fewer than two energy levels,
    or no break / no survival at all).
    """
    material = as_material(material)
    if emin_scaling not in bp.criterion.EMIN_SCALINGS:
        raise ValueError(f"emin_scaling must be one of {bp.criterion.EMIN_SCALINGS}, got {emin_scaling!r}")
    levels = len(data.specific_energy_j_per_kg)
    if levels < 2:
        raise ValueError(f"{data.source}: need at least 2 energy levels to fit S and Emin,ref, got {levels}")
    if data.breaks.sum() == 0:
        raise ValueError(f"{data.source}: no particle broke at any level: S and Emin,ref cannot be fitted")
    if (data.breaks == data.trials).all():
        raise ValueError(f"{data.source}: every particle broke at every level: S and Emin,ref cannot be fitted")

    (ls_lo, ls_hi), (le_lo, le_hi) = _log_bounds(data, material, emin_scaling)

    def nll(theta):
        ls, le = theta
        if not (ls_lo <= ls <= ls_hi and le_lo <= le <= le_hi):
            return 1e300
        return pb_negative_log_likelihood(data, material, math.exp(ls), math.exp(le), emin_scaling)

    gs = np.linspace(ls_lo, ls_hi, grid)
    ge = np.linspace(le_lo, le_hi, grid)
    best = _multistart(nll, gs, ge)
    ls_hat, le_hat = best.x
    nll_hat = float(best.fun)
    warnings = []

    def profile_emin(le):
        r = optimize.minimize_scalar(lambda ls: nll((ls, le)), bounds=(ls_lo, ls_hi), method="bounded",
                                     options=dict(xatol=1e-9))
        # the profile in S is smooth and unimodal for fixed Emin; guard with the grid anyway
        g = min(nll((a, le)) for a in gs)
        return min(float(r.fun), g)

    def profile_s(ls):
        # piecewise smooth in Emin (jumps where Emin(d) crosses a data energy): grid, then refine
        fine = np.linspace(le_lo, le_hi, 4 * grid)
        v = np.array([nll((ls, b)) for b in fine])
        j = int(np.argmin(v))
        lo_b, hi_b = fine[max(j - 1, 0)], fine[min(j + 1, len(fine) - 1)]
        r = optimize.minimize_scalar(lambda le: nll((ls, le)), bounds=(lo_b, hi_b), method="bounded",
                                     options=dict(xatol=1e-9))
        return min(float(r.fun), float(v[j]))

    s_int = _profile_interval(profile_s, ls_hat, ls_lo, ls_hi, "S", nll_hat, warnings)
    e_int = _profile_interval(profile_emin, le_hat, le_lo, le_hi, "Emin,ref", nll_hat, warnings)
    for label, x, lo, hi in (("S", ls_hat, ls_lo, ls_hi), ("Emin,ref", le_hat, le_lo, le_hi)):
        if min(x - lo, hi - x) < 1e-3 * (hi - lo):
            warnings.append(f"{label}: the maximum-likelihood estimate lies on the search bound; not identified")
    return PbFit(
        s_kg_per_j=math.exp(ls_hat), s_interval=s_int,
        e_min_ref_j_per_kg=math.exp(le_hat), e_min_ref_interval=e_int,
        d_ref_m=float(material.d_ref_m), emin_scaling=emin_scaling,
        neg_log_likelihood=nll_hat, n_levels=levels, n_trials=int(data.trials.sum()),
        warnings=warnings,
    )


# --------------------------------------------------------------------------- A fit
@dataclass
class AFit:
    """Result of :func:`fit_t10_max` (A = t10_max, paper Eq. 9)."""

    t10_max: float
    t10_max_interval: tuple
    t10_at_energy: float
    t10_interval: tuple
    saturation: float  # 1 - exp(-S Ecum d/dref) at the PSD's energy
    specific_energy_j_per_kg: float
    particle_size_m: float
    rms_residual: float
    n_points: int
    method: str = ("least squares of the passing fraction on A, t10 = A * Pb-factor (paper Eqs. 9-10); "
                   "95% interval from the Jacobian covariance, conditional on S and Emin,ref")
    warnings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["t10_max_interval"] = list(self.t10_max_interval)
        d["t10_interval"] = list(self.t10_interval)
        return d


def fit_t10_max(psd: PsdData, material, s_kg_per_j: float | None = None,
                e_min_ref_j_per_kg: float | None = None, emin_scaling: str = "vogel_peukert") -> AFit:
    """Fit A (t10_max) to a progeny size distribution by least squares (see module docstring).

    ``s_kg_per_j`` / ``e_min_ref_j_per_kg`` default to the base material's.
    """
    material = as_material(material)
    mat = _with_params(material, s=s_kg_per_j, emin_ref=e_min_ref_j_per_kg)
    n_pts = len(psd.size_ratio)
    if n_pts < 2:
        raise ValueError(f"{psd.source}: need at least 2 points of the size distribution to fit A, got {n_pts}")
    # the saturation factor 1 - exp(-S Ecum d/dref) of Eqs. 6 and 9 (= Pb at this energy)
    sat = float(bp.breakage_probability(psd.specific_energy_j_per_kg, psd.particle_size_m, mat,
                                        emin_scaling=emin_scaling))
    if sat <= 1e-9:
        raise ValueError(
            f"{psd.source}: specific energy {psd.specific_energy_j_per_kg:g} J/kg is at or below Emin "
            f"for d = {psd.particle_size_m:g} m: the model gives t10 = 0 there, A cannot be fitted"
        )
    ratio = np.asarray(psd.size_ratio, dtype=float)
    y = np.asarray(psd.passing_fraction, dtype=float)
    a_hi = 0.999  # betainc(alpha, beta, 1) = 1 for every n: A = 1 leaves no tail exponent below d/75

    def resid(p):
        a_val = float(p[0])
        m_a = _with_params(mat, a=a_val)  # the tail below d/75 depends on A (breakage_plugin.progeny)
        return np.asarray(bp.progeny_passing(ratio, min(a_val * sat, 1.0), m_a), dtype=float) - y

    best = None
    for x0 in (0.1, 0.4, 0.8):
        r = optimize.least_squares(resid, x0=[x0], bounds=([1e-6], [a_hi]), method="trf", x_scale=[0.1])
        if best is None or r.cost < best.cost:
            best = r
    a_hat = float(best.x[0])
    warnings = []
    dof = n_pts - 1
    rss = float(2.0 * best.cost)
    jac = np.asarray(best.jac, dtype=float)
    jtj = float((jac.T @ jac).item())
    if jtj > 0 and dof > 0:
        se = math.sqrt(rss / dof / jtj)
        half = float(stats.t.ppf(0.975, dof)) * se
    else:
        half = math.nan
        warnings.append("A interval undefined (zero Jacobian or no residual degrees of freedom)")
    a_int = (max(a_hat - half, 0.0), min(a_hat + half, 1.0))
    if a_hi - a_hat < 1e-6:
        warnings.append(f"fitted A lies on its upper bound {a_hi}: the size distribution is finer than "
                        "the model reaches at this energy with the fitted S and Emin,ref")
    t10_hat = a_hat * sat
    t_int = (a_int[0] * sat, a_int[1] * sat)
    return AFit(
        t10_max=a_hat, t10_max_interval=a_int, t10_at_energy=t10_hat, t10_interval=t_int,
        saturation=sat, specific_energy_j_per_kg=psd.specific_energy_j_per_kg,
        particle_size_m=psd.particle_size_m, rms_residual=math.sqrt(rss / n_pts), n_points=n_pts,
        warnings=warnings,
    )
