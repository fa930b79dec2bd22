from pathlib import Path

from django.core.management.base import BaseCommand

from studyapp import export

from ._study import study_named


class Command(BaseCommand):
    help = ("Writes one row per answered trial (responses.csv) and one per participant (participants.csv "
            "beside it); worker ids appear only as keyed hashes.")

    def add_arguments(self, parser):
        parser.add_argument("study")
        parser.add_argument("--out", required=True, help="responses CSV path")
        parser.add_argument("--participants", help="participants CSV path (default: participants.csv beside --out)")

    def handle(self, *args, **options):
        study = study_named(options["study"])
        out = Path(options["out"])
        people = Path(options["participants"]) if options["participants"] else out.with_name("participants.csv")
        out.parent.mkdir(parents=True, exist_ok=True)
        written = {}
        for path, columns, rows in ((out, export.RESPONSE_COLUMNS, export.response_rows(study)),
                                    (people, export.PARTICIPANT_COLUMNS, export.participant_rows(study))):
            partial = path.with_name(f".partial-{path.name}")
            with open(partial, "w", newline="") as handle:
                written[path] = export.write_csv(handle, columns, rows)
            partial.replace(path)
        self.stdout.write(f"{written[out]} responses to {out}, {written[people]} participants to {people}")
