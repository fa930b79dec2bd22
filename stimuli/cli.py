"""The renderer's command line: ``python -m stimuli render-set``, ``render-clip``, ``make-source`` and ``audit``.

manage.py's ``render_stimuli``, ``render_clip`` and ``make_source`` are the same commands: they add
their arguments with the functions here and run ``run_render_set`` / ``run_render_clip`` / ``run_make_source``.
"""
import argparse
import json
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .audio import check_audio_covers, read_audio_info
from .audit import CUES, Audit, AuditError, audit_set
from .avatars import AVATARS
from .build import BuildSummary, build_stimulus_set
from .clip import (
    AUDIO_TOLERANCE_S,
    ClipResult,
    ClipSpec,
    Excerpt,
    RenderSettings,
    check_motion_covers,
    load_motion,
    render_clip,
)
from .cluster import ClusterError
from .encode import EncodeError
from .errors import InputError, RenderError
from .layout import LayoutError, scan_layout, write_source_csv
from .scene import FRAMINGS, Stage
from .tasks import GROUND_TRUTH

RENDER_SET_HELP = ("Renders the study's stimulus set (task-1, task-2, training and attention-check clips, "
                   "each in both left/right orders) from a source CSV into OUT_DIR with its manifest.json.")
RENDER_CLIP_HELP = "Renders one side-by-side clip (MP4 and a JPEG poster, optionally a WebM) from two pose files."
MAKE_SOURCE_HELP = (
    "Writes the source manifest (speaker,fragment,condition,poses,audio) for a folder DIR holding ground_truth/, "
    "one folder per system and audio/ (or the WAVs beside the ground truth), files matched by stem, each "
    "folder either split into one folder per speaker or flat with --speaker. Every file is read first. "
    "Errors (nothing is written): no ground_truth/ or no system folder, ground_truth/ with speaker folders and "
    "--speaker given or with neither, two files for one fragment in a folder, a file that cannot be read, the "
    f"motions of a fragment lasting more than {AUDIO_TOLERANCE_S:g} s longer or shorter than its audio (or, "
    "with --silent and no audio, its ground truth), WAVs in both audio/ and ground_truth/, a system named "
    "'still'. Warnings (the manifest is written without what they name): a fragment missing for some system or "
    "without audio (left out for every system), a system's or audio file without ground truth, a file of "
    "another type or out of place (ignored).")
AUDIT_HELP = ("Per condition, a rendered set's figures that are not the motion's quality (frames with a hand outside "
              "the picture, finger snaps, frames at each joint limit), each side counted apart, with a warning "
              "wherever a condition differs from ground truth by more than the tolerance: "
              + "; ".join(f"{cue.words} {cue.tolerance}" for cue in CUES) + ".")


class OptionError(ValueError):
    """An option's value that cannot be rendered; the message names the option."""


# What both command lines report as one message per line, without a traceback.
REPORTED_ERRORS = (OptionError, InputError, RenderError, EncodeError, LayoutError, ClusterError, AuditError)


def add_render_options(parser: argparse.ArgumentParser) -> None:
    """The picture's options, shared by both commands."""
    defaults = RenderSettings()
    parser.add_argument("--seconds", type=float, default=defaults.seconds,
                        help=f"clip length (default {defaults.seconds:g})")
    parser.add_argument("--width", type=int, default=defaults.width,
                        help=f"frame width in pixels (default {defaults.width})")
    parser.add_argument("--height", type=int, default=defaults.height,
                        help=f"frame height in pixels (default {defaults.height})")
    parser.add_argument("--fps", type=int, default=defaults.fps, help=f"video frame rate (default {defaults.fps})")
    parser.add_argument("--avatar", choices=sorted(AVATARS), default=defaults.avatar,
                        help=f"the figure both sides show (default {defaults.avatar})")
    parser.add_argument("--framing", choices=FRAMINGS, default=defaults.crop,
                        help=f"head: the whole figure but the legs, the head shown with a smooth mask for a face; "
                             f"chin: the paper's crop, the top edge below the chin (default {defaults.crop})")


