"""The whole analysis of one export, as numbers and decisions (no files): ``analyse(frame, settings) -> Results``."""
import math
import platform
import subprocess
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from . import glmm, stats
from .data import AnalysisError, Exclusions, Flow, apply_exclusions, participant_flow
from .settings import Settings

TASKS = ("turing", "match")
ALL = "all"  # the system of a row pooled over every system
TASK_NAMES = {"turing": "task 1 (generated taken for real)", "match": "task 2 (matched motion chosen)"}
HYPOTHESES = {"turing": "generated motion cannot be told from real motion",
              "match": "the generated motion fits the speech it was made for"}
# The smallest design whose per-speaker error rate was checked by simulation: 60 participants, 8 stimuli per speaker,
# 3 per participant, skewed: 5.7-8 effective stimuli, 5.2 % false positives per test, 6 % family-wise after Holm.
FEW_EFFECTIVE_STIMULI = 6
SOFTWARE = ("numpy", "scipy", "pandas", "statsmodels", "matplotlib", "markdown")


@dataclass(frozen=True)
class Decision:
    """One hypothesis's decision: ``outcome`` a short code, ``decided_by`` the test(s), ``sentences`` to quote."""

    task: str
    hypothesis: str
    outcome: str
    decided_by: str
    sentences: tuple[str, ...]
    system: str | None = None


@dataclass(frozen=True)
class Results:
    settings: Settings
    exclusions: Exclusions
    flow: Flow
    tests: list[dict]
    rates: list[dict]
    side_bias: list[dict]
    stimuli: dict[str, list[dict]]
    balance: list[dict]
    participants: dict[str, dict]
    mixed_models: list[dict]
    sensitivity: list[dict]
    decisions: dict[str, Decision]
    notes: list[str]
    software: dict[str, str | None] = field(default_factory=dict)
    systems: list[str] = field(default_factory=list)
    comparisons: list[dict] = field(default_factory=list)
    """Each pair of systems per task: the rate difference, its test and Holm across the pairs."""
    ranking: list[dict] = field(default_factory=list)
    """Per task, the systems from the highest rate down, with intervals from the comparison model."""
    comparison_sentences: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict in which a number that could not be computed is None, never NaN."""
        data = {"alpha": self.settings.alpha, "margin": self.settings.margin,
                "margin_justification": self.settings.margin_note, "margin_source": self.settings.margin_source,
                "exclusions": asdict(self.exclusions), "participant_flow": asdict(self.flow), "tests": self.tests,
                "rates": self.rates, "side_bias": self.side_bias, "stimuli": self.stimuli, "balance": self.balance,
                "participants": self.participants, "mixed_models": self.mixed_models,
                "sensitivity": self.sensitivity,
                "decisions": {key: asdict(d) for key, d in self.decisions.items()}, "notes": self.notes,
                "software": self.software, "systems": self.systems, "comparisons": self.comparisons,
                "ranking": self.ranking, "comparison_sentences": self.comparison_sentences}
        return {key: _finite(value) for key, value in data.items()}


def _finite(value: object) -> object:
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    return value


def _row(task: str, speaker: str | None, method: str, estimate: float | None, ci: tuple, pvalue: float | None,
         frame: pd.DataFrame, decision: str = "", **extra: object) -> dict:
    """One test's row; ``speaker`` None is every speaker pooled."""
    return {"task": task, "speaker": speaker, "method": method, "estimate": estimate, "ci_low": ci[0],
            "ci_high": ci[1], "pvalue": pvalue, "n_responses": len(frame),
            "n_participants": int(frame.participant.nunique()), "n_stimuli": int(frame.pair.nunique()),
            "decision": decision, **extra}


def _significance(pvalue: float, alpha: float) -> str:
    return "significant" if pvalue < alpha else "not significant"


@dataclass(frozen=True)
class _TaskFit:
    rows: list
    headline: stats.ClusteredLogit | None
    components: stats.VarianceComponents | None
    tost: stats.Equivalence | None
    reason: str | None


