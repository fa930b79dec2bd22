"""Reading the export (responses.csv, participants.csv) as analysis/columns.py declares it, and applying the
exclusions, which come before any test and never depend on performance."""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from stimuli.tasks import TASKS

from . import columns

REQUIRED = [column.name for column in columns.RESPONSE if not column.optional]
BOOLEANS = columns.of_kind(columns.RESPONSE, columns.BOOLEAN)
COUNTS = columns.of_kind(columns.RESPONSE, columns.COUNT)  # read as floats, NaN for unknown
PARTICIPANTS_REQUIRED = [column.name for column in columns.PARTICIPANT if not column.optional]
TASK_NAMES = [task.name for task in TASKS]
DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}
# The statuses of participants.csv for a participant who finished the study (the server's FINISHED also counts those
# stopped by attention checks, whom the attention rule excludes anyway).
COMPLETED_STATUSES = ("completed", "submitted")


class AnalysisError(ValueError):
    """Bad input or a study nothing can be computed on; the message names the file, line or option."""


_tested = {task.name: task.tested for task in TASKS}
_outcome_is_target = {task.name: task.outcome_is_target for task in TASKS}
_fixed_target = {task.name: task.target is not None for task in TASKS}
_TESTED_NAMES = [task.name for task in TASKS if task.tested]
_ON_TARGET_NAMES = [task.name for task in TASKS if task.outcome_is_target]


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


def _count(series: pd.Series, name: str, path: object) -> pd.Series:
    text = series.str.strip()
    number = pd.to_numeric(text.where(text != ""), errors="coerce")
    bad = (text != "") & (number.isna() | (number < 0) | (number % 1 != 0))
    if bad.any():
        row = _line(bad)
        raise AnalysisError(f"{path}, line {row}: {name} must be a whole number of at least 0 or empty, "
                            f"not {series.iloc[row - 2]!r}")
    return number.astype(float)


def _systems(frame: pd.DataFrame, path: object) -> pd.Series:
    """The system of each test trial: the export's ``system``, or, for an export without one (or with it empty
    throughout), the condition on the side that is not the target's: the generated motion shown against the ground
    truth (task 1), the system of both sides (task 2, whose two sides must then name the same condition)."""
    test = frame.task.map(_tested)
    given = frame["system"].str.strip() if "system" in frame.columns else pd.Series("", index=frame.index)
    if (given[test] != "").any():
        empty = test & (given == "")
        if empty.any():
            raise AnalysisError(f"{path}, line {_line(empty)}: empty system (other trials name theirs)")
        return given.where(test, "")
    target_left = frame.target_side == "left"
    other = pd.Series(np.where(target_left, frame.right, frame.left), index=frame.index).str.strip()
    target = pd.Series(np.where(target_left, frame.left, frame.right), index=frame.index).str.strip()
    unnamed = test & (other == "")
    if unnamed.any():
        raise AnalysisError(f"{path}, line {_line(unnamed)}: no system column and an empty left/right condition, "
                            "so the system judged is not known")
    both_sides = test & ~frame.task.map(_fixed_target)
    differ = both_sides & (target != other)
    if differ.any():
        row = _line(differ)
        raise AnalysisError(f"{path}, line {row}: no system column, and the two sides of a "
                            f"{frame.task.iloc[row - 2]} trial name different conditions "
                            f"({frame.left.iloc[row - 2]!r}, {frame.right.iloc[row - 2]!r}), so the system judged is "
                            "not known: add the system column")
    return other.where(test, "")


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
    missing = [c for c in REQUIRED if c not in frame.columns]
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
    unknown = ~frame["task"].isin(TASK_NAMES)
    if unknown.any():
        row = _line(unknown)
        raise AnalysisError(f"{path}, line {row}: unknown task {frame['task'].iloc[row - 2]!r} "
                            f"(expected {', '.join(TASK_NAMES)})")
    for name in BOOLEANS:
        if name in frame.columns:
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
    for name in COUNTS:
        if name in frame.columns:
            frame[name] = _count(frame[name], name, path)
    frame["system"] = _systems(frame, path)
    repeated = frame.duplicated(["participant", "trial_index"], keep=False)
    if repeated.any():
        lines = np.flatnonzero(repeated.to_numpy())
        first = frame.iloc[lines[0]]
        same = lines[(frame.participant.iloc[lines] == first.participant).to_numpy()
                     & (frame.trial_index.iloc[lines] == first.trial_index).to_numpy()] + 2
        raise AnalysisError(f"{path}, lines {', '.join(map(str, same))}: participant {first.participant} answers "
                            f"trial {first.trial_index} more than once (duplicated rows?)")
    return frame


