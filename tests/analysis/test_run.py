"""analysis.run: an export's folder to a report, the exclusion rules from study.json or the options, written at once."""
import json
import math
from datetime import UTC, datetime

import pytest

from analysis import report
from analysis.data import DEFAULT_MAX_HIDDEN_MS, DEFAULT_MIN_MEDIAN_RESPONSE_MS, AnalysisError
from analysis.run import run
from analysis.settings import DEFAULT, GIVEN, RECORDED
from analysis.simulate import simulate

FILES = {"report.html", "report.md", "results.json", *report.FIGURES}


@pytest.fixture
def export(tmp_path):
    """An export's folder: responses.csv of 30 participants (some always on the left) and a study.json."""
    folder = tmp_path / "export"
    folder.mkdir()
    simulate(30, 10, 0.5, 0.7, 0.3, 0.3, inattentive=0.2, seed=4).to_csv(folder / "responses.csv", index=False)
    (folder / "study.json").write_text(json.dumps({"study": "demo", "equivalence_margin": 0.1}))
    return folder


def _declare(export, **rules):
    study = json.loads((export / "study.json").read_text())
    (export / "study.json").write_text(json.dumps(study | rules))


def test_it_analyses_an_export_folder_and_says_how_many_it_used_and_when(export, tmp_path):
    when = datetime(2026, 5, 1, 12, 30, tzinfo=UTC)
    results = run(export, tmp_path / "out", now=when)
    assert set(p.name for p in (tmp_path / "out").iterdir()) == FILES
    assert results.analysed_at == "2026-05-01T12:30:00+00:00"
    assert 0 < results.participants_analysed < 30 and results.trials_analysed > 10 * results.participants_analysed
    written = json.loads((tmp_path / "out" / "results.json").read_text())
    assert (written["participants_analysed"], written["trials_analysed"], written["analysed_at"]) == \
        (results.participants_analysed, results.trials_analysed, "2026-05-01T12:30:00+00:00")
    assert (f"{results.participants_analysed} participants' {results.trials_analysed} test trials analysed at "
            "2026-05-01T12:30:00+00:00") in (tmp_path / "out" / "report.md").read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".partial")]
    assert (tmp_path / "out").stat().st_mode & 0o005 == 0o005  # a web server may read and list it


def test_the_validity_rules_come_from_study_json_unless_an_option_gives_them(export, tmp_path):
    _declare(export, max_side_share=0.8, max_hidden_ms=None, min_median_response_ms=150)
    results = run(export, tmp_path / "out", min_median_response_ms=0)
    rules, sources = results.settings.rules, results.settings.rule_sources
    assert (rules.max_side_share, rules.max_hidden_ms, rules.min_median_response_ms) == (0.8, None, 0)
    assert sources == {"max_side_share": RECORDED, "min_median_response_ms": GIVEN, "max_hidden_ms": RECORDED}
    text = (tmp_path / "out" / "report.md").read_text()
    assert "one side in ≥ 80% of their test trials" in text
    assert "one side (max_side_share): recorded with the study (study.json)" in text
    assert "median response time (min_median_response_ms): given as an option" in text
    defaults = run(export / "responses.csv", tmp_path / "again", study_file=tmp_path / "none.json",
                   max_hidden_ms=math.inf)
    assert defaults.settings.rules.max_hidden_ms is None and defaults.settings.rule_sources["max_hidden_ms"] == GIVEN
    assert defaults.settings.rules.min_median_response_ms == DEFAULT_MIN_MEDIAN_RESPONSE_MS
    assert defaults.settings.rule_sources["min_median_response_ms"] == DEFAULT


def test_keep_uninformative_declared_by_the_study_leaves_out_both_validity_rules(export, tmp_path):
    strict = run(export, tmp_path / "strict")
    _declare(export, keep_uninformative=True)
    kept = run(export, tmp_path / "kept")
    assert strict.settings.rules.max_side_share is not None and strict.settings.rules.max_hidden_ms == \
        DEFAULT_MAX_HIDDEN_MS
    assert kept.settings.rules.max_side_share is None and kept.settings.rules.min_median_response_ms is None
    assert kept.settings.rule_sources["max_side_share"] == f"not applied: keep_uninformative {RECORDED}"
    assert kept.exclusions.one_sided_participants == 0 < strict.exclusions.one_sided_participants
    assert kept.participants_analysed > strict.participants_analysed


@pytest.mark.parametrize("rule, value, words", [
    ("max_side_share", 0.4, "max_side_share must be a share above 0.5 and at most 1, or null, not 0.4"),
    ("min_median_response_ms", "fast", "min_median_response_ms must be a number of ms, at least 0, or null"),
    ("keep_uninformative", "yes", "keep_uninformative must be true or false, not 'yes'"),
])
def test_a_bad_rule_in_study_json_is_one_error_naming_it_and_writes_nothing(export, tmp_path, rule, value, words):
    _declare(export, **{rule: value})
    with pytest.raises(AnalysisError, match=words):
        run(export, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_failure_while_writing_leaves_nothing_half_written(export, tmp_path, monkeypatch):
    out = export  # the export's own folder, as manage.py analyze uses it: its files stay as they were
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def refuse(*args):
        raise OSError("disk full")

    monkeypatch.setattr(report.Path, "write_bytes", lambda self, data: refuse() if self.name == "stimuli.svg"
                        else self.write_text(data.decode("utf-8")))
    with pytest.raises(OSError, match="disk full"):
        run(export, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".partial")]
    with pytest.raises(OSError):
        run(export, tmp_path / "fresh")
    assert not (tmp_path / "fresh").exists()
    monkeypatch.undo()
    run(export, out)
    assert FILES | set(before) == {p.name for p in out.iterdir()}


def test_an_unknown_option_or_a_missing_export_is_named(export, tmp_path):
    with pytest.raises(TypeError, match="unknown exclusion option"):
        run(export, tmp_path / "out", max_side_shares=0.8)
    with pytest.raises(AnalysisError, match="nowhere: no such file"):
        run(tmp_path / "nowhere", tmp_path / "out")