def add_render_set_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="SOURCE.csv", help="CSV with columns speaker,fragment,condition,poses,audio")
    parser.add_argument("out_dir", metavar="OUT_DIR", help="folder for media/, contact sheets and manifest.json")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="render processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="render on the Dask cluster whose scheduler is at ADDRESS (tcp://HOST:8786) instead "
                             "of in local processes; its workers must see SOURCE.csv's files and OUT_DIR at the "
                             "same paths")
    parser.add_argument("--send-files", action="store_true",
                        help="with --scheduler: send each input file to the workers and their files back, for "
                             "workers that do not share these paths")
    parser.add_argument("--seed", type=int, default=1, help="seed for every random choice (default 1)")
    parser.add_argument("--stride", type=float, default=None,
                        help="seconds between window starts (default: the clip length, no overlap)")
    parser.add_argument("--training", type=int, default=3, help="windows kept for training pairs (default 3)")
    parser.add_argument("--attention", type=int, default=2, help="attention-check pairs (default 2)")
    parser.add_argument("--silent", action="store_true", help="allow rows without audio (silent clips)")
    parser.add_argument("--no-webm", action="store_true", help="skip the VP9/Opus WebM fallback")
    add_render_options(parser)


def add_render_clip_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--left", required=True, metavar="POSES",
                        help="pose file (.txt, .npz or .bvh) for the left avatar")
    parser.add_argument("--right", required=True, metavar="POSES", help="pose file for the right avatar")
    sound = parser.add_mutually_exclusive_group(required=True)
    sound.add_argument("--audio", metavar="WAV", help="WAV file with the speech")
    sound.add_argument("--silent", action="store_true", help="a clip without sound")
    parser.add_argument("--out", required=True, metavar="OUT.mp4", help="output .mp4 path")
    parser.add_argument("--start", type=float, default=0.0, help="start in seconds in every input (default 0)")
    parser.add_argument("--webm", action="store_true", help="also write a VP9/Opus WebM beside the MP4")
    add_render_options(parser)


def add_make_source_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", metavar="DIR", help=f"folder with {GROUND_TRUTH}/, one folder per system, audio/")
    parser.add_argument("--out", required=True, metavar="SOURCE.csv",
                        help="the manifest to write (paths relative to it)")
    parser.add_argument("--speaker", metavar="NAME", help="the speaker of every file, when no folder is per speaker")
    parser.add_argument("--silent", action="store_true", help="fragments without audio (silent clips)")


def add_audit_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", metavar="OUT_DIR", help="a folder render-set wrote (its manifest.json)")
    parser.add_argument("--json", metavar="FILE", help="also write the audit as JSON to FILE")


def render_settings(options: Mapping[str, Any], webm: bool = True) -> RenderSettings:
    """RenderSettings from the parsed options; raises OptionError naming a value that cannot be rendered."""
    for name in ("seconds", "width", "height", "fps"):
        if options[name] <= 0:
            raise OptionError(f"--{name} must be positive, not {options[name]}")
    for name in ("width", "height"):
        if options[name] % 2:
            raise OptionError(f"--{name} must be even for yuv420p video, not {options[name]}")
    return RenderSettings(width=options["width"], height=options["height"], fps=options["fps"],
                          seconds=options["seconds"], webm=webm, avatar=options["avatar"],
                          crop=options["framing"])


def run_render_set(options: Mapping[str, Any], write: Callable[[str], object] = print,
                   warn: Callable[[str], object] | None = None, progress_bar: bool = True) -> BuildSummary:
    """Renders the set the options describe, with a progress bar on stderr while rendering, and writes where it is."""
    settings = render_settings(options, webm=not options["no_webm"])
    if options["workers"] is not None and options["workers"] < 1:
        raise OptionError(f"--workers must be at least 1, not {options['workers']}")
    if options["stride"] is not None and options["stride"] <= 0:
        raise OptionError(f"--stride must be positive, not {options['stride']}")
    if options["scheduler"] is not None and options["workers"] is not None:
        raise OptionError("--workers is for local rendering; a cluster's workers are started with dask worker")
    if options["send_files"] and options["scheduler"] is None:
        raise OptionError("--send-files needs --scheduler")
    bars: list[tqdm] = []  # the bar appears once the inputs are checked and something is to be rendered

    def progress(clips):
        if not bars:
            bars.append(tqdm(desc="rendering", unit="clip", disable=not progress_bar))
        bars[0].update(clips)

    try:
        summary = build_stimulus_set(
            options["source"], Path(options["out_dir"]), settings, seed=options["seed"], stride=options["stride"],
            training_windows=options["training"], attention_pairs=options["attention"], workers=options["workers"],
            silent=options["silent"], progress=progress, scheduler=options["scheduler"],
            send_files=options["send_files"])
    finally:
        for bar in bars:
            bar.close()
    out = Path(options["out_dir"]).resolve()
    write(f"{summary.stimuli} stimuli ({summary.rendered} rendered, {summary.reused} reused) "
          f"in {summary.seconds:.1f} s")
    write(f"clips:          {out / 'media'}")
    write(f"contact sheets: {', '.join(str(p.resolve()) for p in summary.sheets)}")
    write(f"manifest:       {summary.manifest.resolve()}")
    report_audit(summary.audit, write, warn)
    return summary


