"""Writing a ``Results`` as a report: results.json, report.md, report.html (the Markdown through the ``markdown``
package), rates.svg, stimuli.svg, participants.svg. Everything is made in memory first, so a failure writes nothing."""
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Protocol

import markdown

from stimuli.tasks import task as task_named

from . import figures
from .data import SIDE_RULE_TRIALS, AnalysisError
from .results import ComponentsTest, EquivalenceTest, HeadlineTest, Results, Test, named

FIGURES = ("rates.svg", "stimuli.svg", "participants.svg")
# The tests table's columns: each a Test attribute's name, as results.json has them.
TEST_COLUMNS = ["task", "speaker", "method", "estimate", "CI level", "ci_low", "ci_high", "pvalue", "df",
                "n_responses", "n_participants", "n_stimuli", "decision"]
STYLE = ("body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
         "table{border-collapse:collapse;font-size:.85em}td,th{border:1px solid #ccc;padding:3px 6px}"
         "img{max-width:100%}")


def _fmt(value: object) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value).replace("|", "\\|")


def _percent(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}%"


def _speaker(value: str | None) -> str:
    return "*all speakers*" if value is None else _fmt(value)


class _Interval(Protocol):
    @property
    def ci_low(self) -> float | None: ...
    @property
    def ci_high(self) -> float | None: ...


class _OfTask(Protocol):
    @property
    def task(self) -> str: ...
    @property
    def system(self) -> str | None: ...


def _ci(row: _Interval) -> str:
    if row.ci_low is None or row.ci_high is None:
        return "no CI"
    return f"95% CI {_percent(row.ci_low)}–{_percent(row.ci_high)}"


def _name(task: str) -> str:
    return named(task_named(task))


def _label(results: Results, row: _OfTask, short: bool = False) -> str:
    """The task's name, and the system's when there are several."""
    name = row.task if short else _name(row.task)
    return f"{name}, {row.system}" if len(results.systems) > 1 and row.system else name


def _test_cells(row: Test, several: bool) -> list[str]:
    """The tests table's cells: the row's documented attributes, and Holm's p where it is in a Holm family."""
    holm = row.pvalue_holm if isinstance(row, HeadlineTest) else None
    level = f"{100 * row.ci_level:.3g}% (TOST)" if isinstance(row, EquivalenceTest) else \
        "–" if row.ci_low is None else "95%"
    df = f"{row.df:.1f}" if isinstance(row, HeadlineTest | ComponentsTest) else "–"
    return ([_fmt(row.system)] if several else []) + [
        _fmt(row.task), _speaker(row.speaker), _fmt(row.method), _fmt(row.estimate), level, _fmt(row.ci_low),
        _fmt(row.ci_high), _fmt(row.pvalue), df, _fmt(row.n_responses), _fmt(row.n_participants),
        _fmt(row.n_stimuli), _fmt(row.decision), _fmt(holm)]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
        ["| " + " | ".join(cells) + " |" for cells in rows] + [""]


RULE_NAMES = {"max_side_share": "one side (max_side_share)",
              "min_median_response_ms": "median response time (min_median_response_ms)",
              "max_hidden_ms": "out of sight (max_hidden_ms)"}


def _share(value: float | None) -> str:
    return "– (rule not applied)" if value is None else f"{100 * value:g}%"


def _ms(value: float | None) -> str:
    return "– (rule not applied)" if value is None else f"{value:g} ms"


