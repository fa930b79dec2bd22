"""Platform actions from the console: each is first described (what it will do, to whom, at what cost), then done
on a second, confirmed request; a live MTurk action needs its own confirmation. The MTurk calls are studyapp.mturk's,
as the mturk_* commands make them (imported when used: boto3 stays out of the participant-serving process)."""
import re
from dataclasses import dataclass
from decimal import Decimal

from .models import Participant

ACTIONS = ("create_hit", "reconcile", "approve", "bonus")
AMOUNT = re.compile(r"\d+\.\d\d")


class BadAction(ValueError):
    pass


@dataclass(frozen=True)
class Plan:
    """An action as the console will do it, and the sentence saying so."""

    action: str
    live: bool
    says: str
    fields: tuple[tuple[str, str], ...]  # what the confirming form sends back


def approvable(study):
    return Participant.objects.filter(study=study, platform="mturk", status__in=Participant.ANSWERED_EVERY_TRIAL
                                      ).exclude(assignment_id="").order_by("created_at", "pk")


def _amount(value, name):
    if not AMOUNT.fullmatch(value or ""):
        raise BadAction(f"the {name} must look like 3.00 (US dollars), not {value!r}")
    return value


def plan(study, data) -> Plan:
    """What the form ``data`` asks for; BadAction naming what is wrong."""
    from . import mturk

    action = data.get("action", "")
    if action not in ACTIONS:
        raise BadAction(f"the action must be one of {', '.join(ACTIONS)}, not {action!r}")
    if study.platform != "mturk":
        raise BadAction(f"the study runs on {study.get_platform_display()}, not Mechanical Turk")
    live = data.get("live") == "yes"
    where = "LIVE marketplace (real workers, real money)" if live else "sandbox (no money)"
    fields: list[tuple[str, str]] = [("action", action), ("live", "yes" if live else "no")]
    if action == "create_hit":
        url = data.get("url", "").strip()
        reward = _amount(data.get("reward", ""), "reward")
        try:
            mturk.external_question(url)
            assignments = int(data.get("assignments", ""))
        except ValueError as error:
            raise BadAction(str(error) if "HTTPS" in str(error) else "assignments must be a whole number") from None
        if assignments < 1:
            raise BadAction("assignments must be at least 1")
        cost = Decimal(reward) * assignments
        says = (f"Create a HIT on the {where}: {assignments} assignments at ${reward} (${cost:.2f} before MTurk's "
                f"fees), opening {url}.")
        fields += [("url", url), ("reward", reward), ("assignments", str(assignments))]
    elif action == "reconcile":
        says = (f"Reconcile with the {where}: list the assignments of the study's HITs, mark those submitted, grant "
                f"the 'took this study' qualification to everyone who finished.")
    elif action == "approve":
        says = (f"Approve on the {where} the assignments of the {approvable(study).count()} participants who "
                f"answered every trial (those already approved are left as they are).")
    else:
        worker = data.get("worker", "").strip()
        amount, reason = _amount(data.get("amount", ""), "bonus"), data.get("reason", "").strip()
        if not reason:
            raise BadAction("a bonus needs a reason: the worker reads it")
        if not Participant.objects.filter(study=study, platform="mturk", worker_id=worker).exclude(
                assignment_id="").exists():
            raise BadAction(f"no MTurk participant {worker!r} with an assignment in {study.slug}")
        says = f"Pay worker {worker} a ${amount} bonus on the {where}, giving the reason: {reason}"
        fields += [("worker", worker), ("amount", amount), ("reason", reason)]
    return Plan(action, live, says, tuple(fields))


def do(study, planned: Plan, client) -> str:
    """Does the planned action with the boto3 ``client``; what was done, in a sentence."""
    from . import mturk

    data = dict(planned.fields)
    if planned.action == "create_hit":
        hit = mturk.create_hit(client, study, data["url"], data["reward"], int(data["assignments"]),
                               live=planned.live)
        return f"Created {'LIVE' if hit.live else 'sandbox'} HIT {hit.hit_id}: {hit.assignments} assignments at " \
               f"${hit.reward}."
    if planned.action == "reconcile":
        r = mturk.reconcile(client, study, live=planned.live)
        problems = len(r.unknown_assignments) + len(r.not_submitted) + len(r.unfinished) + len(r.wrong_codes)
        return (f"{r.assignments} assignments at MTurk; {r.marked_submitted} marked submitted; {r.qualified} "
                f"workers qualified; {problems} disagreements (manage.py mturk_reconcile lists them).")
    if planned.action == "approve":
        results = [mturk.approve(client, p) for p in approvable(study)]
        return f"Approved {sum(results)} assignments; {len(results) - sum(results)} were already approved."
    person = Participant.objects.filter(study=study, platform="mturk", worker_id=data["worker"]).first()
    mturk.bonus(client, person, data["amount"], data["reason"])
    return f"Sent a ${data['amount']} bonus to worker {data['worker']}."
