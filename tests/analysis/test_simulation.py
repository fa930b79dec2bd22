"""The tests' error rates and power on simulated studies (fixed seeds, so the counts are reproducible)."""
from analysis.simulate import simulate
from analysis.stats import clustered_logit, pooled_binomial
from tests.analysis.conftest import kept

STUDIES = 500


def test_the_headline_test_holds_its_false_positive_rate_and_the_pooled_test_does_not():
    headline = pooled = 0
    for seed in range(STUDIES):
        data = kept(simulate(100, 20, 0.5, 0.5, 0.4, 0.4, seed=1000 + seed, match_stimuli=2, training=0,
                             attention=0))
        turing = data[data.task == "turing"]
        headline += clustered_logit(turing).pvalue < 0.05
        pooled += pooled_binomial(turing.outcome).pvalue < 0.05
    assert 0.03 <= headline / STUDIES <= 0.07
    assert pooled / STUDIES > 0.2  # the notes: .367 for these settings


def test_at_the_papers_rates_the_headline_test_finds_task_2_but_not_task_1():
    task1 = task2 = pooled1 = 0
    studies = 40
    for seed in range(studies):
        data = kept(simulate(100, 20, 0.525, 0.65, 0.4, 0.4, seed=seed, match_stimuli=10))
        turing, match = data[data.task == "turing"], data[data.task == "match"]
        task1 += clustered_logit(turing).pvalue < 0.05
        task2 += clustered_logit(match).pvalue < 0.05
        pooled1 += pooled_binomial(turing.outcome).pvalue < 0.05
    # The notes: 52.5% with 20 clips is undetectable once clips vary (power 12-26%); 65% with 10 clips 84-98%.
    assert task1 / studies < 0.35 and task2 / studies > 0.75
    assert pooled1 > task1
