"""Production settings: refused without a real secret key, clean under `check --deploy`."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PRODUCTION = {"DEBUG": "0", "SECRET_KEY": "k3y-" + "x9Qz!7vLm#2Rt$8Wp@4Yn%6Bc^1Hd&5Jf*0Ks" * 2,
              "ALLOWED_HOSTS": "study.example.org", "SITE_URL": "https://study.example.org"}


def manage(*args, **env):
    base = {k: v for k, v in os.environ.items() if k != "DATABASE_URL"}  # these checks are about SQLite's settings
    return subprocess.run([sys.executable, "manage.py", *args], cwd=ROOT, capture_output=True, text=True,
                          env={**base, "SQLITE_PATH": "/tmp/settings-test.sqlite3", **env})


def test_it_refuses_to_start_with_debug_off_and_the_default_secret_key():
    result = manage("check", DEBUG="0", SECRET_KEY="dev-only-insecure-key-change-me")
    assert result.returncode != 0 and "SECRET_KEY is the development default" in result.stderr


def test_check_deploy_passes_with_production_settings():
    result = manage("check", "--deploy", "--fail-level", "WARNING", **PRODUCTION)
    assert result.returncode == 0, result.stdout + result.stderr


def test_sqlite_runs_in_wal_mode(tmp_path):
    code = "from django.db import connection; c = connection.cursor(); c.execute('PRAGMA journal_mode'); " \
           "print(c.fetchone()[0])"
    result = manage("shell", "-c", code, SQLITE_PATH=str(tmp_path / "db.sqlite3"))
    assert result.stdout.strip().splitlines()[-1] == "wal", result.stderr


def test_importing_the_settings_creates_no_directory(tmp_path):
    where = {"SQLITE_PATH": str(tmp_path / "db" / "db.sqlite3"), "STATIC_ROOT": str(tmp_path / "static"),
             "MEDIA_ROOT": str(tmp_path / "media")}
    result = subprocess.run([sys.executable, "-c", "import studyapp.settings"], cwd=ROOT, capture_output=True,
                            text=True, env={**os.environ, **where})
    assert result.returncode == 0, result.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_sqlite_folder_is_created_on_first_connection(tmp_path):
    result = manage("migrate", "--noinput", SQLITE_PATH=str(tmp_path / "new" / "db.sqlite3"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "new" / "db.sqlite3").is_file()


def test_debug_is_off_unless_set():
    env = {k: v for k, v in PRODUCTION.items() if k != "DEBUG"}
    code = "from django.conf import settings; print(settings.DEBUG)"
    base = {k: v for k, v in os.environ.items() if k not in ("DEBUG", "DATABASE_URL", "DJANGO_SETTINGS_MODULE")}
    result = subprocess.run([sys.executable, "manage.py", "shell", "-c", code], cwd=ROOT, capture_output=True,
                            text=True, env={**base, "SQLITE_PATH": "/tmp/settings-test.sqlite3", **env})
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "False"


def test_without_debug_set_the_development_secret_is_refused():
    base = {k: v for k, v in os.environ.items()
            if k not in ("DEBUG", "SECRET_KEY", "DATABASE_URL", "DJANGO_SETTINGS_MODULE")}
    result = subprocess.run([sys.executable, "manage.py", "check"], cwd=ROOT, capture_output=True, text=True,
                            env={**base, "SQLITE_PATH": "/tmp/settings-test.sqlite3"})
    assert result.returncode != 0 and "SECRET_KEY is the development default" in result.stderr


def test_a_404_without_debug_set_lists_no_urls():
    code = ("from django.test import Client; r = Client().get('/no-such-page/', HTTP_HOST='study.example.org', "
            "secure=True); print(r.status_code, b'admin/' in r.content, b'URLconf' in r.content)")
    env = {k: v for k, v in PRODUCTION.items() if k != "DEBUG"}
    base = {k: v for k, v in os.environ.items() if k not in ("DEBUG", "DATABASE_URL", "DJANGO_SETTINGS_MODULE")}
    result = subprocess.run([sys.executable, "manage.py", "shell", "-c", code], cwd=ROOT, capture_output=True,
                            text=True, env={**base, "SQLITE_PATH": "/tmp/settings-test.sqlite3", **env})
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1].split() == ["404", "False", "False"]
