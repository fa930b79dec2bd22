from collections import Counter
from datetime import timedelta

import pytest
from django.utils import timezone

from studyapp.models import Identity, Participant, Trial
from tests.studyapp.planned_set import planned_study, repeats


def test_allocation_balances_pairs_across_participants(study):
    now = timezone.now()
    for k in range(8):
        Participant.objects.enroll(study, Identity("mturk", worker_id=f"W{k}", assignment_id=f"A{k}"), now)
    shown = Counter(Trial.objects.filter(block="turing", stimulus__task="turing").values_list(
        "stimulus__pair", flat=True))
    assert len(shown) == 4 and max(shown.values()) - min(shown.values()) <= 1


def test_abandoned_sessions_are_released_after_the_timeout(study, settings):
    settings.ABANDON_AFTER_MINUTES = 30
    now = timezone.now()
    gone = Participant.objects.enroll(study, Identity("mturk", worker_id="GONE", assignment_id="A0"),
                                      now - timedelta(hours=2))
    here = Participant.objects.enroll(study, Identity("mturk", worker_id="HERE", assignment_id="A1"), now)
    assert set(Participant.objects.active(now)) == {here}
    counted = study.pair_counts(now)
    assert sum(counted.values()) == here.trials.count() == 7
    here_pairs = Counter(here.trials.values_list("stimulus__pair", flat=True))
    assert counted == dict(here_pairs) == study.pair_counts(now, candidates=study.candidates())  # as the allocation
    gone.seen(now)  # back within the timeout: counted again
    assert sum(study.pair_counts(now).values()) == 14


def test_a_participants_seed_and_design_are_stored(study):
    participant = Participant.objects.enroll(study, Identity("pilot"), timezone.now())
    assert participant.seed and participant.trials.count() == 7


def _windows(participant, *blocks):
    """The windows of the blocks' own trials (attention checks left out)."""
    return [t.stimulus.window for t in participant.trials.select_related("stimulus").order_by("index")
            if t.block in blocks and t.stimulus.task != "attention"]


def test_no_window_is_met_in_both_tasks_when_the_set_allows_it(study):
    now = timezone.now()
    for k in range(12):
        participant = Participant.objects.enroll(study, Identity("mturk", worker_id=f"W{k}", assignment_id=f"A{k}"),
                                                 now)
        task_1, task_2 = _windows(participant, "turing"), _windows(participant, "match")
        assert not set(task_1) & set(task_2), (task_1, task_2)
        trained = _windows(participant, "training_turing", "training_match")
        assert len(set(trained)) == len(trained)


def test_each_trial_records_whether_its_window_was_met_before(study):
    study.turing, study.match = 3, 2  # five test windows from a set of four: one must repeat
    study.save()
    participant = Participant.objects.enroll(study, Identity("pilot"), timezone.now())
    seen, flags = set(), []
    for trial in participant.trials.select_related("stimulus").order_by("index"):
        flags.append(trial.window_seen)
        assert trial.window_seen == (trial.stimulus.window in seen)
        seen.add(trial.stimulus.window)
    assert any(flags)


FRESH = {"training_turing": 3, "training_match": 3, "turing": 12, "match": 8, "attention": 2}


@pytest.mark.montecarlo
def test_no_participant_meets_a_motion_twice_when_the_set_allows_it(db, tmp_path):
    """The real fragments in 1-s windows, two systems: every motion (a side's condition over a span of a fragment,
    spans overlapping in time counted as one) is met once, over many participants enrolled through allocation."""
    study, entries = planned_study(tmp_path, FRESH, systems=2)
    now = timezone.now()
    for k in range(40):
        participant = Participant.objects.enroll(study, Identity("mturk", worker_id=f"W{k}", assignment_id=f"A{k}"),
                                                 now)
        assert participant.trials.count() == sum(FRESH.values())
        assert not any(repeated for _, repeated in repeats(participant, entries)), k
        assert not participant.trials.filter(motion_seen=True).exists()
    judged = Counter(Trial.objects.filter(block="turing", stimulus__task="turing").values_list("stimulus__pair",
                                                                                              flat=True))
    assert max(judged.values()) - min(judged.values()) <= 1  # pairs still shown about equally across participants


def test_a_set_too_small_for_fresh_motions_flags_every_repeat(db, tmp_path):
    """Overlapping 1-s windows (0.5-s stride) of two fragments: motions must repeat, and every trial that shows one
    met before is marked motion_seen, and no other."""
    counts = {"training_turing": 2, "training_match": 2, "turing": 10, "match": 8, "attention": 2}
    study, entries = planned_study(tmp_path, counts, stride=0.5, training=2, attention=1,
                                   fragments=("1845", "3821"))
    now = timezone.now()
    flagged = 0
    for k in range(10):
        participant = Participant.objects.enroll(study, Identity("mturk", worker_id=f"W{k}", assignment_id=f"A{k}"),
                                                 now)
        stored = dict(participant.trials.values_list("index", "motion_seen"))
        expected = dict(repeats(participant, entries))
        assert stored == expected, k
        flagged += sum(expected.values())
    assert flagged >= 10


def test_the_first_attention_check_falls_in_the_first_half_of_the_first_test_block(study):
    study.attention = 2
    study.save()
    for k in range(12):
        participant = Participant.objects.enroll(study, Identity("mturk", worker_id=f"W{k}", assignment_id=f"A{k}"),
                                                 timezone.now())
        trials = list(participant.trials.select_related("stimulus").order_by("index"))
        first_block = [t for t in trials if t.block == "turing"]
        checks = [i for i, t in enumerate(first_block) if t.stimulus.task == "attention"]
        assert checks and checks[0] < len(first_block) / 2, (k, checks, len(first_block))