def _task_tests(task: str, speaker: str | None, frame: pd.DataFrame, settings: Settings) -> _TaskFit:
    alpha, margin = settings.alpha, settings.margin
    rows = []
    pooled = stats.pooled_binomial(frame.outcome)
    rows.append(_row(task, speaker, pooled.method, pooled.estimate, pooled.confidence_interval(), pooled.pvalue,
                     frame, _significance(pooled.pvalue, alpha),
                     wilson=list(pooled.confidence_interval(method="wilson"))))
    try:
        headline = stats.clustered_logit(frame)
    except stats.NotComputable as error:
        rows.append(_row(task, speaker, stats.ClusteredLogit.method, pooled.estimate, (None, None), None, frame,
                         f"not computed: {error}", headline=True))
        return _TaskFit(rows, None, None, None, str(error))
    odds = headline.odds_ratio_interval()
    rows.append(_row(task, speaker, headline.method, headline.estimate, headline.confidence_interval(),
                     headline.pvalue, frame, _significance(headline.pvalue, alpha), df=headline.df,
                     side_effect_logit=headline.side_effect, side_pvalue=headline.side_pvalue, headline=True,
                     odds_ratio=headline.odds_ratio, odds_ratio_ci=list(odds), variance_note=headline.variance_note))
    components = None
    try:
        components = stats.variance_components(frame)
        rows.append(_row(task, speaker, components.method, components.estimate, components.confidence_interval(),
                         components.pvalue, frame, _significance(components.pvalue, alpha), df=components.df,
                         sd_participant=components.sd_participant, sd_stimulus=components.sd_stimulus))
    except stats.NotComputable as error:
        rows.append(_row(task, speaker, stats.VarianceComponents.method, None, (None, None), None, frame,
                         f"not computed: {error}"))
    tost = None
    if task == "turing":
        tost = stats.equivalence(headline, margin, alpha)
        rows.append(_row(task, speaker, tost.method, tost.estimate, tost.confidence_interval(tost.level), tost.pvalue,
                         frame, f"{tost.outcome} (±{margin:g})", margin=margin, ci_level=tost.level))
    return _TaskFit(rows, headline, components, tost, None)


def _percent(x: float) -> str:
    return f"{100 * x:.1f}%"


def _summary(headline: stats.ClusteredLogit) -> str:
    low, high = headline.confidence_interval()
    return f"{_percent(headline.estimate)} (95% CI {_percent(low)}–{_percent(high)}, p = {headline.pvalue:.3g})"


def _decide_turing(fit: _TaskFit, settings: Settings) -> Decision:
    headline, tost = fit.headline, fit.tost
    assert headline is not None and tost is not None
    margin, alpha = settings.margin, settings.alpha
    bounds = f"{_percent(0.5 - margin)}–{_percent(0.5 + margin)}"
    low, high = tost.confidence_interval(tost.level)
    interval = f"the {100 * tost.level:.0f}% CI {_percent(low)}–{_percent(high)}"
    significant = headline.pvalue < alpha
    direction = "less often than the real motion" if headline.estimate < 0.5 else \
        "more often than the real motion (judged more real than the real one)"
    taken = f"the generated motion was taken for real {_summary(headline)}"
    tost_p = f"TOST p = {tost.pvalue:.3g}"
    decided_by = "the headline test (two-way cluster-robust logistic) and TOST"
    if tost.outcome == stats.EQUIVALENT and not significant:
        outcome = "indistinguishable"
        text = (f"Generated motion is indistinguishable from real motion within ±{margin:g}: {taken}, not different "
                f"from 50% (headline test), and {interval} lies inside {bounds} ({tost_p}).")
    elif tost.outcome == stats.EQUIVALENT:
        outcome = "different but within the margin"
        text = (f"Participants told the motions apart, but by less than the margin: {taken}, {direction}; that is "
                f"different from 50% (headline test), but within ±{margin:g}: {interval} lies inside {bounds} "
                f"({tost_p}).")
    elif significant:
        outcome = "told apart"
        if tost.outcome == stats.NOT_EQUIVALENT:
            size = f"by more than the margin: {interval} lies wholly outside {bounds} (not equivalent, {tost_p})"
        else:
            size = (f"whether by more than ±{margin:g} the data cannot tell: {interval} reaches beyond {bounds} "
                    f"({tost_p})")
        text = f"Participants told generated from real motion apart: {taken}, {direction} (headline test); {size}."
    else:
        outcome = "cannot tell"
        text = (f"The data show no significant difference between generated and real motion: {taken} (headline "
                f"test); but they cannot tell whether generated motion is indistinguishable within ±{margin:g}: "
                f"{interval} reaches beyond {bounds} ({tost_p}). Not significant is not the same as indistinguishable.")
    return Decision("turing", HYPOTHESES["turing"], outcome, decided_by, (text,))


