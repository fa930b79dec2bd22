"""Slow clients against the production recipe: /healthz latency while 32 connections send their headers a byte at a
time, through nginx (bin/serve) and, side by side, straight to the same gunicorn behind it. Goal: p99 < 250 ms
through nginx.
Run: .venv/bin/python bench/slow_clients.py [--clients 32] [--requests 150]
"""
import argparse
import tempfile
import threading
import time
from pathlib import Path

from loadtest.percentiles import percentile
from loadtest.recipe import Served, healthz_latencies, slow_clients


def measure(port, clients, requests, timeout):
    stop = threading.Event()
    slow_clients(port, clients, stop)
    time.sleep(1.0)
    try:
        latencies = healthz_latencies(port, requests, timeout)
    finally:
        stop.set()
    failed = sum(latency >= timeout for latency in latencies)
    return percentile(latencies, 50), percentile(latencies, 99), failed


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--clients", type=int, default=32)
    parser.add_argument("--requests", type=int, default=150)
    parser.add_argument("--timeout", type=float, default=2.0, help="seconds a /healthz request may take")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, Served(Path(tmp)) as served:
        quiet = healthz_latencies(served.port, args.requests)
        print(f"no slow clients, through nginx: p50 {1000 * percentile(quiet, 50):.1f} ms, "
              f"p99 {1000 * percentile(quiet, 99):.1f} ms")
        rows = []
        for label, port in (("through nginx", served.port), ("straight to gunicorn", served.app_port)):
            p50, p99, failed = measure(port, args.clients, args.requests, args.timeout)
            rows.append(p99)
            print(f"{args.clients} slow clients, {label}: p50 {1000 * p50:.1f} ms, p99 {1000 * p99:.1f} ms, "
                  f"{failed} of {args.requests} requests unanswered within {args.timeout:.0f} s")
        print(f"p99 through nginx {'meets' if rows[0] < 0.25 else 'misses'} the 250-ms goal; straight to gunicorn "
              f"it is {rows[1] / rows[0]:.0f}x that")


if __name__ == "__main__":
    main()
