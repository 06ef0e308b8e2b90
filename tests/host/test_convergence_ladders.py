"""How ``rockfrag convergence`` builds its ladders (workflows/studies/convergence.py): the outcome tier pairs
its runs by lineage draws, and the cut-off ladder varies the cut-off alone (the base's grain, which the
filter rule ties to the cut-off, held at the default's)."""
from __future__ import annotations


def test_the_convergence_study_pairs_its_outcome_ladders_by_lineage():
    """The outcome tier (cut-off, rest threshold: breakage on) keys each piece's draws by its family;
    the impact tier (breakage recorded only) keeps the stream."""
    from workflows.studies import convergence as cv
    tiers = {}
    for s in cv.settings(cv.full_study()):
        tier = next(ld.tier for ld in cv.LADDERS if ld.name == s.knob)
        tiers.setdefault(tier, set()).add(s.point.fidelity.get("breakage_draws", "stream"))
    assert tiers == {"impact": {"stream"}, "outcome": {"lineage"}}


def test_the_cut_off_ladder_holds_the_base_at_the_default_s_grain():
    """The base's grain follows the cut-off by the filter rule; the ladder must not move it with the cut-off."""
    from workflows.studies import convergence as cv
    from workflows.scene.kinds.rockfall import RockfallSpec as Spec
    study = cv.ConvergenceStudy("t", cv.SCENES[1:2], tuple(ld for ld in cv.LADDERS if ld.name == "min_fragment_fraction"),
                                (1,), {"bed_size_ratio": 4.0})
    pts = [s.point for s in cv.settings(study)]
    specs = [Spec(lithology="limestone", block_size_m=0.5, height_m=50.0, **p.fidelity) for p in pts]
    assert len({s.resolved_base_grain_factor() for s in specs}) == 1
    free = [Spec(lithology="limestone", block_size_m=0.5, height_m=50.0,
                 **{k: v for k, v in p.fidelity.items() if k != "bed_base_grain_factor"}) for p in pts]
    assert len({s.resolved_base_grain_factor() for s in free}) > 1     # what the rule alone would do
