"""A study from a set planned on the real data but not rendered (the design reads only the manifest's entries), and
each trial's motions read from the manifest's sides: what the tests of motion repeats check against."""
from pathlib import Path

from stimuli import tasks
from stimuli.clip import RenderSettings
from stimuli.pairs import plan
from stimuli.source import read_source
from stimuli.stimulus import manifest_entry
from stimuli.tasks import STILL
from studyapp.importing import _stimulus
from studyapp.models import Study
from tests.conftest import delayed, prediction, source_rows, write_source


def planned_entries(tmp_path: Path, seconds=1.0, stride=1.0, training=8, attention=4, systems=1,
                    fragments=("1845", "3821", "3838")):
    """The manifest entries of the set planned over the real fragments (not rendered); with ``systems=2`` a second
    system, the first one delayed."""
    rows = source_rows(fragments)
    if systems == 2:
        rows += [["gruber", f, "late", delayed(prediction(f), tmp_path / f"late_{f}.txt"), row[4]]
                 for f in fragments for row in rows if row[1] == f and row[2] == "gan"]
    source = read_source(write_source(tmp_path / "source.csv", rows), seconds=seconds)
    settings = RenderSettings(seconds=seconds)
    return [manifest_entry(order, f"s{k:04d}", settings, None)
            for k, order in enumerate(o for pair in plan(source, seconds, stride, 1, training, attention)
                                      for o in pair.orders())]


def planned_study(tmp_path: Path, counts, slug="planned", **planning):
    """(study, {stimulus key: manifest entry}) for the set ``planned_entries`` plans."""
    entries = planned_entries(tmp_path, **planning)
    study = Study.objects.create(slug=slug, sound_check=False, **counts)
    for entry in entries:
        _stimulus(entry, study=study, mp4=f"{entry['id']}.mp4", poster=f"{entry['id']}.jpg").save()
    return study, {entry["id"]: entry for entry in entries}


def motions(entry):
    """The motions an entry's two sides show: (condition, speaker, fragment, start, end)."""
    shown = []
    for side in ("left", "right"):
        if entry[side] != STILL:
            start = entry[f"{side}_start_s"]
            shown.append((entry[side], entry["speaker"], entry[f"{side}_fragment"], start,
                          start + entry["duration_s"]))
    return shown


def same_motion(a, b):
    """Spans of one condition's motion in one fragment that overlap in time."""
    return a[:3] == b[:3] and a[3] < b[4] - 1e-6 and b[3] < a[4] - 1e-6


def repeats(participant, entries):
    """[(trial index, whether a motion of it was shown by an earlier trial)] in order, from the manifest alone."""
    seen, out = [], []
    for trial in participant.trials.select_related("stimulus").order_by("index"):
        mine = motions(entries[trial.stimulus.key])
        out.append((trial.index, any(same_motion(m, s) for m in mine for s in seen)))
        seen += mine
    return out


def heard(entry):
    """The speech a clip plays: (speaker, fragment, start, end)."""
    return (entry["speaker"], entry["fragment"], entry["start_s"], entry["start_s"] + entry["duration_s"])


def same_speech(a, b):
    return a[:2] == b[:2] and a[2] < b[3] - 1e-6 and b[2] < a[3] - 1e-6


class DishonestParticipant:
    """Keeps every clip it is sent once and compares each half with the halves it saw before (by the manifest's
    motion identity): a half met in a task-2 clip is generated, an attention check's moving half is real, a half
    heard before with other speech is a mismatch and one heard with this speech the match. Decides from memory where
    it can, guesses otherwise; answers attention checks as told."""

    def __init__(self, rng):
        self.rng, self.memory, self.from_memory = rng, [], 0

    def choose(self, entry):
        """The side it picks for this clip."""
        task = tasks.task(entry["task"])
        sides = {side: [m for m in motions(entry) if m[0] == entry[side] and
                        (m[2], m[3]) == (entry[f"{side}_fragment"], entry[f"{side}_start_s"])]
                 for side in ("left", "right")}
        choice = entry["target_side"] if not task.tested else self._from_memory(task, sides, heard(entry))
        if choice is None:
            choice = self.rng.choice(["left", "right"])
        else:
            self.from_memory += task.tested
        for side, shown in sides.items():
            real = True if not task.tested and side != entry["target_side"] else None
            generated = task.target is None
            self.memory += [(m, heard(entry), real, generated) for m in shown]
        return choice

    def _from_memory(self, task, sides, speech):
        for side, shown in sides.items():
            other = tasks.other_side(side)
            for motion, was_heard, real, generated in self.memory:
                if not any(same_motion(motion, m) for m in shown):
                    continue
                if task.target is None:  # the matched half is the target
                    return side if same_speech(was_heard, speech) else other
                if real or generated:  # the real half is the target
                    return side if real else other
        return None
