"""The trial state machine: a trial is served, started (Play), its clip streamed within an allowance, its events
recorded, and answered once, in order, after its clip can have ended. Each step takes the time as an argument and
refuses what the rules forbid with a ``refusals`` exception, before any lock is taken where it can."""
import secrets
from datetime import timedelta

from django.conf import settings
from django.db import models, transaction

from stimuli import tasks

from .blocks import BLOCKS, BY_NAME
from .refusals import (
    AlreadyAnswered,
    AlreadyStarted,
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


class Trial(models.Model):
    BLOCKS = [(block.name, block.label) for block in BLOCKS]

    participant = models.ForeignKey("Participant", on_delete=models.CASCADE, related_name="trials")
    index = models.PositiveIntegerField()
    block = models.CharField(max_length=20, choices=BLOCKS)
    stimulus = models.ForeignKey("Stimulus", on_delete=models.PROTECT, related_name="trials")
    media_token = models.CharField(max_length=48, unique=True, default=secrets.token_urlsafe)
    served_at = models.DateTimeField(null=True, blank=True)
    media_requested_at = models.DateTimeField(null=True, blank=True)
    media_bytes = models.BigIntegerField(default=0, help_text="Bytes of the clip served, all requests together.")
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

    def serve(self, now):
        """The trial page was shown. Shown again after playback began, the clip is not played again:
        the participant answers from memory, and the trial is marked interrupted if the clip could
        not have finished before the reload."""
        if self.served_at is None:
            self.served_at = now
            self.save(update_fields=["served_at"])
        elif self.started_at is not None and not self.media_closed and self.answered_at is None:
            # The server's clock alone decides: a client's 'ended' event is only its claim.
            self.media_closed = True
            self.interrupted = now < self.clip_end()
            self.ended_at = min(now, self.clip_end())
            self.save(update_fields=["media_closed", "interrupted", "ended_at"])

    def clip_end(self):
        """When the clip, started at started_at, has played to its end (server time)."""
        return self._started() + timedelta(seconds=self.stimulus.duration_s)

    def _started(self):
        if self.started_at is None:
            raise NotStarted("the video has not been started")
        return self.started_at

    def may_stream(self):
        return self.answered_at is None and not self.media_closed

    def media_allowance(self, size):
        """The bytes of a clip of ``size`` bytes this trial may be sent in all: about one file's worth, so that a
        browser's re-requests of a few ranges work but a second viewing does not."""
        return int(size * settings.MEDIA_ALLOWANCE)

    def check_media(self, size):
        """Refuses the clip before Play, after playback was closed or answered, and once its bytes are spent."""
        if self.started_at is None:
            raise MediaRefused("the video is sent only after Play")
        if not self.may_stream():
            raise MediaRefused("this video has already been played")
        if self.media_bytes >= self.media_allowance(size):
            raise MediaRefused("this video has already been sent")

    def media_requested(self, now):
        if self.media_requested_at is None:
            Trial.objects.filter(pk=self.pk, media_requested_at__isnull=True).update(media_requested_at=now)

    def take_media_bytes(self, count, size):
        """How many of ``count`` more bytes may be sent, counted as sent: all while the allowance has room (one
        query), then what is left of it, under the row's lock, so that racing requests never exceed it."""
        allowance = self.media_allowance(size)
        if Trial.objects.filter(pk=self.pk, media_bytes__lte=allowance - count).update(
                media_bytes=models.F("media_bytes") + count):
            return count
        with transaction.atomic():
            sent = Trial.objects.select_for_update().filter(pk=self.pk).values_list("media_bytes", flat=True).get()
            granted = max(0, min(count, allowance - sent))
            if granted:
                Trial.objects.filter(pk=self.pk).update(media_bytes=sent + granted)
        return granted

    def start(self, now):
        """The Play press: only on the current trial, once."""
        if self.index != self.participant.trials_answered:
            raise NotCurrent("this is not the current trial")
        if self.started_at is not None or not self.may_stream():
            raise AlreadyStarted("this video has already been started")
        if Trial.objects.filter(pk=self.pk, started_at__isnull=True, answered_at__isnull=True,
                                media_closed=False).update(started_at=now):
            self.started_at = now

    def record_events(self, events, now, ended=False):
        """Appends the client's events under the trial's row lock, so racing requests lose none. A client's
        'ended' is kept as its claim, with the server's time; it decides nothing."""
        events = list(events)
        if ended:
            events.append({"type": "ended-posted", "server": now.isoformat()})
        if self.answered_at is not None:
            raise AlreadyAnswered("this trial has already been answered")
        with transaction.atomic():
            stored = Trial.objects.select_for_update().filter(pk=self.pk).values("client_events", "answered_at").get()
            if stored["answered_at"] is not None:
                raise AlreadyAnswered("this trial has already been answered")
            Trial.objects.filter(pk=self.pk).update(client_events=_appended(stored["client_events"], events))

    def answerable_from(self):
        """When the started clip can have ended, less a tolerance for the player's clock."""
        return self._started() + timedelta(seconds=self.stimulus.duration_s - settings.ANSWER_TOLERANCE_S)

    def side_for(self, choice, now):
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
        earliest = self.answerable_from()
        if now < earliest:
            wait_ms = int((earliest - now).total_seconds() * 1000) + 50
            raise TooEarly("the video has not finished yet", retry_after_ms=wait_ms)
        return side

    def answer(self, choice, now, events=(), user_agent=""):
        """Stores the answer once and moves the participant on: flagged after too many failed checks, completed
        at the end. An identical repeat is accepted; anything else for an answered trial is refused."""
        from .models import Participant  # here, not above: models imports this module

        side = self.side_for(choice, now)
        if self.answered_at is not None:  # an identical repeat of a stored answer
            return
        with transaction.atomic():
            # Every answer of one participant passes this lock, so what is read below is the last committed state.
            participant = Participant.objects.select_for_update().only(
                "status", "trials_answered", "trials_total", "attention_failures").get(pk=self.participant_id)
            stored = Trial.objects.select_for_update().filter(pk=self.pk).values(
                "chosen_side", "client_events", "ended_at", "media_closed").get()
            if self.index < participant.trials_answered:
                if stored["chosen_side"] != side:
                    raise AlreadyAnswered("this trial has already been answered")
                return
            if self.index > participant.trials_answered:
                raise NotCurrent("this is not the current trial")
            participant.check_taking_part()
            ended_at = stored["ended_at"] if stored["ended_at"] is not None else min(now, self.clip_end())
            Trial.objects.filter(pk=self.pk, answered_at__isnull=True).update(
                chosen_side=side, answered_at=now, user_agent=user_agent[:500].replace("\x00", ""),
                ended_at=ended_at, client_events=_appended(stored["client_events"], events))
            failures = participant.attention_failures + (
                not self.task.tested and side != self.stimulus.target_side)
            update = {"last_seen_at": now, "attention_failures": failures, "trials_answered": self.index + 1}
            if failures >= self.participant.study.max_attention_failures:
                update.update(status=Participant.FLAGGED, completed_at=now)
            elif self.index + 1 >= participant.trials_total:
                update.update(status=Participant.COMPLETED, completed_at=now)
            Participant.objects.filter(pk=participant.pk).update(**update)


def _appended(stored, events):
    """The stored events with these appended; refuses more than MAX_EVENTS in all."""
    stored = stored or []
    if len(stored) + len(events) > MAX_EVENTS:
        raise TooManyEvents(f"a trial keeps at most {MAX_EVENTS} events")
    return stored + events
