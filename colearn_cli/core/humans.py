"""Simulated participants: the HumanModel contract and the six built-in profiles, one a thesis team.

The contract lives in core/human_model.py, the learning human in core/human_profiles.py; this
module names the profiles. Each stands for one of the six teams of the thesis' results
(section V); protocols/profiles/thesis_teams.toml writes that team's pattern down as checks,
and `colearn profiles check` runs them. The mistake chances and the moments of a change of
mind were chosen by bench/calibrate_profiles.py (a seeded search; docs/profiles.md).
"""

from __future__ import annotations

from colearn_cli.core.human_model import (
    AT_HUMAN,
    HOME,
    MOVING,
    HumanModel,
    Intent,
    Perception,
)
from colearn_cli.core.human_profiles import (
    CATCH,
    PULL,
    STRATEGIES,
    TAKE,
    LearningHuman,
    Profile,
)

# Set 3 of the thesis protocol begins near episode 45 and set 4 near episode 67 (about 22
# episodes a set): the changes of mind the thesis places there are given in episodes.
SET3: int = 48
SET4: int = 70
#: the people of teams B, D and F found the object by touch while their eyes stayed on the
#: asteroid (thesis V-E): slower to respond to what the robot does than one who looks
TACTILE_REACTION_S: float = 0.5
#: a change of mind between the last two sets shows in set 4 once the robot has followed it
LATE_SET3: int = SET4 - 4

PROFILES: dict[str, Profile] = {
    p.name: p
    for p in (
        Profile(
            "trainer",
            "team A: catches only what the robot lets go, never takes without permission; "
            "teaches the robot to drop in sets 1-2 (leaves half of what it serves lying), and "
            "from set 3 keeps a palm down to teach it to serve",
            team="A",
            strategies=(CATCH,),
            prior=(("catch/up", 12.0), ("catch/down", 9.0)),
            learning_rate=0.25,
            temperature=2.0,
            patience_s=None,
            never_grasps_uninvited=True,
            adapts_palm_until=SET3,
            leaves_served=0.5,
            keeps_palm_down=0.7,
            lapse_rate=0.05,
            absent=0.1,
            late=0.15,
            early_release=0.15,
            practice=0.97,
        ),
        Profile(
            "puller",
            "team B: catching does not work for this person; pulls the object, and in the last "
            "set prefers to take it from a half-open hand",
            team="B",
            strategies=(PULL, TAKE),
            prior=(("pull/down", 14.0), ("pull/up", 6.0), ("take/down", 6.0), ("take/up", 2.0)),
            learning_rate=0.1,
            temperature=2.5,
            patience_s=2.0,
            takes_from_open_palm=False,
            reaction_mean=TACTILE_REACTION_S,
            pulls_closed_only=True,
            prefer_after=LATE_SET3,
            prefer=TAKE,
            lapse_rate=0.05,
            absent=0.06,
            late=0.12,
            early_release=0.12,
            fumble=0.08,
            yank=0.12,
            practice=0.98,
        ),
        Profile(
            "taker",
            "team F: takes the object from a half-open hand, by feel; in the last set prefers to "
            "pull; loses the asteroid often at first",
            team="F",
            strategies=(TAKE, PULL),
            # appendix B, Figure B.6: the palm down (never up from set 3 on)
            palms=(False,),
            prior=(("take/down", 14.0), ("pull/down", 6.0)),
            learning_rate=0.03,
            temperature=2.5,
            patience_s=10.0,
            takes_from_open_palm=False,
            reaction_mean=TACTILE_REACTION_S,
            prefer_after=LATE_SET3,
            prefer=PULL,
            lapse_rate=0.2,
            absent=0.06,
            late=0.12,
            early_release=0.12,
            fumble=0.06,
            yank=0.1,
            practice=0.98,
        ),
        Profile(
            "overloaded",
            "team C: overloaded by the asteroid: loses it often, comes late or not at all, palm "
            "always up, never takes uninvited, and does not improve",
            team="C",
            strategies=(CATCH, PULL),
            palms=(True,),
            prior=(("catch/up", 8.0), ("pull/up", 8.0)),
            learning_rate=0.05,
            temperature=4.0,
            min_temperature=2.0,
            temperature_decay=0.995,
            reaction_mean=0.7,
            reaction_sd=0.25,
            enter_delay=(0.8, 4.0),
            catch_skill=0.95,
            never_grasps_uninvited=True,
            lapse_rate=0.45,
            absent=0.1,
            late=0.1,
            early_release=0.2,
            fumble=0.25,
            yank=0.2,
            practice=1.0,
        ),
        Profile(
            "switcher",
            "team D: learns faster than the robot; in the last set fails on purpose (lets go of "
            "anything but a release on a pull) to train the robot to wait for a pull",
            team="D",
            strategies=(TAKE, PULL),
            prior=(("take/up", 12.0), ("pull/up", 10.0), ("take/down", 6.0), ("pull/down", 6.0)),
            learning_rate=0.5,
            temperature=1.5,
            min_temperature=0.5,
            temperature_decay=0.9,
            switch_after=SET4,
            patience_s=3.0,
            takes_from_open_palm=False,
            reaction_mean=TACTILE_REACTION_S,
            lapse_rate=0.06,
            absent=0.1,
            late=0.15,
            early_release=0.1,
            fumble=0.1,
            yank=0.08,
            practice=0.85,
        ),
        Profile(
            "explorer",
            "team E: never settles: keeps trying all three strategies and both palms; loses the "
            "asteroid often, so the robot learns slowly",
            team="E",
            # the palm mostly down (appendix B, Figure B.5: the robot learned to serve a palm
            # held down and to drop into one held up, and kept both)
            prior=tuple(
                (f"{s}/{palm}", 8.0 if palm == "down" else 0.0)
                for s in STRATEGIES
                for palm in ("up", "down")
            ),
            learning_rate=0.03,
            temperature=25.0,
            min_temperature=25.0,
            temperature_decay=1.0,
            fidget=0.0,
            patience_s=2.0,
            takes_from_open_palm=False,
            reaction_mean=TACTILE_REACTION_S,
            pulls_closed_only=True,
            # appendix B, Figure B.5: team E failed the secondary task often in its first
            # episodes, so its robot seldom reached phase 2 (here throughout: practice 1, team
            # E did not improve); chosen by bench/calibrate_profiles.py. At 0.12 the robot
            # converged: top share 66 % in set 4, performance +7, over 120 event-world seeds
            lapse_rate=0.3,
            absent=0.06,
            late=0.12,
            early_release=0.12,
            fumble=0.1,
            yank=0.1,
            practice=1.0,
        ),
    )
}


def make_profile_human(name: str) -> LearningHuman:
    try:
        return LearningHuman(PROFILES[name])
    except KeyError:
        raise ValueError(
            f"unknown human profile {name!r}; allowed: {', '.join(PROFILES)}"
        ) from None


__all__ = [
    "AT_HUMAN",
    "CATCH",
    "HOME",
    "MOVING",
    "PROFILES",
    "PULL",
    "STRATEGIES",
    "TAKE",
    "HumanModel",
    "Intent",
    "LearningHuman",
    "Perception",
    "Profile",
    "make_profile_human",
]
