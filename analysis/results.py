"""The whole analysis of one export, as numbers and decisions (no files): ``analyse(frame, settings) -> Results``.

Every row is a small frozen dataclass with documented attributes, to the end: the report reads them, and
``Results.to_dict()`` turns them into results.json's objects once, at the edge.
"""
import functools
import math
import platform
import subprocess
from dataclasses import dataclass, field, fields, is_dataclass, replace
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any, TypedDict

import numpy as np
import pandas as pd

from stimuli.tasks import TESTED, Task

from . import glmm, stats
from .data import AnalysisError, Exclusions, Flow, apply_exclusions, participant_flow, without_test_runs
from .power import design_power
from .settings import Settings

ALL = "all"  # the system of a row pooled over every system
# The smallest design whose per-speaker error rate was checked by simulation: 60 participants, 8 stimuli per speaker,
# 3 per participant, skewed: 5.7-8 effective stimuli, 5.2 % false positives per test, 6 % family-wise after Holm.
# Fewer effective stimuli (or participants) than this: a system is not tested, a speaker's row is descriptive.
FEW_EFFECTIVE_STIMULI = 5.7
SOFTWARE = ("numpy", "scipy", "pandas", "statsmodels", "markdown")
# A field with this metadata is left out of results.json where it is None: it belongs to some rows only.
ONLY_WHERE_SET = {"only_where_set": True}


def named(task: Task) -> str:
    """The task in the report's words: "task 1 (generated taken for real)"."""
    return f"{task.label} ({task.outcome})"


def _where_set() -> Any:
    return field(default=None, metadata=ONLY_WHERE_SET)


@dataclass(frozen=True, kw_only=True)
class Test:
    """One test's row. ``speaker`` None is every speaker pooled; ``decision`` says significance, an outcome, or why
    the test was not computed (then ``pvalue`` and the interval are None)."""

    task: str
    speaker: str | None
    method: str
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    pvalue: float | None
    n_responses: int
    n_participants: int
    n_stimuli: int
    decision: str
    system: str


@dataclass(frozen=True, kw_only=True)
class PooledTest(Test):
    wilson: tuple[float, float]


@dataclass(frozen=True, kw_only=True)
class UncomputedHeadline(Test):
    """The headline test, where it could not be computed."""

    headline: bool = True


@dataclass(frozen=True, kw_only=True)
class HeadlineTest(Test):
    """The headline test: the two-way cluster-robust logistic model. ``pvalue_holm`` only in a Holm family (each
    speaker's test, across the speakers and systems)."""

    df: float
    side_effect_logit: float | None
    side_pvalue: float | None
    headline: bool = True
    odds_ratio: float
    odds_ratio_ci: tuple[float, float]
    variance_note: str | None
    pvalue_holm: float | None = _where_set()


@dataclass(frozen=True, kw_only=True)
class ComponentsTest(Test):
    df: float
    sd_participant: float
    sd_stimulus: float


@dataclass(frozen=True, kw_only=True)
class EquivalenceTest(Test):
    margin: float
    ci_level: float


@dataclass(frozen=True, kw_only=True)
class Decision:
    """One hypothesis's decision: ``outcome`` a short code, ``decided_by`` the test(s), ``sentences`` to quote."""

    task: str
    hypothesis: str
    outcome: str
    decided_by: str
    sentences: tuple[str, ...]
    system: str | None = None
    family: str = ""
    """The multiplicity family the decision was adjusted in, in words."""
    pvalue: float | None = None
    pvalue_adjusted: float | None = None
    """The headline test's p, and Bonferroni's across the family's systems (the same with one system)."""
    ci_level: float | None = None
    ci_low: float | None = None
    ci_high: float | None = None
    """The headline interval at the family's adjusted level, the one quoted beside the decision."""


@dataclass(frozen=True, kw_only=True)
class PositiveControl:
    """Whether the participants' answers demonstrably carry information: the positive-control task's headline test,
    pooled over the systems, shows its expected effect (rate above 50 %, p < α)."""

    task: str | None
    shown: bool
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    pvalue: float | None
    sentence: str


@dataclass(frozen=True, kw_only=True)
class Rate:
    """``rate`` the raw share, ``estimate`` and the interval the headline test's (None where not computed)."""

    task: str
    speaker: str | None
    rate: float
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    spread_participants: float
    n_responses: int
    n_participants: int
    system: str


@dataclass(frozen=True, kw_only=True)
class Balance:
    task: str
    speaker: str | None
    stimuli: int
    responses_min: int
    responses_max: int
    effective_stimuli: float
    stimulus_ratio: float
    participants: int
    effective_participants: float
    system: str


@dataclass(frozen=True, kw_only=True)
class StimulusRate:
    """One stimulus (pair): its rate, Wilson and Clopper–Pearson (exact) intervals, binomial p and Holm's."""

    pair: str
    speaker: str
    fragment: str
    n: int
    rate: float
    wilson_low: float
    wilson_high: float
    exact_low: float
    exact_high: float
    pvalue: float
    pvalue_holm: float
    system: str


@dataclass(frozen=True, kw_only=True)
class ParticipantRates:
    """Each participant's own rate in one task: their spread and the rates themselves."""

    n: int
    min: float
    q1: float
    median: float
    q3: float
    max: float
    all_zero: int
    all_one: int
    responses_median: float
    rates: tuple[float, ...]
    task: str = ""
    system: str = ""