def _decide_match(fit: _TaskFit, settings: Settings) -> Decision:
    headline = fit.headline
    assert headline is not None
    decided_by = "the headline test (two-way cluster-robust logistic)"
    chosen = f"participants chose the motion made for the speech they heard {_summary(headline)}"
    if headline.pvalue < settings.alpha and headline.estimate > 0.5:
        outcome = "fits"
        text = f"The generated motion fits its speech: {chosen}, more often than the mismatched motion (headline test)."
    elif headline.pvalue < settings.alpha:
        outcome = "mismatched preferred"
        text = (f"Participants preferred the mismatched motion: {chosen}, less often than the motion made for "
                f"another fragment (headline test), the opposite of fitting its speech.")
    else:
        outcome = "not shown"
        text = (f"The data do not show that the generated motion fits its speech: {chosen}, not significantly "
                f"different from 50% (headline test).")
    return Decision("match", HYPOTHESES["match"], outcome, decided_by, (text,))


def _decision(task: str, fit: _TaskFit, settings: Settings) -> Decision:
    if fit.headline is None:
        return Decision(task, HYPOTHESES[task], "not tested", "none",
                        (f"Not tested: {fit.reason}.",))
    decision = _decide_turing(fit, settings) if task == "turing" else _decide_match(fit, settings)
    extra = []
    alpha, headline, components = settings.alpha, fit.headline, fit.components
    if headline.variance_note:
        extra.append(f"For this test {headline.variance_note}.")
    if components is not None and (headline.pvalue < alpha) != (components.pvalue < alpha):
        extra.append(f"The two-way cluster-robust test and the variance-components estimate disagree "
                     f"(p = {headline.pvalue:.3g} vs {components.pvalue:.3g}): treat the result as borderline.")
    pooled = fit.rows[0]
    if (pooled["pvalue"] < alpha) != (headline.pvalue < alpha):
        extra.append(f"The paper's pooled binomial test, which assumes every response independent, gives "
                     f"p = {pooled['pvalue']:.3g}; it ignores that answers to one stimulus, and by one "
                     f"participant, are correlated.")
    return Decision(task, decision.hypothesis, decision.outcome, decision.decided_by,
                    decision.sentences + tuple(extra))


def _rate(task: str, speaker: str | None, frame: pd.DataFrame, headline: stats.ClusteredLogit | None) -> dict:
    ci = headline.confidence_interval() if headline else (None, None)
    return {"task": task, "speaker": speaker, "rate": float(frame.outcome.mean()),
            "estimate": headline.estimate if headline else None, "ci_low": ci[0], "ci_high": ci[1],
            "spread_participants": stats.participant_spread(frame), "n_responses": len(frame),
            "n_participants": int(frame.participant.nunique())}


def _balance(task: str, speaker: str | None, frame: pd.DataFrame) -> dict:
    b = stats.balance(frame)
    return {"task": task, "speaker": speaker, "stimuli": b.stimuli, "responses_min": b.responses_min,
            "responses_max": b.responses_max, "effective_stimuli": b.effective_stimuli,
            "stimulus_ratio": b.stimulus_ratio, "participants": b.participants,
            "effective_participants": b.effective_participants}


