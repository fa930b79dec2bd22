import numpy as np
import pytest

from stimuli import body, cues
from stimuli.motion import prepare, shoulder_yaw
from stimuli.readers import read_poses
from stimuli.retarget import CATCH_UP_DEG_S, _hand_frame, retarget, standing_still
from stimuli.skeleton import FINGERS, JOINT_INDEX, SIDES, finger_joint_names
from tests.conftest import FRAGMENTS, all_sequences, gt, prediction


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


def windows(path, seconds=12.0, stride=2.0):
    """The clip's keypoints for every 12-s window of the file, as a study set could cut them."""
    sequence = read_poses(path)
    for start in np.arange(0.0, sequence.duration_s - seconds + 1e-9, stride):
        yield sequence, prepare(sequence.keypoints, sequence.fps, start, seconds, 30)


@pytest.mark.parametrize("fragment", FRAGMENTS)
def test_fingers_snap_rarely_and_no_more_often_on_the_generated_side(fragment):
    """At most 3 snaps (a finger joint turning over 60 degrees between the file's frames) per 12 s on either
    side, and the generated side no more than twice ground truth's plus 2; before the limits were continuous,
    ground truth snapped up to 23 times in a window, the prediction up to 42."""
    snaps = {}
    for condition, path in (("ground_truth", gt(fragment)), ("generated", prediction(fragment))):
        snaps[condition] = [cues.finger_snaps(retarget(keypoints), round(30 / sequence.fps))
                            for sequence, keypoints in windows(path)]
    assert all(len(s) > 0 for s in snaps.values())
    assert max(snaps["ground_truth"] + snaps["generated"]) <= 3, snaps
    assert max(snaps["generated"]) <= 2 * min(snaps["ground_truth"]) + 2, snaps


def test_the_source_fingers_do_snap_before_retargeting():
    """Guards the test above: the source's own finger segments turn by over 60 degrees between its frames."""
    keypoints = read_poses(gt("3821")).keypoints
    jumps = 0
    for side in SIDES:
        for finger in FINGERS:
            points = [keypoints[:, JOINT_INDEX[n]] for n in finger_joint_names(side, finger)]
            for a, b in zip(points, points[1:]):
                d = unit(b - a)
                jumps += (np.degrees(np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=1), -1, 1))) > 60).sum()
    assert jumps > 10


def step(series):
    return np.abs(np.diff(series))


@pytest.mark.parametrize("path", all_sequences(), ids=lambda p: p.stem)
def test_the_chest_turn_and_roll_and_the_wrist_bend_never_step_further_than_the_source(path):
    keypoints = clip_keypoints(path, 16.0)
    pose = retarget(keypoints)
    source_turn = np.degrees(np.unwrap(shoulder_yaw(keypoints)))
    assert step(cues.chest_turn(pose)).max() > 0.5
    assert (step(cues.chest_turn(pose)) <= step(source_turn) + 1e-6).all()
    assert np.abs(cues.chest_turn(pose)).max() < body.CHEST_MAX_YAW
    line = keypoints[:, JOINT_INDEX["left_shoulder"]] - keypoints[:, JOINT_INDEX["right_shoulder"]]
    source_roll = 0.5 * np.degrees(np.arctan2(line[:, 1], np.linalg.norm(line[:, [0, 2]], axis=1)))
    yaw = np.radians(cues.chest_turn(pose))
    unturned = np.einsum("nji,njk->nik", body_turn(yaw), pose.rotations["chest"])  # leaves the roll about z
    roll = np.degrees(np.arctan2(unturned[:, 1, 0], unturned[:, 0, 0]))
    assert (step(roll) <= step(source_roll) + 1e-6).all() and np.abs(roll).max() < body.CHEST_MAX_ROLL
    for side in SIDES:
        rest = body.CLAVICLE_REST if side == "right" else body.MIRROR_X @ body.CLAVICLE_REST
        clavicle = np.einsum("nji,nj->ni", pose.rotations["chest"], pose.rotations[f"{side}_clavicle"][:, :, 1])
        assert np.degrees(np.arccos(np.clip(clavicle @ rest, -1, 1))).max() < body.CLAVICLE_MAX_SWING
    for side in SIDES:
        fore = unit(keypoints[:, JOINT_INDEX[f"{side}_wrist"]] - keypoints[:, JOINT_INDEX[f"{side}_elbow"]])
        source_bend = np.degrees(np.arccos(np.clip(np.sum(fore * _hand_frame(keypoints, side)[:, :, 1], 1), -1, 1)))
        bend = cues.wrist_bend(pose, side)
        assert (step(bend) <= step(source_bend) + 1e-6).all(), side
        assert bend.max() < body.WRIST_MAX_BEND


