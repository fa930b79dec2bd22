"""Importing a rendered stimulus set (manifest.json) as a study, media copied or linked into storage."""
import json
import math
import os
import shutil
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from django.conf import settings
from django.db import transaction

from . import design, media
from .blocks import ATTENTION, BLOCKS, COUNTS, DRAWS_ON
from .models import Stimulus, Study

FIELDS = ("id", "pair", "task", "training", "speaker", "fragment", "start_s", "duration_s", "left", "right",
          "target_side", "files")


class ManifestError(ValueError):
    pass


def manifest_file(path):
    """The manifest.json given, or the one in a set's folder (OUT_DIR, as render_set and the audit take it)."""
    path = Path(path)
    return path / "manifest.json" if path.is_dir() else path


def read_manifest(path):
    path = manifest_file(path)
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise ManifestError(f"{path}: manifest not found") from None
    except OSError as error:
        raise ManifestError(f"{path}: cannot be read ({error.strerror})") from None
    except (ValueError, UnicodeDecodeError) as error:
        raise ManifestError(f"{path}: not a readable manifest ({error})") from None
    stimuli = manifest.get("stimuli") if isinstance(manifest, dict) else None
    if not stimuli:
        raise ManifestError(f"{path}: lists no stimuli")
    for number, entry in enumerate(stimuli):
        missing = [f for f in FIELDS if f not in entry]
        if missing:
            raise ManifestError(f"{path}: stimulus {number} lacks {', '.join(missing)}")
        for kind in ("mp4", "poster"):
            if not (path.parent / entry["files"][kind]).is_file():
                raise ManifestError(f"{path}: stimulus {entry['id']}: {entry['files'][kind]} not found")
    return manifest


def available_pairs(stimuli):
    """{count: how many pairs the manifest has in both orders for it}, for every count in blocks.COUNTS."""
    orders = Counter((s["task"], s["training"], s["pair"]) for s in stimuli)
    pairs = Counter((task, training) for (task, training, _), n in orders.items() if n == 2)
    return {count: pairs[draws_on] for count, draws_on in DRAWS_ON.items()}


def check_counts(stimuli, counts):
    """check_candidate_counts for a manifest's entries."""
    check_candidate_counts([design.Candidate.of(_stimulus(entry)) for entry in stimuli], counts)


def check_candidate_counts(candidates, counts):
    """The rule for a study's counts, wherever they are set (create_study, the admin): none negative, each block
    needs that many pairs, each in both orders, and a test block's trials split over its systems within one of each
    other (studyapp.design.check_balance). ``candidates``: design.Candidate of every stimulus."""
    negative = [name for name in COUNTS if counts[name] < 0]
    if negative:
        raise ManifestError(f"counts must not be negative ({', '.join(_option(n) for n in negative)})")
    orders = Counter((c.task, c.training, c.pair) for c in candidates)
    pairs = Counter((task, training) for (task, training, _), n in orders.items() if n == 2)
    for name, (task, training) in DRAWS_ON.items():
        if counts[name] > pairs[(task, training)]:
            raise ManifestError(f"{_option(name)} {counts[name]} needs {counts[name]} pairs, but the "
                                f"manifest has {pairs[(task, training)]} {task}{' training' if training else ''} "
                                f"pairs")
    try:
        design.check_balance(candidates, counts)
    except design.Unbalanced as error:
        raise ManifestError(str(error)) from None


def _option(count):
    return f"--{count.replace('_', '-')}"


def _stimulus(entry, **fields):
    """The manifest entry's Stimulus, not saved."""
    return Stimulus(key=entry["id"], pair=entry["pair"], task=entry["task"], training=bool(entry["training"]),
                    speaker=entry["speaker"], fragment=entry["fragment"], start_s=entry["start_s"],
                    duration_s=entry["duration_s"], left=entry["left"], right=entry["right"],
                    target_side=entry["target_side"], mismatch_fragment=entry.get("mismatch_fragment") or "",
                    mismatch_start_s=entry.get("mismatch_start_s"), sides=entry.get("sides") or {}, **fields)


def import_study(slug, manifest_path, counts, platform="pilot", link=False):
    manifest = read_manifest(manifest_path)
    manifest_path = manifest_file(manifest_path)
    if Study.objects.filter(slug=slug).exists():
        raise ManifestError(f"a study named {slug!r} exists already")
    check_counts(manifest["stimuli"], counts)
    storage = Path(settings.MEDIA_ROOT) / "studies" / slug
    if storage.exists():
        shutil.rmtree(storage)
    storage.mkdir(parents=True)
    try:
        with transaction.atomic():
            # A silent set (rendered with --silent: "audio": false) needs no sound check; one not saying has sound.
            study = Study.objects.create(
                slug=slug, platform=platform, manifest={k: v for k, v in manifest.items() if k != "stimuli"},
                sound_check=manifest.get("audio", True) is not False, **counts)
            stimuli = []
            for entry in manifest["stimuli"]:
                files = {kind: _store(manifest_path.parent / rel, storage, link) if rel else ""
                         for kind, rel in entry["files"].items() if kind in ("mp4", "webm", "poster", "contact")}
                stimuli.append(_stimulus(entry, study=study, **files))
            Stimulus.objects.bulk_create(stimuli)  # one INSERT, not one a stimulus
            check_servable(study)
    except BaseException:
        shutil.rmtree(storage, ignore_errors=True)
        raise
    return study