def _participants(frame: pd.DataFrame) -> dict:
    rates = stats.participant_rates(frame)
    quartiles = rates.quantile([0, 0.25, 0.5, 0.75, 1]).to_numpy()
    return {"n": len(rates), "min": quartiles[0], "q1": quartiles[1], "median": quartiles[2], "q3": quartiles[3],
            "max": quartiles[4], "all_zero": int((rates == 0).sum()), "all_one": int((rates == 1).sum()),
            "responses_median": float(frame.participant.value_counts().median()),
            "rates": [float(r) for r in rates.to_numpy()]}


def _mixed(task: str, frame: pd.DataFrame, alpha: float) -> dict:
    try:
        model = glmm.mixed_logit(frame)
    except stats.NotComputable as error:
        return {"task": task, "method": glmm.MixedLogit.method, "decision": f"not computed: {error}"}
    low, high = model.confidence_interval()
    return {"task": task, "method": model.method, "estimate": model.estimate, "ci_low": low, "ci_high": high,
            "pvalue": model.pvalue, "logit_estimate": model.logit_estimate, "logit_se": model.logit_se,
            "odds_ratio": model.odds_ratio, "odds_ratio_ci": list(model.odds_ratio_interval()),
            "sd_participant": model.sd_participant, "sd_stimulus": model.sd_stimulus,
            "icc_participant": model.icc_participant, "icc_stimulus": model.icc_stimulus,
            "converged": model.converged, "decision": _significance(model.pvalue, alpha)}


RELAXED = ("exclusions relaxed (attention failures, participants who never finished, clips never fetched, "
           "interrupted, stalled and hidden trials kept)")


def _key(task: str, system: str, systems: list[str]) -> str:
    """The decision's key: the task alone with one system (as before there were several), else task:system."""
    return task if len(systems) == 1 else f"{task}:{system}"


