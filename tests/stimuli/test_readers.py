import numpy as np
import pytest

from stimuli.errors import InputError
from stimuli.readers import load_motion, read_poses
from stimuli.skeleton import JOINT_INDEX, JOINT_NAMES, REQUIRED_JOINTS, hand_joint_names
from tests.conftest import gt, truncated_text


def joint(sequence, name):
    return sequence.keypoints[:, JOINT_INDEX[name]]


def has_hand(sequence, side):
    return not np.isnan(joint(sequence, f"{side}_index_mcp")).any()


def test_it_reads_the_authors_text_format():
    sequence = read_poses(gt())
    assert sequence.keypoints.shape == (254, 49, 3)
    assert sequence.fps == 15.0
    assert np.allclose(joint(sequence, "neck"), 0.0)
    # y up: the wrists hang below the neck; the speaker's left shoulder is on +x.
    assert np.median(joint(sequence, "right_wrist")[:, 1]) < -0.1
    assert np.median(joint(sequence, "left_shoulder")[:, 0]) > 0 > np.median(joint(sequence, "right_shoulder")[:, 0])
    assert np.allclose(joint(sequence, "left_hand"), joint(sequence, "left_wrist"), atol=1e-5)


def test_it_names_the_line_with_the_wrong_count_of_values(tmp_path):
    lines = open(gt()).readlines()
    lines[4] = " ".join(lines[4].split()[:-3]) + "\n"
    path = tmp_path / "poses.txt"
    path.write_text("".join(lines))
    with pytest.raises(InputError, match=r"poses.txt, line 5: expected 147 values, found 144"):
        read_poses(path)


def test_it_names_the_line_and_joint_of_a_nan(tmp_path):
    lines = open(gt()).readlines()
    values = lines[9].split()
    values[3 * JOINT_INDEX["left_elbow"] + 1] = "nan"
    lines[9] = " ".join(values) + "\n"
    path = tmp_path / "poses.txt"
    path.write_text("".join(lines))
    with pytest.raises(InputError, match=r"line 10, joint 'left_elbow': value is NaN or infinite"):
        read_poses(path)


def test_it_names_a_value_that_is_not_a_number(tmp_path):
    path = tmp_path / "poses.txt"
    path.write_text(" ".join(["0.1"] * 146 + ["x1"]) + "\n")
    with pytest.raises(InputError, match=r"line 1: 'x1' is not a number"):
        read_poses(path)


@pytest.mark.parametrize("name, content, message", [
    ("empty.txt", "", "no frames"),
    ("poses.csv", "1,2", "unknown pose format '.csv'"),
    ("missing.bvh", None, "pose file not found"),
])
def test_it_rejects_unusable_files(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError, match=message):
        read_poses(path)


def test_it_reports_a_binary_file_as_unreadable(tmp_path):
    path = tmp_path / "poses.txt"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="cannot read pose file"):
        read_poses(path)


def save_npz(path, keypoints, names, fps=25.0):
    np.savez(path, keypoints=keypoints, joint_names=np.array(names), fps=fps)
    return path


def test_it_reads_npz_with_arms_only_and_leaves_hands_absent(tmp_path):
    source = read_poses(gt())
    names = REQUIRED_JOINTS
    keypoints = np.stack([joint(source, n) for n in names], axis=1)
    sequence = read_poses(save_npz(tmp_path / "arms.npz", keypoints, names))
    assert sequence.fps == 25.0
    assert np.allclose(joint(sequence, "right_elbow"), joint(source, "right_elbow"))
    assert not has_hand(sequence, "left") and not has_hand(sequence, "right")


def test_it_reads_npz_with_every_joint(tmp_path):
    source = read_poses(gt())
    sequence = read_poses(save_npz(tmp_path / "all.npz", source.keypoints, JOINT_NAMES, fps=15))
    assert np.allclose(sequence.keypoints, source.keypoints)
    assert has_hand(sequence, "left")


@pytest.mark.parametrize("change, message", [
    (lambda k, n: (k, n[:-1] + ["left_pinky_tip"]), r"joint 'left_pinky_tip': unknown joint name"),
    (lambda k, n: (k[:, 1:], n[1:]), r"joint 'neck': required joint is missing"),
    (lambda k, n: (np.concatenate([k, k[:, :1]], 1), n + ["right_index_tip"]), "a hand needs all of its points"),
    (lambda k, n: (k[:, :, :2], n), r"keypoints must have shape \(T, 7, 3\)"),
])
def test_it_rejects_bad_npz_joints(tmp_path, change, message):
    source = read_poses(gt())
    keypoints, names = change(np.stack([joint(source, n) for n in REQUIRED_JOINTS], 1), list(REQUIRED_JOINTS))
    with pytest.raises(InputError, match=message):
        read_poses(save_npz(tmp_path / "bad.npz", keypoints, names))