def check_servable(study):
    """Every file of the study is one the media view will serve (a regular file inside MEDIA_ROOT)."""
    for stimulus in study.stimuli.all():
        for relative in (stimulus.mp4, stimulus.webm, stimulus.poster):
            if relative:
                try:
                    media.media_path(relative)
                except Exception:
                    raise ManifestError(f"stimulus {stimulus.key}: {relative} cannot be served from MEDIA_ROOT "
                                        f"({settings.MEDIA_ROOT})") from None


def _store(source, storage, link):
    """Copies the file, or hard-links it with --link; a copy where a hard link is impossible (another
    filesystem), never a symbolic link, which the media view refuses as leading outside MEDIA_ROOT."""
    target = storage / source.name
    if not target.exists():
        try:
            if not link:
                raise OSError("copy")
            os.link(source, target)
        except OSError:
            shutil.copyfile(source, target)
    return str(target.relative_to(Path(settings.MEDIA_ROOT)))


@dataclass(frozen=True)
class WindowCheck:
    """Whether participants can meet every window (speech heard) once: repeats is the most trials of one
    participant that meet a window again, over sample designs; needed is the windows per speaker it takes."""

    repeats: int
    needed: int
    fewest: int
    speaker: str


def check_windows(study, samples=20):
    candidates = study.candidates()
    speakers: Counter[str] = Counter()
    for window in {c.window for c in candidates}:
        speakers[window[0]] += 1
    counts = study.counts()
    needed = sum(math.ceil(counts[name] / max(1, len(speakers))) for name in COUNTS)
    repeats = 0
    for seed in range(samples):
        seen, repeated = set(), 0
        for _, stimulus in design.design(candidates, counts, {}, seed):
            repeated += stimulus.window in seen
            seen.add(stimulus.window)
        repeats = max(repeats, repeated)
    speaker, fewest = min(speakers.items(), key=lambda item: item[1]) if speakers else ("", 0)
    return WindowCheck(repeats, needed, fewest, speaker)


@dataclass(frozen=True)
class MotionCheck:
    """Whether every participant can be shown fresh motions (none met before): ``repeats`` is the most trials of one
    participant showing a motion met before, over sample designs. Where some do: per speaker, the windows of the
    clip's length that do not overlap (``practice``, ``test``: {speaker: n}), the windows each participant needs
    per speaker (``practice_needed``, ``test_needed``), and ``fewer``: test counts the set allows fresh ({count: n},
    empty where fewer test trials would not do)."""

    repeats: int
    practice: dict
    test: dict
    practice_needed: int
    test_needed: int
    fewer: dict


def _most_repeats(candidates, counts, samples):
    most = 0
    for seed in range(samples):
        plan = design.design(candidates, counts, {}, seed)
        most = max(most, sum(design.motion_seen([design.Candidate.of(stimulus) for _, stimulus in plan])))
    return most


def _disjoint(candidates):
    """{speaker: how many windows of the clip's length that do not overlap the candidates have}."""
    spans: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for c in candidates:
        for m in c.motions:
            spans.setdefault((m.speaker, m.fragment), []).append((m.start_s, m.duration_s))
    per_speaker: Counter[str] = Counter()
    for (speaker, _), starts in spans.items():
        end = -math.inf
        for start, duration in sorted(set(starts)):
            if start >= end - design.TOLERANCE_S:
                per_speaker[speaker] += 1
                end = start + duration
    return per_speaker


def check_motions(study, samples=12):
    candidates = study.candidates()
    counts = study.counts()
    repeats = _most_repeats(candidates, counts, samples)
    speakers = {c.speaker for c in candidates if c.task != ATTENTION}
    systems = {c.system for c in candidates if c.system}
    k, s = max(1, len(speakers)), max(1, len(systems))

    def need(turing, match, checks=0):
        """Windows per speaker for fresh motions: one per ground truth shown, and per system one per motion of it."""
        return max(math.ceil((turing + checks) / k), math.ceil(turing / (k * s)) + 2 * math.ceil(match / (k * s)))

    test_blocks = [b for b in BLOCKS if not b.training]
    turing_of = {b.training: counts[b.count_field] for b in BLOCKS if b.task.target is not None}
    match_of = {b.training: counts[b.count_field] for b in BLOCKS if b.task.target is None}
    fewer: dict[str, int] = {}
    if repeats:
        practice_only = {**counts, **{b.count_field: 0 for b in test_blocks}}
        if not _most_repeats(candidates, practice_only, 4):
            trial = dict(counts)
            for block in reversed(test_blocks):  # fewer of the later block first, then of the earlier
                low, high = 0, trial[block.count_field]  # the most that repeats nothing, by halving
                while low < high:
                    middle = (low + high + 1) // 2
                    if _most_repeats(candidates, {**trial, block.count_field: middle}, 4):
                        high = middle - 1
                    else:
                        low = middle
                trial[block.count_field] = low
                if not _most_repeats(candidates, trial, 4):
                    fewer = {b.count_field: trial[b.count_field] for b in test_blocks}
                    break
    return MotionCheck(
        repeats, dict(_disjoint([c for c in candidates if c.training or c.task == ATTENTION])),
        dict(_disjoint([c for c in candidates if not c.training and c.task != ATTENTION])),
        need(turing_of.get(True, 0), match_of.get(True, 0), counts[ATTENTION]),
        need(turing_of.get(False, 0), match_of.get(False, 0)), fewer)
