"""Clips per minute rendering a stimulus set locally (--workers 2) and on a two-worker Dask LocalCluster.

Both render the demo set (demo/source.csv) from scratch into a fresh folder, in turns, ROUNDS times; each
time is the whole build (checking the inputs, rendering, contact sheets, manifest). The
local pool starts its two processes in every build, the cluster's two worker processes
are started once beforehand (as a running cluster's are), and its start-up is printed
apart. Short clips (default 2 s, 500×180, MP4+WebM+poster) keep the run short; the
figures say how the two compare, not how fast 12-s clips render (bench/render_clip.py).
Run: .venv/bin/python bench/render_set.py [--seconds 2] [--rounds 3] [--send-files]
"""
import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from distributed import LocalCluster  # noqa: E402

from stimuli.build import build_stimulus_set  # noqa: E402
from stimuli.clip import RenderSettings  # noqa: E402

SOURCE = ROOT / "demo" / "source.csv"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--send-files", action="store_true", help="the cluster's workers get the files sent")
    options = parser.parse_args()
    settings = RenderSettings(seconds=options.seconds, width=500, height=180)
    stride, training_windows, attention_pairs = 8.0, 2, 1  # the fewest practice windows the design accepts here
    rates: dict[str, list[float]] = {"local --workers 2": [], "LocalCluster, 2 worker processes": []}
    with tempfile.TemporaryDirectory() as folder:
        scratch = Path(folder)
        started = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
            print(f"LocalCluster start-up: {time.perf_counter() - started:.1f} s")
            runs: dict[str, dict[str, Any]] = {
                "local --workers 2": {"workers": 2},
                "LocalCluster, 2 worker processes": {"scheduler": cluster.scheduler_address,
                                                     "send_files": options.send_files}}
            for round_ in range(options.rounds):
                for label, how in runs.items():
                    summary = build_stimulus_set(SOURCE, scratch / f"{round_}-{len(rates[label])}-{label[:5]}",
                                                 settings, stride=stride, training_windows=training_windows,
                                                 attention_pairs=attention_pairs, **how)
                    assert summary.rendered == summary.stimuli
                    rates[label].append(summary.stimuli / summary.seconds * 60)
                    print(f"round {round_ + 1}: {label:34s} {summary.stimuli} clips in {summary.seconds:5.1f} s = "
                          f"{rates[label][-1]:5.1f} clips/min")
    print(f"\n{options.seconds:g}-s clips, {settings.width}×{settings.height}, MP4+WebM+poster, "
          f"{'files sent' if options.send_files else 'shared paths'}; clips per minute over {options.rounds} rounds:")
    medians = {label: statistics.median(values) for label, values in rates.items()}
    for label, values in rates.items():
        print(f"  {label:34s} median {medians[label]:5.1f}  range {min(values):.1f}–{max(values):.1f}")
    local, remote = medians.values()
    print(f"  cluster / local: {remote / local:.2f}")


if __name__ == "__main__":
    main()
