"""The tests, as small frozen results with ``pvalue`` and ``confidence_interval()``; scipy and statsmodels do the work.

A stimulus, for clustering, is a pair: its two left/right orders show the same two
motions, and the side is a covariate of its own.
"""
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats
from scipy.special import expit, logit
from statsmodels.genmod import families
from statsmodels.genmod.generalized_linear_model import GLM
from statsmodels.regression.linear_model import OLS
from statsmodels.stats.multitest import multipletests
from statsmodels.stats.proportion import proportion_confint
from statsmodels.tools.sm_exceptions import PerfectSeparationWarning, SingularMatrixWarning


@dataclass(frozen=True)
class BinomialTest:
    """Exact binomial test against 0.5 on all responses pooled: assumes every response independent."""

    successes: int
    trials: int
    pvalue: float
    method: str = "exact binomial, responses pooled (assumes independent responses)"

    @property
    def estimate(self):
        return self.successes / self.trials

    def confidence_interval(self, confidence_level=0.95, method="exact"):
        """method: 'exact' (Clopper–Pearson) or 'wilson'."""
        ci = stats.binomtest(self.successes, self.trials, 0.5).proportion_ci(confidence_level, method=method)
        return float(ci.low), float(ci.high)


def pooled_binomial(outcomes):
    outcomes = np.asarray(outcomes, dtype=int)
    k, n = int(outcomes.sum()), len(outcomes)
    return BinomialTest(k, n, float(stats.binomtest(k, n, 0.5).pvalue))


@dataclass(frozen=True)
class ClusteredLogit:
    """Logistic model, errors clustered two ways (participant and stimulus), t with (fewest clusters − 1) df.

    ``logit_estimate`` is the intercept: the log-odds at the average side, when the side is a covariate.
    """

    logit_estimate: float
    logit_se: float
    df: int
    pvalue: float
    side_effect: float | None
    side_pvalue: float | None
    method: str = "logistic, two-way cluster-robust (participant, stimulus), t(df = fewest clusters - 1)"

    @property
    def estimate(self):
        return float(expit(self.logit_estimate))

    def confidence_interval(self, confidence_level=0.95):
        half = stats.t.ppf(0.5 + confidence_level / 2, self.df) * self.logit_se
        return float(expit(self.logit_estimate - half)), float(expit(self.logit_estimate + half))


class TooFewClusters(ValueError):
    pass


def _codes(series):
    return pd.factorize(series)[0]


def clustered_logit(frame, outcome="outcome", side_covariate="outcome_side"):
    participants, pairs = _codes(frame.participant), _codes(frame.pair)
    clusters = min(participants.max() + 1, pairs.max() + 1)
    if clusters < 3:
        raise TooFewClusters(f"needs at least 3 participants and 3 stimuli, has {participants.max() + 1} and "
                             f"{pairs.max() + 1}")
    y = frame[outcome].to_numpy(dtype=float)
    columns = [np.ones(len(frame))]
    if side_covariate:
        side = frame[side_covariate].to_numpy(dtype=float)
        if side.std() > 0:
            columns.append(side - side.mean())
    groups = np.column_stack([participants, pairs])

    def fit(X):
        with warnings.catch_warnings():
            warnings.simplefilter("error", PerfectSeparationWarning)
            return GLM(y, X, family=families.Binomial()).fit(cov_type="cluster", cov_kwds={"groups": groups},
                                                            use_t=True)

    X = np.column_stack(columns)
    try:
        fit = fit(X)
    except PerfectSeparationWarning:
        # The side alone predicts every answer (someone always picking one side): no side effect can be
        # estimated, but the rate still can.
        X = X[:, :1]
        try:
            fit = fit(X)
        except PerfectSeparationWarning:
            raise TooFewClusters("every answer is the same; the rate is 0 or 1") from None
    df = int(clusters - 1)
    side = (float(fit.params[1]), float(fit.pvalues[1])) if X.shape[1] > 1 else (None, None)
    return ClusteredLogit(float(fit.params[0]), float(fit.bse[0]), df, float(fit.pvalues[0]), *side)


@dataclass(frozen=True)
class VarianceComponents:
    """Two-way random-effects ANOVA (participant, stimulus) on the 0/1 outcome; Satterthwaite df for the mean."""

    estimate: float
    se: float
    df: float
    pvalue: float
    sd_participant: float
    sd_stimulus: float
    method: str = "two-way variance components (participant, stimulus), Satterthwaite df"

    def confidence_interval(self, confidence_level=0.95):
        half = stats.t.ppf(0.5 + confidence_level / 2, self.df) * self.se
        return float(self.estimate - half), float(self.estimate + half)


