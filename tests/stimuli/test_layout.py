import numpy as np
import pytest

from stimuli.layout import LayoutError, scan_layout, write_source_csv
from stimuli.readers import read_poses
from stimuli.skeleton import JOINT_NAMES
from stimuli.source import read_source
from tests.conftest import delayed, gt, prediction, speech, truncated_text


def copy(source, target):
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(source.read_bytes())
    return target


def as_npz(source, target):
    """The same motion in the documented .npz format (world frame, every joint)."""
    sequence = read_poses(source)
    target.parent.mkdir(parents=True, exist_ok=True)
    np.savez(target, keypoints=sequence.keypoints, fps=sequence.fps, joint_names=np.array(JOINT_NAMES))
    return target


def make_layout(root, fragments=("1845", "3821"), speaker="gruber"):
    """DIR/ground_truth/SPEAKER/F.txt, DIR/gan/SPEAKER/F.txt, DIR/gan_npz/SPEAKER/F.npz, DIR/audio/SPEAKER/F.wav."""
    folder = f"{speaker}/" if speaker else ""
    for fragment in fragments:
        copy(gt(fragment), root / f"ground_truth/{folder}{fragment}.txt")
        copy(prediction(fragment), root / f"gan/{folder}{fragment}.txt")
        as_npz(prediction(fragment), root / f"gan_npz/{folder}{fragment}.npz")
        copy(speech(fragment), root / f"audio/{folder}{fragment}.wav")
    return root


def messages(layout, fatal):
    return [p.message for p in layout.problems if p.fatal == fatal]


def test_it_finds_speakers_systems_and_fragments_by_stem(tmp_path):
    layout = scan_layout(make_layout(tmp_path / "study"))
    assert layout.problems == ()
    assert layout.speakers == ["gruber"] and layout.systems == ["gan", "gan_npz"]
    assert layout.fragments == [("gruber", "1845"), ("gruber", "3821")]
    assert [(r.fragment, r.condition, r.poses.name, r.audio.name) for r in layout.rows[:3]] == [
        ("1845", "ground_truth", "1845.txt", "1845.wav"), ("1845", "gan", "1845.txt", "1845.wav"),
        ("1845", "gan_npz", "1845.npz", "1845.wav")]


def test_the_manifest_it_writes_reads_back_with_paths_relative_to_it(tmp_path):
    layout = scan_layout(make_layout(tmp_path / "study"))
    out = write_source_csv(layout, tmp_path / "elsewhere" / "source.csv")
    assert out.read_text().splitlines()[:2] == [
        "speaker,fragment,condition,poses,audio",
        "gruber,1845,ground_truth,../study/ground_truth/gruber/1845.txt,../study/audio/gruber/1845.wav"]
    source = read_source(out, seconds=12.0)
    assert source.systems == ["gan", "gan_npz"] and len(source.rows) == 6
    npz = source.fragments[("gruber", "3821")].motions["gan_npz"]
    assert npz.resolve() == tmp_path / "study/gan_npz/gruber/3821.npz"
    assert [p.name for p in out.parent.iterdir()] == ["source.csv"]


def test_a_flat_layout_takes_the_speaker_option_and_audio_beside_the_ground_truth(tmp_path):
    root = tmp_path / "study"
    for fragment in ("1845", "3838"):
        copy(gt(fragment), root / f"ground_truth/{fragment}.txt")
        copy(speech(fragment), root / f"ground_truth/{fragment}.wav")
        copy(prediction(fragment), root / f"gan/{fragment}.txt")
    layout = scan_layout(root, speaker="jonathan")
    assert layout.problems == ()
    assert {(r.speaker, r.condition, r.audio.parent.name) for r in layout.rows} == {
        ("jonathan", "ground_truth", "ground_truth"), ("jonathan", "gan", "ground_truth")}
    assert scan_layout(root).errors[0].message.startswith("ground_truth/ has no speaker folders; give --speaker")


def test_a_delayed_system_keeps_the_length_and_lags_by_the_delay(tmp_path):
    late = read_poses(delayed(prediction("1845"), tmp_path / "late.txt"))
    original = read_poses(prediction("1845"))
    assert late.frame_count == original.frame_count
    np.testing.assert_array_equal(late.keypoints[15:], original.keypoints[:-15])
    np.testing.assert_array_equal(late.keypoints[:15], original.keypoints[[0] * 15])


def test_incomplete_fragments_and_stray_files_are_warnings(tmp_path):
    root = make_layout(tmp_path / "study", fragments=("1845", "3821", "3838"))
    (root / "gan_npz/gruber/3838.npz").unlink()
    (root / "audio/gruber/3821.wav").unlink()
    copy(prediction("3838"), root / "gan/gruber/9999.txt")
    (root / "gan/gruber/notes.md").write_text("how we trained it")
    layout = scan_layout(root)
    assert messages(layout, fatal=True) == []
    assert messages(layout, fatal=False) == [
        "gan/gruber/notes.md: not a .txt or .npz or .bvh file (ignored)",
        "gan/gruber/9999.txt: no ground truth for fragment '9999' (ignored)",
        "ground_truth/gruber/3821.txt: no audio 3821.wav for it; fragment left out (give --silent for silent clips)",
        "fragment '3838' of speaker 'gruber': no motion from gan_npz; left out for every system"]
    assert layout.fragments == [("gruber", "1845")]
    assert scan_layout(root, silent=True).fragments == [("gruber", "1845"), ("gruber", "3821")]


