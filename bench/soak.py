"""Soak and restart runs against gunicorn on loopback, with simulated participants over HTTP.

1. Soak: N (default 500) concurrent simulated participants with faults, on a study of 2-s clips.
   Afterwards every completed participant must have exactly one answer per trial, nothing lost,
   no server error. A probe measures a trivial view (/healthz) on the same server during the
   same run; page and answer latencies are printed as ratios to it. Goal: p99 < 250 ms.
2. Restart: the server is killed with SIGKILL mid-study and restarted; participants carry on,
   and every answer the server acknowledged must be stored.
Run: .venv/bin/python bench/soak.py [--n 500] [--workers 3] [--threads 8]   (DATABASE_URL picks PostgreSQL)
"""
import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable


def manage(env, *args, **kwargs):
    return subprocess.run([PYTHON, "manage.py", *args], cwd=ROOT, env=env, check=True, text=True,
                          capture_output=True, **kwargs)


def start_server(env, port, workers, threads):
    server = subprocess.Popen([PYTHON, "-m", "gunicorn", "studyapp.wsgi", "-b", f"127.0.0.1:{port}", "-w",
                               str(workers), "-k", "gthread", "--threads", str(threads), "--backlog", "2048",
                               "--timeout", "60"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, start_new_session=True)
    for _ in range(100):
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1).read()
            return server
        except OSError:
            time.sleep(0.1)
    raise RuntimeError("gunicorn did not start: " + server.stderr.read().decode()[-2000:])


def kill(server):
    os.killpg(server.pid, signal.SIGKILL)
    server.wait()


class Probe(threading.Thread):
    """Requests the trivial view every 50 ms while the run goes on."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port, self.latencies, self.running = port, [], True

    def run(self):
        while self.running:
            started = time.perf_counter()
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{self.port}/healthz", timeout=10).read()
                self.latencies.append(time.perf_counter() - started)
            except OSError:
                pass
            time.sleep(0.05)


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))] if values else float("nan")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=500)
    parser.add_argument("--workers", type=int, default=3)
    parser.add_argument("--threads", type=int, default=8)
    parser.add_argument("--port", type=int, default=8765)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "DEBUG": "0", "SECRET_KEY": "soak-" + "k" * 60, "ALLOWED_HOSTS": "127.0.0.1",
               "SECURE_SSL_REDIRECT": "0", "SQLITE_PATH": str(tmp / "db.sqlite3"), "MEDIA_ROOT": str(tmp / "media"),
               "STATIC_ROOT": str(tmp / "static"), "DB_CONN_MAX_AGE": "60"}
        manage(env, "migrate", "--noinput")
        source = tmp / "source.csv"
        data = ROOT / "demo" / "gestures-from-speech" / "gruber"
        source.write_text("speaker,fragment,condition,poses,audio\n" + "".join(
            f"gruber,{f},{c},{data}/{p}_interval_{f}.txt,{data}/{f}.wav\n"
            for f in ("1845", "3821") for c, p in (("ground_truth", "gt"), ("gan", "prediction"))))
        manage(env, "render_stimuli", str(source), str(tmp / "set"), "--seconds", "2", "--stride", "7", "--width",
               "320", "--height", "116", "--training", "2", "--attention", "1", "--no-webm")
        for name in ("soak", "restart"):
            manage(env, "create_study", name, str(tmp / "set" / "manifest.json"), "--training-turing", "1",
                   "--training-match", "1", "--turing", "2", "--match", "2", "--attention", "1", "--platform",
                   "mturk", "--link")

        server = start_server(env, args.port, args.workers, args.threads)
        probe = Probe(args.port)
        probe.start()
        started = time.perf_counter()
        soak = subprocess.run([PYTHON, "manage.py", "simulate_participants", "soak", "--n", str(args.n),
                               "--concurrency", str(args.n), "--faults", "--url", f"http://127.0.0.1:{args.port}",
                               "--turing-rate", "0.5", "--match-rate", "0.65"], cwd=ROOT, env=env, text=True,
                              capture_output=True)
        wall = time.perf_counter() - started
        probe.running = False
        kill(server)
        print(f"soak: {args.n} concurrent participants with faults, 7 trials of 2-s clips each, "
              f"gunicorn {args.workers} workers × {args.threads} threads, {wall:.0f} s")
        print(soak.stdout.strip())
        if soak.returncode:
            print(soak.stderr.strip()[-2000:])
        base50, base99 = percentile(probe.latencies, 50), percentile(probe.latencies, 99)
        print(f"trivial view during the run: p50 {1000 * base50:.0f} ms, p99 {1000 * base99:.0f} ms "
              f"({len(probe.latencies)} requests)")
        for line in soak.stdout.splitlines():
            if line.startswith("latency page") or line.startswith("latency answer"):
                kind = line.split()[1]
                p50 = float(line.split("p50 ")[1].split(" ms")[0]) / 1000
                p99 = float(line.split("p99 ")[1].split(" ms")[0]) / 1000
                print(f"{kind}: p50 {p50 / base50:.1f}× and p99 {p99 / base99:.1f}× the trivial view's "
                      f"(p99 {'meets' if p99 < 0.25 else 'misses'} the 250-ms goal)")

        server = start_server(env, args.port, args.workers, args.threads)
        restart = subprocess.Popen([PYTHON, "manage.py", "simulate_participants", "restart", "--n", "40",
                                    "--concurrency", "40", "--url", f"http://127.0.0.1:{args.port}",
                                    "--prefix", "RESTART"], cwd=ROOT, env=env, text=True, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE)
        time.sleep(6)
        kill(server)
        time.sleep(1.5)
        server = start_server(env, args.port, args.workers, args.threads)
        out, err = restart.communicate()
        kill(server)
        print("restart: gunicorn killed with SIGKILL 6 s into a 40-participant run, restarted 1.5 s later")
        print(out.strip())
        if restart.returncode:
            print(err.strip()[-2000:])
        sys.exit(soak.returncode or restart.returncode)


if __name__ == "__main__":
    main()
