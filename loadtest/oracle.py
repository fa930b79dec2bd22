"""The answers simulated participants give: decided at given rates from the trials' targets in the database."""
import random
import threading
from collections import Counter
from collections.abc import Callable, Mapping

from stimuli import tasks

Rates = Mapping[str, float]  # {task name: how often a participant's answer is the task's outcome}


def oracle(rates: Rates, seed: int = 0, systems: Mapping[str, Rates] | None = None) -> Callable[[str, int], str]:
    """Chooses as a participant whose answer to a tested task is its outcome (stimuli.tasks: the generated motion
    taken for real in task 1, the matched motion chosen in task 2) at ``rates[task]``, or at a system's own rates
    (``systems``: {system: {task: rate}}); the target of a task tested on no hypothesis (the attention check) is
    always chosen. Reads the target from the database (Django set up).

    The k-th trial of a system in a block draws from (seed, worker, block, system, k): how many of a participant's
    trials of a system are answered each way depends on neither the server's allocation nor the threads' timing,
    so a simulation whose blocks are balanced over systems gives the same per-system rates every run."""
    from studyapp.models import Participant

    missing = [task.name for task in tasks.TESTED if task.name not in rates]
    if missing:
        raise ValueError(f"the oracle needs a rate for every tested task; missing: {', '.join(missing)}")
    lock, known = threading.Lock(), {}
    by_system = systems or {}

    def draws(participant):
        out: dict[int, tuple] = {}
        seen: Counter[tuple[str, str]] = Counter()
        for trial in participant.trials.select_related("stimulus").order_by("index"):
            key = (trial.block, trial.stimulus.system)
            draw = random.Random(f"{seed}:{participant.worker_id}:{key}:{seen[key]}").random()
            out[trial.index] = trial.stimulus, draw
            seen[key] += 1
        return out

    def choose(token: str, index: int) -> str:
        from django.db import connection

        with lock:  # one short read per participant, one at a time, and no idle connection per client thread
            if token not in known:
                try:
                    known[token] = draws(Participant.from_token(token))
                finally:
                    connection.close()
            stimulus, draw = known[token][index]
        task = tasks.task(stimulus.task)
        side = stimulus.target_side
        if task.tested:
            outcome_side = task.outcome_side(stimulus.target_side)
            outcome = draw < by_system.get(stimulus.system, rates)[task.name]
            side = outcome_side if outcome else tasks.other_side(outcome_side)
        return "A" if side == "left" else "B"

    return choose