def as_text(frame: pd.DataFrame) -> pd.DataFrame:
    """A frame as ``parse`` returns it, written back as the export's text: booleans true or false, counts whole
    numbers or empty; so that ``parse(as_text(frame))`` is ``frame``."""
    text = {}
    for name in frame.columns:
        values = frame[name].to_numpy()
        if name in BOOLEANS and values.dtype == bool:
            text[name] = np.where(values, "true", "false")
        elif name in COUNTS and values.dtype.kind == "f":
            text[name] = np.where(np.isnan(values), "", np.nan_to_num(values).astype(np.int64).astype(str))
        else:
            text[name] = values
    return pd.DataFrame(text, index=frame.index).astype(str)


def without_test_runs(frame: pd.DataFrame, participants: pd.DataFrame | None
                      ) -> tuple[pd.DataFrame, pd.DataFrame | None, int, int]:
    """(responses, participants.csv, test runs, their responses) without the participants participants.csv marks as
    test runs (the experimenter's previews and marks): they are never data, whatever the other rules."""
    if participants is None or "test_run" not in participants.columns:
        return frame, participants, 0, 0
    marked = participants.test_run.astype(str).str.strip().str.lower() == "true"
    test_runs = set(participants.participant[marked])
    responses = frame.participant.isin(test_runs)
    return frame[~responses], participants[~marked], len(test_runs), int(responses.sum())


def read_participants(path: str | Path) -> pd.DataFrame:
    """participants.csv of the export, for the participant flow; needs only participant and status."""
    path = Path(path)
    frame = _read_csv(path)
    missing = [c for c in PARTICIPANTS_REQUIRED if c not in frame.columns]
    if missing:
        raise AnalysisError(f"{path}: missing column(s) {', '.join(missing)} "
                            f"(expected {', '.join(columns.PARTICIPANT_COLUMNS)})")
    return frame


# Response validity, declared before any data: answers that carry no information about the motion. One side in 90 %
# of 20 test trials happens by chance to an attentive participant with probability 4e-4 (side at random); with fewer
# than 12 test trials (11 of 12: 0.6 %) chance alone would flag too many, so the side rule judges no one there.
DEFAULT_MAX_SIDE_SHARE = 0.9
SIDE_RULE_TRIALS = 12
# response_ms counts from the clip's end: a median under 200 ms is faster than a choice can follow what was seen.
DEFAULT_MIN_MEDIAN_RESPONSE_MS = 200.0
# Half a second out of sight while the clip played: a whole gesture stroke (0.3-0.5 s) may have been missed, so the
# answer may not judge the motion shown; shorter glances (a notification, the tab bar) are common and harmless.
DEFAULT_MAX_HIDDEN_MS = 500.0


