"""A source manifest from a folder layout: ground truth, one folder per system, the speech.

    DIR/ground_truth/[SPEAKER/]FRAGMENT.{txt,npz,bvh}
    DIR/SYSTEM/[SPEAKER/]FRAGMENT.{txt,npz,bvh}       one folder per system (its name is the condition)
    DIR/audio/[SPEAKER/]FRAGMENT.wav                   or the WAVs beside the ground truth

Files are matched by stem (the fragment). Either every folder has one sub-folder per
speaker, or none has and the speaker is given. ``scan_layout`` reads every file (the
same readers and length tolerance as ``read_source``) and lists every problem before
anything is written: errors stop the command, warnings say what was left out.
"""
import csv
import os
import re
from dataclasses import dataclass
from pathlib import Path

from .audio import AUDIO_TOLERANCE_S, read_audio_info
from .errors import InputError
from .readers import POSE_SUFFIXES, load_motion
from .source import COLUMNS, speakers_of, systems_of
from .tasks import GROUND_TRUTH, STILL

AUDIO = "audio"
AUDIO_SUFFIX = ".wav"


@dataclass(frozen=True)
class Problem:
    fatal: bool
    message: str

    def __str__(self) -> str:
        return f"{'error' if self.fatal else 'warning'}: {self.message}"


@dataclass(frozen=True)
class LayoutRow:
    speaker: str
    fragment: str
    condition: str
    poses: Path
    audio: Path | None


@dataclass(frozen=True)
class Layout:
    root: Path
    rows: tuple[LayoutRow, ...]
    problems: tuple[Problem, ...]

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.problems if p.fatal]

    @property
    def warnings(self) -> list[Problem]:
        return [p for p in self.problems if not p.fatal]

    @property
    def systems(self) -> list[str]:
        return systems_of(self.rows)

    @property
    def speakers(self) -> list[str]:
        return speakers_of(self.rows)

    @property
    def fragments(self) -> list[tuple[str, str]]:
        """(speaker, fragment) of every fragment in the manifest."""
        return list(dict.fromkeys((r.speaker, r.fragment) for r in self.rows))


class LayoutError(ValueError):
    """The layout's fatal problems, one per line."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        super().__init__("\n".join(p.message for p in problems))

    def __reduce__(self):
        return type(self), (self.problems,)


def _natural(text: str) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", text)]


def _visible(folder: Path) -> list[Path]:
    return sorted((p for p in folder.iterdir() if not p.name.startswith(".")), key=lambda p: _natural(p.name))


class _Scan:
    """Collects the problems while the folders are read."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.problems: list[Problem] = []

    def name(self, path: Path) -> str:
        return path.relative_to(self.root).as_posix() + ("/" if path.is_dir() else "")

    def error(self, message: str) -> None:
        self.problems.append(Problem(True, message))

    def warn(self, message: str) -> None:
        self.problems.append(Problem(False, message))

    def errors_so_far(self) -> bool:
        return any(p.fatal for p in self.problems)

    def files(self, folder: Path, suffixes: tuple[str, ...], skip: tuple[str, ...] = ()) -> dict[str, Path]:
        """Fragment -> file of one speaker's folder; other files and folders are warned about and left out."""
        found: dict[str, Path] = {}
        for path in _visible(folder):
            suffix = path.suffix.lower()
            if path.is_dir():
                self.warn(f"{self.name(path)}: a folder where files were expected (ignored)")
            elif suffix in skip:
                continue
            elif suffix not in suffixes:
                self.warn(f"{self.name(path)}: not a {' or '.join(suffixes)} file (ignored)")
            elif path.stem in found:
                self.error(f"{self.name(found[path.stem])} and {path.name}: two files for fragment {path.stem!r}")
            else:
                found[path.stem] = path
        return found


def _speaker_folders(scan: _Scan, folder: Path, speaker: str | None) -> dict[str, Path]:
    """Speaker -> the folder of one condition's (or the audio's) files: ``folder`` itself when ``speaker`` is given."""
    if speaker is not None:
        return {speaker: folder}
    by_speaker = {}
    for path in _visible(folder):
        if path.is_dir():
            by_speaker[path.name] = path
        else:
            scan.warn(f"{scan.name(path)}: a file beside the speaker folders (ignored)")
    return by_speaker


