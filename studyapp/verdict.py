"""The verdict from the console: the study's current export analysed as ``python -m analysis`` analyses it, into a
folder of its own per run (ANALYSIS_ROOT/STUDY/TIME/), the latest shown on the dashboard. Test runs are never in the
export it reads."""
import json
from dataclasses import asdict, dataclass
from pathlib import Path

from django.conf import settings

from . import export

SUMMARY = "console.json"  # what the console shows of a run, beside the report
FILES = ("report.html", "report.md", "results.json", "responses.csv", "participants.csv", "study.json")


class NothingToAnalyse(ValueError):
    pass


@dataclass(frozen=True)
class Verdict:
    at: str  # when the export was taken, ISO 8601
    by: str
    participants: int  # in the export, and kept by the analysis
    participants_kept: int
    trials: int  # responses in the export, and test trials kept
    trials_kept: int
    lines: tuple[str, ...]  # each decision in a sentence, as the command prints them
    folder: str

    @property
    def files(self) -> list[str]:
        folder = Path(self.folder)
        return [name for name in FILES if (folder / name).is_file()] + sorted(
            p.name for p in folder.glob("*.svg"))


def _root(study) -> Path:
    return Path(settings.ANALYSIS_ROOT) / study.slug


def analyse(study, by: str, now) -> Verdict:
    """Exports the study (real participants only) and analyses it with the analysis's defaults; NothingToAnalyse
    with the analysis's own reason when it refuses."""
    from analysis.data import AnalysisError
    from analysis.run import decision_lines, run

    folder = _root(study) / now.strftime("%Y%m%dT%H%M%S%fZ")
    folder.mkdir(parents=True)
    responses = folder / "responses.csv"
    with open(responses, "w", newline="", encoding="utf-8") as handle:
        export.write_csv(handle, export.RESPONSE_COLUMNS, export.response_rows(study))
    with open(folder / "participants.csv", "w", newline="", encoding="utf-8") as handle:
        export.write_csv(handle, export.PARTICIPANT_COLUMNS, export.participant_rows(study))
    (folder / "study.json").write_text(json.dumps(export.study_settings(study), ensure_ascii=False, indent=1) + "\n",
                                       encoding="utf-8")
    try:
        results = run(responses, folder, now=now, source=f"study {study.slug}'s export of {now:%Y-%m-%d %H:%M} UTC")
    except AnalysisError as error:
        raise NothingToAnalyse(str(error)) from None
    e = results.exclusions
    verdict = Verdict(now.isoformat(), by, e.participants, e.participants_kept, e.responses, e.kept,
                      tuple(decision_lines(results)), str(folder))
    (folder / SUMMARY).write_text(json.dumps(asdict(verdict), indent=1) + "\n", encoding="utf-8")
    return verdict


def latest(study) -> Verdict | None:
    """The newest run that finished (it wrote its summary), or None."""
    runs = sorted(_root(study).glob(f"*/{SUMMARY}"))
    if not runs:
        return None
    data = json.loads(runs[-1].read_text(encoding="utf-8"))
    return Verdict(**{**data, "lines": tuple(data["lines"])})