@dataclass(frozen=True, kw_only=True)
class MixedModel:
    """The crossed random-effects model (sensitivity analysis); its numbers None where it was not computed."""

    task: str
    method: str
    decision: str
    system: str
    estimate: float | None = _where_set()
    ci_low: float | None = _where_set()
    ci_high: float | None = _where_set()
    pvalue: float | None = _where_set()
    logit_estimate: float | None = _where_set()
    logit_se: float | None = _where_set()
    odds_ratio: float | None = _where_set()
    odds_ratio_ci: tuple[float, float] | None = _where_set()
    sd_participant: float | None = _where_set()
    sd_stimulus: float | None = _where_set()
    icc_participant: float | None = _where_set()
    icc_stimulus: float | None = _where_set()
    converged: bool | None = _where_set()


@dataclass(frozen=True, kw_only=True)
class Sensitivity:
    """The headline test again with the exclusions relaxed; ``same_outcome``: the decision is the main one's."""

    task: str
    system: str
    analysis: str
    n_participants: int
    n_responses: int
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    pvalue: float | None
    outcome: str
    same_outcome: bool


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """One pair of systems in one task, ``first`` the higher rate: first's rate − second's (≥ 0), tested on the rate
    difference with the two systems' own clusters (its own df), Bonferroni across the task's pairs; the interval at
    the adjusted level (``ci_level``), so it excludes 0 exactly when the adjusted test is significant."""

    task: str
    first: str
    second: str
    method: str
    difference: float
    ci_level: float
    ci_low: float
    ci_high: float
    log_odds_ratio: float
    se: float
    df: float
    pvalue: float
    pvalue_adjusted: float
    significant: bool
    variance_note: str | None


@dataclass(frozen=True, kw_only=True)
class Ranking:
    """A system's place in one task, from the highest rate down, with the systems it is significantly above."""

    task: str
    rank: int
    system: str
    estimate: float
    ci_low: float
    ci_high: float
    n_responses: int
    significantly_above: tuple[str, ...]


@dataclass(frozen=True, kw_only=True)
class Power:
    """The power of one system's headline test (and TOST) at the observed design: its standard error and df, as
    observed, against a true rate of 50 % ± the margin; and the smallest difference from 50 % it detects with 80 %."""

    task: str
    system: str
    participants: int
    stimuli: int
    per_participant: float
    """Stimuli of this task and system each participant saw (median)."""
    alpha: float
    headline: float
    """Power to find a rate of 50 % + margin different from 50 %, at the family's adjusted α."""
    equivalence: float | None
    """Power to claim equivalence when the true rate is 50 % (equivalence tasks)."""
    minimum_detectable: float
    """The difference from 50 % (rate scale) found with 80 % power."""


@dataclass(frozen=True, kw_only=True)
class Results:
    settings: Settings
    exclusions: Exclusions
    flow: Flow
    tests: tuple[Test, ...]
    rates: tuple[Rate, ...]
    side_bias: tuple[Test, ...]
    stimuli: dict[str, tuple[StimulusRate, ...]]
    """Per task name."""
    balance: tuple[Balance, ...]
    participants: dict[str, ParticipantRates]
    """Each participant's own rate, per decision key (task, or task:system with several systems)."""
    mixed_models: tuple[MixedModel, ...]
    sensitivity: tuple[Sensitivity, ...]
    decisions: dict[str, Decision]
    """By task name, or task:system with several systems."""
    notes: tuple[str, ...]
    software: dict[str, str | None] = field(default_factory=dict)
    systems: tuple[str, ...] = ()
    comparisons: tuple[Comparison, ...] = ()
    """Each pair of systems per task: the rate difference, its test and Holm across the pairs."""
    ranking: tuple[Ranking, ...] = ()
    """Per task, the systems from the highest rate down, with intervals from the comparison model."""
    comparison_sentences: tuple[str, ...] = ()
    positive_control: PositiveControl | None = None
    left_out: tuple[str, ...] = ()
    """The systems left out of the comparisons and the ranking, each with the reason, in a sentence."""
    power: tuple["Power", ...] = ()
    pairwise_families: tuple[str, ...] = ()
    """Per task, the family of the pairwise comparisons in words: the pairs of the tested systems."""
    analysed_at: str | None = None
    """When the analysis ran (ISO 8601, UTC), as ``analyse`` was told."""

    @property
    def participants_analysed(self) -> int:
        return self.flow.analysed

    @property
    def trials_analysed(self) -> int:
        """The test trials (responses) analysed, after the exclusions."""
        return self.exclusions.kept

    def to_dict(self) -> dict[str, object]:
        """results.json: a JSON-ready dict in which a number that could not be computed is None, never NaN."""
        data = {"alpha": self.settings.alpha, "margin": self.settings.margin,
                "margin_justification": self.settings.margin_note, "margin_source": self.settings.margin_source,
                "exclusions": self.exclusions, "participant_flow": self.flow, "tests": self.tests,
                "rates": self.rates, "side_bias": self.side_bias, "stimuli": self.stimuli, "balance": self.balance,
                "participants": self.participants, "mixed_models": self.mixed_models,
                "sensitivity": self.sensitivity, "decisions": self.decisions, "notes": self.notes,
                "software": self.software, "systems": self.systems, "comparisons": self.comparisons,
                "ranking": self.ranking, "comparison_sentences": self.comparison_sentences,
                "positive_control": self.positive_control, "left_out": self.left_out, "power": self.power,
                "pairwise_families": self.pairwise_families,
                "validity_rules": {"max_side_share": self.settings.rules.max_side_share,
                                   "min_median_response_ms": self.settings.rules.min_median_response_ms,
                                   "max_hidden_ms": self.settings.rules.max_hidden_ms,
                                   "sources": self.settings.rule_sources},
                "recorded_at": self.settings.recorded_at, "analysed_at": self.analysed_at,
                "participants_analysed": self.participants_analysed, "trials_analysed": self.trials_analysed}
        return {key: _plain(value) for key, value in data.items()}


