import subprocess

import imageio_ffmpeg
import pytest

from loadtest import mp4


def test_it_reads_a_real_clips_duration_from_its_header(tmp_path):
    clip = tmp_path / "clip.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-f", "lavfi", "-i",
                    "color=size=64x64:duration=1.5:rate=30", "-c:v", "libx264", "-pix_fmt", "yuv420p",
                    "-movflags", "+faststart", str(clip)], check=True)
    assert mp4.duration_s(clip.read_bytes()) == pytest.approx(1.5, abs=0.05)


def test_bytes_without_a_movie_header_are_refused():
    with pytest.raises(ValueError, match="no MP4 movie header"):
        mp4.duration_s(b"\x00" * 64)
