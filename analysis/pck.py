"""PCK, the paper's objective metric: the share of keypoints a system places close to the ground truth.

Normalisation: per frame, a generated keypoint counts as correct when its 2-D distance
(the image plane: x and y of the source) to the ground-truth keypoint is below
α · max(width, height) of the ground truth's bounding box in that frame, with α = 0.2.
All 48 keypoints but the neck (the origin of both sequences) count; sequences are
compared frame by frame over their common length, at the same frame rate.

    python -m analysis.pck SOURCE.csv [--alpha 0.2]
"""
import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stimuli.errors import InputError


@dataclass(frozen=True)
class Pck:
    speaker: str
    condition: str
    value: float
    frames: int
    fragments: int


def pck(ground_truth: np.ndarray, generated: np.ndarray, alpha: float = 0.2) -> tuple[float, int]:
    """(mean PCK over frames, frames compared). ground_truth, generated : (T, J, 3) float, the same frame rate;
    the first keypoint (the neck) is left out."""
    frames = min(len(ground_truth), len(generated))
    truth, guess = ground_truth[:frames, 1:, :2], generated[:frames, 1:, :2]
    present = np.isfinite(truth).all(axis=2) & np.isfinite(guess).all(axis=2)
    extent = np.nanmax(truth, axis=1) - np.nanmin(truth, axis=1)
    threshold = alpha * extent.max(axis=1)
    distance = np.linalg.norm(truth - guess, axis=2)
    correct = (distance < threshold[:, None]) & present
    return float(correct.sum() / present.sum()), frames


def pck_by_speaker(source_csv: str | Path, alpha: float = 0.2) -> list[Pck]:
    """PCK per speaker and system over every fragment of a source manifest (``stimuli.source``'s format)."""
    # Deferred: the stimuli package is heavy to import, and the rest of the analysis never needs it.
    from stimuli.readers import read_poses
    from stimuli.source import GROUND_TRUTH, read_source

    source = read_source(source_csv, seconds=0, silent=True)
    totals: dict[tuple[str, str], list] = {}
    for fragment in source.fragments.values():
        if GROUND_TRUTH not in fragment.motions:
            continue
        truth = read_poses(fragment.motions[GROUND_TRUTH])
        for condition, path in fragment.motions.items():
            if condition == GROUND_TRUTH:
                continue
            generated = read_poses(path)
            if generated.fps != truth.fps:
                raise InputError(path, f"has {generated.fps:g} fps but the ground truth {truth.fps:g} fps")
            value, frames = pck(truth.keypoints, generated.keypoints, alpha)
            total = totals.setdefault((fragment.speaker, condition), [0.0, 0, 0])
            total[0] += value * frames
            total[1] += frames
            total[2] += 1
    return [Pck(speaker, condition, weighted / frames, frames, count)
            for (speaker, condition), (weighted, frames, count) in sorted(totals.items())]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.pck", description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="the source CSV (speaker,fragment,condition,poses,audio)")
    parser.add_argument("--alpha", type=float, default=0.2)
    args = parser.parse_args(argv)
    try:
        results = pck_by_speaker(args.source, args.alpha)
    except (InputError, KeyError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"PCK (alpha {args.alpha}, threshold alpha × the ground truth's 2-D bounding-box size per frame)")
    for result in results:
        print(f"{result.speaker:12s} {result.condition:16s} {100 * result.value:5.1f}  "
              f"({result.fragments} fragments, {result.frames} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
