"""Studies, their stimuli, participants and trials. Every answer is a Trial row, written as it happens.

The study's rules live on the models and their managers, beside the fields they read and write, one module per job:
``texts`` (a new study's texts), ``refusals`` (what the rules refuse, each with its HTTP status), ``identity`` (the
platform's request parameters), ``enrolment`` (who takes part, and their trials), ``trials`` (the trial state
machine). They take the time as an argument, so tests can fix it. Everything is importable from here as well.
"""
import hashlib
import hmac
import secrets
from collections import Counter
from datetime import timedelta

from django.conf import settings
from django.core import signing
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models, transaction
from django.db.models import Count, Min, OuterRef, Q, Subquery
from django.urls import reverse

from stimuli import tasks

from . import design, soundcheck, texts
from .blocks import BLOCKS, BY_NAME, COUNTS, DRAWS_ON, question_field
from .enrolment import ParticipantQuerySet
from .identity import ID_MAX_LENGTH, MTURK_SUBMIT_HOSTS, Identity
from .lookups import Lookup
from .refusals import (
    AlreadyAnswered,
    AlreadyStarted,
    AlreadyTookPart,
    BadBody,
    BadIdentity,
    BodyTooLarge,
    InvalidChoice,
    InvalidCount,
    MediaRefused,
    NoSoundCheck,
    NoSuchTrial,
    NotCurrent,
    NotStarted,
    OffPath,
    ParticipationEnded,
    Refused,
    TooEarly,
    TooLateToUndo,
    TooManyEnrolments,
    TooManyEvents,
    UnknownHit,
    UnknownParticipant,
    WrongToken,
)
from .trials import CHOICES, MAX_EVENT_CHARS, MAX_EVENTS, SIDES, Trial

__all__ = [
    "CHOICES", "MAX_EVENTS", "MAX_EVENT_CHARS", "MTURK_SUBMIT_HOSTS", "SIDES", "TASKS", "AlreadyAnswered",
    "AlreadyStarted", "AlreadyTookPart", "BadBody", "BadIdentity", "BodyTooLarge", "Hit", "Identity", "InvalidChoice",
    "InvalidCount", "MediaRefused", "NoSoundCheck", "NoSuchTrial", "NotCurrent", "NotStarted", "OffPath", "Participant",
    "ParticipationEnded", "Refused", "Stimulus", "Study", "TooEarly", "TooLateToUndo", "TooManyEnrolments",
    "TooManyEvents", "Trial", "UnknownHit", "UnknownParticipant", "WrongToken",
]

TASKS = [(task.name, task.title) for task in tasks.TASKS]
# What a trial takes beyond its clip (reading the question, choosing), and the pages before the first trial.
SECONDS_PER_ANSWER = 8
SECONDS_BEFORE_TRIALS = 150
UNDO_DECLINE_MINUTES = 30


