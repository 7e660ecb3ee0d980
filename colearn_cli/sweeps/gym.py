"""The handover as a Gymnasium environment, `colearn/Handover-v0`, against the simulated humans.

Importing this module registers the environment::

    import gymnasium as gym
    import colearn_cli.sweeps.gym  # registers colearn/Handover-v0
    env = gym.make("colearn/Handover-v0", profile="switcher")

One Gymnasium episode is one handover, driven by core/episode.py's EpisodeStepper (the same
code `colearn simulate` runs), so the reward, the outcome, the strategy and the liability are
the method's.

- observation: MultiDiscrete([3, 2, 2, 2, 2, 2]) = (phase, hand_in_ws, palm_up, displaced,
  partly_open, initial); phase 0 start, 1 approach, 2 transfer.
- action: Discrete(3), an index into the current phase's actions (start: wait, go_to_human;
  approach: drop, serve; transfer: wait, open_partial, open_full). `info["action_mask"]`
  marks the valid ones. Invalid-action convention: an index the phase does not have is taken
  modulo the phase's action count (approach: 2 -> drop) and `info["invalid_action"]` is True.
- reward: the method's reward, `step_penalty` per action plus +success_reward + seconds left
  (binary reward: without the seconds) or failure_reward at the end (docs/method.md section 5).
- the human: a learning profile (core/humans.py) who keeps learning from the shared score
  across episodes, like a participant. `reset(seed=...)` starts a new participant (a fresh
  human and fresh random streams); `reset()` without a seed continues with the same one.
- world: "events" (default, no physics) or "pybullet" (needs colearn_cli.worlds.pybullet).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from colearn_cli.core.episode import EpisodeStepper
from colearn_cli.core.protocol import Protocol, load_protocol
from colearn_cli.core.signals import DetectRules
from colearn_cli.core.spaces import NEXT_PHASE, PHASE_ACTIONS, PHASES, START
from colearn_cli.core.world import World
from colearn_cli.wiring import load_human, make_world, streams

ENV_ID = "colearn/Handover-v0"
MAX_ACTIONS = max(len(a) for a in PHASE_ACTIONS.values())


def _next_phase(phase: str, action: str) -> str | None:
    return NEXT_PHASE[(phase, action)]


class HandoverEnv(gymnasium.Env):
    """One handover per episode, the robot's decisions as actions, a simulated human."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        profile: str = "trainer",
        protocol: str | Protocol = "thesis",
        world: str = "events",
        overrides: dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        proto = protocol if isinstance(protocol, Protocol) else load_protocol(protocol)
        if overrides:
            proto = proto.with_overrides(overrides, origin="HandoverEnv(overrides=...)")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not allowed; allowed: None, ansi")
        load_human(profile)  # fails early with one line if unknown
        self.protocol = proto
        self.profile = profile
        self.world_name = world
        self.render_mode = render_mode
        self.rules = DetectRules.from_protocol(proto)
        self.observation_space = spaces.MultiDiscrete([len(PHASES), 2, 2, 2, 2, 2])
        self.action_space = spaces.Discrete(MAX_ACTIONS)
        self._world: World | None = None
        self._stepper: EpisodeStepper | None = None
        self._obs = np.zeros(6, dtype=np.int64)
        self._episodes = 0
        self._last: dict[str, Any] = {}

    # -- the participant ------------------------------------------------------------------
    def _new_participant(self, seed: int) -> None:
        if self._world is not None:
            self._world.close()
        rngs = streams(seed, 0)
        self._world = make_world(self.world_name, self.protocol, load_human(self.profile), rngs)
        self._episodes = 0

    def _observe(self) -> np.ndarray:
        assert self._stepper is not None
        phase, _, obs = self._stepper.decision()
        return np.array(
            [
                PHASES.index(phase),
                obs.hand_in_ws,
                obs.palm_up,
                obs.displaced,
                obs.partly_open,
                obs.initial,
            ],
            dtype=np.int64,
        )

    def _info(self, **extra: Any) -> dict[str, Any]:
        assert self._stepper is not None
        phase = self._stepper.phase
        mask = np.zeros(MAX_ACTIONS, dtype=np.int8)
        mask[: len(PHASE_ACTIONS[phase])] = 1
        return {
            "phase": phase,
            "actions": PHASE_ACTIONS[phase],
            "action_mask": mask,
            "episode": self._episodes,
            **extra,
        }

    # -- the Gymnasium API --------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if seed is not None or self._world is None or (options or {}).get("new_participant"):
            self._new_participant(
                seed if seed is not None else int(self.np_random.integers(2**31 - 1))
            )
        assert self._world is not None
        while True:  # a world error or abort in the button stage: try the next episode
            stepper = EpisodeStepper(
                self._world,
                self.protocol,
                self.rules,
                first_phase=START,
                next_phase=_next_phase,
                initial_rows=self.protocol.initial_rows,
            )
            stepper.reset()
            if stepper.wait_for_button():
                break
        self._stepper = stepper
        self._episodes += 1
        self._obs = self._observe()
        return self._obs.copy(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._stepper is None:
            raise RuntimeError("call reset() before step()")
        if self._stepper.end_cause is not None or self._stepper.aborted:
            raise RuntimeError("the episode is over: call reset()")
        phase = self._stepper.phase
        actions = PHASE_ACTIONS[phase]
        index = int(action)
        invalid = not 0 <= index < len(actions)
        name = actions[index % len(actions)]
        tr = self._stepper.act(name)
        if tr is None:  # the world gave up (only real or bridged worlds do): truncated, no reward
            self._last = {"aborted": self._stepper.aborted}
            return (
                self._obs.copy(),
                0.0,
                False,
                True,
                {**self._info(), "action": name, "invalid_action": invalid, **self._last},
            )
        extra: dict[str, Any] = {"action": name, "invalid_action": invalid, "t": tr.t_end}
        if tr.done:
            end = self._stepper.end()
            extra.update(
                outcome="success" if end.success else "failure",
                score=end.score,
                strategy=end.strategy,
                liability=end.liability,
                end_cause=end.end_cause,
                seconds_left=end.seconds_left,
            )
            self._last = extra
        else:
            self._obs = self._observe()
        return self._obs.copy(), float(tr.reward), bool(tr.done), False, {**self._info(), **extra}

    def render(self) -> str | None:
        if self.render_mode != "ansi" or self._stepper is None:
            return None
        names = ("phase", "hand_in_ws", "palm_up", "displaced", "partly_open", "initial")
        parts = [f"{n}={PHASES[v] if n == 'phase' else bool(v)}" for n, v in zip(names, self._obs)]
        return " ".join(parts) + (f" | {self._last}" if self._last else "")

    def close(self) -> None:
        if self._world is not None:
            self._world.close()
            self._world = None
        self._stepper = None


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="colearn_cli.sweeps.gym:HandoverEnv")
