"""Independent draws across a grid (yade_scripts/draws.py, the spec's draws field)."""
import numpy as np
import pytest

from workflows.scene.specs import DropWeightSpec, RockfallSpec
from yade_scripts.draws import BREAKAGE_STREAM, SHAPE_STREAM, run_generator, seed_sequence


def _rf(**kw):
    base = dict(lithology="limestone", block_size_m=1.0, height_m=10.0, seed=1, breakage_enabled=True)
    base.update(kw)
    return RockfallSpec(**base).to_params()


def _first_strength(params):
    return float(run_generator(params, BREAKAGE_STREAM).random())


def test_runs_differing_only_in_d_or_h_draw_different_strengths():
    ref = _first_strength(_rf())
    others = [_first_strength(_rf(block_size_m=0.5)), _first_strength(_rf(height_m=20.0)),
              _first_strength(_rf(lithology="ls_sandstone"))]
    assert len({ref, *others}) == 4
    # the shape stream differs too, and the two streams of one run differ from each other
    assert run_generator(_rf(), SHAPE_STREAM).random() != run_generator(_rf(height_m=20.0), SHAPE_STREAM).random()
    assert run_generator(_rf(), SHAPE_STREAM).random() != ref
    # same case, same seed: the same draws (a run repeats); another seed: others
    assert _first_strength(_rf()) == ref and _first_strength(_rf(seed=2)) != ref


def test_fidelity_knobs_and_model_parameters_keep_the_draws_paired():
    ref = _first_strength(_rf())
    for kw in (dict(bed_extent_factor=5.0), dict(min_fragment_size_m=0.3), dict(breakage_period_steps=2),
               dict(size_law="paper"), dict(event_rule="first_drop")):
        assert _first_strength(_rf(**kw)) == ref, kw


def test_paired_mode_shares_draws_across_the_grid():
    a = _rf(draws="paired")
    b = _rf(draws="paired", block_size_m=0.5, height_m=50.0)
    assert seed_sequence(a, 1) == seed_sequence(b, 1) == [1, 1]
    assert _first_strength(a) == _first_strength(b) == float(np.random.default_rng([1, 1]).random())
    assert len(seed_sequence(_rf(), 1)) == 4


def test_drop_weight_case_key_and_bad_mode():
    p = DropWeightSpec(lithology="limestone", particle_size_m=0.02, velocity_m_per_s=2.0, seed=3).to_params()
    q = DropWeightSpec(lithology="limestone", particle_size_m=0.02, velocity_m_per_s=2.5, seed=3).to_params()
    assert _first_strength(p) != _first_strength(q)
    with pytest.raises(ValueError, match="draws"):
        RockfallSpec(lithology="limestone", block_size_m=1.0, height_m=10.0, draws="shared").validate()
    with pytest.raises(ValueError, match="mode"):
        seed_sequence({"seed": 1, "draws": {"mode": "shared"}}, 1)


def test_a_given_initial_strength_keys_the_breakage_stream_but_not_the_shapes():
    """The replicates of a stratified ensemble (rockfrag validate) share the block's shape and motion,
    not its progeny: the given strength enters the breakage stream's seed only."""
    a, b, none = _rf(initial_strength=0.25), _rf(initial_strength=0.2500001), _rf()
    assert seed_sequence(a, BREAKAGE_STREAM) == seed_sequence(none, BREAKAGE_STREAM) + [2 ** 30]
    assert seed_sequence(a, SHAPE_STREAM) == seed_sequence(b, SHAPE_STREAM) == seed_sequence(none, SHAPE_STREAM)
    assert len({_first_strength(a), _first_strength(b), _first_strength(none)}) == 3
    assert _first_strength(_rf(initial_strength=0.25)) == _first_strength(a)        # and repeats
    # in paired mode too
    p = _rf(draws="paired", initial_strength=0.5)
    assert seed_sequence(p, BREAKAGE_STREAM) == [1, BREAKAGE_STREAM, 2 ** 31]
