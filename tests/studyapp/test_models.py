import pytest

from stimuli import tasks
from studyapp.models import Stimulus, Study


def test_a_question_for_an_unknown_task_is_refused_naming_the_known_ones():
    study = Study(slug="x", question_turing="Which is real?")
    assert study.question("turing") == "Which is real?"
    with pytest.raises(KeyError, match="unknown task 'tango' \\(known: turing, match, attention\\)"):
        study.question("tango")


def test_the_system_judged_is_read_from_the_tasks_target():
    real_left = Stimulus(task=tasks.TURING.name, left="ground_truth", right="A", target_side="left")
    assert real_left.system == "A"
    assert Stimulus(task=tasks.TURING.name, left="B", right="ground_truth", target_side="right").system == "B"
    assert Stimulus(task=tasks.MATCH.name, left="A", right="A", target_side="right").system == "A"
    assert Stimulus(task=tasks.ATTENTION.name, left="still", right="A", target_side="left").system == ""
