"""The tests, as small frozen results with ``pvalue`` and ``confidence_interval()``; scipy and statsmodels do the work.

A stimulus, for clustering, is a pair: its two left/right orders show the same two
motions, and the side is a covariate of its own.
"""
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy import linalg, stats
from scipy.special import expit, logit
from statsmodels.genmod import families
from statsmodels.genmod.generalized_linear_model import GLM, GLMResults
from statsmodels.stats.proportion import proportion_confint
from statsmodels.stats.sandwich_covariance import cov_cluster_2groups
from statsmodels.tools.sm_exceptions import PerfectSeparationWarning


class ConfidenceInterval(NamedTuple):
    low: float
    high: float


class NotComputable(ValueError):
    """A test that cannot be computed on these data; the message says why, in words."""


class TooFewClusters(NotComputable):
    pass


class AllSameAnswer(NotComputable):
    """Every response has the same outcome: a rate of 0 or 1 has no sampling variance to test with."""


@dataclass(frozen=True)
class BinomialTest:
    """Exact binomial test against 0.5 on all responses pooled: assumes every response independent."""

    successes: int
    trials: int
    pvalue: float
    method: str = "exact binomial, responses pooled (assumes independent responses)"

    @property
    def estimate(self) -> float:
        return self.successes / self.trials

    def confidence_interval(self, confidence_level: float = 0.95, method: str = "exact") -> ConfidenceInterval:
        """method: 'exact' (Clopper–Pearson) or 'wilson'."""
        if method not in ("exact", "wilson"):
            raise ValueError(f"method must be 'exact' or 'wilson', not {method!r}")
        low, high = proportion_confint(self.successes, self.trials, 1 - confidence_level,
                                       method="beta" if method == "exact" else "wilson")
        return ConfidenceInterval(float(low), float(high))


def binomial_pvalue(k: "np.ndarray | int", n: "np.ndarray | int") -> np.ndarray:
    """The exact two-sided binomial p against 0.5, as ``scipy.stats.binomtest`` gives it: at 0.5 the distribution
    is symmetric, so it is twice the tail beyond the nearer of k and n − k (at most 1); vectorised over stimuli."""
    k, n = np.asarray(k), np.asarray(n)
    return np.minimum(1.0, 2 * stats.binom.cdf(np.minimum(k, n - k), n, 0.5))


def pooled_binomial(outcomes: np.ndarray | pd.Series) -> BinomialTest:
    """outcomes : (n,) 0/1."""
    outcomes = np.asarray(outcomes, dtype=int)
    k, n = int(outcomes.sum()), len(outcomes)
    return BinomialTest(k, n, float(binomial_pvalue(k, n)))


@dataclass(frozen=True)
class ClusteredLogit:
    """Logistic model, errors clustered two ways (participant and stimulus), t with (fewest clusters − 1) df,
    clusters counted by Kish's effective number (the plain count when allocation is balanced).

    ``logit_estimate`` is the intercept: the log-odds at the average side, when the side is a covariate.
    ``variance_note`` says when the two-way variance was not positive and a one-way one was used instead.
    """

    logit_estimate: float
    logit_se: float
    df: float
    pvalue: float
    side_effect: float | None
    side_pvalue: float | None
    variance_note: str | None = None
    method: str = "logistic, two-way cluster-robust (participant, stimulus), t(df = fewest effective clusters - 1)"

    @property
    def estimate(self) -> float:
        return float(expit(self.logit_estimate))

    def _half(self, confidence_level: float) -> float:
        return float(stats.t.ppf(0.5 + confidence_level / 2, self.df) * self.logit_se)

    def confidence_interval(self, confidence_level: float = 0.95) -> ConfidenceInterval:
        half = self._half(confidence_level)
        return ConfidenceInterval(float(expit(self.logit_estimate - half)), float(expit(self.logit_estimate + half)))

    @property
    def odds_ratio(self) -> float:
        """The odds of the outcome against even odds (1 at a rate of 50 %)."""
        return float(np.exp(self.logit_estimate))

    def odds_ratio_interval(self, confidence_level: float = 0.95) -> ConfidenceInterval:
        half = self._half(confidence_level)
        return ConfidenceInterval(float(np.exp(self.logit_estimate - half)), float(np.exp(self.logit_estimate + half)))


def _codes(series: pd.Series) -> np.ndarray:
    return pd.factorize(series)[0]