class Study(models.Model):
    PLATFORMS = [("mturk", "Amazon Mechanical Turk"), ("prolific", "Prolific"), ("pilot", "pilot link")]

    slug = models.SlugField(unique=True)
    title = models.CharField(max_length=200, default=texts.TITLE)
    description = models.TextField(default=texts.DESCRIPTION)
    platform = models.CharField(max_length=10, choices=PLATFORMS, default="pilot")
    created_at = models.DateTimeField(auto_now_add=True)
    OPEN, PAUSED, CLOSED = "open", "paused", "closed"
    STATES = [(OPEN, "open"), (PAUSED, "paused"), (CLOSED, "closed")]
    state = models.CharField(max_length=6, choices=STATES, default=OPEN, help_text=(
        "Open: takes newcomers. Paused: newcomers are asked to come back later. Closed: takes no newcomers. "
        "Either way those already inside finish."))
    target_participants = models.PositiveIntegerField(
        null=True, blank=True, help_text="How many participants the study needs: the dashboard's target.")
    consent_text = models.TextField(default=texts.CONSENT)
    instructions_text = models.TextField(default=texts.INSTRUCTIONS)
    question_turing = models.TextField(default=tasks.TURING.question)
    question_match = models.TextField(default=tasks.MATCH.question)
    completion_code = models.CharField(max_length=40, default="")
    prolific_completion_url = models.URLField(blank=True, default="")
    training_turing = models.PositiveIntegerField(default=3)
    training_match = models.PositiveIntegerField(default=3)
    turing = models.PositiveIntegerField(default=20)
    match = models.PositiveIntegerField(default=10)
    attention = models.PositiveIntegerField(default=2)
    max_attention_failures = models.PositiveIntegerField(default=2)
    manifest = models.JSONField(default=dict, blank=True, help_text="The render settings and credit, as imported.")
    equivalence_margin = models.FloatField(
        default=0.05, validators=[MinValueValidator(0.001), MaxValueValidator(0.499)],
        help_text="Task 1 counts as indistinguishable when its rate lies within 50 % ± this margin (0.05 = ±5 pp). "
                  "Fix it before data collection; the analysis reads it from the export's study.json.")
    margin_justification = models.TextField(
        blank=True, default="", help_text="Why this margin, written before data collection; the report quotes it.")
    # The pre-declared response-validity rules; the analysis reads them from the export's study.json (blank: the
    # rule is not applied), and its options override them for a sensitivity run.
    max_side_share = models.FloatField(
        null=True, blank=True, default=0.9, validators=[MinValueValidator(0.501), MaxValueValidator(1.0)],
        help_text="Exclude participants who chose one side in at least this share of their test trials (their answers "
                  "carry no information); blank: not applied.")
    min_median_response_ms = models.FloatField(
        null=True, blank=True, default=200, validators=[MinValueValidator(0)],
        help_text="Exclude participants whose median answer came sooner than this after the clip ended; blank: not "
                  "applied.")
    max_hidden_ms = models.FloatField(
        null=True, blank=True, default=500, validators=[MinValueValidator(0)],
        help_text="Exclude trials whose clip played out of sight (tab hidden, screen covered) longer than this; "
                  "blank: kept.")
    keep_uninformative = models.BooleanField(
        default=False, help_text="Keep participants the two response-validity rules above would exclude.")
    question_attention = models.TextField(default=tasks.ATTENTION.question)
    block_training_turing = models.TextField(default=tasks.TURING.training_text)
    block_training_match = models.TextField(default=tasks.MATCH.training_text)
    block_turing = models.TextField(default=tasks.TURING.test_text)
    block_match = models.TextField(default=tasks.MATCH.test_text)
    duration_minutes = models.PositiveIntegerField(
        null=True, blank=True, help_text="The duration the consent and description state; blank: computed from the "
                                         "study's counts and clip lengths.")
    sound_check = models.BooleanField(default=True, help_text="Participants count tones before the practice; "
                                                              "turn off for a silent study.")
    prolific_screened_out_code = models.CharField(
        max_length=40, blank=True, default="",
        help_text="Prolific: the completion code for participants stopped by failed checks; blank: they are asked "
                  "to return the study.")
    min_viewport_px = models.PositiveIntegerField(
        default=800, help_text="Narrower windows (CSS px) are asked to rotate or use a computer.")

    class Meta:
        verbose_name_plural = "studies"

    def __str__(self):
        return self.slug

    def save(self, *args, **kwargs):
        if not self.completion_code:
            self.completion_code = secrets.token_hex(4).upper()
        super().save(*args, **kwargs)

    @classmethod
    def default(cls, name: str):
        """A field's default: what a new study has unless told otherwise."""
        field = cls._meta.get_field(name)
        if not isinstance(field, models.Field):
            raise ValueError(f"{name!r} is not a field of the study")
        return field.default

    def question(self, task: str) -> str:
        """The question the trials of the task named ask; a KeyError naming the known tasks for any other."""
        return getattr(self, question_field(tasks.task(task)))

    def block_text(self, block: str) -> str:
        """The text of the screen before the block named."""
        return getattr(self, BY_NAME[block].text_field)

    def minutes(self):
        """The duration participants are told: the override, or the trials' clip time plus answering and reading."""
        if self.duration_minutes:
            return self.duration_minutes
        seconds = SECONDS_BEFORE_TRIALS
        clip_s = {(task, training): s for task, training, s in self.stimuli.values_list("task", "training").annotate(
            s=models.Avg("duration_s")).order_by().values_list("task", "training", "s")}
        for count, draws_on in DRAWS_ON.items():
            seconds += getattr(self, count) * ((clip_s.get(draws_on) or 0) + SECONDS_PER_ANSWER)
        return max(1, round(seconds / 60))

    def consent(self):
        return self.consent_text.replace("{minutes}", str(self.minutes()))

    def summary(self):
        return self.description.replace("{minutes}", str(self.minutes()))

    @property
    def is_open(self):
        return self.state == self.OPEN

    def participant_url(self, request=None):
        """The link to hand out: SITE_URL's host, else the host the request came to (links.site_url)."""
        from .links import site_url

        return site_url(request) + reverse("entry", args=[self.slug])

    def counts(self):
        """{count: n} for every count in blocks.COUNTS: how many trials of each block, and attention checks."""
        return {name: getattr(self, name) for name in COUNTS}

    def candidates(self):
        # The renderer's per-side figures are the largest field and the design never reads them.
        return [design.Candidate.of(s) for s in Stimulus.objects.filter(study=self).defer("sides")]

    def pair_counts(self, now, exclude=None, candidates=None):
        """{pair: how many participants still active were given it}, leaving out ``exclude``. ``candidates``: the
        study's (Study.candidates()), when already read: their pairs then need no query of their own."""
        active = Participant.objects.active(now).filter(study=self, is_test=False)
        if exclude is not None:
            active = active.exclude(pk=exclude.pk)
        # Counted per stimulus and summed per pair here: grouping the trials by their stimulus's pair in the database
        # joins every active trial to its stimulus, under the study's lock.
        pair_of = ({c.stimulus.pk: c.pair for c in candidates} if candidates is not None
                   else dict(self.stimuli.values_list("id", "pair")))
        counts: Counter[str] = Counter()
        for stimulus, n in (Trial.objects.filter(participant__in=active).order_by().values_list("stimulus_id")
                            .annotate(n=Count("id")).values_list("stimulus_id", "n")):
            counts[pair_of[stimulus]] += n
        return dict(counts)