def _plain(value: object) -> object:
    """Dataclasses as dicts (without the fields only some rows set, where unset), tuples as lists, numpy scalars as
    Python's, and a number that is not finite as None."""
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)
                if not (f.metadata.get("only_where_set") and getattr(value, f.name) is None)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    return value


class _Tested(TypedDict):
    """What every Test row of one subset shares: which task, speaker and system, and how many answers."""

    task: str
    speaker: str | None
    system: str
    n_responses: int
    n_participants: int
    n_stimuli: int


def _tested(task: Task, speaker: str | None, system: str, frame: pd.DataFrame) -> _Tested:
    return _Tested(task=task.name, speaker=speaker, system=system, n_responses=len(frame),
                   n_participants=int(frame.participant.nunique()), n_stimuli=int(frame.pair.nunique()))


def _significance(pvalue: float, alpha: float) -> str:
    return "significant" if pvalue < alpha else "not significant"


@dataclass(frozen=True)
class _TaskFit:
    pooled: PooledTest
    rows: tuple[Test, ...]
    headline: stats.ClusteredLogit | None
    components: stats.VarianceComponents | None
    tost: stats.Equivalence | None
    reason: str | None


def _task_tests(task: Task, speaker: str | None, system: str, frame: pd.DataFrame, settings: Settings,
                cross_check: bool = True) -> _TaskFit:
    """The task's tests on one subset; ``cross_check`` False skips the variance-components test (the sensitivity
    analysis reads only the decision)."""
    alpha, margin = settings.alpha, settings.margin
    common = _tested(task, speaker, system, frame)
    result = stats.pooled_binomial(frame.outcome)
    low, high = result.confidence_interval()
    wilson_low, wilson_high = result.confidence_interval(method="wilson")
    pooled = PooledTest(method=result.method, estimate=result.estimate, ci_low=low, ci_high=high,
                        pvalue=result.pvalue, decision=_significance(result.pvalue, alpha),
                        wilson=(wilson_low, wilson_high), **common)
    try:
        headline = stats.clustered_logit(frame)
    except stats.NotComputable as error:
        untested = UncomputedHeadline(method=stats.ClusteredLogit.method, estimate=result.estimate, ci_low=None,
                                      ci_high=None, pvalue=None, decision=f"not computed: {error}", **common)
        return _TaskFit(pooled, (pooled, untested), None, None, None, str(error))
    low, high = headline.confidence_interval()
    odds_low, odds_high = headline.odds_ratio_interval()
    rows: list[Test] = [pooled, HeadlineTest(
        method=headline.method, estimate=headline.estimate, ci_low=low, ci_high=high, pvalue=headline.pvalue,
        decision=_significance(headline.pvalue, alpha), df=headline.df, side_effect_logit=headline.side_effect,
        side_pvalue=headline.side_pvalue, odds_ratio=headline.odds_ratio, odds_ratio_ci=(odds_low, odds_high),
        variance_note=headline.variance_note, **common)]
    components = None
    if cross_check:
        try:
            components = stats.variance_components(frame)
            low, high = components.confidence_interval()
            rows.append(ComponentsTest(method=components.method, estimate=components.estimate, ci_low=low,
                                       ci_high=high, pvalue=components.pvalue,
                                       decision=_significance(components.pvalue, alpha), df=components.df,
                                       sd_participant=components.sd_participant,
                                       sd_stimulus=components.sd_stimulus, **common))
        except stats.NotComputable as error:
            rows.append(Test(method=stats.VarianceComponents.method, estimate=None, ci_low=None, ci_high=None,
                             pvalue=None, decision=f"not computed: {error}", **common))
    tost = None
    if task.equivalence:
        tost = stats.equivalence(headline, margin, alpha)
        low, high = tost.confidence_interval(tost.level)
        rows.append(EquivalenceTest(method=tost.method, estimate=tost.estimate, ci_low=low, ci_high=high,
                                    pvalue=tost.pvalue, decision=f"{tost.outcome} (±{margin:g})", margin=margin,
                                    ci_level=tost.level, **common))
    return _TaskFit(pooled, tuple(rows), headline, components, tost, None)


def system_tests(task: Task, system: str, data: pd.DataFrame, settings: Settings,
                 cross_check: bool = True) -> tuple[_TaskFit, str | None]:
    """One system's tests of one task (all speakers), and why the system is not tested (None when it is)."""
    fit = _task_tests(task, None, system, data, settings, cross_check)
    return fit, untested(fit, data)


def untested(fit: _TaskFit, data: pd.DataFrame) -> str | None:
    """Why one system's headline test in one task decides nothing, or None when the system is tested: the one rule
    for which systems are decided, counted in the task's families (across systems, across systems × speakers, the
    pairwise comparisons), ranked and compared. Tested: the headline test was computed, on at least
    FEW_EFFECTIVE_STIMULI effective (Kish) stimuli and as many effective participants."""
    if fit.headline is None:
        return fit.reason
    b = stats.balance(data)
    fewest = min((b.effective_stimuli, "stimuli", b.stimuli), (b.effective_participants, "participants",
                                                                  b.participants))
    if fewest[0] < FEW_EFFECTIVE_STIMULI:
        return (f"only {fewest[0]:.1f} effective {fewest[1]} ({fewest[2]} in all), fewer than the "
                f"{FEW_EFFECTIVE_STIMULI:g} of the smallest design whose error rate was checked by simulation")
    return None


