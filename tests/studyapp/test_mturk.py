"""MTurk commands against botocore's Stubber: every request is checked, nothing reaches the network."""
import boto3
import pytest
from botocore.stub import ANY, Stubber
from django.core.management import CommandError, call_command

from studyapp import mturk
from studyapp.models import Hit, Participant
from tests.studyapp.conftest import Walker, attentive


@pytest.fixture
def stubbed(monkeypatch):
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", "testing")
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", "testing")
    client = boto3.client("mturk", region_name="us-east-1", endpoint_url=mturk.SANDBOX_ENDPOINT)
    stubber = Stubber(client)
    calls = []

    def factory(live=False):
        calls.append(live)
        return client

    monkeypatch.setattr(mturk, "client", factory)
    with stubber:
        yield stubber, calls
    stubber.assert_no_pending_responses()


def test_it_creates_a_sandbox_hit_with_an_external_question_and_qualifications(study, stubbed, capsys):
    stubber, calls = stubbed
    stubber.add_response("create_qualification_type", {"QualificationType": {"QualificationTypeId": "QTOOK"}},
                         {"Name": "Took study demo", "Keywords": ANY, "QualificationTypeStatus": "Active",
                          "Description": ANY})
    expected = {
        "Title": study.title, "Description": study.description, "Keywords": ANY, "Reward": "3.00",
        "MaxAssignments": 100, "AssignmentDurationInSeconds": 3600, "LifetimeInSeconds": 7 * 86400,
        "AutoApprovalDelayInSeconds": ANY, "UniqueRequestToken": "demo-sandbox-1",
        "Question": ('<ExternalQuestion xmlns="http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/'
                     '2006-07-14/ExternalQuestion.xsd"><ExternalURL>https://study.example.org/s/demo/</ExternalURL>'
                     '<FrameHeight>900</FrameHeight></ExternalQuestion>'),
        "QualificationRequirements": [
            {"QualificationTypeId": "00000000000000000071", "Comparator": "In", "LocaleValues": [{"Country": "US"}],
             "ActionsGuarded": "DiscoverPreviewAndAccept"},
            {"QualificationTypeId": "000000000000000000L0", "Comparator": "GreaterThanOrEqualTo",
             "IntegerValues": [95], "ActionsGuarded": "DiscoverPreviewAndAccept"},
            {"QualificationTypeId": "QTOOK", "Comparator": "DoesNotExist",
             "ActionsGuarded": "DiscoverPreviewAndAccept"}],
    }
    stubber.add_response("create_hit", {"HIT": {"HITId": "HIT1", "HITTypeId": "T1"}}, expected)
    call_command("mturk_create_hit", "demo", "--url", "https://study.example.org/s/demo/")
    assert "created sandbox HIT HIT1" in capsys.readouterr().out
    assert calls == [False]
    hit = Hit.objects.get()
    assert hit.hit_id == "HIT1" and not hit.live and hit.qualification_type_id == "QTOOK"


def test_it_refuses_a_plain_http_url(study, stubbed):
    stubber, _ = stubbed
    stubber.add_response("create_qualification_type", {"QualificationType": {"QualificationTypeId": "Q"}})
    with pytest.raises(CommandError, match="HTTPS"):
        call_command("mturk_create_hit", "demo", "--url", "http://study.example.org/s/demo/")


def hit(study):
    return Hit.objects.create(study=study, hit_id="HIT1", url="https://x/s/demo/", reward="3.00", assignments=10,
                              qualification_type_id="QTOOK")


def assignment(worker, assignment_id):
    return {"AssignmentId": assignment_id, "WorkerId": worker, "HITId": "HIT1", "AssignmentStatus": "Submitted"}


