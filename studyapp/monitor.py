"""The live monitor's figures for one study, at a given time: what the dashboard polls. Real participants only
(test runs are counted apart); plain values, serialised once by the view."""
import time
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass
from datetime import datetime, timedelta
from statistics import median, quantiles

from django.conf import settings

from stimuli import tasks

from . import control, playback
from .blocks import BLOCKS, BY_NAME
from .models import Participant, Trial

ACTIVE_WITHIN = timedelta(minutes=2)  # a participant page is fetched at least once per trial: seen this recently
# A console left open polls every few seconds, and on a large study a snapshot costs seconds of CPU: each process
# reuses its last snapshot until recomputing would take more than this share of one core, so that watching a study
# never takes the server from its participants (a small study's snapshot, milliseconds, is fresh at every poll).
CPU_SHARE = 0.1
_last: dict[tuple, tuple[float, float, dict]] = {}  # study: (monotonic time computed, seconds valid, snapshot)


def _validity_rules(study):
    """The study's pre-declared response-validity rules as the analysis applies them (None: a rule not applied), so
    that the monitor flags whom the analysis will leave out: (min median response ms, max side share, the fewest
    test trials the side rule judges)."""
    from analysis.data import SIDE_RULE_TRIALS

    if study.keep_uninformative:
        return None, None, SIDE_RULE_TRIALS
    return study.min_median_response_ms, study.max_side_share, SIDE_RULE_TRIALS


def validity_note(study) -> str:
    """What the speeder and one-sided flags mean for this study, in a sentence for the console."""
    min_ms, max_share, _ = _validity_rules(study)
    speeder = (f"Speeder: median answer under {min_ms:g} ms after the clip" if min_ms is not None
               else "Speeder: not flagged (the study declares no response-time rule)")
    one_sided = (f"one-sided: one side in {max_share:.0%} of test trials or more" if max_share is not None
                 else "one-sided: not flagged (the study declares no side rule)")
    return f"{speeder}; {one_sided}. The analysis leaves those flagged out, as the study declares (admin: Analysis)."


def device(user_agent: str) -> str:
    """A coarse device and browser from a user agent: enough to see who struggles, not to tell them apart."""
    ua = user_agent or ""
    kind = "tablet" if ("iPad" in ua or ("Android" in ua and "Mobile" not in ua)) else \
        "phone" if ("Mobile" in ua or "iPhone" in ua) else "computer" if ua else "unknown"
    browser = next((name for key, name in (("Edg/", "Edge"), ("Firefox/", "Firefox"), ("Chrome/", "Chrome"),
                                           ("Chromium/", "Chromium"), ("Safari/", "Safari")) if key in ua), "")
    return f"{kind}{', ' + browser if browser else ''}"


def why_stopped(p, now) -> str:
    """Why a participant who did not finish stopped: the sound check, attention checks, declined, or dropped
    (unseen longer than ABANDON_AFTER_MINUTES); "" for those who finished or are still inside."""
    if p.status == Participant.DECLINED:
        return "declined"
    if p.status == Participant.FLAGGED:
        return "sound check" if p.sound_check_passed is False else "attention"
    if p.status in Participant.REACHED_THE_END:
        return ""
    if now - p.last_seen_at > timedelta(minutes=settings.ABANDON_AFTER_MINUTES):
        return "dropped"
    return ""


@dataclass(frozen=True)
class Row:
    """One participant in the monitor's table."""

    id: int
    pseudonym: str
    platform: str
    status: str
    stopped: str
    device: str
    answered: int
    trials: int
    attention_failures: int
    stalls: int
    hidden_ms: int
    median_response_ms: int | None
    speeder: bool
    left_share: float | None
    one_sided: bool
    last_seen: str
    test: bool


def _response_ms(trial):
    reference = trial.ended_at or trial.started_at
    if reference is None or trial.answered_at is None:
        return None
    return (trial.answered_at - reference).total_seconds() * 1000


def _tested(trial):
    return not BY_NAME[trial.block].training and tasks.task(trial.stimulus.task).tested


def participant_rows(study, now, include_test=True) -> list[Row]:
    """Every participant (newest first), with their trials' figures."""
    min_ms, max_share, side_trials = _validity_rules(study)
    people = Participant.objects.filter(study=study).order_by("-created_at")
    if not include_test:
        people = people.filter(is_test=False)
    trials = defaultdict(list)
    for trial in (Trial.objects.filter(participant__in=people).select_related("stimulus")
                  .only("participant_id", "block", "started_at", "ended_at", "answered_at", "chosen_side",
                        "client_events", "stimulus__task")):
        trials[trial.participant_id].append(trial)
    rows = []
    for p in people:
        mine = trials[p.pk]
        played = [playback.summarize(t.client_events) for t in mine]
        tested = [t for t in mine if t.answered_at and _tested(t)]
        times = [ms for ms in map(_response_ms, tested) if ms is not None]
        middle = median(times) if times else None
        left = sum(t.chosen_side == "left" for t in tested) / len(tested) if tested else None
        speeder = middle is not None and min_ms is not None and middle < min_ms
        one_sided = (left is not None and max_share is not None and len(tested) >= side_trials
                     and max(left, 1 - left) >= max_share)
        rows.append(Row(
            p.pk, p.pseudonym, p.platform, p.status, why_stopped(p, now), device(p.user_agent), p.trials_answered,
            p.trials_total, p.attention_failures, sum(x.stalls for x in played), sum(x.hidden_ms for x in played),
            None if middle is None else round(middle), speeder, None if left is None else round(left, 3), one_sided,
            p.last_seen_at.isoformat(), p.is_test))
    return rows


