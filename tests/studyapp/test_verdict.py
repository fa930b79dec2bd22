"""The console's "Analyse": the current export analysed as ``python -m analysis`` analyses it."""
import json
from datetime import timedelta

import pytest
from django.contrib.auth.models import User
from django.db.models import F
from django.db.models.functions import Coalesce

from analysis.__main__ import main as analysis_main
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import Walker, attentive


@pytest.fixture
def experimenter(db, client, settings, tmp_path):
    settings.ANALYSIS_ROOT = tmp_path / "analyses"
    client.force_login(User.objects.create_user("experimenter", password="pw", is_staff=True))
    return client


def walked(study, n):
    """``n`` attentive participants who answer 2 s after each clip (the test client answers at once: a speeder)."""
    for k in range(n):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    Trial.objects.filter(answered_at__isnull=False).update(
        answered_at=Coalesce(F("ended_at"), F("started_at")) + timedelta(seconds=2))


def test_analyse_shows_the_verdict_the_analysis_command_gives_on_the_same_export(study, experimenter, tmp_path):
    walked(study, 4)
    Walker(study, worker="W9", assignment="A9").run(attentive)
    Participant.objects.filter(worker_id="W9").update(is_test=True)
    response = experimenter.post("/dashboard/demo/analyse")
    assert response.status_code == 302 and response.url == "/dashboard/demo/verdict/"
    page = experimenter.get("/dashboard/demo/verdict/").content.decode()
    assert "4</strong> of 4 participants" in page
    assert "test trials analysed at" not in page  # said once, by the summary above the decisions
    folder = next((tmp_path / "analyses" / "demo").iterdir())
    ours = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    assert analysis_main([str(folder / "responses.csv"), "--out", str(tmp_path / "by-hand")]) == 0
    theirs = json.loads((tmp_path / "by-hand" / "results.json").read_text(encoding="utf-8"))
    for key in ("exclusions", "tests", "rates", "decisions", "participant_flow"):
        assert ours[key] == theirs[key], key
    assert ours["exclusions"]["participants"] == 4  # the test run is not in the export
    kept = ours["exclusions"]["kept"]
    assert f"<strong id=\"used-trials\">{kept}</strong> of {ours['exclusions']['responses']} responses" in page
    for decision in ours["decisions"].values():
        assert decision["outcome"] in page
    report = experimenter.get("/dashboard/demo/verdict/report.html")
    assert report["Content-Type"].startswith("text/html") and b"rates.svg" in b"".join(report.streaming_content)
    assert report["X-Frame-Options"] == "SAMEORIGIN"  # shown in the verdict page's frame, and no other site's
    assert experimenter.get("/dashboard/demo/verdict/rates.svg")["Content-Type"] == "image/svg+xml"
    assert experimenter.get("/dashboard/demo/verdict/..%2Fsettings.py").status_code == 404
    assert experimenter.get("/dashboard/demo/verdict/console.json").status_code == 404


def test_a_study_with_nothing_to_analyse_says_why(study, experimenter):
    response = experimenter.post("/dashboard/demo/analyse", follow=True)
    assert "Nothing analysed: " in response.content.decode() and "Not analysed yet." in response.content.decode()


def test_analyse_needs_staff_and_a_post(study, client, experimenter):
    assert experimenter.get("/dashboard/demo/analyse").status_code == 405
    client.logout()
    assert client.post("/dashboard/demo/analyse").status_code == 302
