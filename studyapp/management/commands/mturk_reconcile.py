from django.core.management.base import BaseCommand

from studyapp import mturk

from ._mturk import add_common, study_and_client


class Command(BaseCommand):
    help = ("Lists the study's assignments at MTurk, marks submitted participants, grants the 'took this study' "
            "qualification to everyone who finished, and reports what disagrees.")

    def add_arguments(self, parser):
        add_common(parser)
        parser.add_argument("--release-unknown", action="store_true", help=(
            "release participants whose HIT is none of the study's, so that the worker whose id they carry may "
            "take part with a real assignment"))

    def handle(self, *args, **options):
        study, client = study_and_client(options)
        result = mturk.reconcile(client, study, live=options["live"], release_unknown=options["release_unknown"])
        self.stdout.write(f"{result.assignments} assignments at MTurk; {result.marked_submitted} marked submitted; "
                          f"{result.qualified} workers qualified as having taken the study")
        for assignment in result.unknown_assignments:
            self.stdout.write(self.style.WARNING(f"assignment {assignment} was submitted but never started here"))
        for assignment in result.not_submitted:
            self.stdout.write(self.style.WARNING(
                f"assignment {assignment} completed here but is not submitted at MTurk"))
        for assignment, status, answered in result.unfinished:
            self.stdout.write(self.style.WARNING(
                f"assignment {assignment} was submitted but never finished here ({status}, {answered} answers): "
                f"reject or investigate it before MTurk approves it automatically"))
        for assignment in result.wrong_codes:
            self.stdout.write(self.style.WARNING(
                f"assignment {assignment} was submitted with a completion code other than its participant's"))
        for assignment in result.released:
            self.stdout.write(f"assignment {assignment} expired unsubmitted: its worker may return with a new one")
        for assignment, hit in result.unknown_hits:
            if assignment in result.released_unknown:
                self.stdout.write(f"assignment {assignment} of unknown HIT {hit} released: its worker may take part")
            else:
                self.stdout.write(self.style.WARNING(
                    f"assignment {assignment} names HIT {hit}, none of this study's: MTurk never gave it; "
                    f"--release-unknown lets its worker take part"))