def test_reconcile_pages_through_assignments_marks_submitted_and_qualifies(study, stubbed, capsys):
    stubber, _ = stubbed
    hit(study)
    Walker(study, worker="W1", assignment="A1").run(attentive)
    Walker(study, worker="W2", assignment="A2").run(attentive)
    statuses = ["Submitted", "Approved", "Rejected"]
    stubber.add_response("list_assignments_for_hit", {"Assignments": [assignment("W1", "A1")], "NextToken": "n2"},
                         {"HITId": "HIT1", "MaxResults": 100, "AssignmentStatuses": statuses})
    stubber.add_response("list_assignments_for_hit", {"Assignments": [assignment("W-stranger", "A9")]},
                         {"HITId": "HIT1", "MaxResults": 100, "AssignmentStatuses": statuses, "NextToken": "n2"})
    for worker in ("W1", "W2"):
        stubber.add_response("associate_qualification_with_worker", {},
                             {"QualificationTypeId": "QTOOK", "WorkerId": worker, "IntegerValue": 1,
                              "SendNotification": False})
    call_command("mturk_reconcile", "demo")
    out = capsys.readouterr().out
    assert "2 assignments at MTurk; 1 marked submitted; 2 workers qualified" in out
    assert "assignment A9 was submitted but never started here" in out
    assert "assignment A2 completed here but is not submitted at MTurk" in out
    assert Participant.objects.get(worker_id="W1").status == "submitted"


def test_approve_treats_an_already_approved_assignment_as_done(study, stubbed, capsys):
    stubber, _ = stubbed
    Walker(study, worker="W1", assignment="A1").run(attentive)
    Walker(study, worker="W2", assignment="A2").run(attentive)
    stubber.add_response("approve_assignment", {}, {"AssignmentId": "A1", "RequesterFeedback": ANY})
    stubber.add_client_error("approve_assignment", service_error_code="RequestError",
                             service_message="This operation can be called with a status of: Submitted. "
                                             "This assignment has a status of: Approved (only status Submitted).",
                             expected_params={"AssignmentId": "A2", "RequesterFeedback": ANY})
    call_command("mturk_approve", "demo")
    assert "approved 1 assignments; 1 were already approved" in capsys.readouterr().out


def test_flagged_participants_are_not_approved(study, stubbed, capsys):
    Walker(study, worker="W1", assignment="A1").run(attentive)
    Participant.objects.update(status="flagged")
    call_command("mturk_approve", "demo")
    assert "approved 0 assignments" in capsys.readouterr().out


def test_reject_sends_the_reason(study, stubbed):
    stubber, _ = stubbed
    Walker(study, worker="W1", assignment="A1").run(attentive)
    stubber.add_response("reject_assignment", {}, {"AssignmentId": "A1", "RequesterFeedback": "Failed checks."})
    call_command("mturk_reject", "demo", "--worker", "W1", "--reason", "Failed checks.")


def test_a_bonus_carries_an_idempotency_token_that_repeats(study, stubbed):
    stubber, _ = stubbed
    Walker(study, worker="W1", assignment="A1").run(attentive)
    tokens = []
    for _ in range(2):
        stubber.add_response("send_bonus", {}, {"WorkerId": "W1", "BonusAmount": "0.50", "AssignmentId": "A1",
                                                "Reason": "Thanks", "UniqueRequestToken": ANY})
    participant = Participant.objects.get(worker_id="W1")
    for _ in range(2):
        tokens.append(mturk.bonus(mturk.client(), participant, "0.50", "Thanks"))
    assert tokens[0] == tokens[1] and len(tokens[0]) == 64


def test_bonus_checks_the_amount_and_the_worker(study, stubbed):
    with pytest.raises(CommandError, match="--amount must look like 0.50"):
        call_command("mturk_bonus", "demo", "--worker", "W1", "--amount", "1", "--reason", "r")
    with pytest.raises(CommandError, match="no MTurk participant 'W404'"):
        call_command("mturk_bonus", "demo", "--worker", "W404", "--amount", "1.00", "--reason", "r")


def test_live_is_only_used_when_asked(study, stubbed):
    stubber, calls = stubbed
    call_command("mturk_approve", "demo", "--live")
    assert calls == [True]
