import numpy as np
import pandas as pd
import pytest

from analysis import stats
from analysis.simulate import responses
from tests.analysis.conftest import kept


def test_pooled_binomial_matches_r():
    # R: binom.test(682, 925, p = 0.75) (the example in R's help): p-value = 0.3825,
    # 95 percent confidence interval 0.7076683 0.7654066. Here against 0.5, so only the interval is R's.
    result = stats.BinomialTest(682, 925, 0.0)
    low, high = result.confidence_interval()
    assert (low, high) == pytest.approx((0.7076683, 0.7654066), abs=1e-7)
    from scipy.stats import binomtest
    assert binomtest(682, 925, 0.75).pvalue == pytest.approx(0.3825, abs=5e-5)


@pytest.mark.parametrize("k, n, wilson, exact", [
    # Newcombe (1998), Statistics in Medicine 17:857-872, Table II: methods 3 (Wilson) and 5 (Clopper-Pearson).
    (81, 263, (0.2553, 0.3662), (0.2527, 0.3676)),
    (15, 148, (0.0624, 0.1605), (0.0578, 0.1617)),
    (1, 29, (0.0061, 0.1718), (0.0009, 0.1776)),
])
def test_intervals_match_newcombe_1998(k, n, wilson, exact):
    result = stats.BinomialTest(k, n, 0.0)
    assert result.confidence_interval(method="wilson") == pytest.approx(wilson, abs=6e-5)
    assert result.confidence_interval(method="exact") == pytest.approx(exact, abs=6e-5)


def test_holm_matches_statsmodels_documented_behaviour():
    # Holm (1979): sorted p (0.01, 0.03, 0.04) times (3, 2, 1), made monotone: 0.03, 0.06, 0.06.
    assert stats.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])


def test_the_headline_model_uses_t_with_fewest_clusters_minus_one_df():
    data = kept(responses(60, 12, 0.6, 0.5, 0.3, 0.3, seed=3))
    result = stats.clustered_logit(data[data.task == "turing"])
    assert result.df == 11
    low, high = result.confidence_interval()
    assert low < result.estimate < high and result.side_effect is not None


def marginal(rate, *sds):
    """The population-average rate of a logit-normal model: what a marginal model estimates."""
    from scipy.special import expit, logit

    draws = np.random.default_rng(0).normal(0, np.hypot(*sds), 1_000_000)
    return float(expit(logit(rate) + draws).mean())


def test_the_headline_estimate_recovers_the_true_rate():
    data = kept(responses(300, 40, 0.6, 0.7, 0.3, 0.2, seed=5))
    for task, rate in (("turing", 0.6), ("match", 0.7)):
        truth = marginal(rate, 0.3, 0.2)
        result = stats.clustered_logit(data[data.task == task])
        assert abs(result.estimate - truth) < 0.03


@pytest.mark.montecarlo
def test_the_headline_interval_covers_the_true_rate_about_95_percent_of_the_time():
    truth, covered, studies = marginal(0.6, 0.4, 0.4), 0, 200
    for seed in range(studies):
        data = kept(responses(80, 20, 0.6, 0.5, 0.4, 0.4, seed=500 + seed, match_stimuli=2, training=0, attention=0))
        low, high = stats.clustered_logit(data[data.task == "turing"]).confidence_interval()
        covered += low < truth < high
    assert 0.90 <= covered / studies <= 0.99


def test_variance_components_agree_with_the_headline_and_find_the_spread():
    data = kept(responses(150, 30, 0.62, 0.5, 0.6, 0.6, seed=8))
    turing = data[data.task == "turing"]
    headline, components = stats.clustered_logit(turing), stats.variance_components(turing)
    assert abs(headline.estimate - components.estimate) < 0.02
    assert (headline.pvalue < 0.05) == (components.pvalue < 0.05)
    assert components.sd_stimulus > 0.05 and components.sd_participant > 0.05


