"""Answer timing judged by a clock that a jump of the server's wall clock cannot move."""
from datetime import timedelta

import pytest
from django.utils import timezone

from studyapp import clock
from studyapp.models import Stimulus, Trial
from studyapp.refusals import TooEarly


@pytest.fixture
def started(walker):
    """The first trial of a 2-s clip, started at a known wall time and clock reading."""
    walker.enter()
    walker.consent()
    walker.start()
    trial = walker.participant.current_trial()
    Stimulus.objects.filter(pk=trial.stimulus_id).update(duration_s=2.0)
    trial = Trial.objects.select_related("stimulus", "participant__study").get(pk=trial.pk)
    at = timezone.now()
    trial.serve(at - timedelta(seconds=1))  # the trial page, before Play
    trial.start(at, clock.Reading("boot-1", 1000.0))
    return trial, at


def test_a_wall_clock_set_forward_does_not_let_an_early_answer_in(started):
    trial, at = started
    # 0.3 s into the clip the wall clock is stepped 60 s forward: the monotonic clock has moved 0.3 s.
    with pytest.raises(TooEarly) as refused:
        trial.answer("A", at + timedelta(seconds=60.3), reading=clock.Reading("boot-1", 1060.0))
    assert 1400 <= refused.value.retry_after_ms <= 1600
    assert Trial.objects.get(pk=trial.pk).answered_at is None


def test_a_wall_clock_set_back_does_not_make_the_participant_wait(started):
    trial, at = started
    # 2.1 s into the clip the wall clock is stepped an hour back.
    now = at - timedelta(hours=1) + timedelta(seconds=2.1)
    trial.answer("A", now, reading=clock.Reading("boot-1", 1000.0 - 3600))
    stored = Trial.objects.get(pk=trial.pk)
    assert stored.chosen_side and stored.ended_at == now - timedelta(seconds=0.1)


def test_the_reload_page_waits_by_the_same_clock(started, walker):
    trial, at = started
    trial.serve(at - timedelta(hours=1) + timedelta(seconds=1), clock.Reading("boot-1", 1000.0 - 3600))
    stored = Trial.objects.get(pk=trial.pk)
    assert stored.media_closed and stored.interrupted  # 1 s into a 2-s clip, not an hour before its start
    assert trial.answerable_from(clock.Reading("boot-1", 1000.0 - 3600)) == at - timedelta(hours=1) + timedelta(
        seconds=1.75)


def test_readings_of_another_boot_are_not_compared(started):
    trial, at = started
    # After a reboot (or on another host) the offsets mean nothing: the wall clock alone decides.
    with pytest.raises(TooEarly):
        trial.answer("A", at + timedelta(seconds=0.3), reading=clock.Reading("boot-2", 50_000.0))
    trial.answer("A", at + timedelta(seconds=2.0), reading=clock.Reading("boot-2", 50_000.0))


def test_a_reading_is_the_wall_clock_less_the_monotonic_one():
    import time

    reading = clock.read()
    assert abs(reading.offset_s - (time.time() - time.monotonic())) < 0.1
    assert reading.jump_since(reading) == 0.0
    assert clock.Reading("b", 10.0).jump_since(clock.Reading("b", 4.0)) == 6.0
    assert clock.Reading("", 10.0).jump_since(clock.Reading("", 4.0)) == 0.0
    assert clock.Reading("b", 10.0).jump_since(None) == 0.0


def test_the_noise_between_reading_the_two_clocks_is_no_jump():
    assert clock.Reading("b", 4.000001).jump_since(clock.Reading("b", 4.0)) == 0.0
    assert clock.Reading("b", 4.0 - clock.NOISE_S / 2).jump_since(clock.Reading("b", 4.0)) == 0.0
    assert clock.Reading("b", 4.5).jump_since(clock.Reading("b", 4.0)) == 0.5
