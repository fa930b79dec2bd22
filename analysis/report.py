"""The whole analysis of one export, and its report: results.json, report.md, report.html, rates.png, stimuli.png."""
import html
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from . import stats  # noqa: E402
from .data import apply_exclusions  # noqa: E402

TASK_NAMES = {"turing": "task 1 (generated taken for real)", "match": "task 2 (matched motion chosen)"}


def _row(task, speaker, method, estimate, ci, pvalue, frame, decision="", **extra):
    return {"task": task, "speaker": speaker, "method": method, "estimate": estimate, "ci_low": ci[0],
            "ci_high": ci[1], "pvalue": pvalue, "n_responses": len(frame),
            "n_participants": int(frame.participant.nunique()), "n_stimuli": int(frame.pair.nunique()),
            "decision": decision, **extra}


def _significance(pvalue, alpha):
    return "significant" if pvalue < alpha else "not significant"


def _task_tests(task, speaker, frame, alpha, margin):
    rows, headline = [], None
    pooled = stats.pooled_binomial(frame.outcome)
    rows.append(_row(task, speaker, pooled.method, pooled.estimate, pooled.confidence_interval(), pooled.pvalue,
                     frame, _significance(pooled.pvalue, alpha), wilson=pooled.confidence_interval(method="wilson")))
    try:
        headline = stats.clustered_logit(frame)
        components = stats.variance_components(frame)
    except stats.TooFewClusters as error:
        rows.append(_row(task, speaker, "two-way cluster-robust logistic", pooled.estimate, (None, None), None, frame,
                         f"not computed: {error}"))
        return rows, None, None
    rows.append(_row(task, speaker, headline.method, headline.estimate, headline.confidence_interval(),
                     headline.pvalue, frame, _significance(headline.pvalue, alpha), df=headline.df,
                     side_effect_logit=headline.side_effect, side_pvalue=headline.side_pvalue, headline=True))
    rows.append(_row(task, speaker, components.method, components.estimate, components.confidence_interval(),
                     components.pvalue, frame, _significance(components.pvalue, alpha), df=components.df,
                     sd_participant=components.sd_participant, sd_stimulus=components.sd_stimulus))
    if task == "turing":
        tost = stats.equivalence(headline, margin, alpha)
        rows.append(_row(task, speaker, tost.method, tost.estimate, tost.confidence_interval(), tost.pvalue, frame,
                         f"equivalent within ±{margin:g}" if tost.equivalent else "cannot tell", margin=margin,
                         ci_level=1 - 2 * alpha))
    return rows, headline, components


def analyse(frame, margin=0.05, alpha=0.05):
    """Every number of the report, as a JSON-ready dict."""
    kept, exclusions = apply_exclusions(frame)
    tests, rates, stimuli, decisions, side = [], [], {}, {}, []
    for task in ("turing", "match"):
        data = kept[kept.task == task]
        if data.empty:
            continue
        speakers = sorted(data.speaker.unique())
        headline_rows = []
        for speaker in ["all"] + speakers:
            subset = data if speaker == "all" else data[data.speaker == speaker]
            rows, headline, components = _task_tests(task, speaker, subset, alpha, margin)
            tests += rows
            if speaker != "all":
                headline_rows += [r for r in rows if r.get("headline")]
            else:
                decisions[task] = _decision(task, rows, headline, components, alpha, margin)
            rates.append({"task": task, "speaker": speaker, "rate": float(subset.outcome.mean()),
                          "spread_participants": stats.participant_spread(subset), "n_responses": len(subset)})
        for row, adjusted in zip(headline_rows, stats.holm(r["pvalue"] for r in headline_rows)):
            row["pvalue_holm"] = adjusted
            row["decision"] = _significance(adjusted, alpha) + " (Holm across speakers)"
        table = stats.per_stimulus(data)
        stimuli[task] = table.to_dict(orient="records")
        try:
            bias = stats.clustered_logit(data.assign(left=data.chose_left.astype(int)), outcome="left",
                                         side_covariate=None)
            side.append(_row(task, "all", "side bias: chose left vs 0.5, two-way cluster-robust", bias.estimate,
                             bias.confidence_interval(), bias.pvalue, data, _significance(bias.pvalue, alpha)))
        except stats.TooFewClusters:
            pass
    return {"alpha": alpha, "margin": margin, "exclusions": vars(exclusions), "tests": tests, "rates": rates,
            "side_bias": side, "stimuli": stimuli, "decisions": decisions}


def _percent(x):
    return f"{100 * x:.1f}%"


