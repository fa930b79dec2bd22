import numpy as np
import pytest

from stimuli import body
from stimuli.motion import prepare
from stimuli.readers import read_poses
from stimuli.retarget import retarget, standing_still
from stimuli.skeleton import FINGERS, JOINT_INDEX, SIDES
from tests.conftest import all_sequences, gt


def clip_keypoints(path, seconds=12.0):
    sequence = read_poses(path)
    return prepare(sequence.keypoints, sequence.fps, 0.0, seconds, 30)


@pytest.fixture(scope="module")
def keypoints():
    return clip_keypoints(gt())


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_the_avatar_keeps_its_own_bone_lengths(keypoints):
    pose = retarget(keypoints)
    source = np.linalg.norm(keypoints[:, JOINT_INDEX["right_wrist"]] - keypoints[:, JOINT_INDEX["right_elbow"]], axis=1)
    avatar = np.linalg.norm(pose.origins["right_hand"] - pose.origins["right_forearm"], axis=1)
    assert source.std() > 0.01
    assert np.allclose(avatar, body.FOREARM)


def test_bones_point_where_the_source_bones_point(keypoints):
    pose = retarget(keypoints)
    for side in SIDES:
        fore = unit(keypoints[:, JOINT_INDEX[f"{side}_wrist"]] - keypoints[:, JOINT_INDEX[f"{side}_elbow"]])
        upper = unit(keypoints[:, JOINT_INDEX[f"{side}_elbow"]] - keypoints[:, JOINT_INDEX[f"{side}_shoulder"]])
        assert np.allclose(pose.rotations[f"{side}_forearm"][:, :, 1], fore)
        assert np.allclose(pose.rotations[f"{side}_upper_arm"][:, :, 1], upper)


def test_every_part_rotation_is_a_proper_rotation(keypoints):
    pose = retarget(keypoints)
    for name, rotation in pose.rotations.items():
        assert np.allclose(rotation @ np.transpose(rotation, (0, 2, 1)), np.eye(3), atol=1e-9), name
        assert np.allclose(np.linalg.det(rotation), 1.0), name


def test_the_forearm_twists_with_the_plane_of_the_hand(keypoints):
    """Turning the source's hand about the forearm axis turns the avatar's forearm by the same roll."""
    turned = keypoints.copy()
    elbow, wrist = keypoints[:, JOINT_INDEX["left_elbow"]], keypoints[:, JOINT_INDEX["left_wrist"]]
    axis = unit(wrist - elbow)
    angle = np.radians(40)
    hand = [JOINT_INDEX[n] for n in JOINT_INDEX if n.startswith("left_") and n.split("_")[1] in FINGERS]
    for j in hand:
        v = keypoints[:, j] - wrist
        along = np.sum(v * axis, axis=1, keepdims=True) * axis
        across = v - along
        turned[:, j] = wrist + along + np.cos(angle) * across + np.sin(angle) * np.cross(axis, across)
    before, after = retarget(keypoints), retarget(turned)
    x0, x1 = before.rotations["left_forearm"][:, :, 0], after.rotations["left_forearm"][:, :, 0]
    roll = np.arctan2(np.sum(np.cross(x0, x1) * axis, axis=1), np.sum(x0 * x1, axis=1))
    assert np.allclose(roll, angle, atol=1e-6)


def finger_joint_angles(pose, side, finger):
    """Measured from the posed segment frames: flexion at each joint and sideways bend at the hinges."""
    frames = [pose.rotations[f"{side}_{finger}_{k}"] for k in (1, 2, 3)]
    base = pose.rotations[f"{side}_hand"] @ body.finger_base_frame(side, finger)
    flexion, sideways = [], []
    for k, (parent, child) in enumerate(zip([base] + frames[:-1], frames)):
        local = np.einsum("nji,nj->ni", parent, child[:, :, 1])
        # The base joint turns sideways first, then flexes out of the palm's plane; hinges flex in their plane.
        flex = np.arcsin(np.clip(local[:, 2], -1, 1)) if k == 0 else np.arctan2(local[:, 2], local[:, 1])
        flexion.append(np.degrees(flex))
        side = np.arctan2(local[:, 0], local[:, 1]) if k == 0 else np.arcsin(np.clip(local[:, 0], -1, 1))
        sideways.append(np.degrees(side))
    return flexion, sideways


@pytest.mark.parametrize("path", all_sequences(), ids=lambda p: p.stem)
def test_fingers_bend_only_within_their_limits(path):
    pose = retarget(clip_keypoints(path))
    for side in SIDES:
        for finger in FINGERS:
            limits = list((body.THUMB_LIMITS if finger == "thumb" else body.FINGER_LIMITS).values())
            flexion, sideways = finger_joint_angles(pose, side, finger)
            for angle, (low, high) in zip(flexion, limits):
                assert angle.min() >= low - 1e-6 and angle.max() <= high + 1e-6, (side, finger)
            assert np.abs(sideways[1]).max() < 1e-6 and np.abs(sideways[2]).max() < 1e-6, (side, finger)
            limit = body.THUMB_SIDEWAYS if finger == "thumb" else body.FINGER_SIDEWAYS
            assert np.abs(sideways[0]).max() <= limit + 1e-6


def test_the_source_fingers_do_break_those_limits_before_retargeting():
    """Guards the test above against passing only because the data is tame."""
    keypoints = clip_keypoints(gt("3821"))
    names = [f"right_index_{j}" for j in ("pip", "dip", "tip")]
    a, b, c = (keypoints[:, JOINT_INDEX[n]] for n in names)
    bend = np.degrees(np.arccos(np.clip(np.sum(unit(b - a) * unit(c - b), axis=1), -1, 1)))
    assert bend.max() > body.FINGER_LIMITS["dip"][1] or (bend > 5).mean() > 0.5


def test_a_source_without_hands_gets_relaxed_hands_that_follow_the_forearm(keypoints):
    no_hands = keypoints.copy()
    no_hands[:, 7:] = np.nan
    pose = retarget(no_hands)
    assert np.allclose(pose.rotations["right_hand"], pose.rotations["right_forearm"])
    assert all(np.isfinite(r).all() for r in pose.rotations.values())


def test_standing_still_is_one_upright_frame():
    pose = standing_still()
    assert pose.frame_count == 1
    right, left = pose.origins["right_hand"][0], pose.origins["left_hand"][0]
    assert right[1] < 1.0 and right[0] < 0 < left[0]
