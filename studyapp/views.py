"""Participant pages: entry, consent, instructions, trials, media, completion.

They run inside MTurk's iframe, where Safari drops third-party cookies: no session or
CSRF cookie is used; a signed participant token in the URL and body identifies the
participant. Nothing sent before an answer names a condition.
"""
import json
import logging
import math
from functools import wraps

from django.conf import settings
from django.db import OperationalError
from django.http import Http404, HttpResponse, JsonResponse
from django.shortcuts import redirect, render
from django.templatetags.static import static
from django.urls import reverse
from django.utils import timezone
from django.views.decorators.cache import never_cache
from django.views.decorators.clickjacking import xframe_options_exempt
from django.views.decorators.csrf import csrf_exempt
from django.views.decorators.http import require_GET, require_http_methods, require_POST

from . import clock, media, path, soundcheck, testruns
from .enrolment import address_key, client_address
from .identity import PARAMETERS, Identity
from .lookups import Lookup
from .models import Participant, Study, Trial
from .refusals import (
    AlreadyTookPart,
    BadBody,
    BadIdentity,
    BodyTooLarge,
    InvalidCount,
    MediaRefused,
    NoSoundCheck,
    NoSuchTrial,
    Refused,
    TooEarly,
    TooLateToUndo,
    TooManyEnrolments,
    UnknownHit,
    UnknownParticipant,
    WrongToken,
)
from .trials import event_batches

log = logging.getLogger("studyapp")

PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"
MAX_BODY = 16 * 1024
MAX_DEPTH = 8  # of JSON nesting in a body: the page sends 3


def participant_page(view):
    """Frameable by MTurk's worker hosts only, never cached, no cookies needed."""
    @wraps(view)
    def wrapped(request, *args, **kwargs):
        response = view(request, *args, **kwargs)
        response["Content-Security-Policy"] = (
            f"frame-ancestors {settings.MTURK_FRAME_ANCESTORS}; default-src 'self'; media-src 'self'; "
            "img-src 'self'; style-src 'self'; script-src 'self'; form-action 'self' https:; base-uri 'none'")
        return response
    return xframe_options_exempt(csrf_exempt(never_cache(wrapped)))


def _message(request, study, page, title, message, status=200):
    """A page that ends the participant's path; ``page`` is its data-page marker."""
    return render(request, "studyapp/message.html", {"study": study, "page": page, "title": title,
                                                      "message": message}, status=status)


# The study a link names, without its manifest (which can be large).
STUDY_BY_SLUG = Lookup(lambda slug: Study.objects.defer("manifest").filter(slug=slug)[:1], "\x00slug")


@participant_page
@require_http_methods(["GET", "POST"])
def entry(request, slug):
    study = STUDY_BY_SLUG.first(slug)
    if study is None:
        raise Http404("no such study")
    data = request.POST if request.method == "POST" else request.GET
    if data.get("assignmentId") == PREVIEW or (data.get("assignmentId") and not data.get("workerId")):
        return render(request, "studyapp/preview.html", {"study": study})
    preview = testruns.is_preview(data, study)
    try:
        identity = Identity("pilot") if preview else Identity.from_parameters(data)
        if study.platform != "pilot" and identity.platform != study.platform and not preview:
            return _message(request, study, "incomplete", "This link is incomplete",
                            "Please open the study from the platform that sent you here.", status=400)
        if identity.platform == "mturk" and study.hits.exists() and not study.hits.filter(
                hit_id=identity.hit_id).exists():
            return _message(request, study, "unknown-hit", "This HIT is not part of this study",
                            "The link names a HIT this study was not published under. Please open the study from "
                            "its HIT on Mechanical Turk.", status=UnknownHit.status)
        participant = Participant.objects.returning(study, identity)
    except BadIdentity as error:
        return _message(request, study, "incomplete", "This link is incomplete", f"{error}.", status=400)
    except AlreadyTookPart:
        return _taken_part(request, study)
    if participant:
        return redirect("participant", token=participant.token)
    if study.state == Study.PAUSED and not preview:
        return _message(request, study, "paused", "This study is not open right now",
                        "Thank you for your interest. The study is paused for a while; please come back later.")
    if study.state != Study.OPEN and not preview:
        return _message(request, study, "closed", "This study is closed",
                        "Thank you for your interest; the study takes no new participants.")
    if request.method == "GET":
        return render(request, "studyapp/consent.html", {"study": study, "identity": identity, "fields": {
            k: v for k, v in data.items() if k in PARAMETERS or (preview and k == testruns.PREVIEW_FIELD)}})
    declined = data.get("consent") != "yes"
    try:
        participant = Participant.objects.enroll(study, identity, timezone.now(),
                                                 request.headers.get("User-Agent", ""), declined,
                                                 address_key(client_address(request)), test=preview)
    except AlreadyTookPart:  # the same worker enrolling under another session at the same moment
        return _taken_part(request, study)
    except TooManyEnrolments as error:
        return _message(request, study, "busy", "Too many people are starting from your network",
                        f"Our limit is {error}. Please try again in a few minutes.", status=TooManyEnrolments.status)
    return redirect("participant", token=participant.token)


