"""The whole analysis of one export, as numbers and decisions (no files): ``analyse(frame, settings) -> Results``.

Every row is a small frozen dataclass with documented attributes, to the end: the report reads them, and
``Results.to_dict()`` turns them into results.json's objects once, at the edge.
"""
import math
import platform
import subprocess
from dataclasses import dataclass, field, fields, is_dataclass, replace
from importlib import metadata
from pathlib import Path
from typing import Any, TypedDict

import numpy as np
import pandas as pd

from stimuli.tasks import TESTED, Task

from . import glmm, stats
from .data import AnalysisError, Exclusions, Flow, apply_exclusions, participant_flow
from .settings import Settings

ALL = "all"  # the system of a row pooled over every system
# The smallest design whose per-speaker error rate was checked by simulation: 60 participants, 8 stimuli per speaker,
# 3 per participant, skewed: 5.7-8 effective stimuli, 5.2 % false positives per test, 6 % family-wise after Holm.
FEW_EFFECTIVE_STIMULI = 6
SOFTWARE = ("numpy", "scipy", "pandas", "statsmodels", "matplotlib", "markdown")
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
    """One pair of systems in one task: first's rate − second's, its test and Holm across the task's pairs."""

    task: str
    first: str
    second: str
    method: str
    difference: float
    ci_low: float
    ci_high: float
    log_odds_ratio: float
    se: float
    df: float
    pvalue: float
    pvalue_holm: float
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
    """Each participant's own rate, per task name."""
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

    def to_dict(self) -> dict[str, object]:
        """results.json: a JSON-ready dict in which a number that could not be computed is None, never NaN."""
        data = {"alpha": self.settings.alpha, "margin": self.settings.margin,
                "margin_justification": self.settings.margin_note, "margin_source": self.settings.margin_source,
                "exclusions": self.exclusions, "participant_flow": self.flow, "tests": self.tests,
                "rates": self.rates, "side_bias": self.side_bias, "stimuli": self.stimuli, "balance": self.balance,
                "participants": self.participants, "mixed_models": self.mixed_models,
                "sensitivity": self.sensitivity, "decisions": self.decisions, "notes": self.notes,
                "software": self.software, "systems": self.systems, "comparisons": self.comparisons,
                "ranking": self.ranking, "comparison_sentences": self.comparison_sentences}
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


