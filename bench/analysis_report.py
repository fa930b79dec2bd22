"""Times a full report for 100 participants × 38 trials (20 + 10 test, 3 + 3 training, 2 attention checks).

Prints the in-process time (analysis + writing the report and figures), split into the
analysis with and without the crossed GLMM and the writing, and the whole command line's
wall time, imports included. Goal: under 5 s. Then the analysis of five systems (each 20 + 10 test stimuli).
Run: .venv/bin/python bench/analysis_report.py
"""
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from analysis.data import parse, read_responses
from analysis.report import write_report
from analysis.results import analyse
from analysis.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent


def best(function, repeats=3):
    timings = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = function()
        timings.append(time.perf_counter() - started)
    return min(timings), max(timings), result


def main():
    with tempfile.TemporaryDirectory() as out:
        responses = Path(out) / "responses.csv"
        frame = simulate(100, 20, 0.525, 0.65, 0.4, 0.4, inattentive=0.1, seed=1, match_stimuli=10)
        frame.to_csv(responses, index=False)
        data = parse(frame)
        without = best(lambda: analyse(data, mixed_models=False))
        full = best(lambda: analyse(data))
        writing = best(lambda: write_report(full[2], Path(out) / "report"))
        whole = best(lambda: write_report(analyse(read_responses(responses)), Path(out) / "report"))
        several = parse(simulate(100, 20, 0.5, 0.65, 0.4, 0.4, seed=1, match_stimuli=10,
                                 systems=[(f"S{k}", 0.3 + 0.05 * k, 0.6) for k in range(5)]))
        systems = best(lambda: analyse(several, mixed_models=False), repeats=2)
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "analysis", str(responses), "--out", str(Path(out) / "cli")],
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


if __name__ == "__main__":
    main()
