import dataclasses
import json
import re
import shutil
from pathlib import Path

import pytest

import stimuli
from stimuli.build import build_stimulus_set, plan_stimuli, render_missing
from stimuli.clip import ClipSpec, Excerpt, RenderSettings
from stimuli.errors import InputError
from stimuli.stimulus import renderer_fingerprint, source_fingerprint, stimulus_id
from tests.conftest import SET_OPTIONS, SET_SETTINGS, gt, source_rows, truncated_text, write_source

SETTINGS = RenderSettings(**SET_SETTINGS)  # the session's rendered set's
KEYS = {"id", "pair", "task", "training", "speaker", "fragment", "start_s", "duration_s", "left", "right",
        "mismatch_fragment", "target_side", "files"}


def build(source, out, **options):
    """build_stimulus_set with the session's rendered set's settings and options, unless told otherwise."""
    options = {**SET_OPTIONS, "workers": 2, **options}
    return build_stimulus_set(source, out, options.pop("settings", SETTINGS), **options)


@pytest.fixture(scope="module")
def built(rendered_set):
    """(source, OUT_DIR, summary, manifest) of the session's set, which these tests read and never write."""
    return rendered_set.source, rendered_set.out, rendered_set.summary, json.loads(rendered_set.manifest.read_text())


@pytest.mark.renders_set
def test_the_manifest_lists_every_stimulus_with_its_labels(built):
    _, out, summary, manifest = built
    stimuli = manifest["stimuli"]
    assert summary.stimuli == len(stimuli) == summary.rendered + summary.reused == 26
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
    assert manifest["renderer"] == renderer_fingerprint() and "renderer_version" not in manifest


@pytest.mark.renders_set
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


@pytest.mark.renders_set
def test_a_rerun_reuses_everything_unchanged(rendered_set, built, tmp_path):
    source, _, _, manifest = built
    out = rendered_set.copy_to(tmp_path / "out")
    again = build(source, out)
    assert again.rendered == 0 and again.reused == 26
    assert [s["id"] for s in json.loads((out / "manifest.json").read_text())["stimuli"]] == [
        s["id"] for s in manifest["stimuli"]]


@pytest.mark.renders_set
def test_a_new_seed_renders_only_what_it_changes(built, tmp_path):
    source, out, _, manifest = built
    copy = tmp_path / "out"
    copy.mkdir()
    for folder in ("media", "contact"):
        (copy / folder).mkdir()
        for path in (out / folder).iterdir():
            (copy / folder / path.name).write_bytes(path.read_bytes())
    summary = build(source, copy, seed=2)
    _, planned = plan_stimuli(source, SETTINGS, seed=2, silent=False, **SET_OPTIONS)
    changed = {s.id for s in planned} - {s["id"] for s in manifest["stimuli"]}
    assert 0 < summary.rendered == len(changed) < summary.stimuli
    listed = {s["id"] for s in json.loads((copy / "manifest.json").read_text())["stimuli"]}
    assert {p.name.split(".")[0] for p in (copy / "media").iterdir()} == listed


def test_bad_input_stops_before_anything_is_written(tmp_path):
    short = truncated_text(tmp_path / "short.txt", gt(), 20)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]) + [["gruber", "9", "gan", short, ""]])
    with pytest.raises(InputError, match="line 4: empty audio"):
        build(source, tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.renders_set  # through the set's pool of render processes
def test_an_input_error_in_a_render_worker_comes_back_as_itself(tmp_path):
    settings = RenderSettings(seconds=1.0, width=400, height=144, webm=False)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    _, planned = plan_stimuli(source, settings, stride=8.0, seed=1, training_windows=1, attention_pairs=1,
                              silent=False)
    gone = dataclasses.replace(planned[0], spec=ClipSpec(Excerpt(str(tmp_path / "gone.txt")), None, None))
    with pytest.raises(InputError, match="gone.txt: pose file not found"):
        render_missing([gone], tmp_path / "out", settings, workers=1)


@pytest.fixture
def package_copy(tmp_path):
    copy = tmp_path / "stimuli"
    shutil.copytree(Path(stimuli.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    return copy


def test_the_renderer_fingerprint_is_its_files_wherever_they_lie(package_copy):
    assert source_fingerprint(package_copy) == renderer_fingerprint()
    (package_copy / "__pycache__").mkdir()
    (package_copy / "__pycache__" / "clip.cpython-311.pyc").write_bytes(b"compiled")
    assert source_fingerprint(package_copy) == renderer_fingerprint()


@pytest.mark.parametrize("python", [True, False], ids=["source", "shader or data"])
def test_editing_any_source_or_shader_file_changes_the_fingerprint(package_copy, python):
    files = sorted(p for p in package_copy.rglob("*") if p.is_file() and (p.suffix == ".py") == python)
    assert files
    for path in files:
        original = path.read_bytes()
        path.write_bytes(original + b"\n")
        assert source_fingerprint(package_copy) != renderer_fingerprint(), path
        path.write_bytes(original)


def test_a_new_file_changes_the_fingerprint(package_copy):
    (package_copy / "data.json").write_text("{}")
    assert source_fingerprint(package_copy) != renderer_fingerprint()


def test_the_stimulus_id_follows_the_renderer_the_inputs_and_the_settings(package_copy):
    spec = ClipSpec(Excerpt(str(gt())), None, None)
    edited = package_copy / "clip.py"
    edited.write_text(edited.read_text() + "\n")
    other_avatar = dataclasses.replace(SETTINGS, avatar="mannequin" if SETTINGS.avatar == "human" else "human")
    ids = {stimulus_id(spec, SETTINGS), stimulus_id(spec, SETTINGS, source_fingerprint(package_copy)),
           stimulus_id(ClipSpec(Excerpt(str(gt()), 1.0), None, None), SETTINGS), stimulus_id(spec, other_avatar)}
    assert len(ids) == 4
    assert stimulus_id(spec, SETTINGS) == stimulus_id(spec, SETTINGS, renderer_fingerprint())
