"""Where a participant is on their path: the part a block belongs to, a trial's place in it, a block's example."""
from dataclasses import dataclass

from django.urls import reverse

from .blocks import BLOCKS, BY_NAME, TEST_BLOCKS

PARTS = {name: number for number, name in enumerate(TEST_BLOCKS, 1)}


def part(block):
    """What the pages call a block: "Part 1 of 2", or "Practice for part 1" for its task's training block."""
    test = next(b.name for b in BLOCKS if b.task == block.task and not b.training)
    if block.training:
        return f"Practice for part {PARTS[test]}"
    return f"Part {PARTS[test]} of {len(PARTS)}"


@dataclass(frozen=True)
class Position:
    part: str
    number: int  # the trial's, counted from 1 within its block
    total: int  # trials in the block

    def __str__(self):
        return f"{self.part} · Video {self.number} of {self.total}"


def position(trial):
    """Where the trial stands in its block, as its page says it (from the current trial's lookup, which reads its
    block's first index and size)."""
    return Position(part(BY_NAME[trial.block]), trial.index - trial.block_first + 1, trial.block_total)


def example_poster(participant, block):
    """The URL of a still from the participant's own practice of this block's task, or of the block's first trial:
    the poster the trial page shows anyway, so it reveals nothing new."""
    names = [b.name for b in BLOCKS if b.task == block.task and b.training] + [block.name]
    media_token = (participant.trials.filter(block__in=names).exclude(stimulus__poster="")
                   .order_by("index").values_list("media_token", flat=True).first())
    return reverse("trial_media", args=[media_token, "poster.jpg"]) if media_token else ""