def _effective(codes: np.ndarray) -> float:
    """Kish's effective number of clusters, (Σn)²/Σn², from cluster codes (n,) int."""
    n = np.bincount(codes).astype(float)
    return round(float(n.sum() ** 2 / (n ** 2).sum()), 6)


SEPARATED_LOGIT = 15.0  # a coefficient this large (odds of 3 million to 1) means the data are separated


def design(frame: pd.DataFrame, y: np.ndarray, side_covariate: str | None) -> np.ndarray:
    """The fixed-effects design (n, 1 or 2): the intercept, and the centred side unless it is constant or alone
    predicts every answer."""
    columns = [np.ones(len(frame))]
    if side_covariate:
        side = frame[side_covariate].to_numpy(dtype=float)
        separated = all(y[side == value].min() == y[side == value].max() for value in np.unique(side))
        if side.std() > 0 and not separated:
            columns.append(side - side.mean())
    return np.column_stack(columns)


def _check_variation(y: np.ndarray) -> None:
    if y.min() == y.max():
        raise AllSameAnswer(f"every one of the {len(y)} responses has the same outcome (a rate of {y[0]:.0%}), so "
                            "there is no variation to test with")


def _two_way_covariance(fit: GLMResults, groups: np.ndarray) -> tuple[np.ndarray, str | None]:
    """V_participant + V_stimulus − V_both (Cameron, Gelbach & Miller 2011); when that is not positive definite
    (it can go negative with few stimuli), the larger of the two one-way variances, as they suggest."""
    # The scores and the inverse Hessian as statsmodels takes them from ``fit``, computed once for its three
    # clusterings instead of once each.
    sandwich = fit.model.score_obs(fit.params), np.linalg.inv(fit.model.hessian(fit.params))
    both, by_participant, by_stimulus = cov_cluster_2groups(sandwich, groups)
    if np.all(np.linalg.eigvalsh(both) > 0):
        return both, None
    participant_larger = by_participant[0, 0] >= by_stimulus[0, 0]
    larger, name = (by_participant, "participant") if participant_larger else (by_stimulus, "stimulus")
    return larger, (f"the two-way variance was not positive definite, so the larger one-way ({name}-clustered) "
                    "variance is used (Cameron, Gelbach & Miller 2011)")


def clustered_logit(frame: pd.DataFrame, outcome: str = "outcome",
                    side_covariate: str | None = "outcome_side") -> ClusteredLogit:
    """The headline test on one task's kept responses (columns participant, pair, outcome, the side covariate)."""
    participants, pairs = _codes(frame.participant), _codes(frame.pair)
    n_participants, n_pairs = len(np.unique(participants)), len(np.unique(pairs))
    clusters = min(n_participants, n_pairs)
    if clusters < 3:
        raise TooFewClusters(f"needs at least 3 participants and 3 stimuli, has {n_participants} and {n_pairs}")
    y = frame[outcome].to_numpy(dtype=float)
    _check_variation(y)
    groups = np.column_stack([participants, pairs])

    def fitted(X: np.ndarray) -> GLMResults:
        with warnings.catch_warnings():
            warnings.simplefilter("error", PerfectSeparationWarning)
            return GLM(y, X, family=families.Binomial()).fit()

    X = design(frame, y, side_covariate)
    try:
        fit = fitted(X)
    except PerfectSeparationWarning:
        fit = None
    if X.shape[1] > 1 and (fit is None or abs(fit.params[1]) > SEPARATED_LOGIT):
        # The side (nearly) alone predicts the answers (someone always picking one side): no side effect can be
        # estimated, but the rate still can.
        X = X[:, :1]
        fit = fitted(X)
    covariance, note = _two_way_covariance(fit, groups)
    if not np.all(np.diag(covariance) > 0):
        raise NotComputable("its variance could not be estimated (no variation left within the clusters)")
    se = np.sqrt(np.diag(covariance))
    params = np.asarray(fit.params)
    # Fewest clusters − 1, counting clusters by Kish's effective number: the same when every stimulus and every
    # participant has as many responses, fewer when allocation is unbalanced, where the count alone runs liberal
    # (per speaker with 8 stimuli, 3 a participant, skewed: 6.3 % false positives, 5.2 % with this rule).
    df = max(1.0, min(_effective(participants), _effective(pairs)) - 1)
    pvalues = 2 * stats.t.sf(np.abs(params / se), df)
    has_side = X.shape[1] > 1
    return ClusteredLogit(float(params[0]), float(se[0]), df, float(pvalues[0]),
                          side_effect=float(params[1]) if has_side else None,
                          side_pvalue=float(pvalues[1]) if has_side else None, variance_note=note)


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

    def confidence_interval(self, confidence_level: float = 0.95) -> ConfidenceInterval:
        half = stats.t.ppf(0.5 + confidence_level / 2, self.df) * self.se
        return ConfidenceInterval(float(self.estimate - half), float(self.estimate + half))