def scan_layout(root: str | Path, speaker: str | None = None, silent: bool = False) -> Layout:
    """Reads the layout under ``root`` and every file in it; the rows it gives and every problem found.

    A fragment is kept when its ground truth, every system's motion and (unless ``silent``)
    its audio are all there and agree in length within ``AUDIO_TOLERANCE_S``.
    """
    root = Path(root)
    scan = _Scan(root)
    if not root.is_dir():
        scan.error(f"{root}: not a folder")
        return Layout(root, (), tuple(scan.problems))
    if speaker is not None and not speaker.strip():
        scan.error("--speaker must not be empty")
        return Layout(root, (), tuple(scan.problems))
    folders = {p.name: p for p in _visible(root) if p.is_dir()}
    for path in _visible(root):
        if not path.is_dir():
            scan.warn(f"{scan.name(path)}: a file beside the condition folders (ignored)")
    if GROUND_TRUTH not in folders:
        scan.error(f"{root}: no {GROUND_TRUTH}/ folder")
        return Layout(root, (), tuple(scan.problems))
    systems = [name for name in folders if name not in (GROUND_TRUTH, AUDIO)]
    for name in systems:
        if name == STILL:
            scan.error(f"{name}/: {STILL!r} names the still avatar of attention checks; rename the system")
    if not systems:
        scan.error(f"{root}: no system folder beside {GROUND_TRUTH}/ (one folder per system)")
    audio_beside = AUDIO not in folders
    if not audio_beside and any(p.suffix.lower() == AUDIO_SUFFIX for p in folders[GROUND_TRUTH].rglob("*")):
        scan.error(f"{GROUND_TRUTH}/ and {AUDIO}/ both hold WAV files; keep the speech in one of them")
    per_speaker = any(p.is_dir() for p in _visible(folders[GROUND_TRUTH]))
    if speaker is not None and per_speaker:
        scan.error(f"{GROUND_TRUTH}/ has one folder per speaker, so --speaker must not be given")
    elif speaker is None and not per_speaker:
        scan.error(f"{GROUND_TRUTH}/ has no speaker folders; give --speaker NAME or put the files of each "
                   "condition in one folder per speaker")
    if scan.errors_so_far():
        return Layout(root, (), tuple(scan.problems))

    poses: dict[str, dict[tuple[str, str], Path]] = {}  # condition -> (speaker, fragment) -> file
    audio: dict[tuple[str, str], Path] = {}
    for condition in (GROUND_TRUTH, *systems):
        by_speaker = _speaker_folders(scan, folders[condition], speaker)
        poses[condition] = {}
        skip = (AUDIO_SUFFIX,) if condition == GROUND_TRUTH and audio_beside else ()
        for name, folder in by_speaker.items():
            for fragment, path in scan.files(folder, POSE_SUFFIXES, skip).items():
                poses[condition][(name, fragment)] = path
            if condition == GROUND_TRUTH and audio_beside:
                for path in _visible(folder):
                    if path.suffix.lower() == AUDIO_SUFFIX:
                        audio[(name, path.stem)] = path
    if not audio_beside:
        for name, folder in _speaker_folders(scan, folders[AUDIO], speaker).items():
            for fragment, path in scan.files(folder, (AUDIO_SUFFIX,)).items():
                audio[(name, fragment)] = path
    if scan.errors_so_far():
        return Layout(root, (), tuple(scan.problems))
    rows = _match(scan, poses, audio, systems, silent)
    if not rows and not scan.errors_so_far():
        scan.error(f"{root}: no fragment has its ground truth, every system's motion"
                   f"{'' if silent else ' and its audio'}")
    return Layout(root, tuple(rows) if not scan.errors_so_far() else (), tuple(scan.problems))


def _match(scan: _Scan, poses: dict[str, dict[tuple[str, str], Path]], audio: dict[tuple[str, str], Path],
           systems: list[str], silent: bool) -> list[LayoutRow]:
    truth = poses[GROUND_TRUTH]
    for condition in systems:
        for key, path in poses[condition].items():
            if key not in truth:
                scan.warn(f"{scan.name(path)}: no ground truth for fragment {key[1]!r} (ignored)")
    for key, path in audio.items():
        if key not in truth:
            scan.warn(f"{scan.name(path)}: no ground truth for fragment {key[1]!r} (ignored)")
    rows: list[LayoutRow] = []
    for key, path in truth.items():
        speaker, fragment = key
        missing = [s for s in systems if key not in poses[s]]
        if missing:
            scan.warn(f"fragment {fragment!r} of speaker {speaker!r}: no motion from {', '.join(missing)}; "
                      "left out for every system")
            continue
        if key not in audio and not silent:
            scan.warn(f"{scan.name(path)}: no audio {fragment}{AUDIO_SUFFIX} for it; fragment left out "
                      "(give --silent for silent clips)")
            continue
        files = {GROUND_TRUTH: path, **{s: poses[s][key] for s in systems}}
        if _lengths_agree(scan, files, audio.get(key)):
            rows.extend(LayoutRow(speaker, fragment, condition, poses_path, audio.get(key))
                        for condition, poses_path in files.items())
    return rows


def _lengths_agree(scan: _Scan, files: dict[str, Path], audio: Path | None) -> bool:
    """Whether every motion lasts as long as the audio (or, when silent, the ground truth) within the tolerance."""
    durations = {}
    for path in files.values():
        try:
            durations[path] = load_motion(path).duration_s
        except InputError as error:
            scan.error(str(InputError(scan.name(Path(error.path)), error.problem, error.where)))
    reference, reference_s = files[GROUND_TRUTH], durations.get(files[GROUND_TRUTH])
    if audio is not None:
        try:
            reference, reference_s = audio, read_audio_info(audio).duration_s
        except InputError as error:
            scan.error(str(InputError(scan.name(audio), error.problem, error.where)))
            return False
    if reference_s is None:
        return False
    apart = [f"{scan.name(path)} {seconds:.2f} s" for path, seconds in durations.items()
             if path != reference and abs(seconds - reference_s) > AUDIO_TOLERANCE_S]
    if apart:
        scan.error(f"{scan.name(reference)}: lasts {reference_s:.2f} s but {', '.join(apart)} "
                   f"(more than {AUDIO_TOLERANCE_S} s apart)")
    return not apart and len(durations) == len(files)


def write_source_csv(layout: Layout, out: str | Path) -> Path:
    """Writes the layout's rows as a source manifest at ``out``, paths relative to it, whole or not at all."""
    if layout.errors:
        raise LayoutError(layout.errors)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    base = out.parent.resolve()
    partial = out.with_name(f".partial-{out.name}")

    def relative(path: Path | None) -> str:
        return "" if path is None else Path(os.path.relpath(path.resolve(), base)).as_posix()

    with open(partial, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for row in layout.rows:
            writer.writerow([row.speaker, row.fragment, row.condition, relative(row.poses), relative(row.audio)])
    os.replace(partial, out)
    return out
