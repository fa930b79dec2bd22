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
    participant.trials_total = len(plan)
    participant.save(update_fields=["trials_total"])


def record_answer(trial, choice, now, events=(), user_agent=""):
    """Stores the answer once and moves the participant on: flagged after too many failed checks, completed
    at the end. An identical repeat is accepted; anything else for an answered trial is refused."""
    side = trial.side_for(choice, now)
    if trial.answered_at is not None:  # an identical repeat of a stored answer
        return
    with transaction.atomic():
        # Every answer of one participant passes this lock, so what is read below is the last committed state.
        participant = Participant.objects.select_for_update().only(
            "status", "trials_answered", "trials_total", "attention_failures").get(pk=trial.participant_id)
        stored = Trial.objects.filter(pk=trial.pk).values("chosen_side", "client_events", "ended_at",
                                                          "media_closed").get()
        if trial.index < participant.trials_answered:
            if stored["chosen_side"] != side:
                raise TrialError("this trial has already been answered", status=409)
            return
        if trial.index > participant.trials_answered:
            raise TrialError("this is not the current trial", status=409)
        if participant.status in (Participant.FLAGGED, Participant.DECLINED):
            raise TrialError("this participation has ended", status=409)
        ended_at = stored["ended_at"] if stored["ended_at"] is not None or stored["media_closed"] else now
        Trial.objects.filter(pk=trial.pk, answered_at__isnull=True).update(
            chosen_side=side, answered_at=now, user_agent=user_agent[:500], ended_at=ended_at,
            client_events=(stored["client_events"] or []) + list(events)[:200])
        failures = participant.attention_failures + (
            trial.stimulus.task == "attention" and side != trial.stimulus.target_side)
        update = {"last_seen_at": now, "attention_failures": failures, "trials_answered": trial.index + 1}
        if failures >= trial.participant.study.max_attention_failures:
            update.update(status=Participant.FLAGGED, completed_at=now)
        elif trial.index + 1 >= participant.trials_total:
            update.update(status=Participant.COMPLETED, completed_at=now)
        Participant.objects.filter(pk=participant.pk).update(**update)


def mark_submitted(participant, now):
    if participant.status == Participant.COMPLETED:
        participant.status, participant.submitted_at = Participant.SUBMITTED, now
        participant.save(update_fields=["status", "submitted_at"])