def _decision(task, rows, headline, components, alpha, margin):
    pooled = rows[0]
    if headline is None:
        return [f"Too few participants or stimuli for the headline test ({rows[1]['decision']})."]
    low, high = headline.confidence_interval()
    summary = f"{_percent(headline.estimate)} (95% CI {_percent(low)}–{_percent(high)}, p = {headline.pvalue:.3g})"
    sentences = []
    if task == "turing":
        if headline.pvalue < alpha:
            sentences.append(f"Participants told generated from real motion apart: the generated motion was taken "
                             f"for real {summary}.")
        else:
            sentences.append(f"The data show no significant difference between generated and real motion: the "
                             f"generated motion was taken for real {summary}. Not significant is not the same as "
                             f"indistinguishable.")
        tost = next(r for r in rows if r["method"].startswith("TOST"))
        interval = f"{100 * (1 - 2 * alpha):.0f}% CI {_percent(tost['ci_low'])}–{_percent(tost['ci_high'])}"
        if tost["decision"].startswith("equivalent"):
            sentences.append(f"Generated motion is indistinguishable from real motion within ±{margin:g}: the "
                             f"{interval} lies inside {_percent(0.5 - margin)}–{_percent(0.5 + margin)} "
                             f"(TOST p = {tost['pvalue']:.3g}).")
        else:
            sentences.append(f"The data cannot tell whether generated motion is indistinguishable within ±{margin:g}: "
                             f"the {interval} reaches beyond {_percent(0.5 - margin)}–{_percent(0.5 + margin)} "
                             f"(TOST p = {tost['pvalue']:.3g}).")
    elif headline.pvalue < alpha and headline.estimate > 0.5:
        sentences.append(f"The generated motion fits its speech: participants chose the motion made for the speech "
                         f"they heard {summary}.")
    else:
        sentences.append(f"The data do not show that the generated motion fits its speech: the matched motion was "
                         f"chosen {summary}.")
    if (headline.pvalue < alpha) != (components.pvalue < alpha):
        sentences.append(f"The two-way cluster-robust test and the variance-components estimate disagree "
                         f"(p = {headline.pvalue:.3g} vs {components.pvalue:.3g}): treat the result as borderline.")
    if (pooled["pvalue"] < alpha) != (headline.pvalue < alpha):
        sentences.append(f"The paper's pooled binomial test, which assumes every response independent, gives "
                         f"p = {pooled['pvalue']:.3g}; it ignores that answers to one stimulus, and by one "
                         f"participant, are correlated.")
    return sentences


def write_report(results, out_dir, source=""):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=2, default=float))
    _rates_figure(results, out / "rates.png")
    _stimuli_figure(results, out / "stimuli.png")
    markdown = _markdown(results, source)
    (out / "report.md").write_text(markdown)
    (out / "report.html").write_text(_html(results, source))
    return out


