"""Scene specs: validation names the bad parameter, params.json content, scene files."""
import math

import pytest

from workflows.scene.specs import DropWeightSpec, RockfallSpec, load_scene_file, scene_from_dict


def dw(**kw):
    args = dict(lithology="limestone", particle_size_m=0.02, velocity_m_per_s=2.5, seed=1)
    args.update(kw)
    return DropWeightSpec(**args)


def rf(**kw):
    args = dict(lithology="limestone", block_size_m=1.0, height_m=10.0, seed=1)
    args.update(kw)
    return RockfallSpec(**args)


@pytest.mark.parametrize("make, field, value", [
    (rf, "lithology", "granite"), (rf, "block_size_m", 0.0), (rf, "block_size_m", -1.0),
    (rf, "height_m", -0.5), (rf, "height_m", math.nan), (rf, "block_size_m", math.inf),
    (rf, "bed_size_ratio", 1.0), (rf, "bed_far_field", "infinite"), (rf, "seed", -1), (rf, "seed", 1.5),
    (dw, "velocity_m_per_s", 25.0), (dw, "velocity_m_per_s", 0.0), (dw, "particle_size_m", math.nan),
    (dw, "impactor", "hammer"), (dw, "timestep_safety", 0.0), (dw, "timestep_safety", 2.0),
    (dw, "fragment_representation", "cubes"), (dw, "lithology", 3),
])
def test_bad_input_names_the_parameter(make, field, value):
    with pytest.raises(ValueError, match=field):
        make(**{field: value}).validate()


def test_params_hold_every_input_with_the_material_and_breakage_section():
    p = rf().to_params()
    assert p["scene"] == "rockfall" and p["seed"] == 1 and p["lithology"] == "limestone"
    assert p["material"]["young_pa"] == 20e9 and p["material"]["restitution"] == 0.48
    assert p["impact_velocity_m_per_s"] == pytest.approx(math.sqrt(2 * 9.81 * 10.0))
    assert p["breakage"] == {"enabled": False, "period_steps": 1, "min_fragment_size_m": 0.1,
                             "size_law": {"name": "tavares", "d0_m": 0.03, "phi": 1.0}, "event_rule": "impact_within",
                             "t10_rule": "stressing", "record_only": False, "initial_strength": None,
                             "representation": "clump",
                             "sphere_below_m": pytest.approx(0.3), "small_representation": "sphere",
                             "clump_max_spheres": 5, "volume_tol": 1e-3}
    assert p["bed"]["d_m"] == pytest.approx(0.1) and p["bed"]["extent_m"] == pytest.approx(3.0)
    for knob in RockfallSpec.FIDELITY_FIELDS:
        assert knob in p["spec"]
    q = dw().to_params()
    assert q["impactor_material"]["name"] == "steel" and q["ball_diameter_m"] == 0.088
    assert "bed" not in q


def test_round_trip_and_scene_file(tmp_path):
    for spec in (dw(impactor="none", particle_shape="cube"), rf(bed_far_field="fixed", timestep_safety=0.2)):
        assert scene_from_dict(spec.to_dict()) == spec
    f = tmp_path / "s.toml"
    f.write_text('scene = "rockfall"\nlithology = "hs_sandstone"\nblock_size_m = 0.5\nheight_m = 100.0\n'
                 'seed = 3\n[fidelity]\nbed_size_ratio = 15.0\n')
    spec = load_scene_file(f)
    assert spec == rf(lithology="hs_sandstone", block_size_m=0.5, height_m=100.0, seed=3, bed_size_ratio=15.0)


def test_scene_dict_errors_name_the_key(tmp_path):
    with pytest.raises(ValueError, match="bed_sise_ratio"):
        scene_from_dict({**rf().to_dict(), "bed_sise_ratio": 5})
    with pytest.raises(ValueError, match="height_m"):
        scene_from_dict({"scene": "rockfall", "lithology": "limestone", "block_size_m": 1.0})
    with pytest.raises(ValueError, match="scene"):
        scene_from_dict({"scene": "avalanche"})
    with pytest.raises(ValueError, match="does not exist"):
        load_scene_file(tmp_path / "missing.toml")


def test_both_scenes_break_at_the_strength_with_t10_from_pb_at_breakage():
    """One breakage rule at both scales (docs/breakage-model.md): the body breaks during its loading
    once the work so far reaches its strength; its fineness is that of the whole stressing."""
    for spec in (rf(), dw()):
        b = spec.to_params()["breakage"]
        assert (spec.event_rule, spec.t10_rule) == ("impact_within", "stressing")
        assert (b["event_rule"], b["t10_rule"]) == ("impact_within", "stressing")


def test_initial_strength_is_checked_and_reaches_the_callback():
    assert rf(initial_strength=0.25).to_params()["breakage"]["initial_strength"] == 0.25
    for bad in (-0.1, 1.0, 2, "0.5", True):
        with pytest.raises(ValueError, match="initial_strength"):
            rf(initial_strength=bad).validate()
