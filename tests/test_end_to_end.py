"""From a researcher's folder to the per-system verdict: ground truth and two systems of the real data (the second the
first's prediction delayed by 1 s, tests.conftest.delayed) → make_source → render_stimuli (1-s clips) → create_study
→ participants simulated over HTTP against the live server, answering each system at its own true rates →
export_responses → python -m analysis.

How many participants: each gets 6 task-1 trials, 3 of each system (the design balances every block over the
systems), so 36 participants give 108 task-1 responses per system: a standard error of 4.8 points at 50 % and 3.8 at
20 %, so the two systems' intervals lie apart and the ranking puts gan first (30 points, about 5 standard errors;
whether the pairwise test calls it significant is left out, as with 5 task-1 pairs per system its t has 4 df and
its power is about 95 %, too little for a test that must not fail). An interval misses the true rate 5 % of the
time whatever the count, so the test is deterministic instead of merely likely: each system's k-th trial of a
block is answered from a draw seeded by the worker and k (loadtest.oracle), so how many of each system's trials are
taken for real is the same whatever the server's allocation or the threads' timing; with seed 1 the four raw rates
(two systems, two tasks) lie within 0.6 standard errors of the truth (with seed 3 one lies 2.2 away), and the
intervals, two standard errors or more either side, contain it whichever stimuli the allocation gave each answer.
"""
import csv
import io
import json
import subprocess
import sys

import pytest
from django.core.management import CommandError, call_command

from studyapp.models import Participant, Study
from tests.conftest import ROOT, delayed, gt, kept_render, prediction, speech

FRAGMENTS = ("1845", "3821", "3838")
TRUE_RATES = {"gan": (0.5, 0.7), "late": (0.2, 0.55)}  # (taken for real, matched chosen)
PARTICIPANTS = 36
COUNTS = ["--training-turing", "1", "--training-match", "1", "--turing", "6", "--match", "4", "--attention", "1"]


def researchers_folder(root):
    """DIR/ground_truth/gruber/F.txt, DIR/gan/gruber/F.txt, DIR/late/gruber/F.txt (gan delayed by 1 s),
    DIR/audio/gruber/F.wav."""
    for fragment in FRAGMENTS:
        for condition, source in (("ground_truth", gt(fragment)), ("gan", prediction(fragment)),
                                  ("audio", speech(fragment))):
            target = root / condition / "gruber" / f"{fragment}{source.suffix}"
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(source.read_bytes())
        delayed(prediction(fragment), root / "late" / "gruber" / f"{fragment}.txt")
    return root


@pytest.fixture
def two_systems():
    with kept_render("end-to-end") as folder:
        source = folder / "source.csv"
        call_command("make_source", str(researchers_folder(folder / "study")), "--out", str(source))
        call_command("render_stimuli", str(source), str(folder / "set"), "--seconds", "1", "--width", "320",
                     "--height", "116", "--stride", "5", "--training", "2", "--attention", "1", "--workers", "2",
                     "--no-webm", verbosity=0)
    return folder / "set" / "manifest.json"


@pytest.mark.renders_set
def test_two_systems_from_folder_to_per_system_rates(live_server, transactional_db, two_systems, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    with pytest.raises(CommandError, match="--turing 21 needs 21 pairs, but the manifest has 20 turing pairs"):
        call_command("create_study", "e2e", str(two_systems), *COUNTS[:4], "--turing", "21")
    manifest = json.loads(two_systems.read_text())
    late = sorted({s["pair"] for s in manifest["stimuli"] if s["task"] == "turing" and not s["training"]
                   and "late" in (s["left"], s["right"])})
    fewer = two_systems.with_name("fewer-late.json")  # the same clips, late's task-1 pairs but one left out
    fewer.write_text(json.dumps({**manifest, "stimuli": [s for s in manifest["stimuli"] if s["pair"] not in late[1:]]}))
    with pytest.raises(CommandError) as refused:
        call_command("create_study", "e2e", str(fewer), *COUNTS)
    assert str(refused.value) == (
        "--turing 6 cannot be split evenly over 2 systems (the counts per system within one of each other; task 1 "
        "pairs: gan 10, late 1): 6 trials need 3 pairs of every system, but late has 1; use --turing 3 or fewer, or "
        "render more windows of late (more fragments, or a shorter --stride)")
    assert not Study.objects.exists()
    call_command("create_study", "e2e", str(two_systems), *COUNTS, "--platform", "mturk")
    study = Study.objects.get(slug="e2e")
    systems = [f"{name}:{turing}:{match}" for name, (turing, match) in TRUE_RATES.items()]
    call_command("simulate_participants", "e2e", "--n", str(PARTICIPANTS), "--concurrency", str(PARTICIPANTS),
                 "--url", live_server.url, "--seed", "1", "--systems", *systems)
    assert Participant.objects.filter(study=study, status="completed").count() == PARTICIPANTS
    for participant in Participant.objects.filter(study=study):
        judged = [t.stimulus.system for t in participant.trials.select_related("stimulus") if t.block == "turing"
                  and t.stimulus.task == "turing"]
        assert sorted(judged) == ["gan"] * 3 + ["late"] * 3  # balanced over the systems by the server

    export = tmp_path / "export"
    call_command("export_responses", "e2e", "--out", str(export / "responses.csv"))
    subprocess.run([sys.executable, "-m", "analysis", str(export / "responses.csv"), "--out", str(tmp_path / "out")],
                   cwd=ROOT, check=True, capture_output=True)
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["systems"] == ["gan", "late"]
    with open(export / "responses.csv", newline="") as handle:
        exported = list(csv.DictReader(handle))
    for task, index in (("turing", 0), ("match", 1)):
        for system, rates in TRUE_RATES.items():
            row, = (r for r in results["rates"] if (r["task"], r["system"], r["speaker"]) == (task, system, None))
            # Every test answer, less those showing a motion met before (the set is small: a few repeat).
            fresh = [r for r in exported if (r["task"], r["system"], r["training"]) == (task, system, "false")
                     and r["motion_seen"] != "true"]
            assert row["n_responses"] == len(fresh) >= 0.85 * PARTICIPANTS * {"turing": 3, "match": 2}[task]
            assert row["ci_low"] <= row["rate"] <= row["ci_high"]
            assert row["ci_low"] <= row["estimate"] <= row["ci_high"]
            assert row["ci_low"] < rates[index] < row["ci_high"], (task, system, row)
    turing, = (c for c in results["comparisons"] if c["task"] == "turing")
    assert (turing["first"], turing["second"]) == ("gan", "late") and turing["difference"] > 0.15
    assert [r["system"] for r in results["ranking"] if r["task"] == "turing"] == ["gan", "late"]
    assert [r["system"] for r in results["side_bias"]] == ["all", "all"]

    call_command("analyze", "e2e", "--out", str(tmp_path / "pooled"), "--pool-systems", stdout=io.StringIO())
    pooled = json.loads((tmp_path / "pooled" / "results.json").read_text())
    overall, = (r for r in pooled["rates"] if (r["task"], r["system"], r["speaker"]) == ("turing", "all", None))
    assert overall["n_responses"] == 2 * PARTICIPANTS * 3 and "turing:all" in pooled["decisions"]
