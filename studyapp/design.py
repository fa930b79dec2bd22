"""Each participant's design: which stimuli, in which order, on which side. Pure functions.

- blocks in the paper's order: training task 1, training task 2, task 1, task 2;
- each block split evenly across systems (the generated condition judged: task 1's pairs are ground truth vs a
  system, task 2's a system vs itself), the counts per system differing by at most one, the remainder given to
  systems at random; a test block that cannot be split so is refused when the study is created
  (:func:`check_balance`), a training block is split as evenly as its pairs allow;
- within that, each block split evenly across speakers, the remainder given to speakers at random, and each
  system's share spread across the speakers;
- within a system and speaker, pairs showing no motion the participant has met yet first (a motion: a condition's
  movement over a time span of a fragment, on either side, in any block; spans overlapping in time are the same
  motion): a motion met before can be recognised, and what the participant learnt about it then (a task-2 side is
  generated, an attention check's moving side is real, a side heard with other speech is the mismatch) gives the
  answer away; then, least harmful first, the pairs repeating fewest motions, then those whose window (the speech
  heard) is new, then the least-shown pairs (counts over participants still active), ties broken at random, so
  across participants every pair of a system is shown about equally often;
- test blocks choose first, then the attention checks, then the practice, so that a set too small for fresh motions
  throughout repeats them where they matter least (neither is analysed); of several draws, the first with no
  repeat, else the one whose analysed trials repeat fewest;
- the target on the left in half of each block's trials (±1), then the order shuffled;
- attention checks at random positions in the test blocks (not a system question: split across speakers only), the
  first in the first half of the first test block, so that a participant who does not follow the text learns it
  early.
"""
import random
from collections import Counter
from dataclasses import dataclass
from typing import Any

from stimuli import tasks

from .blocks import ATTENTION, BLOCKS, BY_NAME, DRAWS_ON, TEST_BLOCKS

TOLERANCE_S = 1e-6


@dataclass(frozen=True)
class Motion:
    """One side's movement: a condition's motion for a span of a fragment (seconds)."""

    condition: str
    speaker: str
    fragment: str
    start_s: float
    duration_s: float

    def overlaps(self, other: "Motion") -> bool:
        """The same condition over spans of one fragment that share some time: the same motion to a viewer."""
        return ((self.condition, self.speaker, self.fragment) == (other.condition, other.speaker, other.fragment)
                and self.start_s < other.start_s + other.duration_s - TOLERANCE_S
                and other.start_s < self.start_s + self.duration_s - TOLERANCE_S)


def motions_of(stimulus) -> tuple[Motion, ...]:
    """The motions a Stimulus shows, from its sides as its task builds them (stimuli.pairs): both conditions over
    the window (a condition as target), the system over the window and over the mismatch (the system's own motion
    as target), the moving side over the window (standing still as target)."""
    target = tasks.task(stimulus.task).target
    duration = stimulus.duration_s

    def over(condition, fragment, start):
        return Motion(condition, stimulus.speaker, fragment, round(float(start), 3), duration)

    window = (stimulus.fragment, stimulus.start_s)
    if target is None:  # a study imported before mismatches had a start knows only the window's side
        mismatch = () if stimulus.mismatch_start_s is None else (
            over(stimulus.right, stimulus.mismatch_fragment, stimulus.mismatch_start_s),)
        return (over(stimulus.left, *window), *mismatch)
    return tuple(over(condition, *window) for condition in (stimulus.left, stimulus.right) if condition != tasks.STILL)


class Shown:
    """What one participant has been shown so far: windows (the speech heard) and motions."""

    def __init__(self):
        self.windows: set[Any] = set()
        self._motions: dict[tuple[str, str, str], list[Motion]] = {}

    def repeats(self, motions) -> int:
        """How many of ``motions`` overlap one already shown."""
        return sum(any(m.overlaps(seen) for seen in self._motions.get((m.condition, m.speaker, m.fragment), ()))
                   for m in motions)

    def add(self, window, motions):
        self.windows.add(window)
        for m in motions:
            self._motions.setdefault((m.condition, m.speaker, m.fragment), []).append(m)


