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
        """The identity the platform's request parameters (GET or POST) give: MTurk's, Prolific's, or a pilot's.
        A worker id comes with its platform session (MTurk's assignment and HIT, Prolific's session), or is refused:
        the session is what lets a worker resume, never the worker id alone."""
        if data.get("workerId") or data.get("assignmentId"):
            _require(data, ("workerId", "assignmentId", "hitId"), "MTurk")
            return cls("mturk", worker_id=data.get("workerId", ""), assignment_id=data.get("assignmentId", ""),
                       hit_id=data.get("hitId", ""), turk_submit_to=data.get("turkSubmitTo", ""))
        if data.get("PROLIFIC_PID") or data.get("SESSION_ID"):
            _require(data, ("PROLIFIC_PID", "SESSION_ID"), "Prolific")
            return cls("prolific", worker_id=data.get("PROLIFIC_PID", ""), session_id=data.get("SESSION_ID", ""),
                       platform_study_id=data.get("STUDY_ID", ""))
        return cls("pilot")

    def same_session(self, participant) -> bool:
        """Whether this arrival is the participant's own platform session (MTurk assignment, Prolific session)."""
        if self.platform == "mturk":
            return bool(self.assignment_id) and self.assignment_id == participant.assignment_id
        return bool(self.session_id) and self.session_id == participant.session_id


def _require(data, names, platform):
    missing = [name for name in names if not data.get(name)]
    if missing:
        raise BadIdentity(f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} missing: {platform} sends "
                          f"{', '.join(names)} together")
