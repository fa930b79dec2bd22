"""Encoding: raw frames piped into one ffmpeg that writes the H.264/AAC MP4 and the VP9/Opus WebM.

ffmpeg is imageio-ffmpeg's bundled binary, so nothing else needs installing. Both
files come from the same decoded frames in one process. Container metadata is
stripped (``-map_metadata -1``, bit-exact muxing), so a file says nothing about what
it shows.
"""
import queue
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import IO, cast

import imageio_ffmpeg
import numpy as np


@dataclass(frozen=True)
class EncodeSettings:
    """One thread per encoder: the renderer needs the other core, and a set runs a worker per core.

    The CRFs keep the hands (where the study's detail is) at ~37 dB PSNR against the lossless frame, up from
    ~35 at CRF 23 / 34, for ~290-310 kb/s and no more CPU; a slower preset bought the same for more CPU
    (bench/encoding.py).
    """

    h264_crf: int = 18
    h264_preset: str = "veryfast"
    vp9_crf: int = 27
    vp9_speed: int = 8
    h264_threads: int = 1
    vp9_threads: int = 1
    aac_bitrate: str = "128k"
    opus_bitrate: str = "96k"
    pixel_format: str = "yuv420p"  # what every browser's H.264 decoder plays (bench/encoding.py)


FRAMES_QUEUED = 4  # frames (1.4 MB each at 1000x360) waiting for the pipe at most


class EncodeError(RuntimeError):
    pass


class ClipEncoder:
    """Feed bottom-up RGBA frames with ``write``; ``close`` waits for ffmpeg and checks it."""

    def __init__(self, width: int, height: int, fps: int, seconds: float, mp4: str | Path,
                 webm: str | Path | None = None, audio: tuple[str | Path, float] | None = None,
                 settings: EncodeSettings = EncodeSettings()) -> None:
        """audio : (path, start_s) or None for a clip without sound."""
        command = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-y", "-hide_banner", "-loglevel", "error",
                   "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-r", str(fps), "-i", "pipe:0"]
        if audio is not None:
            path, start = audio
            command += ["-ss", f"{start:.6f}", "-i", str(path)]
        outputs = 2 if webm is not None else 1
        # One filter graph flips and converts each frame once, then feeds both encoders.
        graph = f"[0:v]vflip,format={settings.pixel_format}" + (",split=2[v0][v1]" if outputs == 2 else "[v0]")
        command += ["-filter_complex", graph]
        common = ["-map_metadata", "-1", "-map_chapters", "-1", "-fflags", "+bitexact",
                  "-flags:v", "+bitexact", "-flags:a", "+bitexact", "-t", f"{seconds:.6f}"]
        sound = ["-map", "1:a", "-af", "apad"] if audio else []
        command += ["-map", "[v0]"] + sound + common + [
            "-c:v", "libx264", "-preset", settings.h264_preset, "-crf", str(settings.h264_crf),
            "-threads", str(settings.h264_threads),
            "-movflags", "+faststart"]
        command += ["-c:a", "aac", "-b:a", settings.aac_bitrate] if audio else []
        command += ["-f", "mp4", str(mp4)]
        if webm is not None:
            command += ["-map", "[v1]"] + sound + common + [
                "-c:v", "libvpx-vp9", "-crf", str(settings.vp9_crf), "-b:v", "0",
                "-deadline", "realtime", "-cpu-used", str(settings.vp9_speed), "-row-mt", "1",
                "-threads", str(settings.vp9_threads)]
            command += ["-c:a", "libopus", "-b:a", settings.opus_bitrate] if audio else []
            command += ["-f", "webm", str(webm)]
        self.command = command
        self._process = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        self._stdin = cast(IO[bytes], self._process.stdin)  # both are pipes (PIPE above), never None
        self._stderr = cast(IO[bytes], self._process.stderr)
        # Frames go into the pipe from a thread of their own, so the renderer never waits on ffmpeg reading
        # them (it does so in 64-KB gulps, each a switch between the processes).
        self._frames: queue.Queue[bytes | None] = queue.Queue(maxsize=FRAMES_QUEUED)
        self._broken = False
        self._writer = threading.Thread(target=self._write_frames, name="ffmpeg-stdin", daemon=True)
        self._writer.start()

    def write(self, bottom_up_rgba: np.ndarray) -> None:
        """bottom_up_rgba : (height, width, 4) uint8, the first row at the bottom of the picture (OpenGL's order);
        copied, so the caller may reuse it at once."""
        if self._broken:
            self._fail()
        self._frames.put(bottom_up_rgba.tobytes())

    def close(self) -> None:
        self._stop_writer()
        if self._broken:
            self._fail()
        self._stdin.close()
        error = self._stderr.read()
        if self._process.wait() != 0:
            self._fail(error)

    def abort(self) -> None:
        if self._process.poll() is None:
            self._process.kill()
        self._process.wait()
        self._stop_writer()

    def _write_frames(self) -> None:
        while (frame := self._frames.get()) is not None:
            if not self._broken:
                try:
                    self._stdin.write(frame)
                except (BrokenPipeError, ValueError):  # ffmpeg gone, or its pipe closed by abort
                    self._broken = True

    def _stop_writer(self) -> None:
        if self._writer.is_alive():
            self._frames.put(None)
            self._writer.join()

    def _fail(self, error: bytes | None = None) -> None:
        self.abort()
        if error is None:
            error = self._stderr.read()
        raise EncodeError(f"ffmpeg failed: {error.decode(errors='replace').strip()[-2000:]}")