def test_a_speaker_without_a_folder_in_one_system_is_missing_there(tmp_path):
    root = make_layout(tmp_path / "study", fragments=("1845",))
    for fragment in ("1845", "3821"):
        copy(gt(fragment), root / f"ground_truth/other/{fragment}.txt")
        copy(prediction(fragment), root / f"gan/other/{fragment}.txt")
        copy(speech(fragment), root / f"audio/other/{fragment}.wav")
    layout = scan_layout(root)
    assert messages(layout, fatal=False) == [
        "fragment '1845' of speaker 'other': no motion from gan_npz; left out for every system",
        "fragment '3821' of speaker 'other': no motion from gan_npz; left out for every system"]
    assert layout.speakers == ["gruber"]


@pytest.mark.parametrize("change, message", [
    (lambda root: truncated_text(root / "gan/gruber/1845.txt", gt("1845"), 100),
     "audio/gruber/1845.wav: lasts 16.95 s but gan/gruber/1845.txt 6.67 s (more than 0.5 s apart)"),
    (lambda root: copy(speech("3838"), root / "audio/gruber/1845.wav"),
     "audio/gruber/1845.wav: lasts 18.97 s but ground_truth/gruber/1845.txt 16.93 s, gan/gruber/1845.txt 16.93 s, "
     "gan_npz/gruber/1845.npz 16.93 s (more than 0.5 s apart)"),
    (lambda root: (root / "gan/gruber/3821.txt").write_text("1 2 3\n"),
     "gan/gruber/3821.txt, line 1: expected 147 values, found 3"),
    (lambda root: copy(gt("1845"), root / "gan_npz/gruber/1845.bvh"),
     "gan_npz/gruber/1845.bvh and 1845.npz: two files for fragment '1845'"),
    (lambda root: (root / "gan").rename(root / "still"),
     "still/: 'still' names the still avatar of attention checks; rename the system"),
    (lambda root: copy(speech("1845"), root / "ground_truth/gruber/1845.wav"),
     "ground_truth/ and audio/ both hold WAV files; keep the speech in one of them"),
])
def test_each_fatal_problem_is_one_error(tmp_path, change, message):
    root = make_layout(tmp_path / "study")
    change(root)
    layout = scan_layout(root)
    assert messages(layout, fatal=True) == [message]
    assert layout.rows == ()
    with pytest.raises(LayoutError, match="apart|values|two files|still|WAV"):
        write_source_csv(layout, tmp_path / "source.csv")
    assert not (tmp_path / "source.csv").exists()


def test_it_needs_ground_truth_and_a_system(tmp_path):
    root = make_layout(tmp_path / "study")
    assert [p.message for p in scan_layout(root, speaker="gruber").errors] == [
        "ground_truth/ has one folder per speaker, so --speaker must not be given"]
    for system in ("gan", "gan_npz"):
        for path in sorted((root / system).rglob("*"), reverse=True):
            path.rmdir() if path.is_dir() else path.unlink()
        (root / system).rmdir()
    assert [p.message for p in scan_layout(root).errors] == [f"{root}: no system folder beside ground_truth/ "
                                                             "(one folder per system)"]
    assert [p.message for p in scan_layout(root / "audio").errors] == [f"{root / 'audio'}: no ground_truth/ folder"]
    assert [p.message for p in scan_layout(tmp_path / "nowhere").errors] == [f"{tmp_path / 'nowhere'}: not a folder"]


def test_without_audio_the_motions_are_held_to_the_ground_truths_length(tmp_path):
    root = tmp_path / "study"
    copy(gt("1845"), root / "ground_truth/1845.txt")
    (root / "gan").mkdir()
    truncated_text(root / "gan/1845.txt", prediction("1845"), 240)
    copy(gt("3821"), root / "ground_truth/3821.txt")
    copy(prediction("3821"), root / "gan/3821.txt")
    assert scan_layout(root, speaker="s").warnings[0].message == (
        "ground_truth/1845.txt: no audio 1845.wav for it; fragment left out (give --silent for silent clips)")
    assert [p.message for p in scan_layout(root, speaker="s", silent=True).problems] == [
        "ground_truth/1845.txt: lasts 16.93 s but gan/1845.txt 16.00 s (more than 0.5 s apart)"]


def test_an_unreadable_wav_is_an_error_naming_it(tmp_path):
    root = make_layout(tmp_path / "study")
    (root / "audio/gruber/3821.wav").write_bytes(b"RIFF0000WAVEjunk")
    [error] = scan_layout(root).errors
    assert error.message.startswith("audio/gruber/3821.wav: not a readable PCM WAV file (")