def _percent(x: float) -> str:
    return f"{100 * x:.1f}%"


def _level(level: float) -> str:
    """A confidence level in words: 95%, 98.3%."""
    return f"{100 * level:.3g}%"


@dataclass(frozen=True)
class Family:
    """The systems one task's headline decisions are adjusted across (Bonferroni: the one adjustment whose intervals
    agree with its decisions, so the interval quoted beside a decision says the same as the decision)."""

    size: int = 1
    task_label: str = ""
    members: tuple[str, ...] = ()
    """The tested systems, by name."""

    def alpha(self, alpha: float) -> float:
        return alpha / self.size

    def adjusted(self, pvalue: float) -> float:
        return min(1.0, self.size * pvalue)

    def words(self) -> str:
        if self.size == 1:
            return "none (one system)"
        named = f" ({', '.join(self.members)})" if self.members else ""
        return f"{self.task_label}: the {self.size} tested systems'{named} headline decisions, Bonferroni"

    def note(self) -> str:
        return "" if self.size == 1 else f", Bonferroni across {self.size} systems"


def _summary(headline: stats.ClusteredLogit, family: Family, alpha: float) -> str:
    level = 1 - family.alpha(alpha)
    low, high = headline.confidence_interval(level)
    adjusted = f", adjusted p = {family.adjusted(headline.pvalue):.3g}" if family.size > 1 else ""
    return (f"{_percent(headline.estimate)} ({_level(level)} CI {_percent(low)}–{_percent(high)}{family.note()}, "
            f"p = {headline.pvalue:.3g}{adjusted})")


def _decide_equivalence(task: Task, fit: _TaskFit, settings: Settings, family: Family,
                        control: "PositiveControl | None") -> tuple[str, str]:
    """(outcome, sentence) of a task whose claim is "indistinguishable within the margin": the headline test and
    TOST together, each at the family's α; the claim only where the positive control showed information."""
    headline, tost = fit.headline, fit.tost
    assert headline is not None and tost is not None
    margin, alpha = settings.margin, family.alpha(settings.alpha)
    tost = stats.equivalence(headline, margin, alpha)
    bounds = f"{_percent(0.5 - margin)}–{_percent(0.5 + margin)}"
    low, high = tost.confidence_interval(tost.level)
    interval = f"the {_level(tost.level)} CI {_percent(low)}–{_percent(high)}"
    significant = headline.pvalue < alpha
    tost_p = f"TOST p = {tost.pvalue:.3g}" + (f", adjusted {family.adjusted(tost.pvalue):.3g}"
                                              if family.size > 1 else "")
    size = ""
    if tost.outcome == stats.EQUIVALENT:
        situation = "within_margin" if significant else "equivalent"
        if control is None or not control.shown:
            situation = "no_positive_control"
    elif significant:
        situation = "different"
        if tost.outcome == stats.NOT_EQUIVALENT:
            size = f"by more than the margin: {interval} lies wholly outside {bounds} (not equivalent, {tost_p})"
        else:
            size = (f"whether by more than ±{margin:g} the data cannot tell: {interval} reaches beyond {bounds} "
                    f"({tost_p})")
    else:
        situation = "not_different"
    verdict = task.verdict(situation)
    sentence = verdict.sentence.format(
        estimate=f"{task.estimated} {_summary(headline, family, settings.alpha)}", margin=f"{margin:g}",
        interval=interval, bounds=bounds, tost=tost_p, size=size,
        direction=task.less_often if headline.estimate < 0.5 else task.more_often,
        control=control.sentence if control else "the study has no positive-control task")
    return verdict.outcome, sentence


def _decide_superiority(task: Task, fit: _TaskFit, settings: Settings, family: Family) -> tuple[str, str]:
    """(outcome, sentence) of a task whose claim is a rate different from 50%: the headline test at the family's α."""
    headline = fit.headline
    assert headline is not None
    alpha = family.alpha(settings.alpha)
    if headline.pvalue < alpha and headline.estimate > 0.5:
        verdict, direction = task.verdict("higher"), task.more_often
    elif headline.pvalue < alpha:
        verdict, direction = task.verdict("lower"), task.less_often
    else:
        verdict, direction = task.verdict("not_different"), ""
    return verdict.outcome, verdict.sentence.format(
        estimate=f"{task.estimated} {_summary(headline, family, settings.alpha)}", direction=direction)


def _decision(task: Task, fit: _TaskFit, settings: Settings, system: str | None = None,
              family: Family = Family(), control: PositiveControl | None = None,
              reason: str | None = None) -> Decision:
    """The decision on one system's headline test; "not tested" with ``reason`` (``untested``'s) when there is one."""
    if fit.headline is None or reason is not None:
        return Decision(task=task.name, hypothesis=task.hypothesis, outcome="not tested", decided_by="none",
                        sentences=(f"Not tested: {reason or fit.reason}.",), system=system)
    if task.equivalence:
        outcome, sentence = _decide_equivalence(task, fit, settings, family, control)
        decided_by = "the headline test (two-way cluster-robust logistic) and TOST"
    else:
        outcome, sentence = _decide_superiority(task, fit, settings, family)
        decided_by = "the headline test (two-way cluster-robust logistic)"
    extra = []
    alpha, headline, components = family.alpha(settings.alpha), fit.headline, fit.components
    if headline.variance_note:
        extra.append(f"For this test {headline.variance_note}.")
    if components is not None and (headline.pvalue < alpha) != (components.pvalue < alpha):
        extra.append(f"The two-way cluster-robust test and the variance-components estimate disagree "
                     f"(p = {headline.pvalue:.3g} vs {components.pvalue:.3g}, at α = {alpha:.3g}): treat the result "
                     "as borderline.")
    pooled = fit.pooled.pvalue
    assert pooled is not None
    if (pooled < alpha) != (headline.pvalue < alpha):
        extra.append(f"The paper's pooled binomial test, which assumes every response independent, gives "
                     f"p = {pooled:.3g}; it ignores that answers to one stimulus, and by one "
                     f"participant, are correlated.")
    level = 1 - alpha
    low, high = headline.confidence_interval(level)
    return Decision(task=task.name, hypothesis=task.hypothesis, outcome=outcome, decided_by=decided_by,
                    sentences=(sentence, *extra), system=system, family=family.words(), pvalue=headline.pvalue,
                    pvalue_adjusted=family.adjusted(headline.pvalue), ci_level=level, ci_low=low, ci_high=high)


