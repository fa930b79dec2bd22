"""MTurk commands against botocore's Stubber: every request is checked, nothing reaches the network."""
from datetime import timedelta

import boto3
import pytest
from botocore.stub import ANY, Stubber
from django.core.management import CommandError, call_command
from django.utils import timezone

from studyapp import mturk
from studyapp.models import Hit, Identity, Participant, Trial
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
        "Title": study.title, "Description": study.summary(), "Keywords": ANY, "Reward": "3.00",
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
    """The HIT the Walker's entries name, as mturk_create_hit records it."""
    return Hit.objects.create(study=study, hit_id="H1", url="https://x/s/demo/", reward="3.00", assignments=10,
                              qualification_type_id="QTOOK")


def assignment(worker, assignment_id):
    return {"AssignmentId": assignment_id, "WorkerId": worker, "HITId": "H1", "AssignmentStatus": "Submitted"}


def test_reconcile_pages_through_assignments_marks_submitted_and_qualifies(study, stubbed, capsys):
    stubber, _ = stubbed
    hit(study)
    Walker(study, worker="W1", assignment="A1").run(attentive)
    Walker(study, worker="W2", assignment="A2").run(attentive)
    statuses = ["Submitted", "Approved", "Rejected"]
    stubber.add_response("list_assignments_for_hit", {"Assignments": [assignment("W1", "A1")], "NextToken": "n2"},
                         {"HITId": "H1", "MaxResults": 100, "AssignmentStatuses": statuses})
    stubber.add_response("list_assignments_for_hit", {"Assignments": [assignment("W-stranger", "A9")]},
                         {"HITId": "H1", "MaxResults": 100, "AssignmentStatuses": statuses, "NextToken": "n2"})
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


# Identity and platforms

def test_knowing_a_worker_id_does_not_take_over_their_session(study):
    victim = Walker(study, worker="VICTIM", assignment="A-REAL")
    victim.enter()
    victim.consent()
    victim.start()
    before = list(Trial.objects.filter(participant__worker_id="VICTIM").values_list("started_at", "answered_at"))
    attacker = Walker(study, worker="VICTIM", assignment="anything")
    page = attacker.enter()
    assert page.status_code == 409 and b"already taken part" in page.content
    assert attacker.post(f"/s/{study.slug}/", {**attacker.params, "consent": "yes"}).status_code == 409
    assert list(Trial.objects.filter(participant__worker_id="VICTIM").values_list(
        "started_at", "answered_at")) == before
    assert Participant.objects.get(worker_id="VICTIM").assignment_id == "A-REAL"


def test_a_decline_from_another_session_never_locks_the_worker_out(study):
    Walker(study, worker="VICTIM", assignment="forged").consent(agree=False)
    assert Participant.objects.get(worker_id="VICTIM").status == Participant.DECLINED
    real = Walker(study, worker="VICTIM", assignment="A-REAL")
    assert real.enter().status_code == 200  # the consent form, not "you have taken part"
    real.consent()
    participant = real.participant
    assert participant.status == Participant.CONSENTED and participant.assignment_id == "A-REAL"
    assert participant.trials_total == 7 and Participant.objects.filter(worker_id="VICTIM").count() == 1


def test_a_prolific_worker_resumes_only_with_their_session(study):
    study.platform = "prolific"
    study.save()
    walker = Walker(study, worker="P1", platform="prolific")
    walker.enter()
    walker.consent()
    assert walker.enter().status_code == 302
    other = Walker(study, worker="P1", platform="prolific")
    other.params["SESSION_ID"] = "X-other"
    assert other.enter().status_code == 409


@pytest.mark.parametrize("submit_to", ["https://evil.example/collect?x=", "http://www.mturk.com",
                                       "https://www.mturk.com.evil.example", "javascript:alert(1)"])
def test_turk_submit_to_must_be_one_of_mturks_hosts(study, submit_to):
    walker = Walker(study)
    walker.params["turkSubmitTo"] = submit_to
    for response in (walker.enter(), walker.post(f"/s/{study.slug}/", {**walker.params, "consent": "yes"})):
        assert response.status_code == 400 and b"turkSubmitTo must be one of" in response.content
    assert not Participant.objects.exists()


def test_the_done_page_posts_only_to_mturk(study):
    walker = Walker(study)
    walker.params["turkSubmitTo"] = "https://www.mturk.com"
    page = walker.run(attentive)
    assert b'action="https://www.mturk.com/mturk/externalSubmit"' in page.content
    Participant.objects.update(turk_submit_to="https://evil.example")  # a row the check at entry never saw
    assert b'action="https://workersandbox.mturk.com/mturk/externalSubmit"' in walker.page().content


def _expired(study, worker, assignment, hours=2):
    walker = Walker(study, worker=worker, assignment=assignment)
    walker.enter()
    walker.consent()
    Participant.objects.filter(worker_id=worker).update(created_at=timezone.now() - timedelta(hours=hours))
    return walker


