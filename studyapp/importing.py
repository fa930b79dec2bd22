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
from .blocks import COUNTS, DRAWS_ON
from .models import Stimulus, Study

FIELDS = ("id", "pair", "task", "training", "speaker", "fragment", "start_s", "duration_s", "left", "right",
          "target_side", "files")


class ManifestError(ValueError):
    pass


def read_manifest(path):
    path = Path(path)
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise ManifestError(f"{path}: manifest not found") from None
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
    """Each block needs that many pairs, each in both orders, and a test block's trials split over its systems
    within one of each other (studyapp.design.check_balance)."""
    available = available_pairs(stimuli)
    for name, (task, training) in DRAWS_ON.items():
        if counts[name] > available[name]:
            raise ManifestError(f"--{name.replace('_', '-')} {counts[name]} needs {counts[name]} pairs, but the "
                               f"manifest has {available[name]} {task}{' training' if training else ''} pairs")
    try:
        design.check_balance([design.Candidate.of(_stimulus(entry)) for entry in stimuli], counts)
    except design.Unbalanced as error:
        raise ManifestError(str(error)) from None


def _stimulus(entry, **fields):
    """The manifest entry's Stimulus, not saved."""
    return Stimulus(key=entry["id"], pair=entry["pair"], task=entry["task"], training=bool(entry["training"]),
                    speaker=entry["speaker"], fragment=entry["fragment"], start_s=entry["start_s"],
                    duration_s=entry["duration_s"], left=entry["left"], right=entry["right"],
                    target_side=entry["target_side"], mismatch_fragment=entry.get("mismatch_fragment") or "",
                    sides=entry.get("sides") or {}, **fields)


def import_study(slug, manifest_path, counts, platform="pilot", link=False):
    manifest_path = Path(manifest_path)
    manifest = read_manifest(manifest_path)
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
            for entry in manifest["stimuli"]:
                files = {kind: _store(manifest_path.parent / rel, storage, link) if rel else ""
                         for kind, rel in entry["files"].items() if kind in ("mp4", "webm", "poster")}
                _stimulus(entry, study=study, **files).save()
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
