"""The answers simulated participants give: decided at given rates from the trials' targets in the database."""
import random
import threading


def oracle(turing_rate, match_rate, seed=0):
    """Chooses as a participant who takes generated motion for real at turing_rate and picks the match at
    match_rate; attention checks are always followed. Reads the target from the database (Django set up)."""
    from studyapp.models import Participant

    rng, lock, known = random.Random(seed), threading.Lock(), {}

    def choose(token, index):
        from django.db import connection

        with lock:  # one short read per participant, one at a time, and no idle connection per client thread
            if token not in known:
                try:
                    known[token] = {trial.index: trial.stimulus for trial in
                                    Participant.from_token(token).trials.select_related("stimulus")}
                finally:
                    connection.close()
            stimulus, draw = known[token][index], rng.random()
        if stimulus.task == "attention":
            target = True
        elif stimulus.task == "turing":
            target = draw >= turing_rate
        else:
            target = draw < match_rate
        side = stimulus.target_side if target else ("right" if stimulus.target_side == "left" else "left")
        return "A" if side == "left" else "B"

    return choose
