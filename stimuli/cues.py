"""Per-side figures of a clip that are not the motion's quality: what a viewer could tell the sides apart by.

A side is one avatar as the viewer sees it (left or right in the picture). Its figures come
from its retargeted pose and the render's check of its hands:

- ``finger_snaps``: steps of a finger joint (its rotation relative to its parent, any axis)
  larger than ``SNAP_DEG`` between samples ``step_s`` apart, normally the source file's rate,
  over both hands;
- at a limit: angles at their limit in ``body.py`` by ``body.at_limit`` (the last tenth of the soft band). For the
  fingers, frames summed over the avatar's ``FINGER_ANGLES`` finger angles (four a finger:
  the base joint's sideways turn and three flexions), since in almost every frame some
  finger angle of a relaxed hand touches a limit; for the wrists, frames in which either
  wrist's bend does; for the chest, frames in which its turn does;
- ``hand_outside_frames``: frames in which a vertex of either hand lay outside the picture.
"""
from dataclasses import asdict, dataclass

import numpy as np

from . import body
from .retarget import AvatarPose
from .skeleton import FINGERS, SIDES

SNAP_DEG = 60.0
FINGER_ANGLES = len(SIDES) * len(FINGERS) * 4


@dataclass(frozen=True)
class SideCues:
    """One side's figures over one clip; counts of frames (or, for snaps, of joint steps)."""

    frames: int
    hand_outside_frames: int
    finger_snaps: int
    finger_limit_angle_frames: int
    wrist_limit_frames: int
    chest_turn_limit_frames: int

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def limit_shares(self) -> dict[str, float]:
        """Share at each limit: of the finger angles' frames, of the frames for the wrists and the chest."""
        frames = max(self.frames, 1)
        return {"finger": self.finger_limit_angle_frames / (frames * FINGER_ANGLES),
                "wrist": self.wrist_limit_frames / frames, "chest_turn": self.chest_turn_limit_frames / frames}

    def summary(self) -> list[str]:
        """Two lines for a contact sheet's label."""
        shares = self.limit_shares
        return [f"hand out {self.hand_outside_frames} of {self.frames} frames, {self.finger_snaps} finger snaps",
                f"at limit: fingers {100 * shares['finger']:.1f} %, wrists {100 * shares['wrist']:.1f} %, "
                f"chest {100 * shares['chest_turn']:.1f} %"]


def side_cues(pose: AvatarPose, frames: int, hand_outside_frames: int, step_frames: int) -> SideCues:
    """The side's figures: pose at the video rate (one frame for a still avatar), ``frames`` rendered."""
    if pose.frame_count == 1:
        snaps, at_limit = 0, {name: int(hit[0]) * frames for name, hit in limit_frames(pose).items()}
    else:
        snaps, at_limit = finger_snaps(pose, step_frames), {n: int(h.sum()) for n, h in limit_frames(pose).items()}
    return SideCues(frames=frames, hand_outside_frames=hand_outside_frames, finger_snaps=snaps,
                    finger_limit_angle_frames=at_limit["finger"], wrist_limit_frames=at_limit["wrist"],
                    chest_turn_limit_frames=at_limit["chest_turn"])


def finger_joint_rotations(pose: AvatarPose) -> dict[str, np.ndarray]:
    """Per finger joint (``right_index_1`` …): (N, 3, 3) rotation of its segment relative to its parent."""
    local = {}
    for side in SIDES:
        for finger in FINGERS:
            parent = pose.rotations[f"{side}_hand"] @ body.finger_base_frame(side, finger)
            for k in (1, 2, 3):
                name = f"{side}_{finger}_{k}"
                child = pose.rotations[name]
                local[name] = np.transpose(parent, (0, 2, 1)) @ child
                parent = child
    return local


def rotation_steps(rotations: np.ndarray, step_frames: int = 1) -> np.ndarray:
    """(M,) degrees: the angle of the rotation between samples ``step_frames`` apart of (N, 3, 3) rotations."""
    sampled = rotations[::step_frames]
    relative = np.transpose(sampled[:-1], (0, 2, 1)) @ sampled[1:]
    cos = (np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def finger_snaps(pose: AvatarPose, step_frames: int) -> int:
    """How many steps of any finger joint exceed ``SNAP_DEG`` between samples ``step_frames`` apart."""
    return int(sum((rotation_steps(r, step_frames) > SNAP_DEG).sum() for r in finger_joint_rotations(pose).values()))


def limit_frames(pose: AvatarPose) -> dict[str, np.ndarray]:
    """(N,) per limit: "finger", how many finger angles lie at a limit; "wrist", "chest_turn", whether
    either wrist's bend or the chest's turn does."""
    n = pose.frame_count
    finger, wrist = np.zeros(n, int), np.zeros(n, bool)
    for side in SIDES:
        for name in FINGERS:
            thumb = name == "thumb"
            limits = list((body.THUMB_LIMITS if thumb else body.FINGER_LIMITS).values())
            sideways = body.THUMB_SIDEWAYS if thumb else body.FINGER_SIDEWAYS
            angles = pose.finger_angles[f"{side}_{name}"]
            finger += body.at_limit(angles[:, 0], -sideways, sideways, body.FINGER_SOFT_BAND)
            for column, (low, high) in enumerate(limits, start=1):
                finger += body.at_limit(angles[:, column], low, high, body.FINGER_SOFT_BAND)
        wrist |= body.at_limit(wrist_bend(pose, side), -body.WRIST_MAX_BEND, body.WRIST_MAX_BEND, body.WRIST_SOFT_BAND)
    chest = body.at_limit(chest_turn(pose), -body.CHEST_MAX_YAW, body.CHEST_MAX_YAW, body.CHEST_SOFT_BAND)
    return {"finger": finger, "wrist": wrist, "chest_turn": chest}


def wrist_bend(pose: AvatarPose, side: str) -> np.ndarray:
    """(N,) degrees between the forearm's axis and the hand's (wrist to middle knuckle)."""
    cos = np.sum(pose.rotations[f"{side}_forearm"][:, :, 1] * pose.rotations[f"{side}_hand"][:, :, 1], axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def chest_turn(pose: AvatarPose) -> np.ndarray:
    """(N,) degrees: the chest's turn about the vertical, positive to the speaker's left."""
    x = pose.rotations["chest"][:, :, 0]
    return np.degrees(np.arctan2(-x[:, 2], x[:, 0]))
