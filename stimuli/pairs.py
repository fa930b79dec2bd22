"""Planning the study set's pairs: 12-s windows, a pair per task and window, training pairs.

How a task's pairs are built follows its ``target`` in the registry (``stimuli.tasks``):
- a condition (task 1: ground truth): that condition vs each system, same window;
- ``None``, the system's own motion (task 2): a system's motion for this window vs the same
  system's motion for a window of another fragment of the same speaker (the mismatch side),
  heard with this window's speech;
- ``STILL`` (attention checks): one avatar standing still on the side the on-screen text
  names, the other moving, in a few test windows, so a participant who ignores the text and
  picks the livelier avatar fails them.
Practice windows are kept apart: no test pair uses them, as either side or as a mismatch, and
the training pairs, their mismatched partners and the attention checks' moving sides come only
from them, so that nothing met in practice or in a check is met again in a test pair (a motion
remembered from there would give its answer away). Every pair is planned in both
left/right orders, a :class:`PairOrder` each, which is what one stimulus clip shows. Random
choices depend only on the seed and the item they are made for, so adding a fragment leaves
other choices alone.
"""
import random
from collections.abc import Iterator
from dataclasses import dataclass

from .errors import InputError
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

    ``training_windows``: how many windows are kept apart for practice and attention checks; ``attention_pairs``:
    how many of them get a pair whose target is ``STILL``. Refuses (InputError) a set whose practice windows
    cannot be kept apart with partners for their task-2 pairs, and more attention pairs than practice windows.
    """
    fragments = source.fragments
    all_windows = [Window(f.speaker, f.fragment, start)
                   for f in fragments.values() for start in windows(f.duration_s, seconds, stride)]
    practice = _training_windows(all_windows, training_windows, seed)
    kept = [w for w in all_windows if w in practice]  # in the source's order: a set's would vary between runs
    test = [w for w in all_windows if w not in practice]
    _check_apart(source, all_windows, practice, training_windows, seed, stride)
    if attention_pairs > len(kept):  # each check is a practice window's pair: fewer checks would go unnoticed
        raise InputError(source.path, f"--attention {attention_pairs} needs {attention_pairs} practice windows, but "
                                      f"--training {training_windows} keeps {len(kept)} apart; use --attention "
                                      f"{len(kept)} or fewer, or a larger --training")
    pairs: list[Pair] = []
    for task in TASKS:
        if task.target == STILL:
            chosen = random.Random(f"{seed}:{task.name}").sample(kept, min(attention_pairs, len(kept)))
            sides = ((w, *_still(fragments[(w.speaker, w.fragment)], w)) for w in chosen)
        elif task.target is None:
            sides = ((w, target, other) for w in all_windows
                     for target, other in _mismatched(fragments, source.systems, w, kept if w in practice
                                                      else test, seed, task))
        else:
            sides = ((w, target, other) for w in all_windows
                     for target, other in _against(task.target, fragments[(w.speaker, w.fragment)], source.systems, w))
        for window, target, other in sides:
            training = window in practice and task.target != STILL
            pairs.append(Pair(f"pair-{len(pairs) + 1:03d}", task, training, window, target, other))
    return pairs


def practice_fields(pairs) -> dict:
    """The manifest's word on the practice windows: kept apart from every test pair, and which they are."""
    kept = sorted({p.window for p in pairs if p.training}, key=lambda w: (w.speaker, w.fragment, w.start_s))
    return {"practice_windows_apart": True,
            "practice_windows": [{"speaker": w.speaker, "fragment": w.fragment, "start_s": w.start_s} for w in kept]}


def _check_apart(source: Source, all_windows: list[Window], practice: set[Window], count: int, seed: int,
                 stride: float) -> None:
    """Refuses practice windows that cannot be kept apart with a task-2 partner from another fragment on each side
    of the divide, saying which --training would do."""
    problem = _apart_problem(source, all_windows, practice)
    if problem is None:
        return
    would = [n for n in sorted(range(0, 4 * count + 5), key=lambda n: (n == 0, abs(n - count), -n)) if n != count
             and _apart_problem(source, all_windows, _training_windows(all_windows, n, seed)) is None][:1]
    raise InputError(source.path, f"{problem}; use --training {would[0] if would else 0}, or render more "
                                  f"fragments of the speaker (or use a shorter --stride than {stride:g})")


