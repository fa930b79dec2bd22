"""The internal skeleton every pose reader maps onto: 49 named keypoints, metres.

World frame (also the avatar's): right-handed, y up, the speaker facing +z, so x
points to the speaker's left, which is the image right when they face the camera.
"""
from dataclasses import dataclass

import numpy as np

FINGERS = ("thumb", "index", "middle", "ring", "little")
# Per finger, from the base joint outwards. The thumb's base is its CMC joint,
# the other fingers' base is the knuckle (MCP).
FINGER_JOINTS = {
    "thumb": ("cmc", "mcp", "ip", "tip"),
    "index": ("mcp", "pip", "dip", "tip"),
    "middle": ("mcp", "pip", "dip", "tip"),
    "ring": ("mcp", "pip", "dip", "tip"),
    "little": ("mcp", "pip", "dip", "tip"),
}
SIDES = ("right", "left")


def finger_joint_names(side: str, finger: str) -> list[str]:
    return [f"{side}_{finger}_{joint}" for joint in FINGER_JOINTS[finger]]


def hand_joint_names(side: str) -> list[str]:
    """The 21 hand points in the authors' order: wrist, then each finger tip first."""
    names = [f"{side}_hand"]
    for finger in FINGERS:
        names += finger_joint_names(side, finger)[::-1]
    return names


ARM_JOINTS = [f"{side}_{j}" for side in SIDES for j in ("shoulder", "elbow", "wrist")]
JOINT_NAMES = ["neck"] + ARM_JOINTS + hand_joint_names("left") + hand_joint_names("right")
JOINT_INDEX = {name: i for i, name in enumerate(JOINT_NAMES)}
REQUIRED_JOINTS = ["neck"] + ARM_JOINTS


@dataclass(frozen=True)
class PoseSequence:
    """keypoints : (T, 49, 3) float, metres, world frame; NaN rows for a hand the source lacks."""

    keypoints: np.ndarray
    fps: float
    source: str

    @property
    def frame_count(self) -> int:
        return len(self.keypoints)

    @property
    def duration_s(self) -> float:
        return self.frame_count / self.fps
