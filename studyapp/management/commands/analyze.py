from pathlib import Path

from django.core.management import call_command
from django.core.management.base import BaseCommand, CommandError


class Command(BaseCommand):
    help = "Exports a study's responses into OUT, then tests both hypotheses on them (report.html, results.json)."

    def add_arguments(self, parser):
        parser.add_argument("study")
        parser.add_argument("--out", required=True)
        parser.add_argument("--margin", type=float, default=0.05)
        parser.add_argument("--alpha", type=float, default=0.05)

    def handle(self, *args, **options):
        from analysis.data import AnalysisError, read_responses
        from analysis.report import analyse, write_report

        out = Path(options["out"])
        responses = out / "responses.csv"
        call_command("export_responses", options["study"], "--out", str(responses), stdout=self.stdout)
        try:
            results = analyse(read_responses(responses), margin=options["margin"], alpha=options["alpha"])
        except AnalysisError as error:
            raise CommandError(str(error)) from None
        write_report(results, out, source=str(responses))
        for task, sentences in results["decisions"].items():
            self.stdout.write(f"{task}: {sentences[0]}")
        self.stdout.write(f"report: {out / 'report.html'}")
