"""Who arrives: the platform's request parameters, checked before anything is stored or trusted."""
from collections.abc import Mapping
from dataclasses import dataclass, fields

from .refusals import BadIdentity

# The hosts MTurk posts a completed HIT back to: live and sandbox.
MTURK_SUBMIT_HOSTS = ("https://www.mturk.com", "https://workersandbox.mturk.com")
ID_MAX_LENGTH = 100  # of a worker, assignment, HIT, session or platform study id (the Participant fields' length)
URL_MAX_LENGTH = 200  # of turkSubmitTo (a URLField's length)
# The request parameters the platforms send, as the consent form carries them on.
PARAMETERS = ("workerId", "assignmentId", "hitId", "turkSubmitTo", "PROLIFIC_PID", "STUDY_ID", "SESSION_ID")


@dataclass(frozen=True)
class Identity:
    """Who arrives, as the platform tells it; a ``BadIdentity`` naming the parameter that cannot be stored."""

    platform: str
    worker_id: str = ""
    assignment_id: str = ""
    hit_id: str = ""
    session_id: str = ""
    platform_study_id: str = ""
    turk_submit_to: str = ""

    def __post_init__(self):
        for field in fields(self)[1:]:
            value = getattr(self, field.name)
            limit = URL_MAX_LENGTH if field.name == "turk_submit_to" else ID_MAX_LENGTH
            if not isinstance(value, str) or len(value) > limit:
                raise BadIdentity(f"{field.name} must be at most {limit} characters")
            if any(ord(c) < 32 or ord(c) == 127 for c in value):
                raise BadIdentity(f"{field.name} must not contain control characters")
        if self.turk_submit_to and self.turk_submit_to.rstrip("/") not in MTURK_SUBMIT_HOSTS:
            raise BadIdentity(f"turkSubmitTo must be one of {', '.join(MTURK_SUBMIT_HOSTS)}")

    @classmethod
    def from_parameters(cls, data: Mapping[str, str]) -> "Identity":
        """The identity the platform's request parameters (GET or POST) give: MTurk's, Prolific's, or a pilot's."""
        if data.get("workerId") or data.get("assignmentId"):
            return cls("mturk", worker_id=data.get("workerId", ""), assignment_id=data.get("assignmentId", ""),
                       hit_id=data.get("hitId", ""), turk_submit_to=data.get("turkSubmitTo", ""))
        if data.get("PROLIFIC_PID"):
            return cls("prolific", worker_id=data.get("PROLIFIC_PID", ""), session_id=data.get("SESSION_ID", ""),
                       platform_study_id=data.get("STUDY_ID", ""))
        return cls("pilot")

    def same_session(self, participant) -> bool:
        """Whether this arrival is the participant's own platform session (MTurk assignment, Prolific session)."""
        if self.platform == "mturk":
            return self.assignment_id == participant.assignment_id
        return self.session_id == participant.session_id
