"""The simulator's two motion loops (:meth:`SimRobot._rotate`, :meth:`SimRobot._drive`)
compiled with numba, calling Chipmunk's C functions directly: the same calls and the same
arithmetic in the same order as the Python loops, so the same trajectories bit for bit
(tests/robot/test_sim_fastpath.py compares them over thousands of actions with contacts and
targets), in about a third of the time (≈ 23 physics steps per action, each ≈ 1.1 µs in
Python around Chipmunk's ≈ 0.5 µs step).

How: the functions are called by address (from pymunk's cffi library) through small LLVM
intrinsics, so numba's cache holds no address of this process; ``cpBodySetVelocity`` takes a
``cpVect`` by value, which the x86-64 System V and AArch64 calling conventions pass as two
doubles, the way it is declared here. The vector getters (position, velocity, rotation) read
the body's struct, at offsets found and checked against Chipmunk's getters when a world is
built (:func:`body_layout`); where that check fails, on another platform, or when pymunk's
Space has deferred work, the Python loops run instead. ``math.hypot`` is CPython's (a
correctly rounded algorithm, not the C library's): :func:`py_hypot` is its algorithm.

A loop runs until its motion ends or the robot's centre enters the active target's radius;
then it returns, the caller checks the target (Python), and calls it again to go on.
"""

from __future__ import annotations

import math
import platform
import sys
from functools import lru_cache

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

try:
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _cp
except ImportError:  # pragma: no cover - pymunk without its cffi module
    _ffi = _cp = None

#: the C functions the loops call, in the order of :func:`addresses`
FUNCTIONS = ("cpSpaceStep", "cpBodySetVelocity", "cpBodySetAngularVelocity", "cpBodyGetAngle",
             "cpBodyGetAngularVelocity")
_STEP, _SET_V, _SET_W, _GET_A, _GET_W = range(5)

#: a loop's status bits: the motion ended (goal, stall or step cap); the target was reached
ENDED, AT_TARGET = 1, 2

#: the doubles of a cpBody's struct that :func:`body_memory` covers (its transform ends at
#: the 23rd; the struct goes on with pointers and more)
_BODY_DOUBLES = 24


# --------------------------------------------------------------------------- C calls
def _fnptr(context, builder, addr, restype, argtypes):
    ret = ir.VoidType() if restype == types.void else context.get_value_type(restype)
    fnty = ir.FunctionType(ret, [context.get_value_type(t) for t in argtypes])
    return builder.inttoptr(addr, fnty.as_pointer())


