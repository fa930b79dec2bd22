"""The load tester's command line, ``python -m loadtest STUDY --n N``; ``manage.py simulate_participants`` is the same
command. Needs Django set up on the running server's database: the answers are decided, and what was stored is
checked, there."""
import argparse
import os
import sys
from collections.abc import Callable, Sequence

from stimuli import tasks

from .report import Report
from .simulation import simulate

DESCRIPTION = ("Drives simulated participants through a running server's real HTTP interface (consent, media, "
               "waiting out each clip, answers at the given rates); --faults adds reloads, repeated POSTs, dropped "
               "connections, pauses and second visits. Prints what was stored and the latencies.")
SYSTEM_SPEC = ":".join(["NAME", *(f"{task.name.upper()}_RATE" for task in tasks.TESTED)])


class UsageError(ValueError):
    """An argument the command cannot run with; the message names it."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", help="the study's name (its slug)")
    parser.add_argument("--n", type=int, required=True, help="participants")
    parser.add_argument("--concurrency", type=int, default=10)
    for task in tasks.TESTED:
        parser.add_argument(f"--{task.name}-rate", type=float, default=0.5, help=task.outcome)
    parser.add_argument("--systems", nargs="+", default=None, metavar=SYSTEM_SPEC,
                        help="systems answered at rates of their own (the others at the rates above)")
    parser.add_argument("--faults", action="store_true")
    parser.add_argument("--url", default="http://127.0.0.1:8000", help="the running server")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--prefix", default="SIM", help="worker ids are PREFIX-0, PREFIX-1, ...")
    parser.add_argument("--arrival-seconds", type=float, default=0.0,
                        help="spread the participants' arrivals evenly over this time (default: all at once)")
    parser.add_argument("--report", help="also write the report as JSON to this file (loadtest.report.Report)")


def system_rates(specs: Sequence[str]) -> dict[str, dict[str, float]]:
    """{system: {task: rate}} from NAME:RATE:... specs, one rate per tested task in the registry's order."""
    systems: dict[str, dict[str, float]] = {}
    for spec in specs:
        name, *values = spec.split(":")
        try:
            rates = [float(value) for value in values]
        except ValueError:
            rates = []
        if not name.strip() or len(rates) != len(tasks.TESTED) or not all(0 < rate < 1 for rate in rates):
            raise UsageError(f"--systems {spec!r}: expected {SYSTEM_SPEC} with every rate in (0, 1)")
        if name.strip() in systems:
            raise UsageError("--systems: each system needs its own name")
        systems[name.strip()] = {task.name: rate for task, rate in zip(tasks.TESTED, rates)}
    return systems


def run(options: dict, write: Callable[[str], object]) -> Report:
    """Runs the simulation ``options`` (the parsed arguments) ask for, writes the report's lines; the Report.
    A UsageError for arguments it cannot run with."""
    from studyapp.models import Study

    if options["n"] < 1 or options["concurrency"] < 1:
        raise UsageError("--n and --concurrency must be at least 1")
    if options["arrival_seconds"] < 0:
        raise UsageError("--arrival-seconds must not be negative")
    rates = {task.name: options[f"{task.name}_rate"] for task in tasks.TESTED}
    for name, rate in rates.items():
        if not 0 <= rate <= 1:
            raise UsageError(f"--{name}-rate must lie between 0 and 1, not {rate}")
    systems = system_rates(options["systems"] or [])
    study = Study.objects.filter(slug=options["study"]).first()
    if study is None:
        raise UsageError(f"no study named {options['study']!r}")
    report = simulate(study, options["n"], options["url"], rates, concurrency=options["concurrency"],
                      faults=options["faults"], seed=options["seed"], prefix=options["prefix"],
                      arrival_seconds=options["arrival_seconds"], systems=systems)
    if options["report"]:
        report.write(options["report"])
    for line in report.lines():
        write(line)
    for failure in report.failures[:10]:
        write(f"failed: {failure}")
    return report


def failed(report: Report) -> str:
    """What went wrong, for the command's error; "" when nothing did."""
    if report.ok:
        return ""
    return f"{len(report.failures)} simulated participants failed, {report.lost} acknowledged answers lost"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m loadtest", description=DESCRIPTION)
    add_arguments(parser)
    options = vars(parser.parse_args(argv))
    os.environ.setdefault("DJANGO_SETTINGS_MODULE", "studyapp.settings")
    import django

    django.setup()
    try:
        report = run(options, print)
    except UsageError as error:
        parser.error(str(error))
    problem = failed(report)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 1
    return 0
