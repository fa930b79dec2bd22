import pytest

from analysis.data import apply_exclusions, parse
from analysis.simulate import simulate


def kept(frame):
    return apply_exclusions(parse(frame))[0]


@pytest.fixture(scope="session")
def paper_study():
    """The paper's design and rates: 100 participants, 20 task-1 and 10 task-2 stimuli, 52.5% and 65%."""
    return simulate(100, 20, 0.525, 0.65, 0.4, 0.4, seed=11, match_stimuli=10)
