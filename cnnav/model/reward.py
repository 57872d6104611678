"""The motivation layer (SPEC §7, Eqs. 2-3): reward RF and its per-sensor components.

``RF = h_o RF_o + h_a RF_a + h_p RF_p`` with
``RF_o = -|A_F(t-1)| / max_turn``, ``RF_a = r_F + r_L + r_R``,
``r_i = -exp(-gain (d_i + 1))`` on the scaled distances d_i, and
``RF_p = -|p_true| / 180`` (p_true the true bearing of the active target [deg]).

The task reward (:func:`task_reward`, cnnav's, not the paper's; docs/baselines.md) pays for the
task itself: a bonus per target found, the progress along the geodesic distance to the active
target, a penalty per contact event and a cost per action. Its ground truth, the geodesic
progress, comes from the arena (a :class:`TaskGround`, :class:`cnnav.robot.geodesic.GeodesicField`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from cnnav.config import ExperimentConfig, RewardConfig, TaskRewardConfig
from cnnav.model.rdcnn import STIMULUS_NAMES
from cnnav.model.stimuli import scale_distance
from cnnav.quantities import quantity
from cnnav.robot.interface import Reading

#: the afferent components (§2.3.4) and the index of the stimulus (SN) each one trains:
#: o -> O, F -> F, L -> L, R -> R, p -> P
COMPONENT_SN = {c: STIMULUS_NAMES.index(s)
                for c, s in (("o", "O"), ("F", "F"), ("L", "L"), ("R", "R"), ("p", "P"))}


@dataclass(frozen=True, slots=True)
class Reward:
    """RF and its parts. ``rf_o, rf_a, rf_p`` unweighted; ``r_f, r_l, r_r`` parts of rf_a."""

    rf: float = quantity("reward RF(t) after the action")
    rf_o: float = quantity("optomotor reward term RF_o (unweighted)")
    rf_a: float = quantity("avoidance reward term RF_a (unweighted)")
    rf_p: float = quantity("phonotaxis reward term RF_p (unweighted)")
    r_f: float = quantity("avoidance part of the front pair")
    r_l: float = quantity("avoidance part of the left pair")
    r_r: float = quantity("avoidance part of the right pair")

    def weighted_components(self, cfg: RewardConfig) -> dict[str, float]:
        """h_c RF_c per afferent component c in (o, F, L, R, p)."""
        return {
            "o": cfg.h_o * self.rf_o,
            "F": cfg.h_a * self.r_f,
            "L": cfg.h_a * self.r_l,
            "R": cfg.h_a * self.r_r,
            "p": cfg.h_p * self.rf_p,
        }


def obstacle_term(d_scaled: float, gain: float = 8.0) -> float:
    """r_i = -exp(-gain (d + 1)) for a scaled distance d in [-1, 1] (-1 at contact)."""
    return -math.exp(-gain * (d_scaled + 1.0))


def reward(prev_rotation_deg: float, d_scaled: tuple[float, float, float],
           target_bearing_deg: float | None, max_turn_deg: float, cfg: RewardConfig) -> Reward:
    """RF(t) after an action.

    prev_rotation_deg : the rotation just executed, A_F(t-1) from the new step's view [deg]
    d_scaled          : scaled F, L, R distances after the action
    target_bearing_deg: true bearing of the active target [deg]; None (no target) counts 0
    """
    rf_o = -abs(prev_rotation_deg) / max_turn_deg
    r_f, r_l, r_r = (obstacle_term(d, cfg.obstacle_gain) for d in d_scaled)
    rf_a = r_f + r_l + r_r
    rf_p = -abs(target_bearing_deg) / 180.0 if target_bearing_deg is not None else 0.0
    rf = cfg.h_o * rf_o + cfg.h_a * rf_a + cfg.h_p * rf_p
    return Reward(rf, rf_o, rf_a, rf_p, r_f, r_l, r_r)


def reading_reward(rotation_deg: float, reading, config: ExperimentConfig) -> Reward:
    """RF(t) of a robot ``reading`` taken after the rotation ``rotation_deg`` [deg] (A_F(t-1)
    from the new step's view): the sonar pairs scaled as the stimuli, the true bearing of the
    active target. What the controller and the Gymnasium environment reward."""
    s = config.robot.sonar
    d = tuple(scale_distance(v, s.min_m, s.max_m)
              for v in (reading.d_front, reading.d_left, reading.d_right))
    return reward(rotation_deg, d, reading.target_bearing_deg,
                  config.behaviours.max_turn_deg, config.reward)


def worst_component(now: Reward, before: Reward, cfg: RewardConfig,
                    among: tuple[str, ...] | None = None) -> str:
    """The component with the largest weighted decrease, argmin_c h_c (RF_c(t) - RF_c(t-1))
    (ties: first in o, F, L, R, p order); ``among``: only these components (default all)."""
    a = now.weighted_components(cfg)
    b = before.weighted_components(cfg)
    names = [c for c in a if among is None or c in among]
    return min(names, key=lambda c: a[c] - b[c])


class TaskGround(Protocol):
    """The ground truth of the task reward: how much an action brought the robot nearer the
    target active when it began, along the free space [m] (negative: farther)."""

    def progress_m(self, before: Reading, after: Reading) -> float: ...


def task_reward(found: int, progress_m: float, new_contact: bool,
                cfg: TaskRewardConfig) -> float:
    """The task reward of one action: ``target_bonus`` per target ``found``, plus
    ``progress_per_m`` times the geodesic ``progress_m`` [m], minus ``contact_penalty`` if a
    contact began (``new_contact``), minus ``step_cost``."""
    return (cfg.target_bonus * found + cfg.progress_per_m * progress_m
            - cfg.contact_penalty * float(new_contact) - cfg.step_cost)


def reading_task_reward(before: Reading, after: Reading, ground: TaskGround,
                        cfg: TaskRewardConfig) -> float:
    """:func:`task_reward` of the action from the reading ``before`` to ``after``."""
    return task_reward(len(after.targets_found), ground.progress_m(before, after),
                       after.new_contact, cfg)
