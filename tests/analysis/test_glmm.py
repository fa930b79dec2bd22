import numpy as np
import pandas as pd
import pytest
from statsmodels.genmod import families
from statsmodels.genmod.bayes_mixed_glm import BinomialBayesMixedGLM
from statsmodels.genmod.generalized_linear_model import GLM

from analysis import glmm, stats
from analysis.simulate import responses
from tests.analysis.conftest import kept


@pytest.fixture(scope="module")
def spread_study():
    data = kept(responses(150, 30, 0.62, 0.5, 0.6, 0.6, seed=8))
    return data[data.task == "turing"]


def test_it_recovers_the_random_effect_sds_and_the_conditional_rate(spread_study):
    model = glmm.mixed_logit(spread_study)
    assert model.converged
    assert model.sd_participant == pytest.approx(0.6, abs=0.15) and model.sd_stimulus == pytest.approx(0.6, abs=0.2)
    low, high = model.confidence_interval()
    assert low < 0.62 < high
    total = model.sd_participant ** 2 + model.sd_stimulus ** 2 + np.pi ** 2 / 3
    assert model.icc_stimulus == pytest.approx(model.sd_stimulus ** 2 / total)


def test_it_agrees_with_statsmodels_bayesian_fit_on_the_sds_but_not_its_narrow_interval(spread_study):
    # BinomialBayesMixedGLM's variational posterior: similar SDs and estimate, a fixed-effect SD several times too
    # small.
    model = glmm.mixed_logit(spread_study, side_covariate=None)
    frame = pd.DataFrame({"y": spread_study.outcome, "p": spread_study.participant, "s": spread_study.pair})
    bayes = BinomialBayesMixedGLM.from_formula("y ~ 1", {"p": "0 + C(p)", "s": "0 + C(s)"}, frame).fit_vb()
    assert model.logit_estimate == pytest.approx(bayes.fe_mean[0], abs=0.05)
    assert [model.sd_participant, model.sd_stimulus] == pytest.approx(np.exp(bayes.vcp_mean), abs=0.08)
    assert model.logit_se > 2 * bayes.fe_sd[0]


def test_with_no_spread_it_is_the_plain_logistic_model():
    data = kept(responses(60, 20, 0.6, 0.5, 0.0, 0.0, seed=2))
    turing = data[data.task == "turing"]
    model = glmm.mixed_logit(turing, side_covariate=None)
    plain = GLM(turing.outcome.to_numpy(float), np.ones((len(turing), 1)), family=families.Binomial()).fit()
    assert model.sd_participant < 0.25 and model.sd_stimulus < 0.25
    assert model.logit_estimate == pytest.approx(plain.params[0], abs=0.02)
    assert model.deviance <= plain.deviance + 1e-6


def test_every_answer_the_same_is_not_computed():
    data = kept(responses(20, 6, 0.5, 0.5, seed=1))
    with pytest.raises(stats.AllSameAnswer):
        glmm.mixed_logit(data[data.task == "turing"].assign(outcome=0))
