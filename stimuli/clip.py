"""One side-by-side clip: two motions (or a still avatar), the speech, MP4 + WebM + poster.

Files are written under temporary names and moved into place only when all of them
are complete, so a failure leaves nothing behind.
"""
import os
import time
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path

from PIL import Image

from . import motion
from .audio import AUDIO_TOLERANCE_S as AUDIO_TOLERANCE_S
from .audio import read_audio_info
from .contact import sample_frames
from .cues import SideCues, side_cues
from .encode import ClipEncoder, EncodeSettings
from .errors import RenderError
from .overlay import attention_overlay, blend
from .readers import check_motion_covers as check_motion_covers
from .readers import load_motion
from .retarget import AvatarPose, retarget, standing_still
from .scene import FrameCheck, Framing, Stage, check_avatar, check_framing, top_down_rgb


@dataclass(frozen=True)
class Excerpt:
    """A pose or audio file and where in it the clip starts."""

    path: str
    start_s: float = 0.0


@dataclass(frozen=True)
class ClipSpec:
    left: Excerpt | None
    right: Excerpt | None
    audio: Excerpt | None
    attention_side: str | None = None


@dataclass(frozen=True)
class RenderSettings:
    width: int = 1000
    height: int = 360
    fps: int = 30
    seconds: float = 12.0
    webm: bool = True
    avatar: str = "human"
    encode: EncodeSettings = EncodeSettings()
    crop: str = "head"  # scene.FRAMINGS: the head shown (the default) or the paper's chin crop

    def __post_init__(self):
        check_avatar(self.avatar)
        check_framing(self.crop)

    @property
    def frame_count(self) -> int:
        return int(round(self.seconds * self.fps))

    @property
    def framing(self) -> Framing:
        """What a Stage for these settings is built with: picture size, avatar and crop."""
        return Framing(width=self.width, height=self.height, avatar=self.avatar, crop=self.crop)


@dataclass(frozen=True)
class ClipResult:
    """What a clip rendered; ``sides`` the left and right avatar's figures (``stimuli.cues``)."""

    mp4: Path
    webm: Path | None
    poster: Path
    frame_count: int
    sides: tuple[SideCues, SideCues]
    contact_frames: tuple = field(repr=False)
    pose_s: float = 0.0
    render_s: float = 0.0
    encode_s: float = 0.0


def pose_for(side_motion: Excerpt | None, settings: RenderSettings) -> AvatarPose:
    """AvatarPose for one side at the video rate, or the still stance for None."""
    if side_motion is None:
        return standing_still()
    sequence = load_motion(side_motion.path)
    check_motion_covers(sequence, side_motion.start_s, settings.seconds)
    keypoints = motion.prepare(sequence.keypoints, sequence.fps, side_motion.start_s, settings.seconds,
                               settings.fps)
    return retarget(keypoints, settings.fps)


def snap_step(side_motion: Excerpt | None, settings: RenderSettings) -> int:
    """Video frames between samples at the side's source rate, over which ``stimuli.cues`` counts snaps."""
    if side_motion is None:
        return 1
    return max(1, round(settings.fps / load_motion(side_motion.path).fps))


def render_clip(stage: Stage, spec: ClipSpec, settings: RenderSettings, mp4: str | Path,
                webm: str | Path | None = None, poster: str | Path | None = None) -> ClipResult:
    """Renders spec into the given paths (webm and poster optional); returns a ClipResult.

    The stage must have been built for these settings: ``Stage(settings.framing)``.
    """
    if stage.framing != settings.framing:
        raise ValueError(f"the stage was built for {stage.framing}, the settings need {settings.framing}")
    mp4 = Path(mp4)
    poster = Path(poster) if poster else mp4.with_suffix(".jpg")
    webm = Path(webm) if webm else None
    started = time.perf_counter()
    poses = (pose_for(spec.left, settings), pose_for(spec.right, settings))
    audio = None
    if spec.audio is not None:
        read_audio_info(spec.audio.path)
        audio = (spec.audio.path, spec.audio.start_s)
    pose_s = time.perf_counter() - started

    finals = [p for p in (mp4, webm, poster) if p is not None]
    temps = [p.with_name(f".partial-{os.getpid()}-{p.name}") for p in finals]
    for path in finals:
        path.parent.mkdir(parents=True, exist_ok=True)
    overlay = (attention_overlay(settings.width, settings.height, spec.attention_side)
               if spec.attention_side else None)
    check = FrameCheck()
    samples = set(sample_frames(settings.frame_count))
    contact, render_s, encode_s = [], 0.0, 0.0
    encoder = ClipEncoder(settings.width, settings.height, settings.fps, settings.seconds, temps[0],
                          temps[1] if webm else None, audio, settings.encode)
    try:
        t0 = time.perf_counter()
        with closing(stage.frames(poses, settings.frame_count, check)) as frames:
            for frame, pixels in enumerate(frames):
                if overlay is not None:
                    blend(pixels, overlay)
                if frame in samples:
                    contact.append(top_down_rgb(pixels))
                t1 = time.perf_counter()
                encoder.write(pixels)
                render_s += t1 - t0
                t0 = time.perf_counter()
                encode_s += t0 - t1
        t1 = time.perf_counter()
        encoder.close()
        encode_s += time.perf_counter() - t1
        if check.head_visible:
            raise RenderError(f"the head entered the picture in frames {check.head_visible[:5]}")
        sides = tuple(side_cues(pose, settings.frame_count, len(outside), snap_step(excerpt, settings))
                      for pose, outside, excerpt in zip(poses, check.hand_outside, (spec.left, spec.right)))
        Image.fromarray(contact[0]).save(temps[-1], format="JPEG", quality=88)
        for temp, final in zip(temps, finals):
            os.replace(temp, final)
    except BaseException:
        encoder.abort()
        for temp in temps:
            temp.unlink(missing_ok=True)
        raise
    return ClipResult(mp4=mp4, webm=webm, poster=poster, frame_count=settings.frame_count,
                      sides=(sides[0], sides[1]), contact_frames=tuple(contact),
                      pose_s=pose_s, render_s=render_s, encode_s=encode_s)
