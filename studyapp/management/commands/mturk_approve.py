from django.core.management.base import BaseCommand

from studyapp import mturk
from studyapp.models import Participant

from ._mturk import add_common, participant, study_and_client


class Command(BaseCommand):
    help = "Approves the MTurk assignments of participants who finished (not flagged), or of the workers named."

    def add_arguments(self, parser):
        add_common(parser)
        parser.add_argument("--worker", action="append", help="approve only this worker (repeatable)")

    def handle(self, *args, **options):
        study, client = study_and_client(options)
        if options["worker"]:
            people = [participant(study, w) for w in options["worker"]]
        else:
            people = list(Participant.objects.filter(
                study=study, platform="mturk", status__in=Participant.ANSWERED_EVERY_TRIAL).exclude(
                assignment_id="").order_by("created_at", "pk"))
        approved = already = 0
        for person in people:
            if mturk.approve(client, person):
                approved += 1
            else:
                already += 1
        self.stdout.write(f"approved {approved} assignments; {already} were already approved")
