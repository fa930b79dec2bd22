"""Each participant's design: which stimuli, in which order, on which side. Pure functions.

- blocks in the paper's order: training task 1, training task 2, task 1, task 2;
- each block split evenly across speakers, the remainder given to speakers at random;
- within a speaker, pairs whose window (the speech heard) the participant has not met in an earlier block
  first: task 2's matched side is the very motion and audio of task 1's generated side for that window, so
  meeting a window twice would give task 1's answer away; then the least-shown pairs (counts over participants
  still active), ties broken at random, so across participants every pair is shown about equally often;
- the target on the left in half of each block's trials (±1), then the order shuffled;
- attention checks at random positions in the two test blocks.
"""
import random
from dataclasses import dataclass

from .blocks import ATTENTION, BLOCKS, DRAWS_ON, TEST_BLOCKS


@dataclass(frozen=True)
class Candidate:
    """A stimulus as the design sees it; ``stimulus`` is what the design hands back (the model row)."""

    pair: str
    task: str
    training: bool
    speaker: str
    target_side: str
    stimulus: object
    window: tuple = ()  # the speech heard: (speaker, fragment, start_s)


def _pick_pairs(pairs, count, shown, rng, windows=None, used=frozenset()):
    """count pairs split evenly across speakers, pairs of windows not in ``used`` first, then least shown first."""
    windows = windows or {}

    def rank(n):
        return (windows.get(n) in used, shown.get(n, 0), rng.random())

    by_speaker = {}
    for pair in pairs:
        by_speaker.setdefault(pair[1], []).append(pair[0])
    speakers = sorted(by_speaker)
    if not speakers or count <= 0:
        return []
    quotas = {s: count // len(speakers) for s in speakers}
    for speaker in rng.sample(speakers, count % len(speakers)):
        quotas[speaker] += 1
    ranked = {s: sorted(names, key=rank) for s, names in by_speaker.items()}
    chosen = []
    for speaker in speakers:
        chosen += ranked[speaker][:quotas[speaker]]
    if len(chosen) < count:  # a speaker with too few pairs: fill from the others, least shown first
        rest = sorted((n for s in speakers for n in ranked[s] if n not in chosen), key=rank)
        chosen += rest[:count - len(chosen)]
    return chosen


def _balanced_sides(count, rng):
    sides = ["left"] * (count // 2) + ["right"] * (count // 2)
    if count % 2:
        sides.append(rng.choice(["left", "right"]))
    rng.shuffle(sides)
    return sides


def design(stimuli, counts, shown, seed):
    """[(block, stimulus)] for one participant.

    stimuli : [Candidate] every stimulus of the study (both orders of every pair)
    counts  : {count: n} for every count in blocks.COUNTS (Study.counts())
    shown   : {pair: how many active participants were given it}
    """
    rng = random.Random(seed)
    by_pair = {}
    for candidate in stimuli:
        by_pair.setdefault((candidate.task, candidate.training, candidate.pair), {})[candidate.target_side] = candidate

    used = set()

    def pairs_of(count):
        task, training = DRAWS_ON[count]
        pairs = sorted({(p, next(iter(sides.values())).speaker) for (t, tr, p), sides in by_pair.items()
                        if t == task and tr == training})
        windows = {p: next(iter(sides.values())).window for (t, tr, p), sides in by_pair.items()
                   if t == task and tr == training}
        picked = _pick_pairs(pairs, counts[count], shown, rng, windows, frozenset(used))
        used.update(windows[p] for p in picked)
        return picked

    blocks = {}
    for block in BLOCKS:
        picked = pairs_of(block.count)
        blocks[block.name] = [by_pair[(block.task, block.training, p)][side]
                              for p, side in zip(picked, _balanced_sides(len(picked), rng))]
        rng.shuffle(blocks[block.name])
    test_blocks = list(TEST_BLOCKS)
    rng.shuffle(test_blocks)
    for k, pair in enumerate(pairs_of(ATTENTION)):
        into = blocks[test_blocks[k % len(test_blocks)]]
        lefts = sum(c.target_side == "left" for c in into)
        rights = len(into) - lefts
        side = "left" if lefts < rights else "right" if rights < lefts else rng.choice(["left", "right"])
        into.insert(rng.randint(0, len(into)), by_pair[(*DRAWS_ON[ATTENTION], pair)][side])
    return [(block.name, candidate.stimulus) for block in BLOCKS for candidate in blocks[block.name]]
