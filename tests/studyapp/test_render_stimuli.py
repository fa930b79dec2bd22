import json

import pytest
from django.core.management import CommandError, call_command

from stimuli import cluster
from stimuli.clip import RenderSettings
from tests.conftest import source_rows, write_source


@pytest.mark.renders_set
def test_it_renders_a_set_and_says_where_it_is(tmp_path, capsys):
    source = write_source(tmp_path / "source.csv", source_rows(["1845", "3821"]))
    call_command("render_stimuli", str(source), str(tmp_path / "out"), "--seconds", "1", "--stride", "16",
                 "--width", "400", "--height", "144", "--training", "1", "--attention", "0", "--no-webm",
                 "--workers", "2", "--seed", "3")
    out = capsys.readouterr().out
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert f"{len(manifest['stimuli'])} stimuli ({len(manifest['stimuli'])} rendered, 0 reused)" in out
    assert "contact sheets:" in out and "manifest:" in out
    assert manifest["seed"] == 3 and manifest["settings"]["width"] == 400
    assert manifest["settings"]["avatar"] == RenderSettings().avatar
    assert all(s["files"]["webm"] is None for s in manifest["stimuli"])


def test_it_reports_bad_input_as_one_command_error(tmp_path):
    source = write_source(tmp_path / "source.csv", [["g", "1", "gan", tmp_path / "missing.txt", ""]])
    with pytest.raises(CommandError, match=r"s?ource.csv, line 2: empty audio") as raised:
        call_command("render_stimuli", str(source), str(tmp_path / "out"))
    assert raised.value.returncode == 2
    with pytest.raises(CommandError, match=r"missing.txt: pose file not found"):
        call_command("render_stimuli", str(source), str(tmp_path / "out"), "--silent")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option, message", [
    (["--width", "999"], "--width must be even"),
    (["--seconds", "0"], "--seconds must be positive"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--avatar", "robot"], "argument --avatar: invalid choice: 'robot'"),
])
def test_it_rejects_bad_settings(tmp_path, option, message):
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    with pytest.raises(CommandError, match=message):
        call_command("render_stimuli", str(source), str(tmp_path / "out"), *option)


def test_it_reports_a_scheduler_it_cannot_reach_as_one_command_error(tmp_path, monkeypatch):
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 0.2)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    with pytest.raises(CommandError, match=r"^--scheduler tcp://127.0.0.1:9: cannot connect \(") as raised:
        call_command("render_stimuli", str(source), str(tmp_path / "out"), "--seconds", "1",
                     "--scheduler", "tcp://127.0.0.1:9", "--send-files")
    assert raised.value.returncode == 2
    assert list((tmp_path / "out").iterdir()) == []
