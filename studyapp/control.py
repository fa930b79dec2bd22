"""What the experimenter may change once a study runs: its state, always; its texts, always; its design (counts,
stimuli, platform, slug) only while no real participant has taken part, since their trials were drawn under it."""
from dataclasses import dataclass

from .blocks import COUNTS
from .importing import ManifestError, check_candidate_counts

DESIGN_FIELDS = ("slug", "platform", *COUNTS)
DESIGN_OPEN = "No real participant yet: counts, stimuli, platform and name may still change."


def real_participants(study):
    """The participants who count: all but test runs."""
    return study.participants.filter(is_test=False)


def design_locked(study) -> str:
    """Why the study's design can no longer change, or "" while it may."""
    if study.pk is None:
        return ""
    n = real_participants(study).count()
    if not n:
        return ""
    return (f"{n} real participant{'s have' if n != 1 else ' has'} taken part: their trials were drawn under these "
            f"settings, so changing them would make one study of two designs. Create a new study instead (test "
            f"runs do not count).")


@dataclass(frozen=True)
class Refusal:
    field: str
    reason: str


def refused_edits(study, changed, counts) -> list[Refusal]:
    """The refusals of an edit of ``study`` changing the fields named in ``changed`` to give ``counts`` ({count: n},
    every count): design fields once real participants exist, and counts the stimuli cannot fill evenly."""
    refusals = []
    locked = design_locked(study)
    if locked:
        refusals += [Refusal(name, locked) for name in DESIGN_FIELDS if name in changed]
    if not refusals and study.pk is not None and set(COUNTS) & set(changed):
        try:
            check_candidate_counts(study.candidates(), counts)
        except ManifestError as error:
            refusals.append(Refusal(next(name for name in COUNTS if name in changed), str(error)))
    return refusals


def set_state(study, state):
    """Opens, pauses or closes the study; a ValueError naming the states for any other."""
    states = [name for name, _ in type(study).STATES]
    if state not in states:
        raise ValueError(f"the state must be one of {', '.join(states)}, not {state!r}")
    study.state = state
    study.save(update_fields=["state"])
