"""Inspection: the human avatar posed at one frame of a pose file, as a PLY mesh (and its joints as JSON).

    python -m stimuli.avatar POSES --frame N --out posed.ply [--joints joints.json]

Metres, y up, the avatar facing +z with its feet at the origin, posed exactly as a clip
would pose it (the whole file faced, smoothed and retargeted at its own frame rate).
The joints are the posed rig's points at ``skeleton.JOINT_NAMES``, so a retargeting can
be checked against the input in any 3D viewer, or by a test.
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
from .readers import read_poses
from .retarget import AvatarPose, retarget
from .skeleton import JOINT_NAMES


@dataclass(frozen=True)
class PosedAvatar:
    """vertices : (V, 3) float, metres; faces : (F, 3) int; joints : (49, 3) float, metres, in JOINT_NAMES order."""

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    joints: np.ndarray


def pose_file(path: str | Path) -> AvatarPose:
    """The whole pose file retargeted at its own frame rate, as a clip would see it."""
    sequence = read_poses(path)
    keypoints = motion.prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s, sequence.fps)
    return retarget(keypoints)


def posed_avatar(pose: AvatarPose, frame: int) -> PosedAvatar:
    human = Human.build()
    vertices, _ = human.pose(pose, frame, np.zeros(3))
    return PosedAvatar(vertices.astype(float), human.faces, human.colors, human.joints(pose, frame))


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


def read_ply_vertices(path: str | Path) -> np.ndarray:
    """(V, 3) float vertices of a PLY that ``write_ply`` wrote."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    count = int(next(line.split()[2] for line in data[:end].decode().splitlines()
                     if line.startswith("element vertex")))
    vertex = np.frombuffer(data, [("xyz", "<f4", (3,)), ("rgb", "u1", (3,))], count=count, offset=end)
    return vertex["xyz"].astype(float)


def write_joints(avatar: PosedAvatar, path: Path) -> None:
    joints = {name: [round(float(c), 5) for c in point] for name, point in zip(JOINT_NAMES, avatar.joints)}
    _write_atomically(path, (json.dumps({"units": "metres, y up, facing +z", "joints": joints}, indent=1)
                             + "\n").encode())


def _write_atomically(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".partial-{os.getpid()}-{path.name}")
    partial.write_bytes(data)
    os.replace(partial, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m stimuli.avatar", description=__doc__.split("\n\n")[0])
    parser.add_argument("poses", help="pose file (any format stimuli.readers reads)")
    parser.add_argument("--frame", type=int, required=True, help="frame number in the pose file, from 0")
    parser.add_argument("--out", type=Path, required=True, help="PLY file to write")
    parser.add_argument("--joints", type=Path, help="JSON file for the posed joints")
    args = parser.parse_args(argv)
    try:
        pose = pose_file(args.poses)
        if not 0 <= args.frame < pose.frame_count:
            raise InputError(args.poses, f"--frame {args.frame} is outside its {pose.frame_count} frames "
                             f"(0 to {pose.frame_count - 1})")
        avatar = posed_avatar(pose, args.frame)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    write_ply(avatar, args.out)
    if args.joints:
        write_joints(avatar, args.joints)
    print(f"wrote {args.out} ({len(avatar.vertices)} vertices, {len(avatar.faces)} triangles)"
          + (f" and {args.joints}" if args.joints else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
