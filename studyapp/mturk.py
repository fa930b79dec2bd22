"""Amazon Mechanical Turk: HITs with an ExternalQuestion, reconciling assignments, approving, rejecting, bonuses.

Every function takes a boto3 ``mturk`` client, so tests pass one wrapped in botocore's
Stubber and nothing reaches the network. The sandbox is the default everywhere.
"""
import hashlib
from dataclasses import dataclass
from datetime import timedelta
from xml.etree import ElementTree
from xml.sax.saxutils import escape

from botocore.exceptions import ClientError
from django.utils import timezone

from .models import Hit, Participant

SANDBOX_ENDPOINT = "https://mturk-requester-sandbox.us-east-1.amazonaws.com"
APPROVAL_RATE = "000000000000000000L0"
LOCALE = "00000000000000000071"
QUESTION_SCHEMA = ("http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/2006-07-14/"
                   "ExternalQuestion.xsd")


def client(live=False):
    import boto3

    return boto3.client("mturk", region_name="us-east-1", endpoint_url=None if live else SANDBOX_ENDPOINT)


def external_question(url, frame_height=900):
    if not url.startswith("https://"):
        raise ValueError(f"MTurk needs an HTTPS ExternalURL, not {url!r}")
    return (f'<ExternalQuestion xmlns="{QUESTION_SCHEMA}"><ExternalURL>{escape(url)}</ExternalURL>'
            f"<FrameHeight>{frame_height}</FrameHeight></ExternalQuestion>")


def took_study_qualification(mturk, study):
    """The qualification granted to everyone who completed this study (created once, then reused)."""
    existing = Hit.objects.filter(study=study).exclude(qualification_type_id="").first()
    if existing:
        return existing.qualification_type_id
    response = mturk.create_qualification_type(
        Name=f"Took study {study.slug}", Keywords="gesture study", QualificationTypeStatus="Active",
        Description=f"Completed the study '{study.title}' ({study.slug}); it cannot be taken twice.")
    return response["QualificationType"]["QualificationTypeId"]


def create_hit(mturk, study, url, reward, assignments, live=False, locales=("US",), duration_s=3600,
               lifetime_s=7 * 24 * 3600, approval_rate=95, frame_height=900):
    qualification = took_study_qualification(mturk, study)
    requirements = [
        {"QualificationTypeId": LOCALE, "Comparator": "In", "LocaleValues": [{"Country": c} for c in locales],
         "ActionsGuarded": "DiscoverPreviewAndAccept"},
        {"QualificationTypeId": APPROVAL_RATE, "Comparator": "GreaterThanOrEqualTo",
         "IntegerValues": [approval_rate], "ActionsGuarded": "DiscoverPreviewAndAccept"},
        {"QualificationTypeId": qualification, "Comparator": "DoesNotExist",
         "ActionsGuarded": "DiscoverPreviewAndAccept"},
    ]
    count = Hit.objects.filter(study=study, live=live).count()
    response = mturk.create_hit(
        Title=study.title, Description=study.summary(), Keywords="video, gestures, perception, research",
        Reward=reward, MaxAssignments=assignments, AssignmentDurationInSeconds=duration_s,
        LifetimeInSeconds=lifetime_s, AutoApprovalDelayInSeconds=3 * 24 * 3600,
        Question=external_question(url, frame_height), QualificationRequirements=requirements,
        UniqueRequestToken=f"{study.slug}-{'live' if live else 'sandbox'}-{count + 1}")
    hit = response["HIT"]
    return Hit.objects.create(study=study, hit_id=hit["HITId"], hit_type_id=hit.get("HITTypeId", ""), live=live,
                              url=url, reward=reward, assignments=assignments, qualification_type_id=qualification,
                              assignment_duration_s=duration_s)


@dataclass(frozen=True)
class Reconciliation:
    assignments: int
    marked_submitted: int
    qualified: int
    unknown_assignments: tuple  # submitted at MTurk, never seen here
    not_submitted: tuple  # completed here, not (yet) submitted at MTurk
    unfinished: tuple = ()  # (assignment id, status here, answers): submitted at MTurk, never finished here
    wrong_codes: tuple = ()  # submitted at MTurk with a completion code other than the participant's
    released: tuple = ()  # assignments that expired unsubmitted: their workers may come back with a new one
    # (assignment id, HIT id) of participants whose HIT is none of the study's: MTurk never gave that assignment
    unknown_hits: tuple = ()
    released_unknown: tuple = ()  # those of them released (release_unknown): the real worker may now take part


def submitted_code(assignment):
    """The completion code the done page posted with the HIT, read from the assignment's answer XML, or None."""
    try:
        root = ElementTree.fromstring(assignment.get("Answer") or "")
    except ElementTree.ParseError:
        return None
    for answer in root.iter():
        if answer.tag.rsplit("}", 1)[-1] != "Answer":
            continue
        fields = {child.tag.rsplit("}", 1)[-1]: (child.text or "").strip() for child in answer}
        if fields.get("QuestionIdentifier") == "completion":
            return fields.get("FreeText")
    return None