def positive_control(kept: pd.DataFrame, alpha: float) -> PositiveControl | None:
    """The positive-control task's headline test on every kept answer to it (all systems: whether answers carry
    information is the participants' property); None when the registry has no such task."""
    control = next((task for task in TESTED if task.positive_control), None)
    if control is None:
        return None
    data = kept[kept.task == control.name]
    words = f"the positive control, {named(control)},"
    if data.empty:
        return PositiveControl(task=control.name, shown=False, estimate=None, ci_low=None, ci_high=None,
                               pvalue=None, sentence=f"{words} has no answers left to show that the answers carry "
                                                     "information")
    try:
        fit = stats.clustered_logit(data)
    except stats.NotComputable as error:
        return PositiveControl(task=control.name, shown=False, estimate=float(data.outcome.mean()), ci_low=None,
                               ci_high=None, pvalue=None,
                               sentence=f"{words} could not be tested ({error}), so it does not show that the "
                                        "answers carry information")
    low, high = fit.confidence_interval(1 - alpha)
    shown = fit.pvalue < alpha and fit.estimate > 0.5
    summary = f"{_percent(fit.estimate)}, {_level(1 - alpha)} CI {_percent(low)}–{_percent(high)}, p = {fit.pvalue:.3g}"
    sentence = (f"{words} shows that the same participants' answers carry information ({summary})" if shown else
                f"{words} does not show that the same participants' answers carry information ({summary})")
    return PositiveControl(task=control.name, shown=bool(shown), estimate=fit.estimate, ci_low=low, ci_high=high,
                           pvalue=fit.pvalue, sentence=sentence)


def _rate(task: Task, speaker: str | None, system: str, frame: pd.DataFrame,
          headline: stats.ClusteredLogit | None) -> Rate:
    low, high = headline.confidence_interval() if headline else (None, None)
    return Rate(task=task.name, speaker=speaker, system=system, rate=float(frame.outcome.mean()),
                estimate=headline.estimate if headline else None, ci_low=low, ci_high=high,
                spread_participants=stats.participant_spread(frame), n_responses=len(frame),
                n_participants=int(frame.participant.nunique()))


def _balance(task: Task, speaker: str | None, system: str, frame: pd.DataFrame) -> Balance:
    b = stats.balance(frame)
    return Balance(task=task.name, speaker=speaker, system=system, stimuli=b.stimuli, responses_min=b.responses_min,
                   responses_max=b.responses_max, effective_stimuli=b.effective_stimuli,
                   stimulus_ratio=b.stimulus_ratio, participants=b.participants,
                   effective_participants=b.effective_participants)


def _participant_rates(frame: pd.DataFrame, task: Task, system: str) -> ParticipantRates:
    rates = stats.participant_rates(frame)
    quartiles = [float(q) for q in rates.quantile([0, 0.25, 0.5, 0.75, 1]).to_numpy()]
    return ParticipantRates(n=len(rates), min=quartiles[0], q1=quartiles[1], median=quartiles[2], q3=quartiles[3],
                            max=quartiles[4], all_zero=int((rates == 0).sum()), all_one=int((rates == 1).sum()),
                            responses_median=float(frame.participant.value_counts().median()),
                            rates=tuple(float(r) for r in rates.to_numpy()), task=task.name, system=system)


def _mixed(task: Task, system: str, frame: pd.DataFrame, alpha: float) -> MixedModel:
    try:
        model = glmm.mixed_logit(frame)
    except stats.NotComputable as error:
        return MixedModel(task=task.name, method=glmm.MixedLogit.method, decision=f"not computed: {error}",
                          system=system)
    low, high = model.confidence_interval()
    odds_low, odds_high = model.odds_ratio_interval()
    return MixedModel(task=task.name, method=model.method, estimate=model.estimate, ci_low=low, ci_high=high,
                      pvalue=model.pvalue, logit_estimate=model.logit_estimate, logit_se=model.logit_se,
                      odds_ratio=model.odds_ratio, odds_ratio_ci=(odds_low, odds_high),
                      sd_participant=model.sd_participant, sd_stimulus=model.sd_stimulus,
                      icc_participant=model.icc_participant, icc_stimulus=model.icc_stimulus,
                      converged=model.converged, decision=GLMM_DESCRIPTIVE, system=system)


# Its Laplace fit estimates the SDs biased low (a participant SD of 0.37 for a true 0.5, 16 % of fits at exactly 0)
# and its Wald z test ran liberal (7.6–10 % at a nominal 5 %) in simulated crossed designs: so it decides nothing.
GLMM_DESCRIPTIVE = "descriptive only (not a test: its SDs run low and its Wald test liberal)"


