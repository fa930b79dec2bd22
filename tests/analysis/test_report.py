import json

from analysis.__main__ import main
from analysis.columns import RESPONSE_COLUMNS
from analysis.results import HeadlineTest
from analysis.simulate import main as simulate_main
from analysis.simulate import simulate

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
    for name in ("report.html", "report.md", "results.json", "rates.svg", "stimuli.svg", "participants.svg"):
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


def strict_json(path):
    def refuse(constant):
        raise AssertionError(f"{path} holds {constant}, which is not JSON")
    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def analysed(frame, margin=0.05, **kwargs):
    from analysis.data import parse
    from analysis.results import analyse
    from analysis.settings import Settings

    return analyse(parse(frame), Settings(margin=margin), mixed_models=False, **kwargs)


def decision(results, task):
    return " ".join(results.decisions[task].sentences)


def test_a_stimulus_with_identical_answers_still_gets_a_report(tmp_path):
    # Wilson's upper bound can come out as 0.9999999999999999 at a rate of 1: a negative error bar would crash.
    simulate_main(["--participants", "7", "--stimuli-per-task", "30", "--turing-rate", "0.5", "--match-rate", "0.65",
                   "--sd-stimulus", "1.5", "--seed", "1", "--out", str(tmp_path / "p7.csv")])
    assert main([str(tmp_path / "p7.csv"), "--out", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "stimuli.svg").stat().st_size > 500


def test_a_total_side_bias_is_said_in_words_and_nothing_is_nan(tmp_path):
    frame = simulate(30, 10, 0.5, 0.6, 0.3, 0.3, seed=5)
    frame.loc[frame.task == "attention", "target_side"] = "left"
    frame["chosen_side"] = "left"
    frame["chose_target"] = (frame.target_side == "left").map({True: "true", False: "false"})
    frame["attention_failed"] = "false"
    frame.to_csv(tmp_path / "left.csv", index=False)
    # Everyone on one side carries no information: excluded by default, so nothing is left to analyse.
    assert main([str(tmp_path / "left.csv"), "--out", str(tmp_path / "refused")]) == 2
    assert main([str(tmp_path / "left.csv"), "--out", str(tmp_path / "o"), "--keep-uninformative"]) == 0
    results = strict_json(tmp_path / "o" / "results.json")
    text = (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert "nan" not in text.lower().replace("nanc", "")
    assert all("total side bias" in row["decision"] for row in results["side_bias"])
    assert "every response chose the left option" in text
    assert results["decisions"]["turing"]["outcome"] not in ("indistinguishable", "different but within the margin")


def test_tost_outside_the_margin_says_not_equivalent():
    results = analysed(simulate(100, 40, 0.27, 0.5, 0.2, 0.2, seed=4))
    assert results.decisions["turing"].outcome == "told apart"
    text = decision(results, "turing")
    assert "lies wholly outside" in text and "not equivalent" in text and "cannot tell" not in text


def test_every_decision_names_its_direction_and_test():
    small = analysed(simulate(300, 60, 0.53, 0.65, 0.1, 0.1, seed=6, match_stimuli=4))
    assert small.decisions["turing"].outcome == "different but within the margin"
    text = decision(small, "turing")
    assert "more often than the real motion" in text and "within ±0.05" in text and "headline test" in text
    assert "indistinguishable" not in text
    judged_real = analysed(simulate(100, 30, 0.65, 0.35, 0.2, 0.2, seed=7))
    assert "judged more real than the real one" in decision(judged_real, "turing")
    assert judged_real.decisions["match"].outcome == "mismatched preferred"
    assert "Participants preferred the mismatched motion" in decision(judged_real, "match")
    assert all(d.decided_by.startswith("the headline test") for d in judged_real.decisions.values())


def test_everyone_excluded_is_an_error_and_writes_nothing(tmp_path, capsys):
    frame = simulate(10, 4, 0.5, 0.5, seed=1)
    attention = frame.task == "attention"
    frame.loc[attention, "chose_target"] = "false"
    frame.loc[attention, "chosen_side"] = frame.loc[attention, "target_side"].map({"left": "right", "right": "left"})
    frame.to_csv(tmp_path / "r.csv", index=False)
    assert main([str(tmp_path / "r.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "no test responses are left after the exclusions" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_speaker_named_all_stays_apart_from_the_pooled_rows():
    frame = simulate(20, 6, 0.5, 0.6, seed=2)
    frame["speaker"] = frame.speaker.replace({"JO": "all"})
    results = analysed(frame).to_dict()
    pooled = [t for t in results["tests"] if t["speaker"] is None and t["method"].startswith("logistic")]
    named = [t for t in results["tests"] if t["speaker"] == "all" and t["method"].startswith("logistic")]
    assert len(pooled) == len(named) == 2
    assert all(p["n_responses"] > n["n_responses"] for p, n in zip(pooled, named))


def test_it_writes_utf8_under_a_c_locale(tmp_path):
    import os
    import subprocess
    import sys

    simulate(20, 6, 0.5, 0.6, seed=2).to_csv(tmp_path / "r.csv", index=False)
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0",
           "PYTHONIOENCODING": ""}
    done = subprocess.run([sys.executable, "-m", "analysis", str(tmp_path / "r.csv"), "--out", str(tmp_path / "o")],
                          env=env, capture_output=True)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert "±" in (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert "α" in (tmp_path / "o" / "report.html").read_text(encoding="utf-8")


def test_the_report_quotes_the_margins_justification_from_the_study_file(tmp_path):
    simulate(20, 6, 0.5, 0.6, seed=2).to_csv(tmp_path / "responses.csv", index=False)
    (tmp_path / "study.json").write_text(json.dumps({
        "study": "s", "equivalence_margin": 0.08,
        "margin_justification": "±8 pp was chosen before data collection, from the pilot's spread."}))
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "o")]) == 0
    text = (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert "±0.08" in text and "recorded with the study (study.json)" in text
    assert "Why this margin: ±8 pp was chosen before data collection, from the pilot's spread." in text
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "p"), "--margin", "0.1"]) == 0
    results = strict_json(tmp_path / "p" / "results.json")
    assert results["margin"] == 0.1 and results["margin_source"] == "given on the command line"
    (tmp_path / "study.json").write_text('{"equivalence_margin": "five"}')
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "q")]) == 2


