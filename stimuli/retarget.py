"""Retargeting: keypoint motion onto the fixed avatar, by directions between joints only.

The source's bone lengths are noisy (the forearm's varies by ~8 cm in the real data),
so only the direction of each bone is taken; the avatar keeps its own lengths. Each
part's rotation is built from that direction plus a roll the positions alone don't
give: the forearm's twist comes from the plane of wrist, index and little knuckle
(the hand's radial axis), and the upper arm's from the elbow's hinge. Fingers are reduced to joint
angles in the hand's frame (a 2-DOF base joint, then hinges with no sideways bend).

Every limit in ``body.py`` is soft (``body.soft_limit``), and every limited angle is
continuous in time whatever the source does: a hinge's angle is followed from frame to
frame (never re-read from -180..180, where an over-curled finger would wrap round to the
other limit), and it moves no further in a frame than the source segment itself turned, plus
``CATCH_UP_DEG_S`` (where the segment points along the hinge's axis, its angle in the hinge's
plane is noise); a base joint's two angles are followed the same way. No finger joint turns faster
than ``body.FINGER_MAX_SPEED``.
"""
import math
from dataclasses import dataclass

import numpy as np

from . import body
from .motion import shoulder_yaw
from .skeleton import FINGERS, JOINT_INDEX, SIDES, finger_joint_names

HINGE_FADE = (np.sin(np.radians(10.0)), np.sin(np.radians(30.0)))  # elbow bends over which its hinge takes over
CATCH_UP_DEG_S = 90.0  # beyond the source segment's own turn: how fast a hinge rejoins its source
HINGE_SLACK_DEG = 90.0  # how far past a limit a hinge's followed angle may wander (the output stays inside)


@dataclass(frozen=True)
class AvatarPose:
    """Per part: rotation (N, 3, 3) and origin (N, 3) in the avatar frame; plus finger angles (degrees)."""

    rotations: dict
    origins: dict
    finger_angles: dict

    @property
    def frame_count(self) -> int:
        return len(next(iter(self.origins.values())))


def _unit(v, fallback=None):
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    out = v / np.where(norm > 1e-9, norm, 1.0)
    if fallback is not None:
        out = np.where(norm > 1e-9, out, fallback)
    return out


def _frame(y_axis, x_hint):
    """(N, 3, 3) right-handed frames with columns x, y, z: y exact, x as close to the hint as allowed."""
    y = _unit(y_axis, fallback=np.array([0.0, -1.0, 0.0]))
    x = x_hint - np.sum(x_hint * y, axis=-1, keepdims=True) * y
    spare = np.cross(y, [0.0, 0.0, 1.0]) + np.cross(y, [0.0, 1.0, 0.0])
    x = _unit(np.where(np.linalg.norm(x, axis=-1, keepdims=True) > 1e-6, x, spare))
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    o, i = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([i, o, o], -1), np.stack([o, c, -s], -1), np.stack([o, s, c], -1)], -2)


def _rot_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    o, i = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    o, i = np.zeros_like(angle), np.ones_like(angle)
    return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1), np.stack([o, o, i], -1)], -2)


def _swing(a, b):
    """(N, 3, 3) shortest rotations carrying unit vectors a onto b."""
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=-1)
    cos = np.sum(a * b, axis=-1)
    angle = np.arctan2(sin, cos)
    axis = _unit(axis, fallback=np.array([1.0, 0.0, 0.0]))
    return axis_angle(axis, angle)


def axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by angle (N,) radians about unit axis (N, 3) (Rodrigues)."""
    k = np.zeros(axis.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = axis[..., 2], -axis[..., 1], axis[..., 0]
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def _limit_swing(a, b, max_deg, band_deg):
    """Unit vectors b, turned back towards a so that they lie less than max_deg from it (a soft limit)."""
    angle = np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))
    limited = body.soft_limit(angle, -np.radians(max_deg), np.radians(max_deg), np.radians(band_deg))
    moved = limited < angle
    if not moved.any():
        return b
    axis = _unit(np.cross(a, b), fallback=np.array([1.0, 0.0, 0.0]))
    turned = np.einsum("nij,nj->ni", axis_angle(axis, limited), a)
    return np.where(moved[:, None], turned, b)


def _joint(keypoints, name):
    return keypoints[:, JOINT_INDEX[name]]


def retarget(keypoints: np.ndarray, fps: float = 30.0) -> AvatarPose:
    """keypoints : (N, 49, 3) metres, faced and smoothed (``motion.prepare``), ``fps`` frames a second
    (the video's rate, for the speed limits) -> AvatarPose."""
    n = len(keypoints)
    rotations: dict[str, np.ndarray] = {}
    origins: dict[str, np.ndarray] = {}
    angles: dict[str, np.ndarray] = {}
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))

    rotations["pelvis"], origins["pelvis"] = eye, np.zeros((n, 3))
    line = _joint(keypoints, "left_shoulder") - _joint(keypoints, "right_shoulder")
    yaw = _soft(np.unwrap(shoulder_yaw(keypoints)), body.CHEST_MAX_YAW, body.CHEST_SOFT_BAND)
    tilt = np.arctan2(line[:, 1], np.linalg.norm(line[:, [0, 2]], axis=1))
    roll = _soft(0.5 * tilt, body.CHEST_MAX_ROLL, body.CHEST_ROLL_SOFT_BAND)
    chest = _rot_y(yaw) @ _rot_z(roll)
    rotations["chest"], origins["chest"] = chest, np.broadcast_to(body.LUMBAR, (n, 3))
    neck = body.LUMBAR + np.einsum("nij,j->ni", chest, body.NECK - body.LUMBAR)

    for side in SIDES:
        arm_rotations, arm_origins, finger_angles = _arm(keypoints, side, chest, neck, fps)
        rotations |= arm_rotations
        origins |= arm_origins
        angles |= finger_angles
    return AvatarPose(rotations=rotations, origins=origins, finger_angles=angles)


def _arm(keypoints, side, chest, neck, fps):
    """One arm's part rotations and origins, and its finger angles (degrees), keyed by part name."""
    rotations, origins, angles = {}, {}, {}
    rest = body.CLAVICLE_REST if side == "right" else body.MIRROR_X @ body.CLAVICLE_REST

    # Clavicle: the source's shrug and reach as a turn away from its own mean, in the chest's frame.
    clavicle = _unit(_joint(keypoints, f"{side}_shoulder") - _joint(keypoints, "neck"))
    local = np.einsum("nji,nj->ni", chest, clavicle)
    mean = _unit(local.mean(axis=0))
    turned = np.einsum("nij,j->ni", _swing(np.broadcast_to(mean, local.shape), local), rest)
    turned = _limit_swing(np.broadcast_to(rest, turned.shape), turned, body.CLAVICLE_MAX_SWING, body.CLAVICLE_SOFT_BAND)
    clavicle_world = np.einsum("nij,nj->ni", chest, turned)
    rotations[f"{side}_clavicle"] = _frame(clavicle_world, np.einsum("nij,j->ni", chest, [0.0, 0.0, 1.0]))
    origins[f"{side}_clavicle"] = neck
    shoulder = neck + body.CLAVICLE * clavicle_world

    upper = _unit(_joint(keypoints, f"{side}_elbow") - _joint(keypoints, f"{side}_shoulder"))
    fore = _unit(_joint(keypoints, f"{side}_wrist") - _joint(keypoints, f"{side}_elbow"))

    source_hand = _hand_frame(keypoints, side)
    forward = np.broadcast_to([0.0, 0.0, 1.0], fore.shape)
    if source_hand is None:
        radial, hand = forward, None
    else:
        bend_limited = _limit_swing(fore, source_hand[:, :, 1], body.WRIST_MAX_BEND, body.WRIST_SOFT_BAND)
        hand = _frame(bend_limited, source_hand[:, :, 0])
        radial = hand[:, :, 0]
    forearm = _frame(fore, np.where(np.abs(np.sum(radial * fore, -1, keepdims=True)) > 0.98, forward, radial))
    if hand is None:
        hand = forearm
    upper_arm = _frame(upper, _elbow_hinge(upper, fore, forearm))

    elbow = shoulder + body.UPPER_ARM * upper
    wrist = elbow + body.FOREARM * fore
    rotations[f"{side}_upper_arm"], origins[f"{side}_upper_arm"] = upper_arm, shoulder
    rotations[f"{side}_forearm"], origins[f"{side}_forearm"] = forearm, elbow
    rotations[f"{side}_hand"], origins[f"{side}_hand"] = hand, wrist

    for finger in FINGERS:
        base_frame = body.finger_base_frame(side, finger)
        if source_hand is None:
            flex = body.RELAXED_THUMB if finger == "thumb" else body.RELAXED_FLEXION
            finger_angles = [np.full(len(keypoints), np.radians(a)) for a in flex]
            sideways = np.zeros(len(keypoints))
        else:
            sideways, finger_angles = _finger_angles(keypoints, side, finger, source_hand, base_frame, fps)
        angles[f"{side}_{finger}"] = np.degrees(np.stack([sideways] + finger_angles, axis=1))
        segment = _rot_z(-sideways) @ _rot_x(finger_angles[0])
        position = wrist + np.einsum("nij,j->ni", hand, body.knuckle(side, finger))
        for k, length in enumerate(body.FINGER_SEGMENTS[finger]):
            if k:
                segment = segment @ _rot_x(finger_angles[k])
            world = hand @ base_frame @ segment
            name = f"{side}_{finger}_{k + 1}"
            rotations[name], origins[name] = world, position
            position = position + length * world[:, :, 1]
    return rotations, origins, angles


