"""One stimulus of a set: its ID, its manifest entry, and rendering its files into OUT_DIR.

A stimulus's ID is a hash of everything that decides its bytes: the input files' contents,
the windows, the settings, and the renderer's own source and data files (every file of this
package), so a rerun finds finished stimuli by name and renders only what changed, and
any change to the renderer renders everything again. ``stimuli.build`` (a local process pool)
and ``stimuli.cluster`` (a Dask cluster) both render through ``render_stimulus``.
"""
import hashlib
import json
import os
from dataclasses import asdict, dataclass
from functools import cache, lru_cache
from pathlib import Path

from .clip import ClipSpec, RenderSettings
from .cues import SideCues
from .errors import RenderError
from .pairs import SIDES, PairOrder

PACKAGE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class PlannedStimulus:
    """One stimulus before rendering: the pair order it shows, the clip that shows it, and its ID."""

    order: PairOrder
    spec: ClipSpec
    id: str


def source_fingerprint(package: str | Path) -> str:
    """Hash of a package's files: relative paths and contents in path order, without caches or hidden files."""
    package = Path(package)
    files = {}
    for path in package.rglob("*"):
        parts = path.relative_to(package).parts
        if path.is_file() and not any(part == "__pycache__" or part.startswith(".") for part in parts):
            files["/".join(parts)] = path
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name].read_bytes()).digest())
    return digest.hexdigest()[:20]


@lru_cache(maxsize=1)
def renderer_fingerprint() -> str:
    """The fingerprint of this package's source and data files, read once per process."""
    return source_fingerprint(PACKAGE)


@cache
def _hash_of(path: str, mtime_ns: int, size: int) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_hash(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex), read again only when its modification time or size changes."""
    stat = os.stat(path)
    return _hash_of(str(path), stat.st_mtime_ns, stat.st_size)


def stimulus_id(spec: ClipSpec, settings: RenderSettings, renderer: str | None = None) -> str:
    """20 hex digits naming the clip's bytes; ``renderer`` defaults to this renderer's fingerprint."""
    def side(excerpt):
        return None if excerpt is None else [file_hash(excerpt.path), excerpt.start_s]
    key = json.dumps({"renderer": renderer or renderer_fingerprint(), "settings": asdict(settings),
                      "left": side(spec.left), "right": side(spec.right), "audio": side(spec.audio),
                      "attention": spec.attention_side}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:20]


def manifest_entry(order: PairOrder, sid: str, settings: RenderSettings, sides: dict | None) -> dict:
    """The stimulus's entry in manifest.json. ``sides``: {"left": …, "right": …}, each side's figures
    (``SideCues.to_dict``) as ``render_stimulus`` returns them, None before it is rendered; the entry gives
    each its condition."""
    pair, window = order.pair, order.pair.window
    mismatch = pair.other if pair.task.target is None else None
    return {
        "id": sid, "pair": pair.id, "task": pair.task.name, "training": pair.training,
        "speaker": window.speaker, "fragment": window.fragment,
        "start_s": window.start_s, "duration_s": settings.seconds,
        "left": order.left.condition, "right": order.right.condition,
        "left_fragment": order.left.fragment, "right_fragment": order.right.fragment,
        "left_start_s": order.left.start_s if order.left.fragment else None,
        "right_start_s": order.right.start_s if order.right.fragment else None,
        "mismatch_fragment": mismatch.fragment if mismatch else None,
        "mismatch_start_s": mismatch.start_s if mismatch else None,
        "target_side": order.target_side,
        "sides": None if sides is None else {
            side: {"condition": getattr(order, side).condition, **sides[side]} for side in SIDES},
        "files": {"mp4": f"media/{sid}.mp4", "webm": f"media/{sid}.webm" if settings.webm else None,
                  "poster": f"media/{sid}.jpg", "contact": f"contact/{sid}.png"},
    }


def _label(entry: dict) -> list[str]:
    training = " (training)" if entry["training"] else ""
    line = f"{entry['task']}{training}  {entry['pair']}  target {entry['target_side']}"
    where = f"{entry['speaker']} / {entry['fragment']} @ {entry['start_s']:g} s"
    lines = [entry["id"], line, where]
    for side in SIDES:
        figures = entry["sides"][side]
        cues = SideCues(**{k: v for k, v in figures.items() if k != "condition"})
        lines.append(f"{side[0].upper()}: {figures['condition']} {entry[f'{side}_fragment'] or ''}")
        lines += [f"   {line}" for line in cues.summary()]
    return lines


def new_stage(settings: RenderSettings):
    """A GL context and scene for the settings' picture (stimuli.gl picks EGL or OSMesa on first import)."""
    from .scene import Stage
    return Stage(settings.framing)


def render_stimulus(stage, spec: ClipSpec, settings: RenderSettings, out_dir: Path, sid: str,
                    label_stub: dict) -> dict:
    """Renders one stimulus's media and contact row into OUT_DIR (its .json last); returns its sides' figures,
    {"left": …, "right": …} (``SideCues.to_dict``), as ``manifest_entry`` takes them."""
    from .clip import render_clip
    from .contact import stimulus_row
    media = out_dir / "media"
    result = render_clip(stage, spec, settings, media / f"{sid}.mp4",
                         media / f"{sid}.webm" if settings.webm else None, media / f"{sid}.jpg")
    sides = {side: cues.to_dict() for side, cues in zip(SIDES, result.sides)}
    label = {**label_stub, "sides": {side: {"condition": label_stub[side], **sides[side]} for side in SIDES}}
    row = stimulus_row(result.contact_frames, _label(label))
    contact = out_dir / "contact" / f"{sid}.png"
    contact.parent.mkdir(parents=True, exist_ok=True)
    partial = contact.with_name(f".partial-{contact.name}")
    row.save(partial, format="PNG")
    os.replace(partial, contact)
    meta = contact.with_suffix(".json")
    meta.write_text(json.dumps({"sides": sides}))
    return sides


def finished(out_dir: Path, sid: str, settings: RenderSettings) -> bool:
    """Whether all of the stimulus's files are in OUT_DIR."""
    names = [f"media/{sid}.mp4", f"media/{sid}.jpg", f"contact/{sid}.png", f"contact/{sid}.json"]
    if settings.webm:
        names.append(f"media/{sid}.webm")
    return all((out_dir / n).is_file() for n in names)


def side_figures(out_dir: Path, sid: str) -> dict:
    """The rendered stimulus's sides' figures, {"left": …, "right": …}, as its contact .json records them."""
    path = out_dir / "contact" / f"{sid}.json"
    recorded = json.loads(path.read_text())
    if not isinstance(recorded, dict) or set(recorded.get("sides") or ()) != set(SIDES):
        raise RenderError(f"{path}: no per-side figures (written by an older renderer); delete it to render again")
    return recorded["sides"]
