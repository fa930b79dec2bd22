"""Contact sheets: frames sampled across each clip, one row per stimulus, for checking a set at a glance."""
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

THUMB_WIDTH = 250
LABEL_WIDTH = 380
ROWS_PER_SHEET = 24


def sample_frames(frame_count: int, count: int = 6) -> list[int]:
    return sorted({int(round(i)) for i in np.linspace(0, frame_count - 1, count)})


def stimulus_row(frames: Sequence[np.ndarray], label_lines: list[str]) -> Image.Image:
    """One row: a label column, then the sampled top-down RGB frames side by side."""
    thumbs = [Image.fromarray(f).resize((THUMB_WIDTH, max(1, round(THUMB_WIDTH * f.shape[0] / f.shape[1]))),
                                        Image.Resampling.LANCZOS) for f in frames]
    height = max(thumbs[0].height, 8 + 16 * len(label_lines))
    row = Image.new("RGB", (LABEL_WIDTH + THUMB_WIDTH * len(thumbs), height), (250, 250, 250))
    draw = ImageDraw.Draw(row)
    font = ImageFont.load_default(size=12)
    for i, line in enumerate(label_lines):
        draw.text((8, 4 + 16 * i), line, font=font, fill=(20, 20, 20))
    for i, thumb in enumerate(thumbs):
        row.paste(thumb, (LABEL_WIDTH + THUMB_WIDTH * i, 0))
    return row


def write_sheets(rows: list[Image.Image], out_dir: Path, title: str) -> list[Path]:
    """Stacks row images into numbered PNG sheets; returns their paths."""
    paths = []
    for number, start in enumerate(range(0, len(rows), ROWS_PER_SHEET), start=1):
        chunk = rows[start:start + ROWS_PER_SHEET]
        width = max(r.width for r in chunk)
        sheet = Image.new("RGB", (width, 30 + sum(r.height + 4 for r in chunk)), (255, 255, 255))
        ImageDraw.Draw(sheet).text((8, 8), f"{title} - sheet {number}", font=ImageFont.load_default(size=14),
                                   fill=(0, 0, 0))
        y = 30
        for row in chunk:
            sheet.paste(row, (0, y))
            y += row.height + 4
        path = out_dir / f"contact_sheet_{number:02d}.png"
        sheet.save(path)
        paths.append(path)
    return paths
