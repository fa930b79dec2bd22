"""Platform actions from the console, against botocore's Stubber: described first, done once confirmed."""
import pytest
from botocore.stub import ANY
from django.contrib.admin.models import LogEntry
from django.contrib.auth.models import User

from studyapp.models import Hit, Participant, Study
from tests.studyapp.conftest import Walker, attentive
from tests.studyapp.test_mturk import stubbed  # noqa: F401 - the fixture, used by name

URL = "https://study.example.org/s/demo/"


@pytest.fixture
def experimenter(db, client):
    client.force_login(User.objects.create_user("experimenter", password="pw", is_staff=True))
    return client


def test_a_hit_is_described_then_created_in_the_sandbox_and_who_did_it_is_kept(study, experimenter,
                                                                               stubbed):  # noqa: F811
    stubber, calls = stubbed
    asked = {"action": "create_hit", "url": URL, "reward": "3.00", "assignments": "10"}
    page = experimenter.post("/dashboard/demo/platform/action", asked).content.decode()
    assert "Create a HIT on the sandbox (no money): 10 assignments at $3.00 ($30.00 before MTurk&#x27;s fees)" in page
    assert not calls and not Hit.objects.exists()  # described, nothing done
    stubber.add_response("create_qualification_type", {"QualificationType": {"QualificationTypeId": "QTOOK"}},
                         {"Name": "Took study demo", "Keywords": ANY, "QualificationTypeStatus": "Active",
                          "Description": ANY})
    stubber.add_response("create_hit", {"HIT": {"HITId": "HIT1", "HITTypeId": "T1"}},
                         {"Title": ANY, "Description": ANY, "Keywords": ANY, "Reward": "3.00", "MaxAssignments": 10,
                          "AssignmentDurationInSeconds": 3600, "LifetimeInSeconds": ANY,
                          "AutoApprovalDelayInSeconds": ANY, "Question": ANY, "QualificationRequirements": ANY,
                          "UniqueRequestToken": "demo-sandbox-1"})
    response = experimenter.post("/dashboard/demo/platform/action", {**asked, "live": "no", "confirm": "yes"},
                                 follow=True)
    assert "Created sandbox HIT HIT1: 10 assignments at $3.00." in response.content.decode()
    assert calls == [False] and Hit.objects.get().hit_id == "HIT1"
    entry = LogEntry.objects.get()
    assert entry.user.username == "experimenter" and entry.change_message.startswith("Created sandbox HIT HIT1")


def test_a_live_action_needs_its_own_confirmation(study, experimenter, stubbed):  # noqa: F811
    stubber, calls = stubbed
    asked = {"action": "approve", "live": "yes", "confirm": "yes"}
    page = experimenter.post("/dashboard/demo/platform/action", asked).content.decode()
    assert "LIVE marketplace (real workers, real money)" in page and 'name="confirm_live"' in page
    assert not calls
    experimenter.post("/dashboard/demo/platform/action", {**asked, "confirm_live": "yes"})
    assert calls == [True]  # approved none: nobody finished


def test_reconcile_approve_and_bonus_from_the_console(study, experimenter, stubbed):  # noqa: F811
    stubber, _ = stubbed
    Hit.objects.create(study=study, hit_id="H1", url=URL, reward="3.00", assignments=10, qualification_type_id="Q")
    walker = Walker(study)
    walker.run(attentive)
    stubber.add_response("list_assignments_for_hit", {"Assignments": [
        {"AssignmentId": "A1", "WorkerId": "W1", "HITId": "H1", "AssignmentStatus": "Submitted"}]},
        {"HITId": "H1", "MaxResults": 100, "AssignmentStatuses": ANY})
    stubber.add_response("associate_qualification_with_worker", {},
                         {"QualificationTypeId": "Q", "WorkerId": "W1", "IntegerValue": 1, "SendNotification": False})
    done = experimenter.post("/dashboard/demo/platform/action", {"action": "reconcile", "confirm": "yes"},
                             follow=True).content.decode()
    assert "1 assignments at MTurk; 1 marked submitted; 1 workers qualified; 0 disagreements" in done
    assert walker.participant.status == "submitted"
    stubber.add_response("approve_assignment", {}, {"AssignmentId": "A1", "RequesterFeedback": ANY})
    described = experimenter.post("/dashboard/demo/platform/action", {"action": "approve"}).content.decode()
    assert "the 1 participants who answered every trial" in described
    done = experimenter.post("/dashboard/demo/platform/action", {"action": "approve", "confirm": "yes"},
                             follow=True).content.decode()
    assert "Approved 1 assignments; 0 were already approved." in done
    stubber.add_response("send_bonus", {}, {"WorkerId": "W1", "BonusAmount": "0.50", "AssignmentId": "A1",
                                            "Reason": "thanks", "UniqueRequestToken": ANY})
    bonus = {"action": "bonus", "worker": "W1", "amount": "0.50", "reason": "thanks"}
    assert "Pay worker W1 a $0.50 bonus" in experimenter.post("/dashboard/demo/platform/action", bonus).content.decode()
    done = experimenter.post("/dashboard/demo/platform/action", {**bonus, "confirm": "yes"}, follow=True)
    assert "Sent a $0.50 bonus to worker W1." in done.content.decode()
    assert [e.change_message.split(";")[0].split(":")[0] for e in LogEntry.objects.order_by("pk")] == [
        "1 assignments at MTurk", "Approved 1 assignments", "Sent a $0.50 bonus to worker W1."]


@pytest.mark.parametrize("asked, why", [
    ({"action": "create_hit", "url": "http://study.example.org/s/demo/", "reward": "3.00", "assignments": "5"},
     "MTurk needs an HTTPS ExternalURL"),
    ({"action": "create_hit", "url": URL, "reward": "3", "assignments": "5"}, "the reward must look like 3.00"),
    ({"action": "bonus", "worker": "NOBODY", "amount": "0.50", "reason": "x"},
     "no MTurk participant &#x27;NOBODY&#x27;"),
    ({"action": "bonus", "worker": "W1", "amount": "0.50", "reason": ""}, "a bonus needs a reason"),
    ({"action": "delete_everything"}, "the action must be one of"),
])
def test_bad_requests_are_refused_naming_what_is_wrong(study, experimenter, stubbed, asked, why):  # noqa: F811
    _, calls = stubbed
    page = experimenter.post("/dashboard/demo/platform/action", {**asked, "confirm": "yes"}, follow=True)
    assert f"Not done: {why}" in page.content.decode() and not calls


def test_prolific_shows_the_url_to_paste_and_the_completion_codes(study, experimenter):
    Study.objects.filter(pk=study.pk).update(platform="prolific", prolific_screened_out_code="SCREEN1")
    page = experimenter.get("/dashboard/demo/platform/").content.decode()
    assert ("/s/demo/?PROLIFIC_PID={{%PROLIFIC_PID%}}&amp;STUDY_ID={{%STUDY_ID%}}&amp;SESSION_ID={{%SESSION_ID%}}"
            in page)
    assert Study.objects.get().completion_code in page and "SCREEN1" in page
    assert Participant.objects.count() == 0
