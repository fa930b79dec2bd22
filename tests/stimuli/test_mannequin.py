import numpy as np
import pytest

from stimuli import body
from stimuli.mannequin import Mannequin, part_meshes
from stimuli.skeleton import FINGERS, SIDES


def test_every_part_encloses_a_volume_with_outward_faces():
    for name, mesh in part_meshes().items():
        assert mesh.volume > 0, name


def test_it_has_every_part_the_avatar_needs():
    names = set(part_meshes())
    assert {"pelvis", "chest"} <= names
    for side in SIDES:
        assert {f"{side}_{p}" for p in ("clavicle", "upper_arm", "forearm", "hand")} <= names
        assert {f"{side}_{f}_{k}" for f in FINGERS for k in (1, 2, 3)} <= names


def test_the_head_rows_are_the_head():
    mannequin = Mannequin.build()
    head = mannequin.vertices[mannequin.head_rows] + body.LUMBAR
    assert np.allclose(head.mean(axis=0), body.HEAD_CENTRE, atol=1e-3)
    assert head[:, 1].min() >= body.CHIN_HEIGHT - 1e-6


def test_limbs_run_along_y_from_their_joint():
    meshes = part_meshes()
    forearm = meshes["right_forearm"].vertices
    assert forearm[:, 1].min() < 0 < body.FOREARM < forearm[:, 1].max()
    assert np.abs(forearm[:, [0, 2]]).max() < 0.05


def test_its_shared_arrays_are_read_only():
    mannequin = Mannequin.build()
    for name in ("vertices", "normals", "faces", "colors", "head_rows", "hand_rows"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(mannequin, name)[0] = 0
