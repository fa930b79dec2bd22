import json
import re

import pytest

from stimuli.build import build_stimulus_set
from stimuli.clip import RenderSettings
from stimuli.errors import InputError
from tests.conftest import gt, source_rows, truncated_text, write_source

SETTINGS = RenderSettings(seconds=2.0, width=500, height=180)
KEYS = {"id", "pair", "task", "training", "speaker", "fragment", "start_s", "duration_s", "left", "right",
        "mismatch_fragment", "target_side", "files"}


def build(source, out, **options):
    options = {"stride": 7.0, "training_windows": 2, "attention_pairs": 1, "workers": 2, **options}
    return build_stimulus_set(source, out, options.pop("settings", SETTINGS), **options)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("set")
    source = write_source(root / "source.csv", source_rows(["1845", "3821"]))
    summary = build(source, root / "out")
    return source, root / "out", summary, json.loads((root / "out" / "manifest.json").read_text())


def test_the_manifest_lists_every_stimulus_with_its_labels(built):
    _, out, summary, manifest = built
    stimuli = manifest["stimuli"]
    assert summary.stimuli == len(stimuli) == 26 and summary.rendered == 26
    assert all(KEYS <= set(s) for s in stimuli)
    tasks = [s["task"] for s in stimuli]
    assert tasks.count("turing") == tasks.count("match") == 12 and tasks.count("attention") == 2
    for s in stimuli:
        if s["task"] == "turing":
            assert s[f"{s['target_side']}"] == "ground_truth"
        if s["task"] == "match":
            assert s["mismatch_fragment"] not in (None, s["fragment"])
            assert s[f"{s['target_side']}_fragment"] == s["fragment"]
    assert manifest["credit"].startswith("Pose data and audio: mrebol/Gestures-From-Speech")


def test_media_file_names_are_opaque_and_complete(built):
    _, out, _, manifest = built
    names = sorted(p.name for p in (out / "media").iterdir())
    assert all(re.fullmatch(r"[0-9a-f]{20}\.(mp4|webm|jpg)", n) for n in names)
    assert len(names) == 3 * 26
    for s in manifest["stimuli"]:
        for path in s["files"].values():
            assert (out / path).is_file()
    assert summary_sheets(out)


def summary_sheets(out):
    return sorted(out.glob("contact_sheet_*.png"))


def test_a_rerun_reuses_everything_unchanged(built):
    source, out, _, manifest = built
    again = build(source, out)
    assert again.rendered == 0 and again.reused == 26
    assert [s["id"] for s in json.loads((out / "manifest.json").read_text())["stimuli"]] == [
        s["id"] for s in manifest["stimuli"]]


def test_a_new_seed_renders_only_what_it_changes(built, tmp_path):
    source, out, _, manifest = built
    copy = tmp_path / "out"
    copy.mkdir()
    for folder in ("media", "contact"):
        (copy / folder).mkdir()
        for path in (out / folder).iterdir():
            (copy / folder / path.name).write_bytes(path.read_bytes())
    summary = build(source, copy, seed=2)
    assert 0 < summary.rendered < summary.stimuli
    listed = {s["id"] for s in json.loads((copy / "manifest.json").read_text())["stimuli"]}
    assert {p.name.split(".")[0] for p in (copy / "media").iterdir()} == listed


def test_bad_input_stops_before_anything_is_written(tmp_path):
    short = truncated_text(tmp_path / "short.txt", gt(), 20)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]) + [["gruber", "9", "gan", short, ""]])
    with pytest.raises(InputError, match="line 4: empty audio"):
        build(source, tmp_path / "out")
    assert not (tmp_path / "out").exists()
