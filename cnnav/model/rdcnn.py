"""The RD-CNN perceptual core (SPEC §4, paper §2.3.2, Eq. 1).

A 4x4 lattice of second-order cells, two layers coupled in each cell, diffusion between cells:

    dx1/dt = -x1 + (1 + mu + eps) y1 - s y2 + D1 lap(x1)
    dx2/dt = -x2 + s y1 + (1 + mu - eps) y2 + D2 lap(x2)
    y = clip(x, -1, 1)

with the 4-neighbour Laplacian and zero-flux (Neumann, mirror ghost cell) boundaries. It is
integrated from the initial conditions until every |x1| > 1 and max |dx/dt| < ``deriv_tol``
(or ``t_max``); the settled sign pattern of y1 is the Turing pattern, coded as a 16-bit
integer read row-major with C(1,1) as the most significant bit (bit = 1 where y1 = +1).

Integrators
-----------
``euler``: forward Euler on the full right-hand side (stable for dt <= 0.01).

``etd2`` (default): second-order exponential time differencing, ETD2RK (Cox & Matthews,
J. Comput. Phys. 176, 2002), with the linear part chosen so that the sensitive phase is exact.
Because every cell has the same reaction coefficients, Eq. 1 is, in the linear region |x| <= 1,
a linear system that the 2-D DCT-II (the eigenbasis of the Neumann Laplacian) splits into
sixteen independent 2x2 systems u' = M_kl u (decay, diffusion and the reaction's slope). cnnav
integrates that part exactly per mode (2x2 matrix exponentials and phi-functions computed once)
and treats only the saturation remainder R = A (clip(x) - x), zero while |x| <= 1, with the
explicit ETD2RK stages. So the symmetry breaking from x ~ 0, where the pattern is decided, has
no integration error at all, and the step is limited only by the saturated phase: dt = 0.2
instead of Euler's 0.01 (the stiff D2 modes are exact too: with the default parameters the
stiffest eigenvalue is -104.2 in the linear region, -1 + 15 (-4 - 2 sqrt 2) = -103.4 with both
layers saturated). A step costs two remainder evaluations and eight 4x4 butterfly DCTs.

Agreement of the patterns with Euler dt = 0.001 (the SPEC's reference), measured on 2,000
random six-input initial conditions / on the 41x41 basins map (seed 0):

    this ETD2RK, dt = 0.1 ..... 100 %   / 100 %
    this ETD2RK, dt = 0.2 ..... 99.95 % / 100 %     (default)
    this ETD2RK, dt = 0.5 ..... 99.55 % / 99.76 %
    ETD2RK on the diagonal decay+diffusion part only, dt = 0.1 ... 99.65 % / 98.6 %
    first-order ETD, dt = 0.05 ... 98.3 %;   Euler, dt = 0.01 ... 99.9 % / 99.8 %

``tests/model/test_rdcnn.py`` re-checks the agreement on a few hundred cases.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from cnnav.config import RDCNNConfig

N_SIDE = 4
N_CELLS = N_SIDE * N_SIDE

#: Cells set by the six stimuli (row, column), 0-based, in stimulus order F, L, R, T, O, P.
STIMULUS_CELLS = ((0, 0), (0, 3), (3, 0), (3, 3), (1, 1), (2, 2))
STIMULUS_NAMES = ("F", "L", "R", "T", "O", "P")

_BITS = (1 << np.arange(N_CELLS - 1, -1, -1)).astype(np.uint32)

#: the ETD factors the ``euler`` integrator passes to the kernels: none (it never reads them)
_NO_ETD = np.empty((0, N_SIDE, N_SIDE, 2, 2))


@dataclass(frozen=True)
class SettleResult:
    """What :func:`settle` returns, per lattice.

    codes : uint16, shape (B,) (or () for a single lattice) -- pattern codes (SPEC bit order)
    y1    : int8, shape (B, 4, 4) (or (4, 4)) -- settled layer-1 outputs, +-1
    time  : float64, shape (B,) -- settling time [time units of Eq. 1]
    settled : bool, shape (B,) -- False if t_max was reached first (pattern = sign(x1))
    """

    codes: np.ndarray
    y1: np.ndarray
    time: np.ndarray
    settled: np.ndarray


# --------------------------------------------------------------------------- pure helpers
def pattern_code(y1: np.ndarray) -> np.ndarray:
    """16-bit codes of +-1 (or sign) patterns of shape (..., 4, 4): row-major, C(1,1) = MSB."""
    bits = (np.asarray(y1).reshape(*np.shape(y1)[:-2], N_CELLS) > 0).astype(np.uint32)
    return (bits @ _BITS).astype(np.uint16)


def code_to_pattern(code: int) -> np.ndarray:
    """The (4, 4) int8 pattern of +-1 for a 16-bit code (inverse of :func:`pattern_code`)."""
    bits = (int(code) >> np.arange(N_CELLS - 1, -1, -1)) & 1
    return np.where(bits == 1, 1, -1).astype(np.int8).reshape(N_SIDE, N_SIDE)


def neumann_laplacian_1d(n: int = N_SIDE) -> np.ndarray:
    """The 1-D second-difference matrix with mirror ghost cells (x_0 = x_1, x_{n+1} = x_n)."""
    lap = -2.0 * np.eye(n) + np.eye(n, k=1) + np.eye(n, k=-1)
    lap[0, 0] = lap[-1, -1] = -1.0
    return lap


def dct_basis(n: int = N_SIDE) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal eigenvectors (columns) and eigenvalues of :func:`neumann_laplacian_1d`."""
    j = np.arange(n)
    basis = np.cos(np.pi * np.outer(j + 0.5, j) / n)
    basis /= np.linalg.norm(basis, axis=0)
    eig = -4.0 * np.sin(np.pi * j / (2 * n)) ** 2
    return basis, eig


