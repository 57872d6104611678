"""The phase loop on a scripted robot: what reaches ``robot.act``, records, stop reasons."""

from __future__ import annotations

import dataclasses
import os
import signal

import numpy as np
import pytest

from cnnav.config import ExperimentConfig
from cnnav.errors import CnnavError
from cnnav.model.controller import Controller
from cnnav.model.policies import make_policy
from cnnav.phases import LearningStop, Phase, PhaseResult, loop_step, run_phase
from cnnav.records import StepRecord
from cnnav.robot.interface import Action, Pose, Reading, Robot

CFG = ExperimentConfig()


def reading(t: float = 0.0, found=(), done=False, collided=False, new_contact=None) -> Reading:
    """A scripted reading; ``new_contact`` defaults to ``collided``."""
    return Reading(
        d_front=2.0,
        d_left=0.8,
        d_right=3.0,
        sonar=(5.0,) * 8,
        target_detected=True,
        target_phase_deg=25.0,
        target_distance_m=1.5,
        pose=Pose(1.0, 1.0, 0.0),
        target_bearing_deg=25.0,
        target_xy=(2.0, 2.0),
        active_target=1,
        collided=collided,
        new_contact=collided if new_contact is None else new_contact,
        targets_found=tuple(found),
        done=done,
        time_s=t,
    )


class ScriptedRobot(Robot):
    """Keeps every action it is given; senses the next reading of ``script``."""

    def __init__(self, script: list[Reading], fail_at: int | None = None):
        self.script = list(script)
        self.fail_at = fail_at
        self.actions: list[Action] = []
        self._closed = False

    def reset(self, *, rng, pose=None, targets=None) -> Reading:
        return reading()

    def sense(self) -> Reading:
        return self.script[len(self.actions) - 1]

    def act(self, action: Action) -> None:
        if self.fail_at is not None and len(self.actions) == self.fail_at:
            raise CnnavError("link lost")
        self.actions.append(action)

    def close(self) -> None:
        self._closed = True

    @property
    def closed(self) -> bool:
        return self._closed


class Keep:
    def __init__(self):
        self.recs: list[StepRecord] = []

    def record(self, rec: StepRecord) -> None:
        self.recs.append(rec)

    def close(self) -> None:
        pass


def phase(robot, policy="fixed", cfg=CFG, **kw) -> tuple[Phase, Keep]:
    keep = Keep()
    ctl = Controller(cfg, np.random.default_rng(0), make_policy(policy, cfg))
    return Phase(robot, ctl, "test", recorders=[keep], **kw), keep


def test_the_decisions_action_is_what_the_robot_executes():
    cfg = CFG.model_copy(
        update={"behaviours": CFG.behaviours.model_copy(update={"forward_m": 0.3})}
    )
    robot = ScriptedRobot([reading(t=0.5 * (i + 1)) for i in range(6)])
    p, keep = phase(robot, cfg=cfg, max_actions=6)
    result = p.run(robot.reset(rng=None))
    assert result.actions == 6 and result.stop_reason == "max_actions"
    assert robot.actions == [r.decision.action for r in keep.recs]
    assert all(isinstance(a, Action) and a.forward_m == 0.3 for a in robot.actions)
    f = cfg.behaviours.fixed
    for rec, a in zip(keep.recs, robot.actions, strict=True):
        a_o, a_a, a_p = rec.decision.rotations
        want = np.clip(f.k_o * a_o + f.k_a * a_a + f.k_p * a_p, -90, 90)
        assert a.rotation_deg == pytest.approx(want)
    assert [r.step for r in keep.recs] == list(range(6))
    assert [r.after.time_s for r in keep.recs] == [0.5 * (i + 1) for i in range(6)]
    assert keep.recs[1].before is keep.recs[0].after  # each decision sees the last reading


