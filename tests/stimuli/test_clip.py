import subprocess

import imageio_ffmpeg
import numpy as np
import pytest

from stimuli import scene
from stimuli.clip import ClipSpec, Excerpt, RenderSettings, render_clip
from stimuli.encode import ClipEncoder, EncodeError, EncodeSettings
from stimuli.errors import InputError
from stimuli.overlay import attention_overlay
from tests.conftest import gt, prediction, speech, truncated_text

SETTINGS = RenderSettings(seconds=4.0)
BACKGROUND = np.array(scene.BACKGROUND) * 255


def decode_frames(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    return np.stack([np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader])


def decode_audio_seconds(path):
    """Seconds of sound, counted from the decoded samples (0 when there is no audio stream)."""
    if "audio:" not in container_tags(path):
        return 0.0
    pcm = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-vn",
                          "-ac", "1", "-ar", "48000", "-f", "s16le", "-"], capture_output=True, check=True).stdout
    return len(pcm) / 2 / 48000


def container_tags(path):
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)],
                           capture_output=True, text=True).stderr
    return probe.lower()


@pytest.fixture(scope="module")
def turing_clip(tmp_path_factory, stage):
    out = tmp_path_factory.mktemp("clip")
    spec = ClipSpec(Excerpt(str(gt()), 2.0), Excerpt(str(prediction()), 2.0), Excerpt(str(speech()), 2.0))
    result = render_clip(stage, spec, SETTINGS, out / "clip.mp4", out / "clip.webm")
    frames = decode_frames(result.mp4)
    return result, frames, halves(frames)


def halves(frames):
    """(left, right) (N, H, W/2) bool: the pixels of each half that are not background.

    In int16, one frame at a time: the whole clip in float64 would be ~1 GB and ten times slower."""
    background = np.round(BACKGROUND).astype(np.int16)
    mask = np.stack([np.abs(frame.astype(np.int16) - background).sum(axis=2) > 30 for frame in frames])
    middle = frames.shape[2] // 2
    return mask[:, :, :middle], mask[:, :, middle:]


def test_every_frame_shows_two_avatars(turing_clip):
    result, frames, (left, right) = turing_clip
    assert frames.shape == (120, 360, 1000, 3)
    assert (left.mean(axis=(1, 2)) > 0.05).all() and (right.mean(axis=(1, 2)) > 0.05).all()


def test_both_avatars_move(turing_clip):
    _, frames, _ = turing_clip
    middle = frames.shape[2] // 2
    change = np.abs(np.diff(frames.astype(np.int16), axis=0)).sum(axis=3) > 40
    assert (change[:, :, :middle].sum(axis=(1, 2)) > 0).mean() > 0.9
    assert (change[:, :, middle:].sum(axis=(1, 2)) > 0).mean() > 0.9


def test_the_two_sides_of_a_task_1_clip_differ(turing_clip):
    _, _, (left, right) = turing_clip
    differing = (left ^ right).mean(axis=(1, 2))
    assert (differing > 0.01).mean() > 0.9


def test_the_clip_has_its_duration_in_both_formats_with_sound(turing_clip):
    result, _, _ = turing_clip
    for path in (result.mp4, result.webm):
        frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
        assert frames == 120 and seconds == pytest.approx(4.0, abs=0.02)
        assert decode_audio_seconds(path) == pytest.approx(4.0, abs=0.03)
    assert result.poster.read_bytes()[:2] == b"\xff\xd8"


def test_the_mp4_is_h264_yuv420p_with_aac_and_starts_fast(turing_clip):
    result, _, _ = turing_clip
    tags = container_tags(result.mp4)
    assert "h264" in tags and "yuv420p" in tags and "aac" in tags
    data = result.mp4.read_bytes()
    assert data.index(b"moov") < data.index(b"mdat")
    assert "vp9" in container_tags(result.webm) and "opus" in container_tags(result.webm)


def test_nothing_in_the_files_names_a_condition_speaker_or_side(turing_clip):
    result, _, _ = turing_clip
    for path in (result.mp4, result.webm):
        tags = container_tags(path).split("input #0", 1)[1]
        for word in ("gruber", "ground", "truth", "gan", "prediction", "interval", "1845", "left", "right", "title"):
            assert word not in tags, (path.name, word)


