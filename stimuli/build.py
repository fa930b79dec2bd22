"""Renders a whole study set from a source CSV into OUT_DIR, with its manifest.json.

OUT_DIR/media/     ID.mp4, ID.webm, ID.jpg (poster) per stimulus: opaque names, served to participants
OUT_DIR/contact/   ID.png, one labelled contact-sheet row per stimulus (experimenters only)
OUT_DIR/contact_sheet_NN.png, OUT_DIR/manifest.json

Stimuli are named by content (``stimuli.stimulus.stimulus_id``), so a rerun renders only what
changed. Everything is checked before the first file is written.
"""
import json
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

from .audit import Audit, audit_entries
from .clip import ClipSpec, Excerpt, RenderSettings
from .padding import pad_set
from .pairs import PairOrder, Side, plan, practice_fields
from .source import Fragment, Source, read_source
from .stimulus import (
    PlannedStimulus,
    finished,
    manifest_entry,
    new_stage,
    render_stimulus,
    renderer_fingerprint,
    side_figures,
    stimulus_id,
)
from .tasks import STILL

CREDIT = ("Pose data and audio: mrebol/Gestures-From-Speech, published with 'Passing a Non-verbal "
          "Turing Test: Evaluating Gesture Animations Generated from Speech' (Rebol, Gütl, Pietroszek).")


@dataclass(frozen=True)
class BuildSummary:
    manifest: Path
    stimuli: int
    rendered: int
    reused: int
    sheets: tuple[Path, ...]
    seconds: float
    audit: Audit


def _spec(order: PairOrder, fragments: dict[tuple, Fragment]) -> ClipSpec:
    window = order.pair.window

    def motion(side: Side) -> Excerpt | None:
        if side.condition == STILL:
            return None
        return Excerpt(str(fragments[(window.speaker, side.fragment)].motions[side.condition]), side.start_s)

    audio = fragments[(window.speaker, window.fragment)].audio
    return ClipSpec(left=motion(order.left), right=motion(order.right),
                    audio=Excerpt(str(audio), window.start_s) if audio else None,
                    attention_side=order.target_side if order.pair.task.target == STILL else None)


def plan_stimuli(source_csv: str | Path, settings: RenderSettings, stride: float, seed: int, training_windows: int,
                 attention_pairs: int, silent: bool) -> tuple[Source, list[PlannedStimulus]]:
    """Checks the source and every file it names, then plans each stimulus: (the Source, the planned stimuli)."""
    source = read_source(source_csv, settings.seconds, silent=silent)
    fragments = source.fragments
    pairs = plan(source, settings.seconds, stride, seed, training_windows, attention_pairs)
    planned = []
    for order in (o for pair in pairs for o in pair.orders()):
        spec = _spec(order, fragments)
        planned.append(PlannedStimulus(order, spec, stimulus_id(spec, settings)))
    return source, planned


_stage = None


def _init_worker(settings, gl_threads):
    global _stage
    if gl_threads:
        os.environ["LP_NUM_THREADS"] = str(gl_threads)
    _stage = new_stage(settings)


def _render_one(spec, settings, out_dir, sid, label_stub):
    return sid, render_stimulus(_stage, spec, settings, out_dir, sid, label_stub)