class Stimulus(models.Model):
    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="stimuli")
    key = models.CharField(max_length=40, help_text="The renderer's opaque id.")
    pair = models.CharField(max_length=40)
    task = models.CharField(max_length=10, choices=TASKS)
    training = models.BooleanField(default=False)
    speaker = models.CharField(max_length=100)
    fragment = models.CharField(max_length=100)
    start_s = models.FloatField(default=0.0)
    duration_s = models.FloatField()
    left = models.CharField(max_length=100)
    right = models.CharField(max_length=100)
    target_side = models.CharField(max_length=5, choices=SIDES)
    mismatch_fragment = models.CharField(max_length=100, blank=True, default="")
    mismatch_start_s = models.FloatField(null=True, blank=True, help_text="Where the mismatched side starts.")
    mp4 = models.CharField(max_length=300, help_text="Path below MEDIA_ROOT.")
    webm = models.CharField(max_length=300, blank=True, default="")
    poster = models.CharField(max_length=300, blank=True, default="")
    contact = models.CharField(max_length=300, blank=True, default="", help_text=(
        "Its contact-sheet row (frames across the clip, labelled): for experimenters only."))
    sides = models.JSONField(default=dict, blank=True, help_text=(
        "Per side (left, right): the condition shown there and the renderer's figures for it (frames, "
        "hand_outside_frames, finger_snaps, frames at each joint limit), as the manifest has them."))
    checked_at = models.DateTimeField(null=True, blank=True, help_text="When the experimenter marked it checked.")
    checked_by = models.CharField(max_length=150, blank=True, default="")

    class Meta:
        constraints = [models.UniqueConstraint(fields=["study", "key"], name="unique_stimulus_key")]
        verbose_name_plural = "stimuli"

    def __str__(self):
        return f"{self.study.slug}/{self.pair}/{self.target_side}"

    @property
    def window(self):
        """The stretch of speech heard: the same window in two trials means the same audio and motion."""
        return (self.speaker, self.fragment, round(self.start_s, 3))

    @property
    def system(self):
        """The generated condition judged: in task 1 the side that isn't the ground truth (the target), in task 2
        both sides' system; none for attention checks."""
        target = tasks.task(self.task).target
        if target == tasks.GROUND_TRUTH:
            return self.right if self.target_side == "left" else self.left
        return self.left if target is None else ""


def completion_code():
    return secrets.token_hex(5).upper()


