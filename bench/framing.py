"""How often a hand leaves the picture, per fragment and condition, and how much of the picture is legs.

For each framing compared (the paper's chin crop, the head framing at a few headrooms and
picture heights) on every pose file of the real data, whole, at the video's 30 fps, as a clip
would pose it (both avatars the same: each side is measured apart, at its own offset): the share
of frames in which any vertex of a hand is outside the picture, per file and, worst of
the two sides, per condition; the share of the picture's height below the hip joints; and the
pixels per frame against 1000×360 (the GL and encoding cost follows it).
Run: .venv/bin/python bench/framing.py [DATA_DIR]
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree, whichever checkout the virtualenv was installed from

from stimuli import makehuman  # noqa: E402
from stimuli.human import Human  # noqa: E402
from stimuli.motion import prepare  # noqa: E402
from stimuli.readers import read_poses  # noqa: E402
from stimuli.retarget import retarget  # noqa: E402
from stimuli.scene import Framing  # noqa: E402

FRAMINGS = {
    "chin 1000x360 (paper)": Framing(crop="chin"),
    "head +0.05 m 1000x360": Framing(headroom=0.05),
    "head +0.10 m 1000x360": Framing(headroom=0.10),
    "head +0.15 m 1000x360": Framing(headroom=0.15),
    "head +0.20 m 1000x360": Framing(headroom=0.20),
    "head +0.20 m 1000x400": Framing(headroom=0.20, height=400),
    "head +0.30 m 1000x450": Framing(headroom=0.30, height=450),
}


def condition(path):
    return "ground truth" if path.name.startswith("gt_") else "prediction"


def hands_outside(framing, hands):
    """(frames,) bool: any of the (frames, K, 3) hand points is outside the picture."""
    pixels = framing.project(hands.reshape(-1, 3)).reshape(hands.shape[0], -1, 2)
    return ((pixels[..., 0] < 0) | (pixels[..., 0] >= framing.width) | (pixels[..., 1] < 0)
            | (pixels[..., 1] >= framing.height)).any(axis=1)


def main():
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent.parent / "shared" / "data" / "gestures-from-speech"
    human = Human.build()
    files = sorted(data.glob("*/*_interval_*.txt"))
    hands = {}
    for path in files:
        sequence = read_poses(path)
        pose = retarget(prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s - 0.1, 30))
        hands[path] = np.stack([human.pose(pose, frame, np.zeros(3), human.hand_rows)[0]
                                for frame in range(pose.frame_count)]).astype(float)
    hips = makehuman.load().bones["upperleg01.R"].head[1]
    print(f"{sum(len(h) for h in hands.values())} frames of {len(files)} pose files in {data}; "
          f"hip joints at {hips:.2f} m; head top at {human.head_top:.3f} m")
    for name, framing in FRAMINGS.items():
        per_file: dict[Path, float] = {}
        per_condition: dict[str, list[np.ndarray]] = {}
        for path, points in hands.items():
            outside = np.any([hands_outside(framing, points + offset) for offset in framing.offsets], axis=0)
            per_file[path] = outside.mean()
            per_condition.setdefault(condition(path), []).append(outside)
        bottom = framing.camera_height - (framing.height - framing.principal_row) / framing.focal * \
            framing.camera_distance
        view = framing.height / framing.focal * framing.camera_distance
        legs = (hips - bottom) / view
        worst = {c: max(v for p, v in per_file.items() if condition(p) == c) for c in per_condition}
        conditions = ", ".join(f"{c} {np.concatenate(o).mean():.1%} (worst file {worst[c]:.1%})"
                               for c, o in per_condition.items())
        print(f"{name:24s} top {framing.top:.2f} m, camera at {framing.camera_height:.2f} m; legs {legs:.0%} of the "
              f"height; {framing.width * framing.height / 360000:.2f}x the pixels; a hand outside: {conditions}")
        print("    per file: " + ", ".join(f"{p.stem} {per_file[p]:.1%}" for p in hands))


if __name__ == "__main__":
    main()