def variance_components(frame, outcome="outcome"):
    data = pd.DataFrame({"y": frame[outcome].astype(float), "p": frame.participant, "s": frame.pair})
    n = len(data)
    dummies_p = pd.get_dummies(data.p, drop_first=True, dtype=float).to_numpy()
    dummies_s = pd.get_dummies(data.s, drop_first=True, dtype=float).to_numpy()
    ones = np.ones((n, 1))

    def rss(*blocks):
        with warnings.catch_warnings():  # crossed designs are often rank-deficient; the residuals are still unique
            warnings.simplefilter("ignore", SingularMatrixWarning)
            return OLS(data.y.to_numpy(), np.hstack((ones,) + blocks)).fit().ssr

    # Type-II sums of squares of the additive two-way model: each factor after the other.
    full = rss(dummies_p, dummies_s)
    df_p, df_s = dummies_p.shape[1], dummies_s.shape[1]
    df_e = n - 1 - df_p - df_s
    ms_p, ms_s, ms_e = (rss(dummies_s) - full) / df_p, (rss(dummies_p) - full) / df_s, full / df_e
    n_p, n_s = data.p.value_counts().to_numpy(), data.s.value_counts().to_numpy()
    # Expected-mean-square coefficients for unbalanced data: the average cluster size, corrected.
    k_p = (n - (n_p ** 2).sum() / n) / df_p
    k_s = (n - (n_s ** 2).sum() / n) / df_s
    var_p, var_s = max(0.0, (ms_p - ms_e) / k_p), max(0.0, (ms_s - ms_e) / k_s)
    # Var(mean) = var_p·Σn_p²/n² + var_s·Σn_s²/n² + var_e/n, as a sum of mean squares for Satterthwaite.
    c_p, c_s = (n_p ** 2).sum() / n ** 2 / k_p, (n_s ** 2).sum() / n ** 2 / k_s
    terms = [(c_p * ms_p if var_p > 0 else 0.0, df_p), (c_s * ms_s if var_s > 0 else 0.0, df_s)]
    c_e = 1 / n - (c_p if var_p > 0 else 0.0) - (c_s if var_s > 0 else 0.0)
    terms.append((c_e * ms_e, df_e))
    variance = sum(t for t, _ in terms)
    df = variance ** 2 / sum(t ** 2 / d for t, d in terms if t)
    mean = data.y.mean()
    se = float(np.sqrt(max(variance, 1e-12)))
    pvalue = float(2 * stats.t.sf(abs(mean - 0.5) / se, df))
    return VarianceComponents(float(mean), se, float(df), pvalue, float(np.sqrt(var_p)), float(np.sqrt(var_s)))


@dataclass(frozen=True)
class Equivalence:
    """TOST: is the rate within 0.5 ± margin? Uses the headline model's standard error and df."""

    margin: float
    p_lower: float
    p_upper: float
    alpha: float
    headline: ClusteredLogit
    method: str = "TOST against 0.5 ± margin, two-way cluster-robust standard error"

    @property
    def pvalue(self):
        return max(self.p_lower, self.p_upper)

    @property
    def estimate(self):
        return self.headline.estimate

    @property
    def equivalent(self):
        return self.pvalue < self.alpha

    def confidence_interval(self, confidence_level=None):
        """The (1 − 2α) interval, which lies inside the bounds exactly when TOST holds."""
        return self.headline.confidence_interval(1 - 2 * self.alpha if confidence_level is None else confidence_level)


def equivalence(headline, margin, alpha=0.05):
    low, high = logit(0.5 - margin), logit(0.5 + margin)
    t_low = (headline.logit_estimate - low) / headline.logit_se
    t_high = (headline.logit_estimate - high) / headline.logit_se
    return Equivalence(margin, float(stats.t.sf(t_low, headline.df)), float(stats.t.cdf(t_high, headline.df)),
                       alpha, headline)


def holm(pvalues):
    pvalues = list(pvalues)
    if not pvalues:
        return []
    return [float(p) for p in multipletests(pvalues, method="holm")[1]]


def per_stimulus(frame, outcome="outcome"):
    """Per stimulus (pair): responses, rate, Wilson and Clopper–Pearson intervals, binomial p with Holm."""
    table = (frame.groupby(["pair", "speaker"], sort=True)
             .agg(fragment=("fragment", "first"), k=(outcome, "sum"), n=(outcome, "size")).reset_index())
    k, n = table.k.to_numpy(), table.n.to_numpy()
    table["rate"] = k / n
    table["wilson_low"], table["wilson_high"] = proportion_confint(k, n, method="wilson")
    table["exact_low"], table["exact_high"] = proportion_confint(k, n, method="beta")  # Clopper–Pearson
    table["pvalue"] = [stats.binomtest(int(a), int(b), 0.5).pvalue for a, b in zip(k, n)]
    table["pvalue_holm"] = holm(table.pvalue)
    return table.drop(columns="k")


def participant_spread(frame, outcome="outcome"):
    """The standard deviation across participants of their own rates (the paper's error bars)."""
    rates = frame.groupby("participant")[outcome].mean()
    return float(rates.std(ddof=1)) if len(rates) > 1 else 0.0
