"""The analysis settings: α, the equivalence margin and why it was chosen, and the exclusion rules, from the options
or the study's settings file.

The study server exports ``study.json`` beside ``responses.csv``::

    {"study": "NAME", "equivalence_margin": 0.05,
     "margin_justification": "±5 pp was chosen before data collection because …",
     "study_created_at": "2026-01-01T00:00:00+00:00",
     "max_side_share": 0.9, "min_median_response_ms": 200, "max_hidden_ms": 500, "keep_uninformative": false}

Read: ``equivalence_margin``, ``margin_justification``, ``study_created_at`` (when the margin was recorded), and the
pre-declared exclusion rules where the study declares them: ``max_side_share`` (a share in (0.5, 1]: participants
who chose one side in at least this share of their test trials are excluded; null: not applied),
``min_median_response_ms`` (ms ≥ 0: participants whose median response after the clip is faster are excluded; null:
not applied), ``max_hidden_ms`` (ms ≥ 0: trials whose clip played out of sight longer are excluded; null: kept) and
``keep_uninformative`` (true: neither response-validity rule applied). Other fields are allowed.
An option given on the command line overrides the file, and the report says where each value came from.
"""
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .data import (
    DEFAULT_MAX_HIDDEN_MS,
    DEFAULT_MAX_SIDE_SHARE,
    DEFAULT_MIN_MEDIAN_RESPONSE_MS,
    AnalysisError,
    Rules,
)

DEFAULT_MARGIN = 0.05
DEFAULT_ALPHA = 0.05
STUDY_FILE = "study.json"
# The exclusion options (``run.add_exclusion_options``'s, by their keyword names), the last four also study.json keys.
EXCLUSION_OPTIONS = ("keep_unfetched", "include_incomplete", "max_stall_ms", "max_hidden_ms", "max_side_share",
                     "min_median_response_ms", "keep_uninformative")
VALIDITY_DEFAULTS = {"max_side_share": DEFAULT_MAX_SIDE_SHARE, "min_median_response_ms": DEFAULT_MIN_MEDIAN_RESPONSE_MS,
                     "max_hidden_ms": DEFAULT_MAX_HIDDEN_MS}
NO_LIMIT = math.inf  # an option's "none": the rule not applied, even where the study declares a threshold
GIVEN, RECORDED, DEFAULT = "given as an option", f"recorded with the study ({STUDY_FILE})", "the default"


@dataclass(frozen=True)
class Settings:
    margin: float = DEFAULT_MARGIN
    alpha: float = DEFAULT_ALPHA
    margin_note: str | None = None
    margin_source: str = "the default"
    rules: Rules = Rules()
    recorded_at: str | None = None
    """When the study (and so its margin) was recorded: study.json's study_created_at."""
    rule_sources: dict[str, str] = field(default_factory=dict)
    """Where each response-validity rule and ``max_hidden_ms`` came from: an option, study.json or the default."""


def check(margin: float, alpha: float) -> None:
    if not 0 < margin < 0.5:
        raise AnalysisError(f"the equivalence margin must lie between 0 and 0.5, not {margin}")
    if not 0 < alpha < 0.5:
        raise AnalysisError(f"alpha must lie between 0 and 0.5, not {alpha}")


def read_study_file(path: str | Path) -> dict:
    """The fields of a study.json the analysis uses, checked; {} when there is no such file."""
    path = Path(path)
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise AnalysisError(f"{path}: not a readable JSON file ({error})") from None
    if not isinstance(data, dict):
        raise AnalysisError(f"{path}: expected a JSON object")
    fields: dict[str, float | str] = {}
    margin = data.get("equivalence_margin")
    if margin is not None:
        if isinstance(margin, bool) or not isinstance(margin, int | float) or not 0 < margin < 0.5:
            raise AnalysisError(f"{path}: equivalence_margin must be a number between 0 and 0.5, not {margin!r}")
        fields["margin"] = float(margin)
    note = data.get("margin_justification")
    if note is not None:
        if not isinstance(note, str):
            raise AnalysisError(f"{path}: margin_justification must be text, not {note!r}")
        if note.strip():
            fields["margin_note"] = note.strip()
    created = data.get("study_created_at")
    if isinstance(created, str) and created.strip():
        fields["recorded_at"] = created.strip()
    return fields | _declared_rules(data, path)