def _taken_part(request, study):
    return _message(request, study, "taken-part", "You have already taken part",
                    "Our records show that you have already taken part in this study, under another "
                    "assignment or session. Thank you; you cannot take it again.", status=409)


def _participant_or_404(token):
    participant = Participant.from_token(token)
    if participant is None:
        raise Http404("unknown or expired participant link")
    return participant


@participant_page
@require_GET
def participant(request, token):
    participant = _participant_or_404(token)
    study, now = participant.study, timezone.now()
    participant.seen(now)
    if participant.status == Participant.DECLINED:
        return render(request, "studyapp/declined.html", {"study": study, "token": token})
    if participant.status == Participant.FLAGGED:
        return render(request, "studyapp/ended.html", {"study": study, "participant": participant})
    if participant.status == Participant.CONSENTED:
        return render(request, "studyapp/instructions.html", {"study": study, "token": token})
    if participant.needs_sound_check():
        participant.sound_check_count()  # drawn before the audio is asked for; never on the page
        return render(request, "studyapp/soundcheck.html", {
            "study": study, "token": token, "attempt": participant.sound_check_attempts + 1,
            "attempts": soundcheck.ATTEMPTS})
    trial = participant.current_trial()
    if trial is None:
        return _finished(request, participant, token)
    block = participant.block_screen(trial)
    if block is not None:
        return render(request, "studyapp/block.html", {
            "study": study, "token": token, "screen": block, "part": path.part(block),
            "text": study.block_text(block.name), "question": study.question(block.task.name),
            "example": path.example_poster(participant, block)})
    reading = clock.read()
    trial.serve(now, reading)
    return render(request, "studyapp/trial.html", {
        "study": study, "token": token, "trial": trial, "position": path.position(trial),
        "question": study.question(trial.task.name),
        "training": trial.training,
        "playable": trial.may_stream() and trial.started_at is None,
        "resumed": trial.started_at is not None,
        "config": {"token": token, "wait_ms": _remaining_ms(trial, now, reading)},
    })


def _remaining_ms(trial, now, reading):
    if trial.started_at is None:
        return None
    return max(0, int((trial.answerable_from(reading) - now).total_seconds() * 1000))


def _finished(request, participant, token):
    study = participant.study
    context = {"study": study, "participant": participant, "token": token, "completion_code": participant.code}
    if participant.platform == "mturk":
        context["submit_url"] = participant.submit_url()
    elif participant.platform == "prolific" and study.prolific_completion_url:
        context["redirect_url"] = study.prolific_completion_url
    return render(request, "studyapp/done.html", context)


@participant_page
@require_POST
def instructions_done(request, token):
    participant = _participant_or_404(token)
    participant.start(timezone.now())
    return redirect("participant", token=token)


