"""Enrolment: who may take part, who is sent back to their own participation, and a new participant's trials."""
import hashlib
import hmac
import secrets
from datetime import timedelta
from typing import TYPE_CHECKING

from django.conf import settings
from django.db import IntegrityError, models, transaction
from django.db.models import Q

from .identity import Identity
from .refusals import AlreadyTookPart, TooManyEnrolments

if TYPE_CHECKING:
    from .models import Participant  # noqa: F401 - the queryset's model, for the type checker


def client_address(request) -> str:
    """The client's address: the header a trusted proxy overwrites with it (CLIENT_ADDRESS_HEADER) when the request
    comes from one of TRUSTED_PROXIES, the connection's otherwise, so that a client reaching the server directly cannot
    choose what it is counted as. The enrolment limit counts it, and django-axes (AXES_CLIENT_IP_CALLABLE)."""
    connection = request.META.get("REMOTE_ADDR", "")
    if settings.CLIENT_ADDRESS_HEADER and connection in settings.TRUSTED_PROXIES:
        return request.headers.get(settings.CLIENT_ADDRESS_HEADER, "").strip()[:64] or connection
    return connection


def address_key(address: str) -> str:
    """A keyed hash of a client's address: enough to count its enrolments, not to tell where it is."""
    return hmac.new(settings.SECRET_KEY.encode(), f"address:{address}".encode(), hashlib.sha256).hexdigest()[:16]


class ParticipantQuerySet(models.QuerySet["Participant"]):
    def active(self, now):
        """Participants whose allocation still counts: at the end of their path, or seen within the abandon
        timeout; never those who declined."""
        statuses = self.model
        cutoff = now - timedelta(minutes=settings.ABANDON_AFTER_MINUTES)
        return self.filter(Q(status__in=statuses.REACHED_THE_END) | Q(last_seen_at__gte=cutoff)).exclude(
            status=statuses.DECLINED)

    def returning(self, study, identity: Identity):
        """The participant this worker already is in this study, or None (pilots never return).

        Knowing a worker id is not enough to resume: the platform session must be the same. A new MTurk
        assignment takes over only once mturk_reconcile has released the old one; a decline from another
        session never counts. Anything else is refused as AlreadyTookPart."""
        if not identity.worker_id:
            return None
        existing = self.filter(study=study, worker_id=identity.worker_id).first()
        if existing is None or identity.same_session(existing):
            return existing
        if existing.status == self.model.DECLINED:
            return None
        if existing.assignment_released and identity.platform == "mturk":
            existing.assignment_id, existing.hit_id = identity.assignment_id, identity.hit_id
            existing.turk_submit_to, existing.assignment_released = identity.turk_submit_to, False
            existing.save(update_fields=["assignment_id", "hit_id", "turk_submit_to", "assignment_released"])
            return existing
        raise AlreadyTookPart("you have already taken part in this study")

    def enroll(self, study, identity: Identity, now, user_agent="", declined=False, address="", test=False):
        """The participant for this identity: their existing one, or a new one with their trials allocated.
        A decline made under another session is replaced, never kept as a lock-out. New participants from one
        ``address`` (a client's, as address_key gives it) are limited to ENROLMENTS_PER_ADDRESS in
        ENROLMENT_WINDOW_MINUTES (0: no limit): TooManyEnrolments beyond. ``test``: a test run (testruns)."""
        existing = self.returning(study, identity)
        if existing:
            return existing
        statuses = self.model
        candidates = None if declined else study.candidates()  # read before the lock: the set is fixed
        try:
            with transaction.atomic():
                type(study).objects.select_for_update().filter(pk=study.pk).values_list("pk").first()
                limit = settings.ENROLMENTS_PER_ADDRESS
                if address and limit and self.filter(
                        address=address,
                        created_at__gte=now - timedelta(minutes=settings.ENROLMENT_WINDOW_MINUTES)).count() >= limit:
                    raise TooManyEnrolments(f"at most {limit} people may start a study from one address in "
                                            f"{settings.ENROLMENT_WINDOW_MINUTES} minutes")
                if identity.worker_id:
                    self.filter(study=study, worker_id=identity.worker_id, status=statuses.DECLINED).delete()
                participant = self.create(
                    study=study, platform=identity.platform, worker_id=identity.worker_id,
                    assignment_id=identity.assignment_id, hit_id=identity.hit_id, session_id=identity.session_id,
                    platform_study_id=identity.platform_study_id, turk_submit_to=identity.turk_submit_to,
                    status=statuses.DECLINED if declined else statuses.CONSENTED,
                    seed=secrets.randbits(48), created_at=now, last_seen_at=now, address=address, is_test=test,
                    user_agent=user_agent[:500].replace("\x00", ""))
                if not declined:
                    participant.allocate(now, candidates)
        except IntegrityError:  # the same worker enrolling twice at once: the first one wins
            return self.returning(study, identity)
        return participant