def _sensitivity(frame: pd.DataFrame, settings: Settings, main: dict[str, _TaskFit], systems: list[str]
                 ) -> list[dict]:
    """The headline test again keeping everyone and every test trial (all but training and attention trials)."""
    relaxed, exclusions = apply_exclusions(frame, relaxed=True, rules=settings.rules)
    rows = []
    for task, system in ((t, s) for t in TASKS for s in systems):
        data = relaxed[(relaxed.task == task) & (relaxed.system == system)]
        if data.empty:
            continue
        fit = _task_tests(task, None, data, settings)
        decision = _decision(task, fit, settings)
        key = _key(task, system, systems)
        rows.append({"task": task, "system": system, "analysis": RELAXED,
                     "n_participants": int(data.participant.nunique()), "n_responses": len(data),
                     "estimate": fit.headline.estimate if fit.headline else None,
                     "ci_low": fit.headline.confidence_interval()[0] if fit.headline else None,
                     "ci_high": fit.headline.confidence_interval()[1] if fit.headline else None,
                     "pvalue": fit.headline.pvalue if fit.headline else None, "outcome": decision.outcome,
                     "same_outcome": key in main
                     and decision.outcome == _decision(task, main[key], settings).outcome})
    return rows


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
    if not kept.task.isin(TASKS).any():
        raise AnalysisError(f"no test responses are left after the exclusions ({exclusions.responses} responses of "
                            f"{exclusions.participants} participants; {exclusions.failed_participants} participants "
                            f"failed an attention check, {exclusions.incomplete_participants} never finished, "
                            f"{exclusions.unfetched} trials' clips were never fetched, "
                            f"{exclusions.interrupted} were interrupted, {exclusions.stalled} stalled and "
                            f"{exclusions.hidden} hidden too long, "
                            f"{exclusions.training} were training): nothing to analyse")
    tests: list[dict] = []
    rates, stimuli, side, balance, accuracy, models = [], {}, [], [], {}, []
    decisions: dict[str, Decision] = {}
    fits: dict[str, _TaskFit] = {}
    notes: list[str] = []
    tested = kept[kept.task.isin(TASKS)]
    systems = sorted(tested.system.unique())
    several = len(systems) > 1
    if several and ALL in systems:
        raise AnalysisError(f"a system is named {ALL!r}, the name results.json gives rows pooled over every system: "
                            "rename it in the export's system column")
    for task in TASKS:
        task_data = kept[kept.task == task]
        in_export = set(frame.system[frame.task == task]) | {ALL}
        speaker_rows = []
        for system in systems + ([ALL] if several and pool_systems else []):
            if several and system not in in_export:
                continue  # e.g. ground truth, tested as a "system" in task 2 only
            key = _key(task, system, systems)
            data = task_data if system == ALL else task_data[task_data.system == system]
            called = f"{TASK_NAMES[task]}, system {system}" if several else TASK_NAMES[task]
            if data.empty:
                decisions[key] = Decision(task, HYPOTHESES[task], "not tested", "none",
                                          ("Not tested: no responses to this task are left after the exclusions.",),
                                          system)
                continue
            fit = _task_tests(task, None, data, settings)
            fits[key] = fit
            tests += _tagged(fit.rows, system)
            decision = _decision(task, fit, settings)
            decisions[key] = Decision(decision.task, decision.hypothesis, decision.outcome, decision.decided_by,
                                      decision.sentences, system)
            rates.append(_rate(task, None, data, fit.headline) | {"system": system})
            balance.append(_balance(task, None, data) | {"system": system})
            for speaker in sorted(data.speaker.unique()):
                subset = data[data.speaker == speaker]
                speaker_fit = _task_tests(task, speaker, subset, settings)
                tests += _tagged(speaker_fit.rows, system)
                if system != ALL:
                    speaker_rows += [r for r in speaker_fit.rows if r.get("headline") and r["pvalue"] is not None]
                rates.append(_rate(task, speaker, subset, speaker_fit.headline) | {"system": system})
                balance.append(_balance(task, speaker, subset) | {"system": system})
                if balance[-1]["effective_stimuli"] < FEW_EFFECTIVE_STIMULI:
                    notes.append(f"{called}, speaker {speaker}: only {balance[-1]['effective_stimuli']:.1f} "
                                 f"effective stimuli ({balance[-1]['stimuli']} shown, {balance[-1]['responses_min']}–"
                                 f"{balance[-1]['responses_max']} responses each), fewer than in any design whose "
                                 "per-speaker error rate was checked by simulation: too few, or too unevenly "
                                 "allocated, to rely on the per-speaker test; read it as descriptive.")
            if mixed_models:
                models.append(_mixed(task, data, settings.alpha) | {"system": system})
                mixed = models[-1]
                if fit.headline and mixed.get("pvalue") is not None and \
                        (mixed["pvalue"] < settings.alpha) != (fit.headline.pvalue < settings.alpha):
                    notes.append(f"{called}: the crossed random-effects model (sensitivity analysis) is "
                                 f"{mixed['decision']} (p = {mixed['pvalue']:.3g}) where the headline test is "
                                 f"{_significance(fit.headline.pvalue, settings.alpha)} "
                                 f"(p = {fit.headline.pvalue:.3g}).")
        across = "systems × speakers" if several else "speakers"
        for row, adjusted in zip(speaker_rows, stats.holm([r["pvalue"] for r in speaker_rows])):
            row["pvalue_holm"] = adjusted
            row["decision"] = _significance(adjusted, settings.alpha) + f" (Holm across {across})"
        if task_data.empty:
            continue
        system_of = task_data.groupby("pair").system.first()
        stimuli[task] = [row | {"system": system_of[row["pair"]]}
                         for row in stats.per_stimulus(task_data).to_dict(orient="records")]
        accuracy[task] = _participants(task_data)
        # Which side is chosen is the participant's habit, not a system's: pooled over the systems.
        side.append(_side_bias(task, task_data, settings.alpha) | {"system": ALL if several else systems[0]})
    comparisons, ranking, sentences = _compare(kept, systems, settings.alpha) if several else ([], [], [])
    return Results(settings, exclusions, flow, tests, rates, side, stimuli, balance, accuracy, models,
                   _sensitivity(frame, settings, fits, systems), decisions, notes, software(), systems, comparisons,
                   ranking, sentences)


