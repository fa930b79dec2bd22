from collections import Counter

import pytest
from django.core.management import CommandError, call_command

from stimuli.build import plan_stimuli
from stimuli.clip import RenderSettings
from stimuli.source import read_source
from stimuli.stimulus import manifest_entry
from tests.conftest import prediction
from tests.stimuli.test_layout import delayed, make_layout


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


def test_its_manifest_plans_a_set_with_both_systems(tmp_path, capsys):
    """What the renderer makes of the manifest, without rendering: the set's plan (tests/test_end_to_end.py renders
    one from make_source's manifest)."""
    root = make_layout(tmp_path / "study")
    for path in (root / "gan_npz").rglob("*.npz"):
        path.unlink()
    (root / "gan_npz").rename(root / "gan_late")
    for fragment in ("1845", "3821"):
        delayed(prediction(fragment), root / f"gan_late/gruber/{fragment}.txt")
    call_command("make_source", str(root), "--out", str(tmp_path / "source.csv"))
    settings = RenderSettings(seconds=1.0, width=400, height=144, webm=False)
    source, planned = plan_stimuli(tmp_path / "source.csv", settings, stride=8.0, seed=1, training_windows=2,
                                   attention_pairs=1, silent=False)
    assert source.systems == ["gan", "gan_late"]
    stimuli = [manifest_entry(s.order, s.id, settings, None) for s in planned]
    for task in ("turing", "match"):
        shown = Counter(s["left"] if s["left"] != "ground_truth" else s["right"] for s in stimuli if s["task"] == task)
        assert set(shown) == {"gan", "gan_late"} and shown["gan"] == shown["gan_late"] > 0
