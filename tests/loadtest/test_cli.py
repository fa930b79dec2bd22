"""python -m loadtest: its options come from the task registry, and arguments it cannot run with are refused before
any participant is simulated."""
import subprocess
import sys
from pathlib import Path

import pytest
from django.core.management import CommandError, call_command

from loadtest.cli import UsageError, system_rates

ROOT = Path(__file__).resolve().parents[2]


def loadtest(*args):
    return subprocess.run([sys.executable, "-m", "loadtest", *args], cwd=ROOT, capture_output=True, text=True)


def test_its_help_lists_a_rate_per_tested_task():
    result = loadtest("--help")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: python -m loadtest")
    for option in ("--n N", "--turing-rate", "--match-rate", "NAME:TURING_RATE:MATCH_RATE", "--faults", "--report"):
        assert option in result.stdout
    assert "generated taken for real" in result.stdout and "--attention-rate" not in result.stdout


def test_it_refuses_arguments_it_cannot_run_with_naming_them():
    result = loadtest("demo", "--n", "0")
    assert result.returncode == 2 and "error: --n and --concurrency must be at least 1" in result.stderr
    result = loadtest("demo", "--n", "2", "--systems", "A:0.5")
    assert result.returncode == 2
    assert "--systems 'A:0.5': expected NAME:TURING_RATE:MATCH_RATE with every rate in (0, 1)" in result.stderr
    result = loadtest("demo", "--n", "2", "--match-rate", "1.5")
    assert result.returncode == 2 and "--match-rate must lie between 0 and 1, not 1.5" in result.stderr


def test_system_rates_are_read_in_the_registrys_order():
    assert system_rates(["A:0.4:0.6", "B:0.5:0.9"]) == {"A": {"turing": 0.4, "match": 0.6},
                                                        "B": {"turing": 0.5, "match": 0.9}}
    with pytest.raises(UsageError, match="each system needs its own name"):
        system_rates(["A:0.4:0.6", "A:0.5:0.9"])
    with pytest.raises(UsageError, match="'A:x:0.6'"):
        system_rates(["A:x:0.6"])


def test_the_management_command_is_the_same_command(db):
    with pytest.raises(CommandError, match="no study named 'nosuch'"):
        call_command("simulate_participants", "nosuch", "--n", "1")
