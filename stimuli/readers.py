"""Pose readers: the authors' 49-keypoint text, a documented .npz, and BVH, onto the internal skeleton.

Every reader returns a :class:`PoseSequence` in the world frame of ``skeleton.py``
or raises one :class:`InputError` naming the file, the line or joint, and the problem.

The .npz format:
    keypoints   : (T, J, 3) float, metres; y up, the speaker facing +z
    fps         : scalar frames per second
    joint_names : (J,) str, names from ``skeleton.JOINT_NAMES``; the neck, shoulders,
                  elbows and wrists are required, a hand is all 21 of its points or none
"""
import re
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import InputError
from .skeleton import JOINT_INDEX, JOINT_NAMES, REQUIRED_JOINTS, SIDES, PoseSequence, hand_joint_names

TEXT_FPS = 15.0
# The authors' axes are the source camera's (y down, z away from the camera); the
# world frame is y up with the speaker facing the camera, a rotation of 180° about x.
TEXT_TO_WORLD = np.array([1.0, -1.0, -1.0])
POSE_SUFFIXES = (".txt", ".npz", ".bvh")  # the formats read_poses reads, in its order


def read_poses(path: str | Path) -> PoseSequence:
    """The pose file at ``path``, read by the reader its suffix names (.txt, .npz or .bvh)."""
    path = Path(path)
    readers = dict(zip(POSE_SUFFIXES, (read_keypoint_text, read_npz, read_bvh)))
    reader = readers.get(path.suffix.lower())
    if reader is None:
        raise InputError(path, f"unknown pose format {path.suffix!r} (expected .txt, .npz or .bvh)")
    if not path.is_file():
        raise InputError(path, "pose file not found")
    try:
        return reader(path)
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(path, f"cannot read pose file ({error})") from None


def read_keypoint_text(path: str | Path) -> PoseSequence:
    """The authors' format: one line per frame at 15 fps, 147 floats = 49 × (x, y, z)."""
    rows = []
    with open(path, encoding="ascii") as lines:
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            values = line.split()
            if len(values) != 3 * len(JOINT_NAMES):
                raise InputError(path, f"expected {3 * len(JOINT_NAMES)} values, found {len(values)}",
                                 f"line {number}")
            try:
                row = np.array(values, dtype=float).reshape(len(JOINT_NAMES), 3)
            except ValueError:
                bad = next(v for v in values if not _is_float(v))
                raise InputError(path, f"{bad!r} is not a number", f"line {number}") from None
            _check_finite(path, row[None], f"line {number}")
            rows.append(row)
    if not rows:
        raise InputError(path, "no frames")
    keypoints = np.stack(rows) * TEXT_TO_WORLD
    return PoseSequence(keypoints=keypoints, fps=TEXT_FPS, source=str(path))


def read_npz(path: str | Path) -> PoseSequence:
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = {"keypoints", "fps", "joint_names"} - set(data.files)
            if missing:
                raise InputError(path, f"missing array(s) {', '.join(sorted(missing))}")
            keypoints = np.asarray(data["keypoints"], dtype=float)
            fps = float(data["fps"])
            names = [str(n) for n in data["joint_names"]]
    except (ValueError, EOFError) as error:
        if isinstance(error, InputError):
            raise
        raise InputError(path, f"not a readable .npz file ({error})") from None
    if keypoints.ndim != 3 or keypoints.shape[2] != 3 or keypoints.shape[1] != len(names):
        raise InputError(path, f"keypoints must have shape (T, {len(names)}, 3), not {keypoints.shape}")
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(path, f"fps must be a positive number, not {fps}")
    return _onto_skeleton(path, keypoints, names, fps)


