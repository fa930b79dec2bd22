"""The report's figures, as SVG bytes: rates per task and speaker, per-stimulus rates, per-participant rates."""
from typing import TYPE_CHECKING

from stimuli.tasks import TESTED, task

from .svg import MARKERS, Canvas, Panel, text_width

if TYPE_CHECKING:
    from .results import ParticipantRates, Rate, StimulusRate

SPEAKER_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"]
ESTIMATE_COLOUR = "#c33"
RATE_TICKS = [0.0, 0.25, 0.5, 0.75, 1.0]
RATE_LABELS = ["0", "0.25", "0.5", "0.75", "1"]


def _title(name: str) -> str:
    """The task's title in the figures, e.g. "task 1: generated taken for real"."""
    return f"{task(name).label}: {task(name).outcome}"


def _value(row: "Rate") -> float:
    return row.estimate if row.estimate is not None else row.rate


def _rate_bars(panel: Panel, rows: "list[Rate]", labels: list[str], colour: str, opacity: float,
               edges: list[bool] | None = None) -> None:
    """One bar per row, the headline estimate (the raw rate where it was not computed) with its 95 % CI."""
    panel.frame()
    panel.hline(0.5)
    for x, row in enumerate(rows):
        panel.bar(x, _value(row), 0.35, colour, opacity, "#222" if edges and edges[x] else None)
        if row.ci_low is not None and row.ci_high is not None:
            panel.vertical_interval(x, row.ci_low, row.ci_high)
    panel.yticks(RATE_TICKS, RATE_LABELS)
    panel.xticks(list(range(len(rows))), labels, size=9, rotate=any(text_width(label, 9) > panel.width /
                                                                     max(1, len(rows)) for label in labels))


def rates(rows: "tuple[Rate, ...]") -> bytes:
    """A bar per task for all speakers and one per speaker: the headline estimate with its model-based 95 % CI,
    responses and participants under each bar. With several systems, a panel per task (all speakers, then each
    speaker) with a bar per system."""
    if len({row.system for row in rows}) > 1:
        return _system_rates(rows)
    width = max(320.0, 80.0 * len(rows))
    canvas = Canvas(width + 90, 360, "Rates per task and speaker: headline estimate and 95% CI")
    panel = Panel(canvas, 70, 50, width, 220, (-0.6, len(rows) - 0.4), (0, 1))
    labels = [f"{'all' if r.speaker is None else r.speaker}\n{task(r.task).label}\nn={r.n_responses}, "
              f"{r.n_participants} p." for r in rows]
    panel.frame()
    panel.hline(0.5)
    for x, row in enumerate(rows):
        overall = row.speaker is None
        panel.bar(x, _value(row), 0.35, task(row.task).colour, 1.0 if overall else 0.6, "#222" if overall else None)
        if row.ci_low is not None and row.ci_high is not None:
            panel.vertical_interval(x, row.ci_low, row.ci_high)
    panel.yticks(RATE_TICKS, RATE_LABELS)
    panel.xticks(list(range(len(rows))), labels, size=9)
    panel.ylabel("rate (headline estimate, 95% CI)", 45)
    panel.title(" · ".join(_title(t.name).capitalize() for t in TESTED) + "\n"
                "dark edge: all speakers; n = responses, p. = participants", size=10)
    return canvas.svg()


def _system_rates(rows: "tuple[Rate, ...]") -> bytes:
    tasks = [t.name for t in TESTED if any(r.task == t.name for r in rows)]
    speakers: list[str | None] = [None, *sorted({r.speaker for r in rows if r.speaker is not None})]
    systems = sorted({r.system for r in rows})
    width, height, gap_x, gap_y, left, top = max(200.0, 50.0 * len(systems) + 40), 170.0, 50.0, 110.0, 70.0, 50.0
    canvas = Canvas(left + len(speakers) * (width + gap_x), top + len(tasks) * (height + gap_y),
                    "Rates per task, speaker and system: headline estimate and 95% CI")
    for i, name in enumerate(tasks):
        for j, speaker in enumerate(speakers):
            by_system = {r.system: r for r in rows if r.task == name and r.speaker == speaker}
            present = [system for system in systems if system in by_system]
            panel = Panel(canvas, left + j * (width + gap_x), top + i * (height + gap_y), width, height,
                          (-0.6, len(present) - 0.4), (0, 1))
            _rate_bars(panel, [by_system[s] for s in present],
                       [f"{s}\nn={by_system[s].n_responses}" for s in present], task(name).colour,
                       1.0 if speaker is None else 0.6)
            panel.title(f"{_title(name)}\n{'all speakers' if speaker is None else 'speaker ' + speaker}", size=10)
            if j == 0:
                panel.ylabel("rate (headline estimate, 95% CI)", 45)
    return canvas.svg()


