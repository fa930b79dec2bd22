import pandas as pd
import pytest

from analysis.columns import OPTIONAL_COLUMNS
from analysis.data import (
    AnalysisError,
    Rules,
    apply_exclusions,
    parse,
    participant_flow,
    read_participants,
    read_responses,
)
from analysis.simulate import responses, simulate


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
        exclusions.failed_participant_responses + exclusions.uninformative_responses + exclusions.interrupted \
        == exclusions.responses


def test_the_outcome_is_generated_taken_for_real_in_task_1_and_matched_chosen_in_task_2():
    kept, _ = apply_exclusions(parse(simulate(5, 4, 0.5, 0.5, seed=2)))
    turing, match = kept[kept.task == "turing"], kept[kept.task == "match"]
    assert ((turing.outcome == 1) == ~turing.chose_target).all()
    assert ((match.outcome == 1) == match.chose_target).all()


def test_it_refuses_a_duplicated_row_naming_both_lines(tmp_path):
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    doubled = pd.concat([frame, frame.iloc[[5]]], ignore_index=True)
    with pytest.raises(AnalysisError, match=rf"lines 7, {len(doubled) + 1}: participant p0000 answers trial 5 more "
                                            "than once"):
        parse(doubled)


def test_it_refuses_a_chose_target_the_sides_contradict():
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    frame.loc[3, "chose_target"] = "false" if frame.loc[3, "chose_target"] == "true" else "true"
    with pytest.raises(AnalysisError, match="line 5: chose_target is .* but chosen_side .* say otherwise"):
        parse(frame)


@pytest.mark.parametrize("separator", [";", "\t"])
def test_a_semicolon_or_tab_separated_file_reads_as_the_comma_one(tmp_path, separator):
    frame = simulate(6, 4, 0.5, 0.5, seed=1)
    frame.to_csv(tmp_path / "comma.csv", index=False)
    frame.to_csv(tmp_path / "other.csv", index=False, sep=separator)
    pd.testing.assert_frame_equal(read_responses(tmp_path / "other.csv"), read_responses(tmp_path / "comma.csv"))


def test_a_header_in_one_column_gets_a_hint(tmp_path):
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    frame.to_csv(tmp_path / "r.csv", index=False, sep="|")
    with pytest.raises(AnalysisError, match="the header is one column.*is the file comma-separated"):
        read_responses(tmp_path / "r.csv")


def test_the_participant_flow_counts_each_step(tmp_path):
    frame = parse(simulate(30, 6, 0.5, 0.5, inattentive=0.4, seed=3))
    kept, exclusions = apply_exclusions(frame)
    statuses = ["completed"] * 20 + ["submitted"] * 5 + ["flagged"] * 3 + ["started"] * 2 + ["declined"] * 4
    table = pd.DataFrame({"participant": [f"x{k}" for k in range(len(statuses))], "status": statuses})
    table.to_csv(tmp_path / "participants.csv", index=False)
    flow = participant_flow(frame, exclusions, read_participants(tmp_path / "participants.csv"))
    assert (flow.recruited, flow.declined, flow.consented, flow.completed) == (34, 4, 30, 25)
    assert (flow.stopped_by_attention_checks, flow.left_early) == (3, 2)
    assert flow.analysed == kept.participant.nunique() == 30 - exclusions.failed_participants \
        - flow.excluded_uninformative
    assert flow.excluded_attention == exclusions.failed_participants > 0


def test_relaxed_exclusions_keep_attention_failures_and_interrupted_trials():
    frame = parse(simulate(30, 6, 0.5, 0.5, inattentive=0.4, interrupted=0.1, seed=3))
    strict, _ = apply_exclusions(frame)
    relaxed, exclusions = apply_exclusions(frame, relaxed=True)
    assert exclusions.interrupted == exclusions.failed_participant_responses == 0
    assert relaxed.interrupted.any() and len(relaxed) > len(strict)
    assert not relaxed.training.any() and "attention" not in set(relaxed.task)


SIDE_FREE = Rules(max_side_share=None)  # the always-left simulated participants kept


def test_trials_showing_a_motion_met_before_are_excluded_unless_relaxed():
    frame = simulate(20, 6, 0.5, 0.5, seed=4)
    test = frame.index[(frame.training == "false") & (frame.task != "attention")]
    frame.loc[test[::5], "motion_seen"] = "true"
    frame = parse(frame)
    kept, exclusions = apply_exclusions(frame)
    assert exclusions.motion_seen == len(test[::5]) and not kept.motion_seen.any() and every_reason_adds_up(exclusions)
    relaxed, _ = apply_exclusions(frame, relaxed=True)
    assert relaxed.motion_seen.sum() == len(test[::5]) and len(relaxed) == len(kept) + exclusions.motion_seen
    older, older_exclusions = apply_exclusions(parse(simulate(20, 6, 0.5, 0.5, seed=4).drop(columns=["motion_seen"])))
    assert any("motion met in an earlier trial could not be excluded" in n for n in older_exclusions.not_applied)


