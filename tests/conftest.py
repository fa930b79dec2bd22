import csv
import fcntl
import os
import shutil
import wave
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "data" / "gestures-from-speech"
DATA = Path(os.environ.get("GESTURE_DATA", SHARED if SHARED.is_dir() else ROOT / "demo" / "gestures-from-speech"))
FRAGMENTS = ("1845", "3821", "3838")
# The set rendered once per session (``rendered_set``): 1-s clips of two fragments, 26 stimuli.
SET_FRAGMENTS = ("1845", "3821")
SET_SETTINGS = {"seconds": 1.0, "width": 320, "height": 116}
SET_OPTIONS = {"stride": 7.0, "training_windows": 2, "attention_pairs": 1}
# Sets the tests render are kept here between sessions: a stimulus's ID hashes the renderer's own files, so a change
# to the renderer renders them again, as it would an experimenter's set.
RENDERS = Path(os.environ.get("TEST_RENDERS", ROOT / "var" / "test-renders"))


def gt(fragment="1845"):
    return DATA / "gruber" / f"gt_interval_{fragment}.txt"


def prediction(fragment="1845"):
    return DATA / "gruber" / f"prediction_interval_{fragment}.txt"


def speech(fragment="1845"):
    return DATA / "gruber" / f"{fragment}.wav"


def all_sequences():
    return [gt(f) for f in FRAGMENTS] + [prediction(f) for f in FRAGMENTS]


def delayed(source, target, seconds=1.0, fps=15):
    """A second system made from the first, for tests that need two: the authors' text motion (one pose a line)
    delayed by ``seconds`` (its first pose held that long, its end cut), so that it still lasts as long as the speech
    and is as smooth as the original, but lags behind the speech it is heard with."""
    lines = source.read_text().splitlines(keepends=True)
    shift = round(seconds * fps)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text("".join([lines[0]] * shift + lines[:-shift]))
    return target


def write_source(path, rows):
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["speaker", "fragment", "condition", "poses", "audio"])
        writer.writerows(rows)
    return path


def source_rows(fragments=FRAGMENTS):
    rows = []
    for fragment in fragments:
        rows.append(["gruber", fragment, "ground_truth", gt(fragment), speech(fragment)])
        rows.append(["gruber", fragment, "gan", prediction(fragment), speech(fragment)])
    return rows


def write_wav(path, seconds, rate=16000):
    with wave.open(str(path), "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(rate)
        wav.writeframes(np.zeros(int(seconds * rate), np.int16).tobytes())
    return path


def truncated_text(path, source, lines):
    path.write_text("".join(open(source).readlines()[:lines]))
    return path


@pytest.fixture(scope="session")
def stage():
    from stimuli.scene import Stage

    stage = Stage()
    yield stage
    stage.close()


@dataclass(frozen=True)
class RenderedSet:
    """A real stimulus set: its source CSV, its OUT_DIR, the build's summary, and what it was built with."""

    source: Path
    out: Path
    summary: Any  # stimuli.build.BuildSummary
    settings: Any  # stimuli.clip.RenderSettings
    options: dict  # build_stimulus_set's other keywords

    @property
    def manifest(self) -> Path:
        return self.out / "manifest.json"

    def copy_to(self, target: Path) -> Path:
        """OUT_DIR copied to ``target`` (files with their times), for a test that writes into a set."""
        shutil.copytree(self.out, target)
        return target


@contextmanager
def kept_render(name: str):
    """A folder under RENDERS for one set's inputs and OUT_DIR, held under a lock: test processes render it one at a
    time, and the later ones find it rendered."""
    folder = RENDERS / name
    folder.mkdir(parents=True, exist_ok=True)
    with open(RENDERS / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield folder


@pytest.fixture(scope="session")
def rendered_set(tmp_path_factory):
    """The one set rendered for the tests (kept between sessions, see RENDERS): read it where it is, write only into
    ``copy_to``'s copy."""
    from stimuli.build import build_stimulus_set
    from stimuli.clip import RenderSettings

    rows = write_source(tmp_path_factory.mktemp("rendered-set") / "source.csv", source_rows(SET_FRAGMENTS))
    settings = RenderSettings(**SET_SETTINGS)
    with kept_render("session-set") as folder:
        source = folder / "source.csv"
        if not source.is_file() or source.read_bytes() != rows.read_bytes():
            shutil.copyfile(rows, folder / ".partial-source.csv")
            (folder / ".partial-source.csv").replace(source)
        summary = build_stimulus_set(source, folder / "out", settings, workers=2, **SET_OPTIONS)
    return RenderedSet(source, folder / "out", summary, settings, dict(SET_OPTIONS))


SLOW_KINDS = ("renders_set", "browser", "montecarlo", "servers")  # the markers of pyproject.toml


def pytest_collection_modifyitems(items):
    """The slow kinds first: the two test processes (bin/test) then share out the short tests at the end and finish
    together, rather than one of them running a long test alone."""
    items.sort(key=lambda item: not any(item.get_closest_marker(kind) for kind in SLOW_KINDS))
