"""Experimenters' pages (staff login): progress per study, stimulus gallery, downloads."""
import io
from urllib.parse import urlencode

from django.conf import settings
from django.contrib.admin.views.decorators import staff_member_required
from django.db.models import Count, Q
from django.http import FileResponse, Http404, HttpResponse, JsonResponse
from django.shortcuts import get_object_or_404, render

from . import control, export, links, media, monitor
from . import gallery as gallery_filters
from .models import Stimulus, Study

REFRESH_MS = 3000  # how often the console's live figures are fetched again


@staff_member_required
def index(request):
    studies = Study.objects.annotate(n=Count("participants", filter=Q(participants__is_test=False))).order_by(
        "-created_at")
    return render(request, "studyapp/dashboard/index.html", {"studies": studies, "links": [
        (s, s.participant_url(request)) for s in studies], "site_url_warning": links.site_url_warning()})


@staff_member_required
def study(request, slug):
    """The console: control, links and the live monitor (console.js draws console.live's figures)."""
    study = get_object_or_404(Study, slug=slug)
    context = {
        "study": study, "states": Study.STATES, "design_locked": control.design_locked(study),
        "design_open": control.DESIGN_OPEN,
        "participant_url": study.participant_url(request), "site_url_warning": links.site_url_warning(),
        "refresh_ms": REFRESH_MS, "abandon_minutes": settings.ABANDON_AFTER_MINUTES,
        "validity_note": monitor.validity_note(study),
    }
    return render(request, "studyapp/dashboard/study.html", context)


@staff_member_required
def gallery(request, slug):
    """The stimuli the filters keep, a page at a time (gallery.select)."""
    study = get_object_or_404(Study, slug=slug)
    options = gallery_filters.choices(study)
    try:
        filters = gallery_filters.Filters.from_query(request.GET, options)
    except gallery_filters.UnknownFilter as error:
        return HttpResponse(str(error), status=400, content_type="text/plain")
    page, total = gallery_filters.select(study, filters, request.GET.get("page"))
    return render(request, "studyapp/dashboard/gallery.html", {
        "study": study, "stimuli": page.object_list, "page": page, "total": total,
        "options": [(name, values, getattr(filters, name)) for name, values in options.items()],
        "filters": filters, "query": urlencode(filters.query())})


@staff_member_required
def stimulus_media(request, slug, pk, name):
    stimulus = get_object_or_404(Stimulus, study__slug=slug, pk=pk)
    if name == "contact.png":
        return FileResponse(open(media.media_path(stimulus.contact), "rb"), content_type="image/png",
                            headers={"Cache-Control": "private, no-store"})
    return media.serve(request, {"clip.mp4": stimulus.mp4, "poster.jpg": stimulus.poster}.get(name, ""),
                       cache="private, no-store")


@staff_member_required
def download(request, slug, kind):
    study = get_object_or_404(Study, slug=slug)
    if kind not in ("responses", "participants"):
        raise Http404("no such export")
    buffer = io.StringIO()
    test = request.GET.get("include_test") == "1"
    if kind == "responses":
        export.write_csv(buffer, export.RESPONSE_COLUMNS, export.response_rows(study, test))
    else:
        export.write_csv(buffer, export.PARTICIPANT_COLUMNS, export.participant_rows(study, test))
    response = HttpResponse(buffer.getvalue(), content_type="text/csv")
    name = f"{study.slug}-{kind}{'-with-test-runs' if test else ''}.csv"
    response["Content-Disposition"] = f'attachment; filename="{name}"'
    return response


@staff_member_required
def download_study_settings(request, slug):
    """study.json: the equivalence margin and its justification, which the analysis reads beside responses.csv."""
    response = JsonResponse(export.study_settings(get_object_or_404(Study, slug=slug)),
                            json_dumps_params={"ensure_ascii": False, "indent": 1})
    response["Content-Disposition"] = 'attachment; filename="study.json"'
    return response
