"""The tests' error rates and power on simulated studies (fixed seeds, so the counts are reproducible)."""
import pytest

from analysis.simulate import responses
from analysis.stats import clustered_logit, pooled_binomial
from tests.analysis.conftest import kept

STUDIES = 500


@pytest.mark.montecarlo
def test_the_headline_test_holds_its_false_positive_rate_and_the_pooled_test_does_not():
    headline = pooled = 0
    for seed in range(STUDIES):
        data = kept(responses(100, 20, 0.5, 0.5, 0.4, 0.4, seed=1000 + seed, match_stimuli=2, training=0,
                             attention=0))
        turing = data[data.task == "turing"]
        headline += clustered_logit(turing).pvalue < 0.05
        pooled += pooled_binomial(turing.outcome).pvalue < 0.05
    assert 0.03 <= headline / STUDIES <= 0.07
    assert pooled / STUDIES > 0.2  # the notes: .367 for these settings


@pytest.mark.montecarlo
def test_at_the_papers_rates_the_headline_test_finds_task_2_but_not_task_1():
    task1 = task2 = pooled1 = 0
    studies = 40
    for seed in range(studies):
        data = kept(responses(100, 20, 0.525, 0.65, 0.4, 0.4, seed=seed, match_stimuli=10))
        turing, match = data[data.task == "turing"], data[data.task == "match"]
        task1 += clustered_logit(turing).pvalue < 0.05
        task2 += clustered_logit(match).pvalue < 0.05
        pooled1 += pooled_binomial(turing.outcome).pvalue < 0.05
    # The notes: 52.5% with 20 clips is undetectable once clips vary (power 12-26%); 65% with 10 clips 84-98%.
    assert task1 / studies < 0.35 and task2 / studies > 0.75
    assert pooled1 > task1


@pytest.mark.montecarlo
def test_per_speaker_tests_hold_their_rate_under_skewed_allocation():
    # 8 stimuli per speaker, 3 per participant, skewed: the plain cluster count gave 6.3 % (300 studies), the
    # effective count 5.2 %.
    rejected = tests = 0
    for seed in range(300):
        data = kept(responses(60, 16, 0.5, 0.5, 0.4, 0.4, seed=seed, per_participant=6, allocation="skewed",
                             training=0, attention=0))
        turing = data[data.task == "turing"]
        for speaker in ("JO", "JG"):
            rejected += clustered_logit(turing[turing.speaker == speaker]).pvalue < 0.05
            tests += 1
    assert 0.03 <= rejected / tests <= 0.06


DESIGNS = [  # participants, stimuli per task, per participant, allocation
    (60, 16, 6, "skewed"), (40, 40, 10, "skewed"), (30, 10, None, "balanced"), (100, 20, None, "balanced"),
    (50, 24, 8, "balanced"), (12, 6, None, "balanced"), (25, 8, 4, "skewed"),
]
OUTCOMES = {"turing": {"indistinguishable", "different but within the margin", "told apart", "cannot tell",
                       "cannot claim equivalence", "not tested"},
            "match": {"fits", "mismatched preferred", "not shown", "not tested"}}


@pytest.mark.montecarlo
def test_the_full_report_runs_on_100_simulated_studies():
    """Skewed and balanced designs, side bias, training, attention checks with the two-failure stop, interrupted
    trials, dropouts: no traceback, no NaN in the JSON, one decision per hypothesis. The mixed model (the slowest
    part) and the figures and HTML each on every tenth study."""
    import json

    import numpy as np

    from analysis.data import AnalysisError
    from analysis.report import render
    from analysis.results import analyse

    rng = np.random.default_rng(2026)
    refused = 0
    for k in range(100):
        participants, stimuli, per_participant, allocation = DESIGNS[k % len(DESIGNS)]
        side_bias = float(rng.choice([0.0, 0.5, 3.0]))
        frame = responses(participants, stimuli, float(rng.choice([0.3, 0.5, 0.52, 0.65])),
                         float(rng.choice([0.35, 0.5, 0.65, 0.8])), float(rng.uniform(0, 0.8)),
                         float(rng.uniform(0, 1.5)), inattentive=float(rng.uniform(0, 0.3)), seed=k,
                         per_participant=per_participant, allocation=allocation, side_bias=side_bias,
                         interrupted=float(rng.uniform(0, 0.1)), dropout=float(rng.uniform(0, 0.3)))
        try:
            results = analyse(frame, mixed_models=k % 10 == 0)
        except AnalysisError as error:
            assert "no test responses are left" in str(error)
            # A side bias of 3 logits puts ~95 % of answers on the left: the side rule may exclude everyone.
            refused += side_bias < 3
            continue
        text = json.dumps(results.to_dict(), allow_nan=False)
        assert "NaN" not in text
        assert set(results.decisions) == {"turing", "match"}
        for task, decision in results.decisions.items():
            assert decision.outcome in OUTCOMES[task] and decision.sentences and "nan" not in decision.sentences[0]
        if k % 10 == 5:
            files = render(results, "simulated")
            assert all(len(content) > 500 for content in files.values())
    assert refused < 5


