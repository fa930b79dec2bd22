"""Participant pages: entry, consent, instructions, trials, media, completion.

They run inside MTurk's iframe, where Safari drops third-party cookies: no session or
CSRF cookie is used; a signed participant token in the URL and body identifies the
participant. Nothing sent before an answer names a condition.
"""
import json
from functools import wraps

from django.conf import settings
from django.http import Http404, HttpResponse, JsonResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.utils import timezone
from django.views.decorators.cache import never_cache
from django.views.decorators.clickjacking import xframe_options_exempt
from django.views.decorators.csrf import csrf_exempt
from django.views.decorators.http import require_GET, require_http_methods, require_POST

from . import flow, media
from .models import Participant, Study, Trial, TrialError

PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"
MAX_BODY = 64 * 1024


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


def _identity(study, data):
    if data.get("workerId") or data.get("assignmentId"):
        return flow.Identity("mturk", worker_id=data.get("workerId", ""), assignment_id=data.get("assignmentId", ""),
                             hit_id=data.get("hitId", ""), turk_submit_to=data.get("turkSubmitTo", ""))
    if data.get("PROLIFIC_PID"):
        return flow.Identity("prolific", worker_id=data.get("PROLIFIC_PID", ""), session_id=data.get("SESSION_ID", ""),
                             platform_study_id=data.get("STUDY_ID", ""))
    return flow.Identity("pilot")


@participant_page
@require_http_methods(["GET", "POST"])
def entry(request, slug):
    study = get_object_or_404(Study, slug=slug)
    data = request.POST if request.method == "POST" else request.GET
    if data.get("assignmentId") == PREVIEW or (data.get("assignmentId") and not data.get("workerId")):
        return render(request, "studyapp/preview.html", {"study": study})
    identity = _identity(study, data)
    if study.platform != "pilot" and identity.platform != study.platform:
        return render(request, "studyapp/message.html", {"study": study, "title": "This link is incomplete",
                      "message": "Please open the study from the platform that sent you here."}, status=400)
    participant = flow.returning(study, identity)
    if participant:
        return redirect("participant", token=participant.token)
    if not study.is_open:
        return render(request, "studyapp/message.html", {"study": study, "title": "This study is closed",
                      "message": "Thank you for your interest; the study takes no new participants."})
    if request.method == "GET":
        return render(request, "studyapp/consent.html", {"study": study, "identity": identity, "fields": {
            k: v for k, v in data.items() if k in ("workerId", "assignmentId", "hitId", "turkSubmitTo",
                                                   "PROLIFIC_PID", "STUDY_ID", "SESSION_ID")}})
    declined = data.get("consent") != "yes"
    participant = flow.enroll(study, identity, timezone.now(), request.headers.get("User-Agent", ""), declined)
    return redirect("participant", token=participant.token)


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
        return render(request, "studyapp/message.html", {"study": study, "title": "Thank you",
                      "message": "You chose not to take part. You can close this page."})
    if participant.status == Participant.FLAGGED:
        return render(request, "studyapp/message.html", {"study": study, "title": "The study has ended",
                      "message": "The study ended early because instructions shown in the videos were not "
                                 "followed. Thank you for your time."})
    if participant.status == Participant.CONSENTED:
        return render(request, "studyapp/instructions.html", {"study": study, "token": token})
    trial = participant.current_trial()
    if trial is None:
        return _finished(request, participant, token)
    trial.serve(now)
    total = participant.trials_total
    return render(request, "studyapp/trial.html", {
        "study": study, "token": token, "trial": trial, "number": trial.index + 1, "total": total,
        "question": study.question(trial.block.replace("training_", "")), "training": trial.training,
        "playable": trial.may_stream() and trial.started_at is None,
        "resumed": trial.started_at is not None,
        "config": {"token": token, "start": f"/p/{token}/trial/{trial.index}/start",
                   "events": f"/p/{token}/trial/{trial.index}/events",
                   "answer": f"/p/{token}/trial/{trial.index}/answer",
                   "wait_ms": _remaining_ms(trial, now)},
    })


def _remaining_ms(trial, now):
    if trial.started_at is None:
        return None
    elapsed = (now - trial.started_at).total_seconds()
    return max(0, int((trial.stimulus.duration_s - settings.ANSWER_TOLERANCE_S - elapsed) * 1000))


def _finished(request, participant, token):
    study = participant.study
    context = {"study": study, "participant": participant, "token": token}
    if participant.platform == "mturk":
        submit_to = participant.turk_submit_to or "https://workersandbox.mturk.com"
        context["submit_url"] = submit_to.rstrip("/") + "/mturk/externalSubmit"
    elif participant.platform == "prolific" and study.prolific_completion_url:
        context["redirect_url"] = study.prolific_completion_url
    return render(request, "studyapp/done.html", context)


