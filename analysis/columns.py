"""The export's columns: written by the study server, read by the analysis. Imports nothing, so the web process
can use it. The analysis also reads exports older than the last OPTIONAL_COLUMNS, which lack them."""

RESPONSE_COLUMNS = ["study", "participant", "platform", "trial_index", "training", "task", "speaker", "fragment",
                    "stimulus", "pair", "left", "right", "target_side", "chosen_side", "chose_target", "served_at",
                    "started_at", "ended_at", "answered_at", "response_ms", "interrupted", "attention_failed",
                    "media_requested_at", "media_bytes", "stall_ms", "hidden_ms", "pauses", "rate_changes",
                    "seek_attempts", "system"]
PARTICIPANT_COLUMNS = ["study", "participant", "platform", "status", "created_at", "started_at", "completed_at",
                       "submitted_at", "duration_s", "trials", "answered", "attention_failures", "user_agent"]
OPTIONAL_COLUMNS = ["media_requested_at", "media_bytes", "stall_ms", "hidden_ms", "pauses", "rate_changes",
                    "seek_attempts", "system"]