@dataclass(frozen=True)
class Rules:
    """The exclusions that can be switched: clips never fetched and participants who never finished are excluded
    unless kept; trials out of sight longer than ``max_hidden_ms`` (ms) unless it is None; trials stalled longer than
    a threshold only when one is given."""

    keep_unfetched: bool = False
    include_incomplete: bool = False
    max_stall_ms: float | None = None
    max_hidden_ms: float | None = DEFAULT_MAX_HIDDEN_MS
    max_side_share: float | None = DEFAULT_MAX_SIDE_SHARE
    """Response validity: a participant who chose one side in at least this share of their test trials is excluded
    (None: not applied)."""
    min_median_response_ms: float | None = DEFAULT_MIN_MEDIAN_RESPONSE_MS
    """Response validity: a participant whose median response_ms (answer after the clip) is below this is excluded
    (None: not applied)."""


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
    incomplete_participants: int = 0
    incomplete_responses: int = 0
    unfetched: int = 0
    stalled: int = 0
    hidden: int = 0
    motion_seen: int = 0
    """Trials showing a motion the participant met in an earlier trial (a remembered motion can give the answer)."""
    completion: str = ""
    """How completion was known, or why it was not applied, in words."""
    not_applied: tuple[str, ...] = ()
    """Exclusions the export could not support, each in a sentence."""
    one_sided_participants: int = 0
    """Excluded by the validity rule on the side (first reason after the attention checks)."""
    fast_participants: int = 0
    """Excluded by the validity rule on the response time."""
    uninformative_responses: int = 0
    test_runs: int = 0
    """Participants participants.csv marks as test runs, left out before anything else (their responses:
    ``test_run_responses``, not in ``responses``)."""
    test_run_responses: int = 0


def _is_given(value: object) -> bool:
    """Whether a value is not blank text (a missing value counts as given, as ``str.strip() != ""`` has it)."""
    return not isinstance(value, str) or value.strip() != ""


def _given(values: pd.Series) -> np.ndarray:
    """(n,) bool: which values are given; one pass over the strings, without building stripped copies."""
    return np.fromiter(map(_is_given, values.to_numpy(dtype=object)), dtype=bool, count=len(values))


def _recorded(frame: pd.DataFrame, name: str) -> bool:
    """Whether the export records ``name``: older exports lack the column, or leave it empty throughout."""
    if name not in frame.columns:
        return False
    values = frame[name]
    return bool(values.notna().any()) if values.dtype.kind == "f" else any(map(_is_given, values.to_numpy(object)))


def _finished(frame: pd.DataFrame, participants: pd.DataFrame | None, who: np.ndarray, names: pd.Index
              ) -> tuple[np.ndarray, str]:
    """(whether each of ``names`` finished, how that was known): participants.csv's status when it lists them;
    otherwise (or for those it does not list) whoever answered as many trials as anyone did, the study's whole plan.
    ``who``: each response's participant, as an index into ``names``."""
    answered = np.bincount(who, minlength=len(names))
    most = int(answered.max()) if len(answered) else 0
    inferred = answered == most
    if participants is None:
        return inferred, (f"participants.csv not given: inferred from the responses (finished = answered all "
                          f"{most} trials, the most anyone answered)")
    status = participants.status.str.strip().str.lower()
    unlisted = ~names.isin(participants.participant)
    finished = names.isin(participants.participant[status.isin(COMPLETED_STATUSES)])
    how = f"from participants.csv (status {' or '.join(COMPLETED_STATUSES)})"
    if unlisted.any():
        finished |= inferred & unlisted
        how += (f"; {int(unlisted.sum())} participant(s) it does not list inferred from the responses (answered all "
                f"{most} trials)")
    return finished, how


def _threshold(frame: pd.DataFrame, name: str, limit: float | None, option: str) -> np.ndarray:
    if limit is None:
        return np.zeros(len(frame), dtype=bool)
    if not _recorded(frame, name):
        raise AnalysisError(f"{option} was given, but the responses have no {name} values (an export from before "
                            f"the server recorded it): drop the option")
    if limit < 0:
        raise AnalysisError(f"{option} must be at least 0, not {limit:g}")
    return (frame[name] > limit).fillna(False).to_numpy(dtype=bool)