def _power(task: Task, system: str, data: pd.DataFrame, headline: stats.ClusteredLogit, settings: Settings,
           family: Family) -> Power:
    alpha = family.alpha(settings.alpha)
    at = design_power(headline.logit_se, headline.df, settings.margin, alpha, task.equivalence)
    return Power(task=task.name, system=system, participants=int(data.participant.nunique()),
                 stimuli=int(data.pair.nunique()),
                 per_participant=_stimuli_per_participant(data), alpha=alpha,
                 headline=at.headline, equivalence=at.equivalence, minimum_detectable=at.minimum_detectable)


def _stimuli_per_participant(data: pd.DataFrame) -> float:
    """The median number of distinct stimuli a participant answered."""
    who, pair = pd.factorize(data.participant)[0], pd.factorize(data.pair)[0]
    pairs = pair.max() + 1
    return float(np.median(np.bincount(np.unique(who * pairs + pair) // pairs)))


RELAXED = ("exclusions relaxed (attention failures, participants flagged by the response-validity rules, "
           "participants who never finished, clips never fetched, interrupted, motion_seen, stalled and hidden "
           "trials kept)")


def _key(task: Task, system: str, systems: tuple[str, ...]) -> str:
    """The decision's key: the task alone with one system, else task:system."""
    return task.name if len(systems) == 1 else f"{task.name}:{system}"


def _sensitivity(frame: pd.DataFrame, settings: Settings, main: dict[str, Decision], systems: tuple[str, ...],
                 families: dict[str, Family]) -> tuple[Sensitivity, ...]:
    """The headline test again keeping everyone and every test trial (all but training and attention trials), the
    response-validity rules relaxed too; the positive control again on the same relaxed answers."""
    relaxed, _ = apply_exclusions(frame, relaxed=True, rules=settings.rules)
    control = positive_control(relaxed, settings.alpha)
    rows = []
    for task, system in ((t, s) for t in TESTED for s in systems):
        data = relaxed[(relaxed.task == task.name) & (relaxed.system == system)]
        if data.empty:
            continue
        fit, reason = system_tests(task, system, data, settings, cross_check=False)
        decision = _decision(task, fit, settings, system, families.get(task.name, Family()), control, reason)
        key = _key(task, system, systems)
        low, high = fit.headline.confidence_interval() if fit.headline else (None, None)
        rows.append(Sensitivity(task=task.name, system=system, analysis=RELAXED,
                                n_participants=int(data.participant.nunique()), n_responses=len(data),
                                estimate=fit.headline.estimate if fit.headline else None, ci_low=low, ci_high=high,
                                pvalue=fit.headline.pvalue if fit.headline else None, outcome=decision.outcome,
                                same_outcome=key in main and decision.outcome == main[key].outcome))
    return tuple(rows)


def _commit() -> str | None:
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                              text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None


def software() -> dict[str, str | None]:
    """The versions of Python, the packages and the commit the analysis runs on."""
    return dict(_software())


@functools.cache
def _software() -> tuple[tuple[str, str | None], ...]:
    """Read once per process (the code and packages a process runs do not change under it): a git call and the
    packages' metadata cost more than a small study's analysis."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in SOFTWARE:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    versions["commit"] = _commit()
    return tuple(versions.items())


def analyse(frame: pd.DataFrame, settings: Settings | None = None, participants: pd.DataFrame | None = None,
            mixed_models: bool = True, pool_systems: bool = False, analysed_at: datetime | None = None) -> Results:
    """Every number of the report. ``frame`` as ``data.parse`` returns it; ``participants`` participants.csv, for the
    flow; ``mixed_models`` False skips the GLMM (the slowest part); ``pool_systems`` adds, where there are several
    systems, each task's analysis pooled over them all (system ``all``, outside the Holm family of the systems).
    ``analysed_at``: when, for the report (timezone-aware). Raises AnalysisError when nobody is left."""
    settings = settings or Settings()
    frame, participants, test_runs, test_run_responses = without_test_runs(frame, participants)
    kept, exclusions = apply_exclusions(frame, rules=settings.rules, participants=participants)
    exclusions = replace(exclusions, test_runs=test_runs, test_run_responses=test_run_responses)
    flow = participant_flow(frame, exclusions, participants)
    tested_names = [task.name for task in TESTED]
    if not kept.task.isin(tested_names).any():
        uninformative = exclusions.one_sided_participants + exclusions.fast_participants
        raise AnalysisError(f"no test responses are left after the exclusions ({exclusions.responses} responses of "
                            f"{exclusions.participants} participants; {exclusions.failed_participants} participants "
                            f"failed an attention check, {uninformative} "
                            f"answered without information (one side, or too fast: the response-validity rules), "
                            f"{exclusions.incomplete_participants} never finished, "
                            f"{exclusions.unfetched} trials' clips were never fetched, "
                            f"{exclusions.interrupted} were interrupted, "
                            f"{exclusions.motion_seen} showed a motion met before, {exclusions.stalled} stalled and "
                            f"{exclusions.hidden} hidden too long, "
                            f"{exclusions.training} were training): nothing to analyse")
    tests: list[Test] = []
    rates: list[Rate] = []
    balance: list[Balance] = []
    side: list[Test] = []
    models: list[MixedModel] = []
    stimuli: dict[str, tuple[StimulusRate, ...]] = {}
    own_rates: dict[str, ParticipantRates] = {}
    decisions: dict[str, Decision] = {}
    fitted: dict[str, Decision] = {}  # the decisions of the tests computed, for the sensitivity analysis
    notes: list[str] = []
    tested = kept[kept.task.isin(tested_names)]
    systems = tuple(sorted(tested.system.unique()))
    control = positive_control(kept, settings.alpha)
    families: dict[str, Family] = {}
    uncomputed: dict[str, dict[str, stats.ClusteredLogit]] = {}  # per task, the systems whose headline was computed
    power: list[Power] = []
    several = len(systems) > 1
    if several and ALL in systems:
        raise AnalysisError(f"a system is named {ALL!r}, the name results.json gives rows pooled over every system: "
                            "rename it in the export's system column")
    for task in TESTED:
        task_data = kept[kept.task == task.name]
        in_export = set(frame.system[frame.task == task.name].unique()) | {ALL}
        answered = set(task_data.system.unique())
        subsets = {system: task_data if system == ALL else task_data[task_data.system == system]
                   for system in systems + ((ALL,) if several and pool_systems else ())
                   # e.g. ground truth, tested as a "system" in task 2 only
                   if not several or system in in_export}
        tried = {system: system_tests(task, system, data, settings) for system, data in subsets.items()
                 if not data.empty}
        fits = {system: fit for system, (fit, _) in tried.items()}
        reasons = {system: reason for system, (_, reason) in tried.items()}
        members = tuple(s for s in fits if s != ALL and reasons[s] is None)
        across_systems = Family(max(1, len(members)), named(task), members)
        families[task.name] = across_systems
        computed: dict[str, stats.ClusteredLogit] = {}
        uncomputed[task.name] = computed
        family: list[int] = []  # where in ``tests`` the speakers' headline tests are, for Holm
        for system, data in subsets.items():
            key = _key(task, system, systems)
            called = f"{named(task)}, system {system}" if several else named(task)
            if data.empty:
                decisions[key] = Decision(
                    task=task.name, hypothesis=task.hypothesis, outcome="not tested", decided_by="none",
                    sentences=("Not tested: no responses to this task are left after the exclusions.",),
                    system=system)
                continue
            fit, reason = fits[system], reasons[system]
            tests += fit.rows
            family_of = Family(1, named(task)) if system == ALL else across_systems
            decisions[key] = fitted[key] = _decision(task, fit, settings, system, family_of, control, reason)
            rates.append(_rate(task, None, system, data, fit.headline))
            balance.append(_balance(task, None, system, data))
            for speaker in sorted(data.speaker.unique()):
                subset = data[data.speaker == speaker]
                speaker_fit = _task_tests(task, speaker, system, subset, settings)
                if system != ALL and reason is None:
                    family += [len(tests) + k for k, row in enumerate(speaker_fit.rows)
                               if isinstance(row, HeadlineTest)]
                tests += speaker_fit.rows
                rates.append(_rate(task, speaker, system, subset, speaker_fit.headline))
                balance.append(_balance(task, speaker, system, subset))
                b = balance[-1]
                if b.effective_stimuli < FEW_EFFECTIVE_STIMULI and reason is None:
                    notes.append(f"{called}, speaker {speaker}: only {b.effective_stimuli:.1f} "
                                 f"effective stimuli ({b.stimuli} shown, {b.responses_min}–"
                                 f"{b.responses_max} responses each), fewer than in any design whose "
                                 "per-speaker error rate was checked by simulation: too few, or too unevenly "
                                 "allocated, to rely on the per-speaker test; read it as descriptive.")
            if mixed_models:
                models.append(_mixed(task, system, data, settings.alpha))
            if fit.headline is not None and reason is None and system != ALL:
                computed[system] = fit.headline
                power.append(_power(task, system, data, fit.headline, settings, family_of))
        across = "systems × speakers" if several else "speakers"
        headlines = [row for row in (tests[k] for k in family) if isinstance(row, HeadlineTest)]
        for k, row, adjusted in zip(family, headlines, stats.holm([row.pvalue for row in headlines])):
            tests[k] = replace(row, pvalue_holm=adjusted,
                               decision=_significance(adjusted, settings.alpha) + f" (Holm across {across})")
        if task_data.empty:
            continue
        system_of = task_data.groupby("pair").system.first()
        stimuli[task.name] = tuple(_stimulus_rate(row, system_of[row["pair"]])
                                   for row in stats.per_stimulus(task_data).to_dict(orient="records"))
        for system in sorted(answered):
            key = _key(task, system, systems)
            own_rates[key] = _participant_rates(task_data[task_data.system == system], task, system)
        # Which side is chosen is the participant's habit, not a system's: pooled over the systems.
        side.append(_side_bias(task, ALL if several else systems[0], task_data, settings.alpha))
    compared = compare(kept, systems, uncomputed, settings.alpha) if several else Compared()
    return Results(settings=settings, exclusions=exclusions, flow=flow, tests=tuple(tests), rates=tuple(rates),
                   side_bias=tuple(side), stimuli=stimuli, balance=tuple(balance), participants=own_rates,
                   mixed_models=tuple(models),
                   sensitivity=_sensitivity(frame, settings, fitted, systems, families),
                   decisions=decisions, notes=tuple(notes), software=software(), systems=systems,
                   comparisons=compared.comparisons, ranking=compared.ranking,
                   comparison_sentences=compared.sentences, positive_control=control, left_out=compared.left_out,
                   power=tuple(power), pairwise_families=compared.families,
                   analysed_at=analysed_at.astimezone(UTC).isoformat(timespec="seconds") if analysed_at else None)


def _stimulus_rate(row: dict, system: str) -> StimulusRate:
    return StimulusRate(pair=row["pair"], speaker=row["speaker"], fragment=row["fragment"], n=int(row["n"]),
                        rate=float(row["rate"]), wilson_low=float(row["wilson_low"]),
                        wilson_high=float(row["wilson_high"]), exact_low=float(row["exact_low"]),
                        exact_high=float(row["exact_high"]), pvalue=float(row["pvalue"]),
                        pvalue_holm=float(row["pvalue_holm"]), system=system)


@dataclass(frozen=True)
class Compared:
    """What ``compare`` finds: the pairs, the ranking, a sentence per pair, the systems left out (why, in a
    sentence) and, per task, the pairwise family in words."""

    comparisons: tuple[Comparison, ...] = ()
    ranking: tuple[Ranking, ...] = ()
    sentences: tuple[str, ...] = ()
    left_out: tuple[str, ...] = ()
    families: tuple[str, ...] = ()


def compare(kept: pd.DataFrame, systems: tuple[str, ...], computed: dict[str, dict[str, stats.ClusteredLogit]],
            alpha: float) -> "Compared":
    """Per task, each pair of the tested systems (``computed``: their headline tests, by ``untested``'s rule), in a
    model of those two systems' answers only (their own clusters and df), Bonferroni across the pairs; a system not
    tested is left out with its reason."""
    families: list[str] = []
    comparisons: list[Comparison] = []
    ranking: list[Ranking] = []
    sentences: list[str] = []
    left_out: list[str] = []
    for task in TESTED:
        data = kept[kept.task == task.name]
        answered = set(data.system.unique())
        present = [name for name in systems if name in answered]
        fits = computed.get(task.name, {})
        for name in present:
            if name not in fits:
                left_out.append(f"{named(task)}: system {name} is not tested (see its decision), so it is left out "
                                "of the comparisons, their family and the ranking.")
        testable = [name for name in present if name in fits]
        pairs = [(a, b) for k, a in enumerate(testable) for b in testable[k + 1:]]
        if not pairs:
            continue
        families.append(f"{named(task)}: the {len(pairs)} pair{'s' if len(pairs) > 1 else ''} of the tested systems "
                        f"({', '.join(testable)})" + (", Bonferroni" if len(pairs) > 1 else ""))
        level = 1 - alpha / len(pairs)
        these = []
        for a, b in pairs:
            both = data[data.system.isin([a, b])]
            try:
                model = stats.system_model(both)
            except stats.NotComputable as error:
                left_out.append(f"{named(task)}: {a} and {b} could not be compared: {error}.")
                continue
            d = model.difference(a, b, level)
            if d.estimate < 0:
                d = model.difference(b, a, level)
            adjusted = min(1.0, len(pairs) * d.pvalue)
            significant = adjusted < alpha
            these.append(Comparison(task=task.name, first=d.first, second=d.second,
                                    method=stats.SystemModel.method, difference=d.estimate, ci_level=level,
                                    ci_low=d.interval.low, ci_high=d.interval.high, log_odds_ratio=d.log_odds_ratio,
                                    se=d.se, df=d.df, pvalue=d.pvalue, pvalue_adjusted=adjusted,
                                    significant=significant, variance_note=d.variance_note))
            detail = (f"{_level(level)} CI {100 * d.interval.low:+.1f} to {100 * d.interval.high:+.1f} pp"
                      + (f", Bonferroni across {len(pairs)} pairs" if len(pairs) > 1 else "")
                      + f"; p = {d.pvalue:.3g}" + (f", adjusted p = {adjusted:.3g}" if len(pairs) > 1 else "")
                      + f", {d.df:.1f} df")
            gap = f"{d.first} is {task.measured} {100 * d.estimate:.1f} percentage points more often than {d.second}"
            if significant:
                sentences.append(f"{named(task)}: {gap} ({detail}).")
            else:
                sentences.append(f"{named(task)}: the data do not show a difference between {d.first} and "
                                 f"{d.second} in how often each is {task.measured}: {gap} in these data, but the "
                                 f"interval includes 0 ({detail}).")
        comparisons += these
        order = sorted(testable, key=lambda name: -fits[name].estimate)
        for rank, name in enumerate(order, 1):
            low, high = fits[name].confidence_interval()
            above = [c.second for c in these if c.significant and c.first == name]
            ranking.append(Ranking(task=task.name, rank=rank, system=name, estimate=fits[name].estimate,
                                   ci_low=low, ci_high=high, n_responses=int((data.system == name).sum()),
                                   significantly_above=tuple(sorted(above))))
    return Compared(tuple(comparisons), tuple(ranking), tuple(sentences), tuple(left_out), tuple(families))



def _side_bias(task: Task, system: str, data: pd.DataFrame, alpha: float) -> Test:
    left = data.assign(left=data.chose_left.astype(int))
    common = _tested(task, None, system, data)
    method = "side bias: chose left vs 0.5, two-way cluster-robust"
    try:
        bias = stats.clustered_logit(left, outcome="left", side_covariate=None)
    except stats.NotComputable as error:
        share = float(left.left.mean())
        if share in (0.0, 1.0):
            reason = f"every response chose the {'left' if share else 'right'} option, a total side bias"
        else:
            reason = str(error)
        return Test(method=method, estimate=share, ci_low=None, ci_high=None, pvalue=None,
                    decision=f"not tested: {reason}", **common)
    low, high = bias.confidence_interval()
    return Test(method=method, estimate=bias.estimate, ci_low=low, ci_high=high, pvalue=bias.pvalue,
                decision=_significance(bias.pvalue, alpha), **common)
