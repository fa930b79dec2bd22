"""Soak and restart runs against gunicorn on loopback, with simulated participants over HTTP.

Each soak run: N (default 500) simulated participants with faults. Afterwards every completed
participant must have exactly one answer per trial, nothing lost, no server error. A probe
requests a trivial view (/healthz) on the same server during the same run; page and answer
latencies are printed as ratios to it. Goal: p99 < 250 ms.
- burst: 2-s clips, everyone arriving in the same second (the load is ~7x a real study's per
  participant, and all consents land at once).
- paced: 12-s clips as in the paper, arrivals spread over --arrival-seconds (an MTurk batch
  fills "within minutes"), so that all N are in the study at the same time.
- restart: the server is killed with SIGKILL mid-study and restarted; participants carry on,
  and every answer the server acknowledged must be stored.
Run: .venv/bin/python bench/soak.py [--n 500] [--runs burst,paced,restart] [--logs var/soak] [--through-nginx]
[--sets var/soak-sets]
(DATABASE_URL picks PostgreSQL; --through-nginx serves with the production recipe, bin/serve: nginx in front of the
same gunicorn, and every request goes through nginx). gunicorn's output goes to LOGS/NAME.log, the simulator's
report to LOGS/NAME.json.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

from loadtest.percentiles import percentile
from loadtest.report import Report
from loadtest.server import Gunicorn, free_port

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable


def manage(env, *args):
    done = subprocess.run([PYTHON, "manage.py", *args], cwd=ROOT, env=env, text=True, capture_output=True)
    if done.returncode:
        sys.exit(f"manage.py {args[0]} failed:\n{done.stderr.strip()[-2000:]}")
    return done


def cpu_seconds(pgid=None, name=None):
    """User + system CPU seconds of the live processes in a process group (gunicorn's master and workers),
    or of those with a given command name (a PostgreSQL server's backends)."""
    total, tick = 0.0, os.sysconf("SC_CLK_TCK")
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            command, rest = stat.read_text().rsplit(")", 1)
        except OSError:
            continue
        fields = rest.split()
        if (pgid is not None and int(fields[2]) == pgid) or (name is not None and command.endswith(f"({name}")):
            total += (int(fields[11]) + int(fields[12])) / tick
    return total


class Probe(threading.Thread):
    """Requests the trivial view every 50 ms while the run goes on."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port, self.latencies, self.times, self.running = port, [], [], True
        self.started = time.perf_counter()

    def run(self):
        while self.running:
            started = time.perf_counter()
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{self.port}/healthz", timeout=10).read()
                self.latencies.append(time.perf_counter() - started)
                self.times.append(started - self.started)
            except OSError:
                pass
            time.sleep(0.05)

    def slowest_windows(self, seconds=10, count=3):
        """The windows of the run where the trivial view was slowest: (start s, p99 s), slowest first."""
        windows = {}
        for at, latency in zip(self.times, self.latencies):
            windows.setdefault(int(at // seconds) * seconds, []).append(latency)
        return sorted(((start, percentile(values, 99)) for start, values in windows.items()),
                      key=lambda window: -window[1])[:count]


def simulate(args, study, n, *extra):
    return [PYTHON, "manage.py", "simulate_participants", study, "--n", str(n), "--concurrency", str(n),
            "--url", f"http://127.0.0.1:{args.port}", "--turing-rate", "0.5", "--match-rate", "0.65",
            "--report", str(args.logs / f"{study}.json"), *extra]


class Recipe(Gunicorn):
    """bin/serve (nginx in front of gunicorn) in a process group of its own, killed as a crash would end it."""

    name = "bin/serve"

    def __init__(self, env, port, log, workers, threads):
        super().__init__({**env, "LISTEN": f"127.0.0.1:{port}", "APP_PORT": str(free_port()), "PYTHON": PYTHON,
                          "WORKERS": str(workers), "THREADS": str(threads),
                          "RUNTIME_DIR": str(Path(log).parent / "run")}, port, log, workers, threads)

    def command(self):
        return [str(ROOT / "bin" / "serve")]


def server(env, args, name):
    kind = Recipe if args.through_nginx else Gunicorn
    return kind(env, args.port, args.logs / f"{name}.log", args.workers, args.threads).start()


def soak(env, args, study, label, arrival_s):
    """One run of simulated participants with faults against a fresh gunicorn, with the trivial view probed."""
    gunicorn = server(env, args, study)
    probe = Probe(args.port)
    probe.start()
    started, before, database_before = time.perf_counter(), os.times(), cpu_seconds(name="postgres")
    run = subprocess.run(simulate(args, study, args.n, "--faults", "--arrival-seconds", str(arrival_s),
                                  "--prefix", study.upper()), cwd=ROOT, env=env, text=True, capture_output=True)
    wall = time.perf_counter() - started
    after = os.times()
    client_cpu = after.children_user + after.children_system - before.children_user - before.children_system
    server_cpu = cpu_seconds(pgid=gunicorn.pid)
    database_cpu = cpu_seconds(name="postgres") - database_before
    probe.running = False
    gunicorn.kill()
    front = "nginx in front of " if args.through_nginx else ""
    print(f"\n{study}: {args.n} participants with faults, {label}, {front}gunicorn {args.workers} workers × "
          f"{args.threads} threads, {wall:.0f} s")
    print(run.stdout.strip())
    print(f"CPU: server {server_cpu:.0f} s, PostgreSQL {database_cpu:.0f} s, simulated participants "
          f"{client_cpu:.0f} s, of {2 * wall:.0f} core-seconds on 2 cores")
    if run.returncode:
        print(run.stderr.strip()[-2000:])
    base50, base99 = percentile(probe.latencies, 50), percentile(probe.latencies, 99)
    print(f"trivial view during the run: p50 {1000 * base50:.0f} ms, p99 {1000 * base99:.0f} ms "
          f"({len(probe.latencies)} requests); slowest 10-s windows: "
          + ", ".join(f"from {start} s p99 {1000 * p99:.0f} ms" for start, p99 in probe.slowest_windows()))
    report = Report.read(args.logs / f"{study}.json")
    for kind in ("page", "answer"):
        latency = report.latencies[kind]
        print(f"{kind}: p50 {latency.p50_s / base50:.1f}× and p99 {latency.p99_s / base99:.1f}× the trivial view's "
              f"(p99 {'meets' if latency.p99_s < 0.25 else 'misses'} the 250-ms goal)")
    if report.server_errors:
        print(f"{report.server_errors} server errors: see {args.logs / study}.log")
    return run.returncode


def restart(env, args):
    """SIGKILL of the whole server mid-study; the participants carry on once it is back."""
    gunicorn = server(env, args, "restart")
    run = subprocess.Popen(simulate(args, "restart", 40, "--prefix", "RESTART"), cwd=ROOT, env=env,
                           text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(6)
    gunicorn.kill()
    time.sleep(1.5)
    gunicorn.start()
    out, err = run.communicate()
    gunicorn.kill()
    print("\nrestart: gunicorn killed with SIGKILL 6 s into a 40-participant run, restarted 1.5 s later")
    print(out.strip())
    if run.returncode:
        print(err.strip()[-2000:])
    return run.returncode


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=500)
    parser.add_argument("--workers", type=int, default=3)
    parser.add_argument("--threads", type=int, default=4)
    parser.add_argument("--port", type=int, default=0, help="default: a free one")
    parser.add_argument("--arrival-seconds", type=float, default=60.0, help="the paced run's arrival spread")
    parser.add_argument("--runs", default="burst,paced,restart", help="which of burst, paced, restart")
    parser.add_argument("--logs", type=Path, default=ROOT / "var" / "soak", help="gunicorn's logs and the reports")
    parser.add_argument("--through-nginx", action="store_true", help="serve with bin/serve: nginx in front")
    parser.add_argument("--sets", type=Path, default=None,
                        help="where the runs' stimulus sets are rendered (default: a temporary folder); a folder kept "
                             "between runs is rendered again only where the renderer changed, as render-set reruns")
    args = parser.parse_args()
    args.logs.mkdir(parents=True, exist_ok=True)
    runs = set(args.runs.split(","))
    args.port = args.port or free_port()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "DEBUG": "0", "SECRET_KEY": "soak-" + "k" * 60, "ALLOWED_HOSTS": "127.0.0.1",
               "SECURE_SSL_REDIRECT": "0", "SQLITE_PATH": str(tmp / "db.sqlite3"), "MEDIA_ROOT": str(tmp / "media"),
               "STATIC_ROOT": str(tmp / "static"), "DB_CONN_MAX_AGE": "60",
               "ENROLMENTS_PER_ADDRESS": "0"}  # every simulated participant arrives from loopback
        manage(env, "migrate", "--noinput")
        sets = args.sets or tmp
        source = tmp / "source.csv"
        data = ROOT / "demo" / "gestures-from-speech" / "gruber"
        source.write_text("speaker,fragment,condition,poses,audio\n" + "".join(
            f"gruber,{f},{c},{data}/{p}_interval_{f}.txt,{data}/{f}.wav\n"
            for f in ("1845", "3821") for c, p in (("ground_truth", "gt"), ("gan", "prediction"))))
        for seconds, stride, studies in ((2, 7, ("burst", "restart")), (12, 2, ("paced",))):
            if not runs & set(studies):
                continue
            manage(env, "render_stimuli", str(source), str(sets / f"set{seconds}"), "--seconds", str(seconds),
                   "--stride", str(stride), "--width", "320", "--height", "116", "--training", "2", "--attention", "1",
                   "--no-webm")
            for name in studies:
                manage(env, "create_study", name, str(sets / f"set{seconds}" / "manifest.json"), "--training-turing",
                       "1", "--training-match", "1", "--turing", "2", "--match", "2", "--attention", "1",
                       "--platform", "mturk", "--link")
        failed = 0
        if "burst" in runs:
            failed |= soak(env, args, "burst", "7 trials of 2-s clips each, all arriving at once", 0)
        if "paced" in runs:
            failed |= soak(env, args, "paced", f"7 trials of 12-s clips each, arriving over "
                           f"{args.arrival_seconds:.0f} s", args.arrival_seconds)
        if "restart" in runs:
            failed |= restart(env, args)
        sys.exit(failed)


if __name__ == "__main__":
    main()
