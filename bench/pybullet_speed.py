"""How fast the PyBullet world runs: a simulated participant against bare stepping.

Prints simulated seconds per wall second of (1) one whole simulated participant (the
protocol's sets x set_seconds of episodes, run by core/episode.py's run_episode with a
learning human profile) in the pybullet world, (2) a bare `stepSimulation()` loop over the
same scene in the same process (built and reset: the robot home holding the object, the hand
at rest), and their ratio. It also prints (3) the rate of the stepSimulation calls inside the
participant's run (the same scene in the very states the participant went through, which
step more slowly than the scene at rest: hands in contact, grasps, motors tracking), and our
loop against that.
Targets (issue 3): the participant >= 50x real time; our loop >= 0.5x the bare stepping rate.

    /tmp/venv/bin/python bench/pybullet_speed.py [--protocol thesis] [--profile taker] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
import time

from colearn_cli.core.agent import make_agent
from colearn_cli.core.episode import run_episode
from colearn_cli.core.humans import make_profile_human
from colearn_cli.core.protocol import load_protocol
from colearn_cli.core.signals import DetectRules
from colearn_cli.wiring import streams
from colearn_cli.worlds.pybullet import DT, make_pybullet_world


def participant(
    protocol_name: str, profile: str, seed: int
) -> tuple[float, float, float, int, int]:
    """(simulated s, wall s, wall s inside stepSimulation, episodes, successes) of one participant."""
    protocol = load_protocol(protocol_name)
    rngs = streams(seed, 0)
    world = make_pybullet_world(
        protocol, make_profile_human(profile), rngs.world, human_rng=rngs.human
    )
    agent = make_agent(protocol, rngs.agent)
    rules = DetectRules.from_protocol(protocol)
    episodes = successes = 0
    wall0, sim0 = time.perf_counter(), world.now()
    for _ in range(protocol.sets):
        set_start = world.now()
        while world.now() - set_start < protocol.set_seconds:
            res = run_episode(world, agent, protocol, rules)
            episodes += 1
            successes += res.success
    wall, sim = time.perf_counter() - wall0, world.now() - sim0
    physics = world.physics_wall_s
    r = world.reach_report()
    print(
        f"IK: {r['solutions']} solutions, worst reach error {r['max_position_error_m'] * 1000:.3f} mm, "
        f"{math.degrees(r['max_rotation_error_rad']):.3f} deg"
    )
    world.close()
    return sim, wall, physics, episodes, successes


def bare(protocol_name: str, seconds: float) -> tuple[float, float]:
    """(simulated s, wall s) of plain stepSimulation() over the same scene."""
    protocol = load_protocol(protocol_name)
    rngs = streams(0, 0)
    world = make_pybullet_world(
        protocol, make_profile_human("taker"), rngs.world, human_rng=rngs.human
    )
    world.reset()
    n = int(seconds / DT)
    wall0 = time.perf_counter()
    world.bare_steps(n)
    wall = time.perf_counter() - wall0
    world.close()
    return n * DT, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--protocol", default="thesis")
    ap.add_argument("--profile", default="taker")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--bare-seconds", type=float, default=300.0)
    args = ap.parse_args()
    sim, wall, physics, episodes, successes = participant(args.protocol, args.profile, args.seed)
    ours = sim / wall
    print(
        f"participant ({args.protocol}, {args.profile}): {sim:.0f} simulated s in {wall:.1f} wall s "
        f"= {ours:.1f}x real time; {episodes} episodes, {successes} successes (target >= 50x)"
    )
    bsim, bwall = bare(args.protocol, args.bare_seconds)
    base = bsim / bwall
    print(
        f"bare stepSimulation: {bsim:.0f} simulated s in {bwall:.1f} wall s = {base:.1f}x real time"
    )
    print(f"ratio ours/bare: {ours / base:.2f} (target >= 0.5)")
    inner = sim / physics
    print(
        f"stepSimulation inside the participant's run: {inner:.1f}x real time; "
        f"ratio ours/that: {ours / inner:.2f}"
    )


if __name__ == "__main__":
    main()
