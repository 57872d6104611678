"""Where the emulated robots differ: MobileSim's maintained fork AMRISim, as measured against it
(issues 13 and 25), and a P3-AT's ARCOS firmware.

The AMRISim figures are those of its P3-AT model (Stage's ``p3at``: max speed 0.6 m/s and
0.75 rad/s, acceleration 0.3 m/s^2 and 1.74 rad/s^2, deceleration 0.6 m/s^2 and 1.74 rad/s^2;
sonars cast one ray each with 0.5 mm of uniform noise, 0.1-5 m) and what issue 25 measured
(commands act 0.1-0.2 s after they are sent, a SIM_STAT answer takes ~80 ms, up to ~150 ms;
the robot stops ~10 mm short of a wall, with stall bits while it tries to translate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cnnav.config import SonarSpec
from cnnav.p3at import codec

TRACK_M = 0.4  # the arcos emulator's virtual wheel track [m] (its wheel speeds)
#: L / R VEL per deg/s of rotation [mm/s per deg/s] of the P3-AT's DiffConvFactor (0.0034)
P3AT_WHEEL_MM_S_PER_DEG_S = math.radians(1.0) / codec.DIFF_CONV["p3at"]

#: the P3-AT's rear ring (sonars 8-15), as AMRISim's model places it [mm, mm, deg]
P3AT_REAR_SONARS = (
    SonarSpec(x_mm=-144, y_mm=-136, heading_deg=-90),
    SonarSpec(x_mm=-189, y_mm=-119, heading_deg=-130),
    SonarSpec(x_mm=-223, y_mm=-79, heading_deg=-150),
    SonarSpec(x_mm=-241, y_mm=-27, heading_deg=-170),
    SonarSpec(x_mm=-241, y_mm=27, heading_deg=170),
    SonarSpec(x_mm=-223, y_mm=79, heading_deg=150),
    SonarSpec(x_mm=-189, y_mm=119, heading_deg=130),
    SonarSpec(x_mm=-144, y_mm=136, heading_deg=90),
)


@dataclass(frozen=True, slots=True)
class Dynamics:
    """How the base follows VEL / RVEL: at most ``top_mm_s`` / ``top_deg_s`` whatever is
    asked, changing speed at ``accel_*`` (speeding up) and ``decel_*`` (slowing down), each
    command acting ``lag_s`` = (shortest, longest) [s] after it arrives (drawn uniformly).
    Units: [mm/s], [deg/s], [mm/s^2], [deg/s^2], [s]."""

    top_mm_s: float
    top_deg_s: float
    accel_mm_s2: float
    decel_mm_s2: float
    accel_deg_s2: float
    decel_deg_s2: float
    lag_s: tuple[float, float]


#: AMRISim's P3-AT (Stage model p3at, issue 25)
AMRISIM_P3AT = Dynamics(
    top_mm_s=600.0, top_deg_s=math.degrees(0.75), accel_mm_s2=300.0, decel_mm_s2=600.0,
    accel_deg_s2=math.degrees(1.74), decel_deg_s2=math.degrees(1.74), lag_s=(0.1, 0.2),
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class Profile:
    """Where MobileSim (AMRISim) and a P3-AT's ARCOS firmware differ.

    ``subclass``: SYNC2's (its DistConvFactor scales XPOS / YPOS); ``simulator``: SIM_SET_POSE,
    SIM_RESET, SIM_STAT are served; ``sonars``: numbered sonars, ``sonars_per_sip`` of them per
    SIP (0: all); ``sonar_flags``: FLAGS bits while the sonars are on; ``trailing``: the SIP's
    16 bytes after the sonar readings are filled (gripper, analog, digital in / out, battery,
    charge state, rotational velocity x 10, fault flags, lateral speed, temperature, state of
    charge; AMRISim's), else none; ``proportional``: MOVE / HEAD slow down in proportion to
    what remains (gains ``move_gain``, ``head_gain`` [1/s], at least ``head_min_rad_s``), else
    they end on the goal at full speed; ``whole_degrees``: THPOS carries the heading rounded to
    whole degrees; ``watchdog_stops``: silence for ``watchdog_s`` stops the robot (else a
    warning only); ``hangs_up``: CLOSE closes the TCP connection, and a disconnect stops the
    robot and gives the next client a fresh one at the start pose; ``clients``: TCP clients
    served at once, each with a robot of its own at home (AMRISim's; 1: a second one is turned
    away); ``idle_s``: a client that sends nothing this long is disconnected [s]; ``bumpers``:
    the bumper segments the body's contacts press (:mod:`cnnav.robot.bumpers`) are reported
    besides the stall bits; ``wheel_mm_s_per_deg_s``: L / R VEL per
    deg/s of rotation.

    ``stage``: the Stage way of moving (AMRISim): the base follows :class:`Dynamics`
    ``dynamics`` with lagged commands, and moves kinematically: a translation that would bring
    the body within ``stop_short_mm`` of a wall is refused (the robot stops that short, its
    velocity zeroed, stall bits set while it tries to translate), a rotation is never refused,
    nothing slides, and a SIM_SET_POSE into a wall is accepted (the robot is then stuck);
    sonars are one ray each with uniform noise of +-``sonar_noise_mm`` within ``sonar_range_m``.
    Else (arcos) the pymunk world's physics drives the body at once (it slides along walls) and
    the sonars are the simulator's beams. ``sim_stat_delay_s``: (shortest, longest) time to
    answer a SIM_STAT [s].
    """

    name: str
    subclass: str
    simulator: bool
    sonars: int
    sonars_per_sip: int
    sonar_flags: int
    trailing: bool
    proportional: bool
    whole_degrees: bool
    watchdog_stops: bool
    hangs_up: bool
    clients: int
    idle_s: float
    bumpers: bool
    wheel_mm_s_per_deg_s: float
    stage: bool = False
    dynamics: Dynamics | None = None
    stop_short_mm: float = 10.0
    sonar_noise_mm: float = 0.5
    sonar_range_m: tuple[float, float] = (0.1, 5.0)
    sim_stat_delay_s: tuple[float, float] = (0.0, 0.0)
    move_gain: float = 0.4
    head_gain: float = 1.0
    head_min_rad_s: float = 0.007


PROFILES = {
    "mobilesim": Profile(
        "mobilesim", "p3at", simulator=True, sonars=16, sonars_per_sip=0, sonar_flags=0x1E,
        trailing=True, proportional=True, whole_degrees=True, watchdog_stops=False,
        hangs_up=True, clients=8, idle_s=60.0, bumpers=False,
        wheel_mm_s_per_deg_s=P3AT_WHEEL_MM_S_PER_DEG_S, stage=True, dynamics=AMRISIM_P3AT,
        sim_stat_delay_s=(0.01, 0.15),
    ),
    "arcos": Profile(
        "arcos", "p3at-sh", simulator=False, sonars=8, sonars_per_sip=3, sonar_flags=0x02,
        trailing=False, proportional=False, whole_degrees=False, watchdog_stops=True,
        hangs_up=False, clients=1, idle_s=10.0, bumpers=True,
        wheel_mm_s_per_deg_s=P3AT_WHEEL_MM_S_PER_DEG_S,
    ),
}  # fmt: skip


def profile_named(name: str) -> Profile:
    """The profile ``name``; ValueError naming the known ones."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(
            f"unknown emulator profile {name!r}: expected one of {', '.join(PROFILES)}"
        ) from None
