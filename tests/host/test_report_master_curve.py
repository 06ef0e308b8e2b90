"""The report's evidence on the master curve: Bp per lithology, eta / Br and the rank correlations, from the data."""
import numpy as np
import pandas as pd

from workflows.present.report import master_curve_evidence


def _table(br_of_l):
    l = np.repeat([2.0, 10.0, 50.0, 200.0], 3)
    br = br_of_l(l)
    bp = np.full(l.size, 0.8)
    return pd.DataFrame({"lithology": "limestone", "l": l, "Br": br, "Bp": bp, "eta": br / (1 - np.exp(-bp))})


def test_rising_br_gives_a_rising_eta_and_the_report_says_so():
    lines = master_curve_evidence(_table(lambda l: 0.9 * (1 - np.exp(-0.02 * l))))
    row = next(x for x in lines if x.startswith("| limestone"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "12" and cells[2] == cells[3] == "0.8"            # Bp the same for every run
    assert abs(float(cells[4]) - 1 / (1 - np.exp(-0.8))) < 1e-5 and cells[4] == cells[5]   # eta = const x Br
    assert cells[6].startswith("+") and cells[7].startswith("+")          # both rise with l
    assert any("k2 < 0" in x for x in lines)


def test_falling_br_is_reported_with_its_sign():
    row = next(x for x in master_curve_evidence(_table(lambda l: 1.0 / (1 + 0.01 * l))) if x.startswith("| limestone"))
    assert [c.strip() for c in row.strip("|").split("|")][6].startswith("-")