def every_reason_adds_up(exclusions):
    return exclusions.kept + exclusions.training + exclusions.attention_trials + \
        exclusions.failed_participant_responses + exclusions.uninformative_responses + \
        exclusions.incomplete_responses + exclusions.unfetched + exclusions.interrupted + exclusions.motion_seen + \
        exclusions.stalled + exclusions.hidden == exclusions.responses


def test_trials_whose_clip_was_never_fetched_are_excluded_unless_kept():
    frame = parse(simulate(30, 6, 0.5, 0.5, inattentive=0.2, unfetched=0.15, seed=5))
    kept, exclusions = apply_exclusions(frame, rules=SIDE_FREE)
    assert exclusions.unfetched > 0 and (kept.media_requested_at != "").all() and every_reason_adds_up(exclusions)
    failed = frame[frame.attention_failed].participant
    never = frame[(frame.media_requested_at == "") & ~frame.participant.isin(failed)]
    assert exclusions.unfetched == len(never) and not exclusions.not_applied
    kept_all, kept_exclusions = apply_exclusions(frame, rules=Rules(keep_unfetched=True, max_side_share=None))
    assert kept_exclusions.unfetched == 0 and len(kept_all) == len(kept) + exclusions.unfetched


@pytest.mark.parametrize("older", ["dropped", "empty"])
def test_an_export_without_fetch_times_says_the_exclusion_could_not_be_applied(older):
    frame = simulate(20, 6, 0.5, 0.5, unfetched=0.2, seed=5)
    frame = frame.drop(columns=["media_requested_at"]) if older == "dropped" else frame.assign(media_requested_at="")
    kept, exclusions = apply_exclusions(parse(frame))
    assert exclusions.unfetched == 0 and "never fetched could not be excluded" in exclusions.not_applied[0]
    assert len(kept) == len(apply_exclusions(parse(frame), relaxed=True)[0])


def test_participants_who_never_finished_are_excluded_inferred_from_the_responses():
    frame = parse(simulate(40, 6, 0.5, 0.5, dropout=0.3, seed=6))
    answered = frame.groupby("participant").size()
    left = set(answered.index[answered < answered.max()])
    kept, exclusions = apply_exclusions(frame)
    assert exclusions.incomplete_participants == len(left) > 0 and not set(kept.participant) & left
    assert "inferred from the responses" in exclusions.completion and every_reason_adds_up(exclusions)
    everyone, included = apply_exclusions(frame, rules=Rules(include_incomplete=True))
    assert included.incomplete_participants == included.incomplete_responses == 0
    assert set(everyone.participant) > set(kept.participant)
    flow = participant_flow(frame, exclusions)
    assert flow.excluded_incomplete == len(left) and flow.analysed == 40 - len(left)


def test_participants_csv_decides_who_finished_and_the_rest_are_inferred():
    frame = parse(simulate(10, 4, 0.5, 0.5, dropout=0.4, seed=8))
    answered = frame.groupby("participant").size()
    whole = list(answered.index[answered == answered.max()])
    tested = set(frame[~frame.training & (frame.task != "attention")].participant)
    left = [p for p in answered.index[answered < answered.max()] if p in tested]
    # The first who answered everything had not submitted yet; the first who left is listed as completed.
    table = pd.DataFrame({"participant": [whole[0], left[0]], "status": ["started", "Completed"]})
    kept, exclusions = apply_exclusions(frame, participants=table)
    assert whole[0] not in set(kept.participant) and left[0] in set(kept.participant)
    assert set(kept.participant) == set(whole[1:]) | {left[0]}
    assert "from participants.csv" in exclusions.completion and "8 participant(s) it does not list" \
        in exclusions.completion and len(left) > 1


def test_hidden_trials_are_excluded_over_half_a_second_by_default_and_stalled_ones_only_when_asked():
    frame = parse(simulate(30, 6, 0.5, 0.5, stalled=0.3, hidden=0.3, seed=8))
    by_default, exclusions = apply_exclusions(frame)
    assert exclusions.stalled == 0 and exclusions.hidden > 0 and (by_default.hidden_ms <= 500).all()
    plain, exclusions = apply_exclusions(frame, rules=Rules(max_hidden_ms=None))
    assert exclusions.stalled == exclusions.hidden == 0 and (plain.stall_ms > 4000).any()
    kept, strict = apply_exclusions(frame, rules=Rules(max_stall_ms=4000, max_hidden_ms=10000))
    assert strict.stalled > 0 and strict.hidden > 0 and every_reason_adds_up(strict)
    assert (kept.stall_ms <= 4000).all() and (kept.hidden_ms <= 10000).all()
    assert strict.stalled == (plain.stall_ms > 4000).sum()
    assert strict.hidden == ((plain.hidden_ms > 10000) & (plain.stall_ms <= 4000)).sum()
    relaxed, _ = apply_exclusions(frame, relaxed=True, rules=Rules(max_stall_ms=4000, max_hidden_ms=10000))
    assert len(relaxed) == len(plain)