def test_the_report_has_flow_mixed_model_odds_ratios_sensitivity_and_versions(tmp_path):
    frame = simulate(40, 12, 0.55, 0.7, 0.4, 0.4, inattentive=0.15, interrupted=0.05, seed=8)
    frame.to_csv(tmp_path / "responses.csv", index=False)
    statuses = ["completed"] * 40 + ["declined"] * 3
    (tmp_path / "participants.csv").write_text(
        "participant,status\n" + "".join(f"x{k},{s}\n" for k, s in enumerate(statuses)))
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "o")]) == 0
    text = (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    results = strict_json(tmp_path / "o" / "results.json")
    assert "- recruited (opened the study): 43" in text and "- declined consent: 3" in text
    assert len(results["mixed_models"]) == 2 and all(m["sd_stimulus"] is not None for m in results["mixed_models"])
    assert "ICC participant / stimulus" in text and "Laplace" in text and "BinomialBayesMixedGLM" in text
    assert "## Odds ratios" in text and all(t["odds_ratio_ci"][0] < t["odds_ratio"] < t["odds_ratio_ci"][1]
                                            for t in results["tests"] if t.get("odds_ratio"))
    assert {s["task"] for s in results["sensitivity"]} == {"turing", "match"}
    assert results["sensitivity"][0]["n_participants"] == 40
    assert results["participants"]["turing"]["n"] == results["participant_flow"]["analysed"]
    assert "effective stimuli" in text and "responses per stimulus" in text
    software = results["software"]
    assert software["python"] and software["statsmodels"] and software["numpy"] and "commit" in software
    assert "<table>" in (tmp_path / "o" / "report.html").read_text(encoding="utf-8")


def test_it_cautions_when_too_few_effective_stimuli_per_speaker_remain():
    sparse = analysed(simulate(40, 8, 0.5, 0.6, 0.3, 0.3, seed=3, per_participant=4, allocation="skewed"))
    assert any("effective stimuli" in note and "read it as descriptive" in note for note in sparse.notes)
    plenty = analysed(simulate(40, 24, 0.5, 0.6, 0.3, 0.3, seed=3))
    assert not any("effective stimuli" in note for note in plenty.notes)


def test_the_new_exclusions_are_reported_with_counts_and_relaxed_in_the_sensitivity_analysis(tmp_path, capsys):
    simulate_main(["--participants", "40", "--stimuli-per-task", "8", "--turing-rate", "0.5", "--match-rate", "0.6",
                   "--dropout", "0.2", "--unfetched", "0.1", "--stalled", "0.2", "--hidden", "0.2", "--seed", "3",
                   "--out", str(tmp_path / "responses.csv")])
    header = (tmp_path / "responses.csv").read_text().splitlines()[0]
    assert header == ",".join(RESPONSE_COLUMNS)  # the simulation writes every column the server exports
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "o"), "--max-stall-ms", "3000",
                 "--max-hidden-ms", "5000"]) == 0
    results = strict_json(tmp_path / "o" / "results.json")
    e = results["exclusions"]
    assert e["incomplete_participants"] > 0 and e["unfetched"] > 0 and e["stalled"] > 0 and e["hidden"] > 0
    text = (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert f"- participants who never finished: {e['incomplete_participants']} ({e['incomplete_responses']} " \
        "responses; completion participants.csv not given: inferred from the responses" in text
    assert f"- trials whose clip was never fetched: {e['unfetched']}" in text
    assert f"- trials stalled longer than 3000 ms: {e['stalled']}" in text
    assert f"- trials out of sight while the clip played longer than 5000 ms: {e['hidden']}" in text
    assert f"- excluded, never finished: {e['incomplete_participants']}" in text
    relaxed = {s["task"]: s["n_responses"] for s in results["sensitivity"]}
    main_rates = {r["task"]: r["n_responses"] for r in results["rates"] if r["speaker"] is None}
    assert sum(relaxed.values()) == sum(main_rates.values()) + e["incomplete_responses"] + e["unfetched"] + \
        e["interrupted"] + e["stalled"] + e["hidden"] + e["failed_participant_responses"]
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "k"), "--keep-unfetched",
                 "--include-incomplete", "--max-hidden-ms", "none"]) == 0
    kept = strict_json(tmp_path / "k" / "results.json")["exclusions"]
    assert kept["unfetched"] == kept["incomplete_participants"] == kept["stalled"] == 0
    assert kept["kept"] == e["kept"] + e["incomplete_responses"] + e["unfetched"] + e["stalled"] + e["hidden"]
    text = (tmp_path / "k" / "report.md").read_text(encoding="utf-8")
    assert "- trials whose clip was never fetched: kept (--keep-unfetched)" in text
    assert "completion not applied (--include-incomplete)" in text and "too long: not applied" in text


