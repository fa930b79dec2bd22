"""The trial state machine: a trial is served, started (Play), its clip streamed within an allowance, its events
recorded, and answered once, in order, after its clip can have ended. Each step takes the time as an argument and
refuses what the rules forbid with a ``refusals`` exception, before any lock is taken where it can."""
import json
import math
import re
import secrets
from dataclasses import dataclass
from datetime import timedelta

from django.conf import settings
from django.db import models, transaction

from stimuli import tasks

from . import clock
from .blocks import BLOCKS, BY_NAME
from .lookups import Lookup
from .refusals import (
    AlreadyAnswered,
    AlreadyStarted,
    BadBody,
    InvalidChoice,
    MediaRefused,
    NotCurrent,
    NotStarted,
    TooEarly,
    TooManyEvents,
)

SIDES = [("left", "left"), ("right", "right")]
CHOICES = {"A": "left", "B": "right"}
MAX_EVENTS = 300  # per trial: a real trial logs a few dozen
MAX_EVENT_CHARS = 500  # per event, as JSON
# What the trial page logs (trial.js), and what the server adds; any other type is refused on the way in.
EVENT_TYPES = frozenset({
    "play", "canplaythrough", "playing", "waiting", "stall", "pause", "ratechange", "seek-attempt", "pip", "error",
    "ended", "visibility", "hidden", "blur", "focus", "covered", "orientation", "resize"})
SERVER_EVENT_TYPES = frozenset({"ended-posted"})
MAX_EVENT_FIELDS = 12
MAX_EVENT_KEY_CHARS = 20
MAX_EVENT_TEXT_CHARS = 100
MAX_BATCHES = 50  # in one request: the page re-sends what was not acknowledged, a few at most
BATCH_ID = re.compile(r"^[A-Za-z0-9_-]{1,40}$")


@dataclass(frozen=True)
class EventBatch:
    """Events the page sent together; ``id`` (the page's own, or "" from a page that sends none) makes a batch
    sent again, after a lost acknowledgement, stored once."""

    id: str
    events: tuple


def _event(event):
    """The event, if it is one the page logs: a known type, finite numbers, short fields; BadBody otherwise."""
    if not isinstance(event, dict):
        raise BadBody("an event must be a JSON object")
    if len(json.dumps(event)) > MAX_EVENT_CHARS:
        raise TooManyEvents(f"an event is at most {MAX_EVENT_CHARS} characters")
    if len(event) > MAX_EVENT_FIELDS:
        raise BadBody(f"an event has at most {MAX_EVENT_FIELDS} fields")
    if not isinstance(event.get("type"), str) or event["type"] not in EVENT_TYPES:
        raise BadBody(f"an event's type must be one of {', '.join(sorted(EVENT_TYPES))}")
    for key, value in event.items():
        if len(key) > MAX_EVENT_KEY_CHARS:
            raise BadBody(f"an event's field names are at most {MAX_EVENT_KEY_CHARS} characters")
        if isinstance(value, str):
            if len(value) > MAX_EVENT_TEXT_CHARS:
                raise BadBody(f"an event's {key} is at most {MAX_EVENT_TEXT_CHARS} characters")
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise BadBody(f"an event's {key} must be a finite number")
        elif value is not None and not isinstance(value, bool | int):
            raise BadBody(f"an event's {key} must be a string, a number, true, false or null")
    return event


def event_batches(body):
    """The batches of events a request body carries: ``batches`` ([{"id", "events"}], re-sent until acknowledged)
    and ``events`` (a batch without an id); refused whole (BadBody, TooManyEvents) if any event is not one the page
    logs."""
    raw = body.get("batches", [])
    if not isinstance(raw, list) or len(raw) > MAX_BATCHES:
        raise BadBody(f"batches must be a list of at most {MAX_BATCHES}")
    batches = []
    for batch in raw:
        if not isinstance(batch, dict) or not isinstance(batch.get("id"), str) or not BATCH_ID.match(batch["id"]):
            raise BadBody("a batch must be an object with an id of at most 40 letters, digits, - or _")
        batches.append((batch["id"], batch.get("events", [])))
    batches.append(("", body.get("events", [])))
    total = 0
    result = []
    for batch_id, events in batches:
        if not isinstance(events, list):
            raise BadBody("events must be a list")
        total += len(events)
        if total > MAX_EVENTS:
            raise TooManyEvents(f"a trial keeps at most {MAX_EVENTS} events")
        if events or batch_id:
            result.append(EventBatch(batch_id, tuple(_event(event) for event in events)))
    return result


