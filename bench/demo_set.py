"""Renders the whole demo stimulus set from scratch and shows memory stays flat across clips.

Prints the set's wall time and the peak memory of any render worker, then renders
clips one after another in one process and prints its resident memory after each.
Run: .venv/bin/python bench/demo_set.py
"""
import resource
import tempfile
import time
from pathlib import Path

from stimuli.build import build_stimulus_set
from stimuli.clip import ClipSpec, Excerpt, RenderSettings, render_clip
from stimuli.scene import Stage

ROOT = Path(__file__).resolve().parent.parent


def rss_mb():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS")) / 1024


def main():
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        summary = build_stimulus_set(ROOT / "demo" / "source.csv", Path(out), RenderSettings(), stride=3.0)
        wall = time.perf_counter() - started
        workers_peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(f"demo set: {summary.stimuli} stimuli (12 s, MP4+WebM+poster) in {wall:.1f} s, "
              f"{wall / summary.stimuli:.2f} s per stimulus on this machine; peak worker memory {workers_peak:.0f} MB")
        again = time.perf_counter()
        build_stimulus_set(ROOT / "demo" / "source.csv", Path(out), RenderSettings(), stride=3.0)
        print(f"rerun with nothing changed: {time.perf_counter() - again:.1f} s")

        clip = ROOT / "demo" / "gestures-from-speech" / "gruber"
        settings = RenderSettings(seconds=6.0)
        stage = Stage(settings.framing)
        readings = []
        for i, fragment in enumerate(["1845", "3821", "3838"] * 3):
            spec = ClipSpec(Excerpt(str(clip / f"gt_interval_{fragment}.txt")),
                            Excerpt(str(clip / f"prediction_interval_{fragment}.txt")),
                            Excerpt(str(clip / f"{fragment}.wav")))
            render_clip(stage, spec, settings, Path(out) / f"c{i}.mp4", Path(out) / f"c{i}.webm")
            readings.append(rss_mb())
        print("resident memory after each of 9 clips (MB): " + ", ".join(f"{r:.0f}" for r in readings))
        print(f"growth from clip 2 to clip 9: {readings[-1] - readings[1]:+.1f} MB")


if __name__ == "__main__":
    main()
