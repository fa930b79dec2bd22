import numpy as np
import pytest

from stimuli import scene
from stimuli.gl import ANTIALIAS
from stimuli.motion import prepare
from stimuli.readers import read_poses
from stimuli.retarget import retarget, standing_still
from stimuli.scene import FrameCheck, Framing, top_down_rgb
from stimuli.skeleton import JOINT_INDEX
from tests.conftest import FRAGMENTS, all_sequences, gt, prediction

BACKGROUND = np.array(scene.BACKGROUND) * 255


def pose_of(path, seconds=None):
    sequence = read_poses(path)
    seconds = seconds or sequence.duration_s - 0.1
    return retarget(prepare(sequence.keypoints, sequence.fps, 0.0, seconds, 30))


def foreground(rgb):
    return np.abs(rgb.astype(float) - BACKGROUND).sum(axis=2) > 30


@pytest.fixture(scope="module")
def chin_stage():
    stage = scene.Stage(Framing(crop="chin"))
    yield stage
    stage.close()


@pytest.fixture(scope="module")
def whole_poses():
    """{condition: [AvatarPose of each fragment's whole file, at the video's 30 fps]} of the real data."""
    return {"ground truth": [pose_of(gt(f)) for f in FRAGMENTS],
            "prediction": [pose_of(prediction(f)) for f in FRAGMENTS]}


def test_by_default_hands_stay_in_the_picture_in_95_percent_of_frames_for_every_condition(stage, whole_poses):
    """Every fragment of each condition, on each side, over its whole file (the chin crop lost a hand in 4.6-41 %
    of such frames)."""
    framing, body = stage.framing, stage.body
    assert framing == Framing()
    for condition, poses in whole_poses.items():
        for fragment, pose in zip(FRAGMENTS, poses):
            for side, offset in zip(("left", "right"), framing.offsets):
                outside = []
                for frame in range(pose.frame_count):
                    hands = framing.project(body.pose(pose, frame, offset, body.hand_rows)[0].astype(float))
                    outside.append(((hands < 0) | (hands >= [framing.width, framing.height])).any())
                assert len(outside) > 400 and np.mean(outside) <= 0.05, (condition, fragment, side, np.mean(outside))


def test_the_paper_crop_loses_a_hand_far_more_often(chin_stage, whole_poses):
    """What the default framing is for: at the chin, raised hands leave through the top edge."""
    framing, body = chin_stage.framing, chin_stage.body
    pose = whole_poses["ground truth"][1]
    above = [(framing.project(body.pose(pose, frame, framing.offsets[0], body.hand_rows)[0].astype(float))[:, 1]
              < 0).any() for frame in range(pose.frame_count)]
    assert np.mean(above) > 0.2


def test_by_default_the_head_shows_whole_and_moves_only_with_the_chest(stage, whole_poses):
    """The data has no head points: the head is carried by the chest, rigidly (no nod, no facial animation),
    its top inside the picture, on both sides alike (one body, posed the same way)."""
    framing, body = stage.framing, stage.body
    chest = body.bone_slots["spine01"]
    rest = body.vertices[body.head_rows].astype(float)
    for poses in whole_poses.values():
        for pose in poses:
            palettes = body.palettes(pose).astype(float)
            for frame in range(0, pose.frame_count, 5):
                for offset in framing.offsets:
                    head = body.pose(pose, frame, offset, body.head_rows)[0].astype(float)
                    rotation, translation = palettes[frame, chest, :, :3], palettes[frame, chest, :, 3] + offset
                    assert np.abs((head - translation) @ rotation - rest).max() < 1e-3, frame  # 1 mm: float32
                    rows = framing.project(head)[:, 1]
                    assert 0 < rows.min() and rows.max() < framing.height / 2, frame
    drawn = [avatar.faces[np.isin(avatar.faces, body.head_rows).all(axis=1)] for avatar in stage.avatars]
    assert len(drawn[0]) > 1000 and np.array_equal(drawn[0], drawn[1])


def test_the_face_is_a_smooth_mask_without_eye_sockets_or_a_mouth(stage):
    """Seen straight on, the face is shaded as one smooth surface: no dark hollows where eyes or a mouth would be
    (the bare MakeHuman face has steps of 47 levels from one pixel to the next there; the mask 6)."""
    framing, body = stage.framing, stage.body
    rgb = top_down_rgb(stage.render((standing_still(), standing_still()), 0)).astype(float)
    head = framing.project(body.vertices[body.head_rows].astype(float) + framing.offsets[1])
    chin, top = head[:, 1].max(), head[:, 1].min()
    middle = head[:, 0].mean()
    # The front of the face, from the brows to the mouth, the middle half of the head's width.
    width = head[:, 0].max() - head[:, 0].min()
    face = rgb[int(top + 0.3 * (chin - top)):int(top + 0.75 * (chin - top)),
               int(middle - width / 4):int(middle + width / 4)].mean(axis=2)
    assert face.size > 600
    steps = np.abs(np.diff(face, axis=0)).max(), np.abs(np.diff(face, axis=1)).max()
    assert max(steps) < 12, steps


