"""The export's two row types, declared once: each column's name, type, and whether a file may lack it. The study
server writes its rows from them (``studyapp/export.py``), the simulator produces them (``analysis/simulate.py``) and
the analysis reads, checks and types them (``analysis/data.py``). Imports nothing, so the web process can use it.

Adding a column: declare it here (``simulated`` gives the value simulated studies write when the simulator does not
model it) and write its value in ``studyapp/export.py``.
"""
from dataclasses import dataclass

TEXT = "text"
TIME = "time"  # ISO 8601 with the offset, empty when it did not happen
INTEGER = "integer"
NUMBER = "number"  # a decimal number, empty when unknown
BOOLEAN = "boolean"  # true or false
COUNT = "count"  # a whole number of at least 0, empty when unknown
# The analysis types booleans and counts; it keeps the others as text, as it only compares them.


@dataclass(frozen=True)
class Column:
    name: str
    kind: str
    optional: bool = False
    """The analysis reads files without it: exports from before the server recorded it, or tables made by hand."""
    simulated: str | None = None
    """What simulated studies write in it, when the simulator does not model it."""


RESPONSE = (
    Column("study", TEXT, simulated="simulated"),
    Column("participant", TEXT),
    Column("platform", TEXT, simulated="simulated"),
    Column("trial_index", INTEGER),
    Column("training", BOOLEAN),
    Column("task", TEXT),
    Column("speaker", TEXT),
    Column("fragment", TEXT),
    Column("stimulus", TEXT),
    Column("pair", TEXT),
    Column("left", TEXT),
    Column("right", TEXT),
    Column("target_side", TEXT),
    Column("chosen_side", TEXT),
    Column("chose_target", BOOLEAN),
    Column("served_at", TIME),
    Column("started_at", TIME),
    Column("ended_at", TIME),
    Column("answered_at", TIME),
    Column("response_ms", INTEGER, simulated="2000"),
    Column("interrupted", BOOLEAN),
    Column("attention_failed", BOOLEAN),
    # What of the clip was sent, and whether its window was met in an earlier block: excluding unfetched trials.
    Column("media_requested_at", TIME, optional=True),
    Column("media_bytes", COUNT, optional=True),
    Column("window_seen", BOOLEAN, optional=True, simulated="false"),
    # Whether the trial showed a motion an earlier trial of the participant showed: excluded by default.
    Column("motion_seen", BOOLEAN, optional=True, simulated="false"),
    # How the clip played, from the page's events (studyapp/playback.py): excluding stalled or hidden trials.
    Column("stalls", COUNT, optional=True),
    Column("stall_ms", COUNT, optional=True),
    Column("hidden_ms", COUNT, optional=True),
    Column("pauses", COUNT, optional=True, simulated="0"),
    Column("rate_changes", COUNT, optional=True, simulated="0"),
    Column("seek_attempts", COUNT, optional=True, simulated="0"),
    # The generated condition judged (task 1's generated side, task 2's both sides): each system's own tests.
    Column("system", TEXT, optional=True),
)
PARTICIPANT = (
    Column("study", TEXT, optional=True),
    Column("participant", TEXT),
    Column("platform", TEXT, optional=True),
    Column("status", TEXT),
    Column("created_at", TIME, optional=True),
    Column("started_at", TIME, optional=True),
    Column("completed_at", TIME, optional=True),
    Column("submitted_at", TIME, optional=True),
    Column("duration_s", NUMBER, optional=True),
    Column("trials", INTEGER, optional=True),
    Column("answered", INTEGER, optional=True),
    Column("attention_failures", INTEGER, optional=True),
    Column("user_agent", TEXT, optional=True),
    Column("sound_check", TEXT, optional=True),
    Column("sound_check_attempts", INTEGER, optional=True),
    # The experimenter's previews and the participants marked as test runs, in an export that asked for them: never
    # analysed.
    Column("test_run", BOOLEAN, optional=True),
)

RESPONSE_COLUMNS = [column.name for column in RESPONSE]
OPTIONAL_COLUMNS = [column.name for column in RESPONSE if column.optional]
PARTICIPANT_COLUMNS = [column.name for column in PARTICIPANT]


def of_kind(columns: tuple[Column, ...], kind: str) -> list[str]:
    return [column.name for column in columns if column.kind == kind]


def row(columns: tuple[Column, ...], values: dict[str, object]) -> dict[str, object]:
    """``values`` in the columns' order; a ``ValueError`` naming any column without a value, or any value without a
    column."""
    names = [column.name for column in columns]
    missing = [name for name in names if name not in values]
    unknown = [name for name in values if name not in names]
    if missing or unknown:
        raise ValueError("the row does not match its declared columns (analysis/columns.py): "
                         + "; ".join(part for part in (f"no value for {', '.join(missing)}" if missing else "",
                                                       f"no column for {', '.join(unknown)}" if unknown else "")
                                     if part))
    return {name: values[name] for name in names}
