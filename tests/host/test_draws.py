"""Independent draws across a grid (yade_scripts/draws.py, the spec's draws field), and the breakage draws
of each piece (breakage_draws: "stream" or "lineage")."""
import numpy as np
import pytest

from workflows.scene.specs import DropWeightSpec, RockfallSpec
from yade_scripts.draws import BREAKAGE_STREAM, SHAPE_STREAM, BreakageDraws, run_generator, seed_sequence
from yade_scripts.registry import RockInfo, RockRegistry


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


# -- the breakage draws inside the breakage stream (BreakageDraws): "stream" draws what the runs made
# before the option drew; "lineage" gives the k-th largest piece of a parent the same strength and the
# same breakage draws whatever else the run broke (pairs a fidelity ladder beyond its first breakage,
# docs/convergence.md). The pairing check is shown to fail under "stream".

PARAMS = {"seed": 7, "draws": {"mode": "independent", "key": [11, 12]}}


def _draws(mode):
    p = {**PARAMS, "draws": {**PARAMS["draws"], "breakage": mode}}
    return BreakageDraws(p, run_generator(p, BREAKAGE_STREAM))


def _registry(masses, first_id=0):
    reg = RockRegistry()
    for k, m in enumerate(masses):
        reg.add(RockInfo(body_id=first_id + k, lithology="limestone", volume_m3=m / 2700.0, density_kg_per_m3=2700.0))
    return reg


def _first_breakage(mode, sibling_masses, noise_draws=0):
    """Strengths of a block's fragments (by mass, largest first) after the run drew ``noise_draws``
    numbers elsewhere (another body's breakage, a different cut-off's extra fines)."""
    d = _draws(mode)
    reg = _registry([100.0])
    d.name_initial(reg)
    d.for_replacement((0,)).random(noise_draws)          # the block's own breakage: more or fewer draws
    frag = _registry(sibling_masses, first_id=1)
    d.name_fragments(frag, reg[0].extra["draw_key"], frag.ids())
    return {m: frag[i].strength for i, m in zip(frag.ids(), sibling_masses)}


def test_stream_draws_what_the_runs_before_the_option_drew():
    d = _draws("stream")
    reg = _registry([1.0, 2.0, 3.0])
    d.name_initial(reg)
    expect = run_generator(PARAMS, BREAKAGE_STREAM).random(3)
    assert [reg[i].strength for i in reg.ids()] == list(expect)
    assert d.for_replacement((0,)) is d.rng


@pytest.mark.parametrize("mode, paired", [("lineage", True), ("stream", False)])
def test_the_kth_largest_piece_keeps_its_strength_when_the_run_draws_differently(mode, paired):
    # the same four largest pieces, with none or three smaller ones beside them and a different number of draws before
    a = _first_breakage(mode, [61.2, 32.7, 3.0, 2.0], noise_draws=12)
    b = _first_breakage(mode, [1.0, 32.7, 0.5, 61.2, 3.0, 0.9, 2.0], noise_draws=152)
    same = all(a[m] == b[m] for m in (61.2, 32.7, 3.0, 2.0))
    assert same is paired, (a, b)


def test_lineage_keys_follow_the_family_and_tell_generations_apart():
    d = _draws("lineage")
    assert d.child_keys((0,), [3.0, 9.0, 1.0]) == [(0, 1), (0, 0), (0, 2)]
    # a grandchild (0, 0, 0) and the parent's sibling (0, 0) draw differently, and so do a strength and a breakage
    assert d.strength((0, 0)) != d.strength((0, 0, 0))
    assert d.strength((0, 0)) != float(d.for_replacement((0, 0)).random())
    u = [d.strength((0, k)) for k in range(2000)]
    assert 0.0 <= min(u) and max(u) < 1.0 and abs(np.mean(u) - 0.5) < 0.03   # still uniform


def test_a_bad_mode_is_refused_naming_it():
    with pytest.raises(ValueError, match="params\\['draws'\\]\\['breakage'\\] must be one of .*'shuffled'"):
        _draws("shuffled")


def test_the_spec_writes_lineage_draws_only_when_asked():
    assert "breakage" not in _rf()["draws"]
    assert _rf(breakage_draws="lineage")["draws"]["breakage"] == "lineage"
    with pytest.raises(ValueError, match="breakage_draws must be one of"):
        RockfallSpec("limestone", 1.0, 10.0, 1, breakage_draws="keyed").validate()