class Participant(models.Model):
    CONSENTED, STARTED, COMPLETED, SUBMITTED, FLAGGED, DECLINED = (
        "consented", "started", "completed", "submitted", "flagged", "declined")
    STATUSES = [(s, s) for s in (CONSENTED, STARTED, COMPLETED, SUBMITTED, FLAGGED, DECLINED)]
    REACHED_THE_END = (COMPLETED, SUBMITTED, FLAGGED)  # every trial answered, or stopped by failed checks
    ANSWERED_EVERY_TRIAL = (COMPLETED, SUBMITTED)
    STOPPED = (FLAGGED, DECLINED)  # no more answers are taken

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="participants")
    public_id = models.CharField(max_length=64, unique=True, default=secrets.token_hex)
    platform = models.CharField(max_length=10, choices=Study.PLATFORMS)
    worker_id = models.CharField(max_length=ID_MAX_LENGTH, blank=True, default="",
                                 help_text="MTurk WorkerId or Prolific PID; exports show only a keyed hash.")
    assignment_id = models.CharField(max_length=ID_MAX_LENGTH, blank=True, default="")
    hit_id = models.CharField(max_length=ID_MAX_LENGTH, blank=True, default="")
    session_id = models.CharField(max_length=ID_MAX_LENGTH, blank=True, default="", help_text="Prolific SESSION_ID")
    platform_study_id = models.CharField(max_length=ID_MAX_LENGTH, blank=True, default="",
                                         help_text="Prolific STUDY_ID")
    turk_submit_to = models.URLField(blank=True, default="")
    assignment_released = models.BooleanField(default=False, help_text=(
        "Set by mturk_reconcile when the assignment expired unsubmitted: a new one may take over."))
    completion_code = models.CharField(max_length=20, default=completion_code, help_text=(
        "This participant's own code (Prolific's study-wide one is on the study)."))
    status = models.CharField(max_length=10, choices=STATUSES, default=CONSENTED)
    seed = models.BigIntegerField(help_text="Seeds this participant's design, so it can be reproduced.")
    created_at = models.DateTimeField()
    started_at = models.DateTimeField(null=True, blank=True)
    completed_at = models.DateTimeField(null=True, blank=True)
    submitted_at = models.DateTimeField(null=True, blank=True)
    last_seen_at = models.DateTimeField()
    attention_failures = models.PositiveIntegerField(default=0)
    trials_total = models.PositiveIntegerField(default=0)
    trials_answered = models.PositiveIntegerField(
        default=0, help_text="Answers come in order, so this is also the index of the trial to answer next.")
    user_agent = models.TextField(blank=True, default="")
    address = models.CharField(max_length=16, blank=True, default="", db_index=True, help_text=(
        "A keyed hash of the address the participant enrolled from: counts enrolments per address; never exported."))
    block_seen = models.CharField(max_length=20, blank=True, default="",
                                  help_text="The block whose screen the participant last read.")
    sound_check_tones = models.PositiveSmallIntegerField(null=True, blank=True,
                                                         help_text="The count the current attempt's audio holds.")
    sound_check_attempts = models.PositiveSmallIntegerField(default=0)
    sound_check_passed = models.BooleanField(null=True, blank=True)
    is_test = models.BooleanField(default=False, verbose_name="test run", help_text=(
        "A preview or a pilot by the experimenter: never counted in the allocation, the dashboard's counts or the "
        "exports (unless they are asked to include test runs)."))

    objects = ParticipantQuerySet.as_manager()

    class Meta:
        constraints = [models.UniqueConstraint(fields=["study", "worker_id"], condition=~Q(worker_id=""),
                                               name="one_participation_per_worker")]

    def __str__(self):
        return f"{self.study.slug}/{self.pseudonym}"

    @property
    def pseudonym(self):
        """A keyed hash of the worker id (or of the public id for pilots): the only id exports show."""
        key = settings.EXPORT_KEY.encode()
        return hmac.new(key, f"{self.study_id}:{self.worker_id or self.public_id}".encode(),
                        hashlib.sha256).hexdigest()[:16]

    @property
    def token(self):
        return signing.dumps(self.public_id, salt="participant")

    @staticmethod
    def public_id_from_token(token):
        """The public id a token carries, or None if it is forged or expired."""
        try:
            return signing.loads(token, salt="participant", max_age=settings.PARTICIPANT_TOKEN_MAX_AGE)
        except signing.BadSignature:
            return None

    @classmethod
    def from_token(cls, token):
        """The participant a token names, or None if it is forged, expired or unknown."""
        public_id = cls.public_id_from_token(token)
        return PARTICIPANT_BY_PUBLIC_ID.first(public_id) if isinstance(public_id, str) else None

    def current_trial(self):
        """The first trial not yet answered, or None when all are."""
        if self.trials_answered >= self.trials_total:
            return None
        trial = CURRENT_TRIAL.first(self.pk, self.trials_answered)
        if trial is None:
            raise Trial.DoesNotExist(f"participant {self.pk} has no trial {self.trials_answered}")
        trial.participant = self
        return trial

    def seen(self, now):
        """Keeps the allocation counted; written at most every 15 s, since every write takes SQLite's lock."""
        if now - self.last_seen_at >= timedelta(seconds=15):
            Participant.objects.filter(pk=self.pk).update(last_seen_at=now)

    def start(self, now):
        if self.status == self.CONSENTED:
            self.status, self.started_at = self.STARTED, now
            self.save(update_fields=["status", "started_at"])

    def check_taking_part(self):
        if self.status in self.STOPPED:
            raise ParticipationEnded("this participation has ended")

    def check_reached(self, trial):
        """Refuses a trial's start until the pages before it were done: the instructions, the sound check (when the
        study has one) and the screen of the trial's block."""
        if self.status != self.STARTED:
            raise OffPath("the instructions come before the first video")
        if self.needs_sound_check():
            raise OffPath("the sound check comes before the first video")
        if self.block_seen != trial.block:
            raise OffPath("the screen before this part comes before its first video")

    @property
    def code(self):
        """The completion code this participant is shown: their own, or the study's for a row that has none."""
        return self.completion_code or self.study.completion_code

    def submit_url(self):
        """Where the done page posts the HIT: the participant's allowed turkSubmitTo, else the sandbox."""
        host = self.turk_submit_to.rstrip("/")
        return (host if host in MTURK_SUBMIT_HOSTS else MTURK_SUBMIT_HOSTS[1]) + "/mturk/externalSubmit"

    def needs_sound_check(self):
        return self.study.sound_check and self.sound_check_passed is None

    def sound_check_count(self):
        """The tones in the current attempt's audio, drawn when the attempt begins."""
        if self.sound_check_tones is None:
            self.sound_check_tones = soundcheck.draw_count()
            Participant.objects.filter(pk=self.pk).update(sound_check_tones=self.sound_check_tones)
        return self.sound_check_tones

    def answer_sound_check(self, answer, now):
        """Counts an attempt: passed, a new audio for the next attempt, or the participation ended as after failed
        attention checks once the attempts are used up. True when passed."""
        if self.status != self.STARTED or not self.needs_sound_check() or self.sound_check_tones is None:
            raise NoSoundCheck("there is no sound check to answer")
        try:
            heard = int(answer)
        except (TypeError, ValueError):
            raise InvalidCount("the count must be a whole number") from None
        with transaction.atomic():  # under the row's lock: each drawn count takes one guess, however many race
            current = Participant.objects.select_for_update().only(
                "status", "sound_check_tones", "sound_check_attempts", "sound_check_passed").get(pk=self.pk)
            self.status, self.sound_check_tones = current.status, current.sound_check_tones
            self.sound_check_attempts, self.sound_check_passed = (current.sound_check_attempts,
                                                                  current.sound_check_passed)
            if self.status != self.STARTED or not self.needs_sound_check() or self.sound_check_tones is None:
                raise NoSoundCheck("there is no sound check to answer")
            self.sound_check_attempts += 1
            update = ["sound_check_attempts", "sound_check_tones", "sound_check_passed"]
            if heard == self.sound_check_tones:
                self.sound_check_passed = True
            elif self.sound_check_attempts >= soundcheck.ATTEMPTS:
                self.sound_check_passed, self.status, self.completed_at = False, self.FLAGGED, now
                update += ["status", "completed_at"]
            self.sound_check_tones = None
            self.save(update_fields=update)
        return bool(self.sound_check_passed)

    def block_screen(self, trial):
        """The block whose screen comes before this trial, or None once it has been read."""
        return None if trial.block == self.block_seen else BY_NAME[trial.block]

    def see_block(self, block):
        self.block_seen = block
        self.save(update_fields=["block_seen"])

    def undo_decline(self, now):
        """A misclicked decline, taken back from the page that followed it: consented, with trials allocated."""
        if self.status != self.DECLINED or now - self.created_at > timedelta(minutes=UNDO_DECLINE_MINUTES):
            raise TooLateToUndo("this decline can no longer be undone")
        candidates = self.study.candidates()
        with transaction.atomic():
            Study.objects.select_for_update().filter(pk=self.study_id).values_list("pk").first()
            if Participant.objects.select_for_update().filter(pk=self.pk).values_list("status", flat=True).get() \
                    != self.DECLINED:
                return  # undone by a request that took the lock first (a double click, two tabs)
            self.status, self.last_seen_at = self.CONSENTED, now
            self.save(update_fields=["status", "last_seen_at"])
            self.allocate(now, candidates)

    def mark_submitted(self, now):
        """The platform was told the participant finished (MTurk's form, Prolific's return link)."""
        if self.status == self.COMPLETED:
            self.status, self.submitted_at = self.SUBMITTED, now
            self.save(update_fields=["status", "submitted_at"])
            return True
        return False

    def allocate(self, now, candidates=None):
        """Creates this participant's trials: the study's counts of the least-shown pairs (studyapp.design).
        ``candidates``: the study's (Study.candidates()), when read before the study's lock was taken."""
        candidates = self.study.candidates() if candidates is None else candidates
        shown = self.study.pair_counts(now, exclude=self, candidates=candidates)
        plan = design.design(candidates, self.study.counts(), shown, self.seed)
        seen = set()
        trials = []
        repeats = design.motion_seen([design.Candidate.of(stimulus) for _, stimulus in plan])
        for i, ((block, stimulus), motion_seen) in enumerate(zip(plan, repeats)):
            window = stimulus.window
            trials.append(Trial(participant=self, index=i, block=block, stimulus=stimulus, window_seen=window in seen,
                                motion_seen=motion_seen))
            seen.add(window)
        Trial.objects.bulk_create(trials)
        self.trials_total = len(plan)
        self.save(update_fields=["trials_total"])