def _plan(results: Results) -> list[str]:
    """The pre-registration-style summary: what decides, at which margin, recorded when, excluding whom, adjusted
    across which families."""
    s, rules = results.settings, results.settings.rules
    recorded = f"recorded with the study on {s.recorded_at}" if s.recorded_at else \
        f"{s.margin_source}; when it was recorded is not known (no study_created_at in study.json)"
    families = sorted({d.family for d in results.decisions.values() if d.family and "none" not in d.family})
    lines = ["## Analysis plan", "",
             "- Primary test, per task and system: the logistic model with two-way cluster-robust errors "
             "(participant and stimulus), t with the fewest effective clusters − 1 df; for the equivalence task, "
             f"TOST against 50% ± {100 * s.margin:g} pp with the same standard error (α = {s.alpha}).",
             f"- Margin: ±{s.margin:g}, {recorded}.",
             "- Exclusions, before any test and never by performance: training and attention-check trials; "
             "participants who failed an attention check; participants whose answers carry no information "
             f"(one side in ≥ {_share(rules.max_side_share)} of their test trials, judged from {SIDE_RULE_TRIALS} test "
             f"trials on; median response time after the "
             f"clip under {_ms(rules.min_median_response_ms)}); participants who never finished; trials never "
             "fetched or interrupted" + (f", or out of sight over {rules.max_hidden_ms:g} ms" if rules.max_hidden_ms
                                         is not None else "") + ". All relaxed in the sensitivity analysis.",
             *(["- Where the rules came from: " + "; ".join(f"{RULE_NAMES[key]}: {source}"
                                                            for key, source in s.rule_sources.items()) + "."]
               if s.rule_sources else []),
             "- Positive-control gate: equivalence is claimed only where the positive-control task, on the same "
             "participants' answers, shows its expected effect (rate above 50%, p < α).",
             "- Multiplicity families: "
             + ("; ".join(families) if families else "one system per task, so no adjustment across systems")
             + (" (each decision's interval is quoted at the adjusted level, so it agrees with the decision)"
                if families else "")
             + "; per task, each speaker's headline test, Holm across "
             + ("systems × speakers" if len(results.systems) > 1 else "speakers")
             + ("; the pairwise comparisons of systems, intervals at the adjusted level: "
                + "; ".join(results.pairwise_families) if results.pairwise_families else "") + ".",
             *(["- Systems not tested (too few effective stimuli or participants, or no computable test) are "
                "neither decided, ranked nor compared, and count in no family."] if len(results.systems) > 1
               else []),
             "- The GLMM is descriptive only; the variance-components test is a cross-check.", ""]
    return lines


def _control_and_power(results: Results) -> list[str]:
    lines = []
    control = results.positive_control
    if control is not None:
        lines += ["## Positive control", "", f"{control.sentence[0].upper()}{control.sentence[1:]}.", ""]
    if results.power:
        lines += ["## Power at the observed design", "",
                  "From each headline test's standard error and df as observed (the design, not the observed "
                  f"effect): the power to find a rate of {_percent(0.5 + results.settings.margin)} different from "
                  "50%, to claim equivalence if the true rate is 50% (equivalence task), and the smallest "
                  "difference from 50% found with 80% power, each at the family's α.", ""]
        lines += _table(["task", "system", "participants", "stimuli", "stimuli per participant (median)", "α",
                         "power (headline)", "power (equivalence at 50%)", "minimum detectable difference"],
                        [[_name(p.task), _fmt(p.system), str(p.participants), str(p.stimuli),
                          f"{p.per_participant:g}", f"{p.alpha:.3g}", f"{100 * p.headline:.0f}%",
                          "–" if p.equivalence is None else f"{100 * p.equivalence:.0f}%",
                          f"±{100 * p.minimum_detectable:.1f} pp"] for p in results.power])
    return lines


def _flow(results: Results) -> list[str]:
    f, e = results.flow, results.exclusions
    lines = ["## Participant flow", ""]
    if f.recruited is None:
        lines += ["participants.csv was not given, so who was recruited, consented and completed is not known here.",
                  ""]
    else:
        lines += [f"- recruited (opened the study): {f.recruited}",
                  f"- declined consent: {f.declined}",
                  f"- consented: {f.consented}",
                  f"- left before the end: {f.left_early}",
                  f"- stopped after failing two attention checks: {f.stopped_by_attention_checks}",
                  f"- completed: {f.completed}"]
    rules = results.settings.rules
    lines += [f"- with at least one answer in the export: {f.with_responses}",
              f"- excluded, failed an attention check: {f.excluded_attention}",
              f"- excluded, answers carrying no information (response-validity rules): {f.excluded_uninformative}",
              f"- excluded, never finished: {f.excluded_incomplete}",
              f"- excluded, no test responses left (e.g. only training or interrupted trials): "
              f"{f.without_test_responses}",
              f"- **analysed: {f.analysed}**", "",
              "### Exclusions (before any test; never by performance)", "",
              *([f"- test runs (previews, participants marked as tests), never analysed: {e.test_runs} "
                 f"({e.test_run_responses} responses, not counted below)"] if e.test_runs else []),
              f"- responses in the export: {e.responses}",
              f"- training trials: {e.training}",
              f"- attention-check trials: {e.attention_trials}",
              f"- participants who failed an attention check: {e.failed_participants} "
              f"({e.failed_participant_responses} responses)",
              f"- participants who chose one side in at least {_share(rules.max_side_share)} of their test trials: "
              f"{e.one_sided_participants}",
              f"- participants whose median response time after the clip was under "
              f"{_ms(rules.min_median_response_ms)}: {e.fast_participants} (with the one-sided, "
              f"{e.uninformative_responses} responses)",
              f"- participants who never finished: {e.incomplete_participants} ({e.incomplete_responses} responses; "
              f"completion {e.completion})",
              f"- trials whose clip was never fetched: "
              f"{'kept (--keep-unfetched)' if rules.keep_unfetched else e.unfetched}",
              f"- interrupted trials: {e.interrupted}",
              f"- trials showing a motion met in an earlier trial (motion_seen): {e.motion_seen}"]
    for count, limit, what in ((e.stalled, rules.max_stall_ms, "stalled"), (e.hidden, rules.max_hidden_ms,
                                                                           "out of sight while the clip played")):
        lines.append(f"- trials {what} longer than {limit:g} ms: {count}" if limit is not None else
                     f"- trials {what} too long: not applied (no threshold given)")
    lines += [f"- responses analysed: {e.kept}", ""]
    if e.not_applied:
        lines += [f"*{sentence}*" for sentence in e.not_applied] + [""]
    return lines


