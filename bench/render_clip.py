"""Renders one 12-s 1000×360 30-fps side-by-side clip with audio from the real data.

Prints wall time as a ratio to the clip's 12 s (goal: <= 0.5), split into pose
processing, rendering and encoding (time spent waiting on ffmpeg), for the full
stimulus (MP4 + WebM + poster) and for the MP4 alone, plus the process's peak memory.
Run: .venv/bin/python bench/render_clip.py [DATA_DIR]
"""
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

from stimuli.clip import ClipSpec, Excerpt, RenderSettings, render_clip  # noqa: E402
from stimuli.scene import Stage  # noqa: E402

DATA = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "demo" / "gestures-from-speech"


def main():
    settings = RenderSettings()
    clip = DATA / "gruber"
    spec = ClipSpec(Excerpt(str(clip / "gt_interval_1845.txt"), 2.0),
                    Excerpt(str(clip / "prediction_interval_1845.txt"), 2.0), Excerpt(str(clip / "1845.wav"), 2.0))
    started = time.perf_counter()
    stage = Stage(settings.framing)
    setup_s = time.perf_counter() - started
    print(f"scene set-up (GL context, mannequin): {setup_s:.2f} s; "
          f"{2 * stage.mannequin.triangle_count} triangles; GL platform {stage.renderer.platform}")
    with tempfile.TemporaryDirectory() as out:
        for label, webm, runs in (("first clip, MP4+WebM+poster", True, 1), ("MP4+WebM+poster", True, 3),
                                  ("MP4+poster only", False, 3)):
            ratios = []
            for _ in range(runs):
                t0 = time.perf_counter()
                result = render_clip(stage, spec, settings, Path(out) / "clip.mp4",
                                     Path(out) / "clip.webm" if webm else None)
                wall = time.perf_counter() - t0
                ratios.append(wall / settings.seconds)
            print(f"{label:32s} wall {wall:5.2f} s  ratio {min(ratios):.2f} (best of {runs}; all "
                  f"{', '.join(f'{r:.2f}' for r in ratios)})  split: pose {result.pose_s:.2f} s, "
                  f"render {result.render_s:.2f} s, encode wait {result.encode_s:.2f} s")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of the rendering process: {peak:.0f} MB")


if __name__ == "__main__":
    main()
