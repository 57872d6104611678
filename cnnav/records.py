"""What the loop hands to recorders: one :class:`StepRecord` per action.

Recording is kept out of the model: the controller returns plain values, the phase loop packs
them into a ``StepRecord`` and passes it to every :class:`Recorder` (MCAP log, learning curves,
...). Model code never imports a log or plot library.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from cnnav.robot.interface import Reading


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One action of a learn or test phase.

    step      : action index from 0 [action]
    time_s    : simulated time after the action [s]
    phase     : "learn" or "test"
    before    : the reading the decision was made on (pose before the action)
    after     : the reading after the action (pose, sonar, collided, targets_found, done)
    stimuli   : scaled stimuli F, L, R, T, O, P in [-1, 1]
    sn        : sensing-neuron outputs (initial conditions of the six cells) [state]
    code      : RD-CNN pattern code (16-bit); ``new_pattern`` if first seen now
    settled, settle_time : RD-CNN settle flag and time [time units of Eq. 1]
    k         : weights (k_o, k_a, k_p) of the pattern, as used
    noise     : exploration noise (g_o, g_a, g_p) added to k (zeros outside learning)
    sigma     : the pattern's exploration std when used [weight]
    a_o, a_a, a_p : behaviour rotations [deg]; a_f : final rotation executed [deg]
    rf        : reward RF(t) after the action; rf_o, rf_a, rf_p its terms (unweighted);
                r_f, r_l, r_r the avoidance parts; drf = RF(t) - RF(t-1)
    efferent  : the motor map moved k (DRF > b_q)
    afferent  : the reward component whose SN was perturbed ("o", "F", "L", "R", "p") or None
    n_patterns : patterns in the pattern vector after the action [count]
    """

    step: int
    time_s: float
    phase: str
    before: Reading
    after: Reading
    stimuli: tuple[float, ...]
    sn: tuple[float, ...]
    code: int
    new_pattern: bool
    settled: bool
    settle_time: float
    k: tuple[float, float, float]
    noise: tuple[float, float, float]
    sigma: float
    a_o: float
    a_a: float
    a_p: float
    a_f: float
    rf: float
    rf_o: float
    rf_a: float
    rf_p: float
    r_f: float
    r_l: float
    r_r: float
    drf: float
    efferent: bool
    afferent: str | None
    n_patterns: int


class Recorder(Protocol):
    """Receives the run's records. ``close`` must leave a complete, valid output."""

    def record(self, rec: StepRecord) -> None: ...

    def close(self) -> None: ...
