"""Renders one 12-s 1000×360 30-fps side-by-side clip with audio from the real data, per avatar and framing.

Prints, for the human body in the default head framing and in the paper's chin crop, and the
mannequin, side by side in one run, interleaved so that all see the same machine load, the wall time as a
ratio to the clip's 12 s (goal: <= 0.5), split into pose processing (retargeting), the frame
loop (skinning on a second thread overlapped with GL drawing; skinning alone, serially, is shown
apart) and encoding (time spent waiting on ffmpeg), for the full stimulus (MP4 + WebM + poster)
and for the MP4 alone, plus the process's peak memory. It also prints the CPU seconds per clip in
this process (Python, numpy and llvmpipe's threads) and in ffmpeg, and the load average over the
runs: on 2 cores shared with other work, the wall time follows the machine's load, the CPU
seconds much less.
With --antialias it instead compares the anti-aliasing options on one frame: milliseconds
per frame and the error against a 4×4 supersampled reference.
Run: .venv/bin/python bench/render_clip.py [--antialias] [--runs N] [DATA_DIR]
"""
import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree, whichever checkout the virtualenv was installed from

from stimuli.clip import ClipSpec, Excerpt, RenderSettings, pose_for, render_clip  # noqa: E402
from stimuli.gl import ANTIALIAS  # noqa: E402
from stimuli.scene import Stage, top_down_rgb  # noqa: E402


def clip_spec(data):
    clip = data / "gruber"
    return ClipSpec(Excerpt(str(clip / "gt_interval_1845.txt"), 2.0),
                    Excerpt(str(clip / "prediction_interval_1845.txt"), 2.0), Excerpt(str(clip / "1845.wav"), 2.0))


def skinning_seconds(stage, poses, frames):
    """CPU-side posing of both avatars for every frame, as Stage.render does it."""
    started = time.perf_counter()
    for frame in range(frames):
        stage.pose_both(poses, frame)
    return time.perf_counter() - started


def cpu_seconds():
    """(this process, its finished children): user + system CPU seconds so far."""
    own, children = (resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


def speed(data, runs):
    spec = clip_spec(data)
    stages = {}
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the start")
    for name, avatar, crop in (("human, head framing", "human", "head"), ("human, chin crop", "human", "chin"),
                               ("mannequin, head framing", "mannequin", "head")):
        antialias = "edges"
        settings = RenderSettings(avatar=avatar, crop=crop)
        started = time.perf_counter()
        stages[name] = (settings, Stage(settings.framing, antialias=antialias))
        print(f"{name:27s} set-up (GL context, body) {time.perf_counter() - started:.2f} s; "
              f"{2 * stages[name][1].body.triangle_count} triangles posed, "
              f"{len(stages[name][1].primitive.indices)} drawn; GL {stages[name][1].renderer.platform}, "
              f"anti-aliasing {antialias}")
    with tempfile.TemporaryDirectory() as out:
        for label, webm in (("MP4+WebM+poster", True), ("MP4+poster only", False)):
            ratios: dict[str, list] = {name: [] for name in stages}
            loads = []
            for _ in range(runs):
                for name, (settings, stage) in stages.items():  # interleaved, so all see the same load
                    t0, (own, children) = time.perf_counter(), cpu_seconds()
                    result = render_clip(stage, spec, settings, Path(out) / "clip.mp4",
                                         Path(out) / "clip.webm" if webm else None)
                    ratio = (time.perf_counter() - t0) / settings.seconds
                    ratios[name].append((ratio, result, np.subtract(cpu_seconds(), (own, children))))
                    loads.append(os.getloadavg()[0])
            print(f"{label}: load average {min(loads):.1f}-{max(loads):.1f} over these runs")
            for name, (settings, stage) in stages.items():
                poses = (pose_for(spec.left, settings), pose_for(spec.right, settings))
                skin = skinning_seconds(stage, poses, settings.frame_count)
                values = sorted(r for r, _, _ in ratios[name])
                _, best, cpu = min(ratios[name], key=lambda item: item[0])
                least = min(ratios[name], key=lambda item: item[2].sum())[2]
                print(f"{label:16s} {name:27s} ratio {values[0]:.2f}-{values[-1]:.2f} ({runs} runs: "
                      f"{', '.join(f'{r:.2f}' for r, _, _ in ratios[name])})  best split: pose {best.pose_s:.2f} s, "
                      f"frame loop {best.render_s:.2f} s (skinning alone {skin:.2f} s), "
                      f"encode wait {best.encode_s:.2f} s; CPU per clip (least of the runs) {least.sum():.2f} s: "
                      f"{least[0]:.2f} s here + {least[1]:.2f} s ffmpeg")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of the rendering process: {peak:.0f} MB; load average {os.getloadavg()[0]:.1f} at the end")
    for _, stage in stages.values():
        stage.close()


def antialias_table(data, runs):
    """Per option: ms per frame (CPU and wall, best of runs, options interleaved) and mean error on edges vs ssaa4."""
    settings = RenderSettings()
    spec = clip_spec(data)
    poses = (pose_for(spec.left, settings), pose_for(spec.right, settings))
    stages = {option: Stage(settings.framing, antialias=option) for option in ANTIALIAS}
    frames = {option: top_down_rgb(stage.render(poses, 40)).astype(float) for option, stage in stages.items()}
    timings: dict[str, list] = {option: [] for option in ANTIALIAS}
    for _ in range(runs):
        for option, stage in stages.items():
            wall, cpu = time.perf_counter(), time.process_time()
            for _ in range(30):
                stage.renderer.render_bottom_up(stage.scene)
            timings[option].append(((time.perf_counter() - wall) / 0.030, (time.process_time() - cpu) / 0.030))
    reference = frames["ssaa4"]
    edges = np.abs(frames["none"] - reference).sum(axis=2) > 12
    print(f"anti-aliasing on frame 40 ({edges.sum()} edge pixels); GL time per frame, best of {runs} x 30 frames")
    for option, stage in stages.items():
        wall = min(w for w, _ in timings[option])
        cpu = min(c for _, c in timings[option])
        error = np.abs(frames[option] - reference).sum(axis=2)[edges].mean()
        print(f"{option:6s} wall {wall:5.1f} ms  cpu {cpu:5.1f} ms  mean |error| on edges {error:5.1f} (of 765)")
        stage.close()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("data", nargs="?", type=Path, default=ROOT / "demo" / "gestures-from-speech")
    parser.add_argument("--antialias", action="store_true")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    if args.antialias:
        antialias_table(args.data, args.runs)
    else:
        speed(args.data, args.runs)


if __name__ == "__main__":
    main()