def variance_components(frame: pd.DataFrame, outcome: str = "outcome") -> VarianceComponents:
    y = frame[outcome].to_numpy(dtype=float)
    p, s = _codes(frame.participant), _codes(frame.pair)
    n = len(y)
    n_participants, n_stimuli = len(np.unique(p)), len(np.unique(s))
    if min(n_participants, n_stimuli) < 3:
        raise TooFewClusters(f"needs at least 3 participants and 3 stimuli, has {n_participants} and {n_stimuli}")
    _check_variation(y)
    n_p, n_s = np.bincount(p).astype(float), np.bincount(s).astype(float)
    y_p, y_s = np.bincount(p, y), np.bincount(s, y)
    counts = np.zeros((len(n_p), len(n_s)))
    np.add.at(counts, (p, s), 1.0)
    total = float(y @ y)
    # Residual sums of squares of each one-way model, and of the additive two-way one with the participants
    # absorbed (an S × S system instead of the n × (P + S) design).
    rss_p, rss_s = total - float(y_p ** 2 @ (1 / n_p)), total - float(y_s ** 2 @ (1 / n_s))
    reduced = np.diag(n_s) - counts.T @ (counts / n_p[:, None])
    right = y_s - counts.T @ (y_p / n_p)
    full = max(0.0, rss_p - float(right @ linalg.lstsq(reduced, right, lapack_driver="gelsy")[0]))
    df_p, df_s = len(n_p) - 1, len(n_s) - 1
    df_e = n - 1 - df_p - df_s
    if df_e < 1:
        raise TooFewClusters(f"{n} responses leave no residual degrees of freedom after {n_participants} "
                             f"participants and {n_stimuli} stimuli")
    # Type-II sums of squares of the additive two-way model: each factor after the other.
    ms_p, ms_s, ms_e = (rss_s - full) / df_p, (rss_p - full) / df_s, full / df_e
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
    if not variance > 0:
        # The mean-square combination can cancel; fall back to the larger single-factor variance of the mean.
        variance = max(c_p * ms_p, c_s * ms_s, ms_e / n)
        terms = [(variance, df_p if variance == c_p * ms_p else df_s if variance == c_s * ms_s else df_e)]
    df = variance ** 2 / sum(t ** 2 / d for t, d in terms if t)
    mean = y.mean()
    se = float(np.sqrt(variance))
    pvalue = float(2 * stats.t.sf(abs(mean - 0.5) / se, df))
    return VarianceComponents(float(mean), se, float(df), pvalue, float(np.sqrt(var_p)), float(np.sqrt(var_s)))


EQUIVALENT, NOT_EQUIVALENT, CANNOT_TELL = "equivalent", "not equivalent", "cannot tell"


@dataclass(frozen=True)
class Equivalence:
    """TOST: is the rate within 0.5 ± margin? Uses the headline model's standard error and df.

    Three outcomes, read off the (1 − 2α) interval: equivalent (inside ±margin), not equivalent (wholly outside:
    the data show a difference larger than the margin), cannot tell (it straddles a bound)."""

    margin: float
    p_lower: float
    p_upper: float
    alpha: float
    headline: ClusteredLogit
    method: str = "TOST against 0.5 ± margin, two-way cluster-robust standard error"

    @property
    def pvalue(self) -> float:
        return max(self.p_lower, self.p_upper)

    @property
    def estimate(self) -> float:
        return self.headline.estimate

    @property
    def level(self) -> float:
        """The level of the interval TOST at α is read from: 1 − 2α."""
        return 1 - 2 * self.alpha

    @property
    def equivalent(self) -> bool:
        return self.pvalue < self.alpha

    @property
    def outcome(self) -> str:
        low, high = self.confidence_interval(self.level)
        if self.equivalent:
            return EQUIVALENT
        if low > 0.5 + self.margin or high < 0.5 - self.margin:
            return NOT_EQUIVALENT
        return CANNOT_TELL

    def confidence_interval(self, confidence_level: float = 0.95) -> ConfidenceInterval:
        """The headline interval; at ``self.level`` (1 − 2α) it lies inside the bounds exactly when TOST holds."""
        return self.headline.confidence_interval(confidence_level)


