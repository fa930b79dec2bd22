"""Renders a whole study set from a source CSV into OUT_DIR, with its manifest.json.

OUT_DIR/media/     ID.mp4, ID.webm, ID.jpg (poster) per stimulus: opaque names, served to participants
OUT_DIR/contact/   ID.png, one labelled contact-sheet row per stimulus (experimenters only)
OUT_DIR/contact_sheet_NN.png, OUT_DIR/manifest.json

A stimulus's ID is a hash of everything that decides its bytes (input files' contents,
windows, settings, renderer version), so a rerun finds finished stimuli by name and
renders only what changed. Everything is checked before the first file is written.
"""
import hashlib
import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

from .clip import ClipSpec, Excerpt, RenderSettings
from .design import STILL, plan
from .source import read_source

RENDERER_VERSION = 1
CREDIT = ("Pose data and audio: mrebol/Gestures-From-Speech, published with 'Passing a Non-verbal "
          "Turing Test: Evaluating Gesture Animations Generated from Speech' (Rebol, Gütl, Pietroszek).")


@dataclass(frozen=True)
class BuildSummary:
    manifest: Path
    stimuli: int
    rendered: int
    reused: int
    sheets: tuple
    seconds: float
    hand_outside_stimuli: int


def _file_hash(path, cache={}):
    path = str(path)
    stat = os.stat(path)
    key = (path, stat.st_mtime_ns, stat.st_size)
    if key not in cache:
        digest = hashlib.sha256()
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        cache[key] = digest.hexdigest()
    return cache[key]


def stimulus_id(spec, settings):
    def side(motion):
        return None if motion is None else [_file_hash(motion.path), motion.start_s]
    key = json.dumps({"version": RENDERER_VERSION, "settings": asdict(settings), "left": side(spec.left),
                      "right": side(spec.right), "audio": side(spec.audio), "attention": spec.attention_side},
                     sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:20]


def _spec(stimulus, fragments):
    window = stimulus.pair.window

    def motion(side):
        if side.condition == STILL:
            return None
        return Excerpt(str(fragments[(window.speaker, side.fragment)].motions[side.condition]), side.start_s)

    audio = fragments[(window.speaker, window.fragment)].audio
    return ClipSpec(left=motion(stimulus.left), right=motion(stimulus.right),
                    audio=Excerpt(str(audio), window.start_s) if audio else None,
                    attention_side=stimulus.target_side if stimulus.pair.task == "attention" else None)


def _entry(stimulus, sid, settings, result_hand_outside):
    pair, window = stimulus.pair, stimulus.pair.window
    mismatch = pair.other if pair.task == "match" else None
    return {
        "id": sid, "pair": pair.pair, "task": pair.task, "training": pair.training,
        "speaker": window.speaker, "fragment": window.fragment,
        "start_s": window.start_s, "duration_s": settings.seconds,
        "left": stimulus.left.condition, "right": stimulus.right.condition,
        "left_fragment": stimulus.left.fragment, "right_fragment": stimulus.right.fragment,
        "left_start_s": stimulus.left.start_s if stimulus.left.fragment else None,
        "right_start_s": stimulus.right.start_s if stimulus.right.fragment else None,
        "mismatch_fragment": mismatch.fragment if mismatch else None,
        "mismatch_start_s": mismatch.start_s if mismatch else None,
        "target_side": stimulus.target_side,
        "hand_outside_frames": result_hand_outside,
        "files": {"mp4": f"media/{sid}.mp4", "webm": f"media/{sid}.webm" if settings.webm else None,
                  "poster": f"media/{sid}.jpg", "contact": f"contact/{sid}.png"},
    }


def _label(entry):
    line = f"{entry['task']}{' (training)' if entry['training'] else ''}  {entry['pair']}  target {entry['target_side']}"
    where = f"{entry['speaker']} / {entry['fragment']} @ {entry['start_s']:g} s"
    sides = f"L: {entry['left']} {entry['left_fragment'] or ''}  R: {entry['right']} {entry['right_fragment'] or ''}"
    return [entry["id"], line, where, sides, f"hand outside frame: {entry['hand_outside_frames']} frames"]


_stage = None


def _init_worker(settings, gl_threads):
    global _stage
    if gl_threads:
        os.environ["LP_NUM_THREADS"] = str(gl_threads)
    from .scene import Stage
    _stage = Stage(settings.framing)


