import json

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from analysis.run import run
from tests.studyapp.conftest import Walker, attentive

# The test client answers the instant a clip ends, which the response-time rule rightly takes for a speeder.
INSTANT = ("--min-median-response-ms", "0")


def test_it_exports_and_analyses_a_study(study, tmp_path, capsys):
    for k in range(4):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    call_command("analyze", "demo", "--out", str(tmp_path / "analysis"), "--margin-note", "fixed before the pilot",
                 *INSTANT)
    out = capsys.readouterr().out
    assert "report:" in out and "turing: " in out and "match: " in out
    results = json.loads((tmp_path / "analysis" / "results.json").read_text(encoding="utf-8"))
    assert results["exclusions"]["responses"] == 28 and results["tests"]
    assert results["margin_justification"] == "fixed before the pilot"
    assert results["participant_flow"]["recruited"] == 4  # participants.csv, exported beside the responses
    assert (tmp_path / "analysis" / "responses.csv").is_file()


def test_a_study_with_nothing_to_analyse_is_a_command_error(study, tmp_path):
    with pytest.raises(CommandError):
        call_command("analyze", "demo", "--out", str(tmp_path / "analysis"), *INSTANT)


def test_the_margin_recorded_with_the_study_reaches_the_report(study, tmp_path):
    study.equivalence_margin, study.margin_justification = 0.08, "±8 pp, fixed before data collection (pilot SD)"
    study.save()
    for k in range(4):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    call_command("analyze", "demo", "--out", str(tmp_path / "analysis"), *INSTANT)
    recorded = json.loads((tmp_path / "analysis" / "study.json").read_text(encoding="utf-8"))
    assert recorded["equivalence_margin"] == 0.08 and recorded["study"] == "demo"
    assert set(recorded) == {"study", "equivalence_margin", "margin_justification", "study_created_at",
                            "max_side_share", "min_median_response_ms", "max_hidden_ms", "keep_uninformative"}  # as
    # analysis/settings.py documents the file
    results = json.loads((tmp_path / "analysis" / "results.json").read_text(encoding="utf-8"))
    assert results["margin_justification"] == "±8 pp, fixed before data collection (pilot SD)"
    assert "±8 pp, fixed before data collection" in (tmp_path / "analysis" / "report.md").read_text(encoding="utf-8")


def test_it_takes_the_exclusion_options(study, tmp_path):
    for k in range(3):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    call_command("analyze", "demo", "--out", str(tmp_path / "a"), "--keep-unfetched", "--include-incomplete", *INSTANT)
    text = (tmp_path / "a" / "report.md").read_text(encoding="utf-8")
    assert "kept (--keep-unfetched)" in text and "not applied (--include-incomplete)" in text
    call_command("analyze", "demo", "--out", str(tmp_path / "b"), *INSTANT)
    results = json.loads((tmp_path / "b" / "results.json").read_text(encoding="utf-8"))
    assert results["exclusions"]["incomplete_participants"] == 0  # every walker completed: participants.csv says so
    assert "from participants.csv" in results["exclusions"]["completion"]


def test_the_validity_rules_declared_with_the_study_reach_the_analysis(study, tmp_path):
    study.max_side_share, study.max_hidden_ms = 0.8, None
    study.save()
    for k in range(4):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    call_command("analyze", "demo", "--out", str(tmp_path / "analysis"), *INSTANT)
    results = json.loads((tmp_path / "analysis" / "results.json").read_text(encoding="utf-8"))
    rules = results["validity_rules"]
    assert rules["max_side_share"] == 0.8 and rules["max_hidden_ms"] is None
    recorded = "recorded with the study (study.json)"
    assert rules["sources"]["max_side_share"] == rules["sources"]["max_hidden_ms"] == recorded
    assert rules["sources"]["min_median_response_ms"] == "given as an option"


def test_test_runs_in_an_export_that_asked_for_them_are_never_analysed(study, tmp_path):
    for k in range(4):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    for k in range(2):
        walker = Walker(study, worker=f"T{k}", assignment=f"TA{k}")
        walker.run(attentive)
        type(walker.participant).objects.filter(pk=walker.participant.pk).update(is_test=True)
    results = {}
    for name, include_test in (("real", False), ("with-tests", True)):
        out = tmp_path / name
        call_command("export_responses", "demo", "--out", str(out / "responses.csv"),
                     *(["--include-test"] if include_test else []))
        results[name] = run(out, out, min_median_response_ms=0, now=study.created_at).to_dict()
    real, with_tests = results["real"], results["with-tests"]
    assert with_tests["exclusions"]["test_runs"] == 2 and real["exclusions"]["test_runs"] == 0
    assert with_tests["exclusions"]["test_run_responses"] > 0
    for key in ("tests", "rates", "decisions", "participant_flow"):
        assert with_tests[key] == real[key]
    others = [{k: v for k, v in r["exclusions"].items() if not k.startswith("test_run")} for r in (real, with_tests)]
    assert others[0] == others[1]
    assert "test runs (previews, participants marked as tests), never analysed: 2" in (
        tmp_path / "with-tests" / "report.md").read_text(encoding="utf-8")
