"""Phases: the loop that drives a robot with a controller, one action at a time.

:func:`loop_step` is SPEC §1 in five stages; a :class:`Phase` repeats it until a stop rule,
hands every :class:`~cnnav.records.StepRecord` to the recorders and stops cleanly on Ctrl-C
(the result says ``interrupted``; what was done is kept).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from cnnav import signals
from cnnav.config import LearningConfig
from cnnav.errors import CnnavError
from cnnav.model.controller import Controller
from cnnav.records import Recorder, StepRecord
from cnnav.robot.interface import Reading, Robot


def loop_step(robot: Robot, controller: Controller, reading: Reading, step: int,
              phase: str) -> StepRecord:
    """One action: perceive and select, act, sense, reward and learn, record."""
    decision = controller.decide(reading)           # stimuli -> SN -> pattern -> weights -> A_F
    robot.act(decision.action)                      # rotate by A_F, then move forward
    after = robot.sense()                           # the world after the action
    outcome = controller.observe(decision, after)   # RF, DRF -> efferent / afferent learning
    return StepRecord(step=step, phase=phase, before=reading, decision=decision,
                      outcome=outcome, n_patterns=len(controller.patterns), after=after)


@dataclass
class PhaseResult:
    """What a phase did. ``stop_reason``: done (every target found), max_actions (the cap),
    sigma or targets (:class:`LearningStop`), interrupted (Ctrl-C), error (``error`` ended it,
    e.g. a lost robot link). ``collisions``: contact events (actions in which a contact began,
    ``Reading.new_contact``, the paper's count); ``contact_actions``: actions in contact
    (``Reading.collided``)."""

    actions: int = 0
    targets_found: list[int] = field(default_factory=list)
    found_at: list[int] = field(default_factory=list)
    collisions: int = 0
    contact_actions: int = 0
    done: bool = False
    stop_reason: str = "max_actions"
    last_reading: Reading | None = None
    #: the error that ended the phase early (e.g. the robot's link was lost), to re-raise
    #: once what was done is saved
    error: CnnavError | None = None

    @property
    def interrupted(self) -> bool:
        return self.stop_reason == "interrupted"


class LearningStop:
    """SPEC §5's stop rules: mean sigma of the patterns used over the last ``stop_window``
    actions below ``stop_sigma``, or ``stop_targets`` targets found (``targets_before``: found
    by the run this one resumes). An action of the bumper reflex used no pattern: it is not
    in the window."""

    def __init__(self, cfg: LearningConfig, targets_before: int = 0,
                 window: tuple[tuple[float, ...], float] | None = None):
        self.cfg = cfg
        self.targets_before = targets_before
        self._sigmas: deque[float] = deque(maxlen=cfg.stop_window)
        self._sum = 0.0
        if window is not None:  # the run resumed: its window and running sum, as they were
            sigmas, total = window
            self._sigmas.extend(sigmas)
            self._sum = total if len(sigmas) <= cfg.stop_window else sum(self._sigmas)

    def __call__(self, rec: StepRecord, result: PhaseResult) -> str | None:
        if not rec.decision.reflex:  # the bumper reflex drove it: no pattern was used
            sigma = rec.decision.sigma * self.cfg.lam  # the pattern's sigma after this use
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
    def window(self) -> tuple[tuple[float, ...], float]:
        """The sigmas of the window and their running sum (to resume with)."""
        return tuple(self._sigmas), self._sum

    @property
    def mean_sigma(self) -> float:
        return self._sum / len(self._sigmas) if self._sigmas else float("nan")


class StopRequest:
    """The SIGINT handler of a process whose owner decides when it stops (a pool worker of
    :mod:`cnnav.jobs.executor`): a Ctrl-C only records that a stop was asked for. A phase
    loop that runs, or starts, afterwards in this process stops after its current action
    (before its first one if it starts later), and a repeated Ctrl-C does not interrupt it at
    once: the owner does that, by ending the process."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        self.requested = True


class _DeferredInterrupt:
    """The first Ctrl-C (SIGINT) only asks the loop to stop after the current action, so the
    model, the log and the summary agree on what was done; a second one interrupts at once.
    SIGTERM too, where it stands for a Ctrl-C (the ``cnnav`` command's
    :func:`cnnav.signals.stop_signals`; elsewhere, in a pool or Ray worker, it keeps its
    own meaning); the signal taken is recorded there (:func:`cnnav.signals.note`).
    Installed only in the main thread (signal handlers live there), and not for a real robot
    (``robot.defer_interrupts`` False), which Ctrl-C must stop at once. Under a
    :class:`StopRequest` (a pool worker) it takes over a request made before the loop started
    and never interrupts at once."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.requested = False
        self._previous: dict[int, object] = {}

    def _handler(self, signum, frame):
        previous = self._previous.get(signum)
        if isinstance(previous, StopRequest):
            previous.requested = self.requested = True
            return
        signals.note(previous, signum)
        if self.requested:
            raise signals.Interrupted(signum)
        self.requested = True
        what = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        sys.stderr.write(f"\nstopping after this action ({what} again to stop at once)\n")

    def __enter__(self):
        if self.enabled and threading.current_thread() is threading.main_thread():
            taken = [signal.SIGINT]
            if signals.installed(signal.SIGTERM) is not None:
                taken.append(signal.SIGTERM)
            self._previous = {s: signal.signal(s, self._handler) for s in taken}
            if isinstance(self._previous[signal.SIGINT], StopRequest):
                self.requested = self._previous[signal.SIGINT].requested
        return self

    def __exit__(self, *exc):
        for s, h in self._previous.items():
            signal.signal(s, h)
        self._previous = {}
        return False


#: a stop rule: the reason to stop after this record, or None to go on
StopRule = Callable[[StepRecord, PhaseResult], str | None]
#: called after every record with the result so far
Progress = Callable[[StepRecord, PhaseResult], None]


@dataclass
class Phase:
    """A learn or test phase: ``controller`` drives ``robot`` for at most ``max_actions``
    actions, from the reading just after the reset, numbering them from ``first_step`` (a
    resumed run), handing each record to the ``recorders`` and to ``progress``, until the
    robot is done, the ``stop`` rule says why, the cap or Ctrl-C. ``checkpoint`` is called
    after every action the phase goes on from (after the stop rule); ``prev_rotation_deg``:
    the last rotation of the run it resumes [deg], ``prev_reflex``: the bumper reflex drove
    it."""

    robot: Robot
    controller: Controller
    name: str
    max_actions: int
    recorders: Sequence[Recorder] = ()
    stop: StopRule | None = None
    progress: Progress | None = None
    first_step: int = 0
    checkpoint: Progress | None = None
    prev_rotation_deg: float = 0.0
    prev_reflex: bool = False

    def run(self, reading: Reading) -> PhaseResult:
        """Drive the robot from ``reading``; a lost link (CnnavError) ends the phase with
        ``stop_reason`` error and the error in the result."""
        result = PhaseResult(last_reading=reading)
        self.controller.start(reading, self.prev_rotation_deg, self.prev_reflex)
        try:
            with _DeferredInterrupt(getattr(self.robot, "defer_interrupts", True)) as ctrl_c:
                self._loop(reading, result, ctrl_c)
        except KeyboardInterrupt:
            result.stop_reason = "interrupted"
        except CnnavError as exc:  # a lost robot link: stop, let the job save, then report
            result.stop_reason, result.error = "error", exc
        return result

    def _loop(self, reading: Reading, result: PhaseResult, ctrl_c: _DeferredInterrupt) -> None:
        """Steps until done, a stop rule, the cap or Ctrl-C."""
        result.stop_reason = "max_actions"
        step = self.first_step
        while result.actions < self.max_actions:
            if ctrl_c.requested:
                result.stop_reason = "interrupted"
                return
            rec = loop_step(self.robot, self.controller, reading, step, self.name)
            reading = rec.after
            result.actions += 1
            result.last_reading = reading
            result.collisions += int(reading.new_contact)
            result.contact_actions += int(reading.collided)
            for t in reading.targets_found:
                result.targets_found.append(t)
                result.found_at.append(step)
            for r in self.recorders:
                r.record(rec)
            if self.progress is not None:
                self.progress(rec, result)
            step += 1
            if reading.done:
                result.done, result.stop_reason = True, "done"
                return
            reason = self.stop(rec, result) if self.stop is not None else None
            if reason:
                result.stop_reason = reason
                return
            if self.checkpoint is not None:
                self.checkpoint(rec, result)
        if ctrl_c.requested:
            result.stop_reason = "interrupted"


def run_phase(robot: Robot, controller: Controller, reading: Reading, *, name: str = "test",
              max_actions: int, recorders: Sequence[Recorder] = (), stop: StopRule | None = None,
              progress: Progress | None = None, first_step: int = 0) -> PhaseResult:
    """Run one :class:`Phase` from ``reading`` (just after ``robot.reset``): the function a
    script calls."""
    return Phase(robot, controller, name, max_actions, recorders, stop, progress,
                 first_step).run(reading)