@pytest.mark.montecarlo
def test_comparing_equal_systems_keeps_the_family_wise_error_rate_and_a_known_order_is_recovered():
    """Three equal systems (three pairs, Holm) over 120 simulated studies: the family-wise rate of any pair called
    different stays near 5 %; three systems 15 points apart are ranked in their true order."""
    from itertools import combinations

    from analysis.stats import holm, system_model

    equal = [("A", 0.4, 0.6), ("B", 0.4, 0.6), ("C", 0.4, 0.6)]
    any_rejected = 0
    for seed in range(120):
        data = kept(responses(30, 8, 0.5, 0.5, 0.4, 0.4, seed=seed, training=0, attention=0, systems=equal))
        model = system_model(data[data.task == "turing"])
        pvalues = [model.difference(a, b).pvalue for a, b in combinations(model.systems, 2)]
        any_rejected += min(holm(pvalues)) < 0.05
    assert 0.01 <= any_rejected / 120 <= 0.10
    ordered = [("low", 0.25, 0.5), ("middle", 0.4, 0.5), ("high", 0.55, 0.5)]
    recovered = 0
    for seed in range(10):
        data = kept(responses(40, 10, 0.5, 0.5, 0.3, 0.3, seed=seed, training=0, attention=0, systems=ordered))
        model = system_model(data[data.task == "turing"])
        recovered += sorted(model.systems, key=lambda name: model.rate(name)[0]) == ["low", "middle", "high"]
    assert recovered >= 9


def _marginal(rate, sd):
    """The conditional rate whose population average, over normal logit effects of SD ``sd``, is ``rate``."""
    from scipy import optimize
    from scipy.special import expit, logit

    nodes, weights = np.polynomial.hermite_e.hermegauss(40)
    weights = weights / weights.sum()

    def average(theta):
        return float(weights @ expit(theta + sd * nodes)) - rate

    return float(expit(optimize.brentq(average, logit(rate) - 2, logit(rate) + 2)))


import numpy as np  # noqa: E402


@pytest.mark.montecarlo
def test_family_wise_error_across_systems_and_speakers_holds_for_the_headline_and_for_equivalence():
    """Three systems, two speakers: any per-system headline (Bonferroni across systems) or any per-speaker test
    (Holm across systems × speakers) significant at a true 50 %; any equivalence claim at a true 50 % + margin."""
    from analysis.results import Family
    from analysis.stats import equivalence, holm

    studies = 100
    headline_errors = speaker_errors = equivalence_errors = 0
    # The equivalence claim is tested where TOST has power (small effects, many stimuli), at a population-average
    # rate of exactly 50 % + margin; the headline where clustering is strong.
    designs = {"headline": (40, 12, 0.4, 0.3), "equivalence": (60, 30, 0.2, 0.1)}
    at_margin = _marginal(0.55, np.hypot(*designs["equivalence"][2:]))
    for seed in range(studies):
        for kind, (participants, stimuli, sd_p, sd_s) in designs.items():
            rate = 0.5 if kind == "headline" else at_margin
            systems = [(name, rate, 0.5) for name in "ABC"]
            data = kept(responses(participants, stimuli, rate, 0.5, sd_p, sd_s, seed=seed, match_stimuli=2,
                                  training=0, attention=0, systems=systems))
            turing = data[data.task == "turing"]
            family = Family(3)
            fits = {name: clustered_logit(turing[turing.system == name]) for name in "ABC"}
            if kind == "headline":
                headline_errors += any(family.adjusted(fit.pvalue) < 0.05 for fit in fits.values())
                speakers = [clustered_logit(group).pvalue for _, group in turing.groupby(["system", "speaker"])]
                speaker_errors += min(holm(speakers)) < 0.05
            else:
                equivalence_errors += any(equivalence(fit, 0.05, family.alpha(0.05)).equivalent
                                          for fit in fits.values())
    print(f"FWER: headline {headline_errors / studies:.3f}, per speaker {speaker_errors / studies:.3f}, "
          f"equivalence at the margin {equivalence_errors / studies:.3f}")
    assert headline_errors / studies <= 0.06
    assert speaker_errors / studies <= 0.06
    assert equivalence_errors / studies <= 0.06


