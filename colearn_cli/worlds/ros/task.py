"""The secondary task as the ROS world sees it (the asteroid game through game.link, or a stand-in)."""

from __future__ import annotations

from typing import Protocol as TypingProtocol

from colearn_cli.core.signals import RUNNING, TaskStatus


class TaskSource(TypingProtocol):
    """The secondary task as the game reports it (game.link.GameLink is one). Optional extras
    the world calls when present: `reset()` when the robot is home for a new episode, and
    `check()` at every look, which raises a WorldError when the game has gone away."""

    def status(self) -> TaskStatus: ...


class ImmediateTask:
    """Stand-in for the secondary-task game: the episode clock runs as soon as the world is reset."""

    def reset(self) -> None:
        return None

    def status(self) -> TaskStatus:
        return TaskStatus(stage=RUNNING)
