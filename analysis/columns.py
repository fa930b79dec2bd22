"""The export's columns: written by the study server, read by the analysis. Imports nothing, so the web process
can use it. The analysis also reads exports older than the OPTIONAL_COLUMNS, which lack them."""

RESPONSE_COLUMNS = ["study", "participant", "platform", "trial_index", "training", "task", "speaker", "fragment",
                    "stimulus", "pair", "left", "right", "target_side", "chosen_side", "chose_target", "served_at",
                    "started_at", "ended_at", "answered_at", "response_ms", "interrupted", "attention_failed",
                    # what of the clip was sent, and whether its window was met in an earlier block (issue 11)
                    "media_requested_at", "media_bytes", "window_seen",
                    # how the clip played, from the page's events (studyapp/playback.py, issue 12)
                    "stalls", "stall_ms", "hidden_ms", "pauses", "rate_changes", "seek_attempts",
                    # the generated condition judged: task 1's generated side, task 2's both sides (issue 14)
                    "system"]
OPTIONAL_COLUMNS = RESPONSE_COLUMNS[RESPONSE_COLUMNS.index("media_requested_at"):]
PARTICIPANT_COLUMNS = ["study", "participant", "platform", "status", "created_at", "started_at", "completed_at",
                       "submitted_at", "duration_s", "trials", "answered", "attention_failures", "user_agent",
                       "sound_check", "sound_check_attempts"]
