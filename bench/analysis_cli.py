"""Times ``python -m analysis`` on the round's target export, this tree beside another revision, phase by phase.

The export: 120 participants × 38 trials over 3 systems (each participant sees 5 + 5 test stimuli of each system, 3 + 3
training trials, 2 attention checks; 5 % inattentive), simulated by analysis/simulate.py, as responses.csv and
study.json in one folder. For each tree, in turns (so both meet the same load), ``--repeats`` times:

- the phases, in a fresh interpreter running the command's ``main``: imports (what ``import analysis.__main__``
  loads), reading the CSV, the analysis, the report (of which the figures, with whatever they import on first use),
  and the total;
- the command line itself as a subprocess: wall time, and CPU seconds (user + system, from the child's rusage).

Each figure is the best of the repeats, wall and CPU. The machine is shared: the load average is printed before and
after, and the CPU seconds are the figure to compare when it is high. Goal: the command line under 5 s.

Run: .venv/bin/python bench/analysis_cli.py [--against REV (default main)] [--repeats 3]
"""
import argparse
import io
import json
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree's analysis, not whichever one the virtualenv installed

from analysis.simulate import simulate  # noqa: E402

SYSTEMS = [("A", 0.45, 0.7), ("B", 0.3, 0.6), ("C", 0.5, 0.7)]
PHASES = ["imports", "read", "analysis", "report", "figures", "total"]
# Runs the command's main in a fresh interpreter with each phase's function wrapped in a timer; prints the phases
# as JSON {name: [wall s, CPU s]}. Only names both trees have: run.read_responses, run.analyse, run.write_report,
# report.figures.rates/stimuli/participants.
DRIVER = r"""
import json, sys, time
clock = lambda: (time.perf_counter(), time.process_time())
phases = {}
def add(name, start):
    wall, cpu = clock()
    old = phases.get(name, [0.0, 0.0])
    phases[name] = [old[0] + wall - start[0], old[1] + cpu - start[1]]
def timed(name, function):
    def wrapper(*args, **kwargs):
        start = clock()
        try:
            return function(*args, **kwargs)
        finally:
            add(name, start)
    return wrapper
begun = clock()
import analysis.__main__ as cli
import analysis.report as report
import analysis.run as run
add("imports", begun)
run.read_responses = timed("read", run.read_responses)
run.analyse = timed("analysis", run.analyse)
run.write_report = timed("report", run.write_report)
for name in ("rates", "stimuli", "participants"):
    setattr(report.figures, name, timed("figures", getattr(report.figures, name)))
assert cli.main([sys.argv[1], "--out", sys.argv[2]]) == 0
add("total", begun)
print(json.dumps(phases))
"""


def export(folder: Path) -> tuple[Path, int, int]:
    """Writes the export into ``folder``: (responses.csv, responses, trials per participant)."""
    frame = simulate(120, 20, 0.5, 0.65, 0.4, 0.4, inattentive=0.05, seed=1, match_stimuli=10, per_participant=5,
                     systems=SYSTEMS)
    folder.mkdir(parents=True, exist_ok=True)
    frame.to_csv(folder / "responses.csv", index=False)
    (folder / "study.json").write_text(json.dumps({"study": "bench", "equivalence_margin": 0.05}))
    return folder / "responses.csv", len(frame), int(frame.groupby("participant").size().max())


def checkout(revision: str, folder: Path) -> Path:
    """The analysis and stimuli packages of ``revision``, extracted (no worktree, nothing in .git changed)."""
    archive = subprocess.run(["git", "archive", revision, "analysis", "stimuli"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def environment(tree: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(tree)}


def phases(tree: Path, responses: Path, out: Path) -> dict[str, list[float]]:
    done = subprocess.run([sys.executable, "-c", DRIVER, str(responses), str(out)], cwd=tree, env=environment(tree),
                          check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def command(tree: Path, responses: Path, out: Path) -> list[float]:
    """[wall s, CPU s] of ``python -m analysis`` in ``tree``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "analysis", str(responses), "--out", str(out)], cwd=tree,
                   env=environment(tree), check=True, capture_output=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return [wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime]


def best(runs: list[list[float]]) -> tuple[float, float]:
    return min(r[0] for r in runs), min(r[1] for r in runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="main", help="the revision to time beside this tree (default main)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        scratch_dir = Path(scratch)
        responses, count, trials = export(scratch_dir / "export")
        trees = {args.against: checkout(args.against, scratch_dir / "before"), "this tree": ROOT}
        measured: dict[str, dict[str, list[list[float]]]] = {name: {} for name in trees}
        load_before = os.getloadavg()[0]
        for k in range(args.repeats):
            for name, tree in trees.items():
                out = scratch_dir / f"out-{k}-{len(measured[name])}-{name.replace(' ', '-')}"
                for phase, value in phases(tree, responses, out).items():
                    measured[name].setdefault(phase, []).append(value)
                measured[name].setdefault("command line", []).append(command(tree, responses, out.with_name(
                    out.name + "-cli")))
        load_after = os.getloadavg()[0]
    print(f"120 participants × {trials} trials × 3 systems ({count} responses); best of {args.repeats}, wall / CPU "
          f"seconds; load average {load_before:.1f} before, {load_after:.1f} after, on {os.cpu_count()} cores")
    names = list(trees)
    print(f"{'phase':<34}" + "".join(f"{name:>22}" for name in names) + f"{'ratio (CPU)':>14}")
    for phase in PHASES + ["command line"]:
        cells, cpus = [], []
        for name in names:
            runs = measured[name].get(phase)
            if runs is None:
                cells.append(f"{'–':>22}")
                cpus.append(None)
                continue
            wall, cpu = best(runs)
            cells.append(f"{wall:>12.2f} / {cpu:<7.2f}")
            cpus.append(cpu)
        ratio = f"{cpus[0] / cpus[1]:>13.1f}×" if None not in cpus and cpus[1] else f"{'–':>14}"
        label = "  of which figures" if phase == "figures" else phase
        print(f"{label:<34}" + "".join(cells) + ratio)
    print("goal: the command line under 5 s")


if __name__ == "__main__":
    main()