def modal_operators(params: RDCNNConfig) -> np.ndarray:
    """Per-mode 2x2 linear operators M_kl [1/time] of Eq. 1 in the linear region |x| <= 1.

    In DCT mode (k, l) with Laplacian eigenvalue lam_kl, y = x and
    M = [[-1 + D1 lam + (1 + mu + eps), -s], [s, -1 + D2 lam + (1 + mu - eps)]].
    Returns shape (4, 4, 2, 2).
    """
    _, eig = dct_basis()
    lam = eig[:, None] + eig[None, :]
    m = np.empty((N_SIDE, N_SIDE, 2, 2))
    m[..., 0, 0] = -1.0 + params.d1 * lam + (1.0 + params.mu + params.eps)
    m[..., 0, 1] = -params.s
    m[..., 1, 0] = params.s
    m[..., 1, 1] = -1.0 + params.d2 * lam + (1.0 + params.mu - params.eps)
    return m


def etd_matrices(params: RDCNNConfig) -> np.ndarray:
    """ETD2RK matrices per mode, stacked [E, Q, I, P], shape (4, 4, 4, 2, 2).

    With h = dt [time] and Z = h M: E = exp(Z), Q = h phi1(Z) [time], P = h phi2(Z) [time],
    phi1(Z) = Z^-1 (e^Z - I), phi2(Z) = Z^-2 (e^Z - I - Z), from the exponential of the
    augmented block matrix [[Z, I, 0], [0, 0, I], [0, 0, 0]] (no division by Z, so modes with
    eigenvalues near zero are exact too).
    """
    from scipy.linalg import expm

    h = params.dt
    ops = modal_operators(params)
    out = np.empty((4, N_SIDE, N_SIDE, 2, 2))
    eye = np.eye(2)
    for k in range(N_SIDE):
        for l in range(N_SIDE):
            big = np.zeros((6, 6))
            big[0:2, 0:2] = h * ops[k, l]
            big[0:2, 2:4] = eye
            big[2:4, 4:6] = eye
            ex = expm(big)
            out[0, k, l] = ex[0:2, 0:2]
            out[1, k, l] = h * ex[0:2, 2:4]
            out[2, k, l] = eye
            out[3, k, l] = h * ex[0:2, 4:6]
    return out


def initial_conditions(
    stimuli: np.ndarray, rng: np.random.Generator, x2_init: float = 0.005
) -> tuple[np.ndarray, np.ndarray]:
    """Initial conditions of both layers from the six stimuli (SPEC §4 cell table).

    stimuli : (6,) or (B, 6) -- SN outputs for F, L, R, T, O, P [state units]
    rng     : the run's generator; draws x2 ~ U(-x2_init, x2_init) for every cell
    returns : x1, x2 of shape (4, 4) or (B, 4, 4); x1 is 0 except the six stimulus cells
    """
    st = np.asarray(stimuli, dtype=np.float64)
    single = st.ndim == 1
    st = np.atleast_2d(st)
    if st.shape[-1] != len(STIMULUS_CELLS):
        raise ValueError(f"stimuli must have 6 columns (F, L, R, T, O, P), got {st.shape}")
    b = st.shape[0]
    x1 = np.zeros((b, N_SIDE, N_SIDE))
    for k, (i, j) in enumerate(STIMULUS_CELLS):
        x1[:, i, j] = st[:, k]
    x2 = rng.uniform(-x2_init, x2_init, size=(b, N_SIDE, N_SIDE))
    return (x1[0], x2[0]) if single else (x1, x2)


