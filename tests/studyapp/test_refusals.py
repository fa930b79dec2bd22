"""Every refusal says the HTTP status a view answers it with; one that does not cannot be defined."""
import pytest

from studyapp import refusals
from studyapp.refusals import Refused


def all_subclasses(cls):
    for subclass in cls.__subclasses__():
        yield subclass
        yield from all_subclasses(subclass)


def test_every_refusal_declares_a_client_error_status_of_its_own():
    found = [refusal for refusal in all_subclasses(Refused) if refusal.__module__.startswith("studyapp")]
    assert refusals.TooEarly in found and refusals.BadIdentity in found
    for refusal in found:
        assert 400 <= refusal.__dict__["status"] < 500, refusal


def test_a_refusal_without_a_status_cannot_be_defined():
    with pytest.raises(TypeError, match="Forgotten must declare its HTTP status"):
        type("Forgotten", (Refused,), {})


def test_a_refusal_cannot_inherit_its_parents_status_or_declare_a_server_error():
    with pytest.raises(TypeError, match="Inherited must declare"):
        type("Inherited", (refusals.NotCurrent,), {})
    with pytest.raises(TypeError, match="Broken must declare"):
        type("Broken", (Refused,), {"status": 500})


def test_the_statuses_the_trial_api_answers():
    assert refusals.TooEarly("wait", retry_after_ms=10).status == 425
    assert (refusals.BadBody.status, refusals.UnknownParticipant.status, refusals.NoSuchTrial.status,
            refusals.AlreadyAnswered.status, refusals.MediaRefused.status, refusals.TooManyEvents.status) == \
        (400, 403, 404, 409, 410, 413)