def _task_tests(task: Task, speaker: str | None, system: str, frame: pd.DataFrame, settings: Settings) -> _TaskFit:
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
    try:
        components = stats.variance_components(frame)
        low, high = components.confidence_interval()
        rows.append(ComponentsTest(method=components.method, estimate=components.estimate, ci_low=low, ci_high=high,
                                   pvalue=components.pvalue, decision=_significance(components.pvalue, alpha),
                                   df=components.df, sd_participant=components.sd_participant,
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


def _percent(x: float) -> str:
    return f"{100 * x:.1f}%"


def _summary(headline: stats.ClusteredLogit) -> str:
    low, high = headline.confidence_interval()
    return f"{_percent(headline.estimate)} (95% CI {_percent(low)}–{_percent(high)}, p = {headline.pvalue:.3g})"


def _decide_equivalence(task: Task, fit: _TaskFit, settings: Settings) -> tuple[str, str]:
    """(outcome, sentence) of a task whose claim is "indistinguishable within the margin": the headline test and
    TOST together."""
    headline, tost = fit.headline, fit.tost
    assert headline is not None and tost is not None
    margin, alpha = settings.margin, settings.alpha
    bounds = f"{_percent(0.5 - margin)}–{_percent(0.5 + margin)}"
    low, high = tost.confidence_interval(tost.level)
    interval = f"the {100 * tost.level:.0f}% CI {_percent(low)}–{_percent(high)}"
    significant = headline.pvalue < alpha
    tost_p = f"TOST p = {tost.pvalue:.3g}"
    size = ""
    if tost.outcome == stats.EQUIVALENT:
        situation = "within_margin" if significant else "equivalent"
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
        estimate=f"{task.estimated} {_summary(headline)}", margin=f"{margin:g}", interval=interval, bounds=bounds,
        tost=tost_p, size=size, direction=task.less_often if headline.estimate < 0.5 else task.more_often)
    return verdict.outcome, sentence


def _decide_superiority(task: Task, fit: _TaskFit, settings: Settings) -> tuple[str, str]:
    """(outcome, sentence) of a task whose claim is a rate different from 50%: the headline test."""
    headline = fit.headline
    assert headline is not None
    if headline.pvalue < settings.alpha and headline.estimate > 0.5:
        verdict, direction = task.verdict("higher"), task.more_often
    elif headline.pvalue < settings.alpha:
        verdict, direction = task.verdict("lower"), task.less_often
    else:
        verdict, direction = task.verdict("not_different"), ""
    return verdict.outcome, verdict.sentence.format(estimate=f"{task.estimated} {_summary(headline)}",
                                                    direction=direction)


def _decision(task: Task, fit: _TaskFit, settings: Settings, system: str | None = None) -> Decision:
    if fit.headline is None:
        return Decision(task=task.name, hypothesis=task.hypothesis, outcome="not tested", decided_by="none",
                        sentences=(f"Not tested: {fit.reason}.",), system=system)
    if task.equivalence:
        outcome, sentence = _decide_equivalence(task, fit, settings)
        decided_by = "the headline test (two-way cluster-robust logistic) and TOST"
    else:
        outcome, sentence = _decide_superiority(task, fit, settings)
        decided_by = "the headline test (two-way cluster-robust logistic)"
    extra = []
    alpha, headline, components = settings.alpha, fit.headline, fit.components
    if headline.variance_note:
        extra.append(f"For this test {headline.variance_note}.")
    if components is not None and (headline.pvalue < alpha) != (components.pvalue < alpha):
        extra.append(f"The two-way cluster-robust test and the variance-components estimate disagree "
                     f"(p = {headline.pvalue:.3g} vs {components.pvalue:.3g}): treat the result as borderline.")
    pooled = fit.pooled.pvalue
    assert pooled is not None
    if (pooled < alpha) != (headline.pvalue < alpha):
        extra.append(f"The paper's pooled binomial test, which assumes every response independent, gives "
                     f"p = {pooled:.3g}; it ignores that answers to one stimulus, and by one "
                     f"participant, are correlated.")
    return Decision(task=task.name, hypothesis=task.hypothesis, outcome=outcome, decided_by=decided_by,
                    sentences=(sentence, *extra), system=system)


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


def _participant_rates(frame: pd.DataFrame) -> ParticipantRates:
    rates = stats.participant_rates(frame)
    quartiles = [float(q) for q in rates.quantile([0, 0.25, 0.5, 0.75, 1]).to_numpy()]
    return ParticipantRates(n=len(rates), min=quartiles[0], q1=quartiles[1], median=quartiles[2], q3=quartiles[3],
                            max=quartiles[4], all_zero=int((rates == 0).sum()), all_one=int((rates == 1).sum()),
                            responses_median=float(frame.participant.value_counts().median()),
                            rates=tuple(float(r) for r in rates.to_numpy()))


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
                      converged=model.converged, decision=_significance(model.pvalue, alpha), system=system)


RELAXED = ("exclusions relaxed (attention failures, participants who never finished, clips never fetched, "
           "interrupted, stalled and hidden trials kept)")


def _key(task: Task, system: str, systems: tuple[str, ...]) -> str:
    """The decision's key: the task alone with one system, else task:system."""
    return task.name if len(systems) == 1 else f"{task.name}:{system}"


def _sensitivity(frame: pd.DataFrame, settings: Settings, main: dict[str, Decision], systems: tuple[str, ...]
                 ) -> tuple[Sensitivity, ...]:
    """The headline test again keeping everyone and every test trial (all but training and attention trials)."""
    relaxed, _ = apply_exclusions(frame, relaxed=True, rules=settings.rules)
    rows = []
    for task, system in ((t, s) for t in TESTED for s in systems):
        data = relaxed[(relaxed.task == task.name) & (relaxed.system == system)]
        if data.empty:
            continue
        fit = _task_tests(task, None, system, data, settings)
        decision = _decision(task, fit, settings)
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
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in SOFTWARE:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    versions["commit"] = _commit()
    return versions


