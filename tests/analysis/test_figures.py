"""The report's figures: well-formed SVG with every system, speaker and stimulus named as it is."""
import subprocess
import sys
from xml.etree import ElementTree

from analysis import figures
from analysis.results import analyse
from analysis.simulate import responses
from tests.conftest import ROOT

SVG = "{http://www.w3.org/2000/svg}"


def _texts(svg: bytes) -> str:
    root = ElementTree.fromstring(svg)
    assert root.tag == f"{SVG}svg" and float(root.get("width")) > 100 and float(root.get("height")) > 100
    return " ".join("".join(node.itertext()) for node in root.iter(f"{SVG}text"))


def test_each_figure_names_what_it_shows_even_in_cjk_or_with_markup_characters():
    frame = responses(20, 6, 0.5, 0.7, 0.3, 0.3, seed=1, training=0, attention=0,
                      systems=[("中文 <A&B>", 0.5, 0.7), ("B", 0.4, 0.6)])
    frame["speaker"] = frame.speaker.replace({"JO": "話者"})
    results = analyse(frame, mixed_models=False)
    rates = _texts(figures.rates(results.rates))
    assert "中文 <A&B>" in rates and "speaker 話者" in rates and "task 2: matched motion chosen" in rates
    stimuli = _texts(figures.stimuli(results.stimuli, {"turing": 0.48}))
    assert "speaker 話者" in stimuli and "overall estimate 48.0%" in stimuli
    assert all(f"{r.pair} (n={r.n})" in stimuli for rows in results.stimuli.values() for r in rows)
    people = _texts(figures.participants(results.participants))
    assert "task 1: generated taken for real, 中文 <A&B>" in people and "(n = 20)" in people


def test_one_system_gets_one_panel():
    results = analyse(responses(20, 6, 0.55, 0.7, 0.3, 0.3, seed=2), mixed_models=False)
    rates = _texts(figures.rates(results.rates))
    assert "n=" in rates and "dark edge: all speakers" in rates
    ElementTree.fromstring(figures.stimuli(results.stimuli, {}))
    ElementTree.fromstring(figures.participants(results.participants))


def test_the_command_loads_no_plotting_library():
    code = "import sys, analysis.__main__, analysis.figures; print('matplotlib' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
