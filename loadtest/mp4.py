"""Reading an MP4 clip's header, as a player does before playing it."""
import struct


def duration_s(data):
    """The movie's duration from its header (the mvhd box), as a player learns it: when 'ended' will fire."""
    at = data.find(b"mvhd")
    if at < 4:
        raise ValueError("the clip has no MP4 movie header")
    if data[at + 4] == 1:
        timescale, duration = struct.unpack(">IQ", data[at + 24:at + 36])
    else:
        timescale, duration = struct.unpack(">II", data[at + 16:at + 24])
    return duration / timescale
