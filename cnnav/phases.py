"""Phases: the loop that drives a robot with a controller, one action at a time.

:func:`loop_step` is SPEC §1 in five stages; :func:`run_phase` repeats it until a stop rule,
hands every :class:`~cnnav.records.StepRecord` to the recorders and stops cleanly on Ctrl-C
(the result says ``interrupted``; what was done is kept).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from cnnav.config import LearningConfig
from cnnav.errors import CnnavError
from cnnav.model.controller import Controller
from cnnav.records import Recorder, StepRecord


def loop_step(robot, controller: Controller, reading, step: int, phase: str,
              forward_m: float) -> tuple:
    """One action: perceive and select, act, sense, reward and learn, record."""
    decision = controller.decide(reading)           # stimuli -> SN -> pattern -> weights -> A_F
    robot.act(decision.a_f, forward_m)              # rotate by A_F, then move forward
    after = robot.sense()                           # the world after the action
    outcome = controller.observe(decision, after)   # RF, DRF -> efferent / afferent learning
    return after, make_record(step, phase, reading, after, decision, outcome,
                              len(controller.patterns))


def make_record(step, phase, before, after, decision, outcome, n_patterns) -> StepRecord:
    rw = outcome.reward
    return StepRecord(
        step=step, time_s=after.time_s, phase=phase, before=before, after=after,
        stimuli=tuple(float(v) for v in decision.stimuli), sn=decision.sn, code=decision.code,
        new_pattern=decision.new_pattern, settled=decision.settled,
        settle_time=decision.settle_time,
        k=tuple(float(v) for v in decision.k), noise=tuple(float(v) for v in decision.noise),
        sigma=float(decision.sigma), a_o=decision.rotations[0], a_a=decision.rotations[1],
        a_p=decision.rotations[2], a_f=decision.a_f, rf=rw.rf, rf_o=rw.rf_o, rf_a=rw.rf_a,
        rf_p=rw.rf_p, r_f=rw.r_f, r_l=rw.r_l, r_r=rw.r_r, drf=outcome.drf,
        efferent=outcome.efferent, afferent=outcome.afferent, n_patterns=n_patterns,
    )


@dataclass
class PhaseResult:
    """What a phase did. ``stop_reason``: done, max_actions, sigma, targets, interrupted."""

    actions: int = 0
    targets_found: list[int] = field(default_factory=list)
    found_at: list[int] = field(default_factory=list)
    collisions: int = 0
    done: bool = False
    stop_reason: str = "max_actions"
    last_reading: object = None
    #: the error that ended the phase early (e.g. the robot's link was lost), to re-raise
    #: once what was done is saved
    error: CnnavError | None = None

    @property
    def interrupted(self) -> bool:
        return self.stop_reason == "interrupted"


class LearningStop:
    """SPEC §5's stop rules: mean sigma of the patterns used over the last ``stop_window``
    actions below ``stop_sigma``, or ``stop_targets`` targets found (``targets_before``: found
    by the run this one resumes)."""

    def __init__(self, cfg: LearningConfig, targets_before: int = 0):
        self.cfg = cfg
        self.targets_before = targets_before
        self._sigmas: deque[float] = deque(maxlen=cfg.stop_window)
        self._sum = 0.0

    def __call__(self, rec: StepRecord, result: PhaseResult) -> str | None:
        sigma = rec.sigma * self.cfg.lam  # the pattern's sigma after this use
        if len(self._sigmas) == self._sigmas.maxlen:
            self._sum -= self._sigmas[0]
        self._sigmas.append(sigma)
        self._sum += sigma
        if self.targets_before + len(result.targets_found) >= self.cfg.stop_targets:
            return "targets"
        if len(self._sigmas) == self._sigmas.maxlen and self._sum / len(self._sigmas) < self.cfg.stop_sigma:
            return "sigma"
        return None

    @property
    def mean_sigma(self) -> float:
        return self._sum / len(self._sigmas) if self._sigmas else float("nan")


class _DeferredInterrupt:
    """The first Ctrl-C (SIGINT) only asks the loop to stop after the current action, so the
    model, the log and the summary agree on what was done; a second one interrupts at once.
    Installed only in the main thread (signal handlers live there), and not for a real robot
    (``robot.defer_interrupts`` False), which Ctrl-C must stop at once."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.requested = False
        self._previous = None

    def _handler(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        sys.stderr.write("\nstopping after this action (Ctrl-C again to stop at once)\n")

    def __enter__(self):
        if self.enabled and threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


def run_phase(robot, controller: Controller, reading, *, phase: str, max_actions: int,
              forward_m: float, recorders: Iterable[Recorder] = (),
              stop: Callable[[StepRecord, PhaseResult], str | None] | None = None,
              progress: Callable[[StepRecord, PhaseResult], None] | None = None,
              first_step: int = 0) -> PhaseResult:
    """Drive ``robot`` from ``reading`` (just after reset) until done, a stop rule, the action
    cap or Ctrl-C. ``first_step`` numbers the actions of a resumed run."""
    recorders = list(recorders)
    result = PhaseResult(last_reading=reading)
    controller.start(reading)
    step = first_step
    try:
        with _DeferredInterrupt(getattr(robot, "defer_interrupts", True)) as ctrl_c:
            _loop(robot, controller, reading, result, recorders, phase, max_actions, forward_m,
                  stop, progress, step, ctrl_c)
    except KeyboardInterrupt:
        result.stop_reason = "interrupted"
    except CnnavError as exc:  # a lost robot link: stop, let the job save, then report
        result.stop_reason, result.error = "error", exc
    return result


def _loop(robot, controller, reading, result, recorders, phase, max_actions, forward_m, stop,
          progress, step, ctrl_c) -> None:
    """The body of :func:`run_phase`: steps until done, a stop rule, the cap or Ctrl-C."""
    result.stop_reason = "max_actions"
    while result.actions < max_actions:
        if ctrl_c.requested:
            result.stop_reason = "interrupted"
            return
        reading, rec = loop_step(robot, controller, reading, step, phase, forward_m)
        result.actions += 1
        result.last_reading = reading
        result.collisions += int(reading.collided)
        for t in reading.targets_found:
            result.targets_found.append(t)
            result.found_at.append(step)
        for r in recorders:
            r.record(rec)
        if progress is not None:
            progress(rec, result)
        step += 1
        if reading.done:
            result.done, result.stop_reason = True, "done"
            return
        reason = stop(rec, result) if stop is not None else None
        if reason:
            result.stop_reason = reason
            return
    if ctrl_c.requested:
        result.stop_reason = "interrupted"
