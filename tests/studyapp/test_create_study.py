import os
import shutil
import tempfile
from pathlib import Path

import pytest
from django.core.management import CommandError, call_command

from studyapp.models import Study, Trial
from tests.studyapp.conftest import Walker, attentive


def test_it_imports_the_stimuli_and_prints_the_participant_url(db, tiny_manifest, settings, tmp_path, capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "pilot-1", str(tiny_manifest), "--training-turing", "1", "--training-match", "1",
                 "--turing", "4", "--match", "4", "--attention", "1", "--platform", "prolific")
    out = capsys.readouterr().out
    study = Study.objects.get(slug="pilot-1")
    assert "participant URL: http://127.0.0.1:8000/s/pilot-1/" in out
    assert "warning: SITE_URL is not set" in out
    settings.SITE_URL = "https://study.example.org"
    call_command("create_study", "pilot-2", str(tiny_manifest), "--training-turing", "1", "--training-match", "1",
                 "--turing", "4", "--match", "4", "--attention", "1")
    out = capsys.readouterr().out
    assert "participant URL: https://study.example.org/s/pilot-2/" in out and "SITE_URL" not in out
    assert study.stimuli.count() == 26 and study.platform == "prolific" and study.turing == 4
    stimulus = study.stimuli.first()
    assert (tmp_path / "media" / stimulus.mp4).is_file()



def test_the_sets_folder_stands_for_its_manifest_and_an_unreadable_one_is_one_message(db, tiny_manifest, settings,
                                                                                     tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    small = ["--training-turing", "1", "--training-match", "1", "--turing", "2", "--match", "2", "--attention", "1"]
    call_command("create_study", "from-folder", str(tiny_manifest.parent), *small)
    assert Study.objects.get(slug="from-folder").stimuli.count() == 26
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "manifest.json").mkdir()  # a folder where the file should be
    with pytest.raises(CommandError, match=r"manifest.json: cannot be read \(Is a directory\)$"):
        call_command("create_study", "unreadable", str(tmp_path / "empty"), *small)
    assert not Study.objects.filter(slug="unreadable").exists()

@pytest.mark.parametrize("arguments, message", [
    (["--turing", "20"], r"--turing 20 needs 20 pairs, but the manifest has 4 turing pairs"),
    (["--attention", "3"], r"--attention 3 needs 3 pairs, but the manifest has 1 attention pairs"),
])
def test_it_refuses_more_trials_than_the_set_has(db, tiny_manifest, settings, tmp_path, arguments, message):
    settings.MEDIA_ROOT = tmp_path / "media"
    small = ["--training-turing", "1", "--training-match", "1", "--turing", "2", "--match", "2", "--attention", "1"]
    with pytest.raises(CommandError, match=message):
        call_command("create_study", "x", str(tiny_manifest), *small, *arguments)
    assert not Study.objects.exists()


def test_it_refuses_a_name_in_use_and_a_missing_manifest(db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "a", str(tiny_manifest), "--turing", "2", "--match", "2", "--training-turing", "1",
                 "--training-match", "1", "--attention", "1")
    with pytest.raises(CommandError, match="a study named 'a' exists already"):
        call_command("create_study", "a", str(tiny_manifest), "--turing", "2", "--match", "2")
    with pytest.raises(CommandError, match="manifest not found"):
        call_command("create_study", "b", str(tmp_path / "none.json"))


SMALL = ["--training-turing", "1", "--training-match", "1", "--attention", "0"]
FRESH = ["--training-turing", "1", "--training-match", "0", "--attention", "1"]


