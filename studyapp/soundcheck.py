"""The sound check's audio: a few short tones at random gaps, which only a participant who hears them can count."""
import io
import secrets
import wave

import numpy as np

ATTEMPTS = 3
FEWEST, MOST = 3, 7
RATE = 8000
TONE_S = 0.18
GAP_S = (0.25, 0.7)  # between tones: random, so the audio's length does not give the count away
LEAD_S = 0.4


def draw_count():
    return FEWEST + secrets.randbelow(MOST - FEWEST + 1)


def tones_wav(count, seed):
    """A mono 16-bit WAV of ``count`` tones of random pitch at random gaps, padded with silence to one length."""
    rng = np.random.default_rng(seed)
    total_s = LEAD_S * 2 + MOST * (TONE_S + GAP_S[1])
    samples = np.zeros(int(total_s * RATE), np.float32)
    t = np.arange(int(TONE_S * RATE)) / RATE
    envelope = np.minimum(1.0, np.minimum(t, TONE_S - t) / 0.02)  # 20-ms ramps: no clicks
    at = LEAD_S + rng.uniform(0, GAP_S[1] - GAP_S[0]) * (MOST - count)
    for _ in range(count):
        start = int(at * RATE)
        samples[start:start + t.size] += 0.5 * envelope * np.sin(2 * np.pi * rng.uniform(440, 880) * t)
        at += TONE_S + rng.uniform(*GAP_S)
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(RATE)
        out.writeframes((samples * 32767).astype("<i2").tobytes())
    return buffer.getvalue()
