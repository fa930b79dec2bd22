"""Speech audio: reading a WAV file's length, and checking it covers the window a clip plays."""
import wave
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

AUDIO_TOLERANCE_S = 0.5  # s: how much an audio file may be longer or shorter than its motion


@dataclass(frozen=True)
class AudioInfo:
    path: str
    duration_s: float
    sample_rate: int
    channels: int


def read_audio_info(path: str | Path) -> AudioInfo:
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "audio file not found")
    try:
        with wave.open(str(path), "rb") as wav:
            frames, rate, channels = wav.getnframes(), wav.getframerate(), wav.getnchannels()
    except (wave.Error, EOFError, OSError) as error:
        raise InputError(path, f"not a readable PCM WAV file ({error})") from None
    if rate <= 0 or frames == 0:
        raise InputError(path, "audio has no samples")
    return AudioInfo(str(path), frames / rate, rate, channels)


def check_audio_covers(info: AudioInfo, start_s: float, seconds: float, tolerance_s: float) -> None:
    """Raises InputError unless the audio lasts until the clip's end, less at most ``tolerance_s`` (padded silence)."""
    if info.duration_s + tolerance_s < start_s + seconds:
        raise InputError(info.path, f"audio lasts {info.duration_s:.2f} s; the clip needs {start_s + seconds:.2f} s")