@intrinsic
def _call_pd(typingctx, addr, p, d):
    """``void f(void *p, double d)`` at ``addr`` (pointers as int64)."""
    sig = types.void(types.int64, types.int64, types.float64)

    def codegen(context, builder, signature, args):
        fn = _fnptr(context, builder, args[0], types.void, (types.int64, types.float64))
        builder.call(fn, args[1:])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_pdd(typingctx, addr, p, d1, d2):
    """``void f(void *p, cpVect v)`` at ``addr``: the vector's two doubles as two arguments."""
    sig = types.void(types.int64, types.int64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fn = _fnptr(context, builder, args[0], types.void,
                    (types.int64, types.float64, types.float64))
        builder.call(fn, args[1:])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_d(typingctx, addr, p):
    """``double f(void *p)`` at ``addr``."""
    sig = types.float64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        return builder.call(_fnptr(context, builder, args[0], types.float64, (types.int64,)),
                            args[1:])

    return sig, codegen


# --------------------------------------------------------------------------- CPython's hypot
@nb.njit(cache=True, inline="always")
def _two_prod(a, b):
    """a*b as an exact sum hi + lo (Dekker's product; CPython's dl_mul)."""
    p = a * b
    t = 134217729.0 * a  # 2**27 + 1
    ahi = t - (t - a)
    alo = a - ahi
    t = 134217729.0 * b
    bhi = t - (t - b)
    blo = b - bhi
    return p, ((ahi * bhi - p) + ahi * blo + alo * bhi) + alo * blo


@nb.njit(cache=True)
def py_hypot(a, b):
    """``math.hypot(a, b)`` as CPython computes it (``vector_norm`` of mathmodule.c): lossless
    scaling and squaring, a differential correction; equal to it bit for bit for every
    normal input (tests/robot/test_drive_loops.py)."""
    x0, x1 = abs(a), abs(b)
    mx, nan = 0.0, False
    if x0 != x0:
        nan = True
    elif x0 > mx:
        mx = x0
    if x1 != x1:
        nan = True
    elif x1 > mx:
        mx = x1
    if math.isinf(mx):
        return mx
    if nan:
        return math.nan
    if mx == 0.0:
        return mx
    max_e = math.frexp(mx)[1]
    if max_e < -1023:  # subnormal: rescaled, as CPython does
        return 2.2250738585072014e-308 * py_hypot(x0 / 2.2250738585072014e-308,
                                                  x1 / 2.2250738585072014e-308)
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (x0, x1):
        x = v * scale
        hi, lo = _two_prod(x, x)
        s = csum + hi  # dl_fast_sum(csum, hi)
        frac2 += hi - (s - csum)
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_prod(-h, h)
    s = csum + hi
    frac2 += hi - (s - csum)
    csum = s
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
    return h / scale


# --------------------------------------------------------------------------- the loops
@nb.njit(cache=True, inline="always")
def _step(fn, space, control, contacts, vx, vy, omega, dt, flags):
    """:meth:`World.drive`'s fast path: the control body's velocity, Chipmunk's step, the
    contact flags ``flags`` = [in_contact, touched, began] (0/1) from the contact count."""
    _call_pdd(fn[_SET_V], control, vx, vy)
    _call_pd(fn[_SET_W], control, omega)
    _call_pd(fn[_STEP], space, dt)
    if contacts[0] > 0:
        if flags[0] == 0:
            flags[2] = 1
            flags[0] = 1
        flags[1] = 1
    else:
        flags[0] = 0


@nb.njit(cache=True, inline="always")
def _after_step(state, x, y, has_target, tx, ty, r2, still, stalled, stall_substeps):
    """The end of a loop's step: (status, stalled). :data:`AT_TARGET` if the centre (x, y)
    is within the active target's radius (kept in ``state[4:6]`` for the caller's check);
    :data:`ENDED` after ``stall_substeps`` steps in a row without progress (``still``)."""
    status = 0
    if has_target:
        dx, dy = x - tx, y - ty
        if dx * dx + dy * dy <= r2:
            status = AT_TARGET
            state[4], state[5] = x, y
    if still:
        stalled += 1
        if stalled >= stall_substeps:
            status |= ENDED
    else:
        stalled = 0
    return status, stalled


@nb.njit(cache=True)
def turn_loop(fn, space, body, control, mem, lay, contacts, flags, state, goal, dt, max_rate,
              tol, stall, stall_substeps, has_target, tx, ty, r2):
    """:meth:`SimRobot._rotate`'s loop from ``state`` = [angle, t, stalled, steps left, x, y]
    (updated); returns the status bits (:data:`ENDED`, :data:`AT_TARGET`: ``state[4:6]``
    then hold the centre to check)."""
    angle, t, stalled, left = state[0], state[1], int(state[2]), int(state[3])
    status = 0
    while left > 0:
        left -= 1
        rate = _call_d(fn[_GET_W], body)
        remaining = goal - angle
        if abs(remaining) <= tol and abs(rate) * dt <= tol:
            status = ENDED
            break
        cmd = (remaining - rate * dt) / dt
        omega = -max_rate if cmd < -max_rate else max_rate if cmd > max_rate else cmd
        _step(fn, space, control, contacts, 0.0, 0.0, omega, dt, flags)
        t += dt
        previous = angle
        angle = _call_d(fn[_GET_A], body)
        x, y = _position(mem, lay) if has_target else (0.0, 0.0)  # read only for a target
        still = abs(angle - previous) < stall and abs(remaining) > tol
        status, stalled = _after_step(state, x, y, has_target, tx, ty, r2, still, stalled,
                                      stall_substeps)
        if status:
            break
    if left == 0:
        status |= ENDED
    state[0], state[1], state[2], state[3] = angle, t, stalled, left
    return status


@nb.njit(cache=True)
def move_loop(fn, space, body, control, mem, lay, contacts, flags, state, distance, dt,
              tol, speed_max, stall_m, stall_substeps, has_target, tx, ty, r2):
    """:meth:`SimRobot._drive`'s loop from ``state`` = [travelled, t, stalled, steps left,
    x, y, px, py] (updated); returns the status bits, as :func:`turn_loop`."""
    travelled, t, stalled, left = state[0], state[1], int(state[2]), int(state[3])
    px, py = state[6], state[7]
    status = 0
    while left > 0:
        left -= 1
        speed = py_hypot(mem[lay[1]], mem[lay[1] + 1])
        remaining = distance - travelled
        if remaining <= tol and speed * dt <= tol:
            status = ENDED
            break
        cmd = (remaining - speed * dt) / dt
        cmd = -speed_max if cmd < -speed_max else speed_max if cmd > speed_max else cmd
        v = 0.0 if 0.0 > cmd else cmd
        if v:  # World.drive: along the body's heading (its rotation: the transform's a, b)
            _step(fn, space, control, contacts, mem[lay[0]] * v, mem[lay[0] + 1] * v, 0.0, dt,
                  flags)
        else:
            _step(fn, space, control, contacts, 0.0, 0.0, 0.0, dt, flags)
        t += dt
        x, y = _position(mem, lay)
        moved = py_hypot(x - px, y - py)
        travelled += moved
        px, py = x, y
        still = moved < stall_m and remaining > tol
        status, stalled = _after_step(state, x, y, has_target, tx, ty, r2, still, stalled,
                                      stall_substeps)
        if status:
            break
    if left == 0:
        status |= ENDED
    state[0], state[1], state[2], state[3], state[6], state[7] = travelled, t, stalled, left, px, py
    return status


@nb.njit(cache=True, inline="always")
def _position(mem, lay):
    """``cpBodyGetPosition``: the body transform applied to the origin (lay[0]: its first
    double; a*0 + c*0 + tx, b*0 + d*0 + ty, as Chipmunk computes it)."""
    k = lay[0]
    return (mem[k] * 0.0 + mem[k + 2] * 0.0 + mem[k + 4],
            mem[k + 1] * 0.0 + mem[k + 3] * 0.0 + mem[k + 5])


# --------------------------------------------------------------------------- binding
def supported() -> bool:
    """The platforms whose calling convention passes a cpVect as two doubles."""
    return (_cp is not None and sys.platform != "win32"
            and platform.machine().lower() in ("x86_64", "amd64", "aarch64", "arm64"))


@lru_cache(maxsize=1)
def addresses() -> np.ndarray:
    """The addresses of :data:`FUNCTIONS` in this process."""
    return np.array([int(_ffi.cast("uintptr_t", _ffi.addressof(_cp, n))) for n in FUNCTIONS],
                    dtype=np.int64)


def address(cdata) -> int:
    """A Chipmunk object's address (a cffi pointer) as an int."""
    return int(_ffi.cast("uintptr_t", cdata))


def body_memory(cp_body) -> np.ndarray:
    """The body's struct as float64s (a view, not a copy: it follows the body)."""
    return np.frombuffer(_ffi.buffer(_ffi.cast("char *", cp_body), 8 * _BODY_DOUBLES),
                         dtype=np.float64)


@lru_cache(maxsize=1)
def body_layout() -> np.ndarray | None:
    """[transform, velocity]: the indices in :func:`body_memory` of the body transform's
    first double (its a, b are the rotation vector, as ``cpBodyGetRotation`` reads them) and
    of the velocity, found on a test body and checked against Chipmunk's getters over a few
    hundred steps with contacts (and :func:`py_hypot` against this Python's ``math.hypot``,
    the calls against the getters); None if anything does not agree (then the Python loops
    run)."""
    if not supported():
        return None
    import pymunk

    space = pymunk.Space()
    space.gravity = (0.3, -9.0)
    body = pymunk.Body(1.0, 2.0)
    box = pymunk.Poly.create_box(body, (0.4, 0.3))
    floor = pymunk.Segment(space.static_body, (-5.0, 0.0), (5.0, 0.0), 0.01)
    space.add(body, box, floor)
    body.position, body.angle = (1.2345678, 2.3456789), 0.7
    body.velocity, body.angular_velocity = (0.314159, -2.71828), 1.2345
    mem = body_memory(body._body)

    def find(pair):
        return [i for i in range(_BODY_DOUBLES - 1) if mem[i] == pair[0] and mem[i + 1] == pair[1]]

    rot = _cp.cpBodyGetRotation(body._body)
    rot_at = find((rot.x, rot.y))
    vel_at = find((0.314159, -2.71828))
    if len(rot_at) != 1 or len(vel_at) != 1 or rot_at[0] + 5 >= _BODY_DOUBLES:
        return None
    lay = np.array([rot_at[0], vel_at[0]], dtype=np.int64)
    for _ in range(300):
        space.step(0.02)
        p, v, r = (_cp.cpBodyGetPosition(body._body), _cp.cpBodyGetVelocity(body._body),
                   _cp.cpBodyGetRotation(body._body))
        got = (*_position(mem, lay), mem[lay[1]], mem[lay[1] + 1], mem[lay[0]], mem[lay[0] + 1])
        if got != (p.x, p.y, v.x, v.y, r.x, r.y):
            return None
    # this Python's math.hypot is the algorithm py_hypot follows (CPython 3.11's)
    rng = np.random.default_rng(0)
    pairs = (rng.normal(size=(500, 2)) * 10.0 ** rng.integers(-8, 3, (500, 2))).tolist()
    if any(py_hypot(a, b) != math.hypot(a, b) for a, b in pairs):
        return None
    # and the calls: a velocity set through the two-doubles declaration reads back
    fn = addresses()
    _check_calls(fn, address(body._body))
    v = _cp.cpBodyGetVelocity(body._body)
    if (v.x, v.y, _cp.cpBodyGetAngularVelocity(body._body)) != (0.125, -0.375, 0.625):
        return None
    return lay


@nb.njit(cache=True)
def _check_calls(fn, body):
    _call_pdd(fn[_SET_V], body, 0.125, -0.375)
    _call_pd(fn[_SET_W], body, 0.625)
