from django.core.management.base import BaseCommand, CommandError

from ._study import study_named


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
        parser.add_argument("--systems", nargs="+", default=None, metavar="NAME:TURING_RATE:MATCH_RATE",
                            help="systems answered at rates of their own (the others at --turing-rate, --match-rate)")
        parser.add_argument("--faults", action="store_true")
        parser.add_argument("--url", default="http://127.0.0.1:8000", help="the running server")
        parser.add_argument("--seed", type=int, default=0)
        parser.add_argument("--prefix", default="SIM", help="worker ids are PREFIX-0, PREFIX-1, ...")
        parser.add_argument("--arrival-seconds", type=float, default=0.0,
                            help="spread the participants' arrivals evenly over this time (default: all at once)")
        parser.add_argument("--report", help="also write the report as JSON to this file (loadtest.report.Report)")

    def handle(self, *args, **options):
        from analysis.simulate import system_rates
        from loadtest.simulation import simulate

        study = study_named(options["study"])
        if options["n"] < 1 or options["concurrency"] < 1:
            raise CommandError("--n and --concurrency must be at least 1")
        if options["arrival_seconds"] < 0:
            raise CommandError("--arrival-seconds must not be negative")
        report = simulate(study, options["n"], options["url"], concurrency=options["concurrency"],
                          turing_rate=options["turing_rate"], match_rate=options["match_rate"],
                          faults=options["faults"], seed=options["seed"], prefix=options["prefix"],
                          arrival_seconds=options["arrival_seconds"],
                          systems={name: (turing, match) for name, turing, match in
                                   system_rates(_refuse, options["systems"] or [])})
        if options["report"]:
            report.write(options["report"])
        for line in report.lines():
            self.stdout.write(line)
        for failure in report.failures[:10]:
            self.stdout.write(self.style.ERROR(f"failed: {failure}"))
        if not report.ok:
            raise CommandError(f"{len(report.failures)} simulated participants failed, "
                               f"{report.lost} acknowledged answers lost")


def _refuse(message):
    raise CommandError(message)
