"""The participant's secondary task as pure logic: the asteroid's path, the tracking judge,
the button's loading bar, the episode countdown and the score (docs/method.md section 1).

The Textual game (tui/game.py) draws this and feeds it pointer and button input; the tests
drive it with plain numbers. Times are seconds on any monotonic clock the caller chooses;
positions are normalised to the playing field: (0, 0) top left, (1, 1) bottom right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from colearn_cli.core.signals import BUTTON, DONE, RUNNING, TaskStatus

Point = tuple[float, float]

# Task events, the same names the game's wire protocol uses (game/protocol.py).
BUTTON_HELD: Final = "button_held"
BUTTON_RELEASED: Final = "button_released"
TRACKING_LOST: Final = "tracking_lost"
TRACKING_REGAINED: Final = "tracking_regained"
TASK_FAILED: Final = "task_failed"
TIME_UP: Final = "time_up"

#: the path keeps this margin from every edge, so the asteroid is never half off the field
EDGE_MARGIN: Final = 0.08
#: sinusoids per axis; with random, pairwise incommensurate frequencies the path never repeats
TERMS: Final = 3


@dataclass(frozen=True)
class AsteroidPath:
    """A smooth, seeded, never-repeating path inside the field.

    Each axis is a sum of `TERMS` sinusoids, ``c + sum_k a_k sin(2 pi f_k s t + phi_k)``.
    The frequencies are drawn from continuous ranges around irrational ratios (1, golden ratio,
    sqrt 5), so no two are commensurate and the path has no period. The amplitudes add up to
    half the field minus `EDGE_MARGIN`, which bounds the path inside
    ``[EDGE_MARGIN, 1 - EDGE_MARGIN]^2``. The time scale `s` is chosen so that the
    root-mean-square speed equals `speed` (field widths per second, with the height
    measured in widths through `aspect` = physical height / physical width).
    """

    seed: int
    speed: float
    aspect: float = 1.0
    amplitudes: np.ndarray = field(init=False, repr=False, compare=False)
    frequencies: np.ndarray = field(init=False, repr=False, compare=False)
    phases: np.ndarray = field(init=False, repr=False, compare=False)
    time_scale: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (self.speed > 0 and math.isfinite(self.speed)):
            raise ValueError(f"asteroid speed {self.speed!r} must be a positive number")
        if not (self.aspect > 0 and math.isfinite(self.aspect)):
            raise ValueError(f"field aspect {self.aspect!r} must be a positive number")
        rng = np.random.default_rng(np.random.SeedSequence([0xA57E, int(self.seed) & 0xFFFFFFFF]))
        ratios = np.array([1.0, (1 + math.sqrt(5)) / 2, math.sqrt(5)])
        freqs = np.empty((2, TERMS))
        amps = np.empty((2, TERMS))
        for axis in range(2):
            freqs[axis] = ratios * rng.uniform(0.8, 1.25, TERMS) * (1.0 if axis == 0 else 1.13)
            weights = rng.uniform(0.5, 1.0, TERMS) / ratios  # slower terms carry more of the sweep
            amps[axis] = (0.5 - EDGE_MARGIN) * weights / weights.sum()
        phases = rng.uniform(0, 2 * math.pi, (2, TERMS))
        # RMS speed of a sum of sinusoids with distinct frequencies: sqrt(sum (a w)^2 / 2).
        omega = 2 * math.pi * freqs
        scale = np.array([[1.0], [self.aspect]])
        rms_unit = math.sqrt(float(np.sum((scale * amps * omega) ** 2)) / 2)
        object.__setattr__(self, "amplitudes", amps)
        object.__setattr__(self, "frequencies", freqs)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "time_scale", self.speed / rms_unit)

    def position(self, t: float) -> Point:
        """Where the asteroid is `t` seconds after the episode began."""
        arg = 2 * math.pi * self.frequencies * (self.time_scale * t) + self.phases
        xy = 0.5 + np.sum(self.amplitudes * np.sin(arg), axis=1)
        return (float(xy[0]), float(xy[1]))

    def velocity(self, t: float) -> Point:
        """d position / dt, field units per second."""
        omega = 2 * math.pi * self.frequencies * self.time_scale
        arg = omega * t + self.phases
        v = np.sum(self.amplitudes * omega * np.cos(arg), axis=1)
        return (float(v[0]), float(v[1]))

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions at many times at once, shape (len(ts), 2)."""
        ts = np.asarray(ts, dtype=float)
        arg = (
            2 * math.pi * self.frequencies[None] * (self.time_scale * ts[:, None, None])
            + self.phases[None]
        )
        out: np.ndarray = 0.5 + np.sum(self.amplitudes[None] * np.sin(arg), axis=2)
        return out


def distance(a: Point, b: Point, aspect: float = 1.0) -> float:
    """Distance in field widths between two normalised points (height scaled by `aspect`)."""
    return math.hypot(a[0] - b[0], (a[1] - b[1]) * aspect)