def test_loop_step_is_one_record_of_the_five_stages():
    robot = ScriptedRobot([reading(t=0.7)])
    ctl = Controller(CFG, np.random.default_rng(0), make_policy("random", CFG))
    start = robot.reset(rng=None)
    ctl.start(start)
    rec = loop_step(robot, ctl, start, 41, "learn")
    assert (rec.step, rec.phase, rec.before, rec.after) == (41, "learn", start, robot.script[0])
    assert robot.actions == [rec.decision.action]
    assert rec.n_patterns == len(ctl.patterns) == 1 and rec.decision.new_pattern
    assert ctl.prev_reward is rec.outcome.reward


@pytest.mark.parametrize(
    ("script", "kw", "reason", "actions"),
    [
        ([reading(), reading(done=True), reading()], {}, "done", 2),
        (
            [reading()] * 5,
            {"stop": lambda rec, res: "sigma" if rec.step == 2 else None},
            "sigma",
            3,
        ),
        ([reading()] * 5, {}, "max_actions", 4),
    ],
)
def test_stop_reasons(script, kw, reason, actions):
    robot = ScriptedRobot(script)
    p, keep = phase(robot, max_actions=4, **kw)
    result = p.run(robot.reset(rng=None))
    assert (result.stop_reason, result.actions, len(keep.recs)) == (reason, actions, actions)
    assert result.done == (reason == "done")


def test_a_lost_link_ends_the_phase_with_the_error_and_keeps_what_was_done():
    robot = ScriptedRobot([reading(found=(1,), collided=True)] * 5, fail_at=2)
    p, keep = phase(robot, max_actions=5, first_step=100)
    result = p.run(robot.reset(rng=None))
    assert result.stop_reason == "error" and isinstance(result.error, CnnavError)
    assert result.actions == 2 and len(keep.recs) == 2
    assert result.found_at == [100, 101] and result.targets_found == [1, 1]
    assert result.collisions == 2 and result.last_reading is keep.recs[-1].after


def test_progress_sees_every_record_with_the_result_so_far():
    seen = []
    robot = ScriptedRobot([reading(found=(2,))] * 3)
    p, _ = phase(
        robot,
        max_actions=3,
        progress=lambda rec, res: seen.append((rec.step, len(res.targets_found))),
    )
    p.run(robot.reset(rng=None))
    assert seen == [(0, 1), (1, 2), (2, 3)]


def test_learning_stop_reads_the_decisions_sigma():
    cfg = CFG.learning.model_copy(update={"stop_window": 2, "stop_sigma": 0.05})
    stop = LearningStop(cfg)
    robot = ScriptedRobot([reading()])
    ctl = Controller(CFG, np.random.default_rng(0), make_policy("random", CFG))
    ctl.start(reading())
    rec = loop_step(robot, ctl, reading(), 0, "learn")
    low = dataclasses.replace(rec, decision=dataclasses.replace(rec.decision, sigma=0.01))
    res = PhaseResult()
    assert stop(rec, res) is None and stop(rec, res) is None  # sigma0 = 0.1: above
    assert stop(low, res) is None and stop(low, res) == "sigma"
    assert stop.mean_sigma == pytest.approx(0.01 * cfg.lam)


# --------------------------------------------------------------------------- LearningStop
_BASE: list[StepRecord] = []


def with_sigma(sigma: float) -> StepRecord:
    """A learn record whose decision used a pattern of this sigma (before its decay)."""
    if not _BASE:
        robot = ScriptedRobot([reading()])
        ctl = Controller(CFG, np.random.default_rng(0), make_policy("random", CFG))
        ctl.start(reading())
        _BASE.append(loop_step(robot, ctl, reading(), 0, "learn"))
    return dataclasses.replace(
        _BASE[0], decision=dataclasses.replace(_BASE[0].decision, sigma=sigma)
    )


def learning(**kw):
    return CFG.learning.model_copy(update=kw)


def found(n: int) -> PhaseResult:
    return PhaseResult(targets_found=list(range(n)))