def _declared_rules(data: dict, path: Path) -> dict:
    """The exclusion rules study.json declares, checked (None where it sets a threshold to null: not applied)."""
    rules: dict[str, float | bool | None] = {}
    for key, low, high, words in (("max_side_share", 0.5, 1.0, "a share above 0.5 and at most 1"),
                                  ("min_median_response_ms", 0.0, math.inf, "a number of ms, at least 0"),
                                  ("max_hidden_ms", 0.0, math.inf, "a number of ms, at least 0")):
        if key not in data:
            continue
        value = data[key]
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)
                                  or not (low < value <= high if key == "max_side_share" else low <= value < high)):
            raise AnalysisError(f"{path}: {key} must be {words}, or null, not {value!r}")
        rules[key] = None if value is None else float(value)
    if "keep_uninformative" in data:
        if not isinstance(data["keep_uninformative"], bool):
            raise AnalysisError(f"{path}: keep_uninformative must be true or false, not {data['keep_uninformative']!r}")
        rules["keep_uninformative"] = data["keep_uninformative"]
    return rules


def rules_from(options: Mapping[str, object], recorded: Mapping[str, object]) -> tuple[Rules, dict[str, str]]:
    """The exclusion rules and where each validity rule came from: an option given (not None) first, then what
    study.json declares, then the default. ``keep_uninformative`` (from either) leaves out both response-validity
    rules unless an option gives one."""
    unknown = set(options) - set(EXCLUSION_OPTIONS)
    if unknown:
        raise TypeError(f"unknown exclusion option(s): {', '.join(sorted(unknown))}")

    def chosen(key: str, default: object) -> tuple[object, str]:
        if options.get(key) is not None:
            value = options[key]
            return (None if value == NO_LIMIT else value), GIVEN
        if key in recorded:
            return recorded[key], RECORDED
        return default, DEFAULT

    keep, keep_source = chosen("keep_uninformative", False)
    values, sources = {}, {}
    for key, default in VALIDITY_DEFAULTS.items():
        values[key], sources[key] = chosen(key, default)
        if keep and key != "max_hidden_ms" and sources[key] != GIVEN:
            values[key], sources[key] = None, f"not applied: keep_uninformative {keep_source}"
    rules = Rules(bool(options.get("keep_unfetched")), bool(options.get("include_incomplete")),
                  _number(options.get("max_stall_ms")), _number(values["max_hidden_ms"]),
                  _number(values["max_side_share"]), _number(values["min_median_response_ms"]))
    return rules, sources


def _number(value: object) -> float | None:
    return None if value is None else float(value)  # type: ignore[arg-type]


def resolve(study_file: str | Path | None, margin: float | None = None, alpha: float | None = None,
            margin_note: str | None = None, rules: Rules | Mapping[str, object] | None = None) -> Settings:
    """Options first, then the study file, then the defaults. ``rules``: Rules, used as they are, or the exclusion
    options (``EXCLUSION_OPTIONS``, None where not given), resolved with the study file by ``rules_from``."""
    recorded = read_study_file(study_file) if study_file else {}
    if isinstance(rules, Rules):
        chosen_rules, sources = rules, {key: "given by the caller" for key in VALIDITY_DEFAULTS}
    else:
        chosen_rules, sources = rules_from(rules or {}, recorded)
    if margin is not None:
        source = "given on the command line"
    elif "margin" in recorded:
        source = f"recorded with the study ({Path(str(study_file)).name})"
    else:
        source = "the default"
    chosen_margin = margin if margin is not None else recorded.get("margin", DEFAULT_MARGIN)
    chosen_alpha = DEFAULT_ALPHA if alpha is None else alpha
    check(chosen_margin, chosen_alpha)
    note = margin_note.strip() if margin_note and margin_note.strip() else recorded.get("margin_note")
    recorded_at = recorded.get("recorded_at") if margin is None else None
    return Settings(chosen_margin, chosen_alpha, note, source, chosen_rules, recorded_at, sources)