@dataclass
class TrackingJudge:
    """Is the pointer on the asteroid, for how long has it been lost, has the grace run out?

    Tracking means the pointer is within `radius` (field widths) of the asteroid. A pointer
    that is unknown (None: no mouse report yet) is not tracking. Failure is latched: losing
    the asteroid for longer than `grace_s` fails the episode even if it is found again later.
    """

    radius: float
    grace_s: float
    aspect: float = 1.0
    tracking: bool = False
    lost_since: float | None = None
    failed: bool = False

    def judge(self, t: float, pointer: Point | None, asteroid: Point) -> str | None:
        """Update at time `t`; returns TRACKING_LOST or TRACKING_REGAINED on a change."""
        on = pointer is not None and distance(pointer, asteroid, self.aspect) <= self.radius
        if on and not self.tracking:
            self.tracking = True
            self.lost_since = None
            return TRACKING_REGAINED
        if not on and self.tracking:
            self.tracking = False
            self.lost_since = t
            return TRACKING_LOST
        if not on and self.lost_since is None:
            self.lost_since = t  # never tracked yet: lost since the first look
        return None

    def lost_for(self, t: float, since: float | None = None) -> float:
        """Seconds lost at time `t`, counted from no earlier than `since` (the clock start)."""
        if self.tracking or self.lost_since is None:
            return 0.0
        start = self.lost_since if since is None else max(self.lost_since, since)
        return max(0.0, t - start)

    def expired(self, t: float, since: float | None = None) -> bool:
        """True once (and from then on) the asteroid has been lost for longer than the grace."""
        if not self.failed and self.lost_for(t, since) > self.grace_s:
            self.failed = True
        return self.failed


@dataclass
class LoadingBar:
    """The button: held for `hold_seconds` fills the bar; releasing early empties it."""

    hold_seconds: float
    pressed_at: float | None = None

    @property
    def held(self) -> bool:
        return self.pressed_at is not None

    def press(self, t: float) -> bool:
        """The button goes down; False if it already was."""
        if self.pressed_at is not None:
            return False
        self.pressed_at = t
        return True

    def fraction(self, t: float) -> float:
        if self.pressed_at is None:
            return 0.0
        if self.hold_seconds <= 0:
            return 1.0
        return min(1.0, max(0.0, (t - self.pressed_at) / self.hold_seconds))

    def release(self, t: float) -> tuple[bool, float] | None:
        """The button comes up: (bar was full, seconds held), or None if it was not down."""
        if self.pressed_at is None:
            return None
        held = max(0.0, t - self.pressed_at)
        self.pressed_at = None
        return (held >= self.hold_seconds, held)


@dataclass(frozen=True)
class TaskEvent:
    """Something the participant did or that happened to the task, at time `t`."""

    kind: str
    t: float
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskSettings:
    """The protocol values the game needs (core/protocol.py names them)."""

    hold_seconds: float = 3.0
    track_grace_seconds: float = 1.0
    asteroid_speed: float = 0.12
    track_radius: float = 0.08
    hold_key: str = "space"
    episode_seconds: float = 20.0
    success_reward: float = 10.0
    failure_reward: float = -10.0

    @classmethod
    def from_mapping(cls, values: object) -> TaskSettings:
        """From a Protocol (attribute access) or a plain dict; missing keys keep defaults."""
        kwargs = {}
        for name in cls.__dataclass_fields__:
            if isinstance(values, dict):
                if name in values:
                    kwargs[name] = values[name]
            elif hasattr(values, name):
                kwargs[name] = getattr(values, name)
        return cls(**kwargs)

    def as_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


def episode_score(
    success: bool, seconds_left: float, success_reward: float = 10.0, failure_reward: float = -10.0
) -> float:
    """The score the participant sees (docs/method.md section 1): success 10 + seconds left,
    failure -10, whatever the robot's reward mode (core/episode.py Rewards.score agrees)."""
    return success_reward + max(0.0, seconds_left) if success else failure_reward


