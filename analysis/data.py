"""Reading the export (responses.csv, participants.csv) and applying the exclusions, which come before any test and
never depend on performance."""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .columns import PARTICIPANT_COLUMNS
from .columns import RESPONSE_COLUMNS as COLUMNS

TASKS = ("turing", "match", "attention")
BOOLEANS = ("training", "chose_target", "interrupted", "attention_failed")
DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}


class AnalysisError(ValueError):
    """Bad input or a study nothing can be computed on; the message names the file, line or option."""


def _line(mask: pd.Series) -> int:
    """The file line of the first True row (line 1 is the header)."""
    return int(np.flatnonzero(mask.to_numpy())[0]) + 2


def _boolean(series: pd.Series, name: str, path: object) -> pd.Series:
    text = series.astype(str).str.strip().str.lower()
    mapping = {"true": True, "false": False, "1": True, "0": False}
    bad = ~text.isin(list(mapping))
    if bad.any():
        row = _line(bad)
        raise AnalysisError(f"{path}, line {row}: {name} must be true or false, not {series.iloc[row - 2]!r}")
    return text.map(mapping).astype(bool)


def _read_csv(path: Path) -> pd.DataFrame:
    """A CSV file as strings; the delimiter (comma, semicolon or tab, as spreadsheets write them) from the header."""
    if not path.is_file():
        raise AnalysisError(f"{path}: file not found")
    try:
        with open(path, encoding="utf-8-sig") as handle:
            header = handle.readline()
    except UnicodeDecodeError as error:
        raise AnalysisError(f"{path}: not UTF-8 text ({error}); save the file as UTF-8") from None
    if not header.strip():
        raise AnalysisError(f"{path}: the file is empty")
    delimiter = max(DELIMITERS, key=header.count)
    try:
        return pd.read_csv(path, dtype=str, keep_default_na=False, sep=delimiter, encoding="utf-8-sig")
    except pd.errors.EmptyDataError:
        raise AnalysisError(f"{path}: the file is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as error:
        raise AnalysisError(f"{path}: not a readable CSV file ({DELIMITERS[delimiter]}-separated: {error})") from None


def read_responses(path: str | Path) -> pd.DataFrame:
    """The export as a DataFrame with typed columns; one AnalysisError for a malformed file."""
    path = Path(path)
    frame = _read_csv(path)
    return parse(frame, path)


def parse(frame: pd.DataFrame, path: object = "responses") -> pd.DataFrame:
    """Checks and types an export read as strings (from a file, or a simulation). Columns beyond the export's
    are kept as they are, so later exports can add some."""
    frame = frame.astype(str)
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        hint = ""
        if len(frame.columns) == 1 and any(d in frame.columns[0] for d in ";\t|"):
            hint = f" (the header is one column, {frame.columns[0][:60]!r}: is the file comma-separated?)"
        raise AnalysisError(f"{path}: missing column(s) {', '.join(missing)}{hint}")
    if frame.empty:
        raise AnalysisError(f"{path}: no responses")
    for name in ("participant", "trial_index", "speaker", "pair"):
        empty = frame[name].str.strip() == ""
        if empty.any():
            raise AnalysisError(f"{path}, line {_line(empty)}: empty {name}")
    unknown = ~frame["task"].isin(TASKS)
    if unknown.any():
        row = _line(unknown)
        raise AnalysisError(f"{path}, line {row}: unknown task {frame['task'].iloc[row - 2]!r} "
                            f"(expected {', '.join(TASKS)})")
    for name in BOOLEANS:
        frame[name] = _boolean(frame[name], name, path)
    for name in ("target_side", "chosen_side"):
        bad = ~frame[name].isin(["left", "right"])
        if bad.any():
            raise AnalysisError(f"{path}, line {_line(bad)}: {name} must be left or right")
    contradicts = frame.chose_target != (frame.chosen_side == frame.target_side)
    if contradicts.any():
        row = _line(contradicts)
        raise AnalysisError(f"{path}, line {row}: chose_target is {frame.chose_target.iloc[row - 2]} but "
                            f"chosen_side {frame.chosen_side.iloc[row - 2]} and target_side "
                            f"{frame.target_side.iloc[row - 2]} say otherwise")
    repeated = frame.duplicated(["participant", "trial_index"], keep=False)
    if repeated.any():
        lines = np.flatnonzero(repeated.to_numpy())
        first = frame.iloc[lines[0]]
        same = lines[(frame.participant.iloc[lines] == first.participant).to_numpy()
                     & (frame.trial_index.iloc[lines] == first.trial_index).to_numpy()] + 2
        raise AnalysisError(f"{path}, lines {', '.join(map(str, same))}: participant {first.participant} answers "
                            f"trial {first.trial_index} more than once (duplicated rows?)")
    return frame


def read_participants(path: str | Path) -> pd.DataFrame:
    """participants.csv of the export, for the participant flow; needs only participant and status."""
    path = Path(path)
    frame = _read_csv(path)
    missing = [c for c in ("participant", "status") if c not in frame.columns]
    if missing:
        raise AnalysisError(f"{path}: missing column(s) {', '.join(missing)} "
                            f"(expected {', '.join(PARTICIPANT_COLUMNS)})")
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
    participants: int
    participants_kept: int


def apply_exclusions(frame: pd.DataFrame, relaxed: bool = False) -> tuple[pd.DataFrame, Exclusions]:
    """(test responses, Exclusions): drops training trials, everyone who failed an attention check, and
    interrupted trials; attention trials themselves are no test data. Never anything about performance.

    ``relaxed`` keeps those who failed an attention check and the interrupted trials (the sensitivity analysis)."""
    failed_checks = frame[(frame.task == "attention") & ~frame.chose_target].participant
    failed = set(failed_checks) | set(frame[frame.attention_failed].participant)
    training = frame.training
    attention = ~training & (frame.task == "attention")
    by_failed = ~training & ~attention & frame.participant.isin(failed) & (not relaxed)
    interrupted = ~training & ~attention & ~by_failed & frame.interrupted & (not relaxed)
    kept = frame[~(training | attention | by_failed | interrupted)].copy()
    kept["chose_left"] = kept.chosen_side == "left"
    # The outcome each hypothesis is about: task 1, the generated motion taken for real; task 2, the matched one chosen.
    kept["outcome"] = np.where(kept.task == "turing", ~kept.chose_target, kept.chose_target).astype(int)
    # +0.5 when the outcome's option was on the left, for the side covariate.
    outcome_left = np.where(kept.task == "turing", kept.target_side == "right", kept.target_side == "left")
    kept["outcome_side"] = np.where(outcome_left, 0.5, -0.5)
    return kept, Exclusions(len(frame), int(training.sum()), int(attention.sum()), len(failed),
                            int(by_failed.sum()), int(interrupted.sum()), len(kept),
                            int(frame.participant.nunique()), int(kept.participant.nunique()))


@dataclass(frozen=True)
class Flow:
    """The participant flow (CONSORT-style). Counts the export cannot know are None."""

    recruited: int | None
    declined: int | None
    consented: int | None
    left_early: int | None
    stopped_by_attention_checks: int | None
    completed: int | None
    with_responses: int
    excluded_attention: int
    without_test_responses: int
    analysed: int


def participant_flow(frame: pd.DataFrame, exclusions: Exclusions, participants: pd.DataFrame | None = None) -> Flow:
    """From participants.csv (recruited, consented, completed) when given, and the responses (excluded, analysed)."""
    answered = frame.participant.nunique()
    without = answered - exclusions.failed_participants - exclusions.participants_kept
    common = {"with_responses": int(answered), "excluded_attention": exclusions.failed_participants,
              "without_test_responses": max(0, int(without)), "analysed": exclusions.participants_kept}
    if participants is None:
        return Flow(None, None, None, None, None, None, **common)
    status = participants.status.str.strip().str.lower()
    declined = int((status == "declined").sum())
    completed = int(status.isin(["completed", "submitted"]).sum())
    flagged = int((status == "flagged").sum())
    consented = len(participants) - declined
    return Flow(len(participants), declined, consented, consented - completed - flagged, flagged, completed,
                **common)
