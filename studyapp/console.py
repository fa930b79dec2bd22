"""The experimenter's console (staff login, CSRF-protected forms): preview as a participant, open / pause / close,
the target, test runs, the live monitor's figures. Views are thin: the rules are in control, testruns and
monitor. Participants are named in request bodies, never in URLs."""
from pathlib import Path
from urllib.parse import urlencode

from django.contrib import messages
from django.contrib.admin.models import CHANGE, LogEntry
from django.contrib.admin.views.decorators import staff_member_required
from django.http import FileResponse, Http404, HttpResponse, JsonResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import reverse
from django.utils import timezone
from django.views.decorators.cache import never_cache
from django.views.decorators.clickjacking import xframe_options_sameorigin
from django.views.decorators.http import require_GET, require_POST

from . import control, gallery, links, media, monitor, platforms, testruns, verdict
from .models import Participant, Stimulus, Study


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
    """The live monitor's figures (monitor.live), polled by the dashboard."""
    return JsonResponse(monitor.live(_study(slug), timezone.now()))


def _gallery_url(study, data):
    """The gallery page the form came from: its filters and page, read back through the gallery's own checks."""
    try:
        filters = gallery.Filters.from_query(data, gallery.choices(study))
    except gallery.UnknownFilter:
        filters = gallery.Filters()
    query = filters.query()
    if data.get("page", "").isdigit():
        query["page"] = data["page"]
    return reverse("gallery", args=[study.slug]) + ("?" + urlencode(query) if query else "")


@staff_member_required
@require_POST
def checked(request, slug):
    """Marks the stimulus the body names as checked by the experimenter, or clears the mark."""
    study = _study(slug)
    pk = request.POST.get("stimulus", "")
    stimulus = get_object_or_404(Stimulus, study=study, pk=int(pk) if pk.isdigit() else 0)
    is_checked = request.POST.get("mark") == "yes"
    gallery.check(stimulus, request.user.get_username(), timezone.now(), is_checked)
    record(request, stimulus, "Marked as checked." if is_checked else "Cleared the checked mark.")
    return redirect(_gallery_url(study, request.POST) + f"#stimulus-{stimulus.pk}")


@staff_member_required
@require_GET
def contact_sheet(request, slug):
    """The contact rows of the gallery's page, as filtered, stacked into one PNG to download."""
    study = _study(slug)
    try:
        filters = gallery.Filters.from_query(request.GET, gallery.choices(study))
    except gallery.UnknownFilter as error:
        return HttpResponse(str(error), status=400, content_type="text/plain")
    page, _ = gallery.select(study, filters, request.GET.get("page"))
    sheet = gallery.contact_sheet(page.object_list, media.media_path)
    if sheet is None:
        return HttpResponse("these stimuli have no contact rows (a set rendered without them)", status=404,
                            content_type="text/plain")
    response = HttpResponse(content_type="image/png")
    sheet.save(response, format="PNG", optimize=True)
    response["Content-Disposition"] = f'attachment; filename="{study.slug}-contact-{page.number}.png"'
    return response


@staff_member_required
@require_POST
def analyse(request, slug):
    """Analyses the current export (a few seconds for a 100-participant study, so within the request)."""
    study = _study(slug)
    try:
        done = verdict.analyse(study, request.user.get_username(), timezone.now())
    except verdict.NothingToAnalyse as error:
        messages.error(request, f"Nothing analysed: {error}")
    else:
        record(request, study, f"Analysed {done.participants} participants' {done.trials} responses.")
    return redirect("console_verdict", slug=study.slug)


@staff_member_required
@require_GET
def verdict_page(request, slug):
    study = _study(slug)
    return render(request, "studyapp/dashboard/verdict.html", {"study": study, "verdict": verdict.latest(study)})


@staff_member_required
@xframe_options_sameorigin  # the report is shown in the verdict page's frame
@require_GET
def verdict_file(request, slug, name):
    """A file of the latest run, by its name only: the report, its figures, the export it read."""
    latest = verdict.latest(_study(slug))
    if latest is None or name not in latest.files:
        raise Http404("no such file")
    types = {".html": "text/html; charset=utf-8", ".md": "text/markdown; charset=utf-8", ".svg": "image/svg+xml",
             ".json": "application/json", ".csv": "text/csv"}
    path = Path(latest.folder) / name
    response = FileResponse(open(path, "rb"), content_type=types[path.suffix])
    response["Cache-Control"] = "private, no-store"
    if path.suffix not in (".html", ".svg"):
        response["Content-Disposition"] = f'attachment; filename="{name}"'
    return response


PROLIFIC_PARAMETERS = "PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}"


@staff_member_required
@require_GET
def platform(request, slug):
    study = _study(slug)
    url = study.participant_url(request)
    return render(request, "studyapp/dashboard/platform.html", {
        "study": study, "url": url, "prolific_url": f"{url}?{PROLIFIC_PARAMETERS}", "hits": study.hits.order_by(
            "-created_at"), "approvable": platforms.approvable(study).count(),
        "site_url_warning": links.site_url_warning()})


@staff_member_required
@require_POST
def platform_action(request, slug):
    """Describes the action first; does it when the description's form comes back confirmed (and, live, confirmed
    as live)."""
    from botocore.exceptions import BotoCoreError, ClientError

    from . import mturk  # boto3 only where an action is taken, not in every web process

    study = _study(slug)
    try:
        planned = platforms.plan(study, request.POST)
    except platforms.BadAction as error:
        messages.error(request, f"Not done: {error}.")
        return redirect("console_platform", slug=study.slug)
    confirmed = request.POST.get("confirm") == "yes" and (not planned.live or request.POST.get("confirm_live") == "yes")
    if not confirmed:
        return render(request, "studyapp/dashboard/confirm.html", {"study": study, "plan": planned})
    try:
        done = platforms.do(study, planned, mturk.client(live=planned.live))
    except (ClientError, BotoCoreError, ValueError) as error:
        messages.error(request, f"MTurk refused: {error}")
    else:
        record(request, study, done)
        messages.success(request, done)
    return redirect("console_platform", slug=study.slug)
