import numpy as np
import pytest

from stimuli import makehuman
from stimuli.human import Human
from stimuli.retarget import standing_still


def test_the_shared_body_arrays_are_read_only():
    human = Human.build()
    for name in ("vertices", "normals", "faces", "colors", "head_rows", "head_outline_rows", "hand_rows",
                 "still_rows", "slot_heads", "slot_directions"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(human, name)[0] = 0
    with pytest.raises(ValueError, match="read-only"):
        human.slot_weights.data[0] = 0
    with pytest.raises(ValueError, match="read-only"):
        human.palettes(standing_still())[0, 0, 0, 0] = 0


def test_the_makehuman_data_is_read_only():
    data = makehuman.load()
    for array in (data.vertices, data.faces, data.weights.data, data.weights.indices, data.bones["head"].head):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0


def test_posing_hands_back_fresh_arrays_and_keeps_the_body_unchanged():
    human = Human.build()
    before = human.vertices.copy()
    positions, normals = human.pose(standing_still(), 0, np.zeros(3))
    positions += 1.0
    again, _ = human.pose(standing_still(), 0, np.zeros(3))
    assert np.array_equal(human.vertices, before) and not np.allclose(again, positions)


def test_the_drawn_head_is_simpler_but_covers_the_whole_head():
    from scipy.spatial import cKDTree

    human = Human.build()
    in_head = np.isin(human.faces, human.head_rows).all(axis=1)
    drawn_in_head = np.isin(human.drawn_faces, human.head_rows).all(axis=1)
    assert drawn_in_head.sum() < in_head.sum() / 2
    assert np.array_equal(human.drawn_faces[~drawn_in_head & ~np.isin(human.drawn_faces, human.head_rows).any(axis=1)],
                          human.faces[~np.isin(human.faces, human.head_rows).any(axis=1)])  # the rest as it was
    drawn = np.unique(human.drawn_faces[drawn_in_head])
    distance, _ = cKDTree(human.vertices[drawn]).query(human.vertices[np.unique(human.faces[in_head])])
    assert distance.max() < 0.006 * np.sqrt(3)  # within one merging cube


def test_a_strongly_bent_elbow_keeps_its_girth():
    """At the data's strongest bend (148°), the skin where upper arm and forearm blend stays near its rest distance
    from the elbow joint (linear blending alone pulled it to 59 %: the forearm sank into the biceps)."""
    from stimuli.human import RIG_SIDE
    from stimuli.motion import prepare
    from stimuli.readers import read_poses
    from stimuli.retarget import retarget
    from stimuli.skeleton import JOINT_INDEX
    from tests.conftest import prediction

    human, data = Human.build(), makehuman.load()
    sequence = read_poses(prediction())
    pose = retarget(prepare(sequence.keypoints, sequence.fps, 0.0, sequence.duration_s - 0.1, 30))
    upper, fore = (pose.rotations[f"left_{part}"][:, :, 1] for part in ("upper_arm", "forearm"))
    bend = np.degrees(np.arccos(np.clip((upper * fore).sum(axis=1), -1.0, 1.0)))
    frame = int(np.argmax(bend))
    assert bend[frame] > 140
    columns = [data.bone_names.index(f"{bone}.{RIG_SIDE['left']}") for bone in ("upperarm02", "lowerarm01")]
    weights = data.weights[:, columns].toarray()
    ring = np.flatnonzero((weights > 0.2).all(axis=1))
    rest = np.linalg.norm(human.vertices[ring] - human.joints(human.rest_pose, 0)[JOINT_INDEX["left_elbow"]], axis=1)
    posed, _ = human.pose(pose, frame, np.zeros(3))
    kept = np.linalg.norm(posed[ring] - human.joints(pose, frame)[JOINT_INDEX["left_elbow"]], axis=1) / rest
    assert len(ring) > 30 and kept.min() > 0.85, kept.min()