def equivalence(headline: ClusteredLogit, margin: float, alpha: float = 0.05) -> Equivalence:
    low, high = logit(0.5 - margin), logit(0.5 + margin)
    t_low = (headline.logit_estimate - low) / headline.logit_se
    t_high = (headline.logit_estimate - high) / headline.logit_se
    return Equivalence(margin, float(stats.t.sf(t_low, headline.df)), float(stats.t.cdf(t_high, headline.df)),
                       alpha, headline)


def holm(pvalues: "list[float] | np.ndarray | pd.Series") -> list[float]:
    """Holm's step-down adjusted p-values, as statsmodels' ``multipletests(method="holm")`` gives them (which also
    runs gc.collect() on every call: 0.1-0.2 s each here)."""
    values = np.array(list(pvalues), dtype=np.float64)
    if not len(values):
        return []
    order = np.argsort(values)
    adjusted = np.minimum(1.0, np.maximum.accumulate(values[order] * np.arange(len(values), 0, -1, dtype=np.float64)))
    result = np.empty_like(adjusted)
    result[order] = adjusted
    return [float(p) for p in result]


def per_stimulus(frame: pd.DataFrame, outcome: str = "outcome") -> pd.DataFrame:
    """Per stimulus (pair): responses, rate, Wilson and Clopper–Pearson intervals, binomial p with Holm; sorted by
    pair and speaker."""
    pair, pairs = pd.factorize(frame.pair, sort=True)
    speaker, speakers = pd.factorize(frame.speaker, sort=True)
    width = max(1, len(speakers))
    groups, first, which = np.unique(pair * width + speaker, return_index=True, return_inverse=True)
    y = frame[outcome].to_numpy()
    k = np.zeros(len(groups), dtype=y.dtype)
    np.add.at(k, which, y)
    n = np.bincount(which)
    table = pd.DataFrame({"pair": pairs[groups // width], "speaker": speakers[groups % width],
                          "fragment": frame.fragment.array[first], "n": n})
    rate = k / n
    table["rate"] = rate
    # Rounding puts a bound a hair inside a rate of 0 or 1 (0.9999999999999999 < 1): an interval holds its estimate.
    for name, method in (("wilson", "wilson"), ("exact", "beta")):  # beta: Clopper–Pearson
        low, high = proportion_confint(k, n, method=method)
        table[f"{name}_low"], table[f"{name}_high"] = np.minimum(low, rate), np.maximum(high, rate)
    table["pvalue"] = binomial_pvalue(k, n)
    table["pvalue_holm"] = holm(table.pvalue)
    return table


def participant_rates(frame: pd.DataFrame, outcome: str = "outcome") -> pd.Series:
    """Each participant's own rate (their share of outcomes), indexed by participant (sorted)."""
    who, names = pd.factorize(frame.participant, sort=True)
    rates = np.bincount(who, frame[outcome].to_numpy(dtype=float), len(names)) / np.bincount(who, None, len(names))
    return pd.Series(rates, index=pd.Index(names, name="participant"), name=outcome)


def participant_spread(frame: pd.DataFrame, outcome: str = "outcome") -> float:
    """The standard deviation across participants of their own rates (the paper's error bars)."""
    rates = participant_rates(frame, outcome)
    return float(rates.std(ddof=1)) if len(rates) > 1 else 0.0


@dataclass(frozen=True)
class Balance:
    """How evenly the responses fell on stimuli and participants; Kish's effective number n_eff = (Σn)²/Σn²."""

    stimuli: int
    responses_min: int
    responses_max: int
    effective_stimuli: float
    participants: int
    effective_participants: float

    @property
    def stimulus_ratio(self) -> float:
        """effective_stimuli / stimuli: 1 when every stimulus has as many responses."""
        return self.effective_stimuli / self.stimuli


def _sizes(series: pd.Series) -> np.ndarray:
    """How many times each distinct value occurs (in order of first occurrence)."""
    return np.bincount(_codes(series))


def balance(frame: pd.DataFrame) -> Balance:
    by_stimulus, by_participant = _sizes(frame.pair), _sizes(frame.participant)

    def effective(n: np.ndarray) -> float:
        return float(n.sum() ** 2 / (n ** 2).sum())

    return Balance(len(by_stimulus), int(by_stimulus.min()), int(by_stimulus.max()), effective(by_stimulus),
                   len(by_participant), effective(by_participant))


@dataclass(frozen=True)
class SystemModel:
    """One task's responses to several systems in one logistic model, an intercept per system and the centred side,
    with two-way cluster-robust errors (participant, stimulus) and t with fewest clusters (within any one system,
    Kish-effective) − 1 df."""

    systems: tuple[str, ...]
    logits: np.ndarray
    """(k,) each system's logit-scale rate (at the average side)."""
    covariance: np.ndarray
    """(k, k) their two-way cluster-robust covariance."""
    df: float
    variance_note: str | None = None
    method: str = ("logistic, an intercept per system and the side, two-way cluster-robust (participant, stimulus), "
                   "t with fewest clusters − 1 df")

    def rate(self, system: str, confidence_level: float = 0.95) -> tuple[float, ConfidenceInterval]:
        """(population-average rate, its interval) of one system."""
        k = self.systems.index(system)
        half = stats.t.ppf(0.5 + confidence_level / 2, self.df) * np.sqrt(self.covariance[k, k])
        return float(expit(self.logits[k])), ConfidenceInterval(float(expit(self.logits[k] - half)),
                                                                float(expit(self.logits[k] + half)))

    def difference(self, first: str, second: str, confidence_level: float = 0.95) -> "Difference":
        """first's rate − second's, by the delta method: tested and bounded on the same scale, so the interval excludes
        0 exactly when the test at 1 − level is significant; the log odds ratio and its SE beside it."""
        a, b = self.systems.index(first), self.systems.index(second)
        contrast = np.zeros(len(self.systems))
        contrast[[a, b]] = 1.0, -1.0
        log_odds = float(contrast @ self.logits)
        se = float(np.sqrt(contrast @ self.covariance @ contrast))
        pa, pb = expit(self.logits[a]), expit(self.logits[b])
        gradient = contrast * np.array([p * (1 - p) for p in expit(self.logits)])
        rate_se = float(np.sqrt(gradient @ self.covariance @ gradient))
        pvalue = float(2 * stats.t.sf(abs(pa - pb) / rate_se, self.df))
        half = stats.t.ppf(0.5 + confidence_level / 2, self.df) * rate_se
        return Difference(first, second, float(pa - pb), ConfidenceInterval(float(pa - pb - half),
                                                                            float(pa - pb + half)),
                          log_odds, se, pvalue, self.df, self.variance_note)


@dataclass(frozen=True)
class Difference:
    first: str
    second: str
    estimate: float
    """first's rate − second's."""
    interval: ConfidenceInterval
    log_odds_ratio: float
    se: float
    pvalue: float
    df: float
    variance_note: str | None = None


def system_model(frame: pd.DataFrame, outcome: str = "outcome", side_covariate: str | None = "outcome_side"
                 ) -> SystemModel:
    """The comparison model on one task's kept responses (columns system, participant, pair, outcome, side)."""
    systems = tuple(sorted(frame.system.unique()))
    if len(systems) < 2:
        raise NotComputable("needs at least two systems")
    participants, pairs = _codes(frame.participant), _codes(frame.pair)
    if min(len(np.unique(participants)), len(np.unique(pairs))) < 3:
        raise TooFewClusters("needs at least 3 participants and 3 stimuli")
    y = frame[outcome].to_numpy(dtype=float)
    for system in systems:
        answers = y[(frame.system == system).to_numpy()]
        if answers.min() == answers.max():
            raise AllSameAnswer(f"every response to system {system} has the same outcome, so its rate cannot be "
                                "compared")
    indicators = (frame.system.to_numpy()[:, None] == np.array(systems)[None, :]).astype(float)
    side = design(frame, y, side_covariate)[:, 1:]
    X = np.column_stack([indicators, side])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PerfectSeparationWarning)
        fit = GLM(y, X, family=families.Binomial()).fit()
    if side.shape[1] and abs(fit.params[-1]) > SEPARATED_LOGIT:
        X = indicators
        fit = GLM(y, X, family=families.Binomial()).fit()
    covariance, note = _two_way_covariance(fit, np.column_stack([participants, pairs]))
    k = len(systems)
    if not np.all(np.linalg.eigvalsh(covariance[:k, :k]) > 0):
        raise NotComputable("the systems' covariance could not be estimated")
    # Each system's rate rests on its own stimuli: count the fewest clusters within any one system.
    fewest = min(min(_effective(_codes(group.participant)), _effective(_codes(group.pair)))
                 for _, group in frame.groupby("system"))
    df = max(1.0, fewest - 1)
    return SystemModel(systems, np.asarray(fit.params)[:k], covariance[:k, :k], df, note)
