"""One analysis run from files to a report, shared by ``python -m analysis`` and ``manage.py analyze``."""
import argparse
from pathlib import Path

from stimuli.tasks import task

from .data import (
    DEFAULT_MAX_HIDDEN_MS,
    DEFAULT_MAX_SIDE_SHARE,
    DEFAULT_MIN_MEDIAN_RESPONSE_MS,
    Rules,
    read_participants,
    read_responses,
)
from .report import write_report
from .results import Results, analyse, named
from .settings import STUDY_FILE, resolve


def run(responses: str | Path, out: str | Path, margin: float | None = None, alpha: float | None = None,
        margin_note: str | None = None, participants: str | Path | None = None,
        study_file: str | Path | None = None, rules: Rules | None = None, pool_systems: bool = False) -> Results:
    """Reads responses.csv (and participants.csv and study.json beside it, when there), analyses, writes the report
    into ``out``; ``rules``: the switchable exclusions; ``pool_systems``: also each task pooled over the systems.
    Raises AnalysisError, before writing anything, for bad input or nothing to analyse."""
    responses = Path(responses)
    settings = resolve(study_file or responses.with_name(STUDY_FILE), margin, alpha, margin_note, rules)
    frame = read_responses(responses)
    beside = responses.with_name("participants.csv")
    table = read_participants(participants) if participants else read_participants(beside) if beside.is_file() \
        else None
    results = analyse(frame, settings, table, pool_systems=pool_systems)
    write_report(results, out, source=str(responses))
    return results


def summary(results: Results, out: str | Path) -> list[str]:
    """The lines a command prints: each hypothesis's decision, and where the report is."""
    lines = [f"{key}: {d.outcome} ({named(task(d.task))}). {d.sentences[0]}" for key, d in results.decisions.items()]
    lines += results.comparison_sentences + results.left_out
    return lines + [f"report: {Path(out) / 'report.html'} (and report.md, results.json, rates.svg, stimuli.svg, "
                    "participants.svg)"]


def add_exclusion_options(parser: argparse.ArgumentParser) -> None:
    """The switchable exclusions and the pooling over systems, shared by ``python -m analysis`` and
    ``manage.py analyze``."""
    parser.add_argument("--pool-systems", action="store_true",
                        help="with several systems, also analyse each task pooled over them all (system 'all')")
    parser.add_argument("--keep-unfetched", action="store_true",
                        help="keep trials whose clip was never fetched (default: excluded)")
    parser.add_argument("--include-incomplete", action="store_true",
                        help="keep participants who never finished (default: only completed or submitted)")
    parser.add_argument("--max-stall-ms", type=float, default=None,
                        help="exclude trials whose playback stalled longer than this (default: none)")
    parser.add_argument("--max-hidden-ms", type=_limit, default=DEFAULT_MAX_HIDDEN_MS,
                        help="exclude trials whose clip played out of sight (another tab, the rotate prompt) longer "
                             f"than this (default {DEFAULT_MAX_HIDDEN_MS:g}; 'none' keeps them; the sensitivity run "
                             "keeps them)")
    parser.add_argument("--max-side-share", type=float, default=DEFAULT_MAX_SIDE_SHARE,
                        help="response validity: exclude participants who chose one side in at least this share of "
                             f"their test trials (default {DEFAULT_MAX_SIDE_SHARE:g})")
    parser.add_argument("--min-median-response-ms", type=float, default=DEFAULT_MIN_MEDIAN_RESPONSE_MS,
                        help="response validity: exclude participants whose median response_ms after the clip is "
                             f"below this (default {DEFAULT_MIN_MEDIAN_RESPONSE_MS:g})")
    parser.add_argument("--keep-uninformative", action="store_true",
                        help="apply neither response-validity rule (default: both applied)")


def _limit(text: str) -> float | None:
    if text.strip().lower() == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of milliseconds or 'none', not {text!r}") from None


def rules(args: argparse.Namespace | dict) -> Rules:
    """The Rules the options of ``add_exclusion_options`` ask for (parsed arguments, or Django's options)."""
    options = args if isinstance(args, dict) else vars(args)
    keep = options.get("keep_uninformative", False)
    return Rules(options["keep_unfetched"], options["include_incomplete"], options["max_stall_ms"],
                 options["max_hidden_ms"],
                 None if keep else options.get("max_side_share", DEFAULT_MAX_SIDE_SHARE),
                 None if keep else options.get("min_median_response_ms", DEFAULT_MIN_MEDIAN_RESPONSE_MS))
