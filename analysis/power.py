"""Design planning: power of the headline test and of the equivalence test (task 1's), by formula and by simulation.

On the logit scale the headline estimate's variance is about
    SE² = σs²/S + σp²/P + 1 / (P·k·p(1−p))
(each participant sees k of the S stimuli, k = S by default; allocated evenly, each stimulus gets P·k/S answers,
each participant's effect still averages over the P of them and each stimulus's over the S); the headline test is
a t test with min(P, S) − 1 degrees of freedom, so its power comes from the noncentral t. The equivalence
test's power counts that its standard error is estimated too: with the estimate normal and
the SE's square a scaled χ² on those df, TOST holds when both one-sided t tests reject, so
its power is the normal probability of the estimate lying within the bounds shrunk by
t·(estimated SE), averaged over the SE's distribution (treating the SE as known understates
it about 2× at the paper's setting).

A pairwise comparison of two systems (every participant sees k of the S stimuli of each) differs on the logit
scale by logit(p₁) − logit(p₂) with variance 2σs²/S + 1/(P·k·p₁(1−p₁)) + 1/(P·k·p₂(1−p₂)) (a participant's own effect is
shared by both systems, so it cancels), t with min(P, S) − 1 df; with K systems the analysis tests each pair at
α / (K(K−1)/2), the power of a pair whose difference is the only one.

    python -m analysis.power --participants 100 --stimuli 20 --sd-participant 0.4 --sd-stimulus 0.4 \
        --rate 0.525 [--per-participant 7] [--margin 0.05] [--simulations 200] [--compare-rate 0.4 [--systems 3]]
"""
import argparse
import sys
from dataclasses import dataclass

import numpy as np
from scipy import integrate, special, stats
from scipy.special import expit, logit

from stimuli.tasks import TESTED

from .data import apply_exclusions
from .simulate import responses
from .stats import clustered_logit, equivalence, system_model

# Task 1: the first of TESTED, so the simulator gives it the rate and the stimuli (the other task 0.5 and 2).
EQUIVALENCE_TASK = next(task for task in TESTED if task.equivalence)


@dataclass(frozen=True)
class Power:
    headline: float
    equivalence: float
    se: float
    df: int


def formula(participants: int, stimuli: int, sd_participant: float, sd_stimulus: float, rate: float,
            margin: float = 0.05, alpha: float = 0.05, per_participant: int | None = None) -> Power:
    """``per_participant``: the stimuli of the task each participant sees (None: all)."""
    theta = logit(rate)
    seen = min(per_participant or stimuli, stimuli)
    se = np.sqrt(sd_stimulus ** 2 / stimuli + sd_participant ** 2 / participants
                 + 1 / (participants * seen * rate * (1 - rate)))
    df = max(1, min(participants, stimuli) - 1)
    critical = stats.t.ppf(1 - alpha / 2, df)
    headline = stats.nct.sf(critical, df, theta / se) + stats.nct.cdf(-critical, df, theta / se)
    return Power(float(headline), _tost_power(theta, se, df, logit(0.5 + margin), alpha), float(se), int(df))


def _tost_power(theta: float, se: float, df: float, bound: float, alpha: float) -> float:
    """P(both one-sided t tests reject) for an estimate ~ N(theta, se²) and an SE estimate ~ se·√(χ²_df / df)."""
    critical = stats.t.ppf(1 - alpha, df)

    def given(x: float) -> float:
        half = critical * se * np.sqrt(x / df)
        # ndtr is the normal CDF stats.norm.cdf computes, without its argument checks (quad calls this often).
        inside = special.ndtr((bound - half - theta) / se) - special.ndtr((-bound + half - theta) / se)
        return max(0.0, float(inside)) * float(stats.chi2.pdf(x, df))

    # Equivalence is possible only while the shrunk bounds still enclose something: x < df·(bound / (t·se))².
    limit = df * (bound / (critical * se)) ** 2
    return float(integrate.quad(given, 0, limit, limit=200)[0])


