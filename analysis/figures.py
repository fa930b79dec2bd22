"""The report's figures, as PNG bytes: rates per task and speaker, per-stimulus rates, per-participant rates."""
import io
from typing import TYPE_CHECKING

import matplotlib

from stimuli.tasks import TESTED, task

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

if TYPE_CHECKING:
    from .results import ParticipantRates, Rate, StimulusRate

SPEAKER_MARKERS = "osD^v<>"


def _title(name: str) -> str:
    """The task's title in the figures, e.g. "task 1: generated taken for real"."""
    return f"{task(name).label}: {task(name).outcome}"


def _png(fig: "plt.Figure", dpi: int = 120) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    return buffer.getvalue()


def rates(rows: "tuple[Rate, ...]") -> bytes:
    """A bar per task for all speakers and one per speaker: the headline estimate with its model-based 95 % CI.
    With several systems, a panel per task (all speakers, then each speaker) with a bar per system."""
    if len({row.system for row in rows}) > 1:
        return _system_rates(rows)
    fig, ax = plt.subplots(figsize=(max(4.5, 1.25 * len(rows)), 3.8))
    for x, row in enumerate(rows):
        value = row.estimate if row.estimate is not None else row.rate
        overall = row.speaker is None
        ax.bar(x, value, color=task(row.task).colour, alpha=1.0 if overall else 0.6,
               edgecolor="#222" if overall else "none")
        if row.ci_low is not None and row.ci_high is not None:
            ax.errorbar(x, value, yerr=[[value - row.ci_low], [row.ci_high - value]], color="#222", capsize=4)
        ax.text(x, 0.02, f"n={row.n_responses}\n{row.n_participants} p.", ha="center", va="bottom",
                fontsize=7, color="white")
    ax.set_xticks(range(len(rows)),
                  [f"{'all' if r.speaker is None else r.speaker}\n{task(r.task).label}" for r in rows],
                  fontsize=8)
    ax.axhline(0.5, color="#444", lw=1, ls="--")
    ax.set_ylim(0, 1)
    ax.set_ylabel("rate (headline estimate, 95% CI)")
    ax.set_title(" · ".join(_title(t.name).capitalize() for t in TESTED) + "\n"
                 "dark edge: all speakers; n = responses, p. = participants", fontsize=8)
    fig.tight_layout()
    return _png(fig)


def _system_rates(rows: "tuple[Rate, ...]") -> bytes:
    tasks = [t.name for t in TESTED if any(r.task == t.name for r in rows)]
    speakers: list[str | None] = [None, *sorted({r.speaker for r in rows if r.speaker is not None})]
    systems = sorted({r.system for r in rows})
    fig, axes = plt.subplots(len(tasks), len(speakers), squeeze=False, sharey=True,
                             figsize=(max(4.0, 0.55 * len(systems) + 1.2) * len(speakers), 3.2 * len(tasks)))
    for i, name in enumerate(tasks):
        for j, speaker in enumerate(speakers):
            ax = axes[i][j]
            by_system = {r.system: r for r in rows if r.task == name and r.speaker == speaker}
            for x, system in enumerate(systems):
                row = by_system.get(system)
                if row is None:
                    continue
                value = row.estimate if row.estimate is not None else row.rate
                ax.bar(x, value, color=task(name).colour, alpha=1.0 if speaker is None else 0.6)
                if row.ci_low is not None and row.ci_high is not None:
                    ax.errorbar(x, value, yerr=[[value - row.ci_low], [row.ci_high - value]], color="#222",
                                capsize=3)
                ax.text(x, 0.02, f"n={row.n_responses}", ha="center", va="bottom", fontsize=6, color="white",
                        rotation=90)
            ax.set_xticks(range(len(systems)), systems, fontsize=7, rotation=45 if len(systems) > 4 else 0)
            ax.axhline(0.5, color="#444", lw=1, ls="--")
            ax.set_ylim(0, 1)
            ax.set_title(f"{_title(name)}\n{'all speakers' if speaker is None else 'speaker ' + speaker}",
                         fontsize=8)
        axes[i][0].set_ylabel("rate (headline estimate, 95% CI)", fontsize=8)
    fig.tight_layout()
    return _png(fig)


def stimuli(per_stimulus: "dict[str, tuple[StimulusRate, ...]]", overall: dict[str, float | None]) -> bytes:
    """Per stimulus: rate and Wilson 95 % interval, marker by speaker, n in the label, the overall estimate."""
    tasks = [t.name for t in TESTED if per_stimulus.get(t.name)]
    tall = max([len(per_stimulus[t]) for t in tasks] + [10])
    fig, axes = plt.subplots(1, max(1, len(tasks)), figsize=(6.5 * max(1, len(tasks)), 1.4 + 0.16 * tall),
                             squeeze=False)
    for ax, name in zip(axes[0], tasks):
        rows = sorted(per_stimulus[name], key=lambda r: (r.rate, r.pair))
        speakers = sorted({r.speaker for r in rows})
        for index, speaker in enumerate(speakers):
            ys = [y for y, r in enumerate(rows) if r.speaker == speaker]
            chosen = [rows[y] for y in ys]
            ax.errorbar([r.rate for r in chosen], ys, fmt=SPEAKER_MARKERS[index % len(SPEAKER_MARKERS)], ms=4,
                        xerr=[[max(0.0, r.rate - r.wilson_low) for r in chosen],
                              [max(0.0, r.wilson_high - r.rate) for r in chosen]],
                        label=f"speaker {speaker}", clip_on=False)
        ax.axvline(0.5, color="#444", lw=1, ls="--", label="50%")
        estimate = overall.get(name)
        if estimate is not None:
            ax.axvline(estimate, color="#c33", lw=1.2, label=f"overall estimate {100 * estimate:.1f}%")
        ax.set_yticks(range(len(rows)), [f"{r.pair} (n={r.n})" for r in rows], fontsize=6)
        ax.set_xlim(-0.04, 1.04)
        ax.set_ylim(-1, len(rows))
        ax.set_xlabel("rate (95% Wilson interval)")
        ax.set_ylabel("stimulus (responses)")
        ax.set_title(f"{_title(name)}: per stimulus", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return _png(fig, dpi=110)


def participants(per_task: "dict[str, ParticipantRates]") -> bytes:
    """Histograms of each participant's own rate, per task."""
    tasks = [t.name for t in TESTED if t.name in per_task]
    fig, axes = plt.subplots(1, max(1, len(tasks)), figsize=(4.5 * max(1, len(tasks)), 3.2), squeeze=False)
    for ax, name in zip(axes[0], tasks):
        ax.hist(per_task[name].rates, bins=[i / 20 for i in range(21)], color=task(name).colour, edgecolor="white")
        ax.axvline(0.5, color="#444", lw=1, ls="--")
        ax.set_xlim(0, 1)
        ax.set_xlabel("participant's own rate")
        ax.set_ylabel("participants")
        ax.set_title(f"{_title(name)} (n = {per_task[name].n})", fontsize=9)
    fig.tight_layout()
    return _png(fig)
