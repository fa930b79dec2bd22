from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from studyapp.blocks import BLOCKS, DRAWS_ON, TEST_BLOCKS
from studyapp.design import Candidate, Motion, Overlaps, Unbalanced, check_balance, design

COUNTS = {"training_turing": 3, "training_match": 3, "turing": 8, "match": 6, "attention": 2}


def stimuli():
    out = []
    for task, training, pairs in (("turing", True, 4), ("match", True, 4), ("turing", False, 12),
                                  ("match", False, 10), ("attention", False, 3)):
        for k in range(pairs):
            pair = f"{task}-{training}-{k}"
            for side in ("left", "right"):
                out.append(Candidate(pair, task, training, "JO" if k % 2 else "JG", side, (pair, side)))
    return out


def test_blocks_come_in_the_papers_order_with_their_counts():
    plan = design(stimuli(), COUNTS, {}, seed=1)
    blocks = [b for b, _ in plan]
    assert blocks == sorted(blocks, key=["training_turing", "training_match", "turing", "match"].index)
    counts = Counter(blocks)
    assert counts == {"training_turing": 3, "training_match": 3, "turing": 9, "match": 7}


def test_each_block_has_the_target_on_the_left_half_the_time_and_is_split_across_speakers():
    by_pair = {c.stimulus: c for c in stimuli()}
    for seed in range(50):
        plan = design(stimuli(), COUNTS, {}, seed=seed)
        for block in ("training_turing", "training_match", "turing", "match"):
            chosen = [by_pair[s] for b, s in plan if b == block]
            lefts = sum(c.target_side == "left" for c in chosen)
            assert abs(2 * lefts - len(chosen)) <= 1, (seed, block)
            speakers = Counter(c.speaker for c in chosen if c.task != "attention")
            assert max(speakers.values()) - min(speakers.values()) <= 1, (seed, block)
        assert len({s[0] for _, s in plan}) == len(plan)  # no pair twice


def test_attention_checks_land_in_the_test_blocks():
    for seed in range(20):
        plan = design(stimuli(), COUNTS, {}, seed=seed)
        blocks = {b for b, s in plan if s[0].startswith("attention")}
        assert blocks == {"turing", "match"}


def test_least_shown_pairs_come_first_so_pairs_are_shown_about_equally():
    shown = Counter()
    for seed in range(30):
        for _, (pair, _side) in design(stimuli(), COUNTS, shown, seed=seed):
            shown[pair] += 1
    test_turing = [n for p, n in shown.items() if p.startswith("turing-False")]
    assert len(test_turing) == 12 and max(test_turing) - min(test_turing) <= 1


def test_the_seed_reproduces_the_design():
    assert design(stimuli(), COUNTS, {}, seed=5) == design(stimuli(), COUNTS, {}, seed=5)
    assert design(stimuli(), COUNTS, {}, seed=5) != design(stimuli(), COUNTS, {}, seed=6)


def study_set(systems, speakers, windows, training_windows=3, attention=2):
    """Stimuli shaped like a rendered set: per speaker and window, a task-1 pair (ground truth vs the system) and a
    task-2 pair per system; training pairs on windows of their own; attention checks on test windows."""
    out = []

    def add(task, training, system, speaker, window):
        pair = f"{task}-{training}-{system}-{speaker}-{window}"
        for side in ("left", "right"):
            out.append(Candidate(pair, task, training, speaker, side, (pair, side), (speaker, f"f{window}", 0.0),
                                 system))

    for speaker, count in zip(speakers, windows):
        for w in range(count):
            for system in systems:
                add("turing", False, system, speaker, w)
                add("match", False, system, speaker, w)
        for w in range(count, count + training_windows):
            for system in systems:
                add("turing", True, system, speaker, w)
                add("match", True, system, speaker, w)
    for k in range(attention):
        add("attention", False, "", speakers[k % len(speakers)], k)
    return out


def blocks_of(plan, stimuli):
    by_key = {c.stimulus: c for c in stimuli}
    out = {}
    for block, key in plan:
        out.setdefault(block, []).append(by_key[key])
    return out


def spread(counter, keys):
    values = [counter.get(k, 0) for k in keys]
    return max(values, default=0) - min(values, default=0)


def test_each_block_is_split_evenly_over_systems_and_speakers_and_meets_no_window_twice():
    systems, speakers = ("A", "B", "C"), ("JG", "JO")
    stimuli = study_set(systems, speakers, (12, 12), training_windows=4)
    counts = {"training_turing": 3, "training_match": 3, "turing": 10, "match": 8, "attention": 2}
    for seed in range(40):
        plan = design(stimuli, counts, {}, seed)
        blocks = blocks_of(plan, stimuli)
        for block, chosen in blocks.items():
            judged = [c for c in chosen if c.task != "attention"]
            assert len(judged) == counts[block], (seed, block)
            assert spread(Counter(c.system for c in judged), systems) <= 1, (seed, block)
            assert spread(Counter(c.speaker for c in judged), speakers) <= 1, (seed, block)
        windows = [c.window for c in sum(blocks.values(), []) if c.task != "attention"]
        assert len(set(windows)) == len(windows), seed
        assert len({key[0] for _, key in plan}) == len(plan)


def test_the_remainder_goes_to_different_systems_across_participants():
    stimuli = study_set(("A", "B", "C"), ("JG",), (10,))
    counts = {"training_turing": 0, "training_match": 0, "turing": 7, "match": 0, "attention": 0}
    larger = Counter()
    for seed in range(60):
        per_system = Counter(c.system for c in blocks_of(design(stimuli, counts, {}, seed), stimuli)["turing"])
        larger[per_system.most_common(1)[0][0]] += 1
    assert set(larger) == {"A", "B", "C"} and min(larger.values()) >= 10