class SecondaryTask:
    """One episode of the secondary task: button stage, running stage, done.

    The asteroid moves from `begin(t)` on. In the button stage holding the button fills the
    loading bar; releasing it full starts the episode clock (`episode_seconds`), releasing it
    early empties the bar. Tracking is judged in every stage (the cue always shows it), but
    only the running stage can fail: the grace period counts from the clock start at the
    earliest. The episode's outcome comes from outside (`finish`), since only the runner
    knows whether the handover succeeded; the task itself reports failure and time up.
    """

    def __init__(self, settings: TaskSettings, seed: int, aspect: float = 1.0) -> None:
        self.settings = settings
        self.seed = seed
        self.path = AsteroidPath(seed, settings.asteroid_speed, aspect)
        self.judge = TrackingJudge(settings.track_radius, settings.track_grace_seconds, aspect)
        self.bar = LoadingBar(settings.hold_seconds)
        self.stage = BUTTON
        self.began_at: float | None = None
        self.running_since: float | None = None
        self.pointer: Point | None = None
        self.failed_at: float | None = None
        self.time_up = False
        self.score: float | None = None
        self.outcome: str | None = None

    # -- input ------------------------------------------------------------------
    def begin(self, t: float) -> None:
        self.began_at = t

    def asteroid(self, t: float) -> Point:
        return self.path.position(0.0 if self.began_at is None else t - self.began_at)

    def press(self, t: float) -> list[TaskEvent]:
        if self.stage != BUTTON or not self.bar.press(t):
            return []
        return [TaskEvent(BUTTON_HELD, t)]

    def release(self, t: float) -> list[TaskEvent]:
        if self.stage != BUTTON:
            return []
        result = self.bar.release(t)
        if result is None:
            return []
        complete, held = result
        events = [TaskEvent(BUTTON_RELEASED, t, {"complete": complete, "held_s": round(held, 4)})]
        if complete:
            self.stage = RUNNING
            self.running_since = t
        return events

    def move(self, t: float, pointer: Point | None) -> list[TaskEvent]:
        self.pointer = pointer
        return self.tick(t)

    def tick(self, t: float) -> list[TaskEvent]:
        """Let time pass to `t`: judge tracking, the grace period and the clock."""
        events: list[TaskEvent] = []
        if self.stage == DONE:
            return events
        lost_since = self.judge.lost_since
        change = self.judge.judge(t, self.pointer, self.asteroid(t))
        if change == TRACKING_LOST:
            events.append(TaskEvent(TRACKING_LOST, t))
        elif change == TRACKING_REGAINED:
            lost_for = 0.0 if lost_since is None else round(t - lost_since, 4)
            events.append(TaskEvent(TRACKING_REGAINED, t, {"lost_for_s": lost_for}))
        if self.stage == RUNNING:
            if self.failed_at is None and self.judge.expired(t, self.running_since):
                self.failed_at = t
                lost = self.judge.lost_for(t, self.running_since)
                events.append(TaskEvent(TASK_FAILED, t, {"lost_for_s": round(lost, 4)}))
            if not self.time_up and self.time_left(t) <= 0.0:
                self.time_up = True
                events.append(TaskEvent(TIME_UP, t))
        return events

    def finish(self, outcome: str, score: float) -> None:
        """The runner's verdict: the score is shown and the task is done."""
        self.stage = DONE
        self.outcome = outcome
        self.score = score

    # -- what the screen shows --------------------------------------------------
    def hold_fraction(self, t: float) -> float:
        if self.stage != BUTTON:
            return 1.0
        return self.bar.fraction(t)

    def time_left(self, t: float) -> float:
        total = self.settings.episode_seconds
        if self.running_since is None:
            return total
        if self.failed_at is not None:
            t = min(t, self.failed_at)
        return max(0.0, total - (t - self.running_since))

    def status(self, t: float) -> TaskStatus:
        """The TaskStatus the robot's world reads (core/signals.py)."""
        failed = self.failed_at is not None
        lost = self.judge.lost_for(t, self.running_since if self.stage == RUNNING else None)
        return TaskStatus(
            stage=self.stage, tracking=self.judge.tracking, lost_for_s=lost, failed=failed
        )

    def local_score(self, t: float) -> float:
        """The score this episode would get if it ended now on the task alone (practice):
        failure when the task failed or the clock ran out."""
        s = self.settings
        return episode_score(False, self.time_left(t), s.success_reward, s.failure_reward)


@dataclass
class KeyRepeatHold:
    """A key held down, as a terminal shows it: a press, then the keyboard's auto-repeat.

    Terminals report key presses but no releases, so the key counts as held while presses
    keep arriving: the first repeat within `first_gap_s` of the press (the keyboard's repeat
    delay, 250-660 ms on common systems), later ones within `gap_s` of each other. When they
    stop, the key was let go at the last press seen: that instant is the release.
    """

    gap_s: float = 0.5
    first_gap_s: float = 0.8
    started_at: float | None = None
    last_at: float | None = None
    presses: int = 0

    @property
    def held(self) -> bool:
        return self.started_at is not None

    def press(self, t: float) -> bool:
        """A key event; True if it begins a hold (the first press), False if it repeats."""
        if self.started_at is None:
            self.started_at = self.last_at = t
            self.presses = 1
            return True
        self.last_at = t
        self.presses += 1
        return False

    def released(self, t: float) -> float | None:
        """If the repeats have stopped by `t`, the instant of release (and the hold ends)."""
        if self.last_at is None:
            return None
        gap = self.first_gap_s if self.presses == 1 else self.gap_s
        if t - self.last_at <= gap:
            return None
        at = self.last_at
        self.started_at = self.last_at = None
        self.presses = 0
        return at
