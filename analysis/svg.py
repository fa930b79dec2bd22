"""A figure as SVG text: a canvas of panels with data coordinates, bars, intervals, markers, lines and labels.

Written directly rather than through a plotting library: the report's three figures take milliseconds this way,
and the browser draws every name in its own fonts (Chinese, Japanese or Korean included). Lengths are in pixels.
"""
import unicodedata
from dataclasses import dataclass, field
from xml.sax.saxutils import escape, quoteattr

FONT = "system-ui, 'Noto Sans', 'Noto Sans CJK JP', 'Noto Sans CJK SC', 'DejaVu Sans', sans-serif"
INK = "#222"
GUIDE = "#444"
MARKERS = "os^Dv"  # circle, square, triangle, diamond, triangle down: one per speaker


def text_width(text: str, size: float) -> float:
    """About how wide ``text`` is at ``size`` px: wide (CJK) characters a full em, the others 0.6 em."""
    return size * sum(1.0 if unicodedata.east_asian_width(c) in "WF" else 0.6 for c in text)


def _number(value: float) -> str:
    return f"{value:.1f}".rstrip("0").rstrip(".")


@dataclass
class Canvas:
    width: float
    height: float
    title: str
    parts: list[str] = field(default_factory=list)

    def add(self, element: str, **attributes: object) -> None:
        pairs = " ".join(f"{name.replace('_', '-')}={quoteattr(_number(v) if isinstance(v, float) else str(v))}"
                         for name, v in attributes.items() if v is not None)
        self.parts.append(f"<{element} {pairs}/>")

    def line(self, x1: float, y1: float, x2: float, y2: float, colour: str = INK, width: float = 1,
             dashed: bool = False) -> None:
        self.add("line", x1=x1, y1=y1, x2=x2, y2=y2, stroke=colour, stroke_width=width,
                 stroke_dasharray="4 3" if dashed else None)

    def rect(self, x: float, y: float, width: float, height: float, colour: str, opacity: float = 1.0,
             edge: str | None = None) -> None:
        self.add("rect", x=x, y=y, width=max(0.0, width), height=max(0.0, height), fill=colour,
                 fill_opacity=None if opacity == 1 else opacity, stroke=edge)

    def marker(self, kind: str, x: float, y: float, colour: str, size: float = 3.5) -> None:
        if kind == "s":
            self.rect(x - size, y - size, 2 * size, 2 * size, colour)
            return
        if kind == "o":
            self.add("circle", cx=x, cy=y, r=size, fill=colour)
            return
        points = {"^": [(0, -1.2), (1.1, 0.8), (-1.1, 0.8)], "v": [(0, 1.2), (1.1, -0.8), (-1.1, -0.8)],
                  "D": [(0, -1.3), (1.1, 0), (0, 1.3), (-1.1, 0)]}[kind]
        self.add("polygon", points=" ".join(f"{_number(x + size * dx)},{_number(y + size * dy)}"
                                            for dx, dy in points), fill=colour)

    def text(self, x: float, y: float, text: str, size: float = 11, anchor: str = "middle", colour: str = INK,
             rotate: float = 0, bold: bool = False) -> None:
        """Text whose baseline starts at y; several lines (split at newlines) go downwards."""
        lines = text.split("\n")
        spans = "".join(f"<tspan x={quoteattr(_number(x))} dy={quoteattr('0' if k == 0 else '1.2em')}>"
                        f"{escape(line)}</tspan>" for k, line in enumerate(lines))
        turn = f" transform='rotate({_number(rotate)} {_number(x)} {_number(y)})'" if rotate else ""
        weight = " font-weight='bold'" if bold else ""
        self.parts.append(f"<text x={quoteattr(_number(x))} y={quoteattr(_number(y))} font-size="
                          f"{quoteattr(_number(size))} text-anchor={quoteattr(anchor)} fill={quoteattr(colour)}"
                          f"{weight}{turn}>{spans}</text>")

    def svg(self) -> bytes:
        head = (f"<svg xmlns='http://www.w3.org/2000/svg' width='{_number(self.width)}' "
                f"height='{_number(self.height)}' viewBox='0 0 {_number(self.width)} {_number(self.height)}' "
                f"role='img' font-family={quoteattr(FONT)}><title>{escape(self.title)}</title>"
                f"<rect width='100%' height='100%' fill='white'/>")
        return (head + "".join(self.parts) + "</svg>\n").encode("utf-8")


