"""The blocks of a study, in the order participants meet them: the one table the models, the design, the import
and the commands read."""
from dataclasses import dataclass


@dataclass(frozen=True)
class Block:
    name: str  # Trial.block
    task: str  # its stimuli's task, and the question its trials ask
    training: bool
    count: str  # the Study field (and create_study option) saying how many trials it holds
    label: str


BLOCKS = (
    Block("training_turing", "turing", True, "training_turing", "training, task 1"),
    Block("training_match", "match", True, "training_match", "training, task 2"),
    Block("turing", "turing", False, "turing", "task 1"),
    Block("match", "match", False, "match", "task 2"),
)
BY_NAME = {block.name: block for block in BLOCKS}
TEST_BLOCKS = tuple(block.name for block in BLOCKS if not block.training)

# Attention checks have no block of their own: they are placed at random in the test blocks.
ATTENTION = "attention"
COUNTS = tuple(block.count for block in BLOCKS) + (ATTENTION,)
# The stimuli each count draws on: (task, training).
DRAWS_ON = {**{block.count: (block.task, block.training) for block in BLOCKS}, ATTENTION: (ATTENTION, False)}
