import re

from django.core.management.base import BaseCommand, CommandError

from studyapp import mturk

from ._mturk import add_common, participant, study_and_client


class Command(BaseCommand):
    help = "Pays one worker a bonus; repeating the same command never pays twice (idempotency token)."

    def add_arguments(self, parser):
        add_common(parser)
        parser.add_argument("--worker", required=True)
        parser.add_argument("--amount", required=True, help="USD, e.g. 0.50")
        parser.add_argument("--reason", required=True)

    def handle(self, *args, **options):
        if not re.fullmatch(r"\d+\.\d\d", options["amount"]):
            raise CommandError(f"--amount must look like 0.50, not {options['amount']!r}")
        study, client = study_and_client(options)
        person = participant(study, options["worker"])
        mturk.bonus(client, person, options["amount"], options["reason"])
        self.stdout.write(f"sent a ${options['amount']} bonus to assignment {person.assignment_id}")
