"""The export's columns: written by the study server, read by the analysis. Imports nothing, so the web process
can use it."""

RESPONSE_COLUMNS = ["study", "participant", "platform", "trial_index", "training", "task", "speaker", "fragment",
                    "stimulus", "pair", "left", "right", "target_side", "chosen_side", "chose_target", "served_at",
                    "started_at", "ended_at", "answered_at", "response_ms", "interrupted", "attention_failed"]
PARTICIPANT_COLUMNS = ["study", "participant", "platform", "status", "created_at", "started_at", "completed_at",
                       "submitted_at", "duration_s", "trials", "answered", "attention_failures", "user_agent"]
# Also written per trial by the server (issue 11): what of the clip was sent, and whether the window was met before.
# Kept apart because analysis.data requires every RESPONSE_COLUMNS column and its simulation writes none of these.
MEDIA_COLUMNS = ["media_requested_at", "media_bytes", "window_seen"]
