from django.contrib import admin

from stimuli.tasks import TASKS

from .blocks import BLOCKS, COUNTS, question_field
from .models import Participant, Stimulus, Study, Trial


@admin.register(Study)
class StudyAdmin(admin.ModelAdmin):
    list_display = ("slug", "platform", "is_open", "created_at")
    fieldsets = [
        (None, {"fields": ("slug", "title", "description", "platform", "is_open")}),
        ("Texts", {"fields": ("consent_text", "instructions_text", *map(question_field, TASKS),
                              *(block.text_field for block in BLOCKS), "duration_minutes")}),
        ("Design", {"fields": (*COUNTS, "max_attention_failures", "sound_check", "min_viewport_px")}),
        ("Analysis", {"fields": ("equivalence_margin", "margin_justification")}),
        ("Completion", {"fields": ("completion_code", "prolific_completion_url", "prolific_screened_out_code")}),
    ]


@admin.register(Stimulus)
class StimulusAdmin(admin.ModelAdmin):
    list_display = ("study", "pair", "task", "training", "speaker", "fragment", "left", "right", "target_side")
    list_filter = ("study", "task", "training")


class TrialInline(admin.TabularInline):
    model = Trial
    extra = 0
    fields = ("index", "block", "stimulus", "served_at", "media_requested_at", "media_bytes", "started_at", "ended_at",
              "answered_at", "chosen_side", "interrupted", "window_seen")
    readonly_fields = fields
    can_delete = False


@admin.register(Participant)
class ParticipantAdmin(admin.ModelAdmin):
    list_display = ("study", "platform", "worker_id", "status", "created_at", "completed_at", "attention_failures")
    list_filter = ("study", "status", "platform")
    search_fields = ("worker_id", "assignment_id", "public_id", "completion_code")
    inlines = [TrialInline]