def render_missing(planned: list[PlannedStimulus], out_dir: Path, settings: RenderSettings, workers: int | None = None,
                   progress: Callable[[int], object] | None = None, scheduler: str | None = None,
                   send_files: bool = False) -> int:
    """Renders the stimuli whose files are not all in OUT_DIR yet, in worker processes; returns how many.

    With ``scheduler`` (a Dask scheduler's address) the workers are the cluster's, as
    ``stimuli.cluster.render_on_cluster`` says, and ``workers`` is not used.
    ``progress(0)`` is called when rendering starts (not at all when nothing is missing), ``progress(1)``
    after each clip.
    """
    todo = {s.id: s for s in planned if not finished(out_dir, s.id, settings)}
    if not todo:
        return 0
    if scheduler is not None:
        from .cluster import render_on_cluster  # imports distributed only for a cluster run
        render_on_cluster(list(todo.values()), out_dir, settings, scheduler, send_files, progress)
        return len(todo)
    workers = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    gl_threads = max(1, (os.cpu_count() or 1) // workers) if workers > 1 else None
    if progress:
        progress(0)
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker,
                             initargs=(settings, gl_threads)) as pool:
        futures = [pool.submit(_render_one, s.spec, settings, out_dir, s.id,
                               manifest_entry(s.order, s.id, settings, None)) for s in todo.values()]
        for future in as_completed(futures):
            error = future.exception()
            if error is not None:
                for other in futures:
                    other.cancel()
                raise error
            if progress:
                progress(1)
    return len(todo)


def write_contact_sheets(entries: list[dict], out_dir: Path, title: str) -> list[Path]:
    """Replaces OUT_DIR's contact_sheet_NN.png with sheets of every listed stimulus's row, each once."""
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
    return write_sheets(rows, out_dir, title)


def write_manifest(out_dir: Path, manifest: dict) -> Path:
    """Writes OUT_DIR/manifest.json whole or not at all."""
    path = out_dir / "manifest.json"
    partial = out_dir / ".partial-manifest.json"
    partial.write_text(json.dumps(manifest, indent=2))
    os.replace(partial, path)
    return path


def remove_unlisted(out_dir: Path, ids: Iterable[str]) -> None:
    """Deletes the files of stimuli that an earlier run made and this manifest no longer lists."""
    ids = set(ids)
    for folder in ("media", "contact"):
        for path in (out_dir / folder).glob("*"):
            if path.name.startswith(".partial-") or path.name.split(".")[0] not in ids:
                path.unlink()


def build_stimulus_set(source_csv: str | Path, out_dir: str | Path, settings: RenderSettings | None = None,
                       seed: int = 1, stride: float | None = None, training_windows: int = 3,
                       attention_pairs: int = 2, workers: int | None = None, silent: bool = False,
                       progress: Callable[[int], object] | None = None, scheduler: str | None = None,
                       send_files: bool = False) -> BuildSummary:
    """Checks the source, plans the set, renders what isn't there yet, writes the sheets and the manifest.

    ``stride`` defaults to the clip length (windows without overlap), ``workers`` to one per
    core; ``progress`` is told when rendering starts and after each clip, and ``scheduler``
    and ``send_files`` render on a Dask cluster, as ``render_missing`` says.
    """
    started = time.perf_counter()
    if settings is None:
        settings = RenderSettings()
    out_dir = Path(out_dir)
    stride = stride or settings.seconds
    source, planned = plan_stimuli(source_csv, settings, stride, seed, training_windows, attention_pairs, silent)
    out_dir.mkdir(parents=True, exist_ok=True)
    rendered = render_missing(planned, out_dir, settings, workers, progress, scheduler, send_files)
    pad_set(out_dir / "media", (s.id for s in planned), settings.webm)
    entries = [manifest_entry(s.order, s.id, settings, side_figures(out_dir, s.id)) for s in planned]
    sheets = write_contact_sheets(entries, out_dir, f"{source.path.name}: {len(entries)} stimuli")
    manifest = write_manifest(out_dir, {
        "format": 1, "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "source": str(source.path), "credit": CREDIT, "seed": seed, "stride_s": stride,
        "settings": asdict(settings), "renderer": renderer_fingerprint(),
        "speakers": source.speakers, "systems": source.systems,
        "audio": any(s.spec.audio is not None for s in planned),
        **practice_fields(s.order.pair for s in planned), "stimuli": entries,
    })
    remove_unlisted(out_dir, (s.id for s in planned))
    return BuildSummary(manifest=manifest, stimuli=len(entries), rendered=rendered, reused=len(entries) - rendered,
                        sheets=tuple(sheets), seconds=time.perf_counter() - started,
                        audit=audit_entries(entries, settings.fps))
