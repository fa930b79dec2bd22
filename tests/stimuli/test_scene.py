import numpy as np
import pytest

from stimuli import scene
from stimuli.gl import ANTIALIAS
from stimuli.motion import prepare
from stimuli.readers import read_poses
from stimuli.retarget import retarget, standing_still
from stimuli.scene import FrameCheck, Framing, top_down_rgb
from stimuli.skeleton import JOINT_INDEX
from tests.conftest import all_sequences, gt

BACKGROUND = np.array(scene.BACKGROUND) * 255


def pose_of(path, seconds=None):
    sequence = read_poses(path)
    seconds = seconds or sequence.duration_s - 0.1
    return retarget(prepare(sequence.keypoints, sequence.fps, 0.0, seconds, 30))


def foreground(rgb):
    return np.abs(rgb.astype(float) - BACKGROUND).sum(axis=2) > 30


@pytest.mark.parametrize("path", all_sequences(), ids=lambda p: p.stem)
def test_the_head_never_enters_the_picture(stage, path):
    pose = pose_of(path)
    framing, avatar = stage.framing, stage.body
    for frame in range(pose.frame_count):
        for offset in framing.offsets:
            vertices, _ = avatar.pose(pose, frame, offset)
            rows = framing.project(vertices[avatar.head_rows])[:, 1]
            assert rows.max() < 0, f"head visible in frame {frame}"


def test_the_heads_outline_holds_its_lowest_point_in_every_frame(stage):
    # Each frame checks only the outline (the picture's top edge is a horizontal plane), so it must
    # reach as low as the whole head does.
    pose = pose_of(gt(), seconds=12.0)
    avatar = stage.body
    assert len(avatar.head_outline_rows) < len(np.arange(len(avatar.vertices))[avatar.head_rows]) / 4
    for frame in range(pose.frame_count):
        vertices, _ = avatar.pose(pose, frame, np.zeros(3))
        assert vertices[avatar.head_outline_rows, 1].min() == vertices[avatar.head_rows, 1].min(), frame


def test_the_picture_shows_the_body_from_below_the_hips_to_the_neck(stage):
    rgb = top_down_rgb(stage.render((standing_still(), standing_still()), 0))
    mask = foreground(rgb)
    left = mask[:, : stage.framing.width // 2]
    rows = np.flatnonzero(left.any(axis=1))
    assert rows[0] == 0 and rows[-1] == stage.framing.height - 1  # the neck leaves at the top, legs at the bottom
    hips_row = stage.framing.project(np.array([[-0.75, 0.90, 0.0]]))[0, 1]
    assert 0 < hips_row < stage.framing.height * 0.75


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


def test_the_framing_fits_both_avatars_reach_and_keeps_square_pixels():
    framing = Framing()
    left, right = framing.project(np.array([[-1.5, 1.2, 0.0], [1.5, 1.2, 0.0]]))[:, 0]
    assert left == pytest.approx(0.0) and right == pytest.approx(framing.width)
    assert framing.project(np.array([[0.0, framing.top, -5.0]]))[0, 1] == pytest.approx(0.0)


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
