from django.core.management.base import BaseCommand

from studyapp import mturk

from ._mturk import add_common, participant, study_and_client


class Command(BaseCommand):
    help = "Rejects one worker's MTurk assignment, with the reason the worker will read."

    def add_arguments(self, parser):
        add_common(parser)
        parser.add_argument("--worker", required=True)
        parser.add_argument("--reason", required=True)

    def handle(self, *args, **options):
        study, client = study_and_client(options)
        person = participant(study, options["worker"])
        mturk.reject(client, person, options["reason"])
        self.stdout.write(f"rejected assignment {person.assignment_id}")
