import numpy as np
import pytest

from stimuli.motion import face_camera, prepare, resample, shoulder_yaw, smooth
from stimuli.readers import read_poses
from stimuli.skeleton import JOINT_INDEX
from tests.conftest import gt

WRIST = JOINT_INDEX["right_wrist"]


@pytest.fixture(scope="module")
def faced():
    return face_camera(read_poses(gt("1845")).keypoints)


def jitter(keypoints):
    return np.abs(np.diff(keypoints[:, WRIST], 2, axis=0)).mean()


def test_it_smooths_away_at_least_40_percent_of_the_jitter(faced):
    assert jitter(smooth(faced, 15)) < 0.6 * jitter(faced)


def test_it_keeps_a_beat_gesture_without_lag(faced):
    times = np.arange(len(faced)) / 15
    beat = 0.1 * np.exp(-0.5 * ((times - 6.0) / (0.3 / 2.355)) ** 2)  # a 0.3-s (FWHM) 10-cm beat
    with_beat = faced.copy()
    with_beat[:, WRIST, 1] += beat
    response = smooth(with_beat, 15)[:, WRIST, 1] - smooth(faced, 15)[:, WRIST, 1]
    assert response.max() > 0.9 * 0.1
    assert np.argmax(response) == np.argmax(beat)


def test_it_turns_the_speaker_to_face_the_camera_on_average():
    keypoints = read_poses(gt("3838")).keypoints
    turn = np.radians(50)
    rotation = np.array([[np.cos(turn), 0, np.sin(turn)], [0, 1, 0], [-np.sin(turn), 0, np.cos(turn)]])
    faced = face_camera(keypoints @ rotation.T)
    yaw = shoulder_yaw(faced)
    assert abs(np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean())) < 1e-9
    assert np.allclose(faced[:, JOINT_INDEX["neck"]], 0.0)


def test_it_resamples_15_fps_to_30_fps_through_the_samples(faced):
    times = np.arange(60) / 30
    resampled = resample(faced, 15, times)
    assert resampled.shape == (60, 49, 3)
    assert np.allclose(resampled[::2], faced[:30])


def test_prepare_gives_the_clip_frames_at_the_video_rate():
    keypoints = read_poses(gt()).keypoints
    clip = prepare(keypoints, 15, 2.0, 12.0, 30)
    assert clip.shape == (360, 49, 3)
    assert np.isfinite(clip).all()


def test_absent_hands_stay_absent(faced):
    without = faced.copy()
    without[:, JOINT_INDEX["left_index_tip"]] = np.nan
    smoothed = smooth(without, 15)
    assert np.isnan(smoothed[:, JOINT_INDEX["left_index_tip"]]).all()
    assert np.isfinite(smoothed[:, WRIST]).all()