def _onto_skeleton(path, keypoints, names, fps):
    for name in names:
        if name not in JOINT_INDEX:
            raise InputError(path, "unknown joint name (see stimuli/skeleton.py for the names)",
                             f"joint {name!r}")
    if len(set(names)) != len(names):
        raise InputError(path, "joint names repeat")
    for name in REQUIRED_JOINTS:
        if name not in names:
            raise InputError(path, "required joint is missing", f"joint {name!r}")
    for side in SIDES:
        hand = hand_joint_names(side)[1:]
        present = [n for n in hand if n in names]
        if present and len(present) != len(hand):
            absent = next(n for n in hand if n not in names)
            raise InputError(path, "a hand needs all of its points or none", f"joint {absent!r}")
    if len(keypoints) == 0:
        raise InputError(path, "no frames")
    for j, name in enumerate(names):
        bad = ~np.isfinite(keypoints[:, j]).all(axis=1)
        if bad.any():
            raise InputError(path, "value is NaN or infinite", f"frame {int(np.argmax(bad))}, joint {name!r}")
    full = np.full((len(keypoints), len(JOINT_NAMES), 3), np.nan)
    for j, name in enumerate(names):
        full[:, JOINT_INDEX[name]] = keypoints[:, j]
    for side in SIDES:
        if f"{side}_hand" not in names:
            full[:, JOINT_INDEX[f"{side}_hand"]] = full[:, JOINT_INDEX[f"{side}_wrist"]]
    return PoseSequence(keypoints=full, fps=fps, source=str(path))


