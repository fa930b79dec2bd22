"""The web process never imports the load tester."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_web_process_does_not_import_loadtest():
    code = ("import sys; from studyapp.wsgi import application; from django.urls import resolve; "
            "import studyapp.urls, studyapp.views, studyapp.dashboard, studyapp.admin; resolve('/healthz'); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'loadtest'))")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