class Overlaps:
    """The distinct motions of a set, numbered, and which overlap which (Motion.overlaps): found once per design by
    a sweep over each condition's spans of a fragment, so that a draw's thousands of questions "does this pair
    repeat a motion?" are lookups of small ints."""

    def __init__(self, motions):
        groups: dict[tuple[str, str, str], list[Motion]] = {}
        self.number: dict[Motion, int] = {}
        for m in motions:
            if m not in self.number:
                self.number[m] = len(self.number)
                groups.setdefault((m.condition, m.speaker, m.fragment), []).append(m)
        self.of: list[set[int]] = [set() for _ in self.number]  # by number: those it overlaps, itself included
        for group in groups.values():
            group.sort(key=lambda m: m.start_s)
            for i, m in enumerate(group):
                for other in group[i:]:
                    if other.start_s >= m.start_s + m.duration_s - TOLERANCE_S:
                        break  # this one, and every one after it, starts once m has ended
                    if m.overlaps(other):
                        self.of[self.number[m]].add(self.number[other])
                        self.of[self.number[other]].add(self.number[m])

    def numbers(self, motions) -> tuple[int, ...]:
        return tuple(self.number[m] for m in motions)


class _Drawn:
    """Shown, for one draw over a set's numbered motions (Overlaps): the windows given so far, and the numbers of
    the motions that overlap one given."""

    def __init__(self, overlaps):
        self.windows: set[Any] = set()
        self._of, self._met = overlaps.of, set()

    def repeats(self, numbers) -> int:
        return sum(n in self._met for n in numbers)

    def add(self, window, numbers):
        self.windows.add(window)
        for n in numbers:
            self._met |= self._of[n]


def motion_seen(candidates) -> list[bool]:
    """For each of one participant's trials in order: whether it shows a motion an earlier trial showed."""
    shown, flags = Shown(), []
    for candidate in candidates:
        flags.append(shown.repeats(candidate.motions) > 0)
        shown.add(candidate.window, candidate.motions)
    return flags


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
    system: str = ""  # the generated condition judged (Stimulus.system); "" for attention checks
    motions: tuple[Motion, ...] = ()  # what its two sides show

    @classmethod
    def of(cls, stimulus):
        """The candidate for a Stimulus (saved or not)."""
        return cls(stimulus.pair, stimulus.task, stimulus.training, stimulus.speaker, stimulus.target_side, stimulus,
                   stimulus.window, stimulus.system, motions_of(stimulus))


class Unbalanced(ValueError):
    pass


def split(available, count, rng):
    """{key: n}: count split as evenly as ``available`` {key: most it can take} allows, each remainder to keys at
    random."""
    quotas = {key: 0 for key in available}
    left = min(count, sum(available.values()))
    while left:
        open_ = sorted(key for key in available if quotas[key] < available[key])
        level = min(quotas[key] for key in open_)
        lowest = [key for key in open_ if quotas[key] == level]
        for key in rng.sample(lowest, min(left, len(lowest))):
            quotas[key] += 1
            left -= 1
    return quotas


def most_balanced(available):
    """The largest count that splits over the systems with counts differing by at most one, given ``available``
    {system: pairs}: every system takes the fewest any has, those with more one pair more."""
    fewest = min(available.values())
    return fewest * len(available) + sum(n > fewest for n in available.values())


def _cells(pairs, systems, speakers, rng):
    """{(system, speaker): n} for one block: systems' totals as given, each spread over its speakers, the remainder
    to the speakers whose pairs of the system were shown least; then speakers' totals as even as the pairs allow.

    pairs : {(system, speaker): [how often each pair was shown], least first}; systems, speakers : {name: quota}
    """
    cells: Counter[tuple[str, str]] = Counter()
    left = dict(systems)
    speaker_left = dict(speakers)

    def key(cell):
        taken = cells[cell]
        return taken, pairs[cell][taken], -speaker_left[cell[1]], rng.random()

    while any(left.values()):
        most = max(left.values())
        system = rng.choice(sorted(s for s, n in left.items() if n == most))
        cell = min((c for c, shown in sorted(pairs.items()) if c[0] == system and cells[c] < len(shown)), key=key)
        cells[cell] += 1
        left[system] -= 1
        speaker_left[cell[1]] -= 1
    _even_speakers(cells, pairs, speakers, rng)
    return cells


