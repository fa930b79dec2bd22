"""A whole simulation: participants arriving over time against a running server, then what the database stored."""
import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor

from .client import Tally
from .oracle import Rates, oracle
from .participants import SimulatedParticipant
from .percentiles import percentile
from .report import KINDS, Latency, Report


def simulate(study, n: int, url: str, rates: Rates, concurrency: int = 10, faults: bool = False, seed: int = 0,
             prefix: str = "SIM", arrival_seconds: float = 0.0, systems: Mapping[str, Rates] | None = None) -> Report:
    """Runs n simulated participants (worker ids PREFIX-0, PREFIX-1, ...) against the server at url; a Report.
    ``rates``: {task: how often the answer is its outcome} (loadtest.oracle); ``systems``: {name: rates} for systems
    answered at rates of their own.

    Needs Django set up on the server's database: the answers are decided, and what was stored is checked, there.
    """
    from django.db import connection

    tally, choose = Tally(), oracle(rates, seed, systems)
    workers = [f"{prefix}-{k}" for k in range(n)]
    began = time.monotonic()

    def one(k, worker):
        time.sleep(max(0.0, began + k * arrival_seconds / n - time.monotonic()))
        tally.arrive()
        try:
            SimulatedParticipant(url, study.slug, worker, choose, tally, faults, seed=seed * 100003 + k).run()
        except Exception as error:  # noqa: BLE001 - every failure is counted and reported
            with tally.lock:
                tally.failures.append(f"{worker}: {error}")
        finally:
            tally.arrive(-1)
            connection.close()

    with ThreadPoolExecutor(concurrency) as pool:
        list(pool.map(one, range(n), workers))
    return _report(study, workers, tally)


def _report(study, workers, tally):
    from studyapp.models import Participant, Trial

    people = Participant.objects.filter(study=study, worker_id__in=workers)
    trials = Trial.objects.filter(participant__in=people)
    complete = [p for p in people if p.status in Participant.ANSWERED_EVERY_TRIAL]
    exact = sum(1 for p in complete if p.trials.filter(answered_at__isnull=False).count() == p.trials.count())
    lost = 0
    for token, index, choice in tally.acknowledged:
        participant = Participant.from_token(token)
        stored = participant and participant.trials.filter(index=index).values_list("chosen_side", flat=True).first()
        lost += stored != ("left" if choice == "A" else "right")
    return Report(
        simulated=len(workers), reached_final_page=tally.reached_final_page, completed=len(complete),
        rows=people.count(), peak_active=tally.peak_active,
        answers_stored=trials.filter(answered_at__isnull=False).count(), trials=trials.count(),
        exactly_one_answer=exact, acknowledged=len(tally.acknowledged), lost=lost,
        statuses={str(status): n for status, n in tally.statuses.items()},
        latencies={kind: Latency(len(tally.latencies[kind]), percentile(tally.latencies[kind], 50),
                                 percentile(tally.latencies[kind], 99)) for kind in KINDS},
        failures=tuple(tally.failures))