def _rates_figure(results, path):
    bars = [r for r in results["rates"] if r["speaker"] != "all"] or results["rates"]
    fig, ax = plt.subplots(figsize=(max(4, 1.3 * len(bars)), 3.6))
    labels = [f"{r['speaker']}\n{'task 1' if r['task'] == 'turing' else 'task 2'}" for r in bars]
    ax.bar(labels, [r["rate"] for r in bars], yerr=[r["spread_participants"] for r in bars], capsize=4,
           color=["#5b8fd1" if r["task"] == "turing" else "#d1905b" for r in bars])
    ax.axhline(0.5, color="#444", lw=1, ls="--")
    ax.set_ylim(0, 1)
    ax.set_ylabel("rate (bars: SD across participants)")
    ax.set_title("Task 1: generated taken for real · Task 2: matched chosen", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _stimuli_figure(results, path):
    tasks = [t for t in ("turing", "match") if results["stimuli"].get(t)]
    tall = max([len(results["stimuli"][t]) for t in tasks] + [10])
    fig, axes = plt.subplots(1, max(1, len(tasks)), figsize=(6 * max(1, len(tasks)), 1 + 0.14 * tall), squeeze=False)
    fig.subplots_adjust(left=0.12, right=0.98, top=0.92, bottom=0.08, wspace=0.35)
    for ax, task in zip(axes[0], tasks):
        rows = sorted(results["stimuli"][task], key=lambda r: r["rate"])
        y = range(len(rows))
        ax.errorbar([r["rate"] for r in rows], y, fmt="o", ms=3,
                    xerr=[[r["rate"] - r["wilson_low"] for r in rows], [r["wilson_high"] - r["rate"] for r in rows]])
        ax.axvline(0.5, color="#444", lw=1, ls="--")
        ax.set_yticks(list(y), [r["pair"] for r in rows], fontsize=6)
        ax.set_xlim(0, 1)
        ax.set_title(f"{TASK_NAMES[task]}: per stimulus, 95% Wilson intervals", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(value):
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


TEST_COLUMNS = ["task", "speaker", "method", "estimate", "ci_low", "ci_high", "pvalue", "n_responses",
                "n_participants", "n_stimuli", "decision"]


def _markdown(results, source):
    e = results["exclusions"]
    lines = [f"# Analysis{' of ' + source if source else ''}", "",
             f"α = {results['alpha']}, equivalence margin ±{results['margin']}.", "", "## Decisions", ""]
    for task, sentences in results["decisions"].items():
        lines += [f"**{TASK_NAMES[task]}.** " + " ".join(sentences), ""]
    lines += ["## Exclusions (before any test; never by performance)", "",
              f"- responses in the export: {e['responses']}",
              f"- training trials: {e['training']}",
              f"- attention-check trials: {e['attention_trials']}",
              f"- participants who failed an attention check: {e['failed_participants']} "
              f"({e['failed_participant_responses']} responses)",
              f"- interrupted trials: {e['interrupted']}",
              f"- responses analysed: {e['kept']}", "", "## Tests", "",
              "| " + " | ".join(TEST_COLUMNS + ["Holm p"]) + " |", "|" + "---|" * (len(TEST_COLUMNS) + 1)]
    for row in results["tests"]:
        lines.append("| " + " | ".join(_fmt(row.get(c)) for c in TEST_COLUMNS + ["pvalue_holm"]) + " |")
    lines += ["", "## Side bias", ""]
    for row in results["side_bias"]:
        lines.append(f"- {TASK_NAMES[row['task']]}: chose left {_percent(row['estimate'])} "
                     f"(95% CI {_percent(row['ci_low'])}–{_percent(row['ci_high'])}, p = {row['pvalue']:.3g}); "
                     "the side is also a covariate of the headline model.")
    lines += ["", "## Rates", "", "| task | speaker | rate | SD across participants | responses |", "|---|---|---|---|---|"]
    for r in results["rates"]:
        lines.append(f"| {r['task']} | {r['speaker']} | {r['rate']:.3f} | {r['spread_participants']:.3f} | "
                     f"{r['n_responses']} |")
    for task, rows in results["stimuli"].items():
        lines += ["", f"## Per stimulus: {TASK_NAMES[task]}", "",
                  "| stimulus | speaker | fragment | n | rate | Wilson 95% | Clopper–Pearson 95% | p | Holm p |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['pair']} | {r['speaker']} | {r['fragment']} | {r['n']} | {r['rate']:.2f} | "
                         f"{r['wilson_low']:.2f}–{r['wilson_high']:.2f} | {r['exact_low']:.2f}–{r['exact_high']:.2f} "
                         f"| {r['pvalue']:.3g} | {r['pvalue_holm']:.3g} |")
    lines += ["", "![rates](rates.png)", "", "![stimuli](stimuli.png)", ""]
    return "\n".join(lines)


def _html(results, source):
    """The same content as the Markdown, as a self-contained page (figures beside it)."""
    body = []
    for line in _markdown(results, source).splitlines():
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("|---"):
            continue
        elif line.startswith("| "):
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            tag = "th" if not body or not body[-1].startswith("<tr") else "td"
            body.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
        elif line.startswith("!["):
            name = line[line.index("(") + 1:-1]
            body.append(f'<p><img src="{name}" alt="{name}"></p>')
        elif line.startswith("- "):
            body.append(f"<li>{html.escape(line[2:])}</li>")
        elif line.startswith("**"):
            head, rest = line[2:].split("**", 1)
            body.append(f"<p><strong>{html.escape(head)}</strong>{html.escape(rest)}</p>")
        elif line:
            body.append(f"<p>{html.escape(line)}</p>")
    page, in_table = [], False
    for item in body:
        if item.startswith("<tr") and not in_table:
            page.append("<table>")
            in_table = True
        if not item.startswith("<tr") and in_table:
            page.append("</table>")
            in_table = False
        page.append(item)
    if in_table:
        page.append("</table>")
    style = ("body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse;font-size:.85em}td,th{border:1px solid #ccc;padding:3px 6px}"
             "img{max-width:100%}")
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>Analysis</title><style>{style}</style>"
            f"</head><body>{''.join(page)}</body></html>")
