"""The dishonest participant (tests/studyapp/planned_set.py) against the design of whichever tree is imported:
its accuracy on the test trials of many simulated participants, the share it decided from memory, and (where the
design marks motion_seen) its accuracy on the trials left unmarked. Chance is 50 %.

Run from a tree's root, the design under test first on the path:
    PYTHONPATH=. .venv/bin/python bench/dishonest.py           (this tree)
    PYTHONPATH=/work/main .venv/bin/python bench/dishonest.py  (another tree, e.g. before the fix)
"""
import importlib.util
import os
import random
import sys
import tempfile
from collections import Counter
from pathlib import Path

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "studyapp.settings")
import django  # noqa: E402

django.setup()

from stimuli import tasks  # noqa: E402
from studyapp import design  # noqa: E402
from studyapp.importing import _stimulus  # noqa: E402

HERE = Path(__file__).resolve().parent.parent
SETS = {  # the counts of a study on each planned set
    "fresh (1-s windows, 3 fragments, 2 systems)": (
        {"seconds": 1.0, "stride": 1.0, "training": 8, "attention": 4, "systems": 2},
        {"training_turing": 3, "training_match": 3, "turing": 12, "match": 8, "attention": 2}),
    "demo-like (12-s windows every 3 s)": (
        {"seconds": 12.0, "stride": 3.0, "training": 3, "attention": 2},
        {"training_turing": 2, "training_match": 2, "turing": 4, "match": 4, "attention": 2}),
}


def _planned_set():
    spec = importlib.util.spec_from_file_location("planned_set", HERE / "tests" / "studyapp" / "planned_set.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(participants=40):
    planned = _planned_set()
    print(f"design from {design.__file__}")
    for name, (planning, counts) in SETS.items():
        with tempfile.TemporaryDirectory() as scratch:
            entries = planned.planned_entries(Path(scratch), **planning)
        by_key = {e["id"]: e for e in entries}
        candidates = [design.Candidate.of(_stimulus(e)) for e in entries]
        shown: Counter[str] = Counter()
        right = trials = remembered = unmarked = unmarked_right = 0
        for k in range(participants):
            plan = design.design(candidates, counts, shown, k)
            shown.update(stimulus.pair for _, stimulus in plan)
            flags = (design.motion_seen([design.Candidate.of(s) for _, s in plan]) if hasattr(design, "motion_seen")
                     else [False] * len(plan))
            cheat = planned.DishonestParticipant(random.Random(k))
            for (_, stimulus), flagged in zip(plan, flags):
                entry = by_key[stimulus.key]
                before = cheat.from_memory
                correct = cheat.choose(entry) == entry["target_side"]
                if entry["training"] or not tasks.task(entry["task"]).tested:
                    continue
                trials += 1
                right += correct
                remembered += cheat.from_memory - before
                if not flagged:
                    unmarked += 1
                    unmarked_right += correct
        marks = "" if not hasattr(design, "motion_seen") else (
            f"; {unmarked_right / unmarked:.1%} right on the {unmarked} trials not marked motion_seen" if unmarked
            else "; every one marked motion_seen")
        print(f"{name}: {right / trials:.1%} right over {trials} test trials of {participants} participants, "
              f"{remembered / trials:.0%} decided from memory{marks}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