def test_an_older_export_says_what_it_could_not_exclude_and_refuses_a_threshold(tmp_path, capsys):
    frame = simulate(30, 6, 0.5, 0.6, seed=2)
    frame.drop(columns=["media_requested_at", "stall_ms", "hidden_ms", "system"]).to_csv(tmp_path / "r.csv",
                                                                                        index=False)
    assert main([str(tmp_path / "r.csv"), "--out", str(tmp_path / "o")]) == 0
    assert "Trials whose clip was never fetched could not be excluded: the export has no media_requested_at" in \
        (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert main([str(tmp_path / "r.csv"), "--out", str(tmp_path / "s"), "--max-stall-ms", "2000"]) == 2
    assert "--max-stall-ms was given, but the responses have no stall_ms values" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_several_systems_get_their_own_tests_comparisons_and_ranking(tmp_path, capsys):
    simulate_main(["--participants", "40", "--stimuli-per-task", "10", "--systems", "A:0.5:0.7", "B:0.2:0.7",
                   "--sd-participant", "0.3", "--sd-stimulus", "0.3", "--seed", "1",
                   "--out", str(tmp_path / "responses.csv")])
    assert main([str(tmp_path / "responses.csv"), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "turing:A:" in out and "match:B:" in out
    results = strict_json(tmp_path / "o" / "results.json")
    assert results["systems"] == ["A", "B"] and set(results["decisions"]) == {"turing:A", "turing:B", "match:A",
                                                                              "match:B"}
    assert all(t["system"] in ("A", "B") for t in results["tests"]) and {r["system"] for r in results["rates"]} \
        == {"A", "B"}
    holm = [t for t in results["tests"] if "pvalue_holm" in t]
    assert len(holm) == 8 and all("(Holm across systems × speakers)" in t["decision"] for t in holm)
    turing, match = ([c for c in results["comparisons"] if c["task"] == task] for task in ("turing", "match"))
    assert turing[0]["significant"] and turing[0]["difference"] > 0.15  # 50 % vs 20 % taken for real
    assert not match[0]["significant"]  # both 70 %
    assert [r["system"] for r in results["ranking"] if r["task"] == "turing"] == ["A", "B"]
    text = (tmp_path / "o" / "report.md").read_text(encoding="utf-8")
    assert "## Comparisons between systems" in text
    gap = 100 * turing[0]["difference"]
    assert f"A is taken for real {gap:.1f} percentage points more often than B (95% CI +" in text
    assert "B is taken for real" not in text
    assert "the data do not show a difference between" in text and "in how often each is matched" in text
    assert turing[0]["ci_low"] > 0 and match[0]["ci_low"] < 0 < match[0]["ci_high"]
    assert [row["system"] for row in results["side_bias"]] == ["all", "all"]  # pooled over the systems
    assert "- task 1 (generated taken for real), all: chose left" in text


def test_one_system_is_named_from_the_export_or_from_task_1(tmp_path):
    frame = simulate(20, 6, 0.5, 0.6, seed=4)
    one = analysed(frame)
    assert one.systems == ("gan",) and not one.comparisons and set(one.decisions) == {"turing", "match"}
    assert all(t.system == "gan" for t in one.tests)
    older = analysed(frame.drop(columns=["system"]).replace({"left": {"gan": "sg"}, "right": {"gan": "sg"}}))
    assert older.systems == ("sg",) and [t.pvalue for t in older.tests] == [t.pvalue for t in one.tests]


def test_ground_truth_tested_as_a_system_in_task_2_only_gets_no_task_1_decision():
    frame = simulate(30, 8, 0.5, 0.6, 0.3, 0.3, seed=5, systems=[("A", 0.4, 0.6), ("ground_truth", 0.4, 0.8)])
    frame = frame[~((frame.system == "ground_truth") & (frame.task == "turing"))].copy()
    frame["trial_index"] = frame.groupby("participant").cumcount().astype(str)
    results = analysed(frame)
    assert set(results.decisions) == {"turing:A", "match:A", "match:ground_truth"}
    assert {r.system for r in results.rates if r.task == "turing"} == {"A"}
    assert [r.system for r in results.ranking if r.task == "match"][0] == "ground_truth"
    assert {s.system for s in results.stimuli["match"]} == {"A", "ground_truth"}
    assert [row.system for row in results.side_bias] == ["all", "all"]  # pooled over the systems


def test_systems_are_pooled_as_all_only_when_asked(tmp_path):
    import pytest

    from analysis.data import AnalysisError

    frame = simulate(30, 8, 0.5, 0.6, seed=6, systems=[("A", 0.5, 0.7), ("B", 0.2, 0.6)])
    separate = analysed(frame)
    assert {r.system for r in separate.rates} == {"A", "B"} and "turing:all" not in separate.decisions
    pooled = analysed(frame, pool_systems=True)
    overall = {r.task: r for r in pooled.rates if r.system == "all" and r.speaker is None}
    for task in ("turing", "match"):
        by_system = [r for r in pooled.rates if r.task == task and r.speaker is None and r.system != "all"]
        assert overall[task].n_responses == sum(r.n_responses for r in by_system)
        assert min(r.rate for r in by_system) <= overall[task].rate <= max(r.rate for r in by_system)
    assert {"turing:all", "match:all"} <= set(pooled.decisions)
    holm = [t for t in pooled.tests if isinstance(t, HeadlineTest) and t.pvalue_holm is not None]
    assert {t.system for t in holm} == {"A", "B"}  # the pooled rows are no part of the systems' Holm family
    assert pooled.comparisons == separate.comparisons
    frame.to_csv(tmp_path / "r.csv", index=False)
    assert main([str(tmp_path / "r.csv"), "--out", str(tmp_path / "o"), "--pool-systems"]) == 0
    results = strict_json(tmp_path / "o" / "results.json")
    assert "all" in {r["system"] for r in results["rates"]} and "turing:all" in results["decisions"]
    with pytest.raises(AnalysisError, match="a system is named 'all', the name results.json gives rows pooled"):
        analysed(frame.replace({"system": {"B": "all"}}))


def test_the_decision_follows_the_tasks_registry_fields_not_its_name(monkeypatch):
    from dataclasses import replace

    from analysis import results as module
    from stimuli.tasks import MATCH, TURING

    as_equivalence = replace(MATCH, equivalence=True, verdicts=TURING.verdicts)
    monkeypatch.setattr(module, "TESTED", (TURING, as_equivalence))
    decided = analysed(simulate(30, 8, 0.5, 0.6, seed=2))
    assert decided.decisions["match"].decided_by.endswith("and TOST")
    assert decided.decisions["match"].outcome in {v.outcome for v in TURING.verdicts}
    assert any(t.task == "match" and t.method.startswith("TOST") for t in decided.tests)


def test_a_system_that_cannot_be_tested_is_left_out_and_the_others_are_still_compared():
    from analysis.simulate import responses

    frame = responses(30, 8, 0.5, 0.6, 0.3, 0.3, seed=9,
                      systems=[("A", 0.5, 0.7), ("B", 0.4, 0.7), ("C", 0.2, 0.7)])
    turing_b = (frame.system == "B") & (frame.task == "turing")
    # Everyone took B's generated motion for real: its rate has no variance to test with.
    frame.loc[turing_b, "chosen_side"] = frame.loc[turing_b, "target_side"].map({"left": "right", "right": "left"})
    frame.loc[turing_b, "chose_target"] = False
    results = analysed(frame)
    pairs = {(c.first, c.second) for c in results.comparisons if c.task == "turing"}
    assert pairs == {("A", "C")}
    assert [r.system for r in results.ranking if r.task == "turing"] == ["A", "C"]
    assert any("system B is not tested (see its decision), so it is left out of the comparisons" in s
               for s in results.left_out)
    assert results.decisions["turing:B"].outcome == "not tested"


def test_a_system_with_too_few_stimuli_is_not_tested_and_counts_in_no_family():
    from analysis.report import render
    from analysis.results import analyse
    from analysis.simulate import responses
    from tests.analysis.test_simulation import _with_tiny_system

    frame = responses(40, 16, 0.5, 0.6, 0.4, 0.4, seed=3, match_stimuli=8, training=0, attention=0,
                      systems=[("A", 0.5, 0.6), ("B", 0.4, 0.6)])
    results = analyse(_with_tiny_system(frame, 3), mixed_models=False)
    tiny = results.decisions["turing:C"]
    assert tiny.outcome == "not tested" and "only 4.0 effective stimuli" in tiny.sentences[0]
    assert results.decisions["turing:A"].family.startswith("task 1 (generated taken for real): the 2 tested "
                                                            "systems' (A, B)")
    assert {(c.first, c.second) for c in results.comparisons if c.task == "turing"} <= {("A", "B"), ("B", "A")}
    assert "C" not in {r.system for r in results.ranking}
    holm = {t.system for t in results.tests if isinstance(t, HeadlineTest) and t.pvalue_holm is not None}
    assert holm == {"A", "B"}
    plan = render(results)["report.md"].decode()
    assert "task 1 (generated taken for real): the 1 pair of the tested systems (A, B)" in plan