class Trial(models.Model):
    BLOCKS = [(block.name, block.label) for block in BLOCKS]

    participant = models.ForeignKey("Participant", on_delete=models.CASCADE, related_name="trials")
    index = models.PositiveIntegerField()
    block = models.CharField(max_length=20, choices=BLOCKS)
    stimulus = models.ForeignKey("Stimulus", on_delete=models.PROTECT, related_name="trials")
    media_token = models.CharField(max_length=48, unique=True, default=secrets.token_urlsafe)
    served_at = models.DateTimeField(null=True, blank=True)
    media_requested_at = models.DateTimeField(null=True, blank=True)
    media_bytes = models.BigIntegerField(default=0, help_text=(
        "The clip's bytes served, all requests and files together, each file's counted as its share of a viewing "
        "of the largest file: a WebM's whole is the largest file's whole."))
    window_seen = models.BooleanField(default=False, help_text="An earlier trial of this participant had the same "
                                                               "window (the set was too small to avoid it).")
    motion_seen = models.BooleanField(default=False, help_text="An earlier trial of this participant showed a motion "
                                                               "this one shows (the set was too small to avoid it).")
    started_at = models.DateTimeField(null=True, blank=True)
    ended_at = models.DateTimeField(null=True, blank=True)
    answered_at = models.DateTimeField(null=True, blank=True)
    media_closed = models.BooleanField(default=False, help_text="Set when the page was reloaded after playback began.")
    chosen_side = models.CharField(max_length=5, choices=SIDES, blank=True, default="")
    interrupted = models.BooleanField(default=False)
    client_events = models.JSONField(default=list, blank=True)
    event_batches = models.JSONField(default=list, blank=True, help_text="The ids of the batches of events stored.")
    started_boot = models.CharField(max_length=36, blank=True, default="",
                                    help_text="The host's boot the start's clock reading was taken on.")
    started_offset_s = models.FloatField(null=True, blank=True, help_text=(
        "The wall clock minus the monotonic clock at the start: a change by the answer is a clock jump."))
    user_agent = models.TextField(blank=True, default="")

    class Meta:
        constraints = [models.UniqueConstraint(fields=["participant", "index"], name="unique_trial_index")]
        ordering = ["participant", "index"]

    @property
    def training(self):
        return BY_NAME[self.block].training

    @property
    def task(self) -> tasks.Task:
        """Its stimulus's task, whose question the page asks: its block's, or the attention check's own."""
        return tasks.task(self.stimulus.task)

    @property
    def chose_target(self):
        return None if not self.chosen_side else self.chosen_side == self.stimulus.target_side

    def serve(self, now, reading=None):
        """The trial page was shown. Shown again after playback began, the clip is not played again:
        the participant answers from memory, and the trial is marked interrupted if the clip could
        not have finished before the reload."""
        if self.served_at is None:
            self.served_at = now
            self.save(update_fields=["served_at"])
        elif self.started_at is not None and not self.media_closed and self.answered_at is None:
            # The server's clock alone decides: a client's 'ended' event is only its claim.
            self.media_closed = True
            self.interrupted = now < self.clip_end(reading)
            self.ended_at = min(now, self.clip_end(reading))
            self.save(update_fields=["media_closed", "interrupted", "ended_at"])

    def clip_end(self, reading=None):
        """When the clip, started at started_at, has played to its end (server time, as the wall clock reads now)."""
        return self._started() + timedelta(seconds=self.stimulus.duration_s + self._jump(reading))

    def _jump(self, reading):
        """How far the wall clock was set since the start, judged by the monotonic clock (studyapp.clock)."""
        if reading is None or self.started_offset_s is None:
            return 0.0
        return reading.jump_since(clock.Reading(self.started_boot, self.started_offset_s))

    def _started(self):
        if self.started_at is None:
            raise NotStarted("the video has not been started")
        return self.started_at

    def may_stream(self):
        return self.answered_at is None and not self.media_closed

    def media_allowance(self, largest):
        """What this trial may be sent in all, in bytes of its largest file (of ``largest`` bytes): about one
        viewing, so that a browser's re-requests of a few ranges work but a second viewing, of either file, does
        not."""
        return int(largest * settings.MEDIA_ALLOWANCE)

    def check_media(self, largest):
        """Refuses the clip before Play, after playback was closed or answered, and once its bytes are spent."""
        if self.started_at is None:
            raise MediaRefused("the video is sent only after Play")
        if not self.may_stream():
            raise MediaRefused("this video has already been played")
        if self.media_bytes >= self.media_allowance(largest):
            raise MediaRefused("this video has already been sent")

    def media_requested(self, now):
        if self.media_requested_at is None:
            Trial.objects.filter(pk=self.pk, media_requested_at__isnull=True).update(media_requested_at=now)

    def take_media_bytes(self, count, size, largest=None):
        """How many of ``count`` more bytes of a file of ``size`` bytes may be sent, counted as sent (as that share
        of the ``largest`` file): all while the allowance has room (one query), then what is left of it, under the
        row's lock, so that racing requests never exceed it."""
        largest = largest or size
        allowance = self.media_allowance(largest)
        charge = math.ceil(count * largest / size)
        if Trial.objects.filter(pk=self.pk, media_bytes__lte=allowance - charge).update(
                media_bytes=models.F("media_bytes") + charge):
            return count
        with transaction.atomic():
            sent = Trial.objects.select_for_update().filter(pk=self.pk).values_list("media_bytes", flat=True).get()
            charged = max(0, min(charge, allowance - sent))
            granted = min(count, charged * size // largest)
            if granted:
                Trial.objects.filter(pk=self.pk).update(media_bytes=sent + charged)
        return granted

    def start(self, now, reading=None):
        """The Play press: only on the current trial, once, and only once the pages before it were read."""
        if self.index != self.participant.trials_answered:
            raise NotCurrent("this is not the current trial")
        if self.started_at is not None or not self.may_stream():
            raise AlreadyStarted("this video has already been started")
        self.participant.check_reached(self)
        boot, offset = (reading.boot, reading.offset_s) if reading is not None else ("", None)
        if Trial.objects.filter(pk=self.pk, started_at__isnull=True, answered_at__isnull=True,
                                media_closed=False).update(started_at=now, started_boot=boot,
                                                           started_offset_s=offset):
            self.started_at, self.started_boot, self.started_offset_s = now, boot, offset

    def record_events(self, batches, now, ended=False):
        """Appends the client's batches of events not stored yet, under the trial's row lock, so racing or repeated
        requests lose none and store none twice. A client's 'ended' is kept as its claim, with the server's time;
        it decides nothing."""
        if self.answered_at is not None:
            raise AlreadyAnswered("this trial has already been answered")
        with transaction.atomic():
            stored = LOCKED_EVENTS.first(self.pk)
            if stored.answered_at is not None:
                raise AlreadyAnswered("this trial has already been answered")
            events, ids = _new(stored.event_batches, batches)
            if ended and (events or not any(b.id for b in batches)):
                events.append({"type": "ended-posted", "server": now.isoformat()})
            Trial.objects.filter(pk=self.pk).update(client_events=_appended(stored.client_events, events),
                                                    event_batches=ids)

    def answerable_from(self, reading=None):
        """When the started clip can have ended, less a tolerance for the player's clock (as the wall clock reads
        now: a jump since the start is taken out)."""
        return self.clip_end(reading) - timedelta(seconds=settings.ANSWER_TOLERANCE_S)

    def side_for(self, choice, now, reading=None):
        """The side a choice names, if this trial may take it now; refuses it otherwise, before any lock is taken.
        An identical repeat of a stored answer is accepted, a different one refused."""
        if not isinstance(choice, str) or choice not in CHOICES:
            raise InvalidChoice("choice must be A or B")
        side = CHOICES[choice]
        if self.answered_at is not None:
            if side == self.chosen_side:
                return side
            raise AlreadyAnswered("this trial has already been answered")
        if self.started_at is None:
            raise NotStarted("the video has not been started")
        earliest = self.answerable_from(reading)
        if now < earliest:
            wait_ms = int((earliest - now).total_seconds() * 1000) + 50
            raise TooEarly("the video has not finished yet", retry_after_ms=wait_ms)
        return side

    def answer(self, choice, now, batches=(), user_agent="", reading=None):
        """Stores the answer once and moves the participant on: flagged after too many failed checks, completed
        at the end. An identical repeat is accepted; anything else for an answered trial is refused."""
        from .models import Participant  # here, not above: models imports this module

        side = self.side_for(choice, now, reading)
        if self.answered_at is not None:  # an identical repeat of a stored answer
            return
        with transaction.atomic():
            # Every answer of one participant passes its row's lock, so what is read below is the last committed state.
            stored = LOCKED_ANSWER.first(self.pk)
            participant = stored.participant
            if self.index < participant.trials_answered:
                if stored.chosen_side != side:
                    raise AlreadyAnswered("this trial has already been answered")
                return
            if self.index > participant.trials_answered:
                raise NotCurrent("this is not the current trial")
            participant.check_taking_part()
            ended_at = stored.ended_at if stored.ended_at is not None else min(now, self.clip_end(reading))
            events, ids = _new(stored.event_batches, batches)
            Trial.objects.filter(pk=self.pk, answered_at__isnull=True).update(
                chosen_side=side, answered_at=now, user_agent=user_agent[:500].replace("\x00", ""),
                ended_at=ended_at, client_events=_appended(stored.client_events, events), event_batches=ids)
            failures = participant.attention_failures + (
                not self.task.tested and side != self.stimulus.target_side)
            update = {"last_seen_at": now, "attention_failures": failures, "trials_answered": self.index + 1}
            if failures >= self.participant.study.max_attention_failures:
                update.update(status=Participant.FLAGGED, completed_at=now)
            elif self.index + 1 >= participant.trials_total:
                update.update(status=Participant.COMPLETED, completed_at=now)
            Participant.objects.filter(pk=participant.pk).update(**update)


# The rows the events and the answer lock and read (the lock: PostgreSQL's FOR UPDATE; SQLite's transaction).
LOCKED_EVENTS = Lookup(lambda pk: Trial.objects.select_for_update().only(
    "client_events", "event_batches", "answered_at").filter(pk=pk)[:1], 2**31 - 3)
# The answer locks its trial's row and its participant's in one query (one round trip on PostgreSQL).
LOCKED_ANSWER = Lookup(lambda pk: Trial.objects.select_for_update().select_related("participant").only(
    "chosen_side", "client_events", "event_batches", "ended_at", *(f"participant__{name}" for name in (
        "status", "trials_answered", "trials_total", "attention_failures"))).filter(pk=pk)[:1], 2**31 - 3)


def _new(stored_ids, batches):
    """The events of the batches not stored yet, and the ids of all stored batches then."""
    ids = list(stored_ids or [])
    events = []
    for batch in batches:
        if not batch.events or (batch.id and batch.id in ids):
            continue
        if batch.id:
            ids.append(batch.id)
        events += batch.events
    return events, ids


def _appended(stored, events):
    """The stored events with these appended; refuses more than MAX_EVENTS in all."""
    stored = stored if isinstance(stored, list) else []
    if len(stored) + len(events) > MAX_EVENTS:
        raise TooManyEvents(f"a trial keeps at most {MAX_EVENTS} events")
    return stored + list(events)
