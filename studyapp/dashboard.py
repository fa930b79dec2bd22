"""Experimenters' pages (staff login): progress per study, stimulus gallery, downloads."""
import io
from collections import Counter
from statistics import median

from django.contrib.admin.views.decorators import staff_member_required
from django.db.models import Count, Q
from django.http import Http404, HttpResponse, JsonResponse
from django.shortcuts import get_object_or_404, render
from django.utils import timezone

from . import export, media
from .models import Participant, Stimulus, Study, Trial


@staff_member_required
def index(request):
    studies = Study.objects.annotate(n=Count("participants")).order_by("-created_at")
    return render(request, "studyapp/dashboard/index.html", {"studies": studies})


@staff_member_required
def study(request, slug):
    study = get_object_or_404(Study, slug=slug)
    participants = Participant.objects.filter(study=study)
    by_status = Counter(participants.values_list("status", flat=True))
    durations = [(p.completed_at - p.created_at).total_seconds() / 60
                 for p in participants.filter(status__in=Participant.ANSWERED_EVERY_TRIAL) if p.completed_at]
    stimuli = (Stimulus.objects.filter(study=study).annotate(
        shown=Count("trials"), answered=Count("trials", filter=Q(trials__answered_at__isnull=False)),
        chose_left=Count("trials", filter=Q(trials__chosen_side="left")))
        .order_by("task", "training", "pair", "target_side"))
    rows = []
    for s in stimuli:
        chose_target = s.chose_left if s.target_side == "left" else s.answered - s.chose_left
        rows.append({"stimulus": s, "shown": s.shown, "answered": s.answered,
                     "rate": f"{chose_target / s.answered:.0%}" if s.answered else "–"})
    answered = Trial.objects.filter(participant__study=study, answered_at__isnull=False)
    side = answered.aggregate(left=Count("id", filter=Q(chosen_side="left")), all=Count("id"),
                              target_left=Count("id", filter=Q(stimulus__target_side="left")))
    context = {
        "study": study, "by_status": sorted(by_status.items()), "total": participants.count(),
        "median_minutes": f"{median(durations):.1f}" if durations else "–", "durations": sorted(durations),
        "rows": rows, "side": side, "interrupted": answered.filter(interrupted=True).count(),
        "attention": participants.filter(attention_failures__gt=0).values_list("attention_failures", flat=True),
        "now": timezone.now(),
    }
    return render(request, "studyapp/dashboard/study.html", context)


@staff_member_required
def gallery(request, slug):
    study = get_object_or_404(Study, slug=slug)
    stimuli = Stimulus.objects.filter(study=study).order_by("task", "training", "pair", "target_side")
    return render(request, "studyapp/dashboard/gallery.html", {"study": study, "stimuli": stimuli})


@staff_member_required
def stimulus_media(request, slug, pk, name):
    stimulus = get_object_or_404(Stimulus, study__slug=slug, pk=pk)
    return media.serve(request, {"clip.mp4": stimulus.mp4, "poster.jpg": stimulus.poster}.get(name, ""),
                       cache="private, no-store")


@staff_member_required
def download(request, slug, kind):
    study = get_object_or_404(Study, slug=slug)
    if kind not in ("responses", "participants"):
        raise Http404("no such export")
    buffer = io.StringIO()
    if kind == "responses":
        export.write_csv(buffer, export.RESPONSE_COLUMNS, export.response_rows(study))
    else:
        export.write_csv(buffer, export.PARTICIPANT_COLUMNS, export.participant_rows(study))
    response = HttpResponse(buffer.getvalue(), content_type="text/csv")
    response["Content-Disposition"] = f'attachment; filename="{study.slug}-{kind}.csv"'
    return response


@staff_member_required
def download_study_settings(request, slug):
    """study.json: the equivalence margin and its justification, which the analysis reads beside responses.csv."""
    response = JsonResponse(export.study_settings(get_object_or_404(Study, slug=slug)),
                            json_dumps_params={"ensure_ascii": False, "indent": 1})
    response["Content-Disposition"] = 'attachment; filename="study.json"'
    return response
