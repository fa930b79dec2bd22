"""The simulator's studies are fixed by their seed: the same seed gives the same study, draw for draw, so the Monte
Carlo tests' counts stay reproducible however the simulator is made faster."""
import hashlib

import pytest

from analysis.data import as_text
from analysis.simulate import responses

SKEWED = dict(seed=11, inattentive=0.3, per_participant=6, allocation="skewed", side_bias=0.5, interrupted=0.1,
              dropout=0.3, unfetched=0.1, stalled=0.2, hidden=0.2)


def digest(frame):
    """The frame as the export's text, hashed: every value of every row."""
    return hashlib.sha256(as_text(frame).to_csv(index=False).encode()).hexdigest()[:16]


@pytest.mark.parametrize("args, options, rows, expected", [
    ((30, 10, 0.525, 0.65, 0.4, 0.4), dict(seed=3, match_stimuli=6), 720, "34ee8985000d3e73"),
    ((40, 16, 0.5, 0.6, 0.3, 0.5), SKEWED, 657, "7d700d0f869ad4eb"),
    ((25, 8, 0.5, 0.5, 0.4, 0.4), dict(seed=5, per_participant=4, inattentive=0.2,
                                       systems=[("A", 0.4, 0.6), ("B", 0.3, 0.7)]), 597, "57dfbb7005385bcf"),
])
def test_a_seed_gives_the_study_it_always_gave(args, options, rows, expected):
    # Every allocation, inattentive kinds, attention stops, dropouts, interruptions, playback and several systems;
    # the digests were computed by the simulator that drew one participant's trials at a time.
    frame = responses(*args, **options)
    assert len(frame) == rows and digest(frame) == expected
