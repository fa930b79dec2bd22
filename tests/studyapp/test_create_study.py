import pytest
from django.core.management import CommandError, call_command

from studyapp.models import Study


def test_it_imports_the_stimuli_and_prints_the_participant_url(db, tiny_manifest, settings, tmp_path, capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    call_command("create_study", "pilot-1", str(tiny_manifest), "--training-turing", "1", "--training-match", "1",
                 "--turing", "4", "--match", "4", "--attention", "1", "--platform", "prolific")
    out = capsys.readouterr().out
    study = Study.objects.get(slug="pilot-1")
    assert "participant URL: http://127.0.0.1:8000/s/pilot-1/" in out
    assert study.stimuli.count() == 26 and study.platform == "prolific" and study.turing == 4
    stimulus = study.stimuli.first()
    assert (tmp_path / "media" / stimulus.mp4).is_file()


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
