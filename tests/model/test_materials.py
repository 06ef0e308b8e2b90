"""data/materials.toml against the paper's Tables 2 and 3 (checked number by number)."""
import pytest

from breakage_plugin import TN_SIZES, Material, known_materials, load_material


def test_known_lithologies():
    assert known_materials() == ["hs_sandstone", "limestone", "ls_sandstone"]


@pytest.mark.parametrize(
    "name, young_gpa, nu, rho, mu, e",
    [  # Table 2, columns HS sandstone / Limestone / LS sandstone
        ("hs_sandstone", 52.0, 0.25, 2930, 0.16, 0.38),
        ("limestone", 20.0, 0.25, 2710, 0.39, 0.48),
        ("ls_sandstone", 19.9, 0.33, 2650, 0.49, 0.33),
    ],
)
def test_table2(name, young_gpa, nu, rho, mu, e):
    m = load_material(name)
    assert m.young_pa == pytest.approx(young_gpa * 1e9)
    assert (m.poisson, m.density_kg_per_m3, m.friction_static, m.restitution) == (nu, rho, mu, e)


@pytest.mark.parametrize(
    "name, dref, emin, s, a, ab12, ab75",
    [  # Table 3, columns LS sandstone / Limestone / HS sandstone (note: other order than Table 2)
        ("ls_sandstone", 0.005, 213.5, 0.020, 0.677, (0.505, 11.95), (1.034, 0.295)),
        ("limestone", 0.011, 15.8, 0.033, 0.533, (0.155, 6.219), (1.776, 0.365)),
        ("hs_sandstone", 0.003, 43.6, 0.018, 0.388, (0.100, 15.39), (1.060, 0.137)),
    ],
)
def test_table3(name, dref, emin, s, a, ab12, ab75):
    m = load_material(name)
    assert (m.d_ref_m, m.e_min_ref_j_per_kg, m.selection_s_kg_per_j, m.t10_max) == (dref, emin, s, a)
    assert tuple(m.tn_alpha_beta) == TN_SIZES
    assert m.tn_alpha_beta[1.2] == ab12 and m.tn_alpha_beta[75.0] == ab75


def test_unknown_material_lists_known():
    with pytest.raises(ValueError, match="granite.*limestone"):
        load_material("granite")


def test_roundtrip_dict():
    m = load_material("hs_sandstone")
    assert Material.from_dict(m.to_dict()) == m