def _render_one(spec, settings, out_dir, sid, label_stub):
    from .clip import render_clip
    from .contact import stimulus_row
    media = out_dir / "media"
    result = render_clip(_stage, spec, settings, media / f"{sid}.mp4",
                         media / f"{sid}.webm" if settings.webm else None, media / f"{sid}.jpg")
    label_stub["hand_outside_frames"] = result.hand_outside_frames
    row = stimulus_row(result.contact_frames, _label(label_stub))
    contact = out_dir / "contact" / f"{sid}.png"
    contact.parent.mkdir(parents=True, exist_ok=True)
    partial = contact.with_name(f".partial-{contact.name}")
    row.save(partial, format="PNG")
    os.replace(partial, contact)
    meta = contact.with_suffix(".json")
    meta.write_text(json.dumps({"hand_outside_frames": result.hand_outside_frames}))
    return sid, result.hand_outside_frames


def _finished(out_dir, sid, settings):
    names = [f"media/{sid}.mp4", f"media/{sid}.jpg", f"contact/{sid}.png", f"contact/{sid}.json"]
    if settings.webm:
        names.append(f"media/{sid}.webm")
    return all((out_dir / n).is_file() for n in names)


def build_stimulus_set(source_csv, out_dir, settings=RenderSettings(), seed=1, stride=None, training_windows=3,
                       attention_pairs=2, workers=None, silent=False, progress=None):
    """Checks the source, plans the set, renders what isn't there yet, writes the manifest."""
    started = time.perf_counter()
    out_dir = Path(out_dir)
    stride = stride or settings.seconds
    source = read_source(source_csv, settings.seconds, silent=silent)
    fragments = source.fragments
    pairs = plan(source, settings.seconds, stride, seed, training_windows, attention_pairs)
    stimuli = [s for p in pairs for s in p.stimuli()]
    specs = [_spec(s, fragments) for s in stimuli]
    ids = [stimulus_id(spec, settings) for spec in specs]
    entries = [_entry(s, sid, settings, None) for s, sid in zip(stimuli, ids)]

    out_dir.mkdir(parents=True, exist_ok=True)
    todo = [i for i, sid in enumerate(ids) if not _finished(out_dir, sid, settings)]
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
    gl_threads = max(1, (os.cpu_count() or 1) // workers) if workers > 1 else None
    if todo:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker,
                                 initargs=(settings, gl_threads)) as pool:
            futures = [pool.submit(_render_one, specs[i], settings, out_dir, ids[i], dict(entries[i]))
                       for i in todo]
            for future in as_completed(futures):
                if future.exception() is not None:
                    for other in futures:
                        other.cancel()
                    raise future.exception()
                if progress:
                    progress(1)

    for entry in entries:
        entry["hand_outside_frames"] = json.loads((out_dir / "contact" / f"{entry['id']}.json").read_text())[
            "hand_outside_frames"]
    from PIL import Image

    from .contact import write_sheets
    seen, rows = set(), []
    for entry in entries:
        if entry["id"] not in seen:
            seen.add(entry["id"])
            with Image.open(out_dir / entry["files"]["contact"]) as row:
                rows.append(row.copy())
    for old in out_dir.glob("contact_sheet_*.png"):
        old.unlink()
    sheets = write_sheets(rows, out_dir, f"{source.path.name}: {len(entries)} stimuli")

    manifest = {
        "format": 1, "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "source": str(source.path), "credit": CREDIT, "seed": seed, "stride_s": stride,
        "settings": asdict(settings), "renderer_version": RENDERER_VERSION,
        "speakers": source.speakers, "systems": source.systems, "stimuli": entries,
    }
    path = out_dir / "manifest.json"
    partial = out_dir / ".partial-manifest.json"
    partial.write_text(json.dumps(manifest, indent=2))
    os.replace(partial, path)
    _remove_unlisted(out_dir, set(ids))
    return BuildSummary(manifest=path, stimuli=len(entries), rendered=len(todo), reused=len(entries) - len(todo),
                        sheets=tuple(sheets), seconds=time.perf_counter() - started,
                        hand_outside_stimuli=sum(1 for e in entries if e["hand_outside_frames"]))


def _remove_unlisted(out_dir, ids):
    """Files of stimuli that an earlier run made and this manifest no longer lists."""
    for folder in ("media", "contact"):
        for path in (out_dir / folder).glob("*"):
            if path.name.startswith(".partial-") or path.name.split(".")[0] not in ids:
                path.unlink()
