"""Listening to the sound check as a participant does: counting the tones in the audio the page played."""
import io
import wave

import numpy as np


def count_tones(wav_bytes, window_s=0.01):
    """How many separate sounds a WAV holds: runs of 10-ms windows louder than a tenth of its loudest one."""
    with wave.open(io.BytesIO(wav_bytes), "rb") as audio:
        rate, width = audio.getframerate(), audio.getsampwidth()
        samples = np.frombuffer(audio.readframes(audio.getnframes()), f"<i{width}").astype(np.float64)
    step = max(1, int(rate * window_s))
    windows = samples[:samples.size // step * step].reshape(-1, step)
    loudness = np.sqrt((windows ** 2).mean(axis=1))
    if loudness.max() == 0:
        return 0
    loud = np.concatenate([[False], loudness > loudness.max() / 10])
    return int((loud[1:] & ~loud[:-1]).sum())
