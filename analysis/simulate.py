"""Simulated participants, written in the export's exact schema.

Each participant sees every test stimulus of both tasks (in both speakers' halves),
3 + 3 training trials and 2 attention checks, with the target's side random. The
chance of the outcome (task 1: taking the generated motion for real; task 2: choosing
the matched one) is logit⁻¹(logit(rate) + u_participant + v_stimulus) with normal u, v.
Inattentive participants are half random clickers and half always-left; attentive
ones pass every attention check.

    python -m analysis.simulate --participants 100 --stimuli-per-task 20 --turing-rate 0.525 \
        --match-rate 0.65 --sd-participant 0.4 --sd-stimulus 0.4 --seed 1 --out responses.csv
"""
import argparse

import numpy as np
import pandas as pd
from scipy.special import expit, logit

from .data import COLUMNS

SPEAKERS = ("JO", "JG")
START = np.datetime64("2026-01-01T00:00:00", "s")


def simulate(participants, stimuli_per_task, turing_rate, match_rate, sd_participant=0.0, sd_stimulus=0.0,
             inattentive=0.0, seed=0, match_stimuli=None, training=3, attention=2):
    """A DataFrame of responses with the export's columns."""
    rng = np.random.default_rng(seed)
    counts = {"turing": stimuli_per_task, "match": match_stimuli or stimuli_per_task}
    effects = {"turing": rng.normal(0, sd_stimulus, counts["turing"]), "match": rng.normal(0, sd_stimulus, counts["match"])}
    parts = []
    for p in range(participants):
        u = rng.normal(0, sd_participant)
        kind = "attentive"
        if rng.random() < inattentive:
            kind = "random" if rng.random() < 0.5 else "left"
        plan = [("turing", True, k) for k in range(training)] + [("match", True, k) for k in range(training)]
        plan += [("turing", False, k) for k in rng.permutation(counts["turing"])]
        plan += [("match", False, k) for k in rng.permutation(counts["match"])]
        for k in range(attention):
            plan.insert(2 * training + int(rng.integers(0, len(plan) - 2 * training + 1)), ("attention", False, k))
        task = np.array([t for t, _, _ in plan])
        is_training = np.array([tr for _, tr, _ in plan])
        k = np.array([kk for _, _, kk in plan])
        target_left = rng.random(len(plan)) < 0.5
        coin = rng.random(len(plan)) < 0.5
        if kind == "random":
            chose_target = coin
        elif kind == "left":
            chose_target = target_left
        else:
            effect = np.zeros(len(plan))
            for name in ("turing", "match"):
                test = (task == name) & ~is_training
                effect[test] = effects[name][k[test]]
            rate = np.where(task == "turing", logit(turing_rate), logit(match_rate))
            outcome = rng.random(len(plan)) < expit(rate + u + effect)
            chose_target = np.where(task == "turing", ~outcome, outcome)
            chose_target[task == "attention"] = True
        parts.append({"participant": np.full(len(plan), f"p{p:04d}"), "trial_index": np.arange(len(plan)),
                      "task": task, "is_training": is_training, "k": k, "target_left": target_left,
                      "chose_target": chose_target, "order": np.full(len(plan), p)})
    frame = pd.DataFrame({name: np.concatenate([part[name] for part in parts]) for name in parts[0]})
    failed = frame[(frame.task == "attention") & ~frame.chose_target].participant.unique()
    pair = np.where(frame.is_training, "train-", "") + frame.task + "-" + frame.k.map("{:03d}".format)
    target = np.where(frame.target_left, "left", "right")
    other = np.where(frame.target_left, "right", "left")
    conditions = {"turing": ("ground_truth", "gan"), "match": ("gan", "gan"), "attention": ("still", "gan")}
    target_condition = frame.task.map({t: c[0] for t, c in conditions.items()})
    other_condition = frame.task.map({t: c[1] for t, c in conditions.items()})
    served = START + (1200 * frame.order.to_numpy() + 20 * frame.trial_index.to_numpy()).astype("timedelta64[s]")

    def iso(times):
        return np.char.add(np.datetime_as_string(times, unit="s"), "+00:00")

    out = pd.DataFrame({
        "study": "simulated", "participant": frame.participant, "platform": "simulated",
        "trial_index": frame.trial_index, "training": np.where(frame.is_training, "true", "false"), "task": frame.task,
        "speaker": np.array(SPEAKERS)[frame.k % 2], "fragment": "f" + frame.k.map("{:03d}".format),
        "stimulus": pair + "-" + target, "pair": pair,
        "left": np.where(frame.target_left, target_condition, other_condition),
        "right": np.where(frame.target_left, other_condition, target_condition), "target_side": target,
        "chosen_side": np.where(frame.chose_target, target, other),
        "chose_target": np.where(frame.chose_target, "true", "false"),
        "served_at": iso(served), "started_at": iso(served + np.timedelta64(1, "s")),
        "ended_at": iso(served + np.timedelta64(13, "s")), "answered_at": iso(served + np.timedelta64(15, "s")),
        "response_ms": 2000,
        "interrupted": "false", "attention_failed": np.where(frame.participant.isin(failed), "true", "false"),
    })
    return out[COLUMNS]


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m analysis.simulate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--participants", type=int, required=True)
    parser.add_argument("--stimuli-per-task", type=int, required=True)
    parser.add_argument("--turing-rate", type=float, required=True, help="true rate of taking generated for real")
    parser.add_argument("--match-rate", type=float, required=True, help="true rate of choosing the matched motion")
    parser.add_argument("--sd-participant", type=float, default=0.0, help="SD of participant effects (logit)")
    parser.add_argument("--sd-stimulus", type=float, default=0.0, help="SD of stimulus effects (logit)")
    parser.add_argument("--inattentive", type=float, default=0.0, help="share of inattentive participants")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    for name in ("turing_rate", "match_rate", "inattentive"):
        value = getattr(args, name)
        if not 0 <= value <= 1 or (name != "inattentive" and value in (0, 1)):
            parser.error(f"--{name.replace('_', '-')} must lie between 0 and 1, not {value}")
    frame = simulate(args.participants, args.stimuli_per_task, args.turing_rate, args.match_rate,
                     args.sd_participant, args.sd_stimulus, args.inattentive, args.seed)
    frame.to_csv(args.out, index=False)
    print(f"{len(frame)} responses of {args.participants} simulated participants to {args.out}")


if __name__ == "__main__":
    main()
