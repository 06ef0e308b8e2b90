"""The filter rule on the shipped beds (workflows/analysis/bed_throats.py, workflows/scene/fidelity.py): through
the base the rule gives, no path of throats lets the smallest simulated fragment down; through a base
of grains twice the D/4 ground's (5 times the fragment, the former default, which swallowed pieces in
the runs of docs/convergence.md) one does, so the check fails a base the rule forbids."""
import numpy as np
import pytest

from breakage_plugin import load_material
from workflows.analysis.bed_throats import bed_layers, face_throat_d_m, layer_throats
from workflows.run.bedcache import bed_key, reference_bed, shipped_dir, shipped_spec
from workflows.scene.fidelity import DEFAULT_FIDELITY


def _deep_layer(lith, ratios):
    """The rows of the shipped bed below 1 D (its base, or the one layer), the piece's diameter, the half extent."""
    spec = shipped_spec(lith, ratios)
    bed = reference_bed(spec.to_params()["bed"])
    with np.load(shipped_dir() / f"{bed_key(bed, load_material(lith).to_dict())}.npz") as z:
        xyzr = np.array(z["xyzr"])
    layers = bed_layers(xyzr, bed)
    piece_d_m = DEFAULT_FIDELITY.min_fragment_D * bed["d_m"] * spec.bed_size_ratio   # 0.1 D in the reference bed's metres
    return layers.get("base", layers["ground"]), piece_d_m, 0.5 * bed["extent_m"]


@pytest.mark.parametrize("lith", ["limestone", "ls_sandstone"])
@pytest.mark.parametrize("ratios", [(10.0, 3.0, 1.0, 2.0), (4.0, 3.0, 1.0, 2.0)], ids=["D10_ground", "D4_ground"])
def test_the_rules_base_lets_no_fragment_down(lith, ratios):
    rows, piece, half = _deep_layer(lith, ratios)
    t = layer_throats(rows, half, piece)
    assert not t["percolates"], t
    assert t["share_passable"] < 0.5, t


@pytest.mark.parametrize("lith", ["limestone", "ls_sandstone"])
def test_a_base_twice_the_d4_ground_lets_fragments_down(lith):
    rows, piece, half = _deep_layer(lith, (4.0, 4.0, 0.5, 2.0, 2.0))   # off the rule: D/2 grains under the D/4 ground
    assert np.allclose(2 * np.median(rows[:, 3]), 5 * piece, rtol=0.05)
    t = layer_throats(rows, half, piece)
    assert t["percolates"] and t["share_passable"] > 0.7, t


def test_throat_of_touching_spheres():
    s = np.sqrt(3.0)
    tri = np.array([[[0, 0, 0], [2, 0, 0], [1, s, 0]]], float)
    assert face_throat_d_m(tri, np.ones((1, 3)))[0] == pytest.approx(2 * (2 / s - 1))
    assert face_throat_d_m(tri * 2, np.ones((1, 3)))[0] == pytest.approx(2 * (4 / s - 1))   # grains apart: wider
