"""Planning the study set's pairs: 12-s windows, a pair per task and window, training pairs.

How a task's pairs are built follows its ``target`` in the registry (``stimuli.tasks``):
- a condition (task 1: ground truth): that condition vs each system, same window;
- ``None``, the system's own motion (task 2): a system's motion for this window vs the same
  system's motion for a window of another fragment of the same speaker (the mismatch side),
  heard with this window's speech;
- ``STILL`` (attention checks): one avatar standing still on the side the on-screen text
  names, the other moving, in a few test windows, so a participant who ignores the text and
  picks the livelier avatar fails them.
Training pairs come from windows kept out of the test pairs. Every pair is planned in both
left/right orders, a :class:`PairOrder` each, which is what one stimulus clip shows. Random
choices depend only on the seed and the item they are made for, so adding a fragment leaves
other choices alone.
"""
import random
from collections.abc import Iterator
from dataclasses import dataclass

from .source import Fragment, Source
from .tasks import GROUND_TRUTH, STILL, TASKS, Task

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
    id: str  # "pair-001": the manifest's ``pair``, shared by the pair's two orders
    task: Task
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
    """All pairs of the study set, in a fixed order: the registry's tasks in turn, each over every window.

    ``attention_pairs``: how many test windows get a pair of each task whose target is ``STILL``.
    """
    fragments = source.fragments
    all_windows = [Window(f.speaker, f.fragment, start)
                   for f in fragments.values() for start in windows(f.duration_s, seconds, stride)]
    training = _training_windows(all_windows, training_windows, seed)
    pairs: list[Pair] = []
    for task in TASKS:
        if task.target == STILL:
            test_windows = [w for w in all_windows if w not in training]
            chosen = random.Random(f"{seed}:{task.name}").sample(test_windows, min(attention_pairs, len(test_windows)))
            sides = ((w, *_still(fragments[(w.speaker, w.fragment)], w)) for w in chosen)
        elif task.target is None:
            sides = ((w, target, other) for w in all_windows
                     for target, other in _mismatched(fragments, source.systems, w, seconds, stride, seed, task))
        else:
            sides = ((w, target, other) for w in all_windows
                     for target, other in _against(task.target, fragments[(w.speaker, w.fragment)], source.systems, w))
        for window, target, other in sides:
            pairs.append(Pair(f"pair-{len(pairs) + 1:03d}", task, window in training, window, target, other))
    return pairs


def _against(condition: str, fragment: Fragment, systems: list[str], window: Window) -> Iterator[tuple[Side, Side]]:
    """(target, other): the condition vs each system, both for this window."""
    if condition in fragment.motions:
        for system in systems:
            if system in fragment.motions:
                yield Side(condition, window.fragment, window.start_s), Side(system, window.fragment, window.start_s)


def _mismatched(fragments: dict[tuple, Fragment], systems: list[str], window: Window, seconds: float, stride: float,
                seed: int, task: Task) -> Iterator[tuple[Side, Side]]:
    """(target, other): each system's motion for this window vs its motion for a window of another fragment of the
    same speaker, both chosen by the seed."""
    fragment = fragments[(window.speaker, window.fragment)]
    for system in systems:
        if system not in fragment.motions:
            continue
        others = [f for f in fragments.values() if f.speaker == window.speaker
                  and f.fragment != window.fragment and system in f.motions]
        if not others:
            continue
        rng = random.Random(f"{seed}:{task.name}:{window}:{system}")
        other = rng.choice(others)
        start = rng.choice(windows(other.duration_s, seconds, stride))
        yield Side(system, window.fragment, window.start_s), Side(system, other.fragment, start)


def _still(fragment: Fragment, window: Window) -> tuple[Side, Side]:
    """(target, other): standing still vs the window's ground truth (or, without one, its first system's motion)."""
    moving = GROUND_TRUTH if GROUND_TRUTH in fragment.motions else sorted(fragment.motions)[0]
    return Side(STILL), Side(moving, window.fragment, window.start_s)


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