def test_a_set_too_small_for_fresh_windows_gets_the_fresh_motions_warning_alone(db, tiny_manifest, settings,
                                                                                 tmp_path, capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    # A set that allows fresh motions as well: task 2's partners are test windows of task 1 too, so fewer trials.
    call_command("create_study", "apart", str(tiny_manifest), *FRESH, "--turing", "1", "--match", "1")
    assert "window" not in capsys.readouterr().out
    call_command("create_study", "too-small", str(tiny_manifest), *SMALL, "--turing", "4", "--match", "4")
    out = capsys.readouterr().out
    # Windows heard again repeat motions too: one warning, the one saying what avoids both.
    assert "warning: the set cannot give every participant fresh motions" in out
    assert "too small for each participant to meet every window" not in out and "window_seen" not in out


def test_it_warns_when_the_set_cannot_give_fresh_motions_and_what_would(db, tiny_manifest, settings, tmp_path,
                                                                        capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "repeats", str(tiny_manifest), *FRESH, "--turing", "4", "--match", "4")
    out = capsys.readouterr().out
    assert "warning: the set cannot give every participant fresh motions: up to " in out
    assert "marked motion_seen in the export, left out of the analysis by default" in out
    assert "12 such test windows of every system (the set has gruber 4)" in out  # 4 + 2 × 4 of the one system
    fewer = out.split("or fewer test trials: ")[1].split()[:4]
    assert fewer[0] == "--turing" and fewer[2] == "--match" and int(fewer[1]) + int(fewer[3]) < 8
    call_command("create_study", "fewer", str(tiny_manifest), *FRESH, *fewer)
    assert "fresh motions" not in capsys.readouterr().out  # what it said would do does
    call_command("create_study", "practice", str(tiny_manifest), *SMALL, "--turing", "1", "--match", "0")
    out = capsys.readouterr().out
    assert "3 practice windows that do not overlap in time (render-set --training 3; the set has gruber 2)" in out
    assert "or use fewer trials" in out  # the practice repeats a motion itself: fewer test trials would not do


def test_link_copies_where_a_hard_link_is_impossible(db, tiny_manifest, settings, tmp_path, client):
    """MEDIA_ROOT on another filesystem than the set: every clip is still served."""
    other = Path("/dev/shm")
    if not other.is_dir() or os.stat(other).st_dev == os.stat(tiny_manifest).st_dev:
        pytest.skip("no second filesystem here")
    settings.MEDIA_ROOT = Path(tempfile.mkdtemp(dir=other))
    try:
        call_command("create_study", "linked", str(tiny_manifest), *SMALL, "--turing", "2", "--match", "2",
                     "--link", "--platform", "pilot")
        study = Study.objects.get(slug="linked")
        for stimulus in study.stimuli.all():
            path = settings.MEDIA_ROOT / stimulus.mp4
            assert path.is_file() and not path.is_symlink()
        walker = Walker(study, platform="pilot")
        walker.run(attentive)
        assert Trial.objects.filter(participant__study=study, media_bytes__gt=0).count() == 6
    finally:
        shutil.rmtree(settings.MEDIA_ROOT, ignore_errors=True)


def test_it_refuses_a_study_whose_clips_cannot_be_served(db, tiny_manifest, settings, tmp_path, monkeypatch):
    settings.MEDIA_ROOT = tmp_path / "media"
    real = shutil.copyfile

    def escaping(source, target):  # a stored file that resolves outside MEDIA_ROOT, as a symlink did
        Path(target).symlink_to(Path(source).resolve())
        return target

    monkeypatch.setattr(shutil, "copyfile", escaping)
    with pytest.raises(CommandError, match="cannot be served from MEDIA_ROOT"):
        call_command("create_study", "broken", str(tiny_manifest), *SMALL, "--turing", "2", "--match", "2")
    monkeypatch.setattr(shutil, "copyfile", real)
    assert not Study.objects.filter(slug="broken").exists()
    assert not (tmp_path / "media" / "studies" / "broken").exists()


def test_it_records_the_equivalence_margin_and_why(db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "pilot-m", str(tiny_manifest), "--training-turing", "1", "--training-match", "1",
                 "--turing", "4", "--match", "4", "--attention", "1",
                 "--margin", "0.04", "--margin-note", " chosen before data collection ")
    study = Study.objects.get(slug="pilot-m")
    assert study.equivalence_margin == 0.04 and study.margin_justification == "chosen before data collection"
    with pytest.raises(CommandError, match=r"--margin must lie between 0 and 0.5, not 0.7"):
        call_command("create_study", "pilot-n", str(tiny_manifest), "--margin", "0.7")
    assert not Study.objects.filter(slug="pilot-n").exists()


def test_a_silent_set_gets_no_sound_check(db, tiny_manifest, settings, tmp_path):
    import json

    settings.MEDIA_ROOT = tmp_path / "media"
    manifest = json.loads(tiny_manifest.read_text())
    assert manifest["audio"] is True
    silent = tiny_manifest.with_name("silent-manifest.json")
    silent.write_text(json.dumps({**manifest, "audio": False}))
    arguments = ["--training-turing", "1", "--training-match", "1", "--turing", "4", "--match", "4", "--attention", "1"]
    call_command("create_study", "with-sound", str(tiny_manifest), *arguments)
    call_command("create_study", "silent", str(silent), *arguments)
    assert Study.objects.get(slug="with-sound").sound_check and not Study.objects.get(slug="silent").sound_check


def test_a_prolific_study_records_its_screened_out_code(db, tiny_manifest, settings, tmp_path, capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "pro", str(tiny_manifest), *SMALL, "--turing", "2", "--match", "2",
                 "--platform", "prolific", "--screened-out-code", "SCRN42")
    assert Study.objects.get(slug="pro").prolific_screened_out_code == "SCRN42"
    assert "screened-out" not in capsys.readouterr().out


def test_a_prolific_study_without_a_screened_out_code_is_told_what_follows(db, tiny_manifest, settings, tmp_path,
                                                                          capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "pro", str(tiny_manifest), *SMALL, "--turing", "2", "--match", "2",
                 "--platform", "prolific")
    out = capsys.readouterr().out
    assert "warning: no --screened-out-code: participants stopped by failed checks will be asked to return" in out
    assert Study.objects.get(slug="pro").prolific_screened_out_code == ""
    call_command("create_study", "mt", str(tiny_manifest), *SMALL, "--turing", "2", "--match", "2",
                 "--platform", "mturk")
    assert "screened-out" not in capsys.readouterr().out


@pytest.mark.parametrize("arguments, message", [
    (["--platform", "mturk", "--screened-out-code", "SCRN42"], "--screened-out-code is Prolific's"),
    (["--platform", "prolific", "--screened-out-code", "SCR N42"], "must be letters and digits, at most 40"),
])
def test_it_refuses_a_screened_out_code_it_cannot_use(db, tiny_manifest, settings, tmp_path, arguments, message):
    settings.MEDIA_ROOT = tmp_path / "media"
    with pytest.raises(CommandError, match=message):
        call_command("create_study", "x", str(tiny_manifest), *SMALL, "--turing", "2", "--match", "2", *arguments)
    assert not Study.objects.exists()
