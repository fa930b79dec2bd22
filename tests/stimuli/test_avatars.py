import numpy as np
import pytest

from stimuli.avatars import AVATARS, build_body, check_avatar
from stimuli.retarget import standing_still


@pytest.mark.parametrize("avatar", AVATARS)
def test_every_avatar_gives_the_scene_the_same_kinds_of_arrays(avatar):
    body = build_body(avatar)
    count = len(body.vertices)
    assert body.vertices.shape == body.normals.shape == (count, 3) and body.colors.shape == (count, 4)
    for rows in (body.head_rows, body.head_outline_rows, body.hand_rows, body.still_rows):
        assert isinstance(rows, np.ndarray) and rows.dtype.kind == "i" and (rows < count).all()
    assert body.chin_height < body.head_top < 1.8
    positions, normals = body.pose(standing_still(), 0, np.zeros(3), body.hand_rows)
    assert positions.shape == normals.shape == (len(body.hand_rows), 3)
    assert len(body.visible_faces(0.5, head=True)) >= len(body.visible_faces(0.5, head=False))


def test_an_unknown_avatar_is_refused_by_name():
    with pytest.raises(ValueError, match="avatar must be one of human, mannequin, not 'robot'"):
        check_avatar("robot")
