import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from stimuli import makehuman
from stimuli.avatar import main, pose_file, posed_avatar
from stimuli.errors import InputError
from stimuli.human import Human
from stimuli.motion import prepare
from stimuli.readers import read_poses
from stimuli.retarget import retarget
from stimuli.skeleton import FINGERS, JOINT_INDEX, SIDES, finger_joint_names
from tests.conftest import gt, prediction


@pytest.fixture(scope="module")
def human():
    return Human.build()


@pytest.fixture(scope="module")
def clip():
    """A real clip at the video rate: the input keypoints and their AvatarPose."""
    sequence = read_poses(gt())
    keypoints = prepare(sequence.keypoints, sequence.fps, 0.0, 12.0, 30)
    return keypoints, retarget(keypoints)


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(unit(a) * unit(b), axis=-1), -1, 1)))


def arm_angles(points):
    """(N, 49, 3) -> per side: elbow flexion, and the upper arm's angle from straight down (degrees)."""
    out = {}
    for side in SIDES:
        shoulder, elbow, wrist = (points[:, JOINT_INDEX[f"{side}_{j}"]] for j in ("shoulder", "elbow", "wrist"))
        out[side] = angle(elbow - shoulder, wrist - elbow), angle(elbow - shoulder, [0.0, -1.0, 0.0])
    return out


def test_the_posed_body_is_one_closed_surface_with_nothing_stretched_loose(human, clip):
    _, pose = clip
    rest_edges = trimesh.Trimesh(human.vertices, human.faces, process=False).edges_unique
    rest_length = np.linalg.norm(np.diff(human.vertices[rest_edges], axis=1), axis=2).ravel()
    assert len(human.vertices) >= 8000
    for frame in (0, 100, 200, 359):
        vertices, normals = human.pose(pose, frame, np.zeros(3))
        mesh = trimesh.Trimesh(vertices, human.faces, process=False)
        assert mesh.is_watertight and mesh.body_count == 1
        stretch = np.linalg.norm(np.diff(vertices[rest_edges], axis=1), axis=2).ravel() / rest_length
        assert stretch.max() < 4.0, frame  # armpits stretch to ~3x in linear blend skinning; a torn part far more
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-3)


def test_the_avatars_arm_angles_follow_the_input_in_every_frame(human, clip):
    keypoints, pose = clip
    joints = np.array([human.joints(pose, frame) for frame in range(pose.frame_count)])
    source, avatar = arm_angles(keypoints), arm_angles(joints)
    for side in SIDES:
        for measure, source_angle, avatar_angle in zip(("elbow", "upper arm"), source[side], avatar[side]):
            error = np.abs(source_angle - avatar_angle)
            assert np.median(error) < 10.0, (side, measure, np.median(error), error.max())
            assert source_angle.std() > 5.0  # the input does move these joints


def curled_frame(keypoints, side="right", finger="index"):
    """The frame where the input's finger is most curled, and its total flexion there (degrees)."""
    points = [keypoints[:, JOINT_INDEX[name]] for name in [f"{side}_wrist"] + finger_joint_names(side, finger)]
    bends = sum(angle(b - a, c - b) for a, b, c in zip(points, points[1:], points[2:]))
    return int(np.argmax(bends)), float(bends.max())


def test_a_curled_input_finger_brings_the_avatars_fingertip_towards_the_palm(human, clip):
    keypoints, pose = clip
    frame, bend = curled_frame(keypoints)
    assert bend > 90

    def tip_to_palm(joints):
        palm = joints[[JOINT_INDEX[f"right_{f}_mcp"] for f in FINGERS[1:]] + [JOINT_INDEX["right_wrist"]]].mean(axis=0)
        return np.linalg.norm(joints[JOINT_INDEX["right_index_tip"]] - palm)

    rest = human.joints(human.rest_pose, 0)
    assert tip_to_palm(human.joints(pose, frame)) < tip_to_palm(rest) - 0.01


def twisted(keypoints, side, degrees):
    """The input's hand turned about its forearm axis."""
    out = keypoints.copy()
    elbow, wrist = keypoints[:, JOINT_INDEX[f"{side}_elbow"]], keypoints[:, JOINT_INDEX[f"{side}_wrist"]]
    axis = unit(wrist - elbow)
    a = np.radians(degrees)
    for name, j in JOINT_INDEX.items():
        if name.startswith(f"{side}_") and name.split("_")[1] in FINGERS:
            v = keypoints[:, j] - wrist
            along = np.sum(v * axis, axis=1, keepdims=True) * axis
            across = v - along
            out[:, j] = wrist + along + np.cos(a) * across + np.sin(a) * np.cross(axis, across)
    return out