def test_it_names_the_frame_and_joint_of_an_npz_nan(tmp_path):
    keypoints = np.zeros((20, len(REQUIRED_JOINTS), 3))
    keypoints[7, 2, 1] = np.inf
    with pytest.raises(InputError, match=r"frame 7, joint 'right_elbow': value is NaN or infinite"):
        read_poses(save_npz(tmp_path / "bad.npz", keypoints, REQUIRED_JOINTS))


def test_it_rejects_an_npz_without_fps(tmp_path):
    np.savez(tmp_path / "bad.npz", keypoints=np.zeros((3, 7, 3)), joint_names=np.array(REQUIRED_JOINTS))
    with pytest.raises(InputError, match="missing array"):
        read_poses(tmp_path / "bad.npz")


# A small Mixamo/Trinity-style rig in centimetres, y up, facing +z. Frame 0 is the rest
# pose; in frame 1 the right forearm turns 90° about z, so it points straight down.
BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 20 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Neck
    {
      OFFSET 0 30 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 10 0
      }
    }
    JOINT RightShoulder
    {
      OFFSET -5 28 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightArm
      {
        OFFSET -12 -5 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT RightForeArm
        {
          OFFSET -28 0 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          JOINT RightHand
          {
            OFFSET -25 0 0
            CHANNELS 3 Zrotation Xrotation Yrotation
%(fingers)s
          }
        }
      }
    }
    JOINT LeftShoulder
    {
      OFFSET 5 28 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftArm
      {
        OFFSET 12 -5 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT LeftForeArm
        {
          OFFSET 28 0 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          JOINT LeftHand
          {
            OFFSET 25 0 0
            CHANNELS 3 Zrotation Xrotation Yrotation
          }
        }
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
%(motion)s
"""


def finger_chain(finger, side="Right"):
    return f"""            JOINT {side}Hand{finger}1
            {{
              OFFSET -8 0 0
              CHANNELS 3 Zrotation Xrotation Yrotation
              JOINT {side}Hand{finger}2
              {{
                OFFSET -4 0 0
                CHANNELS 3 Zrotation Xrotation Yrotation
                JOINT {side}Hand{finger}3
                {{
                  OFFSET -3 0 0
                  CHANNELS 3 Zrotation Xrotation Yrotation
                  End Site
                  {{
                    OFFSET -2 0 0
                  }}
                }}
              }}
            }}"""


def bvh_text(fingers=False, forearm_turn=90.0, rename=None, root=(0.0, 90.0, 0.0), frames=None):
    """frames: forearm turns in degrees, one per frame (default: rest, then forearm_turn)."""
    finger_joints = 5 * 3 if fingers else 0
    channels = 6 + 3 * (2 + 4 + 4) + 3 * finger_joints
    motion = []
    for turn in frames if frames is not None else (0.0, forearm_turn):
        frame = list(root) + [0.0] * (channels - 3)
        frame[6 + 3 * 4] = turn  # RightForeArm's Zrotation: 3 joints of 3 channels after the root
        motion.append(frame)
    text = BVH % {
        "fingers": "\n".join(finger_chain(f) for f in ("Thumb", "Index", "Middle", "Ring", "Pinky")) if fingers else "",
        "motion": "\n".join(" ".join(f"{v:g}" for v in frame) for frame in motion),
    }
    text = text.replace("Frames: 2", f"Frames: {len(motion)}")
    for old, new in (rename or {}).items():
        text = text.replace(old, new)
    return text


def test_it_reads_bvh_by_forward_kinematics(tmp_path):
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text())
    sequence = read_poses(path)
    assert sequence.fps == pytest.approx(30.0, rel=1e-4)
    assert np.allclose(joint(sequence, "neck")[0], [0, 140, 0])
    assert np.allclose(joint(sequence, "right_shoulder")[0], [-17, 133, 0])
    assert np.allclose(joint(sequence, "right_wrist")[0], [-70, 133, 0])
    # Turning the forearm by +90° about z swings it from -x to -y: the wrist hangs below the elbow.
    assert np.allclose(joint(sequence, "right_wrist")[1], [-45, 108, 0])
    assert np.allclose(joint(sequence, "left_wrist")[1], [70, 133, 0])
    assert not has_hand(sequence, "right")


def test_it_maps_bvh_finger_chains_with_their_end_sites(tmp_path):
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text(fingers=True))
    sequence = read_poses(path)
    assert has_hand(sequence, "right") and not has_hand(sequence, "left")
    assert np.allclose(joint(sequence, "right_index_mcp")[0], [-78, 133, 0])
    assert np.allclose(joint(sequence, "right_index_tip")[0], [-87, 133, 0])
    assert np.allclose(joint(sequence, "right_thumb_cmc")[0], [-78, 133, 0])
    names = hand_joint_names("right")
    assert np.isfinite(sequence.keypoints[:, [JOINT_INDEX[n] for n in names]]).all()


def test_it_reads_other_rigs_names_and_a_z_up_capture(tmp_path):
    names = {"RightArm": "b_r_arm", "RightForeArm": "b_r_forearm", "RightHand": "b_r_wrist", "Neck": "b_neck0"}
    text = bvh_text(rename=names, root=(0.0, 0.0, 90.0))
    # Z up: swap the y and z of every offset and rotate nothing else.
    lines = []
    for line in text.splitlines():
        words = line.split()
        if words and words[0] == "OFFSET":
            x, y, z = words[1:]
            line = f"OFFSET {x} {-float(z):g} {y}"
        lines.append(line)
    path = tmp_path / "zup.bvh"
    path.write_text("\n".join(lines))
    sequence = read_poses(path)
    assert np.allclose(joint(sequence, "neck")[0], [0, 140, 0])
    assert np.allclose(joint(sequence, "right_wrist")[0], [-70, 133, 0])


def test_it_names_the_arm_joint_a_bvh_lacks(tmp_path):
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text(rename={"LeftForeArm": "LeftLowerLeg"}))
    with pytest.raises(InputError, match=r"no BVH joint maps onto 'left_elbow' \(joints: Hips, Spine"):
        read_poses(path)


def test_it_rejects_a_bvh_with_missing_motion_values(tmp_path):
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text().rstrip().rsplit(" ", 1)[0] + "\n")
    with pytest.raises(InputError, match=r"expected 2 frames × 36 channels = 72 values, found 71"):
        read_poses(path)


@pytest.mark.parametrize("old, new", [("Frames: 2", "Frames 2"), ("Frame Time: 0.0333333", "Frame Time: fast")])
def test_it_names_the_line_of_a_malformed_bvh_motion_header(tmp_path, old, new):
    text = bvh_text()
    path = tmp_path / "take.bvh"
    path.write_text(text.replace(old, new))
    line = text.splitlines().index("MOTION") + 2
    with pytest.raises(InputError, match=rf"take.bvh, line {line}: malformed BVH MOTION header \(expected 'Frames:'"):
        read_poses(path)


def test_load_motion_shares_one_read_only_sequence_per_file():
    first, again = load_motion(gt()), load_motion(gt())
    assert again is first and not first.keypoints.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        first.keypoints[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        joint(first, "left_wrist")[:] = 0.0
    assert np.array_equal(first.keypoints, read_poses(gt()).keypoints)
    assert read_poses(gt()).keypoints.flags.writeable


def test_load_motion_reads_a_changed_file_again(tmp_path):
    path = truncated_text(tmp_path / "poses.txt", gt(), 30)
    assert load_motion(path).frame_count == 30
    truncated_text(path, gt(), 20)
    assert load_motion(path).frame_count == 20


@pytest.mark.parametrize("old, new, message", [
    ("JOINT LeftArm", "JIONT LeftArm", "unexpected word 'JIONT' in HIERARCHY"),
    ("OFFSET 0 10 0\n      }", "OFFSET 0 10 0\n        CHANNELS 1 Zrotation\n      }", "malformed BVH HIERARCHY"),
    ("OFFSET 0 10 0\n      }", "OFFSET 0 10 0\n        JOINT Head\n      }", "malformed BVH HIERARCHY"),
    ("OFFSET 12 -5 0", "OFFSET 12 -5 x", "malformed BVH HIERARCHY"),
])
def test_it_names_what_is_wrong_in_a_bvh_hierarchy(tmp_path, old, new, message):
    path = tmp_path / "take.bvh"
    text = bvh_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(InputError, match=f"take.bvh: {message}$"):
        read_poses(path)
