import pytest
from django.core.management import CommandError, call_command

from stimuli.source import read_source
from tests.stimuli.test_layout import make_layout


def test_it_writes_the_source_manifest_and_says_what_it_holds(tmp_path, capsys):
    root = make_layout(tmp_path / "study")
    call_command("make_source", str(root), "--out", str(tmp_path / "source.csv"))
    assert capsys.readouterr().out == (f"wrote {tmp_path / 'source.csv'}: 2 fragments of 1 speaker(s) (gruber), "
                                       "ground truth and 2 system(s) (gan, gan_npz); 0 warning(s)\n")
    assert read_source(tmp_path / "source.csv", seconds=12.0).systems == ["gan", "gan_npz"]


def test_its_errors_are_one_command_error_and_nothing_is_written(tmp_path):
    root = make_layout(tmp_path / "study")
    with pytest.raises(CommandError, match=r"^ground_truth/ has one folder per speaker, so --speaker must not be "
                                           r"given$") as raised:
        call_command("make_source", str(root), "--out", str(tmp_path / "source.csv"), "--speaker", "gruber")
    assert raised.value.returncode == 2
    assert not (tmp_path / "source.csv").exists()
