from studyapp.playback import Playback, summarize


def test_it_sums_stalls_and_hidden_time_and_counts_the_rest():
    events = [{"type": "play", "t": 1}, {"type": "waiting"}, {"type": "stall", "ms": 1200},
              {"type": "stall", "ms": 300.7}, {"type": "visibility", "state": "hidden"}, {"type": "hidden", "ms": 5000},
              {"type": "pause"}, {"type": "ratechange", "rate": 2}, {"type": "ratechange", "rate": 1},
              {"type": "seek-attempt", "to": 3.0}, {"type": "ended"}]
    assert summarize(events) == Playback(stalls=2, stall_ms=1500, hidden_ms=5000, pauses=1, rate_changes=2,
                                         seek_attempts=1)


def test_malformed_events_count_for_nothing():
    events = ["stall", None, {"type": "stall", "ms": "999"}, {"type": "stall", "ms": -5},
              {"type": "hidden", "ms": 10 ** 12}, {"type": "hidden", "ms": True}]
    assert summarize(events) == Playback(stalls=2)
    assert summarize("not a list") == Playback()


def test_events_stored_with_a_type_that_is_not_a_string_count_for_nothing():
    # Rows stored before events were checked on the way in: a list or a dict as the type must not break the export.
    events = [{"type": ["stall"], "ms": 100}, {"type": {"a": 1}}, {"type": 7}, {"type": "stall", "ms": 200}]
    assert summarize(events) == Playback(stalls=1, stall_ms=200)
