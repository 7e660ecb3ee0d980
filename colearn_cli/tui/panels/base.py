"""The panels' common base: a Static that redraws only when what it shows has changed."""

from __future__ import annotations

from textual.visual import VisualType
from textual.widgets import Static

_NOTHING = object()


class Panel(Static):
    """A Static whose `update` with the same content as now does nothing.

    Static.update lays the whole screen out again every time; the console draws its clock and
    episode panels 20 times a second, between sets and behind the questionnaire too, so unchanged
    panels cost the machine (and a live robot's receive thread) for nothing."""

    _shown: object = _NOTHING

    def update(self, content: VisualType = "", *, layout: bool = True) -> None:
        if content == self._shown:
            return
        self._shown = content
        super().update(content, layout=layout)