def _even_speakers(cells, pairs, speakers, rng):
    """Moves trials between speakers within systems, along a chain of speakers, until no speaker over its quota can
    give one to a speaker under it (augmenting paths: the most even split the pairs allow); of the moves possible,
    those to the least-shown pairs first."""
    while True:
        given: Counter[str] = Counter()
        for (_, k), n in cells.items():
            given[k] += n
        over = [k for k in sorted(speakers) if given[k] > speakers[k]]
        under = {k for k in speakers if given[k] < speakers[k]}
        moves = sorted((c for c in pairs if cells[c] < len(pairs[c])), key=lambda c: (pairs[c][cells[c]], rng.random()))
        path = _chain(cells, moves, over, under)
        if not path:
            return
        for system, source, target in path:
            cells[(system, source)] -= 1
            cells[(system, target)] += 1


def _chain(cells, moves, over, under):
    """[(system, from speaker, to speaker)] leading from a speaker in ``over`` to one in ``under`` through cells
    that can take one more (``moves``, in the order to try them), or None."""
    reached: dict[str, list[tuple[str, str, str]]] = {k: [] for k in over}
    frontier = list(over)
    while frontier:
        following = []
        for source in frontier:
            for system, target in moves:
                if target not in reached and cells[(system, source)] > 0:
                    reached[target] = reached[source] + [(system, source, target)]
                    if target in under:
                        return reached[target]
                    following.append(target)
        frontier = following
    return None


def _pick_pairs(pairs, count, shown, rng, windows, used, motions):
    """count pairs split as evenly as they allow across systems, then speakers; pairs repeating fewest motions of
    ``used`` first, then those of windows not in it, then least shown first. ``pairs`` are (pair, speaker, system);
    ``used`` (a _Drawn) gains the chosen pairs' windows and motions ({pair: numbers})."""
    if not pairs or count <= 0:
        return []
    by_cell: dict[tuple[str, str], list[str]] = {}
    for name, speaker, system in pairs:
        by_cell.setdefault((system, speaker), []).append(name)
    available: Counter[str] = Counter()
    for (system, _), names in by_cell.items():
        available[system] += len(names)
    systems = split(available, count, rng)
    speakers = split(Counter(k for _, k, _ in pairs), count, rng)
    cells = _cells({cell: sorted(shown.get(n, 0) for n in names) for cell, names in by_cell.items()}, systems,
                   speakers, rng)
    draws = {name: rng.random() for name, _, _ in pairs}
    turns = [cell for cell in sorted(cells) for _ in range(cells[cell])]
    rng.shuffle(turns)  # cells take turns, so that none is first to the windows not met yet
    chosen = []
    for cell in turns:
        name = min(by_cell[cell], key=lambda n: (used.repeats(motions.get(n, ())), windows.get(n) in used.windows,
                                                 shown.get(n, 0), draws[n]))
        by_cell[cell].remove(name)
        chosen.append(name)
        used.add(windows.get(name), motions.get(name, ()))
    return chosen


