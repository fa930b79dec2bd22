import json
from pathlib import Path

from django.core.management.base import BaseCommand

from studyapp import export

from ._study import study_named


class Command(BaseCommand):
    help = ("Writes one row per answered trial (responses.csv) and one per participant (participants.csv "
            "beside it) and the study's recorded equivalence margin (study.json); worker ids appear only as keyed "
            "hashes.")

    def add_arguments(self, parser):
        parser.add_argument("study")
        parser.add_argument("--out", required=True, help="responses CSV path")
        parser.add_argument("--participants", help="participants CSV path (default: participants.csv beside --out)")
        parser.add_argument("--include-test", action="store_true",
                            help="include test runs (previews, participants marked as test runs)")

    def handle(self, *args, **options):
        study = study_named(options["study"])
        out = Path(options["out"])
        people = Path(options["participants"]) if options["participants"] else out.with_name("participants.csv")
        out.parent.mkdir(parents=True, exist_ok=True)
        written = {}
        test = options["include_test"]
        for path, columns, rows in ((out, export.RESPONSE_COLUMNS, export.response_rows(study, test)),
                                    (people, export.PARTICIPANT_COLUMNS, export.participant_rows(study, test))):
            partial = path.with_name(f".partial-{path.name}")
            with open(partial, "w", newline="", encoding="utf-8") as handle:
                written[path] = export.write_csv(handle, columns, rows)
            partial.replace(path)
        settings_file = out.with_name("study.json")
        partial = settings_file.with_name(f".partial-{settings_file.name}")
        partial.write_text(json.dumps(export.study_settings(study), ensure_ascii=False, indent=1) + "\n",
                           encoding="utf-8")
        partial.replace(settings_file)
        self.stdout.write(f"{written[out]} responses to {out}, {written[people]} participants to {people}, "
                          f"the study's recorded margin to {settings_file}")
