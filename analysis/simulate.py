"""Simulated participants in the export's row type (analysis/columns.py): ``responses`` typed, as the analysis
reads an export (what Monte Carlo loops feed the analysis), ``simulate`` as the export's text (what the command
writes).

By default each participant sees every test stimulus of both tasks (in both speakers'
halves), 3 + 3 training trials and 2 attention checks, with the target's side random.
With ``per_participant`` each sees that many stimuli of each task, half per speaker,
allocated least-shown-first (``allocation="balanced"``, as the server does) or with
fixed unequal weights (``"skewed"``: the most-shown stimulus drawn ~6× as often as the
least). The chance of the outcome (task 1: taking the generated motion for real; task 2:
choosing the matched one) is logit⁻¹(logit(rate) + u_participant + v_stimulus) with
normal u, v, plus ``side_bias`` on the logit of choosing the left option. Inattentive
participants are half random clickers and half always-left; attentive ones pass every
attention check; whoever fails two checks is stopped there, as the server does.
``interrupted`` marks a share of test trials interrupted; ``dropout`` makes a share
of participants leave at a random trial; ``unfetched``, ``stalled`` and ``hidden`` mark
shares of test trials whose clip never loaded, whose playback stalled, or whose page
was hidden (the export's media_requested_at, stall_ms, hidden_ms).

    python -m analysis.simulate --participants 100 --stimuli-per-task 20 --turing-rate 0.525 \
        --match-rate 0.65 --sd-participant 0.4 --sd-stimulus 0.4 --seed 1 --out responses.csv
    python -m analysis.simulate … --systems A:0.45:0.7 B:0.3:0.6 --out responses.csv
"""
import argparse
import sys
from collections.abc import Callable
from typing import Any, NoReturn

import numpy as np
import pandas as pd
from scipy.special import expit, logit

from stimuli.tasks import TASKS, TESTED

from . import columns
from .data import as_text

SPEAKERS = ("JO", "JG")
START = np.datetime64("2026-01-01T00:00:00", "s")
ALLOCATIONS = ("balanced", "skewed")
CHECK = next(task for task in TASKS if not task.tested)  # the trials no hypothesis is tested on
ATTENTIVE, RANDOM, LEFT = range(3)  # the kinds of participant: attentive, random clickers, always-left