# --------------------------------------------------------------------------- compiled kernels
@nb.njit(cache=True, inline="always")
def _lap(x, i, j):
    """Neumann 4-neighbour Laplacian of the 4x4 array x at (i, j)."""
    up = x[i - 1, j] if i > 0 else x[i, j]
    dn = x[i + 1, j] if i < 3 else x[i, j]
    lf = x[i, j - 1] if j > 0 else x[i, j]
    rt = x[i, j + 1] if j < 3 else x[i, j]
    return up + dn + lf + rt - 4.0 * x[i, j]


@nb.njit(cache=True, inline="always")
def _clip(v):
    return 1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)


@nb.njit(cache=True)
def _converged(x1, x2, a, s, c, d1, d2, tol):
    """Every |x1| > 1 and max |dx/dt| < tol (the SPEC's settle condition, exact)."""
    for i in range(4):
        for j in range(4):
            if abs(x1[i, j]) <= 1.0:
                return False
    for i in range(4):
        for j in range(4):
            y1 = _clip(x1[i, j])
            y2 = _clip(x2[i, j])
            f1 = -x1[i, j] + a * y1 - s * y2 + d1 * _lap(x1, i, j)
            f2 = -x2[i, j] + s * y1 + c * y2 + d2 * _lap(x2, i, j)
            if abs(f1) >= tol or abs(f2) >= tol:
                return False
    return True


@nb.njit(cache=True)
def _euler_one(x1, x2, a, s, c, d1, d2, dt, nmax, check_every, tol):
    """Forward Euler in place; returns (steps taken, settled)."""
    f1 = np.empty((4, 4))
    f2 = np.empty((4, 4))
    for n in range(1, nmax + 1):
        for i in range(4):
            for j in range(4):
                y1 = _clip(x1[i, j])
                y2 = _clip(x2[i, j])
                f1[i, j] = -x1[i, j] + a * y1 - s * y2 + d1 * _lap(x1, i, j)
                f2[i, j] = -x2[i, j] + s * y1 + c * y2 + d2 * _lap(x2, i, j)
        for i in range(4):
            for j in range(4):
                x1[i, j] += dt * f1[i, j]
                x2[i, j] += dt * f2[i, j]
        if n % check_every == 0 and _converged(x1, x2, a, s, c, d1, d2, tol):
            return n, True
    return nmax, False


# Orthonormal 4-point DCT-II by butterflies (the eigenvectors of the Neumann Laplacian):
# X0 = (s03 + s12)/2, X2 = (s03 - s12)/2, X1 = A d03 + B d12, X3 = B d03 - A d12,
# with s03 = x0 + x3, d03 = x0 - x3, s12 = x1 + x2, d12 = x1 - x2, A = cos(pi/8)/sqrt 2,
# B = cos(3 pi/8)/sqrt 2. The inverse is the transpose.
_DCT_A = math.cos(math.pi / 8) / math.sqrt(2.0)
_DCT_B = math.cos(3 * math.pi / 8) / math.sqrt(2.0)


@nb.njit(cache=True, inline="always")
def _dct4(x0, x1, x2, x3):
    s03 = x0 + x3
    d03 = x0 - x3
    s12 = x1 + x2
    d12 = x1 - x2
    return (0.5 * (s03 + s12), _DCT_A * d03 + _DCT_B * d12,
            0.5 * (s03 - s12), _DCT_B * d03 - _DCT_A * d12)


@nb.njit(cache=True, inline="always")
def _idct4(X0, X1, X2, X3):
    e0 = 0.5 * (X0 + X2)
    e1 = 0.5 * (X0 - X2)
    o0 = _DCT_A * X1 + _DCT_B * X3
    o1 = _DCT_B * X1 - _DCT_A * X3
    return e0 + o0, e1 + o1, e1 - o1, e0 - o0


