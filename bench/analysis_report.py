"""Times a full report for 100 participants × 38 trials (20 + 10 test, 3 + 3 training, 2 attention checks).

Prints the in-process time (analysis + writing the report and figures), split into the
analysis with and without the crossed GLMM and the writing, and the whole command line's
wall time, imports included. Goal: under 5 s. Then the analysis of five systems (each 20 + 10 test stimuli).
Then what a Monte Carlo loop pays per simulated study (the paper's design), as text parsed back (as before) and as
the typed frame it now uses, beside the statistics of one headline test; and power.stimuli_needed answering "more
than 2000", by its search and by a scan of every count from 3 (as before).
First, the study of the round's target: 120 participants × 38 trials over 3 systems (each participant sees 5 + 5
test stimuli of each system), on the command line (goal < 5 s).
Run: .venv/bin/python bench/analysis_report.py [--three-systems-only]
"""
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree's analysis, not whichever one the virtualenv installed

from analysis.data import apply_exclusions, parse, read_responses  # noqa: E402
from analysis.power import formula, stimuli_needed  # noqa: E402
from analysis.report import write_report  # noqa: E402
from analysis.results import analyse  # noqa: E402
from analysis.simulate import responses, simulate  # noqa: E402
from analysis.stats import clustered_logit  # noqa: E402


def best(function, repeats=3):
    timings = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = function()
        timings.append(time.perf_counter() - started)
    return min(timings), max(timings), result


def scanned(participants, sd_participant, sd_stimulus, rate, most=2000):
    for stimuli in range(3, most + 1):
        if formula(participants, stimuli, sd_participant, sd_stimulus, rate).headline >= 0.8:
            return stimuli
    return None


def monte_carlo():
    design = (100, 20, 0.525, 0.65, 0.4, 0.4)
    text = best(lambda: parse(simulate(*design, seed=1, match_stimuli=10)), repeats=5)
    typed = best(lambda: responses(*design, seed=1, match_stimuli=10), repeats=5)
    kept = apply_exclusions(typed[2])[0]
    test = best(lambda: clustered_logit(kept[kept.task == "turing"]), repeats=5)
    print(f"one simulated study (100 × 30 test trials), best of 5: simulated as text and parsed "
          f"{1000 * text[0]:.0f} ms, simulated typed {1000 * typed[0]:.0f} ms ({text[0] / typed[0]:.1f}× less); "
          f"one headline test {1000 * test[0]:.0f} ms")
    search = best(lambda: stimuli_needed(30, 0.4, 0.4, 0.5), repeats=1)
    scan = best(lambda: scanned(30, 0.4, 0.4, 0.5), repeats=1)
    assert search[2] is None and scan[2] is None
    print(f"stimuli_needed for a rate of 0.5 (more than 2000): search {search[0]:.2f} s, scan of 3…2000 "
          f"{scan[0]:.1f} s ({scan[0] / search[0]:.0f}×)")


def three_systems():
    with tempfile.TemporaryDirectory() as out:
        path = Path(out) / "responses.csv"
        frame = simulate(120, 20, 0.5, 0.65, 0.4, 0.4, inattentive=0.05, seed=1, match_stimuli=10,
                         per_participant=5, systems=[("A", 0.45, 0.7), ("B", 0.3, 0.6), ("C", 0.5, 0.7)])
        frame.to_csv(path, index=False)
        trials = frame.groupby("participant").size().max()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "analysis", str(path), "--out", str(Path(out) / "cli")],
                       check=True, cwd=ROOT, capture_output=True)
        cli = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    # The CPU time beside the wall time: on a shared machine the wall time counts the other processes' turns too.
    print(f"120 participants × {trials} trials × 3 systems ({len(frame)} responses), command line, imports and "
          f"the GLMM included: {cli:.2f} s wall, {cpu:.2f} s CPU (goal < 5 s; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


def main():
    three_systems()
    if "--three-systems-only" in sys.argv:
        return
    with tempfile.TemporaryDirectory() as out:
        path = Path(out) / "responses.csv"
        frame = simulate(100, 20, 0.525, 0.65, 0.4, 0.4, inattentive=0.1, seed=1, match_stimuli=10)
        frame.to_csv(path, index=False)
        data = parse(frame)
        without = best(lambda: analyse(data, mixed_models=False))
        full = best(lambda: analyse(data))
        writing = best(lambda: write_report(full[2], Path(out) / "report"))
        whole = best(lambda: write_report(analyse(read_responses(path)), Path(out) / "report"))
        several = responses(100, 20, 0.5, 0.65, 0.4, 0.4, seed=1, match_stimuli=10,
                            systems=[(f"S{k}", 0.3 + 0.05 * k, 0.6) for k in range(5)])
        systems = best(lambda: analyse(several, mixed_models=False), repeats=2)
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "analysis", str(path), "--out", str(Path(out) / "cli")],
                       check=True, cwd=ROOT, capture_output=True)
        cli = time.perf_counter() - started
    print(f"{len(frame)} responses of 100 participants (best and worst of 3)")
    print(f"analysis without the GLMM:                          {without[0]:.2f}–{without[1]:.2f} s")
    print(f"analysis with the GLMM (both tasks):                {full[0]:.2f}–{full[1]:.2f} s")
    print(f"writing the report and figures:                     {writing[0]:.2f}–{writing[1]:.2f} s")
    print(f"in process (read, analyse, write report + figures): {whole[0]:.2f}–{whole[1]:.2f} s")
    print(f"command line, imports included:                     {cli:.2f} s (goal < 5 s)")
    print(f"5 systems ({len(several)} responses), analysis without the GLMM, comparisons included: "
          f"{systems[0]:.2f}–{systems[1]:.2f} s")
    monte_carlo()


if __name__ == "__main__":
    main()