def apply_exclusions(frame: pd.DataFrame, relaxed: bool = False, rules: Rules | None = None,
                     participants: pd.DataFrame | None = None) -> tuple[pd.DataFrame, Exclusions]:
    """(test responses, Exclusions): drops training trials, everyone who failed an attention check, participants
    who never finished, trials whose clip was never fetched, interrupted trials, and (when ``rules`` give a
    threshold) trials stalled or hidden too long; attention trials themselves are no test data. Never anything
    about performance. Each excluded response is counted under the first reason in that order.

    ``relaxed`` keeps all but training and attention trials (the sensitivity analysis); ``participants`` is
    participants.csv, for who finished."""
    rules = rules or Rules()
    stall = _threshold(frame, "stall_ms", rules.max_stall_ms, "--max-stall-ms")
    strict = not relaxed
    # Each rule is decided per participant (a bool per one of ``names``) and spread to the responses by ``who``.
    who, names = pd.factorize(frame.participant, use_na_sentinel=False)
    tested = frame.task.isin(_TESTED_NAMES).to_numpy()
    training = frame.training.to_numpy(dtype=bool)
    chose_target = frame.chose_target.to_numpy(dtype=bool)
    failed = _any_of(who, names, (~tested & ~chose_target) | frame.attention_failed.to_numpy(dtype=bool))
    one_sided, fast = _uninformative(frame, rules, who, names, ~training & tested)
    one_sided, fast = one_sided & ~failed, fast & ~failed & ~one_sided
    not_applied = []
    hidden_limit = rules.max_hidden_ms
    if hidden_limit == DEFAULT_MAX_HIDDEN_MS and not _recorded(frame, "hidden_ms"):
        hidden_limit = None
        not_applied.append("Trials whose clip played out of sight could not be excluded: the export has no "
                           "hidden_ms (it predates the page reporting it).")
    hide = _threshold(frame, "hidden_ms", hidden_limit, "--max-hidden-ms")
    if rules.include_incomplete:
        finished, completion = np.ones(len(names), dtype=bool), "not applied (--include-incomplete)"
    else:
        finished, completion = _finished(frame, participants, who, names)
    if rules.keep_unfetched:
        fetched = np.ones(len(frame), dtype=bool)
    elif _recorded(frame, "media_requested_at"):
        fetched = _given(frame.media_requested_at)
    else:
        fetched = np.ones(len(frame), dtype=bool)
        not_applied.append("Trials whose clip was never fetched could not be excluded: the export has no "
                           "media_requested_at (it predates the server recording fetches).")
    attention = ~training & ~tested
    test = ~training & ~attention
    by_failed = test & failed[who] & strict
    by_validity = test & ~by_failed & (one_sided | fast)[who] & strict
    by_failed_or_validity = by_failed | by_validity
    incomplete = test & ~by_failed_or_validity & ~finished[who] & strict
    unfetched = test & ~by_failed_or_validity & ~incomplete & ~fetched & strict
    rest = test & ~by_failed_or_validity & ~incomplete & ~unfetched
    if "motion_seen" in frame.columns:
        seen = frame.motion_seen.fillna(False).to_numpy(dtype=bool)
    else:
        seen = np.zeros(len(frame), dtype=bool)
        not_applied.append("Trials showing a motion met in an earlier trial could not be excluded: the export has no "
                           "motion_seen (it predates the server recording it).")
    interrupted = rest & frame.interrupted.to_numpy(dtype=bool) & strict
    repeated = rest & ~interrupted & seen & strict
    stalled = rest & ~interrupted & ~repeated & stall & strict
    hidden = rest & ~interrupted & ~repeated & ~stalled & hide & strict
    keep = ~(training | attention | by_failed_or_validity | incomplete | unfetched | interrupted | repeated | stalled
             | hidden)
    kept = frame[keep]
    kept["chose_left"] = (frame.chosen_side == "left").to_numpy()[keep]
    # The outcome each hypothesis is about: choosing the target, or the other side (task 1: generated taken for real).
    on_target = frame.task.isin(_ON_TARGET_NAMES).to_numpy()[keep]
    kept["outcome"] = np.where(on_target, chose_target[keep], ~chose_target[keep]).astype(int)
    # +0.5 when the outcome's option was on the left, for the side covariate.
    outcome_left = np.where(on_target, (frame.target_side == "left").to_numpy()[keep],
                            (frame.target_side == "right").to_numpy()[keep])
    kept["outcome_side"] = np.where(outcome_left, 0.5, -0.5)
    unfinished = ~finished & ~failed & ~((one_sided | fast) & strict)
    return kept, Exclusions(len(frame), int(training.sum()), int(attention.sum()), int(failed.sum()),
                            int(by_failed.sum()), int(interrupted.sum()), len(kept), len(names),
                            int(_any_of(who, names, keep).sum()), int(unfinished.sum()), int(incomplete.sum()),
                            int(unfetched.sum()), int(stalled.sum()), int(hidden.sum()), int(repeated.sum()),
                            completion, tuple(not_applied), int(one_sided.sum()) if strict else 0,
                            int(fast.sum()) if strict else 0, int(by_validity.sum()))