def _elbow_hinge(upper, fore, forearm):
    """(N, 3) the upper arm's roll reference: the elbow's hinge axis, upper x fore, where the elbow is bent.

    Near a straight elbow the hinge is undefined; there it fades into the axis the hinge has
    when the forearm is half-turned (thumb up), which is minus the forearm frame's z.
    """
    hinge = np.cross(upper, fore)
    bent = np.linalg.norm(hinge, axis=-1, keepdims=True)
    weight = np.clip((bent - HINGE_FADE[0]) / (HINGE_FADE[1] - HINGE_FADE[0]), 0.0, 1.0)
    return weight * _unit(hinge) + (1 - weight) * -forearm[:, :, 2]


def _hand_frame(keypoints, side):
    """(N, 3, 3) the source hand's frame (y to the middle knuckle, x to the thumb side), or None."""
    wrist = _joint(keypoints, f"{side}_wrist")
    index, middle, little = (_joint(keypoints, f"{side}_{f}_mcp") for f in ("index", "middle", "little"))
    if not np.isfinite(middle).all():
        return None
    return _frame(middle - wrist, index - little)


def _finger_angles(keypoints, side, finger, hand, base_frame, fps):
    """Sideways angle of the base joint and flexion of each joint, radians, within the limits."""
    names = finger_joint_names(side, finger)
    points = [_joint(keypoints, name) for name in names]
    to_base = np.einsum("ij,nkj->nik", base_frame.T, hand)
    directions = [np.einsum("nij,nj->ni", to_base, _unit(b - a)) for a, b in zip(points, points[1:])]
    if finger == "thumb":
        limits_deg, sideways_limit = list(body.THUMB_LIMITS.values()), body.THUMB_SIDEWAYS
    else:
        limits_deg, sideways_limit = list(body.FINGER_LIMITS.values()), body.FINGER_SIDEWAYS
    limits = [(math.radians(low), math.radians(high)) for low, high in limits_deg]
    band, top_speed = math.radians(body.FINGER_SOFT_BAND), math.radians(body.FINGER_MAX_SPEED) / fps
    d = directions[0]
    flex = np.arcsin(np.clip(d[:, 2], -1.0, 1.0))
    sideways = np.arctan2(d[:, 0], np.where(np.abs(d[:, 1]) > 1e-6, np.abs(d[:, 1]), 1e-6))
    # Sideways angle means little when the finger points into the palm; fade it out there.
    sideways, base_flex = _follow_base(_soft(sideways * np.cos(flex) ** 2, sideways_limit, body.FINGER_SOFT_BAND),
                                       body.soft_limit(flex, *limits[0], band), d,
                                       math.radians(CATCH_UP_DEG_S) / fps, top_speed)
    flexions = [base_flex]
    frame = _rot_z(-sideways) @ _rot_x(flexions[0])
    for d, limit in zip(directions[1:], limits[1:]):
        local = np.einsum("nji,nj->ni", frame, d)
        followed = _follow_hinge(local, *limit, math.radians(CATCH_UP_DEG_S) / fps, top_speed)
        angle = body.soft_limit(followed, *limit, band)
        flexions.append(angle)
        frame = frame @ _rot_x(angle)
    return sideways, flexions


