import pytest

from analysis.data import AnalysisError, apply_exclusions, parse, read_responses
from analysis.simulate import simulate


def test_it_names_a_missing_column(tmp_path):
    frame = simulate(4, 3, 0.5, 0.5, seed=0).drop(columns=["chose_target"])
    frame.to_csv(tmp_path / "r.csv", index=False)
    with pytest.raises(AnalysisError, match=r"r.csv: missing column\(s\) chose_target"):
        read_responses(tmp_path / "r.csv")


def test_it_names_an_unknown_task_and_its_line(tmp_path):
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    frame.loc[5, "task"] = "dance"
    frame.to_csv(tmp_path / "r.csv", index=False)
    with pytest.raises(AnalysisError, match=r"r.csv, line 7: unknown task 'dance'"):
        read_responses(tmp_path / "r.csv")


@pytest.mark.parametrize("content, message", [("", "the file is empty"), (None, "file not found")])
def test_it_refuses_an_empty_or_missing_file(tmp_path, content, message):
    path = tmp_path / "r.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(AnalysisError, match=message):
        read_responses(path)


def test_it_names_a_bad_boolean(tmp_path):
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    frame.loc[0, "interrupted"] = "maybe"
    with pytest.raises(AnalysisError, match="line 2: interrupted must be true or false"):
        parse(frame)


def test_exclusions_come_before_any_test_and_never_use_performance():
    frame = simulate(50, 10, 0.5, 0.5, inattentive=0.3, seed=4)
    frame.loc[frame.index[frame.task == "turing"][:7], "interrupted"] = "true"
    kept, exclusions = apply_exclusions(parse(frame))
    failed = set(frame[(frame.task == "attention") & (frame.chose_target == "false")].participant)
    assert exclusions.failed_participants == len(failed) > 0
    assert not kept.training.any() and not kept.interrupted.any() and "attention" not in set(kept.task)
    assert not set(kept.participant) & failed
    assert exclusions.training == (frame.training == "true").sum()
    assert exclusions.kept + exclusions.training + exclusions.attention_trials + \
        exclusions.failed_participant_responses + exclusions.interrupted == exclusions.responses


def test_the_outcome_is_generated_taken_for_real_in_task_1_and_matched_chosen_in_task_2():
    kept, _ = apply_exclusions(parse(simulate(5, 4, 0.5, 0.5, seed=2)))
    turing, match = kept[kept.task == "turing"], kept[kept.task == "match"]
    assert ((turing.outcome == 1) == ~turing.chose_target).all()
    assert ((match.outcome == 1) == match.chose_target).all()