def _apart_problem(source: Source, all_windows: list[Window], practice: set[Window]) -> str | None:
    """Why these practice windows leave a speaker's task-2 pairs without partners, or None: practice windows and
    test windows each need two fragments of the speaker (where the speaker has two)."""
    if not any(task.target is None for task in TASKS):
        return None
    for speaker in source.speakers:
        mine = [w for w in all_windows if w.speaker == speaker]
        kept = {w.fragment for w in mine if w in practice}
        tested = {w.fragment for w in mine if w not in practice}
        if len({w.fragment for w in mine}) < 2 or ((not kept or len(kept) > 1) and len(tested) > 1):
            continue
        return (f"speaker {speaker} has {len(mine)} windows in {len({w.fragment for w in mine})} fragments: keeping "
                f"{sum(w in practice for w in mine)} of them apart for practice and attention checks leaves practice "
                f"windows in {len(kept)} fragment(s) and test windows in {len(tested)}, and each needs 2 so that "
                f"every task-2 pair has a mismatched partner from another fragment on its own side")
    return None


def _against(condition: str, fragment: Fragment, systems: list[str], window: Window) -> Iterator[tuple[Side, Side]]:
    """(target, other): the condition vs each system, both for this window."""
    if condition in fragment.motions:
        for system in systems:
            if system in fragment.motions:
                yield Side(condition, window.fragment, window.start_s), Side(system, window.fragment, window.start_s)


def _mismatched(fragments: dict[tuple, Fragment], systems: list[str], window: Window, partners: list[Window],
                seed: int, task: Task) -> Iterator[tuple[Side, Side]]:
    """(target, other): each system's motion for this window vs its motion for a window of another fragment of the
    same speaker among ``partners``, chosen by the seed."""
    fragment = fragments[(window.speaker, window.fragment)]
    for system in systems:
        if system not in fragment.motions:
            continue
        others = [w for w in partners if w.speaker == window.speaker and w.fragment != window.fragment
                  and system in fragments[(w.speaker, w.fragment)].motions]
        if not others:
            continue
        other = random.Random(f"{seed}:{task.name}:{window}:{system}").choice(others)
        yield Side(system, window.fragment, window.start_s), Side(system, other.fragment, other.start_s)


def _still(fragment: Fragment, window: Window) -> tuple[Side, Side]:
    """(target, other): standing still vs the window's ground truth (or, without one, its first system's motion)."""
    moving = GROUND_TRUTH if GROUND_TRUTH in fragment.motions else sorted(fragment.motions)[0]
    return Side(STILL), Side(moving, window.fragment, window.start_s)


def _training_windows(all_windows: list[Window], count: int, seed: int) -> set[Window]:
    """Windows kept apart for practice: taken in turn from each speaker, within a speaker from the fragment with
    fewest kept so far (so that task-2 practice pairs find partners), chosen by the seed; a speaker keeps at least
    one window of each fragment for tests."""
    rng = random.Random(f"{seed}:training")
    by_speaker: dict[str, dict[str, list[Window]]] = {}
    for window in all_windows:
        by_speaker.setdefault(window.speaker, {}).setdefault(window.fragment, []).append(window)
    for group in by_speaker.values():
        for windows_of in group.values():
            rng.shuffle(windows_of)
    chosen: list[Window] = []
    taken: dict[tuple[str, str], int] = {}

    def spare(speaker):
        return sorted(f for f, group in by_speaker[speaker].items() if len(group) > 1)

    while len(chosen) < count and any(spare(k) for k in by_speaker):
        for speaker in by_speaker:
            options = spare(speaker)
            if len(chosen) < count and options:
                fragment = min(options, key=lambda f: (taken.get((speaker, f), 0), rng.random()))
                chosen.append(by_speaker[speaker][fragment].pop())
                taken[(speaker, fragment)] = taken.get((speaker, fragment), 0) + 1
    return set(chosen)