def _margin(results: Results) -> list[str]:
    s = results.settings
    lines = [f"α = {s.alpha}; equivalence margin ±{s.margin:g} ({100 * s.margin:g} percentage points around 50%), "
             f"{s.margin_source}."]
    if s.margin_note:
        lines.append(f"Why this margin: {s.margin_note}")
    else:
        lines.append("No justification for the margin was recorded with the study. An equivalence claim needs a "
                     "margin fixed before data collection; say in the paper why ±"
                     f"{100 * s.margin:g} pp is negligible.")
    return [" ".join(lines), ""]


def _mixed(results: Results) -> list[str]:
    lines = ["## Sensitivity analysis: crossed random-effects model (GLMM)", "",
             "A logistic model with random intercepts for participants and stimuli, as lme4's `glmer(outcome ~ side + "
             "(1|participant) + (1|stimulus), family = binomial)`, fitted here by the Laplace approximation "
             "(numpy/scipy, `analysis/glmm.py`). **Descriptive only: it decides nothing and raises no caution.** "
             "In simulated "
             "crossed designs its Laplace estimates of the SDs ran low (a participant SD of 0.37 for a true 0.5, 16% "
             "of fits at exactly 0), so its ICCs understate the clustering, and its Wald z test ran liberal (7.6–10% "
             "false positives at a nominal 5%). Its estimate is the rate for a typical participant "
             "on a typical stimulus (conditional), a little further from 50% than the headline's population average. "
             "statsmodels' `BinomialBayesMixedGLM` was not used for inference: its posterior intervals run 2–5× "
             "too narrow. ICC: the share of the latent logit-scale variance (σp² + σs² + π²/3) due to each.", ""]
    if not results.mixed_models:
        return lines + ["Not run for this report.", ""]
    rows = []
    for m in results.mixed_models:
        if m.estimate is None or m.odds_ratio_ci is None:
            rows.append([_label(results, m), m.decision, "", "", "", "", "", ""])
            continue
        rows.append([_label(results, m), _percent(m.estimate), _ci(m), f"{m.pvalue:.3g}",
                     f"{m.odds_ratio:.3f} ({m.odds_ratio_ci[0]:.3f}–{m.odds_ratio_ci[1]:.3f})",
                     f"{m.sd_participant:.3f} / {m.sd_stimulus:.3f}",
                     f"{m.icc_participant:.3f} / {m.icc_stimulus:.3f}",
                     "yes" if m.converged else "**no**"])
    return lines + _table(["task", "estimate", "95% CI (Wald)", "p", "odds ratio (95% CI)",
                           "SD participant / stimulus (logit)", "ICC participant / stimulus", "converged"], rows)


