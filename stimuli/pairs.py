"""Planning the study set's pairs: 12-s windows, task-1 and task-2 pairs, training pairs, attention checks.

- task 1 (``turing``): ground truth vs each system, same window;
- task 2 (``match``): a system's motion for this window vs the same system's motion for a
  window of another fragment of the same speaker, heard with this window's speech;
- training pairs come from windows kept out of the test pairs;
- attention checks show one avatar standing still on the side the on-screen text names,
  so a participant who ignores the text and picks the livelier avatar fails them.
Every pair is planned in both left/right orders, a :class:`PairOrder` each, which is what
one stimulus clip shows. Random choices depend only on the seed and the item they are
made for, so adding a fragment leaves other choices alone.
"""
import random
from dataclasses import dataclass

from .source import GROUND_TRUTH, Source

STILL = "still"
SIDES = ("left", "right")


@dataclass(frozen=True)
class Window:
    speaker: str
    fragment: str
    start_s: float


@dataclass(frozen=True)
class Side:
    """What one avatar shows: a condition's motion for a fragment from a start, or standing still."""

    condition: str
    fragment: str | None = None
    start_s: float = 0.0


@dataclass(frozen=True)
class Pair:
    pair: str
    task: str  # turing, match, attention
    training: bool
    window: Window
    target: Side
    other: Side

    def orders(self) -> list["PairOrder"]:
        """The pair with its target on the left, then on the right."""
        return [PairOrder(self, side) for side in SIDES]


@dataclass(frozen=True)
class PairOrder:
    """A pair shown in one left/right order: what one stimulus clip shows."""

    pair: Pair
    target_side: str

    @property
    def left(self) -> Side:
        return self.pair.target if self.target_side == "left" else self.pair.other

    @property
    def right(self) -> Side:
        return self.pair.other if self.target_side == "left" else self.pair.target


def windows(duration_s: float, seconds: float, stride: float) -> list[float]:
    """Start times of the clip windows that fit in a fragment, every ``stride`` seconds."""
    starts, start = [], 0.0
    while start + seconds <= duration_s + 1e-6:
        starts.append(round(start, 6))
        start += stride
    return starts


def plan(source: Source, seconds: float, stride: float, seed: int, training_windows: int = 3,
         attention_pairs: int = 2) -> list[Pair]:
    """All pairs of the study set, in a fixed order."""
    fragments = source.fragments
    all_windows = [Window(f.speaker, f.fragment, start)
                   for f in fragments.values() for start in windows(f.duration_s, seconds, stride)]
    training = _training_windows(all_windows, training_windows, seed)
    pairs: list[Pair] = []

    def add(task, window, target, other):
        pairs.append(Pair(f"pair-{len(pairs) + 1:03d}", task, window in training, window, target, other))

    for window in all_windows:
        fragment = fragments[(window.speaker, window.fragment)]
        if GROUND_TRUTH in fragment.motions:
            for system in source.systems:
                if system in fragment.motions:
                    add("turing", window, Side(GROUND_TRUTH, window.fragment, window.start_s),
                        Side(system, window.fragment, window.start_s))
    for window in all_windows:
        fragment = fragments[(window.speaker, window.fragment)]
        for system in source.systems:
            if system not in fragment.motions:
                continue
            others = [f for f in fragments.values() if f.speaker == window.speaker
                      and f.fragment != window.fragment and system in f.motions]
            if not others:
                continue
            rng = random.Random(f"{seed}:match:{window}:{system}")
            other = rng.choice(others)
            start = rng.choice(windows(other.duration_s, seconds, stride))
            add("match", window, Side(system, window.fragment, window.start_s), Side(system, other.fragment, start))
    test_windows = [w for w in all_windows if w not in training]
    rng = random.Random(f"{seed}:attention")
    for window in rng.sample(test_windows, min(attention_pairs, len(test_windows))):
        fragment = fragments[(window.speaker, window.fragment)]
        moving = GROUND_TRUTH if GROUND_TRUTH in fragment.motions else sorted(fragment.motions)[0]
        pairs.append(Pair(f"pair-{len(pairs) + 1:03d}", "attention", False, window, Side(STILL),
                          Side(moving, window.fragment, window.start_s)))
    return pairs


def _training_windows(all_windows: list[Window], count: int, seed: int) -> set[Window]:
    """Windows kept for training: taken in turn from each speaker, chosen by the seed."""
    rng = random.Random(f"{seed}:training")
    by_speaker: dict[str, list[Window]] = {}
    for window in all_windows:
        by_speaker.setdefault(window.speaker, []).append(window)
    for group in by_speaker.values():
        rng.shuffle(group)
    chosen: list[Window] = []
    while len(chosen) < count and any(len(g) > 1 for g in by_speaker.values()):
        for group in by_speaker.values():
            if len(chosen) < count and len(group) > 1:
                chosen.append(group.pop())
    return set(chosen)
