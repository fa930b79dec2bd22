import json
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest

from stimuli import cli
from stimuli.clip import RenderSettings
from stimuli.errors import RenderError
from stimuli.source import read_source
from tests.conftest import ROOT, gt, prediction, source_rows, speech, write_source, write_wav
from tests.stimuli.test_layout import make_layout

SMALL = ["--seconds", "1", "--width", "400", "--height", "144"]


def test_python_m_stimuli_renders_a_clip_without_django(tmp_path):
    out, flag = tmp_path / "clip.mp4", tmp_path / "django-imported"
    # python -m stimuli, run by runpy as -m does, noting at exit whether anything imported Django.
    code = (f"import atexit, runpy, sys; atexit.register(lambda: open({str(flag)!r}, 'w').write(str('django' in "
            "sys.modules))); runpy.run_module('stimuli', run_name='__main__', alter_sys=True)")
    done = subprocess.run([sys.executable, "-c", code, "render-clip", "--left", str(gt()), "--right",
                           str(prediction()), "--silent", "--out", str(out), *SMALL],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert (done.returncode, done.stderr, flag.read_text()) == (0, "", "False")
    assert done.stdout.startswith(f"wrote {out}, {out.with_suffix('.jpg')} (30 frames;")
    assert imageio_ffmpeg.count_frames_and_secs(str(out)) == (30, 1.0)


def test_bad_input_is_one_message_and_exit_status_2(tmp_path):
    done = subprocess.run([sys.executable, "-m", "stimuli", "render-clip", "--left", "nowhere.txt", "--right",
                           str(gt()), "--silent", "--out", "clip.mp4"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert (done.returncode, done.stdout, done.stderr) == (2, "", "error: nowhere.txt: pose file not found\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("arguments, message", [
    (["render-clip", "--width", "999"], "--width must be even for yuv420p video, not 999"),
    (["render-clip", "--out", "clip.mov"], "--out must end in .mp4, not 'clip.mov'"),
    (["render-clip", "--audio", "short.wav", "--seconds", "3"], "short.wav: audio lasts 2.00 s; the clip needs 4.00 s"),
    (["render-set", "source.csv", "out", "--stride", "0"], "--stride must be positive, not 0.0"),
    (["render-set", "nowhere.csv", "out"], "nowhere.csv: source manifest not found"),
    (["render-set", "source.csv", "out", "--send-files"], "--send-files needs --scheduler"),
    (["render-set", "source.csv", "out", "--scheduler", "tcp://localhost:8786", "--workers", "2"],
     "--workers is for local rendering; a cluster's workers are started with dask worker"),
])
def test_each_problem_is_one_message(tmp_path, monkeypatch, capsys, arguments, message):
    monkeypatch.chdir(tmp_path)
    write_source(tmp_path / "source.csv", source_rows(["1845"]))
    write_wav(tmp_path / "short.wav", 2.0)
    if arguments[0] == "render-clip":
        options = {"--left": gt(), "--right": prediction(), "--audio": speech(), "--start": "1", "--out": "clip.mp4"}
        options.update(zip(arguments[1::2], arguments[2::2]))
        arguments = ["render-clip", *[str(x) for pair in options.items() for x in pair]]
    before = sorted(tmp_path.iterdir())
    assert cli.main(arguments) == 2
    assert capsys.readouterr() == ("", f"error: {message}\n")
    assert sorted(tmp_path.iterdir()) == before


@pytest.mark.renders_set
def test_render_set_renders_then_reuses_and_passes_the_avatar_through(tmp_path, capsys):
    other = next(avatar for avatar in cli.AVATARS if avatar != RenderSettings().avatar)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    arguments = ["render-set", str(source), str(tmp_path / "out"), *SMALL, "--stride", "8", "--training", "1",
                 "--attention", "1", "--no-webm", "--workers", "2", "--avatar", other]
    assert cli.main(arguments) == 0
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    count = len(manifest["stimuli"])
    assert f"{count} stimuli ({count} rendered, 0 reused)" in capsys.readouterr().out
    assert manifest["settings"]["avatar"] == other
    assert cli.main(arguments) == 0
    out = capsys.readouterr().out
    assert f"{count} stimuli (0 rendered, {count} reused)" in out and f"manifest:       {tmp_path / 'out'}" in out


def test_a_broken_picture_rule_is_one_message(tmp_path, monkeypatch, capsys):
    def head_in_the_picture(*args, **kwargs):
        raise RenderError("the head entered the picture in frames [3]")
    # No real input breaks the rule (the framing keeps the head out), so the renderer's failure is put in its place.
    monkeypatch.setattr(cli, "render_clip", head_in_the_picture)
    status = cli.main(["render-clip", "--left", str(gt()), "--right", str(gt()), "--silent",
                       "--out", str(tmp_path / "clip.mp4"), *SMALL])
    assert status == 2
    assert capsys.readouterr().err == "error: the head entered the picture in frames [3]\n"
    assert list(tmp_path.iterdir()) == []


def test_make_source_writes_the_manifest_and_warns_on_stderr(tmp_path, capsys):
    root = make_layout(tmp_path / "study")
    (root / "gan_npz/gruber/1845.npz").unlink()
    out = tmp_path / "source.csv"
    assert cli.main(["make-source", str(root), "--out", str(out)]) == 0
    stdout, stderr = capsys.readouterr()
    assert stdout == (f"wrote {out}: 1 fragments of 1 speaker(s) (gruber), ground truth and 2 system(s) "
                      "(gan, gan_npz); 1 warning(s)\n")
    assert stderr == "warning: fragment '1845' of speaker 'gruber': no motion from gan_npz; left out for every system\n"
    assert [row.fragment for row in read_source(out, seconds=12.0).rows] == ["3821"] * 3


def test_make_source_reports_every_error_and_writes_nothing(tmp_path, capsys):
    root = make_layout(tmp_path / "study")
    (root / "gan/gruber/3821.txt").write_text("1 2 3\n")
    np.savez(root / "gan_npz/gruber/1845.npz", fps=15.0)
    (root / "gan/gruber/notes.md").write_text("")
    assert cli.main(["make-source", str(root), "--out", str(tmp_path / "source.csv")]) == 2
    assert capsys.readouterr() == ("", "warning: gan/gruber/notes.md: not a .txt or .npz or .bvh file (ignored)\n"
                                       "error: gan_npz/gruber/1845.npz: missing array(s) joint_names, keypoints\n"
                                       "error: gan/gruber/3821.txt, line 1: expected 147 values, found 3\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study"]
    assert cli.main(["make-source", str(root), "--out", str(tmp_path / "source.txt")]) == 2
    assert capsys.readouterr().err == "error: --out must end in .csv, not 'source.txt'\n"
