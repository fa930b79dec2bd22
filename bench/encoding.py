"""How well each encoding keeps the hands: PSNR on the hand regions and over the frame, bytes and CPU.

Renders one side-by-side clip of the real data (ground truth against prediction, fragment 1845
from 2 s, the first SECONDS of it) once, keeps its lossless frames, then encodes them with each
setting compared (the current default first) through the renderer's own ``ClipEncoder`` (video
only: the sound is the same in every file) and decodes them again. The hand regions are the boxes
around each avatar's projected hand vertices in each frame, grown by 4 pixels. PSNR over RGB
against the lossless frame; CPU is ffmpeg's user + system seconds; kb/s of the video stream.
Run: .venv/bin/python bench/encoding.py [--seconds S] [DATA_DIR]
"""
import argparse
import dataclasses
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree, whichever checkout the virtualenv was installed from

from stimuli.clip import ClipSpec, Excerpt, RenderSettings, pose_for  # noqa: E402
from stimuli.encode import ClipEncoder, EncodeSettings  # noqa: E402
from stimuli.scene import Stage, top_down_rgb  # noqa: E402

DEFAULT = EncodeSettings()
BEFORE = dataclasses.replace(DEFAULT, h264_crf=23, vp9_crf=34)  # the settings until this bench
MP4 = {
    "H.264 CRF 23 veryfast 4:2:0 (before)": BEFORE,
    "H.264 CRF 20 veryfast 4:2:0": dataclasses.replace(BEFORE, h264_crf=20),
    "H.264 CRF 18 veryfast 4:2:0": dataclasses.replace(BEFORE, h264_crf=18),
    "H.264 CRF 23 medium 4:2:0": dataclasses.replace(BEFORE, h264_preset="medium"),
    "H.264 CRF 20 medium 4:2:0": dataclasses.replace(BEFORE, h264_crf=20, h264_preset="medium"),
    "H.264 CRF 20 slow 4:2:0": dataclasses.replace(BEFORE, h264_crf=20, h264_preset="slow"),
    "H.264 CRF 23 veryfast 4:4:4": dataclasses.replace(BEFORE, pixel_format="yuv444p"),
    "H.264 CRF 20 veryfast 4:4:4": dataclasses.replace(BEFORE, h264_crf=20, pixel_format="yuv444p"),
    f"H.264 CRF {DEFAULT.h264_crf} {DEFAULT.h264_preset} (default)": DEFAULT,
}
WEBM = {
    "VP9 CRF 34 speed 8 4:2:0 (before)": BEFORE,
    "VP9 CRF 30 speed 8 4:2:0": dataclasses.replace(BEFORE, vp9_crf=30),
    f"VP9 CRF {DEFAULT.vp9_crf} speed {DEFAULT.vp9_speed} (default)": DEFAULT,
}


def render(data, seconds):
    """(frames (N, H, W, 3) uint8 top-down, hand boxes (N, H, W) bool, fps) of the clip, rendered once."""
    settings = RenderSettings(seconds=seconds)
    clip = data / "gruber"
    spec = ClipSpec(Excerpt(str(clip / "gt_interval_1845.txt"), 2.0),
                    Excerpt(str(clip / "prediction_interval_1845.txt"), 2.0), None)
    poses = (pose_for(spec.left, settings), pose_for(spec.right, settings))
    stage = Stage(settings.framing)
    framing, body = stage.framing, stage.body
    frames, hands = [], []
    for frame in range(settings.frame_count):
        frames.append(top_down_rgb(stage.render(poses, frame)))
        mask = np.zeros((framing.height, framing.width), bool)
        for pose, offset in zip(poses, framing.offsets):
            points = framing.project(body.pose(pose, frame, offset, body.hand_rows)[0].astype(float))
            for half in (points[points[:, 0] < framing.width / 2], points[points[:, 0] >= framing.width / 2]):
                if len(half):
                    lo = np.clip(np.floor(half.min(axis=0)) - 4, 0, [framing.width, framing.height]).astype(int)
                    hi = np.clip(np.ceil(half.max(axis=0)) + 5, 0, [framing.width, framing.height]).astype(int)
                    mask[lo[1]:hi[1], lo[0]:hi[0]] = True
        hands.append(mask)
    stage.close()
    return np.stack(frames), np.stack(hands), settings


def psnr(a, b):
    mse = np.mean((a.astype(np.float32) - b.astype(np.float32)) ** 2)
    return 10 * np.log10(255.0 ** 2 / mse)


def measure(frames, hands, settings, encode, out, webm):
    """(hand PSNR, frame PSNR, video kb/s, ffmpeg CPU s, wall s) of one encoding."""
    height, width = frames.shape[1:3]
    path = out / ("clip.webm" if webm else "clip.mp4")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    # ClipEncoder writes the MP4 always; for a WebM setting its MP4 is thrown away and only the WebM measured.
    encoder = ClipEncoder(width, height, settings.fps, settings.seconds, out / "clip.mp4",
                          path if webm else None, None, encode)
    rgba = np.empty((height, width, 4), np.uint8)
    rgba[..., 3] = 255
    for frame in frames:
        rgba[..., :3] = frame[::-1]
        encoder.write(rgba)
    encoder.close()
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    reader = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
    next(reader)
    decoded = np.stack([np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader])
    hand = psnr(decoded[hands], frames[hands])
    whole = psnr(decoded, frames)
    return hand, whole, path.stat().st_size * 8 / 1000 / settings.seconds, cpu, wall


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("data", nargs="?", type=Path,
                        default=ROOT.parent.parent / "shared" / "data" / "gestures-from-speech")
    parser.add_argument("--seconds", type=float, default=6.0)
    args = parser.parse_args()
    frames, hands, settings = render(args.data, args.seconds)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {len(frames)} frames "
          f"{frames.shape[2]}x{frames.shape[1]}; hand regions {hands.mean():.1%} of the pixels; "
          "the MP4 CPU includes the WebM's for WebM rows")
    with tempfile.TemporaryDirectory() as out:
        for rows, webm in ((MP4, False), (WEBM, True)):
            for name, encode in rows.items():
                hand, whole, rate, cpu, wall = measure(frames, hands, settings, encode, Path(out), webm)
                print(f"{name:40s} hands {hand:5.1f} dB  frame {whole:5.1f} dB  {rate:6.0f} kb/s  "
                      f"ffmpeg CPU {cpu:5.2f} s ({cpu / settings.seconds:.2f} s per clip-second)  wall {wall:5.2f} s")


if __name__ == "__main__":
    main()