@pytest.mark.parametrize("path", all_sequences(), ids=lambda p: p.stem)
def test_the_head_never_enters_the_chin_crop(chin_stage, path):
    pose = pose_of(path)
    framing, avatar = chin_stage.framing, chin_stage.body
    for frame in range(pose.frame_count):
        for offset in framing.offsets:
            vertices, _ = avatar.pose(pose, frame, offset)
            rows = framing.project(vertices[avatar.head_rows])[:, 1]
            assert rows.max() < 0, f"head visible in frame {frame}"


def test_the_heads_outline_holds_its_lowest_point_in_every_frame(chin_stage):
    # Each frame checks only the outline (the chin crop's top edge is a horizontal plane), so it must
    # reach as low as the whole head does. The masked face lies on an ellipsoid, all of it on the hull.
    pose = pose_of(gt(), seconds=12.0)
    avatar = chin_stage.body
    assert len(avatar.head_outline_rows) < len(avatar.head_rows) / 2
    for frame in range(pose.frame_count):
        vertices, _ = avatar.pose(pose, frame, np.zeros(3))
        assert vertices[avatar.head_outline_rows, 1].min() == vertices[avatar.head_rows, 1].min(), frame


def test_the_chin_crop_shows_the_body_from_below_the_hips_to_the_neck(chin_stage):
    rgb = top_down_rgb(chin_stage.render((standing_still(), standing_still()), 0))
    mask = foreground(rgb)
    left = mask[:, : chin_stage.framing.width // 2]
    rows = np.flatnonzero(left.any(axis=1))
    assert rows[0] == 0 and rows[-1] == chin_stage.framing.height - 1  # the neck leaves at the top, legs at the bottom
    hips_row = chin_stage.framing.project(np.array([[-0.75, 0.90, 0.0]]))[0, 1]
    assert 0 < hips_row < chin_stage.framing.height * 0.75


def test_by_default_the_picture_shows_the_head_and_little_of_the_legs(stage):
    rgb = top_down_rgb(stage.render((standing_still(), standing_still()), 0))
    left = foreground(rgb)[:, : stage.framing.width // 2]
    rows = np.flatnonzero(left.any(axis=1))
    assert 15 < rows[0] < 50 and rows[-1] == stage.framing.height - 1  # background above the head, legs leave
    hips_row = stage.framing.project(np.array([[-0.75, 0.87, 0.0]]))[0, 1]
    assert stage.framing.height * 0.75 < hips_row < stage.framing.height  # legs: under a quarter of the height


def raise_right_arm(keypoints):
    """The right arm swung up and out about the shoulder, so the hand ends up above the shoulder."""
    raised = keypoints.copy()
    shoulder = keypoints[:, JOINT_INDEX["right_shoulder"]]
    angle = np.radians(-110)  # about +z: the arm, hanging along -y, swings out to -x and up
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    for name, j in JOINT_INDEX.items():
        if name.startswith("right_") and name != "right_shoulder":
            raised[:, j] = shoulder + (keypoints[:, j] - shoulder) @ rotation.T
    return raised


def test_a_hand_raised_in_the_input_appears_higher_and_on_the_speakers_right(stage):
    sequence = read_poses(gt())
    keypoints = prepare(sequence.keypoints, sequence.fps, 0.0, 1.0, 30)
    keypoints[:, JOINT_INDEX["right_elbow"]] = keypoints[:, JOINT_INDEX["right_shoulder"]] + [0.0, -0.3, 0.0]
    keypoints[:, JOINT_INDEX["right_wrist"]] = keypoints[:, JOINT_INDEX["right_shoulder"]] + [0.0, -0.55, 0.05]
    down, up = retarget(keypoints), retarget(raise_right_arm(keypoints))
    still = standing_still()
    before = foreground(top_down_rgb(stage.render((down, still), 0)))
    after = foreground(top_down_rgb(stage.render((up, still), 0)))
    appeared, vanished = after & ~before, before & ~after
    rows, cols = np.nonzero(appeared)
    centre = stage.framing.project(np.array([[-0.75, 1.2, 0.0]]))[0, 0]
    assert appeared.sum() > 500 and vanished.sum() > 500
    assert rows.mean() < np.nonzero(vanished)[0].mean() - 50  # higher in the image
    # Facing the camera, the speaker's right hand is on the viewer's left of the left avatar.
    assert np.mean(cols < centre) > 0.95
    assert not (appeared[:, stage.framing.width // 2:]).any()  # and nothing changed on the right avatar


def test_frames_drawn_in_turn_are_what_render_draws_frame_by_frame(stage):
    """``frames`` poses the next frame on a second thread while GL draws: the pixels and checks are the same."""
    pose, still = pose_of(gt(), seconds=1.0), standing_still()
    serial_check, check = FrameCheck(), FrameCheck()
    serial = [stage.render((pose, still), frame, serial_check).copy() for frame in range(12)]
    drawn = [pixels.copy() for pixels in stage.frames((pose, still), 12, check)]
    assert len(drawn) == 12 and all(np.array_equal(a, b) for a, b in zip(serial, drawn))
    assert check == serial_check


def test_memory_stays_flat_over_hundreds_of_frames(stage):
    pose = pose_of(gt(), seconds=10.0)

    def rss_mb():
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) for line in status if line.startswith("VmRSS")) / 1024

    for frame in range(50):
        stage.render((pose, pose), frame, FrameCheck())
    start = rss_mb()
    for frame in range(50, 300):
        stage.render((pose, pose), frame, FrameCheck())
    assert rss_mb() - start < 15
    assert stage.renderer.shaders.program_count == 1


@pytest.mark.parametrize("crop", scene.FRAMINGS)
def test_the_framing_fits_both_avatars_reach_and_keeps_square_pixels(crop):
    framing = Framing(crop=crop)
    left, right = framing.project(np.array([[-1.5, 1.2, 0.0], [1.5, 1.2, 0.0]]))[:, 0]
    assert left == pytest.approx(0.0) and right == pytest.approx(framing.width)
    assert framing.project(np.array([[0.0, framing.top, 0.0]]))[0, 1] == pytest.approx(0.0)
    metre = framing.project(np.array([[0.0, 1.0, 0.0], [0.0, 2.0, 0.0], [1.0, 1.0, 0.0]]))
    assert metre[0, 1] - metre[1, 1] == pytest.approx(metre[2, 0] - metre[0, 0])


def test_the_chin_crops_top_edge_is_a_horizontal_plane():
    framing = Framing(crop="chin")
    assert framing.project(np.array([[0.0, framing.top, -5.0], [0.0, framing.top, 1.0]]))[:, 1] == \
        pytest.approx([0.0, 0.0])


def test_an_unknown_framing_is_refused_by_name():
    with pytest.raises(ValueError, match="framing must be one of head, chin, not 'waist'"):
        Framing(crop="waist")


def hand_in_front_of_chest(keypoints, side="right"):
    """The first frame where the input's wrist is well in front of the chest, between neck and waist."""
    wrist = keypoints[:, JOINT_INDEX[f"{side}_wrist"]] - keypoints[:, JOINT_INDEX["neck"]]
    inside = (wrist[:, 2] > 0.15) & (np.abs(wrist[:, 0]) < 0.12) & (wrist[:, 1] < -0.1) & (wrist[:, 1] > -0.45)
    return int(np.flatnonzero(inside)[0])


def test_a_hand_in_front_of_the_chest_stands_out_against_it(stage):
    sequence = read_poses(gt())
    keypoints = prepare(sequence.keypoints, sequence.fps, 0.0, 12.0, 30)
    frame = hand_in_front_of_chest(keypoints)
    pose = retarget(keypoints)
    rgb = top_down_rgb(stage.render((pose, standing_still()), frame)).astype(float)
    vertices, _ = stage.body.pose(pose, frame, stage.framing.offsets[0])
    hand = np.round(stage.framing.project(vertices[stage.body.hand_rows])).astype(int)
    on_hand = np.zeros(rgb.shape[:2], bool)
    on_hand[hand[:, 1], hand[:, 0]] = True
    top, left = np.maximum(hand.min(axis=0)[::-1] - 12, 0)
    bottom, right = hand.max(axis=0)[::-1] + 12
    near = np.zeros_like(on_hand)
    near[top:bottom, left:right] = True
    grown = on_hand.copy()
    for axis in (0, 1):
        for step in (-2, -1, 1, 2):
            grown |= np.roll(on_hand, step, axis=axis)
    surround = near & ~grown & foreground(rgb)
    assert on_hand.sum() > 200 and surround.sum() > 200
    contrast = np.linalg.norm(rgb[on_hand].mean(axis=0) - rgb[surround].mean(axis=0))
    assert contrast > 40, contrast


@pytest.mark.parametrize("antialias", [name for name in ANTIALIAS if name not in ("edges", "none")])
def test_each_other_anti_aliasing_option_draws_the_same_figures_with_softer_edges(antialias):
    """The default (edges) and none are what every other test renders; the options the bench compares must draw
    the same picture, differing only along the outlines."""
    poses = (pose_of(gt(), seconds=1.0),) * 2
    frames = {}
    for name in ("none", antialias):
        stage = scene.Stage(Framing(width=400, height=144), antialias=name)
        try:
            frames[name] = top_down_rgb(stage.render(poses, 10)).astype(int)
        finally:
            stage.close()
    plain, smooth = frames["none"], frames[antialias]
    assert plain.shape == smooth.shape == (144, 400, 3)
    assert (foreground(plain) != foreground(smooth)).mean() < 0.02
    changed = np.abs(plain - smooth).sum(axis=2) > 30
    assert 0 < changed.mean() < 0.05  # softened outline pixels, not a different picture


def arm_across_chest(keypoints, side="right"):
    """The first frame where the input's wrist is in front of the middle of the chest, the forearm across it."""
    wrist = keypoints[:, JOINT_INDEX[f"{side}_wrist"]] - keypoints[:, JOINT_INDEX["neck"]]
    inside = (wrist[:, 2] > 0.12) & (np.abs(wrist[:, 0]) < 0.08) & (wrist[:, 1] < -0.15) & (wrist[:, 1] > -0.45)
    return int(np.flatnonzero(inside)[0])


def test_a_sleeve_across_the_chest_stands_out_against_the_shirt(stage):
    """Measured as the hand against the chest: the sleeve's pixels against the torso's just around them (one
    shirt colour for both measured 15; the sleeves' own tone gives 30)."""
    sequence = read_poses(gt())
    keypoints = prepare(sequence.keypoints, sequence.fps, 0.0, 12.0, 30)
    frame = arm_across_chest(keypoints)
    pose = retarget(keypoints)
    framing, body = stage.framing, stage.body
    rgb = top_down_rgb(stage.render((pose, standing_still()), frame)).astype(float)
    vertices, normals = body.pose(pose, frame, framing.offsets[0])
    view = framing.camera_position - vertices
    facing = np.einsum("ij,ij->i", normals, view / np.linalg.norm(view, axis=1, keepdims=True)) > 0.3

    def pixels(rows):
        points = np.round(framing.project(vertices[rows].astype(float))).astype(int)
        points = points[(points[:, 1] >= 0) & (points[:, 1] < framing.height)]
        mask = np.zeros(rgb.shape[:2], bool)
        mask[points[:, 1], points[:, 0]] = True
        return mask

    sleeve = pixels(np.intersect1d(body.sleeve_rows, np.flatnonzero(facing & (vertices[:, 2] > 0.1))))
    torso = pixels(np.setdiff1d(np.flatnonzero(facing & (vertices[:, 1] > 0.95)),
                                np.union1d(body.sleeve_rows, body.hand_rows)))
    grown, near = sleeve.copy(), sleeve.copy()
    for axis in (0, 1):
        for step in range(-8, 9):
            near |= np.roll(sleeve, step, axis=axis)
            if abs(step) <= 3:
                grown |= np.roll(sleeve, step, axis=axis)
    surround = near & ~grown & torso
    assert sleeve.sum() > 150 and surround.sum() > 20
    contrast = np.linalg.norm(rgb[sleeve].mean(axis=0) - rgb[surround].mean(axis=0))
    assert contrast > 25, contrast


@pytest.mark.parametrize("crop", scene.FRAMINGS)
def test_the_still_figures_resting_hands_are_in_the_picture(stage, chin_stage, crop):
    """The attention checks' still figure, arms hanging: its hands at the hips, above the bottom edge."""
    chosen = stage if crop == "head" else chin_stage
    framing, body, still = chosen.framing, chosen.body, standing_still()
    check = FrameCheck()
    chosen.render((still, still), 0, check)
    assert check.hand_outside == ([], [])
    for offset in framing.offsets:
        rows = framing.project(body.pose(still, 0, offset, body.hand_rows)[0].astype(float))[:, 1]
        assert rows.max() < framing.height - 5
