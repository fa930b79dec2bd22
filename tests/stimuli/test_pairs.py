import dataclasses
import os
import subprocess
import sys

import pytest

from stimuli import pairs as pairs_module
from stimuli.errors import InputError
from stimuli.pairs import Window, plan, windows
from stimuli.source import read_source
from stimuli.tasks import ATTENTION, GROUND_TRUTH, MATCH, STILL, TURING
from tests.conftest import source_rows, write_source


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    path = write_source(tmp_path_factory.mktemp("source") / "source.csv", source_rows())
    return read_source(path, seconds=12.0)


def test_windows_overlap_with_a_stride_and_fit_in_the_fragment():
    assert windows(16.93, 12.0, 2.0) == [0.0, 2.0, 4.0]
    assert windows(16.93, 12.0, 12.0) == [0.0]
    assert windows(11.0, 12.0, 2.0) == []


def test_task_1_pairs_ground_truth_with_each_system_in_the_same_window(source):
    pairs = [p for p in plan(source, 12.0, 2.0, seed=1) if p.task == TURING]
    assert len(pairs) == 10  # 3 + 3 + 4 windows, one system
    for pair in pairs:
        assert pair.target == pair.target.__class__(GROUND_TRUTH, pair.window.fragment, pair.window.start_s)
        assert (pair.other.condition, pair.other.fragment, pair.other.start_s) == (
            "gan", pair.window.fragment, pair.window.start_s)


def test_task_2_pairs_the_same_system_for_another_fragment_of_the_speaker(source):
    pairs = [p for p in plan(source, 12.0, 2.0, seed=1) if p.task == MATCH]
    assert len(pairs) == 10
    for pair in pairs:
        assert pair.target.condition == pair.other.condition == "gan"
        assert pair.target.fragment == pair.window.fragment != pair.other.fragment
    assert len({p.other.fragment for p in pairs}) == 3


def test_training_pairs_come_from_windows_no_test_pair_uses(source):
    pairs = plan(source, 12.0, 2.0, seed=1, training_windows=3)
    training = {p.window for p in pairs if p.training}
    test = {p.window for p in pairs if not p.training and p.task != ATTENTION}
    assert len(training) == 3 and not training & test
    assert {p.task for p in pairs if p.training} == {TURING, MATCH}


def test_attention_checks_show_a_still_avatar_on_the_target_side(source):
    pairs = [p for p in plan(source, 12.0, 2.0, seed=1, attention_pairs=2) if p.task == ATTENTION]
    assert len(pairs) == 2 and not any(p.training for p in pairs)
    for order in (o for p in pairs for o in p.orders()):
        target = order.left if order.target_side == "left" else order.right
        assert target.condition == STILL


def test_more_attention_checks_than_practice_windows_are_refused(source):
    with pytest.raises(InputError, match=r"--attention 4 needs 4 practice windows, but --training 3 keeps 3 apart; "
                                         r"use --attention 3 or fewer"):
        plan(source, 12.0, 2.0, seed=1, training_windows=3, attention_pairs=4)
    assert len([p for p in plan(source, 12.0, 2.0, seed=1, training_windows=3, attention_pairs=3)
                if p.task == ATTENTION]) == 3


def test_every_pair_comes_in_both_orders(source):
    for pair in plan(source, 12.0, 2.0, seed=1):
        first, second = pair.orders()
        assert (first.target_side, second.target_side) == ("left", "right")
        assert (first.left, first.right) == (second.right, second.left)


def test_the_seed_makes_it_reproducible(source):
    assert plan(source, 12.0, 2.0, seed=7) == plan(source, 12.0, 2.0, seed=7)
    assert plan(source, 12.0, 2.0, seed=7) != plan(source, 12.0, 2.0, seed=8)


def test_a_new_task_gets_its_pairs_from_its_registry_fields_alone(source, monkeypatch):
    twin = dataclasses.replace(MATCH, name="match_again", number=3)
    monkeypatch.setattr(pairs_module, "TASKS", (TURING, MATCH, twin, ATTENTION))
    planned = plan(source, 12.0, 2.0, seed=1)
    by_task = {task: [(p.window, p.target.condition) for p in planned if p.task == task] for task in (MATCH, twin)}
    assert len(by_task[twin]) == 10 and [w for w, _ in by_task[twin]] == [w for w, _ in by_task[MATCH]]
    assert all(p.target.fragment != p.other.fragment for p in planned if p.task == twin)
    assert len({p.id for p in planned}) == len(planned)


def _spans(pair):
    return [(s.condition, pair.window.speaker, s.fragment, s.start_s) for s in (pair.target, pair.other) if s.fragment]


def test_practice_and_checks_draw_only_on_windows_no_test_pair_uses(source):
    planned = plan(source, 12.0, 2.0, seed=1, training_windows=3, attention_pairs=2)
    kept = set(pairs_module.practice_fields(planned)["practice_windows"][k]["start_s"] for k in range(3))
    practice = {p.window for p in planned if p.training}
    assert len(practice) == 3 and len(kept) >= 1
    tested = {(w.speaker, w.fragment, w.start_s) for p in planned if not p.training and p.task != ATTENTION
              for w in [p.window] + [Window(p.window.speaker, s.fragment, s.start_s) for s in (p.target, p.other)
                                     if s.fragment]}
    for pair in planned:
        if pair.training or pair.task == ATTENTION:
            assert pair.window in practice
            for _, speaker, fragment, start in _spans(pair):
                assert Window(speaker, fragment, start) in practice and (speaker, fragment, start) not in tested
        else:
            assert pair.window not in practice
    assert {p.task for p in planned if p.training} == {TURING, MATCH}
    assert sum(p.task == ATTENTION for p in planned) == 2


def test_the_manifest_says_the_practice_windows_are_kept_apart(source):
    planned = plan(source, 12.0, 2.0, seed=1, training_windows=3)
    fields = pairs_module.practice_fields(planned)
    assert fields["practice_windows_apart"] is True
    assert {(w["speaker"], w["fragment"], w["start_s"]) for w in fields["practice_windows"]} == {
        (p.window.speaker, p.window.fragment, p.window.start_s) for p in planned if p.training}


def test_a_set_too_small_to_keep_practice_apart_is_refused_with_the_training_that_would_do(tmp_path):
    two = read_source(write_source(tmp_path / "source.csv", source_rows(("1845", "3821"))), seconds=12.0)
    plan(two, 12.0, 2.0, seed=1, training_windows=2)
    with pytest.raises(InputError, match=r"speaker gruber has 6 windows in 2 fragments: keeping 1 of them apart "
                                         r"for practice and attention checks leaves practice windows in 1 "
                                         r"fragment\(s\) and test windows in 2, and each needs 2 .*; "
                                         r"use --training 2,"):
        plan(two, 12.0, 2.0, seed=1, training_windows=1)


def test_the_plan_is_the_same_in_every_process(tmp_path):
    """Nothing depends on the order of a set of windows (which Python's hash seed changes between processes)."""
    path = write_source(tmp_path / "source.csv", source_rows())
    script = ("import sys; from stimuli.pairs import plan; from stimuli.source import read_source; "
              f"print(plan(read_source({str(path)!r}, seconds=12.0), 12.0, 2.0, 1))")
    runs = {subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": str(seed)}).stdout for seed in (1, 2, 3)}
    assert len(runs) == 1 and "pair-0" in runs.pop()