def _comparisons(results: Results) -> list[str]:
    if len(results.systems) < 2:
        return []
    lines = ["## Comparisons between systems", "",
             "Per task, each pair of systems in a logistic model of those two systems' answers only (an intercept "
             "per system and the side), participant- and stimulus-clustered (two-way) errors, t with the fewest "
             "effective clusters within either system − 1 df; the rate difference tested by the delta method, "
             "Bonferroni across the pairs of each task, its interval at the adjusted level, so that it excludes 0 "
             "exactly when the difference is said. Each difference is stated higher minus lower.", ""]
    lines += [f"- {sentence}" for sentence in results.comparison_sentences] + [""]
    lines += [f"- {sentence}" for sentence in results.left_out] + ([""] if results.left_out else [])
    lines += ["### Ranking", ""]
    lines += _table(["task", "rank", "system", "estimate", "95% CI", "responses", "significantly above"],
                    [[_name(r.task), str(r.rank), _fmt(r.system), _percent(r.estimate), _ci(r),
                      str(r.n_responses), ", ".join(r.significantly_above) or "–"] for r in results.ranking])
    lines += ["### Pairs", ""]
    lines += _table(["task", "pair", "difference (higher − lower)", "CI (adjusted level)", "log odds ratio", "df",
                     "p", "adjusted p"],
                    [[_name(c.task), f"{_fmt(c.first)} − {_fmt(c.second)}",
                      f"{100 * c.difference:+.1f} pp",
                      f"{100 * c.ci_level:.3g}%: {100 * c.ci_low:+.1f} to {100 * c.ci_high:+.1f} pp",
                      f"{c.log_odds_ratio:.3f}", f"{c.df:.1f}", f"{c.pvalue:.3g}", f"{c.pvalue_adjusted:.3g}"]
                     for c in results.comparisons])
    return lines


def _markdown(results: Results, source: str) -> str:
    when = f" at {results.analysed_at}" if results.analysed_at else ""
    lines = [f"# Analysis{' of ' + source if source else ''}", "",
             f"{results.participants_analysed} participants' {results.trials_analysed} test trials analysed{when}.",
             ""] + _plan(results) + _margin(results) + ["## Decisions", ""]
    for decision in results.decisions.values():
        family = f"; adjusted across {decision.family}" if decision.family and "none" not in decision.family else ""
        lines += [f"**{_label(results, decision)}** (hypothesis: {decision.hypothesis}; decided by "
                  f"{decision.decided_by}{family}). " + " ".join(decision.sentences), ""]
    if results.notes:
        lines += ["**Cautions.**", ""] + [f"- {note}" for note in results.notes] + [""]
    lines += _control_and_power(results)
    lines += _comparisons(results)
    lines += _flow(results)
    lines += ["## Tests", "", "Speaker *all speakers* is every speaker pooled. The headline test is the two-way "
              "cluster-robust logistic model; its df count clusters by Kish's effective number (Σn)²/Σn².", ""]
    several = len(results.systems) > 1
    lines += _table((["system"] if several else []) + TEST_COLUMNS + ["Holm p"],
                    [_test_cells(row, several) for row in results.tests])
    lines += ["## Odds ratios (headline test)", "", "The odds of the outcome against even odds (1 = a rate of 50%).",
              ""]
    lines += _table(["task", "speaker", "odds ratio", "95% CI"],
                    [[_label(results, r), _speaker(r.speaker), f"{r.odds_ratio:.3f}",
                      f"{r.odds_ratio_ci[0]:.3f}–{r.odds_ratio_ci[1]:.3f}"]
                     for r in results.tests if isinstance(r, HeadlineTest)])
    lines += _mixed(results)
    lines += ["## Sensitivity analysis: exclusions relaxed", "",
              "The headline test again, keeping participants who failed an attention check or never finished, "
              "and trials interrupted, never fetched, stalled or hidden too long.", ""]
    lines += _table(["task", "participants", "responses", "estimate", "95% CI", "p", "decision", "same as main"],
                    [[_label(results, r), str(r.n_participants), str(r.n_responses), _percent(r.estimate),
                      _ci(r), _fmt(r.pvalue), r.outcome, "yes" if r.same_outcome else "**no**"]
                     for r in results.sensitivity])
    lines += ["## Side bias", ""]
    for row in results.side_bias:
        tested = f"{_ci(row)}, p = {row.pvalue:.3g}" if row.pvalue is not None else row.decision
        lines.append(f"- {_label(results, row)}: chose left {_percent(row.estimate)} ({tested}); "
                     "the side is also a covariate of the headline model.")
    lines += ["", "## Rates", "", "The headline estimate with its 95% CI; the raw share and the SD across participants "
              "(the paper's error bars) beside it.", ""]
    lines += _table(["task", "speaker", "estimate", "95% CI", "raw rate", "SD across participants", "responses",
                     "participants"],
                    [[_label(results, r, short=True), _speaker(r.speaker), _percent(r.estimate), _ci(r),
                      f"{r.rate:.3f}",
                      f"{r.spread_participants:.3f}", str(r.n_responses), str(r.n_participants)]
                     for r in results.rates])
    lines += ["## Per-participant rates", ""]
    lines += _table(["task", "participants", "min", "quartiles", "max", "at 0%", "at 100%", "responses each (median)"],
                    [[_label(results, p), str(p.n), f"{p.min:.2f}", f"{p.q1:.2f} / {p.median:.2f} / "
                      f"{p.q3:.2f}", f"{p.max:.2f}", str(p.all_zero), str(p.all_one),
                      f"{p.responses_median:g}"] for p in results.participants.values()])
    lines += ["![per-participant rates](participants.svg)", "", "## Allocation: responses per stimulus", "",
              "Effective stimuli = (Σn)²/Σn² (Kish): equal to the stimuli shown when each has as many responses.", ""]
    lines += _table(["task", "speaker", "stimuli", "responses per stimulus", "effective stimuli", "balance"],
                    [[_label(results, r, short=True), _speaker(r.speaker), str(r.stimuli),
                      f"{r.responses_min}–{r.responses_max}",
                      f"{r.effective_stimuli:.1f}", f"{r.stimulus_ratio:.2f}"] for r in results.balance])
    for task, rows in results.stimuli.items():
        lines += [f"## Per stimulus: {_name(task)}", ""]
        lines += _table(["system", "stimulus", "speaker", "fragment", "n", "rate", "Wilson 95%",
                         "Clopper–Pearson 95%", "p", "Holm p"],
                        [[_fmt(r.system), _fmt(r.pair), _fmt(r.speaker), _fmt(r.fragment), str(r.n), f"{r.rate:.2f}",
                          f"{r.wilson_low:.2f}–{r.wilson_high:.2f}",
                          f"{r.exact_low:.2f}–{r.exact_high:.2f}",
                          f"{r.pvalue:.3g}", f"{r.pvalue_holm:.3g}"]
                         for r in sorted(rows, key=lambda r: (r.system, r.pair))])
    lines += ["![rates](rates.svg)", "", "![stimuli](stimuli.svg)", "", "## Software", "",
              ", ".join(f"{name} {version or 'unknown'}" for name, version in results.software.items()), ""]
    return "\n".join(lines)


