from django import forms
from django.contrib import admin
from django.db import models

from stimuli.tasks import TASKS

from . import control, export
from .blocks import BLOCKS, COUNTS, question_field
from .models import Participant, Stimulus, Study, Trial

URL_FIELD = {"assume_scheme": "https"}  # Prolific's links are https (and Django 6 assumes so)


def _formfield(field, **kwargs):
    return field.formfield(**({**URL_FIELD, **kwargs} if isinstance(field, models.URLField) else kwargs))


class StudyForm(forms.ModelForm):
    """Refuses what control.refused_edits refuses, each on its field with the reason."""

    class Meta:
        model = Study
        fields = "__all__"
        formfield_callback = _formfield

    def clean(self):
        cleaned = super().clean() or {}
        if self.instance.pk is None:
            return cleaned
        counts = {name: cleaned.get(name, getattr(self.instance, name)) for name in COUNTS}
        if any(value is None for value in counts.values()):
            return cleaned  # a count left empty: its own field says so
        for refusal in control.refused_edits(self.instance, self.changed_data, counts):
            self.add_error(refusal.field, refusal.reason)
        return cleaned


@admin.register(Study)
class StudyAdmin(admin.ModelAdmin):
    form = StudyForm
    formfield_overrides = {models.URLField: URL_FIELD}  # the admin builds its form with its own callback
    list_display = ("slug", "platform", "state", "created_at")
    fieldsets = [
        (None, {"fields": ("slug", "title", "description", "platform", "state", "target_participants")}),
        ("Texts", {"fields": ("consent_text", "instructions_text", *map(question_field, TASKS),
                              *(block.text_field for block in BLOCKS), "duration_minutes")}),
        ("Design", {"fields": (*COUNTS, "max_attention_failures", "sound_check", "min_viewport_px")}),
        ("Analysis", {"fields": ("equivalence_margin", "margin_justification", *export.VALIDITY_RULES)}),
        ("Completion", {"fields": ("completion_code", "prolific_completion_url", "prolific_screened_out_code")}),
    ]


@admin.register(Stimulus)
class StimulusAdmin(admin.ModelAdmin):
    list_display = ("study", "pair", "task", "training", "speaker", "fragment", "left", "right", "target_side")
    list_filter = ("study", "task", "training")

    def has_change_permission(self, request, obj=None):
        """A stimulus is read-only once its study has real participants (control.design_locked)."""
        if obj is not None and control.design_locked(obj.study):
            return False
        return super().has_change_permission(request, obj)

    def has_delete_permission(self, request, obj=None):
        if obj is not None and control.design_locked(obj.study):
            return False
        return super().has_delete_permission(request, obj)


class TrialInline(admin.TabularInline):
    model = Trial
    extra = 0
    fields = ("index", "block", "stimulus", "served_at", "media_requested_at", "media_bytes", "started_at", "ended_at",
              "answered_at", "chosen_side", "interrupted", "window_seen")
    readonly_fields = fields
    can_delete = False

    def has_add_permission(self, request, obj=None):
        return False


@admin.register(Participant)
class ParticipantAdmin(admin.ModelAdmin):
    """The record of what happened, read-only; the experimenter's own flag (a test run) stays editable."""

    FLAGS = ("is_test",)
    list_display = ("study", "platform", "worker_id", "status", "is_test", "created_at", "completed_at",
                    "attention_failures")
    list_filter = ("study", "status", "platform", "is_test")
    search_fields = ("worker_id", "assignment_id", "public_id", "completion_code")
    inlines = [TrialInline]

    def get_readonly_fields(self, request, obj=None):
        return [field.name for field in Participant._meta.fields if field.name not in self.FLAGS]

    def has_add_permission(self, request):
        return False

    def has_delete_permission(self, request, obj=None):
        """Only a test run may be deleted: a real participant's record is the study's data."""
        return obj is not None and obj.is_test and super().has_delete_permission(request, obj)