# What the participant's pages read of the participant and their study, and of the current trial, and no more: the
# ORM's work on a query grows with its columns (a study has ~50), and these run on every page.
PAGE_FIELDS = (
    "study", "public_id", "platform", "worker_id", "assignment_id", "turk_submit_to", "completion_code", "status",
    "seed", "created_at", "last_seen_at", "attention_failures", "trials_total", "trials_answered", "block_seen",
    "sound_check_tones", "sound_check_attempts", "sound_check_passed", *(f"study__{name}" for name in (
        "slug", "title", "platform", "state", "sound_check", "min_viewport_px", "max_attention_failures",
        "completion_code", "prolific_completion_url", "prolific_screened_out_code", "instructions_text", *COUNTS,
        *(question_field(task) for task in tasks.TASKS), *(block.text_field for block in BLOCKS))))
TRIAL_PAGE_FIELDS = (
    "participant_id", "index", "block", "stimulus", "media_token", "served_at", "started_at", "ended_at",
    "answered_at", "media_closed", "interrupted", "started_boot", "started_offset_s", "stimulus__task",
    "stimulus__duration_s", "stimulus__webm", "stimulus__poster", "stimulus__target_side")
PARTICIPANT_BY_PUBLIC_ID = Lookup(
    lambda public_id: Participant.objects.select_related("study").only(*PAGE_FIELDS).filter(public_id=public_id)[:1],
    "\x00public_id")


