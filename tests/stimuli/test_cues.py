import dataclasses

import numpy as np
import pytest

from stimuli import body, cues
from stimuli.clip import ClipSpec, Excerpt, RenderSettings, pose_for, render_clip
from stimuli.readers import read_poses
from stimuli.retarget import axis_angle, retarget, standing_still
from tests.conftest import gt, prediction
from tests.stimuli.test_retarget import clip_keypoints

SETTINGS = RenderSettings(seconds=1.0, webm=False)


@pytest.fixture(scope="module")
def pose():
    return retarget(clip_keypoints(gt(), 2.0))


def turned(pose, names, frames, degrees):
    """The pose with the named parts turned by ``degrees`` about their own x axis in the given frames."""
    rotations = dict(pose.rotations)
    n = pose.frame_count
    turn = axis_angle(np.tile([1.0, 0.0, 0.0], (n, 1)), np.where(np.isin(np.arange(n), frames), np.radians(degrees), 0))
    for name in names:
        rotations[name] = pose.rotations[name] @ turn
    return dataclasses.replace(pose, rotations=rotations)


def test_a_finger_joint_that_jumps_for_one_frame_is_two_snaps(pose):
    assert cues.finger_snaps(pose, 1) == 0
    snapped = turned(pose, ["right_index_2", "right_index_3"], [20], 70.0)
    assert cues.finger_snaps(snapped, 1) == 2
    assert cues.finger_snaps(turned(pose, ["right_index_2", "right_index_3"], [20], 50.0), 1) == 0


def test_snaps_are_steps_between_samples_of_the_source_rate(pose):
    """A finger turning 35 degrees a video frame, to 70 and back, snaps in and out again at the source's rate
    (every second frame at 15 fps), but not from one video frame to the next."""
    ring = ["left_ring_1", "left_ring_2", "left_ring_3"]
    twice = turned(turned(pose, ring, [21, 22, 23], 35.0), ring, [22], 35.0)
    assert cues.finger_snaps(twice, 1) == 0
    assert cues.finger_snaps(twice, 2) == 2


def test_angles_at_a_limit_are_counted_per_frame_and_angle(pose):
    (pip_low, pip_high), (dip_low, dip_high) = body.FINGER_LIMITS["pip"], body.FINGER_LIMITS["dip"]
    margin = body.AT_LIMIT_SHARE * body.FINGER_SOFT_BAND
    first = pose.finger_angles["right_index"][:10]
    assert ((first[:, 2] > pip_low + margin) & (first[:, 2] < pip_high - margin)).all()
    assert ((first[:, 3] > dip_low + margin) & (first[:, 3] < dip_high - margin)).all()
    angles = dict(pose.finger_angles)
    angles["right_index"] = angles["right_index"].copy()
    angles["right_index"][:10, 3] = dip_high - margin / 2
    angles["right_index"][:10, 2] = pip_low
    after = cues.limit_frames(dataclasses.replace(pose, finger_angles=angles))["finger"]
    assert after.sum() - cues.limit_frames(pose)["finger"].sum() == 20


def test_a_wrist_and_a_chest_at_their_limits_are_counted(pose):
    n = pose.frame_count
    chest = np.where(np.arange(n)[:, None, None] < 5, body_turn(body.CHEST_MAX_YAW - 1.0, n), pose.rotations["chest"])
    hand = pose.rotations["left_forearm"] @ axis_angle(np.tile([1.0, 0.0, 0.0], (n, 1)),
                                                       np.full(n, np.radians(body.WRIST_MAX_BEND - 0.5)))
    limited = dataclasses.replace(pose, rotations={**pose.rotations, "chest": chest, "left_hand": hand})
    at_limit = cues.limit_frames(limited)
    assert at_limit["wrist"].all()
    assert at_limit["chest_turn"][:5].all() and at_limit["chest_turn"].sum() == 5 + cues.limit_frames(pose)[
        "chest_turn"][5:].sum()


def body_turn(degrees, n):
    angle = np.radians(degrees)
    turn = np.array([[np.cos(angle), 0.0, np.sin(angle)], [0.0, 1.0, 0.0], [-np.sin(angle), 0.0, np.cos(angle)]])
    return np.broadcast_to(turn, (n, 3, 3))


def test_a_still_side_holds_its_one_frame_for_the_whole_clip():
    still = cues.side_cues(standing_still(), 90, 0, 1)
    assert still.frames == 90 and still.finger_snaps == 0
    assert still.finger_limit_angle_frames % 90 == 0 and still.wrist_limit_frames == 0
    assert 0 <= still.limit_shares["finger"] < 1


def raised_right_arm(source, target, from_line):
    """The authors' text motion with the speaker's right arm held straight up from a line on (their axes: y down,
    the right arm's shoulder, elbow and wrist at 1, 2, 3, its hand at 28-48), so that the hand is far above the head."""
    lines = source.read_text().splitlines()
    rows = np.array([[float(v) for v in line.split()] for line in lines]).reshape(len(lines), 49, 3)
    raised = rows[from_line:]
    shoulder, wrist = raised[:, 1].copy(), raised[:, 3].copy()
    raised[:, 2] = shoulder + [0.0, -0.28, 0.0]
    raised[:, 3] = shoulder + [0.0, -0.54, 0.0]
    raised[:, 28:49] += (raised[:, 3] - wrist)[:, None]
    target.write_text("\n".join(" ".join(f"{v:.6f}" for v in row.ravel()) for row in rows) + "\n")
    return target


def outside_per_side(stage, poses, frames):
    """Frames with a hand vertex outside the picture, per side, counted from each frame's posed vertices."""
    counts = [0, 0]
    width, height = stage.framing.width, stage.framing.height
    for frame in range(frames):
        for side, ((positions, _), avatar) in enumerate(zip(stage.pose_both(poses, frame), stage.avatars)):
            column, row = stage.framing.project(positions[avatar.hands]).T
            counts[side] += bool(((column < 0) | (column >= width) | (row < 0) | (row >= height)).any())
    return counts


def test_each_sides_figures_are_its_own_and_add_up_to_what_its_frames_show(tmp_path, stage):
    raised = raised_right_arm(gt(), tmp_path / "raised.txt", from_line=8)
    assert read_poses(raised).frame_count == read_poses(gt()).frame_count
    spec = ClipSpec(Excerpt(str(prediction()), 0.0), Excerpt(str(raised), 0.0), None)
    result = render_clip(stage, spec, SETTINGS, tmp_path / "clip.mp4")
    poses = (pose_for(spec.left, SETTINGS), pose_for(spec.right, SETTINGS))
    left, right = result.sides
    assert [left.hand_outside_frames, right.hand_outside_frames] == outside_per_side(stage, poses, 30)
    assert right.hand_outside_frames >= 12 and left.frames == right.frames == 30
    wrist = poses[1].origins["right_hand"][:, 1]
    assert wrist[-1] > body.HEAD_CENTRE[1] > wrist[0]
    for cue, pose in zip(result.sides, poses):
        assert dataclasses.replace(cue, hand_outside_frames=0) == cues.side_cues(pose, 30, 0, 2)
