"""The export: one row per answered trial, and one per participant, each as its row type in analysis/columns.py
declares it. Worker ids appear only as keyed hashes. Test runs (testruns) are left out unless asked for."""
import csv
from collections.abc import Iterable, Iterator
from dataclasses import asdict
from datetime import datetime
from typing import IO

from django.db.models import Count, Q

from analysis import columns
from analysis.columns import PARTICIPANT_COLUMNS as PARTICIPANT_COLUMNS
from analysis.columns import RESPONSE_COLUMNS as RESPONSE_COLUMNS

from . import playback
from .models import Participant, Study, Trial

Row = dict[str, object]


def _time(value: datetime | None) -> str:
    return value.isoformat() if value else ""


def _flag(value: bool | None) -> str:
    return "" if value is None else str(bool(value)).lower()


def response_rows(study: Study, include_test: bool = False) -> Iterator[Row]:
    trials = Trial.objects.filter(participant__study=study, answered_at__isnull=False)
    if not include_test:
        trials = trials.filter(participant__is_test=False)
    trials = trials.select_related("participant", "stimulus").order_by("participant_id", "index")
    for trial in trials:
        s, p = trial.stimulus, trial.participant
        reference, answered = trial.ended_at or trial.started_at, trial.answered_at
        response_ms = int((answered - reference).total_seconds() * 1000) if reference and answered else ""
        yield columns.row(columns.RESPONSE, {
            "study": study.slug, "participant": p.pseudonym, "platform": p.platform, "trial_index": trial.index,
            "training": _flag(trial.training), "task": s.task, "speaker": s.speaker, "fragment": s.fragment,
            "stimulus": s.key, "pair": s.pair, "left": s.left, "right": s.right, "target_side": s.target_side,
            "chosen_side": trial.chosen_side, "chose_target": _flag(trial.chose_target),
            "served_at": _time(trial.served_at), "started_at": _time(trial.started_at),
            "ended_at": _time(trial.ended_at), "answered_at": _time(trial.answered_at), "response_ms": response_ms,
            "interrupted": _flag(trial.interrupted), "attention_failed": _flag(p.attention_failures > 0),
            "media_requested_at": _time(trial.media_requested_at), "media_bytes": trial.media_bytes,
            "window_seen": _flag(trial.window_seen), "motion_seen": _flag(trial.motion_seen),
            **asdict(playback.summarize(trial.client_events)), "system": s.system,
        })


def participant_rows(study: Study, include_test: bool = False) -> Iterator[Row]:
    participants = Participant.objects.filter(study=study)
    if not include_test:
        participants = participants.filter(is_test=False)
    counts = {pk: (trials, answered) for pk, trials, answered in participants.annotate(
        n=Count("trials"), answered=Count("trials", filter=Q(trials__answered_at__isnull=False))).values_list(
        "pk", "n", "answered")}  # everyone's in one query, not two per participant
    for p in participants.order_by("created_at"):
        trials, answered = counts[p.pk]
        end = p.completed_at
        yield columns.row(columns.PARTICIPANT, {
            "study": study.slug, "participant": p.pseudonym, "platform": p.platform, "status": p.status,
            "created_at": _time(p.created_at), "started_at": _time(p.started_at),
            "completed_at": _time(p.completed_at), "submitted_at": _time(p.submitted_at),
            "duration_s": round((end - p.created_at).total_seconds(), 1) if end else "",
            "trials": trials, "answered": answered,
            "attention_failures": p.attention_failures, "user_agent": p.user_agent,
            "sound_check": {True: "passed", False: "failed", None: ""}[p.sound_check_passed],
            "sound_check_attempts": p.sound_check_attempts, "test_run": _flag(p.is_test),
        })


FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def neutralised(value: object) -> object:
    """A text cell a spreadsheet would run as a formula gets a leading ' (OWASP's advice); numbers stay numbers."""
    if isinstance(value, str) and value.startswith(FORMULA_STARTS):
        return "'" + value
    return value


def write_csv(handle: IO[str], header: list[str], rows: Iterable[Row]) -> int:
    """Every CSV the product writes goes through here, so no cell of it is a formula. Lines end in CRLF (RFC 4180),
    so that a CR inside a cell is quoted too."""
    writer = csv.DictWriter(handle, fieldnames=header, lineterminator="\r\n")
    writer.writeheader()
    count = 0
    for row in rows:
        writer.writerow({key: neutralised(value) for key, value in row.items()})
        count += 1
    return count


VALIDITY_RULES = ("max_side_share", "min_median_response_ms", "max_hidden_ms", "keep_uninformative")


def study_settings(study: Study) -> Row:
    """What the analysis reads from study.json: the equivalence margin and why it was chosen, and the pre-declared
    response-validity rules, as recorded."""
    return {"study": study.slug, "equivalence_margin": study.equivalence_margin,
            "margin_justification": study.margin_justification, "study_created_at": _time(study.created_at),
            **{name: getattr(study, name) for name in VALIDITY_RULES}}
