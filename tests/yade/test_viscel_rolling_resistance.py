"""A fact of Debian's YADE 2023.02a that a bed rolling resistance would rest on (docs/sweeps.md): the
"rolling resistance" of ViscElMat (``mR``, ``mRtype`` 1, after Zhou et al. 1999 eq. 3) is viscous in
the spin. Law2_ScGeom_ViscElPhys_Basic computes ``relAngVel.normalized()`` and discards the result, so
the moment is mR |Fn| w, not the constant mR |Fn| w/|w| of Zhou's model: twice the spin, twice the
torque. A YADE that fixes it fails this test, and the docs' statement must change with it."""
import json
import shutil
import subprocess
from pathlib import Path

import pytest

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "viscel_rolling.py"


def test_viscelmat_rolling_moment_grows_with_the_spin(tmp_path):
    out = subprocess.run([shutil.which("yade"), "-n", "-x", str(FIXTURE)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    slow, fast = rows
    assert fast["torque_n_m"] / slow["torque_n_m"] == pytest.approx(2.0, rel=0.02)        # viscous in w
    # and of the size mR |Fn| w (w decays a little over the 100 steps measured)
    assert slow["torque_n_m"] == pytest.approx(slow["mr"] * slow["fn_n"] * slow["w0"], rel=0.1)