def _balanced_sides(count, rng):
    sides = ["left"] * (count // 2) + ["right"] * (count // 2)
    if count % 2:
        sides.append(rng.choice(["left", "right"]))
    rng.shuffle(sides)
    return sides


def _by_pair(stimuli):
    by_pair: dict[tuple[str, bool, str], dict[str, Candidate]] = {}
    for candidate in stimuli:
        by_pair.setdefault((candidate.task, candidate.training, candidate.pair), {})[candidate.target_side] = candidate
    return by_pair


def _pairs_for(by_pair, count):
    """[(pair, speaker, system)] of the pairs in both orders a count draws on, {pair: window} and {pair: motions}."""
    task, training = DRAWS_ON[count]
    chosen = {p: next(iter(sides.values())) for (t, tr, p), sides in by_pair.items()
              if t == task and tr == training and len(sides) == 2}
    pairs = sorted((p, c.speaker, "" if count == ATTENTION else c.system) for p, c in chosen.items())
    return pairs, {p: c.window for p, c in chosen.items()}, {p: c.motions for p, c in chosen.items()}


def check_balance(stimuli, counts):
    """Raises Unbalanced, saying what would work, where a test block's trials cannot be split over its systems with
    counts differing by at most one (a system has too few pairs for its share)."""
    by_pair = _by_pair(stimuli)
    for block in BLOCKS:
        if block.training:
            continue
        pairs, _, _ = _pairs_for(by_pair, block.count_field)
        available = Counter(system for _, _, system in pairs)
        count = counts[block.count_field]
        if not available or count <= most_balanced(available):
            continue
        share, rest = divmod(count, len(available))
        listing = ", ".join(f"{system} {n}" for system, n in sorted(available.items()))
        short = sorted(s for s, n in available.items() if n < share)
        if short:
            why = "but " + " and ".join(f"{s} has {available[s]}" for s in short)
        else:
            short = sorted(s for s, n in available.items() if n == share)
            spare = len(available) - len(short)
            why = f"but {f'only {spare}' if spare else 'none'} {'has' if spare < 2 else 'have'} more than {share}"
        option = f"--{block.count_field.replace('_', '-')}"
        raise Unbalanced(
            f"{option} {count} cannot be split evenly over {len(available)} systems (the counts per system within one "
            f"of each other; {block.label} pairs: {listing}): {count} trials need {share} pairs of every system"
            f"{f' and one more of {rest} of them' if rest else ''}, {why}; use {option} {most_balanced(available)} "
            f"or fewer, or render more windows of {', '.join(short)} (more fragments, or a shorter --stride)")


ATTEMPTS = 8  # draws of a design tried before settling for the one repeating fewest motions


def design(stimuli, counts, shown, seed):
    """[(block, stimulus)] for one participant: of up to ATTEMPTS draws, the first that repeats no motion, else
    the one whose test trials repeat fewest, then whose trials do (a greedy draw can miss a design with none).

    stimuli : [Candidate] every stimulus of the study (both orders of every pair)
    counts  : {count: n} for every count in blocks.COUNTS (Study.counts())
    shown   : {pair: how many active participants were given it}
    """
    by_pair = _by_pair(stimuli)
    overlaps = Overlaps(m for candidate in stimuli for m in candidate.motions)
    pools = {}
    for count in DRAWS_ON:
        pairs, windows, motions = _pairs_for(by_pair, count)
        pools[count] = pairs, windows, {p: overlaps.numbers(shows) for p, shows in motions.items()}
    best, best_harm = None, None
    for attempt in range(ATTEMPTS):
        plan = _draw(by_pair, pools, overlaps, counts, shown,
                     random.Random(seed if attempt == 0 else f"{seed}:{attempt}"))
        flags = motion_seen([candidate for _, candidate in plan])
        analysed = [f for (b, c), f in zip(plan, flags) if not BY_NAME[b].training and tasks.task(c.task).tested]
        harm = (sum(analysed), sum(flags))
        if best_harm is None or harm < best_harm:
            best, best_harm = plan, harm
        if not any(harm):
            break
    return [(block, candidate.stimulus) for block, candidate in best or []]


def _draw(by_pair, pools, overlaps, counts, shown, rng):
    """One greedy draw of the design: [(block, Candidate)]. ``pools``: {count: _pairs_for(by_pair, count)}, the
    motions as their numbers in ``overlaps``."""
    used = _Drawn(overlaps)
    blocks: dict[str, list[Candidate]] = {}

    def pick(block):
        pairs, windows, motions = pools[block.count_field]
        picked = _pick_pairs(pairs, counts[block.count_field], shown, rng, windows, used, motions)
        blocks[block.name] = [by_pair[(block.task.name, block.training, p)][side]
                              for p, side in zip(picked, _balanced_sides(len(picked), rng))]
        rng.shuffle(blocks[block.name])

    for block in BLOCKS:  # test blocks first, in the registry's order
        if not block.training:
            pick(block)
    # Checks' speech is not counted as heard: their motions are what a later trial could give away.
    pairs, windows, motions = pools[ATTENTION]
    for k, pair in enumerate(_pick_pairs(pairs, counts[ATTENTION], shown, rng, {}, used, motions)):
        into = blocks[TEST_BLOCKS[k % len(TEST_BLOCKS)]]
        lefts = sum(c.target_side == "left" for c in into)
        rights = len(into) - lefts
        side = "left" if lefts < rights else "right" if rights < lefts else rng.choice(["left", "right"])
        # The first check in the first half of the first test block; a check placed before it is earlier still.
        into.insert(rng.randint(0, len(into) // 2) if k == 0 else rng.randint(0, len(into)),
                    by_pair[(*DRAWS_ON[ATTENTION], pair)][side])
    for block in BLOCKS:
        if block.training:
            pick(block)
    return [(block.name, candidate) for block in BLOCKS for candidate in blocks[block.name]]