def _with_tiny_system(frame, seed):
    """``frame`` and a system C of 4 task-1 stimuli seen by the same 40 participants."""
    import pandas as pd

    tiny = responses(40, 4, 0.5, 0.6, 0.4, 0.4, seed=seed + 500, match_stimuli=2, training=0, attention=0,
                     systems=[("C", 0.45, 0.6)])
    tiny = tiny[tiny.task == "turing"].assign(pair=lambda t: "tiny-" + t.pair,
                                              trial_index=lambda t: (t.trial_index.astype(int) + 1000).astype(str))
    return pd.concat([frame, tiny], ignore_index=True)


@pytest.mark.montecarlo
def test_a_tiny_extra_system_leaves_the_power_of_another_pair_as_it_was():
    """A − B with a 10-point gap, with and without a 4-stimulus system C: C is not tested, so it is neither compared
    nor in the pairwise family, and A − B is found as often (at the adjusted level) as without it. Had C counted in
    the family (Bonferroni over 3 pairs), the power would drop."""
    from analysis.results import compare, system_tests
    from analysis.settings import Settings
    from stimuli.tasks import TURING

    studies, settings = 40, Settings()
    found = {"without": 0, "with": 0, "had C counted": 0}
    for seed in range(studies):
        frame = responses(40, 16, 0.5, 0.6, 0.4, 0.4, seed=seed, match_stimuli=2, training=0, attention=0,
                          systems=[("A", 0.5, 0.6), ("B", 0.4, 0.6)])
        for label, data in (("without", kept(frame)), ("with", kept(_with_tiny_system(frame, seed)))):
            turing = data[data.task == "turing"]
            systems = tuple(sorted(turing.system.unique()))
            tried = {name: system_tests(TURING, name, turing[turing.system == name], settings, cross_check=False)
                     for name in systems}
            assert (tried["C"][1] is not None) if "C" in tried else True  # C: "only 4.0 effective stimuli"
            tested = {name: fit.headline for name, (fit, reason) in tried.items() if reason is None}
            compared = compare(data, systems, {"turing": tested}, settings.alpha)
            pair, = (c for c in compared.comparisons if c.task == "turing")
            assert {pair.first, pair.second} == {"A", "B"}
            found[label] += pair.significant
            if label == "with":
                found["had C counted"] += 3 * pair.pvalue < settings.alpha
    power = {label: count / studies for label, count in found.items()}
    print("A − B power: " + ", ".join(f"{label} C {value:.3f}" for label, value in power.items()))
    assert 0.4 <= power["without"] <= 0.9
    assert abs(power["with"] - power["without"]) <= 0.03
    assert power["had C counted"] < power["without"]


@pytest.mark.montecarlo
def test_the_power_formula_for_a_partial_allocation_matches_simulation():
    from analysis import power

    design = (60, 24, 0.3, 0.3, 0.56)
    predicted = power.formula(*design, per_participant=8)
    counted = power.simulated(*design, simulations=120, per_participant=8)
    print(f"power: formula {predicted.headline:.3f}, simulated {counted.headline:.3f}")
    assert abs(predicted.headline - counted.headline) <= 0.05 + 0.03  # ±5 points, and the count's own noise
    assert 0.2 < counted.headline < 0.8
