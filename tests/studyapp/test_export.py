import csv

import pytest
from django.core.management import CommandError, call_command

from studyapp.export import PARTICIPANT_COLUMNS, RESPONSE_COLUMNS
from tests.studyapp.conftest import Walker, attentive


def test_it_exports_one_row_per_answered_trial_with_pseudonymous_ids(study, tmp_path, capsys):
    Walker(study, worker="WORKER-SECRET-1").run(attentive)
    Walker(study, worker="WORKER-SECRET-2", assignment="A2").run(attentive)
    call_command("export_responses", "demo", "--out", str(tmp_path / "responses.csv"))
    assert "14 responses" in capsys.readouterr().out
    text = (tmp_path / "responses.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    assert list(rows[0]) == RESPONSE_COLUMNS and len(rows) == 14
    assert "WORKER-SECRET" not in text
    assert len({r["participant"] for r in rows}) == 2 and all(len(r["participant"]) == 16 for r in rows)
    for row in rows:
        expected = row["chosen_side"] == row["target_side"]
        assert row["chose_target"] == str(expected).lower()
        assert row["task"] in ("turing", "match", "attention") and row["interrupted"] == "false"
    assert {r["training"] for r in rows} == {"true", "false"}
    people = list(csv.DictReader((tmp_path / "participants.csv").read_text().splitlines()))
    assert list(people[0]) == PARTICIPANT_COLUMNS and {p["status"] for p in people} == {"completed"}
    assert "WORKER-SECRET" not in (tmp_path / "participants.csv").read_text()


def test_it_names_an_unknown_study(db, tmp_path):
    with pytest.raises(CommandError, match="no study named 'nope'"):
        call_command("export_responses", "nope", "--out", str(tmp_path / "r.csv"))