def stimuli(per_stimulus: "dict[str, tuple[StimulusRate, ...]]", overall: dict[str, float | None]) -> bytes:
    """Per stimulus: rate and Wilson 95 % interval, marker by speaker, n in the label, the overall estimate; a panel
    per task (row) and system (column)."""
    tasks = [t.name for t in TESTED if per_stimulus.get(t.name)]
    systems = sorted({r.system for name in tasks for r in per_stimulus[name]})
    rows_of = {(name, system): sorted((r for r in per_stimulus[name] if r.system == system),
                                      key=lambda r: (r.rate, r.pair)) for name in tasks for system in systems}
    labels = {key: [f"{r.pair} (n={r.n})" for r in rows] for key, rows in rows_of.items()}
    speakers = sorted({r.speaker for name in tasks for r in per_stimulus[name]})
    style = {speaker: (MARKERS[k % len(MARKERS)], SPEAKER_COLOURS[k % len(SPEAKER_COLOURS)])
             for k, speaker in enumerate(speakers)}
    tall = max([len(rows) for rows in rows_of.values()] + [8])
    label_width = max([text_width(label, 9) for names in labels.values() for label in names] + [40.0]) + 40
    width, height, gap_y, top = 300.0, 14.0 * tall + 14, 75.0, 45.0
    canvas = Canvas(max(1, len(systems)) * (label_width + width) + 20, top + max(1, len(tasks)) * (height + gap_y),
                    "Per-stimulus rates with 95% Wilson intervals")
    several = len(systems) > 1
    for i, name in enumerate(tasks):
        estimate = overall.get(name)
        for j, system in enumerate(systems):
            rows = rows_of[name, system]
            if not rows:
                continue
            panel = Panel(canvas, label_width + j * (label_width + width), top + i * (height + gap_y), width,
                          height, (-0.04, 1.04), (-1, len(rows)))
            panel.frame()
            panel.vline(0.5)
            if estimate is not None:
                panel.vline(estimate, ESTIMATE_COLOUR, dashed=False, width=1.2)
            for y, r in enumerate(rows):
                kind, colour = style[r.speaker]
                panel.horizontal_interval(max(0.0, min(r.wilson_low, r.rate)), min(1.0, max(r.wilson_high, r.rate)),
                                          y, colour)
                canvas.marker(kind, panel.x(r.rate), panel.y(y), colour)
            panel.yticks(list(range(len(rows))), labels[name, system], size=9)
            panel.xticks(RATE_TICKS, RATE_LABELS)
            panel.xlabel("rate (95% Wilson interval)", 34)
            panel.title(f"{_title(name)}: per stimulus" + (f", system {system}" if several else ""), size=10)
            entries = [(*style[s], f"speaker {s}") for s in sorted({r.speaker for r in rows})]
            entries.append(("--", "#444", "50%"))
            if estimate is not None:
                entries.append(("-", ESTIMATE_COLOUR, f"overall estimate {100 * estimate:.1f}%"))
            panel.legend(entries)
    return canvas.svg()


def participants(per_task: "dict[str, ParticipantRates]") -> bytes:
    """Histograms of each participant's own rate (20 bins of 5 points), a panel per task (row) and system
    (column, with several)."""
    tasks = [t.name for t in TESTED if any(rates.task == t.name for rates in per_task.values())]
    systems = sorted({rates.system for rates in per_task.values()})
    width, height, gap_x, gap_y, left, top = 260.0, 150.0, 70.0, 95.0, 60.0, 45.0
    canvas = Canvas(left + max(1, len(systems)) * (width + gap_x), top + max(1, len(tasks)) * (height + gap_y),
                    "Distribution of each participant's own rate")
    for key, rates in per_task.items():
        i, j = tasks.index(rates.task), systems.index(rates.system)
        counts = [0] * 20
        for rate in rates.rates:
            counts[min(19, int(rate * 20))] += 1
        most = max(counts + [1])
        step = max(1, -(-most // 4))
        panel = Panel(canvas, left + j * (width + gap_x), top + i * (height + gap_y), width, height, (0, 1),
                      (0, 1.08 * most))
        panel.frame()
        for k, count in enumerate(counts):
            if count:
                canvas.rect(panel.x(k / 20) + 0.5, panel.y(count), panel.x(1 / 20) - panel.x(0) - 1,
                            panel.y(0) - panel.y(count), task(rates.task).colour)
        panel.vline(0.5)
        panel.yticks(list(range(0, most + 1, step)), [str(v) for v in range(0, most + 1, step)])
        panel.xticks(RATE_TICKS, RATE_LABELS)
        panel.xlabel("participant's own rate", 34)
        panel.ylabel("participants", 40)
        system = f", {rates.system}" if key != rates.task else ""
        panel.title(f"{_title(rates.task)}{system}\n(n = {rates.n})", size=10)
    return canvas.svg()
