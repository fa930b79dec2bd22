"""Simulated participants over real HTTP (python -m loadtest): against the live server with faults, and a gunicorn
killed mid-study."""
import os
import threading
import time

import pytest
from django.db import connection

from loadtest.cli import main
from loadtest.client import Tally
from loadtest.oracle import oracle
from loadtest.participants import SimulatedParticipant
from loadtest.report import Report
from loadtest.server import Gunicorn, free_port
from studyapp.importing import import_study
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import COUNTS

pytestmark = pytest.mark.servers


@pytest.fixture
def live_study(transactional_db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    return import_study("load", tiny_manifest, COUNTS, platform="mturk")


def test_participants_with_faults_complete_with_one_answer_per_trial(live_server, live_study, tmp_path, capsys):
    assert main(["load", "--n", "6", "--concurrency", "6", "--faults", "--seed", "4", "--url", live_server.url,
                 "--turing-rate", "0.3", "--match-rate", "0.9", "--report", str(tmp_path / "report.json")]) == 0
    assert "participants: 6 simulated, 6 reached the final page, 6 completed" in capsys.readouterr().out
    report = Report.read(tmp_path / "report.json")
    assert report.reached_final_page == 6 and report.completed == 6 and report.rows == 6
    assert report.exactly_one_answer == 6
    assert report.server_errors == 0 and report.latencies["answer"].requests > 0
    trials = Trial.objects.filter(participant__study=live_study)
    assert trials.count() == 6 * 7 and trials.filter(answered_at__isnull=True).count() == 0
    assert Participant.objects.filter(study=live_study, attention_failures=0).count() == 6


def _server_env(settings, media_root):
    """The environment for a gunicorn serving the test database and media, signing tokens as this process does."""
    db = connection.settings_dict
    env = {**os.environ, "DEBUG": "1", "SECRET_KEY": settings.SECRET_KEY, "MEDIA_ROOT": str(media_root),
           "DB_CONN_MAX_AGE": "0"}
    env.pop("DATABASE_URL", None)
    if connection.vendor == "sqlite":
        env["SQLITE_PATH"] = str(db["NAME"])
    else:
        env["DATABASE_URL"] = f"postgres://{db['USER']}:{db['PASSWORD'] or ''}@{db['HOST']}:{db['PORT']}/{db['NAME']}"
    return env


def test_a_server_killed_mid_study_loses_no_acknowledged_answer(live_study, settings, tmp_path):
    port, env = free_port(), _server_env(settings, settings.MEDIA_ROOT)
    server = Gunicorn(env, port, tmp_path / "gunicorn.log", workers=2).start()
    tally, choose = Tally(), oracle({"turing": 0.5, "match": 0.5})
    people = [SimulatedParticipant(f"http://127.0.0.1:{port}", "load", f"KILL-{k}", choose, tally, seed=k)
              for k in range(8)]

    def run(person):
        try:
            person.run()
        except Exception as error:  # noqa: BLE001 - reported by the assertion below
            tally.failures.append(repr(error))
        finally:
            connection.close()

    threads = [threading.Thread(target=run, args=(person,)) for person in people]
    try:
        for thread in threads:
            thread.start()
        while len(tally.acknowledged) < 12:
            time.sleep(0.05)
        server.kill()
        acknowledged_before = len(tally.acknowledged)
        time.sleep(1.0)
        server.start()
        for thread in threads:
            thread.join(timeout=120)
    finally:
        server.kill()
    assert not tally.failures
    assert acknowledged_before < 8 * 7 and tally.statuses["unreachable"] > 0  # killed mid-study, and noticed
    assert tally.reached_final_page == 8 and len(tally.acknowledged) == 8 * 7
    for token, index, choice in tally.acknowledged:
        stored = Participant.from_token(token).trials.get(index=index)
        assert stored.chosen_side == ("left" if choice == "A" else "right")
    assert Participant.objects.filter(study=live_study, status="completed").count() == 8
    assert not Trial.objects.filter(participant__study=live_study, answered_at__isnull=True).exists()
