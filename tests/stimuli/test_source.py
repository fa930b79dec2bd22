import pytest

from stimuli.errors import InputError
from stimuli.source import read_source
from tests.conftest import gt, prediction, source_rows, speech, truncated_text, write_source, write_wav


def test_it_reads_fragments_systems_and_speakers(tmp_path):
    source = read_source(write_source(tmp_path / "s.csv", source_rows()), seconds=12.0)
    assert source.speakers == ["gruber"] and source.systems == ["gan"]
    fragment = source.fragments[("gruber", "3838")]
    assert set(fragment.motions) == {"ground_truth", "gan"}
    assert fragment.duration_s == pytest.approx(284 / 15)


def test_paths_are_relative_to_the_csv(tmp_path):
    (tmp_path / "data").mkdir()
    poses = tmp_path / "data" / "gt.txt"
    poses.write_bytes(gt().read_bytes())
    audio = tmp_path / "data" / "a.wav"
    audio.write_bytes(speech().read_bytes())
    source = read_source(write_source(tmp_path / "s.csv", [["s", "f", "ground_truth", "data/gt.txt", "data/a.wav"]]),
                         seconds=12.0)
    assert source.rows[0].poses == poses


@pytest.mark.parametrize("rows, message", [
    ([["gruber", "1845", "gan", prediction(), ""]], r"s.csv, line 2: empty audio \(give --silent"),
    ([["gruber", "1845", "gan", "nowhere.txt", speech()]], r"nowhere.txt: pose file not found"),
    ([["gruber", "1845", "gan", prediction(), "nowhere.wav"]], r"nowhere.wav: audio file not found"),
    ([["gruber", "", "gan", prediction(), speech()]], r"line 2: empty fragment"),
    (source_rows(["1845"]) + source_rows(["1845"])[:1], r"line 4: repeats speaker 'gruber', fragment '1845', "
                                                         r"condition 'ground_truth' of line 2"),
    ([["gruber", "1845", "gan", prediction(), speech("3838")]], r"3838.wav: audio lasts 18.97 s but the motion "
                                                                 r"prediction_interval_1845.txt lasts 16.93 s"),
])
def test_it_rejects_bad_rows_with_one_message(tmp_path, rows, message):
    with pytest.raises(InputError, match=message):
        read_source(write_source(tmp_path / "s.csv", rows), seconds=12.0)


def test_it_refuses_motion_shorter_than_one_clip(tmp_path):
    short = truncated_text(tmp_path / "short.txt", gt(), 150)
    message = r"short.txt: has 10.00 s of motion \(150 frames at 15 fps\), fewer than one 12-s clip"
    with pytest.raises(InputError, match=message):
        read_source(write_source(tmp_path / "s.csv", [["g", "1", "gan", short, write_wav(tmp_path / "a.wav", 10)]]),
                    seconds=12.0)


def test_silent_allows_rows_without_audio(tmp_path):
    rows = source_rows(["1845"]) + [["other", "9", "gan", prediction("3821"), ""]]
    source = read_source(write_source(tmp_path / "s.csv", rows), seconds=12.0, silent=True)
    assert source.fragments[("other", "9")].audio is None
    assert source.fragments[("gruber", "1845")].audio == speech()


def test_it_names_missing_columns(tmp_path):
    (tmp_path / "s.csv").write_text("speaker,fragment,poses\n")
    with pytest.raises(InputError, match=r"line 1: missing column\(s\) condition, audio"):
        read_source(tmp_path / "s.csv", seconds=12.0)


def test_it_rejects_an_unreadable_wav(tmp_path):
    (tmp_path / "a.wav").write_bytes(b"RIFF0000WAVEjunk")
    with pytest.raises(InputError, match="not a readable PCM WAV file"):
        read_source(write_source(tmp_path / "s.csv", [["g", "1", "gan", prediction(), tmp_path / "a.wav"]]), 12.0)