def test_an_attention_check_names_the_still_side(tmp_path, stage):
    spec = ClipSpec(Excerpt(str(gt())), None, Excerpt(str(speech())), attention_side="right")
    result = render_clip(stage, spec, RenderSettings(seconds=2.0), tmp_path / "check.mp4")
    frames = decode_frames(result.mp4)
    rows, cols = attention_overlay(1000, 360, "right").box
    box_cols = np.zeros(1000, bool)
    box_cols[cols] = True
    change = np.abs(np.diff(frames.astype(np.int16), axis=0)).sum(axis=3) > 60
    change[:, :, box_cols] = False
    assert change[:, :, :500].sum() > 1000 and change[:, :, 500:].sum() < 20
    top, bottom = 360 - rows.stop, 360 - rows.start
    box = frames[:, top + 5:bottom - 5, cols.start + 5:cols.stop - 5].mean(axis=(1, 2, 3))
    assert (box < 120).all()  # the dark text box is there in every frame


def test_a_silent_clip_has_no_sound(tmp_path, stage):
    spec = ClipSpec(Excerpt(str(gt())), Excerpt(str(prediction())), None)
    result = render_clip(stage, spec, RenderSettings(seconds=1.0), tmp_path / "silent.mp4")
    assert decode_audio_seconds(result.mp4) == 0.0
    assert "audio" not in container_tags(result.mp4)


def test_a_failed_encode_leaves_nothing_behind(tmp_path, stage):
    spec = ClipSpec(Excerpt(str(gt())), Excerpt(str(prediction())), Excerpt(str(speech())))
    bad = RenderSettings(seconds=1.0, encode=EncodeSettings(vp9_speed=99))
    with pytest.raises(EncodeError, match="cpu-used"):
        render_clip(stage, spec, bad, tmp_path / "x.mp4", tmp_path / "x.webm")
    assert list(tmp_path.iterdir()) == []


def test_the_encoder_takes_its_own_copy_of_each_frame(tmp_path):
    """Frames reach ffmpeg from a thread of their own; the renderer reuses its buffer at once."""
    encoder = ClipEncoder(64, 32, 30, 0.5, tmp_path / "grey.mp4")
    frame = np.zeros((32, 64, 4), np.uint8)
    for value in range(15):
        frame[...] = 16 * value
        encoder.write(frame)
    encoder.close()
    levels = decode_frames(tmp_path / "grey.mp4").mean(axis=(1, 2, 3))
    assert np.abs(levels - 16 * np.arange(15)).max() < 3


def test_motion_shorter_than_the_clip_is_refused_before_anything_is_written(tmp_path, stage):
    short = truncated_text(tmp_path / "short.txt", gt(), 100)
    spec = ClipSpec(Excerpt(str(short)), Excerpt(str(prediction())), Excerpt(str(speech())))
    message = r"short.txt: has 6.67 s of motion \(100 frames at 15 fps\); the clip needs 12.00 s"
    with pytest.raises(InputError, match=message):
        render_clip(stage, spec, RenderSettings(), tmp_path / "x.mp4")
    assert [p.name for p in tmp_path.iterdir()] == ["short.txt"]


def test_an_unknown_avatar_is_refused_by_name():
    with pytest.raises(ValueError, match="avatar must be one of human, mannequin, not 'robot'"):
        RenderSettings(avatar="robot")


def test_a_stage_built_for_another_avatar_is_refused_before_anything_is_written(tmp_path, stage):
    spec = ClipSpec(Excerpt(str(gt())), Excerpt(str(prediction())), None)
    with pytest.raises(ValueError, match="the stage was built for"):
        render_clip(stage, spec, RenderSettings(seconds=1.0, avatar="mannequin"), tmp_path / "x.mp4")
    assert list(tmp_path.iterdir()) == []


def test_the_old_mannequin_still_renders_two_moving_avatars(tmp_path):
    settings = RenderSettings(seconds=1.0, avatar="mannequin")
    mannequin = scene.Stage(settings.framing)
    try:
        spec = ClipSpec(Excerpt(str(gt())), Excerpt(str(prediction())), None)
        frames = decode_frames(render_clip(mannequin, spec, settings, tmp_path / "m.mp4").mp4)
    finally:
        mannequin.close()
    left, right = halves(frames)
    assert (left.mean(axis=(1, 2)) > 0.05).all() and (right.mean(axis=(1, 2)) > 0.05).all()
    change = np.abs(np.diff(frames.astype(np.int16), axis=0)).sum(axis=3) > 40
    assert (change[:, :, :500].sum(axis=(1, 2)) > 0).mean() > 0.9
