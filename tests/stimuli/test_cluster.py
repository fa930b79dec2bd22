import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

from stimuli import cli, cluster
from stimuli.build import build_stimulus_set, plan_stimuli, render_missing
from stimuli.clip import ClipSpec, Excerpt, RenderSettings
from stimuli.cluster import ClusterError
from stimuli.errors import InputError
from tests.conftest import ROOT, SET_OPTIONS, SET_SETTINGS, gt, source_rows, speech, write_source

SETTINGS = RenderSettings(**SET_SETTINGS)


@pytest.fixture(scope="module")
def scheduler():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as running:
        yield running.scheduler_address


def with_some_missing(rendered_set, target):
    """A copy of the session's set without the files of one stimulus of each task, training and test: (the copy,
    the IDs whose files it lacks)."""
    out = rendered_set.copy_to(target)
    first = {}
    for stimulus in json.loads(rendered_set.manifest.read_text())["stimuli"]:
        first.setdefault((stimulus["task"], stimulus["training"]), stimulus["id"])
    missing = set(first.values())
    for path in [*(out / "media").iterdir(), *(out / "contact").iterdir()]:
        if path.name.split(".")[0] in missing:
            path.unlink()
    return out, missing


def files_of(out):
    """Every file of a set by its path in OUT_DIR, the manifest without its creation time."""
    files = {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    manifest = json.loads(files["manifest.json"])
    files["manifest.json"] = files["manifest.json"].replace(manifest["created"].encode(), b"CREATED")
    return files


@pytest.mark.renders_set
@pytest.mark.parametrize("send_files", [False, True], ids=["shared paths", "files sent"])
def test_the_cluster_renders_the_local_set_byte_for_byte(scheduler, rendered_set, tmp_path, send_files):
    out, missing = with_some_missing(rendered_set, tmp_path / "out")
    calls = []
    summary = build_stimulus_set(rendered_set.source, out, SETTINGS, scheduler=scheduler, send_files=send_files,
                                 progress=calls.append, **SET_OPTIONS)
    expected = files_of(rendered_set.out)
    stimuli = json.loads(expected["manifest.json"])["stimuli"]
    assert len(missing) == 5 and summary.rendered == len(missing) and summary.stimuli == len(stimuli)
    assert calls == [0] + [1] * len(missing)
    # mp4, webm, jpg, contact png and json per stimulus; the sheets; the manifest
    assert len(expected) == 5 * len({s["id"] for s in stimuli}) + len(summary.sheets) + 1
    assert files_of(out) == expected
    again = build_stimulus_set(rendered_set.source, out, SETTINGS, scheduler=scheduler, send_files=send_files,
                               progress=calls.append, **SET_OPTIONS)
    assert (again.rendered, again.reused, len(calls)) == (0, summary.stimuli, 1 + len(missing))


@pytest.mark.renders_set
@pytest.mark.parametrize("send_files", [False, True], ids=["shared paths", "files sent"])
def test_an_input_error_in_a_cluster_worker_comes_back_naming_the_file(scheduler, tmp_path, send_files):
    settings = RenderSettings(seconds=1.0, width=400, height=144, webm=False)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    _, planned = plan_stimuli(source, settings, stride=8.0, seed=1, training_windows=1, attention_pairs=1,
                              silent=False)
    broken = tmp_path / "broken.txt"
    broken.write_text(gt().read_text().replace("0", "x", 1))
    bad = dataclasses.replace(planned[0], spec=ClipSpec(Excerpt(str(broken)), None, None))
    with pytest.raises(InputError, match=f"^{broken}, line 1: 'x.*' is not a number$"):
        render_missing([bad, *planned[1:3]], tmp_path / "out", settings, scheduler=scheduler, send_files=send_files)


@pytest.mark.renders_set
def test_render_set_on_the_command_line(scheduler, rendered_set, tmp_path, capsys):
    out, missing = with_some_missing(rendered_set, tmp_path / "out")
    arguments = ["render-set", str(rendered_set.source), str(out), "--seconds", "1", "--width", "320", "--height",
                 "116", "--stride", "7", "--training", "2", "--attention", "1", "--scheduler", scheduler]
    assert cli.main(arguments) == 0
    assert files_of(out) == files_of(rendered_set.out)
    count = len(json.loads(rendered_set.manifest.read_text())["stimuli"])
    assert f"{count} stimuli ({len(missing)} rendered, {count - len(missing)} reused)" in capsys.readouterr().out


@pytest.mark.renders_set
def test_relative_paths_mean_the_same_files_to_workers_in_other_folders(scheduler, tmp_path, monkeypatch):
    settings = RenderSettings(seconds=1.0, width=400, height=144, webm=False)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    _, planned = plan_stimuli(source, settings, stride=8.0, seed=1, training_windows=1, attention_pairs=1,
                              silent=False)
    (tmp_path / "data").mkdir()
    for path in (gt(), speech()):
        (tmp_path / "data" / path.name).write_bytes(path.read_bytes())
    monkeypatch.chdir(tmp_path)  # the workers' working folder stays the one they started in
    stimulus = dataclasses.replace(planned[0], spec=ClipSpec(Excerpt(f"data/{gt().name}"), None,
                                                             Excerpt(f"data/{speech().name}")))
    assert render_missing([stimulus], Path("out"), settings, scheduler=scheduler) == 1
    assert sorted(p.name for p in (tmp_path / "out" / "media").iterdir()) == [f"{stimulus.id}.jpg",
                                                                            f"{stimulus.id}.mp4"]


def test_a_worker_with_another_renderer_refuses(scheduler, tmp_path):
    settings = RenderSettings(seconds=1.0, width=400, height=144, webm=False)
    with Client(scheduler, set_as_default=False) as client:
        future = client.submit(cluster._render_task, ClipSpec(Excerpt(str(gt())), None, None), settings,
                               str(tmp_path), "0" * 20, {}, "another", {}, None, pure=False)
        with pytest.raises(ClusterError, match=r"^worker tcp://.* runs another renderer \(fingerprint [0-9a-f]{20}, "
                                               r"this machine's another\): every worker needs the same stimuli/"):
            future.result()
    assert list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_is_one_message(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 0.2)
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    arguments = ["render-set", str(source), str(tmp_path / "out"), "--seconds", "1", "--scheduler", "tcp://127.0.0.1:9"]
    assert cli.main(arguments) == 2
    assert capsys.readouterr().err.startswith("error: --scheduler tcp://127.0.0.1:9: cannot connect (")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == []


def test_a_scheduler_without_workers_is_one_message(tmp_path, monkeypatch):
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1.0)  # connecting must succeed on a busy machine
    source = write_source(tmp_path / "source.csv", source_rows(["1845"]))
    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as empty:
        with pytest.raises(ClusterError, match=f"^--scheduler {empty.scheduler_address}: no worker joined within 1 s"):
            build_stimulus_set(source, tmp_path / "out", SETTINGS, scheduler=empty.scheduler_address, **SET_OPTIONS)


def test_the_renderer_imports_distributed_only_for_a_cluster_and_cluster_does_not_import_build():
    code = ("import sys, stimuli.cluster; print('stimuli.build' in sys.modules); "
            "import stimuli.cli, stimuli.build, stimuli.layout; print('distributed' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stdout) == (0, "False\nFalse\n")
