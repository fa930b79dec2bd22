"""One analysis run from files to a report, shared by ``python -m analysis`` and ``manage.py analyze``."""
import argparse
from pathlib import Path

from stimuli.tasks import task

from .data import Rules, read_participants, read_responses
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
    lines += results.comparison_sentences
    return lines + [f"report: {Path(out) / 'report.html'} (and report.md, results.json, rates.png, stimuli.png, "
                    "participants.png)"]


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
    parser.add_argument("--max-hidden-ms", type=float, default=None,
                        help="exclude trials whose page was hidden longer than this (default: none)")


def rules(args: argparse.Namespace | dict) -> Rules:
    """The Rules the options of ``add_exclusion_options`` ask for (parsed arguments, or Django's options)."""
    options = args if isinstance(args, dict) else vars(args)
    return Rules(options["keep_unfetched"], options["include_incomplete"], options["max_stall_ms"],
                 options["max_hidden_ms"])
