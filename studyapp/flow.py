"""The participant's path through a study: enrolment with allocation, answers, status. Time is passed in."""
import secrets
from dataclasses import dataclass

from django.db import IntegrityError, transaction
from django.db.models import Count

from . import design
from .models import Participant, Stimulus, Study, Trial, TrialError


@dataclass(frozen=True)
class Identity:
    """Who arrives, as the platform tells it."""

    platform: str
    worker_id: str = ""
    assignment_id: str = ""
    hit_id: str = ""
    session_id: str = ""
    platform_study_id: str = ""
    turk_submit_to: str = ""


def returning(study, identity):
    if not identity.worker_id:
        return None
    return Participant.objects.filter(study=study, worker_id=identity.worker_id).first()


def enroll(study, identity, now, user_agent="", declined=False):
    """The participant for this identity: their existing one, or a new one with their trials allocated."""
    existing = returning(study, identity)
    if existing:
        return existing
    try:
        with transaction.atomic():
            Study.objects.select_for_update().filter(pk=study.pk).first()
            participant = Participant.objects.create(
                study=study, platform=identity.platform, worker_id=identity.worker_id,
                assignment_id=identity.assignment_id, hit_id=identity.hit_id, session_id=identity.session_id,
                platform_study_id=identity.platform_study_id, turk_submit_to=identity.turk_submit_to,
                status=Participant.DECLINED if declined else Participant.CONSENTED,
                seed=secrets.randbits(48), created_at=now, last_seen_at=now, user_agent=user_agent[:500])
            if not declined:
                allocate(participant, now)
    except IntegrityError:  # the same worker enrolling twice at once: the first one wins
        return returning(study, identity)
    return participant


def pair_counts(study, now, exclude=None):
    """{pair: trials given to participants still active}; abandoned sessions no longer count."""
    active = Participant.objects.active(now).filter(study=study)
    if exclude is not None:
        active = active.exclude(pk=exclude.pk)
    return dict(Trial.objects.filter(participant__in=active).values_list("stimulus__pair")
                .annotate(n=Count("id")).values_list("stimulus__pair", "n"))


def allocate(participant, now):
    study = participant.study
    stimuli = [design.Choice(s.pair, s.task, s.training, s.speaker, s.target_side, s)
               for s in Stimulus.objects.filter(study=study)]
    shown = pair_counts(study, now, exclude=participant)
    counts = {"training_turing": study.training_turing, "training_match": study.training_match,
              "turing": study.turing, "match": study.match, "attention": study.attention}
    plan = design.design(stimuli, counts, shown, participant.seed)
    Trial.objects.bulk_create([Trial(participant=participant, index=i, block=block, stimulus=stimulus)
                               for i, (block, stimulus) in enumerate(plan)])


def record_answer(trial, choice, now, events=(), user_agent=""):
    """Stores the answer and moves the participant on: flagged after too many failed checks, completed at the end."""
    with transaction.atomic():
        # Every answer of one participant passes this lock, so the checks below see the last committed answer.
        participant = Participant.objects.select_for_update().get(pk=trial.participant_id)
        trial.refresh_from_db()
        if trial.answered_at is None and participant.current_trial() != trial:
            raise TrialError("this is not the current trial", status=409)
        already = trial.answered_at is not None
        trial.answer(choice, now, events, user_agent)
        if already:
            return participant
        if trial.stimulus.task == "attention" and not trial.chose_target:
            participant.attention_failures += 1
        update = {"last_seen_at": now, "attention_failures": participant.attention_failures}
        if participant.attention_failures >= participant.study.max_attention_failures:
            update.update(status=Participant.FLAGGED, completed_at=now)
        elif not participant.trials.filter(answered_at__isnull=True).exists():
            update.update(status=Participant.COMPLETED, completed_at=now)
        Participant.objects.filter(pk=participant.pk).update(**update)
        participant.refresh_from_db()
    return participant


def mark_submitted(participant, now):
    if participant.status == Participant.COMPLETED:
        participant.status, participant.submitted_at = Participant.SUBMITTED, now
        participant.save(update_fields=["status", "submitted_at"])
