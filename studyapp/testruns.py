"""Test runs: the experimenter's preview of a study, and participants marked as test runs. A test participant walks
the real path under the real rules, and is left out of the allocation, the dashboard's counts and the exports."""
from django.core import signing

PREVIEW_FIELD = "preview"  # the entry link's parameter carrying a preview ticket, and the consent form's field
PREVIEW_MAX_AGE_S = 3600
SALT = "preview"


def preview_ticket(study) -> str:
    """A signed ticket letting its holder enter ``study`` as a test participant, whatever its platform or state."""
    return signing.dumps(study.pk, salt=SALT)


def is_preview(data, study) -> bool:
    """Whether the request parameters carry a valid, unexpired preview ticket for ``study``."""
    ticket = data.get(PREVIEW_FIELD)
    if not ticket:
        return False
    try:
        return signing.loads(ticket, salt=SALT, max_age=PREVIEW_MAX_AGE_S) == study.pk
    except signing.BadSignature:
        return False


def mark(participant, is_test: bool):
    """Marks a participant as a test run or as a real one: their trials stop (or start) counting in the
    allocation at the next enrolment, and in the dashboard and exports at once."""
    participant.is_test = is_test
    participant.save(update_fields=["is_test"])
