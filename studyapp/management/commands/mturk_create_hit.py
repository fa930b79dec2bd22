from django.core.management.base import BaseCommand, CommandError

from studyapp import mturk

from ._mturk import add_common, study_and_client


class Command(BaseCommand):
    help = ("Creates an MTurk HIT (ExternalQuestion) for a study: locale, approval rate >= 95% and a "
            "'took this study' qualification that must not exist. Sandbox unless --live.")

    def add_arguments(self, parser):
        add_common(parser)
        parser.add_argument("--url", required=True, help="the study's public HTTPS URL, e.g. https://host/s/NAME/")
        parser.add_argument("--reward", default="3.00", help="USD, as MTurk wants it: a string like 3.00")
        parser.add_argument("--assignments", type=int, default=100)
        parser.add_argument("--locale", action="append", default=None, help="country code (repeatable; default US)")
        parser.add_argument("--hours", type=float, default=1.0, help="time a worker has for the assignment")
        parser.add_argument("--days", type=float, default=7.0, help="how long the HIT is listed")

    def handle(self, *args, **options):
        study, client = study_and_client(options)
        try:
            hit = mturk.create_hit(client, study, options["url"], options["reward"], options["assignments"],
                                   live=options["live"], locales=tuple(options["locale"] or ["US"]),
                                   duration_s=int(options["hours"] * 3600), lifetime_s=int(options["days"] * 86400))
        except ValueError as error:
            raise CommandError(str(error)) from None
        where = "LIVE" if hit.live else "sandbox"
        self.stdout.write(f"created {where} HIT {hit.hit_id} for {study.slug}: {hit.assignments} assignments at "
                          f"${hit.reward}")
