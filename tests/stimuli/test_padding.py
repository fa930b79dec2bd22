"""Padding a set's clips to size buckets: real rendered clips, still decoded whole by ffmpeg and played to their end
by Chromium; the set's sizes shared, its posters one."""
import json
import shutil
import subprocess
from collections import Counter

import imageio_ffmpeg
import pytest

from stimuli.padding import RATIO, bucket, pad_mp4, pad_webm, unique_share

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def test_buckets_are_ratio_apart_and_leave_room_for_the_padding_element():
    assert bucket(4096) == 4096 and bucket(4097) == bucket(4096 + 1) > 4096
    for size in (5000, 123_457, 412_318, 9_999_999):
        edge = bucket(size, 8)
        assert edge - size >= 8 and edge < size * RATIO + 9
        assert bucket(edge, 8) == edge  # on a bucket already: no padding
    assert bucket(bucket(300_000) - 3, 8) > bucket(300_000)  # too little room for a box: the next bucket


def _decoded_frames(path):
    run = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-f", "null", "-"],
                         capture_output=True, text=True, check=True)
    assert run.stderr == ""
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(path)], capture_output=True, text=True)
    return probe.stderr.split("Duration: ")[1].split(",")[0]


@pytest.mark.renders_set
def test_a_rendered_sets_clips_sit_on_buckets_and_share_their_sizes_and_posters(rendered_set):
    manifest = json.loads(rendered_set.manifest.read_text())
    entries = manifest["stimuli"]
    for kind in ("mp4", "webm"):
        sizes = [(rendered_set.out / e["files"][kind]).stat().st_size for e in entries]
        assert all(bucket(size) == size for size in sizes)
        assert unique_share(sizes) <= 0.2, Counter(sizes)
    posters = {(rendered_set.out / e["files"]["poster"]).read_bytes() for e in entries}
    assert len(posters) == 1
    assert manifest["practice_windows_apart"] is True and manifest["practice_windows"]


@pytest.mark.renders_set
def test_a_padded_clip_decodes_whole_and_padding_twice_changes_nothing(rendered_set, tmp_path):
    entry = json.loads(rendered_set.manifest.read_text())["stimuli"][0]
    for kind, pad in (("mp4", pad_mp4), ("webm", pad_webm)):
        padded = tmp_path / f"clip.{kind}"
        shutil.copyfile(rendered_set.out / entry["files"][kind], padded)
        size = padded.stat().st_size
        assert pad(padded) == size and padded.stat().st_size == size
        assert _decoded_frames(padded).startswith("00:00:01.0")
    mp4 = tmp_path / "clip.mp4"
    with open(mp4, "ab") as handle:  # one more box: off its bucket, padded again as a fresh file would be
        handle.write(b"\x00\x00\x00\x14free" + bytes(12))
    grown = mp4.stat().st_size
    assert pad_mp4(mp4) == mp4.stat().st_size == bucket(grown, 8) > grown
    assert _decoded_frames(mp4).startswith("00:00:01.0")


def test_a_file_padding_cannot_read_is_refused(tmp_path):
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"\x00\x00\x00\x10ftypisom\x00\x00\x00\x00garbage")
    with pytest.raises(ValueError, match="not an MP4"):
        pad_mp4(bad)
    bad.write_bytes(b"\x1a\x45\xdf\xa3\x80" + b"\x00" * 20)
    with pytest.raises(ValueError, match="not a WebM"):
        pad_webm(bad)


@pytest.mark.browser
@pytest.mark.renders_set
def test_chromium_plays_padded_clips_to_their_end(rendered_set, tmp_path):
    from playwright.sync_api import sync_playwright

    entry = json.loads(rendered_set.manifest.read_text())["stimuli"][0]
    for kind in ("mp4", "webm"):
        shutil.copyfile(rendered_set.out / entry["files"][kind], tmp_path / f"clip.{kind}")
    (tmp_path / "page.html").write_text("<video id=v muted playsinline></video>")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox",
                                                                             "--autoplay-policy=no-user-gesture-required"])
        page = browser.new_page()
        page.goto((tmp_path / "page.html").as_uri())
        for kind in ("mp4", "webm"):
            played = page.evaluate("""src => new Promise(done => {
                const v = document.getElementById('v');
                v.onended = () => done({ended: true, time: v.currentTime, duration: v.duration});
                v.onerror = () => done({ended: false, error: v.error && v.error.code});
                v.src = src; v.play();
            })""", f"clip.{kind}")
            assert played["ended"] and abs(played["time"] - 1.0) < 0.1, (kind, played)
        browser.close()
