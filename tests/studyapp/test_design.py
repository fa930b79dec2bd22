from collections import Counter

from studyapp.design import Candidate, design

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