@pytest.mark.parametrize("column, option", [("stall_ms", "max_stall_ms"), ("hidden_ms", "max_hidden_ms")])
def test_a_threshold_without_its_column_is_one_clear_error(column, option):
    frame = parse(simulate(4, 3, 0.5, 0.5, seed=0).drop(columns=[column]))
    with pytest.raises(AnalysisError, match=f"--{option.replace('_', '-')} was given, but the responses have no "
                                            f"{column} values"):
        apply_exclusions(frame, rules=Rules(**{option: 1000}))


def test_an_export_before_the_new_columns_still_reads():
    frame = simulate(6, 4, 0.5, 0.5, seed=1)
    older = parse(frame.drop(columns=list(OPTIONAL_COLUMNS)))
    kept, exclusions = apply_exclusions(older)
    assert len(kept) == len(apply_exclusions(parse(frame))[0]) and exclusions.not_applied


def test_it_names_a_bad_count_and_its_line():
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    frame.loc[2, "stall_ms"] = "slow"
    with pytest.raises(AnalysisError, match="line 4: stall_ms must be a whole number of at least 0 or empty"):
        parse(frame)
    frame.loc[2, "stall_ms"] = ""
    assert parse(frame).stall_ms.isna().sum() == 1


def test_a_test_trial_without_a_system_when_others_have_one_is_refused():
    frame = simulate(4, 3, 0.5, 0.5, seed=0)
    line = int(frame.index[(frame.task == "match") & (frame.training == "false")][0])
    frame.loc[line, "system"] = " "
    with pytest.raises(AnalysisError, match=f"line {line + 2}: empty system"):
        parse(frame)


def test_a_simulated_study_written_as_text_and_read_back_is_the_same_frame(tmp_path):
    typed = responses(30, 8, 0.5, 0.6, 0.3, 0.3, inattentive=0.2, seed=5, per_participant=4, interrupted=0.1,
                      dropout=0.2, unfetched=0.1, stalled=0.2, hidden=0.2, systems=[("A", 0.4, 0.6), ("B", 0.5, 0.7)])
    simulate(30, 8, 0.5, 0.6, 0.3, 0.3, inattentive=0.2, seed=5, per_participant=4, interrupted=0.1, dropout=0.2,
             unfetched=0.1, stalled=0.2, hidden=0.2, systems=[("A", 0.4, 0.6), ("B", 0.5, 0.7)]
             ).to_csv(tmp_path / "r.csv", index=False)
    text = (tmp_path / "r.csv").read_text()
    assert ",true," in text and ",false," in text and ",1800000," in text  # as the export spells them
    read = read_responses(tmp_path / "r.csv")
    pd.testing.assert_frame_equal(read, typed)
    assert read.media_bytes.dtype == float and read.interrupted.dtype == bool


def test_an_export_without_the_system_column_takes_each_trials_system_from_its_sides():
    import pytest

    frame = simulate(12, 4, 0.5, 0.6, seed=2, systems=[("A", 0.5, 0.6), ("B", 0.3, 0.6), ("C", 0.4, 0.6)])
    given = parse(frame)
    inferred = parse(frame.drop(columns=["system"]))
    assert set(inferred.system) - {""} == {"A", "B", "C"}
    assert (inferred.system == given.system).all()
    mixed = frame.drop(columns=["system"])
    row = mixed.index[(mixed.task == "match") & (mixed.training == "false")][0]
    mixed.loc[row, "left"], mixed.loc[row, "right"] = "A", "B"
    with pytest.raises(AnalysisError, match=f"line {row + 2}: no system column, and the two sides"):
        parse(mixed)


def test_the_exclusions_of_a_study_with_every_reason_are_counted_as_they_always_were():
    # Pinned counts (and the kept rows, hashed) from the rule-by-rule implementation: a faster one must agree.
    from dataclasses import asdict

    from tests.analysis.test_simulate import SKEWED, digest

    kept, exclusions = apply_exclusions(responses(40, 16, 0.5, 0.6, 0.3, 0.5, **SKEWED))
    assert asdict(exclusions) == {
        "responses": 657, "training": 229, "attention_trials": 63, "failed_participants": 7,
        "failed_participant_responses": 64, "interrupted": 16, "kept": 163, "participants": 40,
        "participants_kept": 21, "incomplete_participants": 11, "incomplete_responses": 37, "unfetched": 30,
        "stalled": 0, "hidden": 43, "motion_seen": 0, "not_applied": (), "one_sided_participants": 1,
        "fast_participants": 0, "uninformative_responses": 12, "test_runs": 0, "test_run_responses": 0,
        "completion": "participants.csv not given: inferred from the responses (finished = answered all 20 trials, "
                      "the most anyone answered)"}
    assert digest(kept) == "c72736c3e9996c99"
