"""On-screen text for attention-check clips, drawn once and blended into each frame."""
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

LABELS = {"left": "LEFT figure (A)", "right": "RIGHT figure (B)"}


def attention_overlay(width: int, height: int, side: str) -> "Overlay":
    """The text box naming the side to choose, ready for ``blend``."""
    image = Image.new("RGBA", (width, height), (0, 0, 0, 0))
    draw = ImageDraw.Draw(image)
    big = ImageFont.load_default(size=max(12, height // 9))
    small = ImageFont.load_default(size=max(10, height // 14))
    lines = [("ATTENTION CHECK", big), (f"Please choose the {LABELS[side]}", small)]
    sizes = [draw.textbbox((0, 0), text, font=font) for text, font in lines]
    box_w = max(b[2] - b[0] for b in sizes) + height // 8
    box_h = sum(b[3] - b[1] for b in sizes) + height // 6
    left, top = (width - box_w) // 2, height // 14
    draw.rounded_rectangle([left, top, left + box_w, top + box_h], radius=height // 40, fill=(20, 24, 28, 215))
    y: float = top + height // 20
    for (text, font), bbox in zip(lines, sizes):
        draw.text(((width - (bbox[2] - bbox[0])) // 2 - bbox[0], y - bbox[1]), text, font=font,
                  fill=(255, 255, 255, 255))
        y += bbox[3] - bbox[1] + height // 30
    pixels = np.asarray(image)[::-1]
    rows = np.flatnonzero(pixels[..., 3].any(axis=1))
    cols = np.flatnonzero(pixels[..., 3].any(axis=0))
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    alpha = pixels[box][..., 3:].astype(np.uint16)
    return Overlay(box, pixels[box][..., :3].astype(np.uint16) * alpha, 255 - alpha)


@dataclass(frozen=True)
class Overlay:
    """A box of premultiplied text pixels, in the bottom-up row order of GL frames."""

    box: tuple
    premultiplied: np.ndarray
    inverse_alpha: np.ndarray


def blend(bottom_up_rgba: np.ndarray, overlay: Overlay) -> None:
    """Blends the overlay into the frame in place, only inside its box."""
    region = bottom_up_rgba[overlay.box][..., :3]
    region[...] = (region * overlay.inverse_alpha + overlay.premultiplied) // 255
