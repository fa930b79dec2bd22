import time
from concurrent.futures import ThreadPoolExecutor

from django.core.management.base import BaseCommand, CommandError
from django.db import connection

from studyapp.loadsim import SimulatedParticipant, Tally, oracle
from studyapp.models import Participant, Study, Trial


class Command(BaseCommand):
    help = ("Drives simulated participants through a running server's real HTTP interface (consent, media, "
            "waiting out each clip, answers at the given rates); --faults adds reloads, repeated POSTs, dropped "
            "connections, pauses and second visits. Prints what was stored and the latencies.")

    def add_arguments(self, parser):
        parser.add_argument("study")
        parser.add_argument("--n", type=int, required=True, help="participants")
        parser.add_argument("--concurrency", type=int, default=10)
        parser.add_argument("--turing-rate", type=float, default=0.5, help="generated taken for real")
        parser.add_argument("--match-rate", type=float, default=0.5, help="matched motion chosen")
        parser.add_argument("--faults", action="store_true")
        parser.add_argument("--url", default="http://127.0.0.1:8000", help="the running server")
        parser.add_argument("--seed", type=int, default=0)
        parser.add_argument("--prefix", default="SIM", help="worker ids are PREFIX-0, PREFIX-1, ...")
        parser.add_argument("--arrival-seconds", type=float, default=0.0,
                            help="spread the participants' arrivals evenly over this time (default: all at once)")

    def handle(self, *args, **options):
        study = Study.objects.filter(slug=options["study"]).first()
        if study is None:
            raise CommandError(f"no study named {options['study']!r}")
        if options["n"] < 1 or options["concurrency"] < 1:
            raise CommandError("--n and --concurrency must be at least 1")
        if options["arrival_seconds"] < 0:
            raise CommandError("--arrival-seconds must not be negative")
        tally, choose = Tally(), oracle(options["turing_rate"], options["match_rate"], options["seed"])
        workers = [f"{options['prefix']}-{k}" for k in range(options["n"])]

        began = time.monotonic()

        def one(k, worker):
            time.sleep(max(0.0, began + k * options["arrival_seconds"] / len(workers) - time.monotonic()))
            tally.arrive()
            try:
                SimulatedParticipant(options["url"], study.slug, worker, choose, tally, options["faults"],
                                     seed=options["seed"] * 100003 + k).run()
            except Exception as error:  # noqa: BLE001 - every failure is counted and reported
                with tally.lock:
                    tally.failures.append(f"{worker}: {error}")
            finally:
                tally.arrive(-1)
                connection.close()

        with ThreadPoolExecutor(options["concurrency"]) as pool:
            list(pool.map(one, range(len(workers)), workers))
        people = Participant.objects.filter(study=study, worker_id__in=workers)
        trials = Trial.objects.filter(participant__in=people)
        complete = [p for p in people if p.status in ("completed", "submitted")]
        exact = sum(1 for p in complete if p.trials.filter(answered_at__isnull=False).count() == p.trials.count())
        self.stdout.write(f"participants: {len(workers)} simulated, {tally.completed} finished, "
                          f"{len(complete)} completed in the database ({people.count()} rows); at most {tally.peak_active} at once")
        self.stdout.write(f"answers stored: {trials.filter(answered_at__isnull=False).count()} of {trials.count()} "
                          f"trials; completed participants with exactly one answer per trial: {exact}")
        lost = 0
        for token, index, choice in tally.acknowledged:
            participant = Participant.from_token(token)
            stored = participant and participant.trials.filter(index=index).values_list("chosen_side", flat=True).first()
            lost += stored != ("left" if choice == "A" else "right")
        self.stdout.write(f"acknowledged answers: {len(tally.acknowledged)}, lost: {lost}")
        self.stdout.write("requests by status: " + ", ".join(f"{s}: {n}" for s, n in sorted(tally.statuses.items(), key=lambda item: str(item[0]))))
        for kind in ("page", "answer", "media", "start", "events"):
            self.stdout.write(f"latency {kind:6s} p50 {1000 * tally.percentile(kind, 50):.0f} ms, "
                              f"p99 {1000 * tally.percentile(kind, 99):.0f} ms ({len(tally.latencies[kind])} requests)")
        for failure in tally.failures[:10]:
            self.stdout.write(self.style.ERROR(f"failed: {failure}"))
        if tally.failures or lost:
            raise CommandError(f"{len(tally.failures)} simulated participants failed, {lost} acknowledged answers lost")
