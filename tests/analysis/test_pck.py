import numpy as np

from analysis.pck import main, pck
from stimuli.readers import read_poses
from tests.conftest import gt, prediction, source_rows, write_source


def test_pck_of_the_ground_truth_with_itself_is_one():
    truth = read_poses(gt()).keypoints
    assert pck(truth, truth)[0] == 1.0


def test_pck_of_the_papers_predictions_is_between_zero_and_one():
    value, frames = pck(read_poses(gt()).keypoints, read_poses(prediction()).keypoints)
    assert 0.05 < value < 0.6 and frames == 254


def test_a_shift_beyond_the_threshold_counts_as_wrong():
    truth = read_poses(gt()).keypoints
    shifted = truth + np.array([1.0, 0.0, 0.0])
    assert pck(truth, shifted)[0] == 0.0


def test_the_command_prints_pck_per_speaker_and_system(tmp_path, capsys):
    source = write_source(tmp_path / "s.csv", source_rows())
    assert main([str(source)]) == 0
    out = capsys.readouterr().out
    assert "gruber" in out and "gan" in out and "780 frames" in out