@nb.njit(cache=True, inline="always")
def _to_modes(x, out):
    """out = V^T x V: 2-D orthonormal DCT-II of a 4x4 array (rows, then columns)."""
    for i in range(4):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = _dct4(x[i, 0], x[i, 1], x[i, 2], x[i, 3])
    for j in range(4):
        out[0, j], out[1, j], out[2, j], out[3, j] = _dct4(out[0, j], out[1, j], out[2, j], out[3, j])


@nb.njit(cache=True, inline="always")
def _from_modes(xh, out):
    """out = V xh V^T: the inverse of :func:`_to_modes`."""
    for i in range(4):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = _idct4(xh[i, 0], xh[i, 1], xh[i, 2], xh[i, 3])
    for j in range(4):
        out[0, j], out[1, j], out[2, j], out[3, j] = _idct4(out[0, j], out[1, j], out[2, j], out[3, j])


@nb.njit(cache=True, inline="always")
def _remainder(x1, x2, a, s, c, n1, n2):
    """Saturation remainder R = A (clip(x) - x): zero in the linear region |x| <= 1."""
    for i in range(4):
        for j in range(4):
            u1 = _clip(x1[i, j]) - x1[i, j]
            u2 = _clip(x2[i, j]) - x2[i, j]
            n1[i, j] = a * u1 - s * u2
            n2[i, j] = s * u1 + c * u2


@nb.njit(cache=True, inline="always")
def _modal_step(m, h1, h2, g1, g2, o1, o2):
    """o = M h + N g per mode, with M = m[0], N = m[1] 2x2 blocks stored (4, 4, 2, 2)."""
    for k in range(4):
        for l in range(4):
            a1 = h1[k, l]
            a2 = h2[k, l]
            b1 = g1[k, l]
            b2 = g2[k, l]
            o1[k, l] = m[0, k, l, 0, 0] * a1 + m[0, k, l, 0, 1] * a2 + m[1, k, l, 0, 0] * b1 + m[1, k, l, 0, 1] * b2
            o2[k, l] = m[0, k, l, 1, 0] * a1 + m[0, k, l, 1, 1] * a2 + m[1, k, l, 1, 0] * b1 + m[1, k, l, 1, 1] * b2


@nb.njit(cache=True)
def _etd2_one(x1, x2, a, s, c, d1, d2, mats, nmax, check_every, tol):
    """ETD2RK in the DCT basis with the linear-region dynamics exact, in place.

    Per mode, u' = M u + R(x) with M the 2x2 linear operator (decay, diffusion, and the
    reaction's slope in the linear region) and R the saturation remainder. With
    E = exp(hM), Q = h phi1(hM), P = h phi2(hM) (``mats`` = [E, Q, I, P], (4, 4, 4, 2, 2)):
    a = E u + Q R(u);  u(t + h) = a + P (R(a) - R(u)).  Returns (steps, settled).
    """
    h1 = np.empty((4, 4))
    h2 = np.empty((4, 4))
    n1 = np.empty((4, 4))
    n2 = np.empty((4, 4))
    g1 = np.empty((4, 4))
    g2 = np.empty((4, 4))
    k1 = np.empty((4, 4))
    k2 = np.empty((4, 4))
    r1 = np.empty((4, 4))
    r2 = np.empty((4, 4))
    eq = mats[0:2]
    ip = mats[2:4]
    _to_modes(x1, h1)
    _to_modes(x2, h2)
    for n in range(1, nmax + 1):
        _remainder(x1, x2, a, s, c, n1, n2)
        _to_modes(n1, g1)
        _to_modes(n2, g2)
        _modal_step(eq, h1, h2, g1, g2, k1, k2)
        _from_modes(k1, x1)
        _from_modes(k2, x2)
        _remainder(x1, x2, a, s, c, n1, n2)
        _to_modes(n1, r1)
        _to_modes(n2, r2)
        for k in range(4):
            for l in range(4):
                r1[k, l] -= g1[k, l]
                r2[k, l] -= g2[k, l]
        _modal_step(ip, k1, k2, r1, r2, h1, h2)
        _from_modes(h1, x1)
        _from_modes(h2, x2)
        if n % check_every == 0 and _converged(x1, x2, a, s, c, d1, d2, tol):
            return n, True
    return nmax, False


