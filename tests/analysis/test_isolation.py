"""The analysis never imports Django, and of the stimuli package only the task registry (the renderer is heavy)."""
import ast
import subprocess
import sys

from tests.conftest import ROOT


def test_the_analysis_imports_neither_django_nor_the_renderer():
    code = ("import sys, analysis.__main__, analysis.power, analysis.simulate, analysis.columns; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('django', 'stimuli')))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert ast.literal_eval(done.stdout) == ["stimuli", "stimuli.tasks"]
