"""The analysis settings: α, the equivalence margin and why it was chosen, from the options or the study's settings
file.

The study server exports ``study.json`` beside ``responses.csv``::

    {"study": "NAME", "equivalence_margin": 0.05,
     "margin_justification": "±5 pp was chosen before data collection because …",
     "study_created_at": "2026-01-01T00:00:00+00:00"}

Only ``equivalence_margin`` and ``margin_justification`` are read; other fields are allowed.
An option given on the command line overrides the file, and the report says which was used.
"""
import json
from dataclasses import dataclass
from pathlib import Path

from .data import AnalysisError, Rules

DEFAULT_MARGIN = 0.05
DEFAULT_ALPHA = 0.05
STUDY_FILE = "study.json"


@dataclass(frozen=True)
class Settings:
    margin: float = DEFAULT_MARGIN
    alpha: float = DEFAULT_ALPHA
    margin_note: str | None = None
    margin_source: str = "the default"
    rules: Rules = Rules()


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
    return fields


def resolve(study_file: str | Path | None, margin: float | None = None, alpha: float | None = None,
            margin_note: str | None = None, rules: Rules | None = None) -> Settings:
    """Options first, then the study file, then the defaults."""
    recorded = read_study_file(study_file) if study_file else {}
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
    return Settings(chosen_margin, chosen_alpha, note, source, rules or Rules())
