"""Keypoint motion clean-up before retargeting: facing, jitter smoothing, resampling to the video rate.

Smoothing is a Savitzky–Golay filter (``scipy.signal.savgol_filter``), cubic, over a
window of ``SMOOTH_WINDOW_S`` = 0.4 s (7 frames at 15 fps), applied forwards and
backwards at once, so it has no lag. A local cubic fit follows the fast rise and
fall of a beat gesture, which a moving average or Gaussian of the same noise
reduction flattens; the window is short enough that a 0.3-s beat keeps over 90 % of
its peak (see tests/stimuli/test_motion.py). Resampling to the video rate is a cubic
spline through the smoothed samples.
"""
import numpy as np

from .skeleton import JOINT_INDEX

SMOOTH_WINDOW_S = 0.4
SMOOTH_ORDER = 3


def shoulder_yaw(keypoints: np.ndarray) -> np.ndarray:
    """(T,) radians: the turn about +y that carries +x onto the right→left shoulder line."""
    line = keypoints[:, JOINT_INDEX["left_shoulder"]] - keypoints[:, JOINT_INDEX["right_shoulder"]]
    return np.arctan2(-line[:, 2], line[:, 0])


def face_camera(keypoints: np.ndarray) -> np.ndarray:
    """Keypoints relative to the neck, turned so that the speaker faces +z on average.

    The mean turn is a circular mean over the whole sequence, so windows cut from one
    sequence share it and the speaker's own turning within a clip is kept.
    """
    relative = keypoints - keypoints[:, JOINT_INDEX["neck"]][:, None]
    yaw = shoulder_yaw(relative)
    mean = np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean())
    c, s = np.cos(-mean), np.sin(-mean)
    turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return relative @ turn.T


def smooth(keypoints: np.ndarray, fps: float) -> np.ndarray:
    """Zero-phase Savitzky–Golay smoothing along time; joints that are NaN (absent hands) stay NaN."""
    window = int(round(SMOOTH_WINDOW_S * fps)) | 1
    if window <= SMOOTH_ORDER or len(keypoints) < window:
        return keypoints.copy()
    present = np.isfinite(keypoints).all(axis=(0, 2))
    out = keypoints.copy()
    from scipy.signal import savgol_filter  # here: importing scipy.signal costs every command ~1 s, rendering or not

    out[:, present] = savgol_filter(keypoints[:, present], window, SMOOTH_ORDER, axis=0, mode="interp")
    return out


def resample(keypoints: np.ndarray, fps: float, times: np.ndarray) -> np.ndarray:
    """Keypoints at the given times (s from the first frame), by a cubic spline; holds the ends."""
    source_times = np.arange(len(keypoints)) / fps
    times = np.clip(times, 0.0, source_times[-1])
    present = np.isfinite(keypoints).all(axis=(0, 2))
    out = np.full((len(times),) + keypoints.shape[1:], np.nan)
    from scipy.interpolate import CubicSpline  # here, as savgol_filter above

    out[:, present] = CubicSpline(source_times, keypoints[:, present], axis=0)(times)
    return out


def prepare(keypoints: np.ndarray, fps: float, start_s: float, seconds: float, video_fps: float) -> np.ndarray:
    """The clip's keypoints at the video rate: faced, smoothed, resampled. (N, 49, 3) metres."""
    faced = face_camera(keypoints)
    smoothed = smooth(faced, fps)
    times = start_s + np.arange(int(round(seconds * video_fps))) / video_fps
    return resample(smoothed, fps, times)
