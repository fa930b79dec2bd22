"""Inspection: the human avatar posed as a clip would pose it, from a pose file.

    python -m stimuli.avatar POSES --frame N --out posed.ply [--joints joints.json]
    python -m stimuli.avatar POSES --frames START:END --joints joints.json

The first writes the body at one frame as a PLY mesh (and its joints as JSON); the second
writes the posed joints of every frame from START up to, not including, END (either may be
left out: the file's first frame, its end) as ``{"units", "fps", "first_frame", "frames":
[{joint: [x, y, z]}, ...]}``, to follow a retargeting over time. Metres, y up, the avatar
facing +z with its feet at the origin, posed exactly as a clip would pose it (the whole file
faced, smoothed and retargeted at its own frame rate). The joints are the posed rig's points
at ``skeleton.JOINT_NAMES``, so a retargeting can be checked against the input in any 3D
viewer, or by a test.
"""
import argparse
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import motion
from .errors import InputError
from .human import Human
from .readers import load_motion
from .retarget import AvatarPose, retarget
from .skeleton import JOINT_NAMES

UNITS = "metres, y up, facing +z"


@dataclass(frozen=True)
class PosedAvatar:
    """vertices : (V, 3) float, metres; faces : (F, 3) int; joints : (49, 3) float, metres, in JOINT_NAMES order."""

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    joints: np.ndarray


def pose_file(path: str | Path) -> AvatarPose:
    """The whole pose file retargeted at its own frame rate, as a clip would see it."""
    sequence = load_motion(path)
    keypoints = motion.prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s, sequence.fps)
    return retarget(keypoints, sequence.fps)


def posed_avatar(pose: AvatarPose, frame: int) -> PosedAvatar:
    human = Human.build()
    vertices, _ = human.pose(pose, frame, np.zeros(3))
    return PosedAvatar(vertices.astype(float), human.faces, human.colors, human.joints(pose, frame))


def posed_joints(pose: AvatarPose, frames: range) -> np.ndarray:
    """(len(frames), 49, 3) float, metres: the posed rig's joints at each frame, in JOINT_NAMES order."""
    human = Human.build()
    return np.array([human.joints(pose, frame) for frame in frames]).reshape(len(frames), len(JOINT_NAMES), 3)


def frame_range(text: str, frame_count: int) -> range:
    """The frames ``START:END`` names (END excluded; START defaults to 0, END to the file's end); a ValueError
    saying what is wrong otherwise."""
    start_text, colon, end_text = text.partition(":")
    try:
        if not colon:
            raise ValueError
        start = int(start_text) if start_text.strip() else 0
        end = int(end_text) if end_text.strip() else frame_count
    except ValueError:
        raise ValueError(f"--frames {text!r} is not START:END (frame numbers from 0, e.g. 0:60)") from None
    if not 0 <= start < end <= frame_count:
        raise ValueError(f"--frames {text} is not a range within the file's {frame_count} frames (START from 0, "
                         f"END after START and at most {frame_count})")
    return range(start, end)


def _joint_dict(points: np.ndarray) -> dict[str, list[float]]:
    return {name: [round(float(c), 5) for c in point] for name, point in zip(JOINT_NAMES, points)}


def write_ply(avatar: PosedAvatar, path: Path) -> None:
    """Binary little-endian PLY: float vertices with 8-bit colours, triangle faces."""
    vertex = np.zeros(len(avatar.vertices), [("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                              ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    vertex["x"], vertex["y"], vertex["z"] = avatar.vertices.T
    rgb = np.clip(np.round(avatar.colors[:, :3] * 255), 0, 255).astype(np.uint8)
    vertex["red"], vertex["green"], vertex["blue"] = rgb.T
    faces = np.zeros(len(avatar.faces), [("n", "u1"), ("v", "<i4", (3,))])
    faces["n"], faces["v"] = 3, avatar.faces
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertex)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    _write_atomically(path, header.encode() + vertex.tobytes() + faces.tobytes())


def write_joints(avatar: PosedAvatar, path: Path) -> None:
    _write_atomically(path, (json.dumps({"units": UNITS, "joints": _joint_dict(avatar.joints)}, indent=1)
                             + "\n").encode())


def write_joint_frames(joints: np.ndarray, fps: float, first_frame: int, path: Path) -> None:
    """joints : (N, 49, 3) float, metres, the frames from ``first_frame`` on, at the pose file's ``fps``."""
    frames = [_joint_dict(points) for points in joints]
    _write_atomically(path, (json.dumps({"units": UNITS, "fps": fps, "first_frame": first_frame, "frames": frames})
                             + "\n").encode())


def _write_atomically(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".partial-{os.getpid()}-{path.name}")
    partial.write_bytes(data)
    os.replace(partial, path)


def _chosen_frames(args: argparse.Namespace, frame_count: int) -> range:
    try:
        if args.frames is not None:
            return frame_range(args.frames, frame_count)
        if not 0 <= args.frame < frame_count:
            raise ValueError(f"--frame {args.frame} is outside its {frame_count} frames (0 to {frame_count - 1})")
        return range(args.frame, args.frame + 1)
    except ValueError as error:
        raise InputError(args.poses, str(error)) from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m stimuli.avatar", description=__doc__.split("\n\n")[0])
    parser.add_argument("poses", help="pose file (any format stimuli.readers reads)")
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--frame", type=int, help="frame number in the pose file, from 0: writes the body (--out)")
    which.add_argument("--frames", metavar="START:END",
                       help="frames START up to, not including, END: writes their joints (--joints)")
    parser.add_argument("--out", type=Path, help="PLY file to write (with --frame)")
    parser.add_argument("--joints", type=Path, help="JSON file for the posed joints")
    args = parser.parse_args(argv)
    if args.frame is not None and args.out is None:
        parser.error("--frame needs --out posed.ply")
    if args.frames is not None and (args.joints is None or args.out is not None):
        parser.error("--frames writes joints only: give --joints joints.json and no --out")
    try:
        pose = pose_file(args.poses)
        frames = _chosen_frames(args, pose.frame_count)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.frames is not None:
        write_joint_frames(posed_joints(pose, frames), load_motion(args.poses).fps, frames.start, args.joints)
        print(f"wrote {args.joints} (joints of frames {frames.start} to {frames.stop - 1})")
        return 0
    avatar = posed_avatar(pose, frames.start)
    write_ply(avatar, args.out)
    if args.joints:
        write_joints(avatar, args.joints)
    print(f"wrote {args.out} ({len(avatar.vertices)} vertices, {len(avatar.faces)} triangles)"
          + (f" and {args.joints}" if args.joints else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