def test_learning_stop_waits_for_a_full_window_of_decayed_sigmas():
    stop = LearningStop(learning(stop_window=3, stop_sigma=0.1, lam=0.5))
    assert np.isnan(stop.mean_sigma)
    res = found(0)
    # after decay: 0.2, 0.1, 0.05 -> means 0.2, 0.15, 0.35 / 3 = 0.1167 (not below 0.1)
    for sigma, mean in ((0.4, 0.2), (0.2, 0.15), (0.1, 0.35 / 3)):
        assert stop(with_sigma(sigma), res) is None
        assert stop.mean_sigma == pytest.approx(mean)
    # 0.01 pushes 0.2 out of the window: (0.1 + 0.05 + 0.01) / 3 = 0.0533
    assert stop(with_sigma(0.02), res) == "sigma"
    assert stop.mean_sigma == pytest.approx(0.16 / 3)


def test_learning_stop_sigma_rule_is_strict_and_slides():
    stop = LearningStop(learning(stop_window=2, stop_sigma=0.25, lam=1.0))
    res = found(0)
    assert stop(with_sigma(0.25), res) is None
    assert stop(with_sigma(0.25), res) is None  # mean 0.25 is not below 0.25
    assert stop(with_sigma(0.125), res) == "sigma"  # (0.25 + 0.125) / 2
    assert stop.mean_sigma == pytest.approx(0.1875)
    # a window not yet full never stops, however low
    early = LearningStop(learning(stop_window=3, stop_sigma=0.5, lam=1.0))
    assert early(with_sigma(0.0), res) is None and early(with_sigma(0.0), res) is None
    assert early.mean_sigma == 0.0 and early(with_sigma(0.0), res) == "sigma"


def test_learning_stop_counts_the_targets_of_the_run_it_resumes():
    stop = LearningStop(learning(stop_targets=5, stop_window=1, stop_sigma=0.0), targets_before=3)
    assert stop(with_sigma(0.1), found(1)) is None  # 3 + 1 < 5
    assert stop(with_sigma(0.1), found(2)) == "targets"  # 3 + 2
    fresh = LearningStop(learning(stop_targets=5, stop_window=1, stop_sigma=0.0))
    assert fresh(with_sigma(0.1), found(4)) is None and fresh(with_sigma(0.1), found(5))
    # already enough before: the first action stops; the targets rule comes first
    done = LearningStop(learning(stop_targets=2, stop_window=1, stop_sigma=1.0), 2)
    assert done(with_sigma(0.1), found(0)) == "targets"
    assert done.mean_sigma == pytest.approx(0.1 * CFG.learning.lam)


# --------------------------------------------------------------------------- the phase loop
def test_done_comes_before_the_stop_rule_and_the_stop_rule_sees_this_action():
    seen = []

    def stop(rec, res):
        seen.append((rec.step, res.actions, res.collisions))
        return "sigma"

    robot = ScriptedRobot([reading(done=True, found=(3,))])
    p, _ = phase(robot, max_actions=4, stop=stop)
    result = p.run(robot.reset(rng=None))
    assert (result.stop_reason, result.done, result.actions) == ("done", True, 1)
    assert seen == [] and result.found_at == [0] and result.targets_found == [3]
    robot = ScriptedRobot([reading(collided=True)] * 3)
    p, _ = phase(robot, max_actions=4, stop=stop, first_step=7)
    result = p.run(robot.reset(rng=None))
    assert result.stop_reason == "sigma" and seen == [(7, 1, 1)]


def test_counts_and_a_zero_cap():
    robot = ScriptedRobot([reading(collided=True, found=(1, 2)),
                           reading(collided=True, new_contact=False), reading(found=(4,))])
    p, _ = phase(robot, max_actions=3, first_step=10)
    result = p.run(robot.reset(rng=None))
    # one contact event (the first action), two actions in contact
    assert (result.actions, result.collisions, result.contact_actions) == (3, 1, 2)
    assert result.targets_found == [1, 2, 4] and result.found_at == [10, 10, 12]
    assert result.last_reading is robot.script[2] and not result.interrupted
    robot = ScriptedRobot([reading()])
    start = robot.reset(rng=None)
    result = run_phase(
        robot,
        Controller(CFG, np.random.default_rng(0), make_policy("fixed", CFG)),
        start,
        max_actions=0,
    )
    assert (result.actions, result.stop_reason, result.last_reading) == (0, "max_actions", start)
    assert robot.actions == []