def render(results: Results, source: str = "") -> dict[str, bytes]:
    """Every file of the report, by name, as bytes."""
    data = results.to_dict()
    text = _markdown(results, source)
    body = markdown.markdown(text, extensions=["tables"], output_format="html")
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>Analysis</title><style>{STYLE}</style>"
            f"</head><body>{body}</body></html>")
    overall = {r.task: r.estimate for r in results.rates if r.speaker is None and len(results.systems) < 2}
    return {"results.json": json.dumps(data, indent=2, allow_nan=False, ensure_ascii=False).encode("utf-8"),
            "report.md": text.encode("utf-8"), "report.html": page.encode("utf-8"),
            "rates.svg": figures.rates(results.rates),
            "stimuli.svg": figures.stimuli(results.stimuli, overall),
            "participants.svg": figures.participants(results.participants)}


def write_report(results: Results, out_dir: str | Path, source: str = "") -> Path:
    """Writes every file of the report into a temporary folder beside ``out_dir``, then renames that folder to
    ``out_dir``; where ``out_dir`` exists (it may hold the export), moves each file into it whole, report.html
    last. Nothing is half-written: on an error the temporary folder is removed and ``out_dir`` left as it was."""
    files = render(results, source)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise AnalysisError(f"{out}: not a folder, so the report cannot be written there")
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = Path(tempfile.mkdtemp(prefix=f".partial-{out.name}-", dir=out.parent))
    try:
        partial.chmod(0o755)  # mkdtemp's 0700 would keep a web server from the renamed folder
        for name, content in files.items():
            (partial / name).write_bytes(content)
        if not out.exists():
            partial.rename(out)
            return out
        for name in sorted(files, key=lambda name: name == "report.html"):
            os.replace(partial / name, out / name)
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    return out
