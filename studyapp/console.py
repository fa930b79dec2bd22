"""The experimenter's console (staff login, CSRF-protected forms): preview as a participant, open / pause / close,
the target, test runs, the live monitor's figures. Views are thin: the rules are in control, testruns and
monitor. Participants are named in request bodies, never in URLs."""
from urllib.parse import urlencode

from django.contrib import messages
from django.contrib.admin.models import CHANGE, LogEntry
from django.contrib.admin.views.decorators import staff_member_required
from django.http import JsonResponse
from django.shortcuts import get_object_or_404, redirect
from django.urls import reverse
from django.utils import timezone
from django.views.decorators.cache import never_cache
from django.views.decorators.http import require_GET, require_POST

from . import control, monitor, testruns
from .models import Participant, Study


def record(request, obj, message):
    """Who did what, in the admin's history of the object."""
    LogEntry.objects.log_actions(request.user.pk, [obj], CHANGE, change_message=message, single_object=True)


def _study(slug):
    return get_object_or_404(Study, slug=slug)


@staff_member_required
@require_POST
def preview(request, slug):
    """Opens the participant path as a new test participant, whatever the study's platform or state."""
    study = _study(slug)
    query = urlencode({testruns.PREVIEW_FIELD: testruns.preview_ticket(study)})
    return redirect(reverse("entry", args=[study.slug]) + "?" + query)


@staff_member_required
@require_POST
def state(request, slug):
    study = _study(slug)
    try:
        control.set_state(study, request.POST.get("state", ""))
    except ValueError as error:
        messages.error(request, str(error))
    else:
        record(request, study, f"Set the state to {study.state}.")
        messages.success(request, f"The study is {study.state}.")
    return redirect("dashboard_study", slug=study.slug)


@staff_member_required
@require_POST
def target(request, slug):
    study = _study(slug)
    value = request.POST.get("target", "").strip()
    if value and not (value.isdigit() and int(value) > 0):
        messages.error(request, f"The target must be a whole number above 0, not {value!r}.")
    else:
        study.target_participants = int(value) if value else None
        study.save(update_fields=["target_participants"])
        record(request, study, f"Set the target to {value or 'none'}.")
    return redirect("dashboard_study", slug=study.slug)


@staff_member_required
@require_POST
def test_run(request, slug):
    """Marks the participant the body names (by its row id) as a test run, or as real again."""
    study = _study(slug)
    pk = request.POST.get("participant", "")
    participant = get_object_or_404(Participant, study=study, pk=int(pk) if pk.isdigit() else 0)
    is_test = request.POST.get("test") == "yes"
    testruns.mark(participant, is_test)
    record(request, participant, "Marked as a test run." if is_test else "Marked as a real participant.")
    return redirect("dashboard_study", slug=study.slug)


@staff_member_required
@never_cache
@require_GET
def live(request, slug):
    """The live monitor's figures (monitor.snapshot), polled by the dashboard."""
    return JsonResponse(monitor.snapshot(_study(slug), timezone.now()))