def test_a_returning_worker_with_a_new_assignment_takes_over_once_the_old_one_is_released(study, stubbed, capsys):
    stubber, _ = stubbed
    Hit.objects.create(study=study, hit_id="H1", url="https://x/s/demo/", reward="3.00", assignments=10,
                       assignment_duration_s=3600)
    _expired(study, "W1", "A1")  # enrolled via the sandbox, never submitted
    returning = Walker(study, worker="W1", assignment="A2")
    returning.params["turkSubmitTo"] = "https://www.mturk.com"
    assert returning.enter().status_code == 409  # not yet known to be theirs
    stubber.add_response("list_assignments_for_hit", {"Assignments": []}, {"HITId": "H1", "MaxResults": 100,
                                                                          "AssignmentStatuses": ANY})
    call_command("mturk_reconcile", "demo")
    assert "assignment A1 expired unsubmitted" in capsys.readouterr().out
    response = returning.enter()
    assert response.status_code == 302
    returning.token = response.url.strip("/").split("/")[-1]
    page = returning.run(attentive)
    assert b'action="https://www.mturk.com/mturk/externalSubmit"' in page.content
    assert b'name="assignmentId" value="A2"' in page.content
    participant = Participant.objects.get(worker_id="W1")
    assert (participant.assignment_id, participant.turk_submit_to) == ("A2", "https://www.mturk.com")
    stubber.add_response("approve_assignment", {}, {"AssignmentId": "A2", "RequesterFeedback": ANY})
    call_command("mturk_approve", "demo")


def test_an_assignment_still_within_its_duration_is_not_released(study, stubbed):
    stubber, _ = stubbed
    Hit.objects.create(study=study, hit_id="H1", url="https://x/s/demo/", reward="3.00", assignments=10)
    _expired(study, "W1", "A1", hours=0.5)
    stubber.add_response("list_assignments_for_hit", {"Assignments": []}, {"HITId": "H1", "MaxResults": 100,
                                                                          "AssignmentStatuses": ANY})
    assert mturk.reconcile(mturk.client(), study).released == ()
    assert Walker(study, worker="W1", assignment="A2").enter().status_code == 409


def test_reconcile_reports_submitted_assignments_whose_participant_never_finished(study, stubbed, capsys):
    stubber, _ = stubbed
    hit(study)
    Walker(study, worker="W0", assignment="A0").enter()
    Walker(study, worker="W0", assignment="A0").consent()  # consented, no answers
    Walker(study, worker="W1", assignment="A1").consent(agree=False)
    stubber.add_response("list_assignments_for_hit", {"Assignments": [
        assignment("W0", "A0"), assignment("W1", "A1"), assignment("W2", "A-unknown")]},
        {"HITId": "H1", "MaxResults": 100, "AssignmentStatuses": ANY})
    call_command("mturk_reconcile", "demo")
    out = capsys.readouterr().out
    assert "assignment A0 was submitted but never finished here (consented, 0 answers)" in out
    assert "assignment A1 was submitted but never finished here (declined, 0 answers)" in out
    assert "assignment A-unknown was submitted but never started here" in out
    assert set(Participant.objects.values_list("status", flat=True)) == {"consented", "declined"}


def _answer_xml(code):
    return ('<QuestionFormAnswers xmlns="http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/'
            '2005-10-01/QuestionFormAnswers.xsd"><Answer><QuestionIdentifier>completion</QuestionIdentifier>'
            f'<FreeText>{code}</FreeText></Answer></QuestionFormAnswers>')


def test_each_participant_gets_their_own_completion_code_and_reconcile_checks_it(study, stubbed, capsys):
    stubber, _ = stubbed
    hit(study)
    first, second = Walker(study, worker="W1", assignment="A1"), Walker(study, worker="W2", assignment="A2")
    codes = [walker.run(attentive).context["completion_code"] for walker in (first, second)]
    assert codes[0] != codes[1] and codes == [Participant.objects.get(worker_id=w).code for w in ("W1", "W2")]
    stubber.add_response("list_assignments_for_hit", {"Assignments": [
        {**assignment("W1", "A1"), "Answer": _answer_xml(codes[0])},
        {**assignment("W2", "A2"), "Answer": _answer_xml(codes[0])}]},  # W2 posted W1's code
        {"HITId": "H1", "MaxResults": 100, "AssignmentStatuses": ANY})
    for worker in ("W1", "W2"):
        stubber.add_response("associate_qualification_with_worker", {}, {
            "QualificationTypeId": "QTOOK", "WorkerId": worker, "IntegerValue": 1, "SendNotification": False})
    call_command("mturk_reconcile", "demo")
    out = capsys.readouterr().out
    assert "assignment A2 was submitted with a completion code other than its participant's" in out
    assert "A1 was submitted with" not in out


def test_the_done_page_shows_the_participants_own_code(study):
    study.platform = "pilot"
    study.save()
    walker = Walker(study, platform="pilot")
    page = walker.run(attentive)
    assert walker.participant.code.encode() in page.content
    assert study.completion_code.encode() not in page.content