def _sigint_twice(said: list):
    """A progress callback that sends two Ctrl-Cs in one action, noting in ``said`` what ran
    after each."""

    def twice(rec, res):
        os.kill(os.getpid(), signal.SIGINT)
        said.append("first deferred")
        os.kill(os.getpid(), signal.SIGINT)
        said.append("second deferred")

    return twice


def _sigint_at(step: int, after: list):
    def progress(rec, res):
        if rec.step == step:
            os.kill(os.getpid(), signal.SIGINT)
            after.append(rec.step)  # reached only if the signal did not interrupt

    return progress


def test_the_first_ctrl_c_stops_after_the_action_the_second_at_once():
    before = signal.getsignal(signal.SIGINT)
    after: list[int] = []
    robot = ScriptedRobot([reading()] * 5)
    p, keep = phase(robot, max_actions=5, progress=_sigint_at(1, after))
    result = p.run(robot.reset(rng=None))
    assert (result.stop_reason, result.actions, len(keep.recs)) == ("interrupted", 2, 2)
    assert result.interrupted and after == [1]
    assert signal.getsignal(signal.SIGINT) is before  # the handler is put back

    said: list[str] = []

    twice = _sigint_twice(said)

    robot = ScriptedRobot([reading()] * 5)
    p, _ = phase(robot, max_actions=5, progress=twice)
    result = p.run(robot.reset(rng=None))
    assert (result.stop_reason, result.actions, said) == ("interrupted", 1, ["first deferred"])
    assert signal.getsignal(signal.SIGINT) is before


def test_a_real_robot_is_interrupted_at_once():
    # Python's own Ctrl-C handler, whatever this process inherited
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        after: list[int] = []
        robot = ScriptedRobot([reading()] * 5)
        robot.defer_interrupts = False
        p, _ = phase(robot, max_actions=5, progress=_sigint_at(1, after))
        result = p.run(robot.reset(rng=None))
    finally:
        signal.signal(signal.SIGINT, previous)
    assert (result.stop_reason, result.actions, after) == ("interrupted", 2, [])


def test_under_a_stop_request_a_worker_stops_after_the_action_and_keeps_a_late_loop_short():
    """A pool worker (cnnav.jobs.executor) records Ctrl-C in a StopRequest: two Ctrl-Cs in a
    phase (a terminal's and the parent's forwarded one) stop it after the action, never at
    once; a request made before a loop starts stops that loop before its first action."""
    from cnnav.phases import StopRequest

    request = StopRequest()
    previous = signal.signal(signal.SIGINT, request)
    try:
        said: list[str] = []

        twice = _sigint_twice(said)

        robot = ScriptedRobot([reading()] * 5)
        p, keep = phase(robot, max_actions=5, progress=twice)
        result = p.run(robot.reset(rng=None))
        assert (result.stop_reason, result.actions, len(keep.recs)) == ("interrupted", 1, 1)
        assert said == ["first deferred", "second deferred"]
        assert signal.getsignal(signal.SIGINT) is request and request.requested
        # the request outlives the phase: a loop started after it does not act
        robot = ScriptedRobot([reading()] * 5)
        p, keep = phase(robot, max_actions=5)
        result = p.run(robot.reset(rng=None))
        assert (result.stop_reason, result.actions, keep.recs) == ("interrupted", 0, [])
        assert robot.actions == []
        # without a request, a loop in a worker runs to its end
        signal.signal(signal.SIGINT, StopRequest())
        robot = ScriptedRobot([reading()] * 5)
        p, _ = phase(robot, max_actions=3)
        assert p.run(robot.reset(rng=None)).stop_reason == "max_actions"
    finally:
        signal.signal(signal.SIGINT, previous)
