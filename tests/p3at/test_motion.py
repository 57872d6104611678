"""How the link plans an action's commands (cnnav.p3at.motion), as pure functions."""

from __future__ import annotations

import math

import pytest

from cnnav.config import LinkConfig
from cnnav.p3at import codec
from cnnav.p3at.arcos import AMRISIM_SETTINGS
from cnnav.p3at.motion import (
    Axis,
    ProgressWindow,
    nominal_s,
    plan_speed,
    ramp_travel,
    resolve_limits,
    setting_commands,
)
from cnnav.p3at.stage import ramp


def test_the_limits_are_the_robots_unless_the_config_sets_them():
    lim = resolve_limits(LinkConfig(), AMRISIM_SETTINGS)
    assert (lim.trans.top, lim.trans.accel, lim.trans.decel) == (500, 300, 300)
    assert (lim.rot.top, lim.rot.accel, lim.rot.decel) == (180, 100, 100)
    assert lim.source == "CONFIG" and lim.lag_s == 0.2
    own = LinkConfig(decel_mm_s2=600.0, accel_deg_s2=50.0, lag_s=0.1)
    lim = resolve_limits(own, AMRISIM_SETTINGS)
    assert (lim.trans.decel, lim.rot.accel, lim.lag_s) == (600, 50, 0.1)
    tops = codec.RobotMotion(1200, 300, 500, 200, 750, 100, 300, 300, 100, 100)  # a P3-AT
    lim = resolve_limits(LinkConfig(turn_deg_s=360, decel_mm_s2=900.0), tops, serial=True)
    assert (lim.rot.top, lim.trans.decel, lim.lag_s) == (300, 500, 0.05)  # capped at the tops
    lim = resolve_limits(LinkConfig(), None)  # no CONFIG: a firmware's defaults
    assert (lim.trans.decel, lim.rot.decel, lim.source) == (300, 100, "defaults")


def test_the_link_sends_the_tops_and_what_the_config_overrides():
    cfg = LinkConfig(decel_mm_s2=600.0, accel_deg_s2=50.0)
    sent = setting_commands(cfg, resolve_limits(cfg, AMRISIM_SETTINGS))
    assert sent == [codec.setv_cmd(500), codec.setrv_cmd(180), codec.seta_cmd(600, decel=True),
                    codec.setra_cmd(50)]  # fmt: skip
    assert codec.parse_command(sent[2][3:-2]) == (codec.Cmd.SETA, -600)
    assert setting_commands(LinkConfig(), resolve_limits(LinkConfig(), None))[2:] == []


def test_ramp_travel_and_nominal_times():
    assert ramp_travel(0.0, 100.0, 100.0, 200.0, 0.5) == pytest.approx((12.5, 50.0))
    assert ramp_travel(100.0, 0.0, 100.0, 200.0, 1.0) == pytest.approx((25.0, 0.0))
    assert ramp_travel(50.0, 50.0, 1.0, 1.0, 0.2) == pytest.approx((10.0, 50.0))
    axis = Axis(43.0, 100.0, 100.0)
    assert nominal_s(90.0, axis) == pytest.approx(90 / 43 + 0.43)  # a trapezoid
    assert nominal_s(4.0, axis) == pytest.approx(2 * math.sqrt(4 / 100))  # a triangle