@participant_page
@require_GET
def soundcheck_audio(request, token):
    participant = _participant_or_404(token)
    if not participant.needs_sound_check():
        raise Http404("no sound check")
    audio = soundcheck.tones_wav(participant.sound_check_count(), [participant.seed, participant.sound_check_attempts])
    return HttpResponse(audio, content_type="audio/wav")


@participant_page
@require_POST
def soundcheck_answer(request, token):
    participant = _participant_or_404(token)
    try:
        participant.answer_sound_check(request.POST.get("count"), timezone.now())
    except InvalidCount as error:
        return _message(request, participant.study, "invalid", "Please enter a number", str(error),
                        status=InvalidCount.status)
    except NoSoundCheck:  # an old form sent again: the participant's page says where they are
        pass
    return redirect("participant", token=token)


@participant_page
@require_POST
def block_done(request, token):
    participant = _participant_or_404(token)
    trial = participant.current_trial()
    if trial is not None and request.POST.get("block") == trial.block:
        participant.see_block(trial.block)
    return redirect("participant", token=token)


@participant_page
@require_POST
def undo_decline(request, token):
    participant = _participant_or_404(token)
    try:
        participant.undo_decline(timezone.now())
    except TooLateToUndo as error:
        return _message(request, participant.study, "declined", "Thank you", str(error),
                        status=TooLateToUndo.status)
    return redirect("participant", token=token)


# What the trial API reads, and no more: compiling a four-table query's columns is most of these requests' cost.
TRIAL_API_FIELDS = (
    "index", "block", "participant_id", "stimulus_id", "started_at", "ended_at", "answered_at", "chosen_side",
    "media_closed", "started_boot", "started_offset_s", "stimulus__task", "stimulus__duration_s",
    "stimulus__target_side", "participant__status", "participant__trials_answered", "participant__block_seen",
    "participant__sound_check_passed", "participant__study_id", "participant__study__max_attention_failures",
    "participant__study__sound_check")


TRIAL_BY_TOKEN = Lookup(
    lambda public_id, index: Trial.objects.select_related("stimulus", "participant__study").only(
        *TRIAL_API_FIELDS).filter(participant__public_id=public_id, index=index)[:1], "\x00public_id", 2**31 - 2)


def _trial(token, index):
    public_id = Participant.public_id_from_token(token)
    if not isinstance(public_id, str):
        raise UnknownParticipant("unknown or expired participant token")
    trial = TRIAL_BY_TOKEN.first(public_id, index)
    if trial is None:
        if not Participant.objects.filter(public_id=public_id).exists():
            raise UnknownParticipant("unknown or expired participant token")
        raise NoSuchTrial("no such trial")
    trial.participant.check_taking_part()
    return trial


def _body(request):
    if len(request.body) > MAX_BODY:
        raise BodyTooLarge("request body too large")
    if not request.body:
        return {}, []
    try:
        body = json.loads(request.body, parse_constant=_no_constant)
    except (ValueError, UnicodeDecodeError):
        raise BadBody("request body is not JSON") from None
    except RecursionError:
        raise BadBody(f"request body is nested more than {MAX_DEPTH} deep") from None
    if not isinstance(body, dict):
        raise BadBody("request body must be a JSON object")
    _check_json(body)
    return body, event_batches(body)


def _no_constant(name):
    raise BadBody(f"request body contains {name}, which is not a JSON number")


def _check_json(value):
    """Refuses what no database can store or a serialiser walk safely: deep nesting, NUL characters, lone
    surrogates, numbers too large to be finite (1e999)."""
    pending = [(value, 1)]
    while pending:
        item, depth = pending.pop()
        if depth > MAX_DEPTH:
            raise BadBody(f"request body is nested more than {MAX_DEPTH} deep")
        if isinstance(item, dict):
            pending.extend((k, depth) for k in item)
            pending.extend((v, depth + 1) for v in item.values())
        elif isinstance(item, list):
            pending.extend((v, depth + 1) for v in item)
        elif isinstance(item, float) and not math.isfinite(item):
            raise BadBody("request body contains a number too large to store")
        elif isinstance(item, str):
            if "\x00" in item:
                raise BadBody("request body contains a NUL character")
            try:
                item.encode()
            except UnicodeEncodeError:  # a lone surrogate (\ud800): no database stores it
                raise BadBody("request body contains an unpaired surrogate") from None


