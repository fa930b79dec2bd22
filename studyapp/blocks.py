"""The blocks of a study, in the order participants meet them, built from the task registry (stimuli/tasks.py):
the one table the models, the design, the import and the commands read.

Every task with a practice text has a practice block, every task with a test text a test block; all practice comes
first, in the registry's order. A task with no block of its own is a check (tested on no hypothesis): its trials are
placed at random in the test blocks, and failing them ends a participation.
"""
from dataclasses import dataclass

from stimuli.tasks import TASKS, Task


@dataclass(frozen=True)
class Block:
    name: str  # Trial.block, and the Study field (and create_study option) holding how many trials it has
    task: Task  # its stimuli's task, and the question its trials ask
    training: bool

    @property
    def count_field(self) -> str:
        """The Study field saying how many trials the block has."""
        return self.name

    @property
    def text_field(self) -> str:
        """The Study field holding the text of the screen before the block."""
        return f"block_{self.name}"

    @property
    def default_text(self) -> str:
        return self.task.training_text if self.training else self.task.test_text

    @property
    def label(self) -> str:
        return f"training, {self.task.label}" if self.training else self.task.label


def question_field(task: Task) -> str:
    """The Study field holding the question the task's trials ask."""
    return f"question_{task.name}"


BLOCKS = tuple(Block(f"training_{task.name}", task, True) for task in TASKS if task.training_text) + tuple(
    Block(task.name, task, False) for task in TASKS if task.test_text)
BY_NAME = {block.name: block for block in BLOCKS}
TEST_BLOCKS = tuple(block.name for block in BLOCKS if not block.training)

_checks = [task for task in TASKS if not task.test_text]
if [task for task in _checks if task.tested or task.training_text] or len(_checks) != 1:
    raise ValueError("the registry needs exactly one task without a block of its own, tested on no hypothesis and "
                     f"with no practice: the attention check (found {[task.name for task in _checks]})")
CHECK = _checks[0]
ATTENTION = CHECK.name  # the check's count field, and its trials' task

COUNTS = tuple(block.count_field for block in BLOCKS) + (ATTENTION,)
# The stimuli each count draws on: (task name, training).
DRAWS_ON = {**{block.count_field: (block.task.name, block.training) for block in BLOCKS},
            ATTENTION: (ATTENTION, False)}