@nb.njit(cache=True, inline="always")
def _settle_lattice(x1, x2, b, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                    mats, steps, ok):
    """Settle lattice ``b`` of the batch in place with the chosen integrator."""
    if method == 0:
        n, done = _etd2_one(x1[b], x2[b], a, s, c, d1, d2, mats, nmax, check_every, tol)
    else:
        n, done = _euler_one(x1[b], x2[b], a, s, c, d1, d2, dt, nmax, check_every, tol)
    steps[b] = n
    ok[b] = done


@nb.njit(cache=True, parallel=True)
def _settle_batch(x1, x2, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                  mats, steps, ok):
    """Settle every lattice of the (B, 4, 4) batch in place, in parallel over lattices."""
    for b in nb.prange(x1.shape[0]):
        _settle_lattice(x1, x2, b, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                        mats, steps, ok)


@nb.njit(cache=True)
def _settle_serial(x1, x2, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                   mats, steps, ok):
    """As :func:`_settle_batch`, on one thread (for small batches: no thread start-up)."""
    for b in range(x1.shape[0]):
        _settle_lattice(x1, x2, b, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                        mats, steps, ok)


# --------------------------------------------------------------------------- public API
class Settler:
    """A settle function bound to one parameter set (the ETD factors are computed once).

    ``Settler(params)(x1, x2)`` is :func:`settle` (which keeps one per parameter set).
    """

    #: below this many lattices the batch runs on one thread
    PARALLEL_MIN = 64

    def __init__(self, params: RDCNNConfig | None = None):
        p = params or RDCNNConfig()
        self.params = p
        self._a = 1.0 + p.mu + p.eps
        self._c = 1.0 + p.mu - p.eps
        self._method = 0 if p.integrator == "etd2" else 1
        self._nmax = max(1, int(math.ceil(p.t_max / p.dt - 1e-9)))
        self._mats = etd_matrices(p) if p.integrator == "etd2" else _NO_ETD

    def __call__(self, x1, x2, parallel: bool | None = None) -> SettleResult:
        x1 = np.asarray(x1, dtype=np.float64)
        x2 = np.asarray(x2, dtype=np.float64)
        if x1.shape != x2.shape or x1.shape[-2:] != (N_SIDE, N_SIDE) or x1.ndim not in (2, 3):
            raise ValueError(f"x1 and x2 must both be (4, 4) or (B, 4, 4); got {x1.shape}, {x2.shape}")
        if not (np.isfinite(x1).all() and np.isfinite(x2).all()):
            raise ValueError("initial conditions must be finite")
        single = x1.ndim == 2
        s1 = np.ascontiguousarray(x1.reshape(-1, N_SIDE, N_SIDE)).copy()
        s2 = np.ascontiguousarray(x2.reshape(-1, N_SIDE, N_SIDE)).copy()
        b = s1.shape[0]
        steps = np.zeros(b, dtype=np.int64)
        ok = np.zeros(b, dtype=np.bool_)
        p = self.params
        kernel = _settle_batch if (parallel if parallel is not None else b >= self.PARALLEL_MIN) else _settle_serial
        kernel(s1, s2, self._method, self._a, p.s, self._c, p.d1, p.d2, p.dt, self._nmax,
               p.check_every, p.deriv_tol, self._mats, steps, ok)
        y1 = np.where(s1 > 0, 1, -1).astype(np.int8)
        codes = pattern_code(y1)
        time = steps * p.dt
        if single:
            return SettleResult(codes[0], y1[0], time[0], ok[0])
        return SettleResult(codes, y1, time, ok)


@functools.lru_cache(maxsize=16)
def _settler(params: RDCNNConfig | None) -> Settler:
    """The :class:`Settler` of a parameter set (frozen, so hashable), built once."""
    return Settler(params)


def settle(x1, x2, params: RDCNNConfig | None = None) -> SettleResult:
    """Integrate Eq. 1 from (x1, x2) until the lattice settles; see :class:`SettleResult`.

    x1, x2 : (4, 4) or (B, 4, 4) initial states of layers 1 and 2 [state units]
    params : :class:`cnnav.config.RDCNNConfig` (default: the paper's values, ETD2RK, dt = 0.2)

    A batch runs in parallel over its lattices. Deterministic: no randomness inside (x2's
    random start is drawn by the caller, e.g. with :func:`initial_conditions`). The ETD
    factors of each parameter set are computed once and kept (see :class:`Settler`).
    """
    return _settler(params)(x1, x2)
