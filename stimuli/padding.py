"""Sizes that say nothing: each clip file padded up to a size bucket, and one neutral poster for every stimulus.

A file's size is known before its clip is played (and can be shared between participants), so a size that only one
stimulus has would name it, and an answer key could be keyed on it. Clip files are padded where their formats allow
bytes that players skip: an MP4 with a ``free`` box at its end, a WebM with a Void element at the end of its
Segment. Buckets grow by ``RATIO``, so padding adds less than that share to a file (the server's byte allowance, a
multiple of the file's size, still refuses a second viewing). Every poster of a set is the same flat picture.
"""
import math
import os
import struct
from collections import Counter
from collections.abc import Iterable
from pathlib import Path

RATIO = 1.08  # buckets 8 % apart: sizes spread over a set fall into few of them
BASE = 4096
MP4_BOX_HEADER = 8
WEBM_SEGMENT = b"\x18\x53\x80\x67"
WEBM_VOID = 0xEC


def bucket(size: int, smallest_padding: int = 0) -> int:
    """The smallest bucket (BASE · RATIO**k, rounded up) at or above ``size``, at least ``smallest_padding`` above
    it (a padding element has a least size) unless ``size`` is on a bucket already."""
    k = max(0, math.floor(math.log(max(size, BASE) / BASE, RATIO)) - 1)
    while True:
        edge = math.ceil(BASE * RATIO ** k)
        if edge == size or edge - size >= max(1, smallest_padding):
            return edge
        k += 1


def pad_mp4(path: str | Path) -> int:
    """Pads an MP4 to its bucket with a ``free`` box after its last box; returns its new size. A file already on a
    bucket is left alone, so padding twice changes nothing."""
    path = Path(path)
    size = path.stat().st_size
    _check_mp4_boxes(path, size)
    target = bucket(size, MP4_BOX_HEADER)
    if target > size:
        _append(path, struct.pack(">I", target - size) + b"free" + bytes(target - size - MP4_BOX_HEADER))
    return target


def _check_mp4_boxes(path: Path, size: int) -> None:
    """The file is a run of top-level boxes ending at its end, so a box appended is one more top-level box."""
    at = 0
    with open(path, "rb") as handle:
        while at < size:
            handle.seek(at)
            header = handle.read(16)
            if len(header) < 8:
                raise ValueError(f"{path}: not an MP4 (a box header is cut at byte {at})")
            box = struct.unpack(">I", header[:4])[0]
            if box == 1:
                box = struct.unpack(">Q", header[8:16])[0]
            elif box == 0:
                box = size - at
            if box < 8:
                raise ValueError(f"{path}: not an MP4 (a box of {box} bytes at byte {at})")
            at += box
    if at != size:
        raise ValueError(f"{path}: not an MP4 (its last box ends at byte {at}, the file at {size})")


def pad_webm(path: str | Path) -> int:
    """Pads a WebM to its bucket with a Void element at the end of its Segment, whose size grows by as much;
    returns its new size. A file already on a bucket is left alone."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as handle:
        head = handle.read(64)
    at = 4 + _vint(head, 4)[1] + _vint(head, 4)[0]  # past the EBML header element
    if head[at:at + 4] != WEBM_SEGMENT:
        raise ValueError(f"{path}: not a WebM (no Segment after the EBML header)")
    segment_size, width = _vint(head, at + 4)
    data_start = at + 4 + width
    unknown = segment_size == (1 << (7 * width)) - 1
    if not unknown and data_start + segment_size != size:
        raise ValueError(f"{path}: the Segment does not end at the end of the file")
    target = bucket(size, 2)
    if target == size:
        return size
    padding = target - size
    void = bytes([WEBM_VOID]) + (bytes([0x80 | (padding - 2)]) if padding - 2 < 127 else
                                 b"\x01" + (padding - 9).to_bytes(7, "big")) + bytes(padding - (2 if padding - 2 < 127
                                                                                              else 9))
    if not unknown:
        if segment_size + padding >= (1 << (7 * width)) - 1:
            raise ValueError(f"{path}: the Segment's size field cannot hold {segment_size + padding}")
        with open(path, "r+b") as handle:
            handle.seek(at + 4)
            handle.write(((1 << (8 * width - width)) | (segment_size + padding)).to_bytes(width, "big"))
    _append(path, void)
    return target


def _vint(data: bytes, at: int) -> tuple[int, int]:
    """(value, width) of the EBML variable-size integer at ``at``."""
    first = data[at]
    width = 8 - first.bit_length() + 1
    if not first or width > 8:
        raise ValueError("not an EBML size")
    value = first & ((1 << (8 - width)) - 1)
    for byte in data[at + 1:at + width]:
        value = (value << 8) | byte
    return value, width


def _append(path: Path, data: bytes) -> None:
    with open(path, "ab") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())


def neutral_poster(like: str | Path) -> bytes:
    """A JPEG as large as the poster ``like``, of one flat colour (its top-left pixel's): it shows no figure."""
    import io

    from PIL import Image

    with Image.open(like) as poster:
        flat = Image.new("RGB", poster.size, poster.convert("RGB").getpixel((0, 0)))
    out = io.BytesIO()
    flat.save(out, format="JPEG", quality=90)
    return out.getvalue()


def pad_set(media: str | Path, ids: Iterable[str], webm: bool) -> None:
    """Pads every stimulus's MP4 (and WebM) in MEDIA to its bucket and gives them all the same neutral poster."""
    media = Path(media)
    ids = list(ids)
    if not ids:
        return
    poster = neutral_poster(media / f"{ids[0]}.jpg")
    for sid in ids:
        pad_mp4(media / f"{sid}.mp4")
        if webm:
            pad_webm(media / f"{sid}.webm")
        target = media / f"{sid}.jpg"
        if target.read_bytes() != poster:
            partial = target.with_name(f".partial-{target.name}")
            partial.write_bytes(poster)
            os.replace(partial, target)


def unique_share(sizes: Iterable[int]) -> float:
    """The share of files whose size no other file has."""
    counts = Counter(sizes)
    total = sum(counts.values())
    return sum(n for n in counts.values() if n == 1) / total if total else 0.0
