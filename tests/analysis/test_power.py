import pytest

from analysis.power import formula, main, simulated, stimuli_needed


@pytest.mark.montecarlo
def test_the_formula_agrees_with_simulation_for_the_headline_test():
    for rate in (0.5, 0.6):
        by_formula = formula(100, 20, 0.4, 0.4, rate)
        by_simulation = simulated(100, 20, 0.4, 0.4, rate, simulations=120)
        assert abs(by_formula.headline - by_simulation.headline) < 0.1


def test_more_stimuli_give_more_power_and_the_notes_counts_come_out():
    assert formula(100, 40, 0.4, 0.4, 0.6).headline > formula(100, 10, 0.4, 0.4, 0.6).headline
    # The notes: about 13 stimuli for 80% TOST power at a margin of 0.10 (100 participants, σs = 0.4).
    assert 10 <= stimuli_needed(100, 0.4, 0.4, 0.5, margin=0.10, which="equivalence") <= 16


@pytest.mark.montecarlo
def test_the_command_prints_both_powers_and_the_stimuli_needed(capsys):
    main(["--participants", "100", "--stimuli", "10", "--sd-participant", "0.4", "--sd-stimulus", "0.4",
          "--rate", "0.65", "--simulations", "20", "--compare-rate", "0.5", "--systems", "3"])
    out = capsys.readouterr().out
    assert "headline test" in out and "equivalence test" in out and "checked by 20 simulated studies" in out
    assert "stimuli needed for 80% power" in out
    assert "pairwise comparison, 0.65 vs 0.5: power" in out and "Holm's first step for 3 systems (α / 3)" in out
    assert "checked by 20 simulated two-system studies" in out


@pytest.mark.montecarlo
def test_the_equivalence_formula_counts_the_estimated_se_and_agrees_with_simulation():
    # Treating the SE as known gives 0.069 at the paper's setting, against about 0.16 by simulation.
    by_formula = formula(100, 20, 0.4, 0.4, 0.5, margin=0.05)
    by_simulation = simulated(100, 20, 0.4, 0.4, 0.5, margin=0.05, simulations=150)
    assert 0.12 < by_formula.equivalence < 0.25
    assert abs(by_formula.equivalence - by_simulation.equivalence) < 0.1


def test_the_commands_return_their_exit_status(tmp_path):
    from analysis.simulate import main as simulate_main

    assert simulate_main(["--participants", "5", "--stimuli-per-task", "4", "--turing-rate", "0.5", "--match-rate",
                          "0.6", "--out", str(tmp_path / "r.csv")]) == 0
    assert main(["--participants", "20", "--stimuli", "6", "--sd-participant", "0.4", "--sd-stimulus", "0.4",
                 "--rate", "0.6", "--simulations", "0"]) == 0


@pytest.mark.montecarlo
def test_the_pairwise_power_agrees_with_simulation():
    from analysis.power import pairwise, pairwise_simulated

    by_formula, _, df = pairwise(40, 10, 0.4, 0.5, 0.32)
    by_simulation = pairwise_simulated(40, 10, 0.4, 0.4, 0.5, 0.32, simulations=30)
    assert df == 9 and abs(by_formula - by_simulation) < 0.2 and 0.3 < by_formula < 0.95
    assert abs(pairwise(40, 10, 0.4, 0.5, 0.5)[0] - 0.05) < 1e-9  # no difference: the test's own level
    assert pairwise(40, 10, 0.4, 0.5, 0.32, alpha=0.05 / 3)[0] < by_formula


def scanned(participants, sd_participant, sd_stimulus, rate, margin=0.05, which="headline", most=2000):
    """The fewest stimuli reaching 80% power, by trying each from 3 up."""
    for stimuli in range(3, most + 1):
        if getattr(formula(participants, stimuli, sd_participant, sd_stimulus, rate, margin), which) >= 0.8:
            return stimuli
    return None


@pytest.mark.parametrize("design, which, most", [
    ((100, 0.4, 0.4, 0.5, 0.10), "equivalence", 2000),
    ((100, 0.4, 0.4, 0.65, 0.05), "headline", 2000),  # the noncentral t gives NaN at 99 stimuli and at 2000
    ((20, 0.4, 0.8, 0.6, 0.05), "headline", 2000), ((30, 0.4, 0.4, 0.5, 0.05), "headline", 30),
    ((10, 0.8, 0.4, 0.5, 0.05), "equivalence", 30), ((100, 0.4, 0.4, 0.6, 0.05), "equivalence", 30),
])
def test_the_search_finds_what_a_scan_of_every_count_finds(design, which, most):
    assert stimuli_needed(*design, which=which, most=most) == scanned(*design, which=which, most=most)
