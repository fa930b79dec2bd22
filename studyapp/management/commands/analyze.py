from pathlib import Path

from django.core.management import call_command
from django.core.management.base import BaseCommand, CommandError


class Command(BaseCommand):
    help = "Exports a study's responses into OUT, then tests both hypotheses on them (report.html, results.json)."

    def add_arguments(self, parser):
        parser.add_argument("study")
        parser.add_argument("--out", required=True)
        parser.add_argument("--margin", type=float, default=None,
                            help="equivalence margin (default: the study's recorded margin, else 0.05)")
        parser.add_argument("--margin-note", default=None, help="why the margin was chosen (default: the study's)")
        parser.add_argument("--alpha", type=float, default=None)
        from analysis.run import add_exclusion_options

        add_exclusion_options(parser)

    def handle(self, *args, **options):
        from analysis.data import AnalysisError
        from analysis.run import rules, run, summary

        out = Path(options["out"])
        responses = out / "responses.csv"
        call_command("export_responses", options["study"], "--out", str(responses), stdout=self.stdout)
        try:
            results = run(responses, out, options["margin"], options["alpha"], options["margin_note"],
                          rules=rules(options), pool_systems=options["pool_systems"])
        except AnalysisError as error:
            raise CommandError(str(error)) from None
        for line in summary(results, out):
            self.stdout.write(line)