def _any_of(who: np.ndarray, names: pd.Index, responses: np.ndarray) -> np.ndarray:
    """(len(names),) bool: which participants have any of ``responses`` (n,) bool."""
    return np.bincount(who[responses], minlength=len(names)) > 0


def _uninformative(frame: pd.DataFrame, rules: Rules, who: np.ndarray, names: pd.Index, test: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(whether each participant chose one side in at least ``rules.max_side_share`` of their test trials (of at
    least ``SIDE_RULE_TRIALS``), whether their median response_ms is under ``rules.min_median_response_ms``), per
    one of ``names``: answers that carry no information about the motion, whatever they say about it. ``test``:
    (n,) bool, the test responses."""
    one_sided = np.zeros(len(names), dtype=bool)
    if rules.max_side_share is not None:
        if not 0.5 < rules.max_side_share <= 1:
            raise AnalysisError(f"--max-side-share must lie above 0.5 and at most 1, not {rules.max_side_share:g}")
        trials = np.bincount(who[test], minlength=len(names))
        left = np.bincount(who[test & (frame.chosen_side == "left").to_numpy()], minlength=len(names))
        judged = trials >= SIDE_RULE_TRIALS
        share = left[judged] / trials[judged]
        one_sided[judged] = np.maximum(share, 1 - share) >= rules.max_side_share
    fast = np.zeros(len(names), dtype=bool)
    if rules.min_median_response_ms is not None:
        # Converted once per distinct value: a study records few distinct response times per thousand trials.
        codes, distinct = pd.factorize(frame.response_ms[test], use_na_sentinel=False)
        times = pd.to_numeric(pd.Series(distinct).astype(str).str.strip(), errors="coerce").to_numpy(dtype=float)
        times = times[codes]
        if not np.isnan(times).all():
            median = pd.Series(times).groupby(who[test]).median()
            fast[median.index[median < rules.min_median_response_ms]] = True
    return one_sided, fast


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
    excluded_incomplete: int = 0
    excluded_uninformative: int = 0


def participant_flow(frame: pd.DataFrame, exclusions: Exclusions, participants: pd.DataFrame | None = None) -> Flow:
    """From participants.csv (recruited, consented, completed) when given, and the responses (excluded, analysed)."""
    answered = frame.participant.nunique()
    invalid = exclusions.one_sided_participants + exclusions.fast_participants
    without = answered - exclusions.failed_participants - exclusions.incomplete_participants - invalid \
        - exclusions.participants_kept
    common = {"with_responses": int(answered), "excluded_attention": exclusions.failed_participants,
              "without_test_responses": max(0, int(without)), "analysed": exclusions.participants_kept,
              "excluded_incomplete": exclusions.incomplete_participants, "excluded_uninformative": invalid}
    if participants is None:
        return Flow(None, None, None, None, None, None, **common)
    status = participants.status.str.strip().str.lower()
    declined = int((status == "declined").sum())
    completed = int(status.isin(COMPLETED_STATUSES).sum())
    flagged = int((status == "flagged").sum())
    consented = len(participants) - declined
    return Flow(len(participants), declined, consented, consented - completed - flagged, flagged, completed,
                **common)
