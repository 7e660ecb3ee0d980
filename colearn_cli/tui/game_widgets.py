"""The game screen's widgets: the asteroid field, the one-line bar, the result's sound.

`AsteroidField` draws the asteroid, its tracking ring and (in view mode) the simulated pointer
in terminal cells, which are about twice as high as wide (`field_aspect`); `Bar` is the loading
bar and the countdown; `ResultSound` rings the bell or plays a WAV at each result.
"""

from __future__ import annotations

import math
from typing import Any

from rich.text import Text
from textual.app import App
from textual.reactive import reactive
from textual.widget import Widget
from textual.widgets import Static

from colearn_cli.core.asteroid import Point

#: a terminal cell is about twice as high as it is wide
CELL_ASPECT = 2.0
#: the asteroid's body, in field widths
BODY_RADIUS = 0.03
#: the hold key that means the mouse button
MOUSE = "mouse"


def field_aspect(width: int, height: int) -> float:
    """Physical height / width of a field of `width` x `height` cells."""
    if width < 2 or height < 2:
        return 0.6
    return (height - 1) * CELL_ASPECT / (width - 1)


def format_score(score: float) -> str:
    """The score as the result screen shows it: +22, -10, +21.4."""
    if abs(score - round(score)) < 0.05:
        return f"{round(score):+d}"
    return f"{score:+.1f}"


class ResultSound:
    """The result's sound: the terminal bell by default, a WAV file if an audio library is there.

    `spec` is "bell", "off", or a path to a .wav file. The WAV plays through `sounddevice`
    (imported only when a WAV is asked for); without it, or on any audio error, the bell rings.
    """

    def __init__(self, spec: str = "bell") -> None:
        self.spec = spec
        self.played: list[str] = []  # what was played, for tests and the log

    def play(self, app: App, success: bool) -> str:
        kind = self._play(app, success)
        self.played.append(kind)
        return kind

    def _play(self, app: App, success: bool) -> str:
        if self.spec == "off":
            return "off"
        if self.spec != "bell":
            try:
                self._play_wav(self.spec)
                return "wav"
            except Exception:
                pass
        app.bell()
        return "bell"

    @staticmethod
    def _play_wav(path: str) -> None:
        import wave

        import numpy as np
        import sounddevice  # optional; only needed for WAV sounds

        with wave.open(path, "rb") as w:
            frames = w.readframes(w.getnframes())
            dtype = {1: np.uint8, 2: np.int16, 4: np.int32}[w.getsampwidth()]
            data = np.frombuffer(frames, dtype=dtype).reshape(-1, w.getnchannels())
            sounddevice.play(data, w.getframerate())


class AsteroidField(Widget):
    """The playing field: the asteroid, the tracking ring around it, the simulated pointer."""

    DEFAULT_CSS = """
    AsteroidField { height: 1fr; width: 1fr; background: $surface; }
    """

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.asteroid: Point | None = None
        self.tracking = False
        self.radius = 0.08
        self.ghost: Point | None = None  # the simulated human's pointer in view mode

    def cell_of(self, p: Point) -> tuple[int, int]:
        """The cell (column, row) of a normalised point."""
        w, h = self.size.width, self.size.height
        return (round(p[0] * (w - 1)), round(p[1] * (h - 1)))

    def point_of(self, col: int, row: int) -> Point:
        w, h = max(2, self.size.width), max(2, self.size.height)
        return (col / (w - 1), row / (h - 1))

    @property
    def aspect(self) -> float:
        return field_aspect(self.size.width, self.size.height)

    def render(self) -> Text:
        w, h = self.size.width, self.size.height
        text = Text(no_wrap=True, overflow="crop")
        if w < 2 or h < 2:
            return text
        aspect = self.aspect
        a = self.asteroid
        ring_style = "bold green" if self.tracking else "bold red"
        body_style = "bold yellow" if self.tracking else "bold red"
        half_w = 0.5 / (w - 1)  # half a cell, in field widths
        half_h = 0.5 / (h - 1) * aspect
        ghost = self.cell_of(self.ghost) if self.ghost is not None else None
        for row in range(h):
            dy = (row / (h - 1) - a[1]) * aspect if a is not None else 1.0
            if a is None or abs(dy) > self.radius + 2 * half_h:
                line = [" "] * w
                if ghost is not None and ghost[1] == row and 0 <= ghost[0] < w:
                    line[ghost[0]] = "+"
                text.append("".join(line) + ("\n" if row < h - 1 else ""))
                continue
            for col in range(w):
                dx = col / (w - 1) - a[0]
                d = math.hypot(dx, dy)
                # how far the circle may pass from the cell's centre and still cross the cell
                tol = (abs(dx) * half_w + abs(dy) * half_h) / d if d > 0 else half_w
                if ghost == (col, row):
                    text.append("+", "bold cyan")
                elif d <= BODY_RADIUS + 0.5 * tol:
                    text.append("█", body_style)
                elif abs(d - self.radius) <= tol:
                    text.append("·", ring_style)
                else:
                    text.append(" ")
            if row < h - 1:
                text.append("\n")
        return text


class Bar(Static):
    """A one-line bar: the loading bar (blue) or the episode countdown (red)."""

    fraction: reactive[float] = reactive(0.0)
    label: reactive[str] = reactive("")
    colour: reactive[str] = reactive("blue")

    def render(self) -> Text:
        width = max(1, self.size.width)
        filled = int(round(self.fraction * width))
        label = f" {self.label} " if self.label else ""
        cells = list(label.center(width)[:width])
        text = Text(no_wrap=True)
        for i, ch in enumerate(cells):
            text.append(ch, f"bold white on {self.colour}" if i < filled else "white on grey23")
        return text
