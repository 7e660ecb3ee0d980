"""Pictures of the PyBullet handover: scripted episodes rendered at each phase into one PNG.

`colearn snapshot --world pybullet --out scene.png` calls `snapshot()`. The images come from
pybullet's software renderer (ER_TINY_RENDERER), so no window or GPU is needed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from colearn_cli.core.humans import AT_HUMAN, HumanModel, Intent, Perception
from colearn_cli.core.protocol import Protocol
from colearn_cli.core.signals import RUNNING, Signals, detect


class _Scripted(HumanModel):
    """A participant who plays one fixed part (no learning, no randomness)."""

    catch_skill = 1.0  # the palm-up hand is always where the object falls

    def __init__(
        self,
        name: str,
        enter: bool,
        palm_up: bool,
        grasp_when: Callable[[Perception], bool] | None = None,
        pull: bool = True,
    ) -> None:
        self.name = name
        self.enter, self.palm_up, self.grasp_when, self.pull = enter, palm_up, grasp_when, pull

    def begin_episode(self, rng: np.random.Generator) -> None:
        return None

    def reaction_time(self, rng: np.random.Generator) -> float:
        return 0.2

    def act(self, p: Perception, t: float) -> Intent:
        if p.task_stage != RUNNING:
            return Intent(hand_in_ws=False, palm_up=self.palm_up)
        grasp = self.grasp_when is not None and self.grasp_when(p)
        return Intent(
            hand_in_ws=self.enter,
            palm_up=self.palm_up,
            grasp=grasp,
            pull=grasp and self.pull,
            hold_button=False,
        )

    def end_episode(self, score: float) -> None:
        return None


def _there(p: Perception) -> bool:
    return p.robot_location == AT_HUMAN and p.hand_in_ws


CATCHER = lambda: _Scripted("catcher", True, True)  # noqa: E731
PULLER = lambda: _Scripted("puller", True, False, _there)  # noqa: E731
TAKER = lambda: _Scripted("taker", True, False, lambda p: _there(p) and p.closure <= 0.95)  # noqa: E731
ABSENT = lambda: _Scripted("absent", False, False)  # noqa: E731


@dataclass(frozen=True)
class Frame:
    title: str
    image: np.ndarray  # (h, w, 3) uint8


#: a scripted episode: (the human, then (action or None to only wait, until, caption) steps)
Script = tuple[
    Callable[[], HumanModel], tuple[tuple[str | None, Callable[[Signals], bool] | None, str], ...]
]


def _scripts(rules_state: Callable[[Signals], str]) -> list[Script]:
    held_by_human = lambda s: rules_state(s) == "held_by_human"  # noqa: E731
    return [
        (
            CATCHER,
            (
                (
                    None,
                    None,
                    "1 start: the robot home with the object;\nthe hand out, the button held",
                ),
                (None, lambda s: s.task.stage == RUNNING and rules_state(s) == "held_by_robot", ""),
                (
                    "go_to_human",
                    None,
                    "2 start -> go_to_human: on the way,\nthe palm-up hand coming in",
                ),
                ("drop", None, "3 approach -> drop: palm down\nover the palm-up hand"),
                (
                    "open_full",
                    lambda s: rules_state(s) in ("held_by_human", "on_floor"),
                    "4 transfer -> open_full: caught (S1)",
                ),
            ),
        ),
        (
            TAKER,
            (
                (None, lambda s: s.task.stage == RUNNING, ""),
                ("go_to_human", None, ""),
                ("serve", None, "5 approach -> serve: palm up,\nthe hand waits beside the object"),
                ("open_partial", None, ""),
                (
                    None,
                    held_by_human,
                    "6 transfer -> open_partial, then pulled:\nslid out of the half-open hand (S3)",
                ),
            ),
        ),
        (
            PULLER,
            (
                (None, lambda s: s.task.stage == RUNNING, ""),
                ("go_to_human", None, ""),
                ("drop", None, ""),
                (
                    None,
                    lambda s: s.ee_displacement_m > 0.1,
                    "7 a pull on the closed hand:\nthe hand yields ({disp:.0f} cm)",
                ),
            ),
        ),
        (
            ABSENT,
            (
                (None, lambda s: s.task.stage == RUNNING, ""),
                ("go_to_human", None, ""),
                ("drop", None, ""),
                (
                    "open_full",
                    lambda s: rules_state(s) == "on_floor",
                    "8 open_full with no hand beneath:\non the floor (robot liable)",
                ),
            ),
        ),
    ]


def handover_frames(
    protocol: Protocol, seed: int = 0, width: int = 480, height: int = 360
) -> list[Frame]:
    """Scripted episodes in the PyBullet world, rendered at each phase (eight frames)."""
    from colearn_cli.worlds.pybullet import make_pybullet_world

    frames: list[Frame] = []
    world = make_pybullet_world(protocol, CATCHER(), seed)
    try:
        state = lambda s: detect(s, world.rules).object_state  # noqa: E731
        for make_human, steps in _scripts(state):
            world.human = make_human()
            world.reset()
            for action, until, caption in steps:
                if action is not None:
                    world.start(action)
                stop = until or (lambda s: s.motion_done)
                sig = (
                    world.advance(stop, 15.0)
                    if (action is not None or until is not None)
                    else world.signals()
                )
                if caption:
                    det = detect(sig, world.rules)
                    status = (
                        f"object {det.object_state.replace('_', ' ')}, closure {sig.closure:.1f}, "
                        f"displaced {sig.ee_displacement_m * 100:.0f} cm"
                    )
                    title = caption.format(disp=sig.ee_displacement_m * 100) + "\n" + status
                    frames.append(Frame(title, world.render(width, height)))
            world.end_episode(0.0)
    finally:
        world.close()
    return frames


def compose(frames: list[Frame], out: Path, cols: int = 4, heading: str = "") -> Path:
    """The frames as one grid PNG with a caption under each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = (len(frames) + cols - 1) // cols
    h, w = frames[0].image.shape[:2]
    fig, axes = plt.subplots(
        rows, cols, figsize=(cols * w / 100, rows * (h + 80) / 100), dpi=100, squeeze=False
    )
    for ax in axes.flat:
        ax.axis("off")
    for ax, frame in zip(axes.flat, frames):
        ax.imshow(frame.image)
        ax.set_title(frame.title, fontsize=10, loc="left")
    if heading:
        fig.suptitle(heading, fontsize=13, x=0.01, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.96) if heading else None)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def snapshot(protocol: Protocol, out: Path, seed: int = 0) -> Path:
    """Render the scripted handovers and write one PNG grid to `out`."""
    frames = handover_frames(protocol, seed)
    heading = (
        "colearn, PyBullet world: KUKA iiwa (pybullet_data iiwa14) with a soft hand, the object (blue), "
        "the human hand (skin)"
    )
    return compose(frames, out, cols=4, heading=heading)
