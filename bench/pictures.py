"""Renders the pictures of docs/rendering/: the same frames before and after, and a contact sheet.

- raised-hand.jpg: the frame of the real data where a hand rises highest (ground truth 3821, left
  avatar; the prediction on the right), in the paper's chin crop (top) and the default head framing.
- arm-across-chest.jpg: a forearm across the chest (ground truth 1845), one shirt colour (top) and
  the sleeves' own tone, both in the head framing.
- elbow-fold.jpg: the data's strongest elbow bend (prediction 1845, 148°), blended linearly (top)
  and through the elbow's half-way turn, both in the head framing.
- contact-sheet.jpg: each fragment's ground truth (left) against its prediction (right), the six
  frames a set's contact sheet samples from a 12-s clip starting at 2 s.
Run: .venv/bin/python bench/pictures.py [DATA_DIR]
"""
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree, whichever checkout the virtualenv was installed from

from stimuli import human  # noqa: E402
from stimuli.clip import Excerpt, RenderSettings, pose_for  # noqa: E402
from stimuli.contact import sample_frames, stimulus_row  # noqa: E402
from stimuli.scene import Framing, Stage, top_down_rgb  # noqa: E402
from stimuli.skeleton import JOINT_INDEX  # noqa: E402

OUT = ROOT / "docs" / "rendering"
FRAGMENTS = ("1845", "3821", "3838")


def labelled(frames, labels):
    """The frames stacked, each with its label in the top left corner."""
    width = max(f.shape[1] for f in frames)
    sheet = Image.new("RGB", (width, sum(f.shape[0] for f in frames) + 4 * (len(frames) - 1)), (255, 255, 255))
    draw, font, y = ImageDraw.Draw(sheet), ImageFont.load_default(size=16), 0
    for frame, label in zip(frames, labels):
        sheet.paste(Image.fromarray(frame), (0, y))
        draw.text((10, y + 8), label, font=font, fill=(20, 20, 20))
        y += frame.shape[0] + 4
    return sheet


def frame_of(settings, poses, frame):
    stage = Stage(settings.framing)
    try:
        return top_down_rgb(stage.render(poses, frame)).copy()
    finally:
        stage.close()


def keypoints_of(path, settings):
    from stimuli import motion
    from stimuli.readers import load_motion

    sequence = load_motion(path)
    return motion.prepare(sequence.keypoints, sequence.fps, 0.0, settings.seconds, settings.fps)


def raised_hand(data):
    settings = RenderSettings(seconds=12.0)
    left, right = (Excerpt(str(data / "gruber" / f"{c}_interval_3821.txt")) for c in ("gt", "prediction"))
    keypoints = keypoints_of(left.path, settings)
    wrists = keypoints[:, [JOINT_INDEX["left_wrist"], JOINT_INDEX["right_wrist"]], 1]
    frame = int(np.argmax(wrists.max(axis=1)))
    poses = (pose_for(left, settings), pose_for(right, settings))
    before = frame_of(RenderSettings(crop="chin"), poses, frame)
    after = frame_of(settings, poses, frame)
    labelled([before, after], [f"chin crop (the paper's; --framing chin), frame {frame}",
                               "head framing (default)"]).save(OUT / "raised-hand.jpg", quality=85)


def arm_across(data):
    settings = RenderSettings(seconds=12.0)
    left, right = (Excerpt(str(data / "gruber" / f"{c}_interval_1845.txt")) for c in ("gt", "prediction"))
    keypoints = keypoints_of(left.path, settings)
    wrist = keypoints[:, JOINT_INDEX["right_wrist"]] - keypoints[:, JOINT_INDEX["neck"]]
    inside = (wrist[:, 2] > 0.12) & (np.abs(wrist[:, 0]) < 0.08) & (wrist[:, 1] < -0.15) & (wrist[:, 1] > -0.45)
    frame = int(np.flatnonzero(inside)[0])
    poses = (pose_for(left, settings), pose_for(right, settings))
    after = frame_of(settings, poses, frame)
    sleeve = human.SLEEVE
    human.SLEEVE = human.SHIRT
    human.Human.build.__func__.cache_clear()  # type: ignore[attr-defined]
    before = frame_of(settings, poses, frame)
    human.SLEEVE = sleeve
    human.Human.build.__func__.cache_clear()  # type: ignore[attr-defined]
    crop = (slice(None), slice(80, 420))
    labelled([before[crop], after[crop]], [f"one shirt colour, frame {frame}", "sleeves' own tone"]).save(
        OUT / "arm-across-chest.jpg", quality=85)


def elbow_fold(data):
    settings = RenderSettings(seconds=12.0)
    left = Excerpt(str(data / "gruber" / "prediction_interval_1845.txt"))
    pose = pose_for(left, settings)
    upper, fore = (pose.rotations[f"left_{part}"][:, :, 1] for part in ("upper_arm", "forearm"))
    frame = int(np.argmax(np.sum(upper * fore, axis=1) * -1.0))
    poses = (pose, pose_for(None, settings))
    after = frame_of(settings, poses, frame)
    shared = human._elbow_weights

    def linear(weights, slots, driven_count):
        return np.concatenate([weights, np.zeros((len(weights), len(slots) - driven_count))], axis=1)

    human._elbow_weights = linear
    human.Human.build.__func__.cache_clear()  # type: ignore[attr-defined]
    before = frame_of(settings, poses, frame)
    human._elbow_weights = shared
    human.Human.build.__func__.cache_clear()  # type: ignore[attr-defined]
    crop = (slice(60, 300), slice(90, 420))
    labelled([before[crop], after[crop]], [f"linear blend, frame {frame}", "elbow's half-way turn"]).save(
        OUT / "elbow-fold.jpg", quality=85)


def contact_sheet(data):
    settings = RenderSettings(seconds=12.0)
    stage = Stage(settings.framing)
    rows = []
    for fragment in FRAGMENTS:
        left, right = (pose_for(Excerpt(str(data / "gruber" / f"{c}_interval_{fragment}.txt"), 2.0), settings)
                       for c in ("gt", "prediction"))
        poses = (left, right)
        frames = [top_down_rgb(stage.render(poses, f)).copy() for f in sample_frames(settings.frame_count)]
        rows.append(stimulus_row(frames, [f"gruber {fragment}, 2-14 s", "left: ground truth",
                                          "right: prediction", f"{Framing().crop} framing"]))
    stage.close()
    sheet = Image.new("RGB", (rows[0].width, sum(r.height + 4 for r in rows)), (255, 255, 255))
    for i, row in enumerate(rows):
        sheet.paste(row, (0, i * (row.height + 4)))
    sheet.save(OUT / "contact-sheet.jpg", quality=85)


def main():
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared" / "data" / "gestures-from-speech"
    OUT.mkdir(parents=True, exist_ok=True)
    raised_hand(data)
    arm_across(data)
    elbow_fold(data)
    contact_sheet(data)
    for path in sorted(OUT.glob("*.jpg")):
        print(f"{path.relative_to(ROOT)}: {path.stat().st_size // 1000} KB")


if __name__ == "__main__":
    main()
