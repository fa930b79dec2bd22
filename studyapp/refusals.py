"""What the study's rules refuse, each with the HTTP status a view answers it with, declared beside it.

A subclass of ``Refused`` must say its ``status``: one left out fails when the module is imported, not as a 500 when a
participant first meets it.
"""
from typing import ClassVar


class Refused(Exception):
    """An action the study's rules refuse; the message says why, ``status`` what the views answer."""

    status: ClassVar[int]

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        status = cls.__dict__.get("status")
        if not isinstance(status, int) or not 400 <= status < 500:
            raise TypeError(f"{cls.__name__} must declare its HTTP status, a client error (400-499), as the class "
                            f"attribute 'status'")


class BadBody(Refused):
    """A request body that is not a JSON object the study can store."""

    status = 400


class InvalidChoice(Refused):
    status = 400


class InvalidCount(Refused):
    """A sound check's count that is not a whole number."""

    status = 400


class BadIdentity(Refused):
    """A platform parameter that cannot be stored or trusted (too long, a control character, a foreign host)."""

    status = 400


class UnknownParticipant(Refused):
    """A forged, expired or unknown participant token."""

    status = 403


class WrongToken(Refused):
    """The token in an answer's body is not the one in its URL."""

    status = 403


class NoSuchTrial(Refused):
    status = 404


class NotStarted(Refused):
    status = 409


class AlreadyStarted(Refused):
    status = 409


class AlreadyAnswered(Refused):
    status = 409


class NotCurrent(Refused):
    status = 409


class ParticipationEnded(Refused):
    status = 409


class AlreadyTookPart(Refused):
    """This worker took part under another platform session."""

    status = 409


class NoSoundCheck(Refused):
    """The participant has no sound check to answer (passed, failed, or the study has none)."""

    status = 409


class OffPath(Refused):
    """A trial started before the pages that come first (instructions, sound check, the block's screen) were done."""

    status = 409


class UnknownHit(Refused):
    """An MTurk hitId that is not one of the study's HITs."""

    status = 400


class TooManyEnrolments(Refused):
    """More new participants from one address than any real batch sends."""

    status = 429


class TooLateToUndo(Refused):
    status = 409


class MediaRefused(Refused):
    """The clip is not served: not started yet, already played, or this trial's allowance of bytes is spent."""

    status = 410


class BodyTooLarge(Refused):
    status = 413


class TooManyEvents(Refused):
    status = 413


class TooEarly(Refused):
    """The clip cannot have ended yet; ``retry_after_ms`` says when it will have."""

    status = 425

    def __init__(self, message: str, retry_after_ms: int):
        super().__init__(message)
        self.retry_after_ms = retry_after_ms