def test_equivalence_holds_only_when_the_interval_lies_inside_the_margin():
    close = kept(responses(200, 60, 0.5, 0.5, 0.1, 0.1, seed=9))
    result = stats.equivalence(stats.clustered_logit(close[close.task == "turing"]), margin=0.1)
    low, high = result.confidence_interval()
    assert result.equivalent and 0.4 < low < high < 0.6
    small = kept(responses(20, 6, 0.5, 0.5, 0.4, 0.4, seed=9))
    assert not stats.equivalence(stats.clustered_logit(small[small.task == "turing"]), margin=0.05).equivalent


def test_per_stimulus_rates_carry_intervals_and_holm():
    data = kept(responses(40, 8, 0.5, 0.5, 0.2, 1.0, seed=1))
    table = stats.per_stimulus(data[data.task == "turing"])
    assert len(table) == 8 and (table.n == 40).all()
    assert (table.wilson_low <= table.rate).all() and (table.rate <= table.wilson_high).all()
    assert (table.pvalue_holm >= table.pvalue).all()


def test_too_few_stimuli_are_reported_not_tested():
    data = kept(responses(10, 2, 0.5, 0.5, seed=1))
    with pytest.raises(stats.TooFewClusters):
        stats.clustered_logit(data[data.task == "turing"])


def test_answers_the_side_alone_predicts_still_give_a_rate():
    from analysis.data import Rules, apply_exclusions

    data = apply_exclusions(responses(40, 10, 0.5, 0.5, inattentive=1.0, seed=2),
                            rules=Rules(max_side_share=None, min_median_response_ms=None))[0]
    left_only = data[data.participant.isin(data[data.chose_left].participant.unique())]
    always_left = left_only.groupby("participant").chose_left.transform("all")
    result = stats.clustered_logit(left_only[always_left])
    assert result.side_effect is None and 0.3 < result.estimate < 0.7


@pytest.mark.parametrize("n", [7, 9, 12, 14, 20])
def test_an_interval_holds_a_rate_of_0_or_1(n):
    # Wilson's upper bound at k = n comes out as 0.9999999999999999 for these n; the figure then drew a negative bar.
    frame = pd.DataFrame({"pair": ["a"] * n + ["b"] * n, "speaker": "JO", "fragment": "f",
                          "outcome": [1] * n + [0] * n})
    table = stats.per_stimulus(frame)
    assert (table.wilson_low <= table.rate).all() and (table.rate <= table.wilson_high).all()
    assert (table.exact_low <= table.rate).all() and (table.rate <= table.exact_high).all()


def test_intervals_are_named_and_the_equivalence_level_is_explicit():
    data = kept(responses(60, 12, 0.5, 0.5, 0.3, 0.3, seed=3))
    headline = stats.clustered_logit(data[data.task == "turing"])
    interval = headline.confidence_interval(confidence_level=0.9)
    assert isinstance(interval, stats.ConfidenceInterval) and interval.low < interval.high
    tost = stats.equivalence(headline, 0.1, alpha=0.05)
    assert tost.level == pytest.approx(0.9)
    assert tost.confidence_interval() == headline.confidence_interval(0.95)
    assert tost.confidence_interval(tost.level) == interval


def test_every_answer_the_same_is_its_own_error_not_too_few_clusters():
    data = kept(responses(20, 6, 0.5, 0.5, seed=1))
    turing = data[data.task == "turing"].assign(outcome=1)
    with pytest.raises(stats.AllSameAnswer, match="same outcome"):
        stats.clustered_logit(turing)
    with pytest.raises(stats.AllSameAnswer):
        stats.variance_components(turing)
    assert not issubclass(stats.AllSameAnswer, stats.TooFewClusters)


@pytest.mark.montecarlo
def test_a_two_way_variance_that_is_not_positive_falls_back_to_the_larger_one_way():
    # 4 stimuli per speaker: V_participant + V_stimulus − V_both often goes negative, which would give no SE at all.
    fallbacks = 0
    for seed in range(30):
        data = kept(responses(30, 8, 0.5, 0.5, 0.1, 0.0, seed=seed))
        for speaker in ("JO", "JG"):
            result = stats.clustered_logit(data[(data.task == "turing") & (data.speaker == speaker)])
            assert np.isfinite(result.logit_se) and result.logit_se > 0 and np.isfinite(result.pvalue)
            fallbacks += result.variance_note is not None
    assert fallbacks > 0