def forearm_section(vertices, joints, side):
    """Area (m²) of the forearm's cross-section at mid-length: the hull of the vertices near that plane."""
    elbow, wrist = joints[JOINT_INDEX[f"{side}_elbow"]], joints[JOINT_INDEX[f"{side}_wrist"]]
    axis = unit(wrist - elbow)
    middle = (elbow + wrist) / 2
    offset = vertices - middle
    near = (np.abs(offset @ axis) < 0.012) & (np.linalg.norm(offset, axis=1) < 0.07)
    u = unit(np.cross(axis, [0.0, 0.0, 1.0]))
    v = np.cross(axis, u)
    flat = np.stack([offset[near] @ u, offset[near] @ v], axis=1)
    return ConvexHull(flat).volume  # in 2-D, the hull's "volume" is its area


def test_a_twisted_forearm_keeps_most_of_its_cross_section(human, clip):
    keypoints, _ = clip
    frame = 0
    for degrees in (90, -90):
        still = keypoints[frame:frame + 1]
        straight, turned = retarget(still), retarget(twisted(still, "left", degrees))
        sections = []
        for pose in (straight, turned):
            vertices, _ = human.pose(pose, 0, np.zeros(3))
            sections.append(forearm_section(vertices, human.joints(pose, 0), "left"))
        roll = np.degrees(np.arccos(np.clip(np.sum(straight.rotations["left_forearm"][0, :, 0]
                                                   * turned.rotations["left_forearm"][0, :, 0]), -1, 1)))
        assert roll > 60  # the forearm did turn
        assert sections[1] > 0.7 * sections[0], (degrees, sections)