def trial_api(view):
    @wraps(view)
    def wrapped(request, token, index):
        try:
            return view(request, _trial(token, index), *_body(request))
        except Refused as error:
            log.warning("refused %s of trial %s: %s (%s)", request.resolver_match.url_name, index, error,
                        type(error).__name__)
            payload: dict[str, object] = {"error": str(error)}
            if isinstance(error, TooEarly):
                payload["retry_after_ms"] = error.retry_after_ms
            return JsonResponse(payload, status=error.status)
        except OperationalError as error:  # the database locked past its timeout: nothing was stored, so try again
            log.error("database busy on %s of trial %s: %s", request.resolver_match.url_name, index, error)
            return JsonResponse({"error": "the server is busy; please try again", "retry_after_ms": 2000},
                                status=503, headers={"Retry-After": "2"})
    return participant_page(require_POST(wrapped))


@trial_api
def trial_start(request, trial, body, batches):
    trial.start(timezone.now(), clock.read())
    return JsonResponse({"ok": True})


@trial_api
def trial_events(request, trial, body, batches):
    trial.record_events(batches, timezone.now(), ended=bool(body.get("ended")))
    return JsonResponse({"ok": True, "stored": [batch.id for batch in batches if batch.id]})


@trial_api
def trial_answer(request, trial, body, batches):
    token = request.resolver_match.kwargs["token"]
    if body.get("token") != token:
        raise WrongToken("the participant token in the body does not match")
    trial.answer(body.get("choice"), timezone.now(), batches, request.headers.get("User-Agent", ""), clock.read())
    return JsonResponse({"ok": True, "next": reverse("participant", args=[token])})


@require_GET
def favicon(request):
    return redirect(static("studyapp/favicon.svg"), permanent=True)


@require_GET
def healthz(request):
    """A trivial view: the baseline the load benchmark compares the study's pages with."""
    return HttpResponse("ok", content_type="text/plain")


@participant_page
@require_POST
def submitted(request, token):
    _participant_or_404(token).mark_submitted(timezone.now())
    return JsonResponse({"ok": True})


TRIAL_BY_MEDIA_TOKEN = Lookup(
    lambda media_token: Trial.objects.select_related("stimulus").only(
        "started_at", "answered_at", "media_closed", "media_requested_at", "media_bytes", "stimulus__mp4",
        "stimulus__webm", "stimulus__poster").filter(media_token=media_token)[:1], "\x00media_token")


@require_GET
def trial_media(request, media_token, name):
    if "\x00" in media_token:
        raise Http404("no such media")
    trial = TRIAL_BY_MEDIA_TOKEN.first(media_token)
    if trial is None:
        raise Http404("no such media")
    stimulus = trial.stimulus
    files = {"clip.mp4": stimulus.mp4, "clip.webm": stimulus.webm, "poster.jpg": stimulus.poster}
    if name not in files or not files[name]:
        raise Http404("no such media")
    if name == "poster.jpg":
        return media.serve(request, files[name])
    # One allowance for the trial across its files: a WebM then an MP4 is still about one viewing in all.
    size = media.file_size(files[name])
    largest = max(media.file_size(files[clip]) for clip in ("clip.mp4", "clip.webm") if files[clip])
    try:
        trial.check_media(largest)
    except MediaRefused as error:
        log.warning("refused %s: %s", name, error)
        return JsonResponse({"error": str(error)}, status=MediaRefused.status)
    trial.media_requested(timezone.now())
    return media.serve(request, files[name], allow=lambda count: trial.take_media_bytes(count, size, largest))