def _drive(goal: float, *, believed: Axis, top: float, accel: float, decel: float,
           lag: float, plan_lag: float, floor: float, band: float) -> dict:
    """The servo's plan against a robot that follows commands ``lag`` [s] late, at most
    ``top``, at its own ``accel`` / ``decel``: SIPs every 0.1 s, 1 ms steps."""
    pos = v = t = 0.0
    sent, queue, active, commands, passed = 0.0, [], 0.0, [], 0.0
    while t < 20.0:
        r = goal - pos
        if abs(r) <= band and abs(v) < 1e-6 and sent == 0.0:
            return {"t": t, "r": r, "commands": commands, "passed": passed}
        u = 0.0 if r <= band else plan_speed(r, v, sent, believed, lag_s=plan_lag, cycle_s=0.1)
        if r > band and u < floor and abs(v) < floor:
            u = floor
        queue.append((t + lag, u))
        commands.append(u)
        sent = u
        for _ in range(100):
            t += 0.001
            while queue and queue[0][0] <= t:
                active = queue.pop(0)[1]
            v = ramp(v, max(-top, min(top, active)), accel, decel, 0.001)
            pos += v * 0.001
            passed = max(passed, pos - goal)
    raise AssertionError(f"no end for {goal}")


@pytest.mark.parametrize("goal", [4.0, 12.0, 37.0, 83.0, 90.0])
@pytest.mark.parametrize("lag", [0.1, 0.15, 0.2])
def test_the_plan_turns_amrisims_p3at_onto_its_goal_without_passing_it(goal, lag):
    """The robot reports 180 deg/s but turns at 43 at most, accelerates and brakes at
    100 deg/s^2, and acts 0.1-0.2 s late: planned for the longest lag, it never goes past the
    goal by more than half the tolerance, never is commanded backwards, and takes about the
    time its limits allow."""
    believed = Axis(180.0, 100.0, 100.0)
    got = _drive(goal, believed=believed, top=43.0, accel=100.0, decel=100.0, lag=lag,
                 plan_lag=0.2, floor=5.0, band=1.0)
    assert got["passed"] <= 1.0 and abs(got["r"]) <= 1.0
    assert min(got["commands"]) >= 0.0  # no reversal
    assert got["t"] <= nominal_s(goal, Axis(43.0, 100.0, 100.0)) + 2 * 0.2 + 0.6


@pytest.mark.parametrize("lag", [0.1, 0.2])
def test_the_plan_drives_a_quarter_metre_braking_at_the_reported_300_when_it_brakes_at_600(lag):
    got = _drive(250.0, believed=Axis(500.0, 300.0, 300.0), top=600.0, accel=300.0,
                 decel=600.0, lag=lag, plan_lag=0.2, floor=20.0, band=5.0)
    assert got["passed"] <= 5.0 and abs(got["r"]) <= 5.0 and min(got["commands"]) >= 0.0
    assert got["t"] <= nominal_s(250.0, Axis(500.0, 300.0, 300.0)) + 2 * 0.2 + 0.6


def _sip(stall: int = 0, wheels: int = 0) -> codec.Sip:
    return codec.Sip(0, 0, 0, l_vel=-wheels, r_vel=wheels, stall_bumpers=stall)


def test_the_blocked_rule_tells_a_real_block_from_oscillation():
    def window():
        return ProgressWindow(0.0, 100.0, stall_s=1.0, blocked_s=0.5, min_progress=5.0,
                              still_mm_s=15.0)

    w = window()  # stall bits, no motion: a real block, after 0.5 s
    assert [w.update(t, _sip(stall=0x101), 100.0, False) for t in (0.2, 0.4)] == [None, None]
    assert w.update(0.6, _sip(stall=0x101), 100.0, False) == "blocked"
    w = window()  # back and forth, no stall bit: oscillation, after 1 s
    updates = [w.update(0.1 * k, _sip(wheels=60), 100.0 + 2 * (-1) ** k, False)
               for k in range(1, 12)]
    assert updates[:9] == [None] * 9 and updates[-1] == "oscillation"
    w = window()  # nothing at all: the robot does not follow its commands
    assert w.update(1.1, _sip(), 100.0, False) == "not moving"
    w = window()  # progress, or arrival, starts the window again
    assert w.update(0.9, _sip(stall=0x101), 94.0, False) is None
    assert w.update(1.3, _sip(stall=0x101), 94.0, False) is None
    assert w.update(1.5, _sip(), 94.0, True) is None and w.update(2.4, _sip(), 94.0, False) is None