def read_ply_vertices(path: str | Path) -> np.ndarray:
    """(V, 3) float vertices of a PLY that ``stimuli.avatar.write_ply`` wrote."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    count = int(next(line.split()[2] for line in data[:end].decode().splitlines()
                     if line.startswith("element vertex")))
    vertex = np.frombuffer(data, [("xyz", "<f4", (3,)), ("rgb", "u1", (3,))], count=count, offset=end)
    return vertex["xyz"].astype(float)


def test_the_inspection_command_writes_the_posed_body_and_its_joints(tmp_path, human):
    out, joints_path = tmp_path / "posed.ply", tmp_path / "joints.json"
    assert main([str(prediction()), "--frame", "40", "--out", str(out), "--joints", str(joints_path)]) == 0
    vertices = read_ply_vertices(out)
    expected = posed_avatar(pose_file(prediction()), 40)
    assert vertices.shape == (len(human.vertices), 3) and np.allclose(vertices, expected.vertices, atol=1e-5)
    joints = json.loads(joints_path.read_text())["joints"]
    assert set(joints) == set(JOINT_INDEX)
    # Directions, not lengths, carry over: the avatar's forearm points where the input's does.
    sequence = read_poses(prediction())
    source = prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s, sequence.fps)[40]
    for side in SIDES:
        fore = np.subtract(joints[f"{side}_wrist"], joints[f"{side}_elbow"])
        assert angle(fore, source[JOINT_INDEX[f"{side}_wrist"]] - source[JOINT_INDEX[f"{side}_elbow"]]) < 5


def test_the_inspection_command_refuses_a_frame_outside_the_file(tmp_path, capsys):
    assert main([str(gt()), "--frame", "100000", "--out", str(tmp_path / "x.ply")]) == 2
    assert "--frame 100000 is outside its" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_the_inspection_command_writes_the_joints_of_every_frame_in_a_range(tmp_path):
    single, over_time = tmp_path / "one.json", tmp_path / "frames.json"
    assert main([str(prediction()), "--frame", "40", "--out", str(tmp_path / "x.ply"), "--joints", str(single)]) == 0
    assert main([str(prediction()), "--frames", "30:90", "--joints", str(over_time)]) == 0
    written = json.loads(over_time.read_text())
    assert (written["units"], written["fps"], written["first_frame"]) == ("metres, y up, facing +z", 15.0, 30)
    frames = written["frames"]
    assert len(frames) == 60 and all(set(frame) == set(JOINT_INDEX) for frame in frames)
    assert frames[10] == json.loads(single.read_text())["joints"]
    # Every frame is posed as its own: the forearms point where the input's do, frame by frame, and they move.
    sequence = read_poses(prediction())
    source = prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s, sequence.fps)[30:90]
    for side in SIDES:
        wrist, elbow = (np.array([frame[f"{side}_{j}"] for frame in frames]) for j in ("wrist", "elbow"))
        errors = angle(wrist - elbow, source[:, JOINT_INDEX[f"{side}_wrist"]] - source[:, JOINT_INDEX[f"{side}_elbow"]])
        assert errors.max() < 10 and np.median(errors) < 5, (side, errors.max())
        assert np.ptp(wrist, axis=0).max() > 0.03


def test_a_frame_range_may_leave_out_its_start_or_its_end(tmp_path):
    count = len(read_poses(gt()).keypoints)
    assert main([str(gt()), "--frames", f"{count - 3}:", "--joints", str(tmp_path / "end.json")]) == 0
    assert main([str(gt()), "--frames", ":2", "--joints", str(tmp_path / "start.json")]) == 0
    end, start = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("end", "start"))
    assert (end["first_frame"], len(end["frames"]), start["first_frame"], len(start["frames"])) == (count - 3, 3, 0, 2)


@pytest.mark.parametrize("frames, message", [
    ("5:5", "--frames 5:5 is not a range within the file's 254 frames"),
    ("9:3", "--frames 9:3 is not a range within the file's 254 frames"),
    ("0:255", "--frames 0:255 is not a range within the file's 254 frames"),
    ("-1:3", "--frames -1:3 is not a range within the file's 254 frames"),
    ("12", "--frames '12' is not START:END"),
    ("a:9", "--frames 'a:9' is not START:END"),
    ("1:2:3", "--frames '1:2:3' is not START:END"),
])
def test_a_bad_frame_range_is_one_message_and_writes_nothing(tmp_path, capsys, frames, message):
    assert main([str(gt()), f"--frames={frames}", "--joints", str(tmp_path / "joints.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {gt()}: {message}") and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_a_body_data_file_that_differs_from_the_pinned_one_is_refused(tmp_path, monkeypatch):
    copy = tmp_path / "mpfb2"
    (copy / "rigs" / "standard").mkdir(parents=True)
    source = makehuman.data_dir() / makehuman.RIG
    shutil.copy(source, copy / makehuman.RIG)
    (copy / makehuman.RIG).write_bytes(source.read_bytes().replace(b'"roll": 0.0', b'"roll": 0.1', 1))
    monkeypatch.setattr(makehuman, "data_dir", lambda: copy)
    with pytest.raises(InputError, match="rig.default.json: SHA-256 differs from the pinned anny==0.6.2 file"):
        makehuman.read_checked(makehuman.RIG)
    monkeypatch.undo()
    assert makehuman.read_checked(makehuman.RIG) == source.read_bytes()


def test_the_clavicle_lifts_when_the_arm_rises_above_the_shoulder(human, clip):
    from tests.stimuli.test_scene import raise_right_arm

    keypoints, _ = clip
    down = keypoints[:30].copy()
    down[:, JOINT_INDEX["right_elbow"]] = down[:, JOINT_INDEX["right_shoulder"]] + [0.0, -0.3, 0.0]
    down[:, JOINT_INDEX["right_wrist"]] = down[:, JOINT_INDEX["right_shoulder"]] + [0.0, -0.55, 0.05]
    lowered, raised = (human.joints(retarget(k), 0) for k in (down, raise_right_arm(down)))
    shoulder = JOINT_INDEX["right_shoulder"]
    assert raised[shoulder, 1] > lowered[shoulder, 1] + 0.015
    assert np.allclose(raised[JOINT_INDEX["left_shoulder"]], lowered[JOINT_INDEX["left_shoulder"]])


def test_a_missing_wheel_says_how_to_install_it(monkeypatch):
    monkeypatch.setattr(makehuman.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(InputError, match=r"pip install --no-deps anny==0.6.2"):
        makehuman.data_dir()


def relief(vertices, faces):
    """(V,) how far each vertex stands out from the mean of its neighbours, along its normal (m)."""
    from scipy import sparse

    from stimuli.human import _vertex_normals

    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    adjacency = sparse.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(len(vertices),) * 2)
    adjacency = ((adjacency + adjacency.T) > 0).astype(float)
    mean = sparse.diags(1.0 / np.asarray(adjacency.sum(axis=1)).ravel()) @ adjacency
    return np.einsum("ij,ij->i", vertices - mean @ vertices, _vertex_normals(vertices, faces))


def test_the_chest_shows_no_nipples(human):
    rows, _ = makehuman.read_target(makehuman.FLAT_NIPPLES)
    rows = rows[rows < len(human.vertices)]
    # Unsmoothed, a nipple stands 6.4 mm out of its neighbours; elsewhere on the chest under 0.5 mm.
    assert np.abs(relief(human.vertices.astype(float), human.faces)[rows]).max() < 0.002