def _is_float(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def _check_finite(path, keypoints, where):
    bad = ~np.isfinite(keypoints).all(axis=2)
    if bad.any():
        _, joint = np.argwhere(bad)[0]
        raise InputError(path, "value is NaN or infinite", f"{where}, joint {JOINT_NAMES[joint]!r}")


# --- BVH -------------------------------------------------------------------

_ARM_PARTS = {
    "shoulder": ("arm", "upperarm", "uparm", "humerus", "shoulder"),
    "elbow": ("forearm", "lowerarm", "elbow"),
    "wrist": ("hand", "wrist"),
}
_FINGER_WORDS = {"thumb": ("thumb",), "index": ("index",), "middle": ("middle",),
                 "ring": ("ring",), "little": ("pinky", "little", "pinkie")}


class _BvhJoint:
    def __init__(self, name: str, parent: "_BvhJoint | None") -> None:
        self.name, self.parent = name, parent
        self.offset = np.zeros(3)
        self.channels: list[str] = []
        self.end_offset: np.ndarray | None = None
        self.children: list[_BvhJoint] = []


def read_bvh(path: str | Path) -> PoseSequence:
    """BVH motion capture: forward kinematics of every joint, then named joints onto the skeleton.

    Joint names are matched the way common rigs spell them (Mixamo, CMU, GENEA/Trinity,
    Talking With Hands): ``RightArm``/``b_r_arm`` is the shoulder joint, ``RightForeArm``
    the elbow, ``RightHand`` the wrist, and each finger's last three joints plus its end
    site give its four points. Joints that map onto nothing (legs, spine) are ignored.
    """
    text = Path(path).read_text(encoding="utf-8", errors="strict")
    tokens = text.split()
    joints, position = _parse_hierarchy(path, tokens)
    frames, frame_time, motion = _parse_motion(path, tokens, position, sum(len(j.channels) for j in joints), text)
    world = _forward_kinematics(joints, motion, frames)
    mapped = _map_bvh_joints(path, joints)
    names = list(mapped)
    keypoints = np.stack([world[(joint.name, use_end)] for joint, use_end in mapped.values()], axis=1)
    root = world[(joints[0].name, False)]
    keypoints = _rotate_up_to_y(keypoints, keypoints[:, names.index("neck")] - root)
    return _onto_skeleton(path, keypoints, names, 1.0 / frame_time)


def _parse_hierarchy(path, tokens: list[str]) -> tuple[list[_BvhJoint], int]:
    """(the joints in file order, the index of the token after MOTION)."""
    if not tokens or tokens[0] != "HIERARCHY":
        raise InputError(path, "not a BVH file (no HIERARCHY)")
    malformed = InputError(path, "malformed BVH HIERARCHY")
    joints: list[_BvhJoint] = []
    stack: list[_BvhJoint | None] = []  # whose each open brace is: a joint's, or None for an End Site's
    current: _BvhJoint | None = None
    end_site, i = False, 1
    try:
        while tokens[i] != "MOTION":
            word = tokens[i]
            if word in ("ROOT", "JOINT"):
                if stack and stack[-1] is None:
                    raise malformed
                current = _BvhJoint(tokens[i + 1], stack[-1] if stack else None)
                if current.parent is not None:
                    current.parent.children.append(current)
                joints.append(current)
                i += 2
            elif word == "End":
                end_site = True
                i += 2
            elif word == "{":
                stack.append(None if end_site else current)
                i += 1
            elif word == "}":
                stack.pop()
                current, end_site = stack[-1] if stack else None, False
                i += 1
            elif word == "OFFSET":
                offset = np.array(tokens[i + 1:i + 4], dtype=float)
                owner = stack[-2] if end_site else current  # an End Site's offset is its joint's
                if owner is None or len(offset) != 3:
                    raise malformed
                if end_site:
                    owner.end_offset = offset
                else:
                    owner.offset = offset
                i += 4
            elif word == "CHANNELS":
                if current is None or end_site:
                    raise malformed
                count = int(tokens[i + 1])
                current.channels = tokens[i + 2:i + 2 + count]
                i += 2 + count
            else:
                raise InputError(path, f"unexpected word {word!r} in HIERARCHY")
    except InputError:
        raise
    except (IndexError, ValueError):
        raise malformed from None
    if not joints:
        raise InputError(path, "BVH has no joints")
    return joints, i + 1


def _motion_header_error(path, text):
    """The error for a bad 'Frames:'/'Frame Time:' header, naming the line after the one that says MOTION."""
    motion = re.search(r"^[ \t]*MOTION[ \t\r]*$", text, re.MULTILINE)
    line = text.count("\n", 0, motion.start()) + 2 if motion else None
    return InputError(path, "malformed BVH MOTION header (expected 'Frames:' and 'Frame Time:')",
                      f"line {line}" if line else None)


def _parse_motion(path, tokens, i, channel_count, text):
    if tokens[i:i + 1] != ["Frames:"] or tokens[i + 2:i + 4] != ["Frame", "Time:"]:
        raise _motion_header_error(path, text)
    try:
        frames, frame_time = int(tokens[i + 1]), float(tokens[i + 4])
    except (IndexError, ValueError):
        raise _motion_header_error(path, text) from None
    if frame_time <= 0 or frames <= 0:
        raise InputError(path, f"BVH needs frames and a positive frame time, not {frames} and {frame_time}")
    values = tokens[i + 5:]
    if len(values) != frames * channel_count:
        raise InputError(path, f"expected {frames} frames × {channel_count} channels = "
                         f"{frames * channel_count} values, found {len(values)}")
    try:
        motion = np.array(values, dtype=float).reshape(frames, channel_count)
    except ValueError:
        raise InputError(path, "BVH motion values are not all numbers") from None
    bad = ~np.isfinite(motion).all(axis=1)
    if bad.any():
        raise InputError(path, "value is NaN or infinite", f"motion frame {int(np.argmax(bad))}")
    return frames, frame_time, motion


def _forward_kinematics(joints: list[_BvhJoint], motion: np.ndarray,
                        frames: int) -> dict[tuple[str, bool], np.ndarray]:
    """(joint name, whether its end site is meant) -> (frames, 3) world positions."""
    world: dict[tuple[str, bool], np.ndarray] = {}
    rotations: dict[str, np.ndarray] = {}
    column = 0
    for joint in joints:
        translation = np.broadcast_to(joint.offset, (frames, 3)).copy()
        axes, angles = "", []
        for k, channel in enumerate(joint.channels):
            values = motion[:, column + k]
            kind, axis = channel[1:].lower(), channel[0].upper()
            if kind == "position":
                translation[:, "XYZ".index(axis)] = values
            elif kind == "rotation":
                axes += axis
                angles.append(values)
        column += len(joint.channels)
        local = (Rotation.from_euler(axes, np.stack(angles, axis=1), degrees=True).as_matrix()
                 if axes else np.broadcast_to(np.eye(3), (frames, 3, 3)))
        if joint.parent is None:
            rotation, position = local, translation
        else:
            parent_rotation = rotations[joint.parent.name]
            rotation = parent_rotation @ local
            position = world[(joint.parent.name, False)] + np.einsum("tij,tj->ti", parent_rotation, translation)
        rotations[joint.name] = rotation
        world[(joint.name, False)] = position
        if joint.end_offset is not None:
            world[(joint.name, True)] = position + rotation @ joint.end_offset
    return world


def _name_parts(name):
    name = name.rsplit(":", 1)[-1]
    words = re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", name)
    words = [w.lower() for w in words]
    side = None
    for i, word in enumerate(words):
        if word in ("right", "r", "rt"):
            side = "right"
        elif word in ("left", "l", "lt"):
            side = "left"
        else:
            continue
        del words[i]
        break
    rest = "".join(w for w in words if w not in ("b", "mixamorig", "bip", "bip01") and not w.isdigit())
    return side, rest


def _map_bvh_joints(path, joints):
    """Internal name -> (BVH joint, whether its end site is meant)."""
    parts = {joint.name: _name_parts(joint.name) for joint in joints}
    found = {}
    necks = [j for j in joints if parts[j.name] == (None, "neck")]
    if necks:
        found["neck"] = (necks[0], False)
    for side in SIDES:
        for part, words in _ARM_PARTS.items():
            for word in words:
                match = [j for j in joints if parts[j.name] == (side, word)]
                if match:
                    found[f"{side}_{part}"] = (match[0], False)
                    break
    for name in REQUIRED_JOINTS:
        if name not in found:
            listed = ", ".join(j.name for j in joints)
            raise InputError(path, f"no BVH joint maps onto {name!r} (joints: {listed})")
    for side in SIDES:
        hand = _bvh_hand(joints, parts, side)
        if hand:
            found.update(hand)
    return found


def _bvh_hand(joints, parts, side):
    hand = {}
    for finger, words in _FINGER_WORDS.items():
        chain = [j for j in joints if parts[j.name][0] == side and any(w in parts[j.name][1] for w in words)]
        points = [(j, False) for j in chain]
        if chain and chain[-1].end_offset is not None:
            points.append((chain[-1], True))
        if len(points) < 4:
            return {}
        names = hand_joint_names(side)
        offset = 1 + 4 * list(_FINGER_WORDS).index(finger)
        for name, point in zip(names[offset:offset + 4], points[-4:][::-1]):
            hand[name] = point
    return hand


def _rotate_up_to_y(keypoints, up_vectors):
    """Turns a Z-up (or any axis-up) capture so that its up axis is +y."""
    up = np.mean(up_vectors, axis=0)
    axis = int(np.argmax(np.abs(up)))
    if axis == 1 and up[1] > 0:
        return keypoints
    source = np.zeros(3)
    source[axis] = np.sign(up[axis])
    rotation, _ = Rotation.align_vectors([[0.0, 1.0, 0.0]], [source])
    return keypoints @ rotation.as_matrix().T


@lru_cache(maxsize=32)
def _load(path: str, mtime_ns: int, size: int) -> PoseSequence:
    sequence = read_poses(path)
    # Every caller gets this same sequence: read-only keypoints (as trimesh's caches make theirs) turn a caller's
    # in-place edit into an error there instead of a silent change to every later clip.
    keypoints = sequence.keypoints if sequence.keypoints.base is None else sequence.keypoints.copy()
    keypoints.flags.writeable = False
    return PoseSequence(keypoints=keypoints, fps=sequence.fps, source=sequence.source)


def load_motion(path: str | Path) -> PoseSequence:
    """The pose file's sequence with read-only keypoints, read once per process while the file's path, modification
    time and size stay the same; ``read_poses`` for a copy of your own."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "pose file not found")
    stat = path.stat()
    return _load(str(path), stat.st_mtime_ns, stat.st_size)


def check_motion_covers(sequence: PoseSequence, start_s: float, seconds: float) -> None:
    if start_s + seconds > sequence.duration_s + 1e-6:
        raise InputError(sequence.source, f"has {sequence.duration_s:.2f} s of motion ({sequence.frame_count} frames "
                         f"at {sequence.fps:g} fps); the clip needs {start_s + seconds:.2f} s")