def design_power(se: float, df: float, margin: float, alpha: float, equivalence_task: bool) -> "DesignPower":
    """The power of a headline test whose logit-scale SE and df are ``se`` and ``df`` (as observed): against a true
    rate of 0.5 + margin, of TOST at a true 0.5 (for an equivalence task), and the smallest difference from 0.5 found
    with 80 % power. They describe the design, not the observed effect."""
    critical = stats.t.ppf(1 - alpha / 2, df)
    shift = logit(0.5 + margin) / se
    headline = float(stats.nct.sf(critical, df, shift) + stats.nct.cdf(-critical, df, shift))
    tost = _tost_power(0.0, se, df, logit(0.5 + margin), alpha) if equivalence_task else None
    detectable = float(expit((critical + stats.t.ppf(0.8, df)) * se) - 0.5)
    return DesignPower(headline, tost, detectable)


@dataclass(frozen=True)
class DesignPower:
    headline: float
    equivalence: float | None
    minimum_detectable: float


def simulated(participants: int, stimuli: int, sd_participant: float, sd_stimulus: float, rate: float,
              margin: float = 0.05, alpha: float = 0.05, simulations: int = 200, seed: int = 0,
              per_participant: int | None = None) -> Power:
    """The same two powers, counted over simulated studies analysed like real ones."""
    rejected = equivalent = 0
    for k in range(simulations):
        frame = responses(participants, stimuli, rate, 0.5, sd_participant, sd_stimulus, seed=seed + k,
                          match_stimuli=2, training=0, attention=0, per_participant=per_participant)
        kept, _ = apply_exclusions(frame)
        headline = clustered_logit(kept[kept.task == EQUIVALENCE_TASK.name])
        rejected += headline.pvalue < alpha
        equivalent += equivalence(headline, margin, alpha).equivalent
    return Power(rejected / simulations, equivalent / simulations, float("nan"), min(participants, stimuli) - 1)


def pairwise(participants: int, stimuli: int, sd_stimulus: float, rate: float, other: float,
             alpha: float = 0.05, per_participant: int | None = None) -> tuple[float, float, int]:
    """(power, logit-scale SE, df) of the test that two systems' rates ``rate`` and ``other`` differ, at ``alpha``.
    The participants' SD does not enter: each participant's effect is shared by both systems and cancels."""
    seen = min(per_participant or stimuli, stimuli)
    binomial = sum(1 / (participants * seen * p * (1 - p)) for p in (rate, other))
    se = np.sqrt(2 * sd_stimulus ** 2 / stimuli + binomial)
    df = max(1, min(participants, stimuli) - 1)
    critical = stats.t.ppf(1 - alpha / 2, df)
    shift = (logit(rate) - logit(other)) / se
    return float(stats.nct.sf(critical, df, shift) + stats.nct.cdf(-critical, df, shift)), float(se), int(df)


def pairwise_simulated(participants: int, stimuli: int, sd_participant: float, sd_stimulus: float, rate: float,
                       other: float, alpha: float = 0.05, simulations: int = 200, seed: int = 0,
                       per_participant: int | None = None) -> float:
    """The pairwise power counted over simulated two-system studies analysed like real ones."""
    rejected = 0
    for k in range(simulations):
        frame = responses(participants, stimuli, rate, 0.5, sd_participant, sd_stimulus, seed=seed + k,
                          match_stimuli=2, training=0, attention=0, systems=[("A", rate, 0.5), ("B", other, 0.5)],
                          per_participant=per_participant)
        kept, _ = apply_exclusions(frame)
        rejected += system_model(kept[kept.task == EQUIVALENCE_TASK.name]).difference("A", "B").pvalue < alpha
    return rejected / simulations


