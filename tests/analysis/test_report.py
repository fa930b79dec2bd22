import json

from analysis.__main__ import main
from analysis.simulate import main as simulate_main

REQUIRED = {"task", "speaker", "method", "estimate", "ci_low", "ci_high", "pvalue", "n_responses", "n_participants",
            "n_stimuli", "decision"}


def test_the_command_line_writes_the_whole_report(tmp_path, capsys):
    simulate_main(["--participants", "60", "--stimuli-per-task", "12", "--turing-rate", "0.52", "--match-rate",
                   "0.7", "--sd-participant", "0.3", "--sd-stimulus", "0.3", "--inattentive", "0.1", "--seed", "2",
                   "--out", str(tmp_path / "responses.csv")])
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "report"), "--margin", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "turing:" in out and "match:" in out
    report = tmp_path / "report"
    for name in ("report.html", "report.md", "results.json", "rates.png", "stimuli.png", "participants.png"):
        assert (report / name).stat().st_size > 500, name
    results = json.loads((report / "results.json").read_text())
    assert all(REQUIRED <= set(t) for t in results["tests"])
    speakers = {t["speaker"] for t in results["tests"]}
    assert speakers == {None, "JO", "JG"}  # None: every speaker pooled (a speaker may be named "all")
    methods = {t["method"].split(",")[0] for t in results["tests"] if t["task"] == "turing"}
    assert {"exact binomial", "logistic", "two-way variance components (participant", "TOST against 0.5 ± margin"} \
        <= methods
    assert any("pvalue_holm" in t for t in results["tests"])
    assert results["exclusions"]["failed_participants"] > 0
    assert results["side_bias"] and results["stimuli"]["turing"]
    markdown = (report / "report.md").read_text()
    assert "assumes every response independent" in markdown or "assumes independent responses" in markdown
    assert "Exclusions" in markdown and "<table>" in (report / "report.html").read_text()


def test_a_malformed_file_gives_one_message(tmp_path, capsys):
    (tmp_path / "bad.csv").write_text("study,participant\nx,y\n")
    assert main([str(tmp_path / "bad.csv"), "--out", str(tmp_path / "r")]) == 2
    assert "missing column(s)" in capsys.readouterr().err


def test_it_says_indistinguishable_only_when_equivalence_holds(tmp_path):
    from analysis.data import parse
    from analysis.results import analyse
    from analysis.settings import Settings
    from analysis.simulate import simulate

    close = analyse(parse(simulate(200, 60, 0.5, 0.6, 0.1, 0.1, seed=3)), Settings(margin=0.1), mixed_models=False)
    assert "is indistinguishable from real motion within ±0.1" in " ".join(close.decisions["turing"].sentences)
    small = analyse(parse(simulate(30, 8, 0.5, 0.6, 0.4, 0.4, seed=3)), Settings(margin=0.05), mixed_models=False)
    text = " ".join(small.decisions["turing"].sentences)
    assert "cannot tell" in text and "Generated motion is indistinguishable from real motion" not in text
