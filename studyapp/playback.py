"""How a trial's clip played, summed from the events its page logged: stalls, time hidden, pauses, rate changes
and seek attempts. The events come from the browser, so anything malformed is skipped, never trusted."""
from dataclasses import dataclass

MAX_MS = 3_600_000  # an hour: longer than any trial, so a larger figure is a broken clock


@dataclass(frozen=True)
class Playback:
    stalls: int = 0
    stall_ms: int = 0
    hidden_ms: int = 0
    pauses: int = 0
    rate_changes: int = 0
    seek_attempts: int = 0


def _ms(event):
    value = event.get("ms")
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= MAX_MS:
        return 0
    return int(value)


def summarize(events):
    """The Playback of a trial's client events: a list of {"type": ..., "ms": ...} dicts."""
    counts = {"stall": 0, "pause": 0, "ratechange": 0, "seek-attempt": 0}
    stall_ms = hidden_ms = 0
    for event in events if isinstance(events, list) else []:
        if not isinstance(event, dict):
            continue
        kind = event.get("type")
        if not isinstance(kind, str):  # stored before events were checked on the way in: a list is unhashable
            continue
        if kind in counts:
            counts[kind] += 1
        if kind == "stall":
            stall_ms += _ms(event)
        elif kind == "hidden":
            hidden_ms += _ms(event)
    return Playback(stalls=counts["stall"], stall_ms=stall_ms, hidden_ms=hidden_ms, pauses=counts["pause"],
                    rate_changes=counts["ratechange"], seek_attempts=counts["seek-attempt"])