def _allocate(rng: np.random.Generator, count: int, per_participant: int | None, shown: np.ndarray,
              weights: np.ndarray | None) -> np.ndarray:
    """The stimuli (indices < count) one participant sees, half from each speaker (index parity)."""
    if per_participant is None or per_participant >= count:
        return rng.permutation(count)
    chosen = []
    for speaker in range(2):
        pool = np.arange(speaker, count, 2)
        take = min(len(pool), per_participant // 2 + (speaker < per_participant % 2))
        if weights is None:
            order = np.lexsort((rng.random(len(pool)), shown[pool]))
            chosen += list(pool[order[:take]])
        else:
            chosen += list(rng.choice(pool, take, replace=False, p=weights[pool] / weights[pool].sum()))
    chosen_array = np.array(chosen, dtype=int)
    shown[chosen_array] += 1
    return rng.permutation(chosen_array)


def responses(participants: int, stimuli_per_task: int, turing_rate: float, match_rate: float,
              sd_participant: float = 0.0, sd_stimulus: float = 0.0, inattentive: float = 0.0, seed: int = 0,
              match_stimuli: int | None = None, training: int = 3, attention: int = 2,
              per_participant: int | None = None, allocation: str = "balanced", side_bias: float = 0.0,
              interrupted: float = 0.0, dropout: float = 0.0, unfetched: float = 0.0, stalled: float = 0.0,
              hidden: float = 0.0, systems: list[tuple[str, float, float]] | None = None) -> pd.DataFrame:
    """The responses of simulated participants, typed as ``data.parse`` returns an export, with the export's
    columns. The rates, the stimuli counts (``stimuli_per_task``, ``match_stimuli``) and each system's rates are
    given in the order of ``stimuli.tasks.TESTED`` (task 1, task 2). ``unfetched``, ``stalled`` and ``hidden``: the
    shares of test trials whose clip was never fetched, whose playback stalled (0.5–8 s), or whose page was hidden
    (0.5–20 s); the others fetched once, never stalled or hidden. ``systems``: (name, task-1 rate, task-2 rate) for
    each system, each with its own stimuli of both tasks on the same fragments, every participant seeing each
    system's (in place of ``turing_rate`` and ``match_rate``; one system "gan" when None)."""
    if allocation not in ALLOCATIONS:
        raise ValueError(f"allocation must be one of {', '.join(ALLOCATIONS)}, not {allocation!r}")
    rng = np.random.default_rng(seed)
    # Each option draws from its own stream, so turning one on leaves every other draw of the study as it was.
    extra = np.random.default_rng([seed, 1])
    systems = systems or [("gan", turing_rate, match_rate)]
    names = [name for name, _, _ in systems]
    tested = [task.name for task in TESTED]
    rates = {name: logit([system[1 + k] for system in systems]) for k, name in enumerate(tested)}
    others = np.random.default_rng([seed, 3])  # the systems after the first
    counts = dict(zip(tested, (stimuli_per_task, match_stimuli or stimuli_per_task)))
    effects = {name: rng.normal(0, sd_stimulus, counts[name]) for name in tested}
    effects = {name: np.vstack([first] + [others.normal(0, sd_stimulus, len(first)) for _ in names[1:]])
               for name, first in effects.items()}
    shown = {(name, k): np.zeros(n, dtype=int) for name, n in counts.items() for k in range(len(names))}
    weights = {name: extra.permutation(np.geomspace(1, 6, n)) if allocation == "skewed" else None
               for name, n in counts.items()}
    code = {task.name: k for k, task in enumerate(TASKS)}
    check = code[CHECK.name]
    target_is_outcome_of = np.array([task.outcome_is_target for task in TASKS])
    # Each trial's logit rate and stimulus effect, by task, system and stimulus (0 for attention checks).
    rate_of = np.zeros((len(TASKS), len(names)))
    effect_of = np.zeros((len(TASKS), len(names), max(counts.values())))
    for name in tested:
        rate_of[code[name]] = rates[name]
        effect_of[code[name], :, :counts[name]] = effects[name]
    # A plan's rows: (task, training, stimulus index, system); training first, each task's in the order of TESTED.
    trained = np.array([(code[name], 1, k, 0) for name in tested for k in range(training)], dtype=int).reshape(-1, 4)
    streams = [rng] + [others] * (len(names) - 1)
    test_tasks = np.tile([code[name] for name in tested], len(names))
    test_systems = np.repeat(np.arange(len(names)), len(tested))
    # The loop makes each participant's draws, in the order studies have always drawn them; what follows from them
    # is computed after it, for everyone at once.
    u, kinds, seen, checks_at, lengths, leave = np.zeros(participants), [], [], [], [], []
    sides, coins, outcomes, cuts = [], [], [], []
    for p in range(participants):
        u[p] = rng.normal(0, sd_participant)
        kind = ATTENTIVE
        if rng.random() < inattentive:
            kind = RANDOM if rng.random() < 0.5 else LEFT
        kinds.append(kind)
        shown_now = [draws.permutation(counts[name]) if per_participant is None else
                     _allocate(extra, counts[name], per_participant, shown[name, system], weights[name])
                     for system, draws in enumerate(streams) for name in tested]
        seen += shown_now
        planned = len(trained) + sum(len(stimuli) for stimuli in shown_now)
        at: list[int] = []  # where the attention checks end up, each inserted into the plan as it then was
        for k in range(attention):
            position = len(trained) + int(rng.integers(0, planned + k - len(trained) + 1))
            at = [q + (q >= position) for q in at] + [position]
        checks_at.append(at)
        length = planned + attention
        lengths.append(length)
        sides.append(rng.random(length))
        coins.append(rng.random(length))
        if kind == ATTENTIVE:
            outcomes.append(rng.random(length))
        leave.append(int(extra.integers(1, length)) if dropout and extra.random() < dropout else length)
        if interrupted:
            cuts.append(extra.random(length))
    lengths_of = np.array(lengths)
    start = np.cumsum(lengths_of) - lengths_of
    order = np.repeat(np.arange(participants), lengths_of)
    position_of = np.arange(len(order)) - start[order]
    check_rows = np.array([begin + q for begin, at in zip(start, checks_at) for q in at], dtype=int)
    is_check = np.zeros(len(order), dtype=bool)
    is_check[check_rows] = True
    # Each participant's plan without the checks: the training rows, then the test rows (stimuli in the order seen).
    sizes = np.array([len(stimuli) for stimuli in seen], dtype=int)
    planned_of = lengths_of - attention
    is_trained = np.arange(planned_of.sum()) - np.repeat(np.cumsum(planned_of) - planned_of, planned_of) < len(trained)
    base = np.empty((planned_of.sum(), 4), dtype=int)
    base[is_trained] = np.tile(trained, (participants, 1))
    base[~is_trained] = np.column_stack([np.repeat(np.tile(test_tasks, participants), sizes),
                                         np.zeros(sizes.sum(), dtype=int),
                                         np.concatenate(seen) if seen else np.zeros(0, dtype=int),
                                         np.repeat(np.tile(test_systems, participants), sizes)])
    plan = np.empty((len(order), 4), dtype=int)
    plan[~is_check] = base
    plan[check_rows] = np.column_stack([np.full(len(check_rows), check), np.zeros(len(check_rows), dtype=int),
                                        np.tile(np.arange(attention), participants),
                                        np.zeros(len(check_rows), dtype=int)])
    task, is_training, index, of = plan.T
    is_training = is_training.astype(bool)
    kind_of = np.array(kinds, dtype=int)[order]
    target_is_outcome = target_is_outcome_of[task]
    target_left = np.concatenate(sides) < 0.5
    test = ~is_training & ~is_check
    effect = np.zeros(len(order))
    effect[test] = effect_of[task[test], of[test], index[test]]
    rate = rate_of[task, of]
    if side_bias:
        # A left bias favours whichever option is on the left: the outcome's when it is there.
        outcome_left = np.where(target_is_outcome, target_left, ~target_left)
        rate = rate + np.where(outcome_left, side_bias, -side_bias)
    attentive = kind_of == ATTENTIVE
    drawn = np.zeros(len(order))
    if outcomes:
        drawn[attentive] = np.concatenate(outcomes)
    outcome = drawn < expit(rate + u[order] + effect)
    chose_target = np.where(target_is_outcome, outcome, ~outcome)
    chose_target[attentive & is_check] = True
    chose_target = np.where(kind_of == RANDOM, np.concatenate(coins) < 0.5,
                            np.where(kind_of == LEFT, target_left, chose_target))
    # Whoever fails a second attention check is stopped there; a dropout leaves at the trial drawn.
    failing = is_check & ~chose_target
    failures = np.cumsum(failing, dtype=int)
    failures = failures - np.concatenate([[0], failures])[start][order]  # each participant's own count
    stop = lengths_of.copy()
    second = failing & (failures == 2)
    stop[order[second]] = position_of[second] + 1
    keep = position_of < np.minimum(stop, leave)[order]
    cut = np.concatenate(cuts) < interrupted if interrupted else np.zeros(len(order), dtype=bool)
    cut = (cut & ~is_check & ~is_training)[keep]
    task, is_training, index, of, order = task[keep], is_training[keep], index[keep], of[keep], order[keep]
    target_left, chose_target, trial_index = target_left[keep], chose_target[keep], position_of[keep]
    n = len(order)
    is_check = task == check
    failed = np.zeros(participants, dtype=bool)
    failed[order[is_check & ~chose_target]] = True
    system = np.array(names, dtype=object)[of]
    several = len(names) > 1

    def pair(training: int, task: int, system: int, k: int) -> str:
        of_system = f"-{names[system]}-" if several else "-"
        return f"{'train-' if training else ''}{TASKS[task].name}{of_system}{k:03d}"

    trials = np.column_stack([is_training, task, of, index])
    side_names = np.array(["right", "left"], dtype=object)
    target, other = side_names[target_left.astype(int)], side_names[(~target_left).astype(int)]
    # The target's condition: the task's fixed one, or the system's own motion (None).
    target_condition = _labels(np.column_stack([task, of]), lambda t, s: TASKS[t].target or names[s])
    playback = np.random.default_rng([seed, 2])  # its own stream, as the options' draws
    test = ~is_training & ~is_check
    never = test & (playback.random(n) < unfetched)
    stall = np.where(test & ~never & (playback.random(n) < stalled), playback.integers(500, 8000, n), 0)
    away = np.where(test & ~never & (playback.random(n) < hidden), playback.integers(500, 20000, n), 0)
    served = 1200 * order + 20 * trial_index  # seconds after START
    started = _iso(served + 1)
    simulated: dict[str, Any] = {
        "participant": _labels(order[:, None], lambda p: f"p{p:04d}"),
        "trial_index": _labels(trial_index[:, None], str), "training": is_training,
        "task": np.array([kind.name for kind in TASKS], dtype=object)[task],
        "speaker": np.array(SPEAKERS, dtype=object)[index % 2], "fragment": _labels(index[:, None], "f{:03d}".format),
        "stimulus": _labels(np.column_stack([trials, target_left]),
                            lambda *trial: f"{pair(*trial[:4])}-{'left' if trial[4] else 'right'}"),
        "pair": _labels(trials, pair), "left": np.where(target_left, target_condition, system),
        "right": np.where(target_left, system, target_condition), "target_side": target,
        "chosen_side": np.where(chose_target, target, other), "chose_target": chose_target,
        "served_at": _iso(served), "started_at": started, "ended_at": _iso(served + 13),
        "answered_at": _iso(served + 15), "interrupted": cut, "attention_failed": failed[order],
        "media_requested_at": np.where(never, "", started), "media_bytes": np.where(never, 0, 1_800_000),
        "stalls": (stall > 0).astype(int), "stall_ms": stall, "hidden_ms": away,
        "system": np.where(is_check, "", system),
    }
    return _typed(simulated, n)


def _labels(rows: np.ndarray, label: Callable[..., str]) -> np.ndarray:
    """``label(*row)`` for each row of ``rows`` (n, m) int, as an object array (n,) of str: each distinct row is
    formatted once (a study has a few hundred distinct stimuli, participants or trial numbers, not thousands)."""
    shape = tuple(rows.max(axis=0) + 1)
    distinct, inverse = np.unique(np.ravel_multi_index(tuple(rows.T), shape), return_inverse=True)
    return np.array([label(*row) for row in zip(*np.unravel_index(distinct, shape))], dtype=object)[inverse]


_CLOCK = np.array([f"T{hour:02d}:{minute:02d}:" for hour in range(24) for minute in range(60)], dtype=object)
_SECONDS = np.array([f"{second:02d}+00:00" for second in range(60)], dtype=object)


def _iso(seconds: np.ndarray) -> np.ndarray:
    """START + ``seconds`` (n,) int as the export writes a time (ISO 8601 to the second, with the offset), as an
    object array of str: the date and the clock from tables, not one formatted datetime each."""
    midnight = START.astype("datetime64[D]")
    day, second = np.divmod(seconds + (START - midnight).astype(int), 86400)
    dates = np.datetime_as_string(midnight + np.arange(day.max() + 1), unit="D").astype(object)
    return dates[day] + _CLOCK[second // 60] + _SECONDS[second % 60]


def _typed(simulated: dict[str, Any], n: int) -> pd.DataFrame:
    """The simulated values as a frame of the export's columns, typed by their declared kind; a ``ValueError``
    naming a declared column with no simulated value, so that a new column cannot be left out unnoticed."""
    missing = [column.name for column in columns.RESPONSE
               if column.name not in simulated and column.simulated is None]
    if missing:
        raise ValueError(f"the simulator has no value for the export's column(s) {', '.join(missing)}: simulate "
                         "them in analysis/simulate.py, or give a constant simulated= in analysis/columns.py")
    data: dict[str, Any] = {}
    for column in columns.RESPONSE:
        value = simulated.get(column.name, column.simulated)
        if column.kind == columns.BOOLEAN:
            data[column.name] = (np.full(n, value == "true") if isinstance(value, str)
                                 else np.asarray(value, dtype=bool))
        elif column.kind == columns.COUNT:
            data[column.name] = np.full(n, float(value)) if isinstance(value, str) else np.asarray(value, float)
        else:
            text = np.full(n, value, dtype=object) if isinstance(value, str) else np.asarray(value)
            # Typed as text here, once: converting the frame's columns afterwards costs more than simulating them.
            data[column.name] = text if text.dtype.kind in "bf" else pd.array(text, dtype="str")
    return pd.DataFrame(data)


def simulate(*args: Any, **options: Any) -> pd.DataFrame:
    """``responses(...)`` as the export's text, as read from a file of it: strings throughout."""
    return as_text(responses(*args, **options))


def system_rates(error: Callable[[str], NoReturn], specs: list[str]) -> list[tuple[str, float, float]]:
    """[(name, task-1 rate, task-2 rate)] from NAME:TURING_RATE:MATCH_RATE specs; ``error(message)`` must raise."""
    systems = []
    for spec in specs:
        parts = spec.split(":")
        try:
            name, turing, match = parts[0].strip(), float(parts[1]), float(parts[2])
        except (IndexError, ValueError):
            error(f"--systems {spec!r}: expected NAME:TURING_RATE:MATCH_RATE, e.g. A:0.45:0.6")
        if len(parts) != 3 or not name or not (0 < turing < 1 and 0 < match < 1):
            error(f"--systems {spec!r}: expected NAME:TURING_RATE:MATCH_RATE with both rates in (0, 1)")
        systems.append((name, turing, match))
    if len({name for name, _, _ in systems}) < len(systems):
        error("--systems: each system needs its own name")
    return systems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.simulate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--participants", type=int, required=True)
    parser.add_argument("--stimuli-per-task", type=int, required=True)
    parser.add_argument("--turing-rate", type=float, default=None, help="true rate of taking generated for real")
    parser.add_argument("--match-rate", type=float, default=None, help="true rate of choosing the matched motion")
    parser.add_argument("--systems", nargs="+", default=None, metavar="NAME:TURING_RATE:MATCH_RATE",
                        help="several systems, each with its true rates (in place of --turing-rate, --match-rate)")
    parser.add_argument("--sd-participant", type=float, default=0.0, help="SD of participant effects (logit)")
    parser.add_argument("--sd-stimulus", type=float, default=0.0, help="SD of stimulus effects (logit)")
    parser.add_argument("--inattentive", type=float, default=0.0, help="share of inattentive participants")
    parser.add_argument("--per-participant", type=int, default=None,
                        help="stimuli of each task each participant sees (default: all)")
    parser.add_argument("--allocation", choices=ALLOCATIONS, default="balanced")
    parser.add_argument("--side-bias", type=float, default=0.0, help="logit added to choosing the left option")
    parser.add_argument("--interrupted", type=float, default=0.0, help="share of test trials interrupted")
    parser.add_argument("--dropout", type=float, default=0.0, help="share of participants who leave early")
    parser.add_argument("--unfetched", type=float, default=0.0, help="share of test trials whose clip never loaded")
    parser.add_argument("--stalled", type=float, default=0.0, help="share of test trials whose playback stalled")
    parser.add_argument("--hidden", type=float, default=0.0, help="share of test trials with the page hidden")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    systems = system_rates(parser.error, args.systems) if args.systems else None
    if systems:
        if args.turing_rate is not None or args.match_rate is not None:
            parser.error("give either --systems or --turing-rate and --match-rate, not both")
        args.turing_rate, args.match_rate = systems[0][1], systems[0][2]
    elif args.turing_rate is None or args.match_rate is None:
        parser.error("--turing-rate and --match-rate are required (or --systems)")
    for name in ("turing_rate", "match_rate", "inattentive", "interrupted", "dropout", "unfetched", "stalled",
                 "hidden"):
        value = getattr(args, name)
        if not 0 <= value <= 1 or (name.endswith("rate") and value in (0, 1)):
            parser.error(f"--{name.replace('_', '-')} must lie between 0 and 1, not {value}")
    if args.participants < 1 or args.stimuli_per_task < 1 or (args.per_participant is not None
                                                              and args.per_participant < 1):
        parser.error("--participants, --stimuli-per-task and --per-participant must be at least 1")
    frame = simulate(args.participants, args.stimuli_per_task, args.turing_rate, args.match_rate,
                     args.sd_participant, args.sd_stimulus, args.inattentive, args.seed,
                     per_participant=args.per_participant, allocation=args.allocation, side_bias=args.side_bias,
                     interrupted=args.interrupted, dropout=args.dropout, unfetched=args.unfetched,
                     stalled=args.stalled, hidden=args.hidden, systems=systems)
    frame.to_csv(args.out, index=False, encoding="utf-8")
    print(f"{len(frame)} responses of {args.participants} simulated participants to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