@participant_page
@require_POST
def instructions_done(request, token):
    participant = _participant_or_404(token)
    participant.start(timezone.now())
    return redirect("participant", token=token)


# What the trial API reads, and no more: compiling a four-table query's columns is most of these requests' cost.
TRIAL_API_FIELDS = (
    "index", "participant_id", "stimulus_id", "started_at", "ended_at", "answered_at", "chosen_side", "media_closed",
    "client_events", "stimulus__task", "stimulus__duration_s", "stimulus__target_side", "participant__status",
    "participant__trials_answered", "participant__study_id", "participant__study__max_attention_failures")


def _trial_or_error(token, index):
    public_id = Participant.public_id_from_token(token)
    if public_id is None:
        raise TrialError("unknown or expired participant token", status=403)
    try:
        trial = Trial.objects.select_related("stimulus", "participant__study").only(*TRIAL_API_FIELDS).get(
            participant__public_id=public_id, index=index)
    except Trial.DoesNotExist:
        if not Participant.objects.filter(public_id=public_id).exists():
            raise TrialError("unknown or expired participant token", status=403) from None
        raise TrialError("no such trial", status=404) from None
    if trial.participant.status in (Participant.FLAGGED, Participant.DECLINED):
        raise TrialError("this participation has ended", status=409)
    return trial


def _body(request):
    if len(request.body) > MAX_BODY:
        raise TrialError("request body too large", status=413)
    if not request.body:
        return {}
    try:
        body = json.loads(request.body)
    except (ValueError, UnicodeDecodeError):
        raise TrialError("request body is not JSON") from None
    if not isinstance(body, dict):
        raise TrialError("request body must be a JSON object")
    events = body.get("events", [])
    if not isinstance(events, list):
        raise TrialError("events must be a list")
    return body


def trial_api(view):
    @wraps(view)
    def wrapped(request, token, index):
        try:
            return view(request, _trial_or_error(token, index), _body(request))
        except TrialError as error:
            payload = {"error": str(error)}
            if error.retry_after_ms is not None:
                payload["retry_after_ms"] = error.retry_after_ms
            return JsonResponse(payload, status=error.status)
    return participant_page(require_POST(wrapped))


@trial_api
def trial_start(request, trial, body):
    if trial.index != trial.participant.trials_answered:
        raise TrialError("this is not the current trial", status=409)
    if trial.started_at is not None or not trial.may_stream():
        raise TrialError("this video has already been started", status=409)
    trial.record_start(timezone.now())
    return JsonResponse({"ok": True})


@trial_api
def trial_events(request, trial, body):
    trial.record_events(body.get("events", []), timezone.now(), ended=bool(body.get("ended")))
    return JsonResponse({"ok": True})


@trial_api
def trial_answer(request, trial, body):
    token = request.resolver_match.kwargs["token"]
    if body.get("token") != token:
        raise TrialError("the participant token in the body does not match", status=403)
    flow.record_answer(trial, body.get("choice"), timezone.now(), body.get("events", []),
                       request.headers.get("User-Agent", ""))
    return JsonResponse({"ok": True, "next": f"/p/{token}/"})


@require_GET
def healthz(request):
    """A trivial view: the baseline the load benchmark compares the study's pages with."""
    return HttpResponse("ok", content_type="text/plain")


@participant_page
@require_POST
def submitted(request, token):
    flow.mark_submitted(_participant_or_404(token), timezone.now())
    return JsonResponse({"ok": True})


@require_GET
def trial_media(request, media_token, name):
    try:
        trial = Trial.objects.select_related("stimulus").only(
            "answered_at", "media_closed", "media_requested_at", "stimulus__mp4", "stimulus__webm",
            "stimulus__poster").get(media_token=media_token)
    except Trial.DoesNotExist:
        raise Http404("no such media") from None
    stimulus = trial.stimulus
    files = {"clip.mp4": stimulus.mp4, "clip.webm": stimulus.webm, "poster.jpg": stimulus.poster}
    if name not in files or not files[name]:
        raise Http404("no such media")
    if name != "poster.jpg":
        if not trial.may_stream():
            return JsonResponse({"error": "this video has already been played"}, status=410)
        if trial.media_requested_at is None:
            Trial.objects.filter(pk=trial.pk, media_requested_at__isnull=True).update(media_requested_at=timezone.now())
    return media.serve(request, files[name])
