"""The source manifest: a CSV with columns speaker,fragment,condition,poses,audio.

One row per fragment and condition; ``condition`` is ``ground_truth`` or a system's
name; paths are relative to the CSV. ``read_source`` checks everything a render will
touch (every pose file, every audio file and their lengths) before anything is written.
"""
import csv
from dataclasses import dataclass
from pathlib import Path

from .audio import AUDIO_TOLERANCE_S, read_audio_info
from .errors import InputError
from .readers import load_motion
from .tasks import GROUND_TRUTH

COLUMNS = ("speaker", "fragment", "condition", "poses", "audio")


@dataclass(frozen=True)
class SourceRow:
    line: int
    speaker: str
    fragment: str
    condition: str
    poses: Path
    audio: Path | None
    duration_s: float


@dataclass(frozen=True)
class Fragment:
    speaker: str
    fragment: str
    audio: Path | None
    duration_s: float
    motions: dict[str, Path]  # condition -> pose file


@dataclass(frozen=True)
class Source:
    path: Path
    rows: tuple[SourceRow, ...]

    @property
    def fragments(self) -> dict[tuple[str, str], Fragment]:
        """(speaker, fragment) -> Fragment, in the CSV's order."""
        grouped: dict[tuple[str, str], list[SourceRow]] = {}
        for row in self.rows:
            grouped.setdefault((row.speaker, row.fragment), []).append(row)
        fragments = {}
        for key, rows in grouped.items():
            fragments[key] = Fragment(
                speaker=key[0], fragment=key[1], audio=rows[0].audio,
                duration_s=min(r.duration_s for r in rows), motions={r.condition: r.poses for r in rows})
        return fragments

    @property
    def systems(self) -> list[str]:
        return systems_of(self.rows)

    @property
    def speakers(self) -> list[str]:
        return speakers_of(self.rows)


def systems_of(rows) -> list[str]:
    """The generated conditions among rows with a ``condition``, sorted."""
    return sorted({r.condition for r in rows if r.condition != GROUND_TRUTH})


def speakers_of(rows) -> list[str]:
    """The speakers among rows with a ``speaker``, in their first order."""
    return list(dict.fromkeys(r.speaker for r in rows))


def read_source(path: str | Path, seconds: float, silent: bool = False) -> Source:
    """Reads and checks the CSV and every file it names; raises InputError on the first problem."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "source manifest not found")
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            reader = csv.DictReader(handle)
            header = [h.strip() for h in reader.fieldnames or []]
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise InputError(path, f"missing column(s) {', '.join(missing)} (expected {','.join(COLUMNS)})",
                                 "line 1")
            raw = [(number, {k.strip(): (v or "").strip() for k, v in record.items() if k})
                   for number, record in enumerate(reader, start=2)]
    except (UnicodeDecodeError, csv.Error) as error:
        raise InputError(path, f"not a readable CSV file ({error})") from None
    if not raw:
        raise InputError(path, "no rows")
    rows: list[SourceRow] = []
    seen: dict[tuple[str, str, str], int] = {}  # (speaker, fragment, condition) -> line
    audio_of: dict[tuple[str, str], Path | None] = {}
    for number, record in raw:
        where = f"line {number}"
        for column in ("speaker", "fragment", "condition", "poses"):
            if not record.get(column):
                raise InputError(path, f"empty {column}", where)
        key = (record["speaker"], record["fragment"], record["condition"])
        if key in seen:
            raise InputError(path, f"repeats speaker {key[0]!r}, fragment {key[1]!r}, condition {key[2]!r} "
                             f"of line {seen[key]}", where)
        seen[key] = number
        poses = path.parent / record["poses"]
        audio = path.parent / record["audio"] if record.get("audio") else None
        if audio is None and not silent:
            raise InputError(path, "empty audio (give --silent to render silent clips)", where)
        fragment = (record["speaker"], record["fragment"])
        if fragment in audio_of and audio_of[fragment] != audio:
            raise InputError(path, f"fragment {fragment[1]!r} names a different audio file than before", where)
        audio_of[fragment] = audio
        sequence = load_motion(poses)
        if sequence.duration_s + 1e-6 < seconds:
            raise InputError(poses, f"has {sequence.duration_s:.2f} s of motion ({sequence.frame_count} frames at "
                             f"{sequence.fps:g} fps), fewer than one {seconds:g}-s clip")
        if audio is not None:
            info = read_audio_info(audio)
            if abs(info.duration_s - sequence.duration_s) > AUDIO_TOLERANCE_S:
                raise InputError(audio, f"audio lasts {info.duration_s:.2f} s but the motion {poses.name} lasts "
                                 f"{sequence.duration_s:.2f} s (more than {AUDIO_TOLERANCE_S} s apart)")
        rows.append(SourceRow(number, record["speaker"], record["fragment"], record["condition"],
                              poses, audio, sequence.duration_s))
    return Source(path=path, rows=tuple(rows))
