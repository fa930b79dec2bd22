"""Answers that carry no information never give "indistinguishable"; the validity rules and the positive-control
gate, on studies from this file's own simulator settings (typed frames, no parsing)."""
import numpy as np
import pytest

from analysis.data import AnalysisError, Rules, apply_exclusions
from analysis.results import analyse
from analysis.settings import Settings
from analysis.simulate import responses

CLAIMS = {"indistinguishable", "different but within the margin"}


def _uninformative(frame, how, seed):
    """The study's test answers replaced: everyone on the left, or a coin flip; attention checks still passed."""
    frame = frame.copy()
    test = (~frame.training & (frame.task != "attention")).to_numpy()
    rng = np.random.default_rng(seed)
    left = np.ones(test.sum(), bool) if how == "left" else rng.random(test.sum()) < 0.5
    side = np.where(left, "left", "right")
    frame.loc[test, "chosen_side"] = side
    frame.loc[test, "chose_target"] = side == frame.loc[test, "target_side"].to_numpy()
    return frame


def _outcome(frame, rules=None):
    try:
        return analyse(frame, Settings(rules=rules or Rules()), mixed_models=False).decisions["turing"].outcome
    except AnalysisError as error:
        assert "no test responses are left" in str(error)
        return "refused"


@pytest.mark.montecarlo
def test_zero_information_answers_never_give_indistinguishable():
    outcomes = []
    for seed in range(6):
        frame = responses(60, 16, 0.3, 0.7, 0.4, 0.3, seed=seed, match_stimuli=8, training=1)
        always_left = _uninformative(frame, "left", seed)
        outcomes.append(_outcome(always_left))
        # Without the validity rules the positive-control gate still holds the claim back.
        outcomes.append(_outcome(always_left, Rules(max_side_share=None, min_median_response_ms=None)))
        outcomes.append(_outcome(_uninformative(frame, "coin", seed)))
    assert not CLAIMS & set(outcomes)
    assert outcomes[0::3] == ["refused"] * 6  # everyone excluded by the side rule
    assert "cannot claim equivalence" in outcomes


def test_the_gate_says_in_one_sentence_why_equivalence_cannot_be_claimed():
    frame = _uninformative(responses(80, 24, 0.5, 0.7, 0.3, 0.3, seed=3, match_stimuli=12), "coin", 3)
    results = analyse(frame, mixed_models=False)
    decision = results.decisions["turing"]
    assert results.positive_control is not None and not results.positive_control.shown
    if decision.outcome == "cannot claim equivalence":
        sentence = decision.sentences[0]
        assert sentence.startswith("Equivalence cannot be claimed") and sentence.count(". ") == 0
        assert "does not show that the same participants' answers carry information" in sentence
    else:
        assert decision.outcome not in CLAIMS


def test_attentive_answers_pass_the_validity_rules_and_fast_or_one_sided_ones_do_not():
    frame = responses(30, 10, 0.5, 0.7, 0.3, 0.3, seed=2)
    _, clean = apply_exclusions(frame)
    assert clean.one_sided_participants == clean.fast_participants == 0
    fast = frame.copy()
    fast.loc[fast.participant == "p0001", "response_ms"] = "90"
    one_sided = _uninformative(fast[fast.participant == "p0002"], "left", 0)
    fast.loc[one_sided.index] = one_sided
    kept, exclusions = apply_exclusions(fast)
    assert exclusions.fast_participants == 1 and exclusions.one_sided_participants == 1
    assert not {"p0001", "p0002"} & set(kept.participant)
    relaxed, _ = apply_exclusions(fast, relaxed=True)
    assert {"p0001", "p0002"} <= set(relaxed.participant)
    kept, _ = apply_exclusions(fast, rules=Rules(max_side_share=None, min_median_response_ms=None))
    assert {"p0001", "p0002"} <= set(kept.participant)