def _tagged(rows: list[dict], system: str) -> list[dict]:
    for row in rows:
        row["system"] = system
    return rows


COMPARED = {"turing": "is taken for real more often than", "match": "is matched to its speech more often than"}
NOT_SHOWN = {"turing": "how often each is taken for real", "match": "how often each is matched to its speech"}


def _compare(kept: pd.DataFrame, systems: list[str], alpha: float) -> tuple[list[dict], list[dict], list[str]]:
    """(pairwise comparisons, ranking, sentences): per task, every pair of systems in one model, Holm across pairs."""
    comparisons: list[dict] = []
    ranking: list[dict] = []
    sentences: list[str] = []
    for task in TASKS:
        data = kept[kept.task == task]
        try:
            model = stats.system_model(data)
        except stats.NotComputable as error:
            sentences.append(f"{TASK_NAMES[task]}: the systems could not be compared: {error}.")
            continue
        pairs = [(a, b) for k, a in enumerate(model.systems) for b in model.systems[k + 1:]]
        differences = [model.difference(a, b) for a, b in pairs]
        adjusted = stats.holm([d.pvalue for d in differences])
        for d, holm in zip(differences, adjusted):
            significant = holm < alpha
            comparisons.append({"task": task, "first": d.first, "second": d.second, "method": model.method,
                                "difference": d.estimate, "ci_low": d.interval.low, "ci_high": d.interval.high,
                                "log_odds_ratio": d.log_odds_ratio, "se": d.se, "df": d.df, "pvalue": d.pvalue,
                                "pvalue_holm": holm, "significant": significant,
                                "variance_note": model.variance_note})
            higher, lower = (d.first, d.second) if d.estimate > 0 else (d.second, d.first)
            detail = (f"{d.first} − {d.second} = {100 * d.estimate:+.1f} percentage points, unadjusted 95% CI "
                      f"{100 * d.interval.low:+.1f} to {100 * d.interval.high:+.1f}, Holm p = {holm:.3g}")
            if significant:
                sentences.append(f"{TASK_NAMES[task]}: {higher} {COMPARED[task]} {lower} ({detail}).")
            else:
                sentences.append(f"{TASK_NAMES[task]}: the data do not show a difference between {d.first} and "
                                 f"{d.second} in {NOT_SHOWN[task]} ({detail}).")
        order = sorted(model.systems, key=lambda name: -model.rate(name)[0])
        for rank, name in enumerate(order, 1):
            rate, interval = model.rate(name)
            above = [c["second"] if c["first"] == name else c["first"] for c in comparisons[-len(pairs):]
                     if c["significant"] and ((c["first"] == name) == (c["difference"] > 0))
                     and name in (c["first"], c["second"])]
            ranking.append({"task": task, "rank": rank, "system": name, "estimate": rate, "ci_low": interval.low,
                            "ci_high": interval.high, "n_responses": int((data.system == name).sum()),
                            "significantly_above": sorted(above)})
    return comparisons, ranking, sentences


def _side_bias(task: str, data: pd.DataFrame, alpha: float) -> dict:
    left = data.assign(left=data.chose_left.astype(int))
    method = "side bias: chose left vs 0.5, two-way cluster-robust"
    try:
        bias = stats.clustered_logit(left, outcome="left", side_covariate=None)
    except stats.NotComputable as error:
        share = float(left.left.mean())
        if share in (0.0, 1.0):
            reason = f"every response chose the {'left' if share else 'right'} option, a total side bias"
        else:
            reason = str(error)
        return _row(task, None, method, share, (None, None), None, data, f"not tested: {reason}")
    return _row(task, None, method, bias.estimate, bias.confidence_interval(), bias.pvalue, data,
                _significance(bias.pvalue, alpha))