def _soft(angle, limit_deg, band_deg):
    """Radians within +-limit_deg, by ``body.soft_limit``."""
    limit = np.radians(limit_deg)
    return body.soft_limit(angle, -limit, limit, np.radians(band_deg))


def _follow_hinge(local, low, high, catch_up, top_step):
    """(N,) radians: a hinge's flexion (about x, +y towards +z) for segment directions ``local`` (N, 3)
    in the parent's frame, followed from frame to frame.

    Each frame moves from the last towards the direction's angle in the hinge's plane the short
    way round, by at most the segment's own turn plus ``catch_up``, never more than ``top_step``
    (radians), and stays within ``HINGE_SLACK_DEG`` of the limits, so an over-curled finger stays
    curled rather than wrapping round to a straight one, and a direction along the axis (whose
    plane angle flips) moves nothing.
    """
    raw = np.arctan2(local[:, 2], local[:, 1])
    turn = np.arccos(np.clip(np.sum(local[1:] * local[:-1], axis=1), -1.0, 1.0))
    slack = math.radians(HINGE_SLACK_DEG)
    lowest, highest = low - slack, high + slack
    middle = (low + high) / 2
    angle = min(max(middle + _wrap(raw[0] - middle), lowest), highest)
    out = [angle]
    for target, step in zip(raw[1:].tolist(), np.minimum(turn + catch_up, top_step).tolist()):
        angle = min(max(angle + min(max(_wrap(target - angle), -step), step), lowest), highest)
        out.append(angle)
    return np.array(out)


def _follow_base(sideways, flex, directions, catch_up, top_step):
    """The base joint's two angles (N,) radians, followed: each frame they move towards their values by at most
    the segment's own turn (``directions`` (N, 3), unit) plus ``catch_up``, and never more than ``top_step``,
    both together (the length of the step in the plane of the two angles, the joint's turn)."""
    turn = np.arccos(np.clip(np.sum(directions[1:] * directions[:-1], axis=1), -1.0, 1.0))
    steps = np.minimum(turn + catch_up, top_step).tolist()
    side, bend = float(sideways[0]), float(flex[0])
    out_side, out_bend = [side], [bend]
    for target_side, target_bend, step in zip(sideways[1:].tolist(), flex[1:].tolist(), steps):
        move_side, move_bend = target_side - side, target_bend - bend
        scale = min(1.0, step / max(math.hypot(move_side, move_bend), 1e-12))
        side, bend = side + scale * move_side, bend + scale * move_bend
        out_side.append(side)
        out_bend.append(bend)
    return np.array(out_side), np.array(out_bend)


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def standing_still() -> AvatarPose:
    """A one-frame AvatarPose: upright, arms hanging relaxed, thumbs forward."""
    keypoints = np.full((1, len(JOINT_INDEX), 3), np.nan)
    for side, x in (("right", -1.0), ("left", 1.0)):
        for joint, point in (("shoulder", (0.17, -0.02, 0.0)), ("elbow", (0.20, -0.30, -0.03)),
                             ("wrist", (0.205, -0.55, 0.02))):
            keypoints[0, JOINT_INDEX[f"{side}_{joint}"]] = (x * point[0], point[1], point[2])
    keypoints[0, JOINT_INDEX["neck"]] = 0.0
    return retarget(keypoints)
