"""The rock contact law against its closed form: a non-breaking cube (symmetric
body) dropped flat on the anvil, at several time steps, with the observed convergence order.

The drops run in real YADE (``yade_scripts/contact_analytic.py``, the drop-weight scene's
builders, functors and RockContactLaw); the closed form is that of a linear
spring-dashpot (``workflows/studies/contact_check.py``): duration pi/omega_d, rebound
e = exp(-zeta pi / sqrt(1 - zeta^2)), peak elastic and total force. Each step size is
run at three phases of the first contact (initial gaps), and the errors are the mean
over the phases.
"""

import pytest

from workflows.studies.contact_check import convergence_table, cube_on_anvil, observed_order, run_drops


SAFETIES = (0.4, 0.2, 0.1, 0.05)
QUANTITIES = ("rebound_ratio", "contact_duration_s", "peak_elastic_force_n", "peak_total_force_n")


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    closed = cube_on_anvil("limestone", 0.02, 2.0)
    drops = run_drops(tmp_path_factory.mktemp("contact"), "limestone", 0.02, 2.0, SAFETIES)
    rows = convergence_table(drops, closed)
    for r in rows:
        print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    return closed, drops, rows


def test_closed_form_is_self_consistent():
    c = cube_on_anvil("limestone", 0.02, 2.0)
    assert c["rebound_ratio"] == pytest.approx(0.48, rel=1e-12)       # zeta from Table 2's e, and back
    assert c["peak_total_force_n"] > c["peak_elastic_force_n"]          # the dashpot adds to the spring
    assert c["contact_duration_s"] > c["critical_dt_s"] > 0


def test_every_drop_is_finite_and_bounces(table):
    closed, drops, rows = table
    assert len(drops) == 3 * len(SAFETIES)
    for d in drops:
        assert d["finite"] and d["rebound_velocity_m_per_s"] > 0 and d["contact_steps"] >= 10
        assert d["timestep_terms"]["dt_s"] == pytest.approx(d["safety"] * d["timestep_terms"]["pwave_step_s"])


def test_converges_to_the_closed_form(table):
    closed, drops, rows = table
    finest, coarsest = rows[0], rows[-1]
    assert finest["safety"] == min(SAFETIES) and coarsest["safety"] == max(SAFETIES)
    for q in QUANTITIES:
        assert finest[f"{q}_err_mean"] < 0.015, (q, finest)               # within 1.5% at the finest step
        assert finest[f"{q}_err_mean"] < coarsest[f"{q}_err_mean"], q     # and better than at the coarsest


def test_observed_order_is_about_one(table):
    """The scheme is first order (contact detected at whole steps, explicit dashpot)."""
    closed, drops, rows = table
    dt = [r["dt_s"] for r in rows]
    for q in QUANTITIES:
        p = observed_order(dt, [r[f"{q}_err_mean"] for r in rows])
        print(q, "observed order", round(p, 2))
        assert 0.5 < p < 2.5, (q, p)
