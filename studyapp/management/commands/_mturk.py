"""What the MTurk commands share: --live, the client, the study and its participants."""
from django.core.management.base import CommandError

from studyapp import mturk
from studyapp.models import Participant

from ._study import study_named


def add_common(parser):
    parser.add_argument("study")
    parser.add_argument("--live", action="store_true", help="use the live marketplace (default: the sandbox)")


def study_and_client(options):
    return study_named(options["study"]), mturk.client(live=options["live"])


def participant(study, worker_id):
    found = Participant.objects.filter(study=study, worker_id=worker_id, platform="mturk").first()
    if found is None or not found.assignment_id:
        raise CommandError(f"no MTurk participant {worker_id!r} with an assignment in {study.slug}")
    return found