def body_turn(yaw):
    """(N, 3, 3) turns about +y by yaw (N,) radians."""
    c, s, o, i = np.cos(yaw), np.sin(yaw), np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def test_the_limits_are_soft_where_the_source_goes_beyond_them():
    """Where the real speaker turns 70 degrees, the chest keeps turning towards its limit instead of stopping
    dead at it, and it is left alone where the source stays well inside."""
    keypoints = clip_keypoints(gt("3838"), 16.0)
    source, turn = np.degrees(np.unwrap(shoulder_yaw(keypoints))), cues.chest_turn(retarget(keypoints))
    beyond = np.abs(source) > body.CHEST_MAX_YAW
    assert beyond.mean() > 0.1 and len(np.unique(np.round(turn[beyond], 2))) > beyond.sum() / 2
    assert (np.diff(source[beyond]) * np.diff(turn[beyond]) >= 0).all()
    # Below the knee at 5 degrees: 5 + 10 tanh((x - 5) / 10).
    assert np.allclose(body.soft_limit(np.array([0.0, 3.0]), -5.0, 110.0, 10.0), [0.379, 3.026], atol=1e-3)
    assert np.allclose(body.soft_limit(np.array([50.0, 500.0]), -5.0, 110.0, 10.0), [50.0, 110.0], atol=1e-6)


def hinge_input_turns(pose, keypoints, side, finger, k):
    """(N - 1,) degrees: how far the source's segment k turned each frame, seen from the avatar's segment k - 1
    (the step the hinge is allowed, before its catch-up)."""
    names = finger_joint_names(side, finger)
    a, b = keypoints[:, JOINT_INDEX[names[k - 1]]], keypoints[:, JOINT_INDEX[names[k]]]
    source_hand = _hand_frame(keypoints, side)
    in_hand = np.einsum("nji,nj->ni", source_hand, unit(b - a))
    world = np.einsum("nij,nj->ni", pose.rotations[f"{side}_hand"], in_hand)
    local = np.einsum("nji,nj->ni", pose.rotations[f"{side}_{finger}_{k - 1}"], world)
    return np.degrees(np.arccos(np.clip(np.sum(local[1:] * local[:-1], axis=1), -1, 1)))


def base_input_turns(keypoints, side, finger):
    """(N - 1,) degrees: how far the source's first finger segment turned each frame in its hand's frame."""
    names = finger_joint_names(side, finger)
    a, b = keypoints[:, JOINT_INDEX[names[0]]], keypoints[:, JOINT_INDEX[names[1]]]
    in_hand = np.einsum("nji,nj->ni", _hand_frame(keypoints, side), unit(b - a))
    return np.degrees(np.arccos(np.clip(np.sum(in_hand[1:] * in_hand[:-1], axis=1), -1, 1)))


@pytest.mark.parametrize("path", all_sequences(), ids=lambda p: p.stem)
def test_every_finger_joint_steps_no_further_than_its_source_segment_turned(path):
    """Even where the source finger over-curls or bends backwards, a finger joint moves no more in a frame than
    the source segment turned (plus the catch-up), and never faster than the fingers' speed limit."""
    keypoints = clip_keypoints(path, 16.0)
    pose = retarget(keypoints)
    catch_up, top = CATCH_UP_DEG_S / 30, body.FINGER_MAX_SPEED / 30
    local = cues.finger_joint_rotations(pose)
    for side in SIDES:
        for finger in FINGERS:
            for k in (2, 3):
                output = cues.rotation_steps(local[f"{side}_{finger}_{k}"])
                allowed = np.minimum(hinge_input_turns(pose, keypoints, side, finger, k) + catch_up, top)
                assert (output <= allowed + 1e-6).all(), (side, finger, k, (output - allowed).max())
            # The base joint's two angles move together by at most the allowed step; composed as one rotation,
            # finite steps of two axes differ from that by a second-order amount (0.1 degrees).
            base = cues.rotation_steps(local[f"{side}_{finger}_1"])
            allowed = np.minimum(base_input_turns(keypoints, side, finger) + catch_up, top)
            assert (base <= allowed + 0.1).all(), (side, finger, (base - allowed).max())


def test_an_angle_is_at_its_soft_limit_where_the_limit_passes_on_under_a_fifth_of_the_source_motion():
    """``body.at_limit`` is the one definition the audit counts: the last tenth of the soft band, where tanh's slope
    (the share of the source's motion that still shows) falls below 1 - 0.9 ** 2 = 0.19."""
    low, high, band = -5.0, 110.0, 10.0
    source = np.linspace(-60.0, 200.0, 26001)
    limited = body.soft_limit(source, low, high, band)
    slope = np.gradient(limited, source)
    at = body.at_limit(limited, low, high, band)
    assert at[source > 130].all() and at[source < -25].all() and not at[(source > 0) & (source < 100)].any()
    assert slope[at].max() < 0.191 and slope[~at].min() > 0.189