def assignments(mturk, hit_id):
    token = None
    while True:
        kwargs = {"HITId": hit_id, "MaxResults": 100,
                  "AssignmentStatuses": ["Submitted", "Approved", "Rejected"]}
        if token:
            kwargs["NextToken"] = token
        page = mturk.list_assignments_for_hit(**kwargs)
        yield from page.get("Assignments", [])
        token = page.get("NextToken")
        if not token:
            return


def reconcile(mturk, study, live=False, now=None, release_unknown=False):
    """Brings the database in line with MTurk, grants the 'took this study' qualification, and reports what
    disagrees: assignments unknown here, submitted without finishing, or with another completion code, and
    participants whose HIT is none of the study's (a made-up entry), released when ``release_unknown``."""
    now = now or timezone.now()
    seen, marked, unknown, unfinished, wrong_codes = 0, 0, [], [], []
    remote = set()
    hits = list(Hit.objects.filter(study=study, live=live))
    for hit in hits:
        for assignment in assignments(mturk, hit.hit_id):
            seen += 1
            assignment_id = assignment["AssignmentId"]
            remote.add(assignment_id)
            participant = Participant.objects.filter(study=study, worker_id=assignment["WorkerId"],
                                                     assignment_id=assignment_id).first()
            if participant is None:
                unknown.append(assignment_id)
                continue
            if participant.status not in Participant.REACHED_THE_END:
                unfinished.append((assignment_id, participant.status, participant.trials_answered))
                continue
            code = submitted_code(assignment)
            if code is not None and code != participant.code:
                wrong_codes.append(assignment_id)
            marked += participant.mark_submitted(now)
    released = []
    for hit in hits:  # an assignment past its duration and not submitted can never be: it is no longer theirs
        expired = Participant.objects.filter(
            study=study, platform="mturk", hit_id=hit.hit_id, assignment_released=False,
            status__in=[Participant.CONSENTED, Participant.STARTED],
            created_at__lt=now - timedelta(seconds=hit.assignment_duration_s)).exclude(assignment_id__in=remote)
        released += list(expired.values_list("assignment_id", flat=True))
        expired.update(assignment_released=True)
    unknown_hits, released_unknown = _unknown_hits(study, release_unknown)
    qualified = 0
    qualification = Hit.objects.filter(study=study, live=live).exclude(qualification_type_id="").first()
    finished = Participant.objects.filter(study=study, platform="mturk", status__in=Participant.REACHED_THE_END)
    if qualification:
        for participant in finished.exclude(worker_id="").order_by("created_at", "pk"):
            mturk.associate_qualification_with_worker(QualificationTypeId=qualification.qualification_type_id,
                                                      WorkerId=participant.worker_id, IntegerValue=1,
                                                      SendNotification=False)
            qualified += 1
    missing = tuple(p.assignment_id for p in finished.filter(status=Participant.COMPLETED)
                    if p.assignment_id and p.assignment_id not in remote)
    return Reconciliation(seen, marked, qualified, tuple(unknown), missing, tuple(unfinished), tuple(wrong_codes),
                          tuple(released), unknown_hits, released_unknown)


def _unknown_hits(study, release):
    """MTurk participants still under way whose HIT the study never recorded (mturk_create_hit records every one):
    their assignment is not MTurk's, and the worker id may be someone else's, locked out by it."""
    hits = Hit.objects.filter(study=study).values_list("hit_id", flat=True)
    if not hits.exists():
        return (), ()
    made_up = Participant.objects.filter(study=study, platform="mturk", assignment_released=False).exclude(
        hit_id__in=hits).exclude(status__in=Participant.REACHED_THE_END).order_by("created_at", "pk")
    found = tuple(made_up.values_list("assignment_id", "hit_id"))
    if not release:
        return found, ()
    made_up.update(assignment_released=True)
    return found, tuple(assignment for assignment, _ in found)


def _already(error, words):
    message = error.response.get("Error", {}).get("Message", "")
    return any(w in message for w in words)


def approve(mturk, participant, feedback="Thank you for taking part."):
    """True if approved now, False if MTurk says it already was."""
    try:
        mturk.approve_assignment(AssignmentId=participant.assignment_id, RequesterFeedback=feedback)
    except ClientError as error:
        if _already(error, ("only status Submitted", "already been approved", "status of: Approved")):
            return False
        raise
    return True


def reject(mturk, participant, reason):
    mturk.reject_assignment(AssignmentId=participant.assignment_id, RequesterFeedback=reason)


def bonus(mturk, participant, amount, reason):
    """Sends a bonus; retrying the same bonus is safe (the request token is derived from it)."""
    token = hashlib.sha256(f"{participant.study.slug}:{participant.worker_id}:{participant.assignment_id}:"
                           f"{amount}:{reason}".encode()).hexdigest()[:64]
    mturk.send_bonus(WorkerId=participant.worker_id, BonusAmount=amount, AssignmentId=participant.assignment_id,
                     Reason=reason, UniqueRequestToken=token)
    return token
