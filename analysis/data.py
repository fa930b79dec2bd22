"""Reading responses.csv and applying the exclusions, which come before any test and never depend on performance."""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .columns import RESPONSE_COLUMNS as COLUMNS

TASKS = ("turing", "match", "attention")
BOOLEANS = ("training", "chose_target", "interrupted", "attention_failed")


class AnalysisError(ValueError):
    pass


def _boolean(series, name, path):
    text = series.astype(str).str.strip().str.lower()
    mapping = {"true": True, "false": False, "1": True, "0": False}
    bad = ~text.isin(list(mapping))
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0]) + 2
        raise AnalysisError(f"{path}, line {row}: {name} must be true or false, not {series.iloc[row - 2]!r}")
    return text.map(mapping).astype(bool)


def read_responses(path):
    """The export as a DataFrame with typed columns; one AnalysisError for a malformed file."""
    path = Path(path)
    if not path.is_file():
        raise AnalysisError(f"{path}: file not found")
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise AnalysisError(f"{path}: the file is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as error:
        raise AnalysisError(f"{path}: not a readable CSV file ({error})") from None
    return parse(frame, path)


def parse(frame, path="responses"):
    """Checks and types an export read as strings (from a file, or a simulation)."""
    frame = frame.astype(str)
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise AnalysisError(f"{path}: missing column(s) {', '.join(missing)}")
    if frame.empty:
        raise AnalysisError(f"{path}: no responses")
    unknown = ~frame["task"].isin(TASKS)
    if unknown.any():
        row = int(np.flatnonzero(unknown.to_numpy())[0])
        raise AnalysisError(f"{path}, line {row + 2}: unknown task {frame['task'].iloc[row]!r} "
                            f"(expected {', '.join(TASKS)})")
    for name in BOOLEANS:
        frame[name] = _boolean(frame[name], name, path)
    for name in ("target_side", "chosen_side"):
        bad = ~frame[name].isin(["left", "right"])
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise AnalysisError(f"{path}, line {row + 2}: {name} must be left or right")
    return frame


@dataclass(frozen=True)
class Exclusions:
    responses: int
    training: int
    attention_trials: int
    failed_participants: int
    failed_participant_responses: int
    interrupted: int
    kept: int


def apply_exclusions(frame):
    """(test responses, Exclusions): drops training trials, everyone who failed an attention check, and
    interrupted trials; attention trials themselves are no test data. Never anything about performance."""
    failed_checks = frame[(frame.task == "attention") & ~frame.chose_target].participant
    failed = set(failed_checks) | set(frame[frame.attention_failed].participant)
    training = frame.training
    attention = ~training & (frame.task == "attention")
    by_failed = ~training & ~attention & frame.participant.isin(failed)
    interrupted = ~training & ~attention & ~by_failed & frame.interrupted
    kept = frame[~(training | attention | by_failed | interrupted)].copy()
    kept["chose_left"] = kept.chosen_side == "left"
    # The outcome each hypothesis is about: task 1, the generated motion taken for real; task 2, the matched one chosen.
    kept["outcome"] = np.where(kept.task == "turing", ~kept.chose_target, kept.chose_target).astype(int)
    # +0.5 when the outcome's option was on the left, for the side covariate.
    outcome_left = np.where(kept.task == "turing", kept.target_side == "right", kept.target_side == "left")
    kept["outcome_side"] = np.where(outcome_left, 0.5, -0.5)
    return kept, Exclusions(len(frame), int(training.sum()), int(attention.sum()), len(failed),
                            int(by_failed.sum()), int(interrupted.sum()), len(kept))
