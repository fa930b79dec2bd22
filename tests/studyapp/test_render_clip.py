import imageio_ffmpeg
import numpy as np
import pytest
from django.core.management import CommandError, call_command

from stimuli import cli
from stimuli.errors import RenderError
from stimuli.readers import read_poses
from stimuli.skeleton import JOINT_NAMES
from tests.conftest import gt, prediction, speech
from tests.stimuli.test_readers import bvh_text


def test_it_renders_one_clip_with_a_poster_and_webm(tmp_path, capsys):
    out = tmp_path / "clip.mp4"
    call_command("render_clip", "--left", str(gt()), "--right", str(prediction()), "--audio", str(speech()),
                 "--out", str(out), "--start", "1.5", "--seconds", "1", "--webm")
    assert imageio_ffmpeg.count_frames_and_secs(str(out)) == (30, 1.0)
    assert out.with_suffix(".webm").is_file() and out.with_suffix(".jpg").is_file()
    assert "wrote" in capsys.readouterr().out


def test_it_renders_bvh_and_npz_inputs_silently(tmp_path):
    bvh = tmp_path / "take.bvh"
    bvh.write_text(bvh_text(frames=list(np.linspace(0.0, 90.0, 90))))
    sequence = read_poses(gt())
    npz = tmp_path / "take.npz"
    np.savez(npz, keypoints=sequence.keypoints, joint_names=np.array(JOINT_NAMES), fps=15.0)
    out = tmp_path / "clip.mp4"
    call_command("render_clip", "--left", str(bvh), "--right", str(npz), "--silent", "--out", str(out),
                 "--seconds", "2.5")
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == 75


@pytest.mark.parametrize("arguments, message", [
    (["--left", "nowhere.txt"], "nowhere.txt: pose file not found"),
    (["--start", "10"], r"has 16.93 s of motion \(254 frames at 15 fps\); the clip needs 22.00 s"),
    (["--out", "clip.mov"], "--out must end in .mp4"),
])
def test_it_reports_bad_input(tmp_path, arguments, message):
    options = {"--left": str(gt()), "--right": str(prediction()), "--audio": str(speech()),
               "--out": str(tmp_path / "clip.mp4")}
    for name, value in zip(arguments[::2], arguments[1::2]):
        options[name] = value
    with pytest.raises(CommandError, match=message):
        call_command("render_clip", *[x for pair in options.items() for x in pair])
    assert list(tmp_path.iterdir()) == []


def test_it_needs_audio_or_silent(tmp_path):
    with pytest.raises(CommandError, match="one of the arguments --audio --silent is required"):
        call_command("render_clip", "--left", str(gt()), "--right", str(gt()), "--out", str(tmp_path / "c.mp4"))


def test_a_broken_picture_rule_is_one_command_error(tmp_path, monkeypatch):
    def head_in_the_picture(*args, **kwargs):
        raise RenderError("the head entered the picture in frames [3]")
    # No real input breaks the rule (the framing keeps the head out), so the renderer's failure is put in its place.
    monkeypatch.setattr(cli, "render_clip", head_in_the_picture)
    with pytest.raises(CommandError, match=r"^the head entered the picture in frames \[3\]$") as raised:
        call_command("render_clip", "--left", str(gt()), "--right", str(gt()), "--silent",
                     "--out", str(tmp_path / "c.mp4"), "--seconds", "1")
    assert raised.value.returncode == 2
    assert list(tmp_path.iterdir()) == []
