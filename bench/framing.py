"""How much of the picture is legs, and how often a hand would leave a narrower picture, on the sample data.

For the human avatar at the default 1000×360 picture, and for narrower views (the two avatars
moved closer so each keeps half the width): the share of the picture's height below the hip
joints, and the share of frames in which a wrist, or any vertex of a hand, of either avatar
would leave the picture past a side edge (which a narrower view risks) or above the top edge
(which the head rule fixes: the top is just below the chin).
Run: .venv/bin/python bench/framing.py [DATA_DIR]
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

from stimuli import makehuman  # noqa: E402
from stimuli.human import Human  # noqa: E402
from stimuli.motion import prepare  # noqa: E402
from stimuli.readers import read_poses  # noqa: E402
from stimuli.retarget import retarget  # noqa: E402
from stimuli.scene import Framing  # noqa: E402
from stimuli.skeleton import JOINT_INDEX, SIDES  # noqa: E402

VIEW_WIDTHS = (3.0, 2.8, 2.6, 2.4, 2.2)


def outside(framing, points):
    """(past a side edge, above the top edge) for any of the points."""
    pixels = framing.project(points)
    return ((pixels[:, 0] < 0) | (pixels[:, 0] >= framing.width)).any(), (pixels[:, 1] < 0).any()


def main():
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "demo" / "gestures-from-speech"
    human = Human.build()
    wrists = [JOINT_INDEX[f"{side}_wrist"] for side in SIDES]
    posed = []
    for path in sorted(data.glob("*/*_interval_*.txt")):
        sequence = read_poses(path)
        pose = retarget(prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s - 0.1, 30))
        for frame in range(pose.frame_count):
            vertices, _ = human.pose(pose, frame, np.zeros(3))
            posed.append((human.joints(pose, frame)[wrists], vertices[human.hand_rows]))
    hips = makehuman.load().bones["upperleg01.R"].head[1]
    print(f"{len(posed)} frames of {len(list(data.glob('*/*_interval_*.txt')))} pose files; hip joints at {hips:.2f} m")
    for width in VIEW_WIDTHS:
        framing = Framing(min_view_width=width, spacing=width / 2)
        view_height = framing.height * framing.camera_distance / framing.focal
        legs = (hips - (framing.top - view_height)) / view_height
        counts = np.zeros((2, 2))  # wrist, hand x side, top
        for wrist, hand in posed:
            for row, points in enumerate((wrist, hand)):
                counts[row] += np.any([outside(framing, points + offset) for offset in framing.offsets], axis=0)
        share = counts / len(posed)
        print(f"view {width:.1f} m wide (avatars {framing.spacing:.2f} m apart): legs {legs:.0%} of the height; "
              f"past a side edge: a wrist in {share[0, 0]:.1%} of frames, a hand in {share[1, 0]:.1%}; "
              f"above the top: a wrist in {share[0, 1]:.1%}, a hand in {share[1, 1]:.1%}")


if __name__ == "__main__":
    main()
