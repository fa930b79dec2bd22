"""The answers simulated participants give: decided at given rates from the trials' targets in the database."""
import random
import threading
from collections import Counter


def oracle(turing_rate, match_rate, seed=0, systems=None):
    """Chooses as a participant who takes generated motion for real at turing_rate and picks the match at
    match_rate, or at a system's own rates (``systems``: {name: (turing_rate, match_rate)}); attention checks are
    always followed. Reads the target from the database (Django set up).

    The k-th trial of a system in a block draws from (seed, worker, block, system, k): how many of a participant's
    trials of a system are answered each way depends on neither the server's allocation nor the threads' timing,
    so a simulation whose blocks are balanced over systems gives the same per-system rates every run."""
    from studyapp.models import Participant

    lock, known = threading.Lock(), {}
    rates = systems or {}

    def draws(participant):
        out, seen = {}, Counter()
        for trial in participant.trials.select_related("stimulus").order_by("index"):
            key = (trial.block, trial.stimulus.system)
            draw = random.Random(f"{seed}:{participant.worker_id}:{key}:{seen[key]}").random()
            out[trial.index] = trial.stimulus, draw
            seen[key] += 1
        return out

    def choose(token, index):
        from django.db import connection

        with lock:  # one short read per participant, one at a time, and no idle connection per client thread
            if token not in known:
                try:
                    known[token] = draws(Participant.from_token(token))
                finally:
                    connection.close()
            stimulus, draw = known[token][index]
        turing, match = rates.get(stimulus.system, (turing_rate, match_rate))
        if stimulus.task == "attention":
            target = True
        elif stimulus.task == "turing":
            target = draw >= turing
        else:
            target = draw < match
        side = stimulus.target_side if target else ("right" if stimulus.target_side == "left" else "left")
        return "A" if side == "left" else "B"

    return choose