def test_tost_has_three_outcomes():
    far = kept(responses(100, 40, 0.27, 0.5, 0.2, 0.2, seed=4))
    outside = stats.equivalence(stats.clustered_logit(far[far.task == "turing"]), margin=0.05)
    assert outside.outcome == stats.NOT_EQUIVALENT and outside.pvalue > 0.5
    close = kept(responses(200, 60, 0.5, 0.5, 0.1, 0.1, seed=9))
    assert stats.equivalence(stats.clustered_logit(close[close.task == "turing"]), 0.1).outcome == stats.EQUIVALENT
    small = kept(responses(20, 6, 0.5, 0.5, 0.4, 0.4, seed=9))
    assert stats.equivalence(stats.clustered_logit(small[small.task == "turing"]), 0.05).outcome == stats.CANNOT_TELL


def test_the_df_count_effective_clusters_under_unbalanced_allocation():
    balanced = kept(responses(60, 12, 0.5, 0.5, 0.3, 0.3, seed=3))
    assert stats.clustered_logit(balanced[balanced.task == "turing"]).df == 11
    skewed = kept(responses(60, 16, 0.5, 0.5, 0.3, 0.3, seed=3, per_participant=6, allocation="skewed"))
    turing = skewed[skewed.task == "turing"]
    result, balance = stats.clustered_logit(turing), stats.balance(turing)
    assert result.df == pytest.approx(balance.effective_stimuli - 1) and result.df < 15
    assert balance.responses_min < balance.responses_max and balance.stimulus_ratio < 1


def test_the_binomial_p_and_intervals_are_scipys():
    from scipy.stats import binomtest

    for k, n in ((0, 7), (3, 7), (10, 20), (11, 20), (52, 100), (1050, 2000), (20, 20)):
        reference = binomtest(k, n, 0.5)
        assert stats.binomial_pvalue(k, n) == pytest.approx(reference.pvalue, rel=1e-9)
        result = stats.pooled_binomial([1] * k + [0] * (n - k))
        for method in ("exact", "wilson"):
            ci = reference.proportion_ci(0.95, method=method)
            assert result.confidence_interval(method=method) == pytest.approx((ci.low, ci.high), abs=1e-9)


def test_the_statistics_of_a_skewed_study_are_the_numbers_they_always_were():
    # Pinned from the pandas groupby implementations of these functions: a faster one must give the same numbers.
    from dataclasses import asdict

    from tests.analysis.test_simulate import SKEWED, digest

    data = kept(responses(40, 16, 0.5, 0.6, 0.3, 0.5, **SKEWED))
    turing = data[data.task == "turing"]
    h = stats.clustered_logit(turing)
    assert (h.logit_estimate, h.logit_se, h.df, h.pvalue, h.side_effect, h.side_pvalue) == pytest.approx(
        (0.10013976153726709, 0.31535977757845834, 10.22807, 0.7572206685884194, -0.095310179804325,
         0.868067802191051), rel=1e-12)
    v = stats.variance_components(turing)
    assert (v.estimate, v.se, v.df, v.pvalue, v.sd_participant, v.sd_stimulus) == pytest.approx(
        (0.525, 0.06094097507552326, 7.921913785050267, 0.6925052366901292, 0.0, 0.09763359583693726), rel=1e-12)
    assert asdict(stats.balance(turing)) == pytest.approx(
        {"stimuli": 16, "responses_min": 1, "responses_max": 13, "effective_stimuli": 11.228070175438596,
         "participants": 21, "effective_participants": 19.393939393939394}, rel=1e-12)
    table = stats.per_stimulus(turing)
    assert digest(table) == "46fd6379052e723c"
    assert (table.pvalue_holm.sum(), table.exact_low.sum()) == pytest.approx((15.125, 2.0467562358181968), rel=1e-12)
    rates = stats.participant_rates(turing)
    assert rates.index[:3].tolist() == ["p0000", "p0001", "p0002"]
    assert (rates.sum(), stats.participant_spread(turing)) == pytest.approx((11.083333333333332, 0.28310448274117483),
                                                                            rel=1e-12)