def stimuli_needed(participants: int, sd_participant: float, sd_stimulus: float, rate: float,
                   margin: float = 0.05, alpha: float = 0.05, target: float = 0.8, which: str = "headline",
                   most: int = 2000) -> int | None:
    """The fewest stimuli (3 or more) giving the target power (by formula), or None if even ``most`` don't.

    Power grows with the stimuli (the SE shrinks, the df grow), and doubling them shrinks the SE by at most √2: so
    doubling from 3 until the target is reached, then halving the last step, finds the count a scan of 3, 4, 5, …
    finds, in about 20 evaluations (each an integral) instead of up to 2000. The small steps in power also keep the
    search clear of the very large noncentralities where scipy's noncentral t returns NaN."""

    def enough(stimuli: int) -> bool:
        power = formula(participants, stimuli, sd_participant, sd_stimulus, rate, margin, alpha)
        return bool(getattr(power, which) >= target)

    if most < 3:
        return None
    short, stimuli = 2, 3  # short: the most stimuli known to fall short of the target
    while not enough(stimuli):
        if stimuli == most:
            return None
        short, stimuli = stimuli, min(most, 2 * stimuli)
    while stimuli - short > 1:
        middle = (short + stimuli) // 2
        if enough(middle):
            stimuli = middle
        else:
            short = middle
    return stimuli


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.power", description=__doc__.split("\n\n")[0])
    parser.add_argument("--participants", type=int, required=True)
    parser.add_argument("--stimuli", type=int, required=True, help="stimuli (pairs) per task, each seen by everyone")
    parser.add_argument("--per-participant", type=int, default=None,
                        help="stimuli of the task (of each system) each participant sees (default: all)")
    parser.add_argument("--sd-participant", type=float, required=True, help="SD of participant effects (logit)")
    parser.add_argument("--sd-stimulus", type=float, required=True, help="SD of stimulus effects (logit)")
    parser.add_argument("--rate", type=float, required=True, help="the true rate (0.5 = no difference)")
    parser.add_argument("--margin", type=float, default=0.05)
    parser.add_argument("--alpha", type=float, default=0.05)
    parser.add_argument("--simulations", type=int, default=200, help="simulated studies for the check (0: none)")
    parser.add_argument("--compare-rate", type=float, default=None,
                        help="a second system's true rate: the power of telling the two apart")
    parser.add_argument("--systems", type=int, default=2,
                        help="systems compared pairwise (Bonferroni across the pairs)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.compare_rate is not None and not 0 < args.compare_rate < 1 or args.systems < 2:
        parser.error("--compare-rate must lie in (0, 1) and --systems be at least 2")
    if args.per_participant is not None and not 1 <= args.per_participant <= args.stimuli:
        parser.error("--per-participant must lie between 1 and --stimuli")
    if not 0 < args.rate < 1 or args.participants < 3 or args.stimuli < 3:
        parser.error("--rate must lie in (0, 1); --participants and --stimuli must be at least 3")
    design = (args.participants, args.stimuli, args.sd_participant, args.sd_stimulus, args.rate, args.margin,
              args.alpha)
    power = formula(*design, per_participant=args.per_participant)
    print(f"{args.participants} participants × {args.stimuli} stimuli, σp = {args.sd_participant}, "
          f"σs = {args.sd_stimulus}, true rate {args.rate}, α = {args.alpha}")
    print(f"headline test (rate ≠ 0.5):           power {power.headline:.3f} by formula "
          f"(SE {power.se:.3f} on the logit scale, t with {power.df} df)")
    print(f"equivalence test (within 0.5 ± {args.margin}):  power {power.equivalence:.3f} by formula")
    if args.simulations:
        check = simulated(*design, simulations=args.simulations, seed=args.seed,
                          per_participant=args.per_participant)
        print(f"checked by {args.simulations} simulated studies:  headline {check.headline:.3f}, "
              f"equivalence {check.equivalence:.3f}")
    for which, label in (("headline", "headline test"), ("equivalence", "equivalence test")):
        needed = stimuli_needed(args.participants, args.sd_participant, args.sd_stimulus, args.rate, args.margin,
                                args.alpha, which=which)
        print(f"stimuli needed for 80% power, {label}: {needed if needed else 'more than 2000'}")
    if args.compare_rate is not None:
        pairs = args.systems * (args.systems - 1) // 2
        base = (args.participants, args.stimuli, args.sd_stimulus, args.rate, args.compare_rate)
        paired, se, df = pairwise(*base, alpha=args.alpha, per_participant=args.per_participant)
        strict = pairwise(*base, alpha=args.alpha / pairs, per_participant=args.per_participant)[0]
        print(f"pairwise comparison, {args.rate} vs {args.compare_rate}: power {paired:.3f} by formula at α = "
              f"{args.alpha} (SE {se:.3f} on the logit scale, t with {df} df); {strict:.3f} under Bonferroni "
              f"for {args.systems} systems (α / {pairs})")
        if args.simulations:
            counted = pairwise_simulated(args.participants, args.stimuli, args.sd_participant, args.sd_stimulus,
                                         args.rate, args.compare_rate, args.alpha, args.simulations, args.seed,
                                         args.per_participant)
            print(f"checked by {args.simulations} simulated two-system studies: {counted:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
