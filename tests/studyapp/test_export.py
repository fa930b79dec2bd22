import csv
import io
from datetime import timedelta

import pytest
from django.core.management import CommandError, call_command
from django.test import Client
from django.utils import timezone

from analysis import columns
from studyapp.export import PARTICIPANT_COLUMNS, RESPONSE_COLUMNS, participant_rows
from studyapp.models import Trial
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
        generated = {"left": row["right"], "right": row["left"]}[row["target_side"]]
        expected_system = {"turing": generated, "match": row["left"], "attention": ""}[row["task"]]
        assert row["system"] == expected_system and row["system"] != "ground_truth"
    assert {r["training"] for r in rows} == {"true", "false"}
    people = list(csv.DictReader((tmp_path / "participants.csv").read_text().splitlines()))
    assert list(people[0]) == PARTICIPANT_COLUMNS and {p["status"] for p in people} == {"completed"}
    assert "WORKER-SECRET" not in (tmp_path / "participants.csv").read_text()


def test_the_participants_rows_count_everyones_trials_in_two_queries(study, django_assert_num_queries):
    Walker(study, worker="W1").run(attentive)
    partway = Walker(study, worker="W2", assignment="A2")
    partway.answer_first(2)
    declined = Walker(study, worker="W3", assignment="A3")
    declined.enter()
    declined.consent(agree=False)
    with django_assert_num_queries(2):  # the participants, and their trials counted
        rows = list(participant_rows(study))
    total = partway.participant.trials_total
    assert [(r["status"], r["trials"], r["answered"]) for r in rows] == [
        ("completed", total, total), ("started", total, 2), ("declined", 0, 0)]


def test_a_declared_column_the_export_does_not_write_is_one_clear_error(study, tmp_path, monkeypatch):
    Walker(study, worker="W").run(attentive)
    monkeypatch.setattr(columns, "RESPONSE", columns.RESPONSE + (columns.Column("new_column", columns.TEXT),))
    with pytest.raises(ValueError, match=r"no value for new_column"):
        call_command("export_responses", "demo", "--out", str(tmp_path / "responses.csv"))
    assert not (tmp_path / "responses.csv").exists()


def test_it_names_an_unknown_study(db, tmp_path):
    with pytest.raises(CommandError, match="no study named 'nope'"):
        call_command("export_responses", "nope", "--out", str(tmp_path / "r.csv"))


def _rows(path):
    return list(csv.DictReader(path.read_text().splitlines()))


def test_it_exports_what_of_each_clip_was_sent(study, tmp_path):
    Walker(study, worker="WATCHER").run(attentive)
    forger = Walker(study, worker="FORGER", assignment="A2")  # starts and answers, never fetches a clip
    forger.enter()
    forger.consent()
    forger.start()
    trial = forger.participant.current_trial()
    forger.post_json(f"/p/{forger.token}/trial/{trial.index}/start", {})
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    assert forger.answer(trial.index, "A").status_code == 200
    call_command("export_responses", "demo", "--out", str(tmp_path / "responses.csv"))
    rows = _rows(tmp_path / "responses.csv")
    watched = [r for r in rows if r["participant"] != rows[-1]["participant"]]
    assert all(r["media_requested_at"] and int(r["media_bytes"]) > 0 for r in watched)
    assert rows[-1]["media_requested_at"] == "" and rows[-1]["media_bytes"] == "0"
    seen = {(t.participant.pseudonym, t.index): str(t.window_seen).lower()
            for t in Trial.objects.filter(answered_at__isnull=False).select_related("participant")}
    assert {(r["participant"], int(r["trial_index"])): r["window_seen"] for r in rows} == seen
    repeated = {(t.participant.pseudonym, t.index): str(t.motion_seen).lower()
                for t in Trial.objects.filter(answered_at__isnull=False).select_related("participant")}
    assert {(r["participant"], int(r["trial_index"])): r["motion_seen"] for r in rows} == repeated


@pytest.mark.parametrize("agent", ['=HYPERLINK("https://evil.example","x")', "@SUM(1+1)*cmd|' /C calc'!A0",
                                   "+1+1", "-2+3", "\t=1", "\r=1"])
def test_no_cell_is_a_formula_in_either_csv(study, tmp_path, agent, client):
    from django.contrib.auth.models import User

    walker = Walker(study, worker="AGENT")
    walker.client = Client(HTTP_USER_AGENT=agent)
    walker.run(attentive)
    call_command("export_responses", "demo", "--out", str(tmp_path / "responses.csv"))
    client.force_login(User.objects.create_user("experimenter", is_staff=True))
    downloaded = client.get("/dashboard/demo/participants.csv").content.decode()
    with open(tmp_path / "participants.csv", newline="") as handle:
        written = handle.read()
    for text in (written, downloaded):
        row = next(csv.DictReader(io.StringIO(text, newline="")))
        assert row["user_agent"] == "'" + agent  # as OWASP advises; read back unchanged by the analysis
        for cell in row.values():
            assert not cell.startswith(("=", "+", "-", "@", "\t", "\r")), cell