def snapshot(study, now) -> dict:
    """The monitor's figures: progress, timing, answers per stimulus and system, side balance, the table."""
    real = Participant.objects.filter(study=study, is_test=False)
    statuses = Counter(real.values_list("status", flat=True))
    finished: list[tuple[datetime, datetime]] = [
        (start, end) for start, end in real.filter(status__in=Participant.ANSWERED_EVERY_TRIAL)
        .order_by("completed_at").values_list("created_at", "completed_at") if end is not None]
    minutes = [(end - start).total_seconds() / 60 for start, end in finished]
    spread = quantiles(minutes, n=4) if len(minutes) >= 2 else None
    abandoned_before = now - timedelta(minutes=settings.ABANDON_AFTER_MINUTES)
    abandoned = set(real.exclude(status__in=(*Participant.REACHED_THE_END, Participant.DECLINED))
                    .filter(last_seen_at__lt=abandoned_before).values_list("pk", flat=True))
    per_stimulus: dict[int, dict] = {}
    per_system: dict[str, Counter] = defaultdict(Counter)
    sides: dict[str, Counter] = {block.name: Counter() for block in BLOCKS}
    for trial in (Trial.objects.filter(participant__in=real).select_related("stimulus")
                  .only("participant_id", "block", "answered_at", "chosen_side", "stimulus__task",
                        "stimulus__pair", "stimulus__key", "stimulus__target_side", "stimulus__left",
                        "stimulus__right", "stimulus__training")):
        s = trial.stimulus
        if trial.answered_at is not None:
            sides[trial.block]["answered"] += 1
            sides[trial.block]["target_left"] += s.target_side == "left"
            sides[trial.block]["chose_left"] += trial.chosen_side == "left"
        if not _tested(trial):
            continue
        state = "answered" if trial.answered_at else "abandoned" if trial.participant_id in abandoned else "pending"
        entry = per_stimulus.setdefault(s.pk, {"stimulus": s.key, "pair": s.pair, "task": s.task,
                                               "system": s.system, "target_side": s.target_side,
                                               "left": s.left, "right": s.right,
                                               "answered": 0, "pending": 0, "abandoned": 0})
        entry[state] += 1
        per_system[f"{s.task}: {s.system}"][state] += 1
    active = real.filter(status__in=(Participant.CONSENTED, Participant.STARTED),
                         last_seen_at__gte=now - ACTIVE_WITHIN).count()
    return {
        "at": now.isoformat(), "state": study.state, "target": study.target_participants,
        "design": (f"Design fixed: {locked} The texts stay editable." if (locked := control.design_locked(study))
                   else control.DESIGN_OPEN),
        "statuses": {status: statuses.get(status, 0) for status, _ in Participant.STATUSES},
        "participants": sum(statuses.values()), "completed": len(finished), "active": active,
        "test_runs": Participant.objects.filter(study=study, is_test=True).count(),
        "completed_over_time": [end.isoformat() for _, end in finished],
        "first_enrolled": first.isoformat() if (first := real.order_by("created_at").values_list(
            "created_at", flat=True).first()) else None,
        "completion_minutes": {"median": round(median(minutes), 1) if minutes else None,
                               "q1": round(spread[0], 1) if spread else None,
                               "q3": round(spread[2], 1) if spread else None},
        "per_system": [{"system": name, **{k: counts[k] for k in ("answered", "pending", "abandoned")}}
                       for name, counts in sorted(per_system.items())],
        "per_stimulus": sorted(per_stimulus.values(), key=lambda e: (e["task"], e["pair"], e["target_side"])),
        "side_balance": [{"block": block.label, "answered": sides[block.name]["answered"],
                          "target_left": sides[block.name]["target_left"],
                          "chose_left": sides[block.name]["chose_left"]} for block in BLOCKS],
        "people": [asdict(row) for row in participant_rows(study, now)],
    }


def live(study, now) -> dict:
    """``snapshot``, or this process's last one of the study while recomputing it would exceed CPU_SHARE of a core
    (its "at" says when it was taken)."""
    key = (study.pk, study.created_at)  # a study made again under a reused id is another study
    held = _last.get(key)
    if held is not None and time.monotonic() < held[0] + held[1]:
        return held[2]
    started, cpu = time.monotonic(), time.process_time()
    figures = snapshot(study, now)
    _last[key] = (started, (time.process_time() - cpu) / CPU_SHARE, figures)
    return figures