def test_within_each_system_the_least_shown_pairs_come_first():
    systems = ("A", "B")
    stimuli = study_set(systems, ("JG", "JO"), (6, 6))
    counts = {"training_turing": 2, "training_match": 2, "turing": 6, "match": 4, "attention": 1}
    shown = Counter()
    for seed in range(36):
        for _, (pair, _side) in design(stimuli, counts, shown, seed):
            shown[pair] += 1
    for system in systems:
        counted = [n for p, n in shown.items() if p.startswith(f"turing-False-{system}-")]
        assert len(counted) == 12 and max(counted) - min(counted) <= 1, (system, counted)
        # Task 2 takes windows not met in task 1 first, and only then the least shown.
        counted = [n for p, n in shown.items() if p.startswith(f"match-False-{system}-")]
        assert len(counted) == 12 and max(counted) - min(counted) <= 2, (system, counted)


@settings(max_examples=150, deadline=None)
@given(systems=st.integers(1, 4), speakers=st.integers(1, 3), windows=st.lists(st.integers(2, 8), min_size=3,
                                                                                  max_size=3),
       counts=st.fixed_dictionaries({name: st.integers(0, 12) for name in COUNTS}), seed=st.integers(0, 10**6),
       shown=st.lists(st.integers(0, 5), min_size=200, max_size=200),
       missing=st.lists(st.integers(0, 3), min_size=4, max_size=4))
def test_any_balanceable_design_is_even_over_systems_and_speakers(systems, speakers, windows, counts, seed, shown,
                                                                  missing):
    """Systems may lack some windows (``missing``: how many of each speaker's first test windows): where they
    lack none, speakers are even too."""
    names, voices = "ABCD"[:systems], ("JG", "JO", "EL")[:speakers]
    lacking = {(name, f"f{w}") for name, n in zip(names, missing) for w in range(n)}
    stimuli = [c for c in study_set(names, voices, windows[:speakers], training_windows=2)
               if c.training or (c.system, c.window[1]) not in lacking]
    pairs = sorted({c.pair for c in stimuli})
    shown = dict(zip(pairs, shown))
    available = {(c.task, c.training): 0 for c in stimuli}
    for c in stimuli:
        available[(c.task, c.training)] += 1
    counts = {name: min(n, available.get(DRAWS_ON[name], 0) // 2) for name, n in counts.items()}
    for _ in TEST_BLOCKS:  # what the refusal says would work does
        try:
            check_balance(stimuli, counts)
        except Unbalanced as error:
            option, count = str(error).split()[:2]
            fewer = int(str(error).split(f"use {option} ")[1].split()[0])
            assert int(count) > fewer and option in ("--turing", "--match")
            counts[option[2:]] = fewer
    check_balance(stimuli, counts)
    blocks = blocks_of(design(stimuli, counts, shown, seed), stimuli)
    for block in BLOCKS:
        judged = [c for c in blocks.get(block.name, []) if c.task != "attention"]
        assert len(judged) == counts[block.name]
        offered = [c for c in stimuli if (c.task, c.training) == (block.task.name, block.training)]
        assert spread(Counter(c.system for c in judged), {c.system for c in offered}) <= 1, block
        if not lacking:  # a speaker more than one under another has given all its pairs
            given, pairs = Counter(c.speaker for c in judged), Counter(c.speaker for c in offered)
            most = max(given.values(), default=0)
            assert all(given[k] == pairs[k] // 2 for k in voices if given[k] < most - 1), block
    assert sum(c.task == "attention" for c in sum(blocks.values(), [])) == counts["attention"]


def test_the_refusal_says_which_system_is_short_and_what_count_would_do():
    stimuli = [c for c in study_set(("gan", "late"), ("JG",), (4,)) if not (c.system == "late" and c.window[1] in
                                                                          ("f0", "f1", "f2"))]
    counts = {"training_turing": 1, "training_match": 1, "turing": 4, "match": 2, "attention": 1}
    check_balance(stimuli, {**counts, "turing": 3})
    with pytest.raises(Unbalanced) as refused:
        check_balance(stimuli, counts)
    assert str(refused.value) == (
        "--turing 4 cannot be split evenly over 2 systems (the counts per system within one of each other; task 1 "
        "pairs: gan 4, late 1): 4 trials need 2 pairs of every system, but late has 1; use --turing 3 or fewer, or "
        "render more windows of late (more fragments, or a shorter --stride)")
    check_balance(stimuli, {**counts, "turing": 0, "match": 3})
    with pytest.raises(Unbalanced, match=r"^--match 4 .* 4 trials need 2 pairs of every system, but late has 1; "
                                         r"use --match 3 or fewer"):
        check_balance(stimuli, {**counts, "turing": 0, "match": 4})


motions = st.builds(Motion, st.sampled_from(["ground_truth", "gan"]), st.just("gruber"),
                    st.sampled_from(["1845", "3821"]), st.integers(0, 40).map(lambda k: k / 4),
                    st.sampled_from([0.5, 1.0, 2.0, 12.0]))


@settings(max_examples=200, deadline=None)
@given(st.lists(motions, max_size=40))
def test_the_overlaps_found_by_the_sweep_are_those_motion_overlaps_finds(shown):
    overlaps = Overlaps(shown)
    for m in shown:
        assert {overlaps.number[o] for o in shown if m.overlaps(o)} == overlaps.of[overlaps.number[m]]
