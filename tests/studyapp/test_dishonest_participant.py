"""A dishonest participant who never replays a clip but remembers every half it was shown: where the set lets the
design give fresh motions it can only guess; where motions must repeat it decides those trials from memory, and the
trials it can are the ones marked motion_seen (which the analysis leaves out by default)."""
import random

import pytest
from django.utils import timezone
from scipy.stats import binomtest

from stimuli import tasks
from studyapp.models import Identity, Participant
from tests.studyapp.planned_set import DishonestParticipant, planned_study

FRESH = {"training_turing": 3, "training_match": 3, "turing": 12, "match": 8, "attention": 2}


def play(study, entries, participants):
    """{'correct', 'trials', 'from_memory', 'flagged_correct', 'flagged'} over the tested trials of the test blocks."""
    tally = dict.fromkeys(("correct", "trials", "from_memory", "flagged_correct", "flagged", "memory_unflagged"), 0)
    for k in range(participants):
        participant = Participant.objects.enroll(study, Identity("mturk", worker_id=f"W{k}", assignment_id=f"A{k}"),
                                                 timezone.now())
        cheat = DishonestParticipant(random.Random(k))
        for trial in participant.trials.select_related("stimulus").order_by("index"):
            entry = entries[trial.stimulus.key]
            before = cheat.from_memory
            correct = cheat.choose(entry) == entry["target_side"]
            if trial.training or not tasks.task(entry["task"]).tested:
                continue
            tally["trials"] += 1
            tally["correct"] += correct
            tally["from_memory"] += cheat.from_memory - before
            tally["memory_unflagged"] += (cheat.from_memory - before) and not trial.motion_seen
            if trial.motion_seen:
                tally["flagged"] += 1
                tally["flagged_correct"] += correct
    return tally


@pytest.mark.montecarlo
def test_with_fresh_motions_the_dishonest_participant_is_at_chance(db, tmp_path):
    study, entries = planned_study(tmp_path, FRESH, systems=2)
    tally = play(study, entries, 40)
    assert tally["trials"] == 40 * (12 + 8) and tally["from_memory"] == 0 and tally["flagged"] == 0
    accuracy = tally["correct"] / tally["trials"]
    assert abs(accuracy - 0.5) < 0.06 and binomtest(tally["correct"], tally["trials"]).pvalue > 0.01, accuracy
    print(f"\naccuracy {accuracy:.1%} over {tally['trials']} trials, none decided from memory")


@pytest.mark.montecarlo
def test_where_motions_repeat_it_is_well_above_chance_on_exactly_the_trials_marked(db, tmp_path):
    """The demo's shape: the real 12-s clips every 3 s, whose windows of a fragment all overlap: motions must
    repeat; every trial decided from memory is marked motion_seen (and answered right), the others are guesses."""
    counts = {"training_turing": 2, "training_match": 2, "turing": 4, "match": 4, "attention": 2}
    study, entries = planned_study(tmp_path, counts, seconds=12.0, stride=3.0, training=3, attention=2)
    tally = play(study, entries, 30)
    accuracy = tally["correct"] / tally["trials"]
    assert tally["from_memory"] >= 0.25 * tally["trials"] and tally["memory_unflagged"] == 0
    assert accuracy > 0.6 and binomtest(tally["correct"], tally["trials"], alternative="greater").pvalue < 1e-4
    unflagged = tally["trials"] - tally["flagged"]
    kept = tally["correct"] - tally["flagged_correct"]
    assert not unflagged or binomtest(kept, unflagged).pvalue > 0.001, (kept, unflagged)
    print(f"\naccuracy {accuracy:.1%} over {tally['trials']} trials, {tally['from_memory']} decided from memory, "
          f"{tally['flagged']} marked, {unflagged} unmarked ({kept} right)")