@pytest.mark.parametrize("missing", ["assignmentId", "hitId", "workerId"])
def test_an_mturk_entry_needs_the_worker_the_assignment_and_the_hit(study, missing):
    walker = Walker(study, worker="W-PART", assignment="A-PART")
    del walker.params[missing]
    if missing == "workerId":  # an assignment without a worker is MTurk's preview
        assert b"consent" not in walker.enter().content.lower()
    else:
        for response in (walker.enter(), walker.post(f"/s/{study.slug}/", {**walker.params, "consent": "yes"})):
            assert response.status_code == 400 and f"{missing} is missing".encode() in response.content
    assert not Participant.objects.exists()


def test_a_prolific_entry_needs_its_session(study):
    study.platform = "prolific"
    study.save()
    walker = Walker(study, worker="P-NOSESSION", platform="prolific")
    del walker.params["SESSION_ID"]
    for response in (walker.enter(), walker.post(f"/s/{study.slug}/", {**walker.params, "consent": "yes"})):
        assert response.status_code == 400 and b"SESSION_ID is missing" in response.content
    assert not Participant.objects.exists()


def test_a_worker_id_alone_never_resumes_a_participant_stored_without_a_session(study):
    study.platform = "prolific"
    study.save()
    walker = Walker(study, worker="P-OLD", platform="prolific")
    walker.enter()
    walker.consent()
    Participant.objects.filter(worker_id="P-OLD").update(session_id="")  # stored before sessions were required
    assert not Identity("prolific", worker_id="P-OLD").same_session(Participant.objects.get(worker_id="P-OLD"))
    alone = Walker(study, worker="P-OLD", platform="prolific")
    alone.params["SESSION_ID"] = ""
    assert alone.enter().status_code == 400


def test_once_a_study_has_hits_an_unknown_hit_is_refused(study):
    assert Walker(study, worker="W-EARLY", assignment="A-EARLY").enter().status_code == 200  # no HITs yet: a pilot
    hit(study)
    forged = Walker(study, worker="W-REAL", assignment="A-FORGED")
    forged.params["hitId"] = "MADE-UP"
    for response in (forged.enter(), forged.post(f"/s/{study.slug}/", {**forged.params, "consent": "yes"})):
        assert response.status_code == 400 and b"This HIT is not part of this study" in response.content
    assert not Participant.objects.exists()
    real = Walker(study, worker="W-REAL", assignment="A-REAL")
    assert real.enter().status_code == 200
    assert real.consent().status_code == 302


def test_reconcile_reports_and_releases_participants_of_a_hit_mturk_never_gave(study, stubbed, capsys):
    stubber, _ = stubbed
    forged = Walker(study, worker="W-VICTIM", assignment="A-FORGED")
    forged.params["hitId"] = "MADE-UP"
    forged.enter()
    forged.consent()  # before the study's HIT was recorded
    hit(study)
    real = Walker(study, worker="W-VICTIM", assignment="A-REAL")
    assert real.enter().status_code == 409
    for _ in range(2):
        stubber.add_response("list_assignments_for_hit", {"Assignments": []},
                             {"HITId": "H1", "MaxResults": 100, "AssignmentStatuses": ANY})
    call_command("mturk_reconcile", "demo")
    assert "assignment A-FORGED names HIT MADE-UP, none of this study's" in capsys.readouterr().out
    assert real.enter().status_code == 409  # reported, not yet released
    call_command("mturk_reconcile", "demo", "--release-unknown")
    assert "assignment A-FORGED of unknown HIT MADE-UP released" in capsys.readouterr().out
    response = real.enter()
    assert response.status_code == 302
    participant = Participant.objects.get(worker_id="W-VICTIM")
    assert (participant.assignment_id, participant.hit_id) == ("A-REAL", "H1")


def test_enrolments_from_one_address_are_limited(study, settings):
    settings.ENROLMENTS_PER_ADDRESS = 3
    for k in range(3):
        assert Walker(study, worker=f"W-RATE{k}", assignment=f"A{k}").consent().status_code == 302
    over = Walker(study, worker="W-RATE3", assignment="A3")
    response = over.post(f"/s/{study.slug}/", {**over.params, "consent": "yes"})
    assert response.status_code == 429 and b"Please try again in a few minutes" in response.content
    assert not Participant.objects.filter(worker_id="W-RATE3").exists()
    elsewhere = over.client.post(f"/s/{study.slug}/", {**over.params, "consent": "yes"}, REMOTE_ADDR="10.0.0.9")
    assert elsewhere.status_code == 302


def test_behind_the_proxy_the_limit_counts_the_address_it_forwards(study, settings):
    settings.ENROLMENTS_PER_ADDRESS, settings.CLIENT_ADDRESS_HEADER = 2, "X-Real-IP"
    statuses = [Walker(study, worker=f"W-PROXY{k}", assignment=f"A{k}").client.post(
        f"/s/{study.slug}/", {"workerId": f"W-PROXY{k}", "assignmentId": f"A{k}", "hitId": "H1", "consent": "yes"},
        HTTP_X_REAL_IP=f"192.0.2.{k % 2}").status_code for k in range(5)]
    assert statuses == [302, 302, 302, 302, 429]