def _block_place():
    """The first index and the number of trials of the trial's block, for the page's "Video 2 of 8": in the trial's
    own query, not a round trip of their own."""
    block = Trial.objects.filter(participant_id=OuterRef("participant_id"), block=OuterRef("block")).order_by() \
        .values("participant_id")
    return {"block_first": Subquery(block.annotate(first=Min("index")).values("first")),
            "block_total": Subquery(block.annotate(total=Count("id")).values("total"))}


CURRENT_TRIAL = Lookup(
    lambda participant, index: Trial.objects.select_related("stimulus").only(*TRIAL_PAGE_FIELDS).annotate(
        **_block_place()).filter(participant_id=participant, index=index)[:1], 2**31 - 3, 2**31 - 2)


class Hit(models.Model):
    """An MTurk HIT created for a study, in the sandbox or live."""

    study = models.ForeignKey(Study, on_delete=models.CASCADE, related_name="hits")
    hit_id = models.CharField(max_length=ID_MAX_LENGTH, unique=True)
    hit_type_id = models.CharField(max_length=100, blank=True, default="")
    live = models.BooleanField(default=False)
    url = models.URLField()
    reward = models.CharField(max_length=20)
    assignments = models.PositiveIntegerField()
    qualification_type_id = models.CharField(max_length=100, blank=True, default="")
    assignment_duration_s = models.PositiveIntegerField(default=3600)
    created_at = models.DateTimeField(auto_now_add=True)

    def __str__(self):
        return f"{self.hit_id} ({'live' if self.live else 'sandbox'})"