def run_render_clip(options: Mapping[str, Any], write: Callable[[str], object] = print) -> ClipResult:
    """Checks the inputs cover the clip, renders it, and writes what it wrote."""
    settings = render_settings(options, webm=options["webm"])
    out = Path(options["out"])
    if out.suffix.lower() != ".mp4":
        raise OptionError(f"--out must end in .mp4, not {out.name!r}")
    if options["start"] < 0:
        raise OptionError(f"--start must not be negative, not {options['start']}")
    start, seconds = options["start"], settings.seconds
    for side in ("left", "right"):
        check_motion_covers(load_motion(options[side]), start, seconds)
    if options["audio"]:
        check_audio_covers(read_audio_info(options["audio"]), start, seconds, AUDIO_TOLERANCE_S)
    spec = ClipSpec(Excerpt(options["left"], start), Excerpt(options["right"], start),
                    Excerpt(options["audio"], start) if options["audio"] else None)
    stage = Stage(settings.framing)
    try:
        result = render_clip(stage, spec, settings, out, out.with_suffix(".webm") if options["webm"] else None)
    finally:
        stage.close()
    written = [result.mp4, result.webm, result.poster]
    left, right = (side.hand_outside_frames for side in result.sides)
    write(f"wrote {', '.join(str(p) for p in written if p)} ({result.frame_count} frames; a hand outside the "
          f"picture in {left} on the left, {right} on the right)")
    return result


def run_audit(options: Mapping[str, Any], write: Callable[[str], object] = print,
              warn: Callable[[str], object] | None = None) -> Audit:
    """Audits the set in OUT_DIR, writes the table and its warnings, and the JSON to --json FILE if given."""
    audit = audit_set(options["out_dir"])
    report_audit(audit, write, warn)
    if options["json"]:
        path = Path(options["json"])
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".partial-{path.name}")
        partial.write_text(json.dumps(audit.to_dict(), indent=2))
        partial.replace(path)
        write(f"audit: {path}")
    return audit


def report_audit(audit: Audit, write: Callable[[str], object], warn: Callable[[str], object] | None) -> None:
    for line in audit.lines():
        write(line)
    for warning in audit.warnings:
        (warn or write)(f"warning: {warning.message}")


def run_make_source(options: Mapping[str, Any], write: Callable[[str], object] = print,
                    warn: Callable[[str], object] | None = None) -> Path:
    """Reads the layout, reports every warning, and writes the manifest unless there was an error (LayoutError)."""
    out = Path(options["out"])
    if out.suffix.lower() != ".csv":
        raise OptionError(f"--out must end in .csv, not {out.name!r}")
    layout = scan_layout(options["dir"], options["speaker"], silent=options["silent"])
    for warning in layout.warnings:
        (warn or _stderr)(str(warning))
    if layout.errors:
        raise LayoutError(layout.errors)
    write_source_csv(layout, out)
    write(f"wrote {out}: {len(layout.fragments)} fragments of {len(layout.speakers)} speaker(s) "
          f"({', '.join(layout.speakers)}), ground truth and {len(layout.systems)} system(s) "
          f"({', '.join(layout.systems)}); {len(layout.warnings)} warning(s)")
    return out


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m stimuli``: 0 when done, 2 (after one message on stderr) for bad options or input."""
    parser = argparse.ArgumentParser(prog="python -m stimuli", description="The headless stimulus renderer.")
    commands = parser.add_subparsers(dest="command", required=True,
                                     metavar="{render-set,render-clip,make-source,audit}")
    add_render_set_arguments(commands.add_parser("render-set", help=RENDER_SET_HELP, description=RENDER_SET_HELP))
    add_render_clip_arguments(commands.add_parser("render-clip", help=RENDER_CLIP_HELP, description=RENDER_CLIP_HELP))
    add_make_source_arguments(commands.add_parser("make-source", help=MAKE_SOURCE_HELP, description=MAKE_SOURCE_HELP))
    add_audit_arguments(commands.add_parser("audit", help=AUDIT_HELP, description=AUDIT_HELP))
    options = vars(parser.parse_args(argv))
    run: dict[str, Callable[[Mapping[str, Any]], object]] = {
        "render-set": run_render_set, "render-clip": run_render_clip, "make-source": run_make_source,
        "audit": run_audit}
    try:
        run[options["command"]](options)
    except REPORTED_ERRORS as error:
        for line in str(error).splitlines():
            print(f"error: {line}", file=sys.stderr)
        return 2
    return 0