def analyse(frame: pd.DataFrame, settings: Settings | None = None, participants: pd.DataFrame | None = None,
            mixed_models: bool = True, pool_systems: bool = False) -> Results:
    """Every number of the report. ``frame`` as ``data.parse`` returns it; ``participants`` participants.csv, for the
    flow; ``mixed_models`` False skips the GLMM (the slowest part); ``pool_systems`` adds, where there are several
    systems, each task's analysis pooled over them all (system ``all``, outside the Holm family of the systems).
    Raises AnalysisError when nobody is left."""
    settings = settings or Settings()
    kept, exclusions = apply_exclusions(frame, rules=settings.rules, participants=participants)
    flow = participant_flow(frame, exclusions, participants)
    tested_names = [task.name for task in TESTED]
    if not kept.task.isin(tested_names).any():
        raise AnalysisError(f"no test responses are left after the exclusions ({exclusions.responses} responses of "
                            f"{exclusions.participants} participants; {exclusions.failed_participants} participants "
                            f"failed an attention check, {exclusions.incomplete_participants} never finished, "
                            f"{exclusions.unfetched} trials' clips were never fetched, "
                            f"{exclusions.interrupted} were interrupted, {exclusions.stalled} stalled and "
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
    several = len(systems) > 1
    if several and ALL in systems:
        raise AnalysisError(f"a system is named {ALL!r}, the name results.json gives rows pooled over every system: "
                            "rename it in the export's system column")
    for task in TESTED:
        task_data = kept[kept.task == task.name]
        in_export = set(frame.system[frame.task == task.name]) | {ALL}
        family: list[int] = []  # where in ``tests`` the speakers' headline tests are, for Holm
        for system in systems + ((ALL,) if several and pool_systems else ()):
            if several and system not in in_export:
                continue  # e.g. ground truth, tested as a "system" in task 2 only
            key = _key(task, system, systems)
            data = task_data if system == ALL else task_data[task_data.system == system]
            called = f"{named(task)}, system {system}" if several else named(task)
            if data.empty:
                decisions[key] = Decision(
                    task=task.name, hypothesis=task.hypothesis, outcome="not tested", decided_by="none",
                    sentences=("Not tested: no responses to this task are left after the exclusions.",),
                    system=system)
                continue
            fit = _task_tests(task, None, system, data, settings)
            tests += fit.rows
            decisions[key] = fitted[key] = _decision(task, fit, settings, system)
            rates.append(_rate(task, None, system, data, fit.headline))
            balance.append(_balance(task, None, system, data))
            for speaker in sorted(data.speaker.unique()):
                subset = data[data.speaker == speaker]
                speaker_fit = _task_tests(task, speaker, system, subset, settings)
                if system != ALL:
                    family += [len(tests) + k for k, row in enumerate(speaker_fit.rows)
                               if isinstance(row, HeadlineTest)]
                tests += speaker_fit.rows
                rates.append(_rate(task, speaker, system, subset, speaker_fit.headline))
                balance.append(_balance(task, speaker, system, subset))
                b = balance[-1]
                if b.effective_stimuli < FEW_EFFECTIVE_STIMULI:
                    notes.append(f"{called}, speaker {speaker}: only {b.effective_stimuli:.1f} "
                                 f"effective stimuli ({b.stimuli} shown, {b.responses_min}–"
                                 f"{b.responses_max} responses each), fewer than in any design whose "
                                 "per-speaker error rate was checked by simulation: too few, or too unevenly "
                                 "allocated, to rely on the per-speaker test; read it as descriptive.")
            if mixed_models:
                mixed = _mixed(task, system, data, settings.alpha)
                models.append(mixed)
                if fit.headline and mixed.pvalue is not None and \
                        (mixed.pvalue < settings.alpha) != (fit.headline.pvalue < settings.alpha):
                    notes.append(f"{called}: the crossed random-effects model (sensitivity analysis) is "
                                 f"{mixed.decision} (p = {mixed.pvalue:.3g}) where the headline test is "
                                 f"{_significance(fit.headline.pvalue, settings.alpha)} "
                                 f"(p = {fit.headline.pvalue:.3g}).")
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
        own_rates[task.name] = _participant_rates(task_data)
        # Which side is chosen is the participant's habit, not a system's: pooled over the systems.
        side.append(_side_bias(task, ALL if several else systems[0], task_data, settings.alpha))
    comparisons, ranking, sentences = _compare(kept, systems, settings.alpha) if several else ((), (), ())
    return Results(settings=settings, exclusions=exclusions, flow=flow, tests=tuple(tests), rates=tuple(rates),
                   side_bias=tuple(side), stimuli=stimuli, balance=tuple(balance), participants=own_rates,
                   mixed_models=tuple(models), sensitivity=_sensitivity(frame, settings, fitted, systems),
                   decisions=decisions, notes=tuple(notes), software=software(), systems=systems,
                   comparisons=comparisons, ranking=ranking, comparison_sentences=sentences)


def _stimulus_rate(row: dict, system: str) -> StimulusRate:
    return StimulusRate(pair=row["pair"], speaker=row["speaker"], fragment=row["fragment"], n=int(row["n"]),
                        rate=float(row["rate"]), wilson_low=float(row["wilson_low"]),
                        wilson_high=float(row["wilson_high"]), exact_low=float(row["exact_low"]),
                        exact_high=float(row["exact_high"]), pvalue=float(row["pvalue"]),
                        pvalue_holm=float(row["pvalue_holm"]), system=system)


def _compare(kept: pd.DataFrame, systems: tuple[str, ...], alpha: float
             ) -> tuple[tuple[Comparison, ...], tuple[Ranking, ...], tuple[str, ...]]:
    """(pairwise comparisons, ranking, sentences): per task, every pair of systems in one model, Holm across pairs."""
    comparisons: list[Comparison] = []
    ranking: list[Ranking] = []
    sentences: list[str] = []
    for task in TESTED:
        data = kept[kept.task == task.name]
        try:
            model = stats.system_model(data)
        except stats.NotComputable as error:
            sentences.append(f"{named(task)}: the systems could not be compared: {error}.")
            continue
        pairs = [(a, b) for k, a in enumerate(model.systems) for b in model.systems[k + 1:]]
        differences = [model.difference(a, b) for a, b in pairs]
        adjusted = stats.holm([d.pvalue for d in differences])
        these = []
        for d, holm in zip(differences, adjusted):
            significant = holm < alpha
            these.append(Comparison(task=task.name, first=d.first, second=d.second, method=model.method,
                                    difference=d.estimate, ci_low=d.interval.low, ci_high=d.interval.high,
                                    log_odds_ratio=d.log_odds_ratio, se=d.se, df=d.df, pvalue=d.pvalue,
                                    pvalue_holm=holm, significant=significant, variance_note=model.variance_note))
            higher, lower = (d.first, d.second) if d.estimate > 0 else (d.second, d.first)
            detail = (f"{d.first} − {d.second} = {100 * d.estimate:+.1f} percentage points, unadjusted 95% CI "
                      f"{100 * d.interval.low:+.1f} to {100 * d.interval.high:+.1f}, Holm p = {holm:.3g}")
            if significant:
                sentences.append(f"{named(task)}: {higher} {task.compared} {lower} ({detail}).")
            else:
                sentences.append(f"{named(task)}: the data do not show a difference between {d.first} and "
                                 f"{d.second} in how often each is {task.measured} ({detail}).")
        comparisons += these
        order = sorted(model.systems, key=lambda name: -model.rate(name)[0])
        for rank, name in enumerate(order, 1):
            rate, interval = model.rate(name)
            above = [c.second if c.first == name else c.first for c in these
                     if c.significant and ((c.first == name) == (c.difference > 0)) and name in (c.first, c.second)]
            ranking.append(Ranking(task=task.name, rank=rank, system=name, estimate=rate, ci_low=interval.low,
                                   ci_high=interval.high, n_responses=int((data.system == name).sum()),
                                   significantly_above=tuple(sorted(above))))
    return tuple(comparisons), tuple(ranking), tuple(sentences)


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
