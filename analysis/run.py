"""One analysis run from an export to a report, shared by ``python -m analysis``, ``manage.py analyze`` and the
experimenter's console: ``run(export, out, **options) -> Results``."""
import argparse
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path

from stimuli.tasks import task

from .data import (
    DEFAULT_MAX_HIDDEN_MS,
    DEFAULT_MAX_SIDE_SHARE,
    DEFAULT_MIN_MEDIAN_RESPONSE_MS,
    AnalysisError,
    Rules,
    read_participants,
    read_responses,
)
from .report import FIGURES, write_report
from .results import Results, analyse, named
from .settings import EXCLUSION_OPTIONS, NO_LIMIT, STUDY_FILE, resolve

RESPONSES_FILE = "responses.csv"
PARTICIPANTS_FILE = "participants.csv"


def run(export: str | Path, out: str | Path, margin: float | None = None, alpha: float | None = None,
        margin_note: str | None = None, participants: str | Path | None = None,
        study_file: str | Path | None = None, rules: Rules | Mapping[str, object] | None = None,
        pool_systems: bool = False, now: datetime | None = None, source: str | None = None,
        **exclusions: object) -> Results:
    """Analyses an export and writes its report into ``out``: report.html, report.md, results.json and the figures,
    all made first and then moved in at once (nothing half-written; on any error nothing is written).

    ``export``: the export's folder (responses.csv, and participants.csv and study.json when there) or its
    responses.csv. ``margin``, ``margin_note``: None takes study.json's, else the default (``alpha``: 0.05).
    ``participants``, ``study_file``: other files than those beside the responses. The exclusion options by keyword
    (``keep_unfetched``, ``include_incomplete``, ``max_stall_ms``, ``max_hidden_ms``, ``max_side_share``,
    ``min_median_response_ms``, ``keep_uninformative``; None or left out: study.json's, else the default;
    ``max_hidden_ms=math.inf`` keeps every hidden trial), or ``rules``: those options as a mapping, or Rules used
    as they are. ``pool_systems``: also each task pooled over the systems. ``now``: when it is analysed (default:
    the clock), in ``Results.analysed_at`` beside ``participants_analysed`` and ``trials_analysed``. ``source``: what
    the report's title says it analysed (default: the responses file's path).
    Raises AnalysisError, before writing anything, for bad input or nothing to analyse."""
    export = Path(export)
    responses = export / RESPONSES_FILE if export.is_dir() else export
    if not responses.is_file():
        raise AnalysisError(f"{responses}: no such file (give the export's folder or its {RESPONSES_FILE})")
    if exclusions:
        if rules is not None:
            raise TypeError("give the exclusion options either as keywords or as rules, not both")
        rules = exclusions
    settings = resolve(study_file or responses.with_name(STUDY_FILE), margin, alpha, margin_note, rules)
    frame = read_responses(responses)
    beside = responses.with_name(PARTICIPANTS_FILE)
    table = read_participants(participants) if participants else read_participants(beside) if beside.is_file() \
        else None
    results = analyse(frame, settings, table, pool_systems=pool_systems, analysed_at=now or datetime.now(UTC))
    write_report(results, out, source=source or str(responses))
    return results


def decision_lines(results: Results) -> list[str]:
    """Each hypothesis's decision in a sentence, the comparisons', and what was left out: what the console lists."""
    lines = [f"{key}: {d.outcome} ({named(task(d.task))}). {d.sentences[0]}" for key, d in results.decisions.items()]
    return [*lines, *results.comparison_sentences, *results.left_out]


def summary(results: Results, out: str | Path) -> list[str]:
    """The lines a command prints: the decisions, what was analysed, and where the report is."""
    return decision_lines(results) + [
        f"{results.participants_analysed} participants' {results.trials_analysed} test trials analysed "
        f"at {results.analysed_at}",
        f"report: {Path(out) / 'report.html'} (and report.md, results.json, {', '.join(FIGURES)})"]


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
    parser.add_argument("--max-hidden-ms", type=_limit, default=None,
                        help="exclude trials whose clip played out of sight (another tab, the rotate prompt) longer "
                             f"than this (default: study.json's max_hidden_ms, else {DEFAULT_MAX_HIDDEN_MS:g}; 'none' "
                             "keeps them; the sensitivity run keeps them)")
    parser.add_argument("--max-side-share", type=_limit, default=None,
                        help="response validity: exclude participants who chose one side in at least this share of "
                             f"their test trials (default: study.json's max_side_share, else "
                             f"{DEFAULT_MAX_SIDE_SHARE:g}; 'none': not applied)")
    parser.add_argument("--min-median-response-ms", type=_limit, default=None,
                        help="response validity: exclude participants whose median response_ms after the clip is "
                             f"below this (default: study.json's min_median_response_ms, else "
                             f"{DEFAULT_MIN_MEDIAN_RESPONSE_MS:g}; 'none': not applied)")
    parser.add_argument("--keep-uninformative", action="store_true", default=None,
                        help="apply neither response-validity rule (default: study.json's keep_uninformative, else "
                             "both applied)")


def _limit(text: str) -> float:
    if text.strip().lower() == "none":
        return NO_LIMIT
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number or 'none', not {text!r}") from None


def rules(args: argparse.Namespace | dict) -> dict[str, object]:
    """The exclusion options ``add_exclusion_options`` parsed (arguments, or Django's options), by keyword, None
    where not given: ``run`` resolves them with study.json."""
    options = args if isinstance(args, dict) else vars(args)
    return {key: options[key] for key in EXCLUSION_OPTIONS
            if options.get(key) is not None and options.get(key) is not False}