@dataclass
class Panel:
    """A plotting area at (left, top), width × height px, showing x in ``xlim`` and y in ``ylim``."""

    canvas: Canvas
    left: float
    top: float
    width: float
    height: float
    xlim: tuple[float, float]
    ylim: tuple[float, float]

    def x(self, value: float) -> float:
        low, high = self.xlim
        return self.left + (value - low) / (high - low) * self.width

    def y(self, value: float) -> float:
        low, high = self.ylim
        return self.top + self.height - (value - low) / (high - low) * self.height

    def frame(self) -> None:
        self.canvas.add("rect", x=self.left, y=self.top, width=self.width, height=self.height, fill="none",
                        stroke=INK, stroke_width=0.8)

    def title(self, text: str, size: float = 11) -> None:
        lines = text.count("\n")
        self.canvas.text(self.left + self.width / 2, self.top - 6 - 1.2 * size * lines, text, size)

    def xticks(self, values: list[float], labels: list[str], size: float = 10, rotate: bool = False) -> None:
        for value, label in zip(values, labels):
            x = self.x(value)
            self.canvas.line(x, self.top + self.height, x, self.top + self.height + 4)
            if rotate:
                self.canvas.text(x + 3, self.top + self.height + 14, label, size, anchor="end", rotate=-40)
            else:
                self.canvas.text(x, self.top + self.height + 6 + size, label, size)

    def yticks(self, values: list[float], labels: list[str], size: float = 10) -> None:
        for value, label in zip(values, labels):
            y = self.y(value)
            self.canvas.line(self.left - 4, y, self.left, y)
            self.canvas.text(self.left - 6, y + size * 0.35, label, size, anchor="end")

    def xlabel(self, text: str, below: float, size: float = 10) -> None:
        self.canvas.text(self.left + self.width / 2, self.top + self.height + below, text, size)

    def ylabel(self, text: str, left: float, size: float = 10) -> None:
        x, y = self.left - left, self.top + self.height / 2
        self.canvas.text(x, y, text, size, rotate=-90)

    def hline(self, value: float, colour: str = GUIDE, dashed: bool = True) -> None:
        y = self.y(value)
        self.canvas.line(self.left, y, self.left + self.width, y, colour, dashed=dashed)

    def vline(self, value: float, colour: str = GUIDE, dashed: bool = True, width: float = 1) -> None:
        x = self.x(value)
        self.canvas.line(x, self.top, x, self.top + self.height, colour, width, dashed=dashed)

    def bar(self, x: float, value: float, half_width: float, colour: str, opacity: float = 1.0,
            edge: str | None = None) -> None:
        base = max(self.ylim[0], 0.0)
        self.canvas.rect(self.x(x - half_width), self.y(value), self.x(x + half_width) - self.x(x - half_width),
                         self.y(base) - self.y(value), colour, opacity, edge)

    def vertical_interval(self, x: float, low: float, high: float, cap: float = 4) -> None:
        px = self.x(x)
        self.canvas.line(px, self.y(low), px, self.y(high))
        for end in (low, high):
            self.canvas.line(px - cap, self.y(end), px + cap, self.y(end))

    def horizontal_interval(self, low: float, high: float, y: float, colour: str) -> None:
        self.canvas.line(self.x(low), self.y(y), self.x(high), self.y(y), colour)

    def legend(self, entries: list[tuple[str, str, str]], size: float = 9) -> None:
        """(marker or '-' or '--', colour, label) rows in the lower right corner."""
        width = max(text_width(label, size) for _, _, label in entries) + 30
        top = self.top + self.height - 6 - 1.3 * size * len(entries)
        left = self.left + self.width - width - 4
        self.canvas.add("rect", x=left - 2, y=top - 2, width=width, height=1.3 * size * len(entries) + 4,
                        fill="white", fill_opacity=0.85, stroke="#bbb", stroke_width=0.5)
        for k, (kind, colour, label) in enumerate(entries):
            y = top + 1.3 * size * (k + 0.5)
            if kind in ("-", "--"):
                self.canvas.line(left + 4, y, left + 18, y, colour, dashed=kind == "--")
            else:
                self.canvas.marker(kind, left + 11, y, colour, 3)
            self.canvas.text(left + 24, y + 0.35 * size, label, size, anchor="start")
