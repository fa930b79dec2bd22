import json

from django.core.management import call_command

from tests.studyapp.conftest import Walker, attentive


def test_it_exports_and_analyses_a_study(study, tmp_path, capsys):
    for k in range(4):
        Walker(study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    call_command("analyze", "demo", "--out", str(tmp_path / "analysis"))
    out = capsys.readouterr().out
    assert "report:" in out
    results = json.loads((tmp_path / "analysis" / "results.json").read_text())
    assert results["exclusions"]["responses"] == 28 and results["tests"]
    assert (tmp_path / "analysis" / "responses.csv").is_file()
