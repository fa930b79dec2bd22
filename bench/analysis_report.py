"""Times a full report for 100 participants × 38 trials (20 + 10 test, 3 + 3 training, 2 attention checks).

Prints the in-process time (analysis + writing the report and figures) and the whole
command line's wall time, imports included. Goal: under 5 s.
Run: .venv/bin/python bench/analysis_report.py
"""
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

from analysis.data import read_responses  # noqa: E402
from analysis.report import analyse, write_report  # noqa: E402
from analysis.simulate import simulate  # noqa: E402


def main():
    with tempfile.TemporaryDirectory() as out:
        responses = Path(out) / "responses.csv"
        frame = simulate(100, 20, 0.525, 0.65, 0.4, 0.4, inattentive=0.1, seed=1, match_stimuli=10)
        frame.to_csv(responses, index=False)
        timings = []
        for _ in range(3):
            started = time.perf_counter()
            write_report(analyse(read_responses(responses)), Path(out) / "report")
            timings.append(time.perf_counter() - started)
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "analysis", str(responses), "--out", str(Path(out) / "cli")],
                       check=True, cwd=ROOT, capture_output=True)
        cli = time.perf_counter() - started
    print(f"{len(frame)} responses of 100 participants")
    print(f"in process (read, analyse, write report + figures): best {min(timings):.2f} s of 3")
    print(f"command line, imports included:                     {cli:.2f} s (goal < 5 s)")


if __name__ == "__main__":
    main()
