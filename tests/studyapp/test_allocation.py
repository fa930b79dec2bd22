from collections import Counter
from datetime import timedelta

from django.utils import timezone

from studyapp.models import Identity, Participant, Trial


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
    assert counted == dict(here_pairs)
    gone.seen(now)  # back within the timeout: counted again
    assert sum(study.pair_counts(now).values()) == 14


def test_a_participants_seed_and_design_are_stored(study):
    participant = Participant.objects.enroll(study, Identity("pilot"), timezone.now())
    assert participant.seed and participant.trials.count() == 7
