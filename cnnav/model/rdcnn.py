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
import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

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
_NO_COEF = np.empty((0, 12))
_F64 = np.dtype(np.float64)
_SHAPE = (N_SIDE, N_SIDE)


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


class SettleCode(NamedTuple):
    """What :meth:`Settler.code` returns for one lattice: the :class:`SettleResult` fields the
    controller reads, as Python scalars (``codes`` keeps the field's name: one code here)."""

    codes: int
    settled: bool
    time: float


#: a SettleCode from a (codes, settled, time) tuple, without the keyword handling of SettleCode()
_new_code = functools.partial(tuple.__new__, SettleCode)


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
    eigenvalues near zero are exact too). The exponentials are scipy's ``expm``; their result
    is kept on disk (:func:`_etd_cached`), so that a process does not import scipy.linalg for
    them (~0.2 s of CPU in every worker) once one has computed them.
    """
    h = params.dt
    blocks = np.zeros((N_SIDE, N_SIDE, 6, 6))
    eye = np.eye(2)
    blocks[..., 0:2, 0:2] = h * modal_operators(params)
    blocks[..., 0:2, 2:4] = eye
    blocks[..., 2:4, 4:6] = eye
    ex = _etd_cached(blocks)
    out = np.empty((4, N_SIDE, N_SIDE, 2, 2))
    out[0] = ex[..., 0:2, 0:2]
    out[1] = h * ex[..., 0:2, 2:4]
    out[2] = eye
    out[3] = h * ex[..., 0:2, 4:6]
    return out


def _expm_blocks(blocks: np.ndarray) -> np.ndarray:
    """scipy's ``expm`` of each (6, 6) block of ``blocks`` (..., 6, 6), one at a time."""
    from scipy.linalg import expm

    out = np.empty_like(blocks)
    for idx in np.ndindex(blocks.shape[:-2]):
        out[idx] = expm(blocks[idx])
    return out


def _etd_cache_dir() -> Path:
    """Where :func:`_etd_cached` keeps its files: this package's ``__pycache__`` (numba's
    cache of the kernels sits there too)."""
    return Path(__file__).with_name("__pycache__")


def _etd_cached(blocks: np.ndarray) -> np.ndarray:
    """:func:`_expm_blocks`, read from ``__pycache__/etd-<key>.npy`` beside this module when an
    earlier process wrote it (the key: the blocks' bytes and the numpy and scipy versions; a
    file that does not read back as the right shape of finite floats is computed again), else
    computed and written there atomically (an unwritable directory: computed every time)."""
    from importlib.metadata import version

    key = hashlib.sha256(blocks.tobytes() + f"{blocks.shape}|{np.__version__}|"
                         f"{version('scipy')}".encode()).hexdigest()[:24]
    path = _etd_cache_dir() / f"etd-{key}.npy"
    try:
        got = np.load(path, allow_pickle=False)
        if got.shape == blocks.shape and got.dtype == np.float64 and np.isfinite(got).all():
            return got
    except (OSError, ValueError):
        pass
    out = _expm_blocks(blocks)
    tmp = None
    try:
        path.parent.mkdir(exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            np.save(fh, out, allow_pickle=False)
        os.replace(tmp, path)
    except OSError:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return out


def initial_conditions(
    stimuli: np.ndarray, rng: np.random.Generator, x2_init: float = 0.005
) -> tuple[np.ndarray, np.ndarray]:
    """Initial conditions of both layers from the six stimuli (SPEC §4 cell table).

    stimuli : (6,) or (B, 6) -- SN outputs for F, L, R, T, O, P [state units]; a list of
              six floats is the fast path of one lattice
    rng     : the run's generator; draws x2 ~ U(-x2_init, x2_init) for every cell
    returns : x1, x2 of shape (4, 4) or (B, 4, 4); x1 is 0 except the six stimulus cells
    """
    if isinstance(stimuli, list) and len(stimuli) == len(STIMULUS_CELLS):
        # one lattice from plain floats (the controller's call, once per action): the same
        # x1 and the same 16 draws as the array path below, without its batch handling
        x1 = np.zeros((N_SIDE, N_SIDE))
        for (i, j), v in zip(STIMULUS_CELLS, stimuli, strict=True):
            x1[i, j] = v
        return x1, rng.uniform(-x2_init, x2_init, size=(N_SIDE, N_SIDE))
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


def etd_coefficients(mats: np.ndarray) -> np.ndarray:
    """The kernels' layout of :func:`etd_matrices`: (16, 12) C-contiguous, one row per mode
    (k, l) in row-major order, [E00, E01, E10, E11, Q00, Q01, Q10, Q11, P00, P01, P10, P11].

    The ETD2RK corrector's ``I`` block is the identity: the kernels multiply by it implicitly
    (1.0 * k is k exactly; the 0.0 * k terms are kept, so even signed zeros match).
    """
    mats = np.asarray(mats, dtype=np.float64)
    if not np.array_equal(mats[2], np.broadcast_to(np.eye(2), mats[2].shape)):
        raise ValueError("the kernels assume the ETD2RK corrector's I block is the identity")
    blocks = mats[[0, 1, 3]].reshape(3, N_CELLS, 4)  # (block, mode, 2x2 row-major)
    return np.ascontiguousarray(blocks.transpose(1, 0, 2).reshape(N_CELLS, 12))


@nb.njit(cache=True, inline="always")
def _predict(cf, h1, h2, g1, g2, o1, o2):
    """o = E h + Q g per mode (the ETD2RK predictor); flat (16,) arrays."""
    for m in range(16):
        a1 = h1[m]
        a2 = h2[m]
        b1 = g1[m]
        b2 = g2[m]
        o1[m] = cf[m, 0] * a1 + cf[m, 1] * a2 + cf[m, 4] * b1 + cf[m, 5] * b2
        o2[m] = cf[m, 2] * a1 + cf[m, 3] * a2 + cf[m, 6] * b1 + cf[m, 7] * b2


@nb.njit(cache=True, inline="always")
def _correct(cf, k1, k2, r1, r2, o1, o2):
    """o = I k + P r per mode (the ETD2RK corrector, I the identity); flat (16,) arrays."""
    for m in range(16):
        a1 = k1[m]
        a2 = k2[m]
        b1 = r1[m]
        b2 = r2[m]
        o1[m] = a1 + 0.0 * a2 + cf[m, 8] * b1 + cf[m, 9] * b2
        o2[m] = 0.0 * a1 + a2 + cf[m, 10] * b1 + cf[m, 11] * b2


@nb.njit(cache=True, inline="always")
def _to_modes16(x, out):
    """out = V^T x V: the 2-D orthonormal DCT-II of a 4x4 lattice (rows, then columns), on
    flat (16,) row-major arrays."""
    for i in range(4):
        r = 4 * i
        out[r], out[r + 1], out[r + 2], out[r + 3] = _dct4(x[r], x[r + 1], x[r + 2], x[r + 3])
    for j in range(4):
        out[j], out[4 + j], out[8 + j], out[12 + j] = _dct4(out[j], out[4 + j], out[8 + j],
                                                            out[12 + j])


@nb.njit(cache=True, inline="always")
def _from_modes16(xh, out):
    """out = V xh V^T: the inverse of :func:`_to_modes16`, on flat (16,) row-major arrays."""
    for i in range(4):
        r = 4 * i
        out[r], out[r + 1], out[r + 2], out[r + 3] = _idct4(xh[r], xh[r + 1], xh[r + 2], xh[r + 3])
    for j in range(4):
        out[j], out[4 + j], out[8 + j], out[12 + j] = _idct4(out[j], out[4 + j], out[8 + j],
                                                             out[12 + j])


@nb.njit(cache=True, inline="always")
def _remainder16(x1, x2, a, s, c, n1, n2):
    """:func:`_remainder` on flat (16,) arrays."""
    for m in range(16):
        u1 = _clip(x1[m]) - x1[m]
        u2 = _clip(x2[m]) - x2[m]
        n1[m] = a * u1 - s * u2
        n2[m] = s * u1 + c * u2


@nb.njit(cache=True, inline="always")
def _lap16(x, i, j):
    """:func:`_lap` on a flat (16,) row-major array."""
    m = 4 * i + j
    up = x[m - 4] if i > 0 else x[m]
    dn = x[m + 4] if i < 3 else x[m]
    lf = x[m - 1] if j > 0 else x[m]
    rt = x[m + 1] if j < 3 else x[m]
    return up + dn + lf + rt - 4.0 * x[m]


@nb.njit(cache=True)
def _converged16(x1, x2, a, s, c, d1, d2, tol):
    """:func:`_converged` on flat (16,) arrays (the same test, the same operations)."""
    for m in range(16):
        if abs(x1[m]) <= 1.0:
            return False
    for i in range(4):
        for j in range(4):
            m = 4 * i + j
            y1 = _clip(x1[m])
            y2 = _clip(x2[m])
            f1 = -x1[m] + a * y1 - s * y2 + d1 * _lap16(x1, i, j)
            f2 = -x2[m] + s * y1 + c * y2 + d2 * _lap16(x2, i, j)
            if abs(f1) >= tol or abs(f2) >= tol:
                return False
    return True


@nb.njit(cache=True, inline="always")
def _any_unsaturated16(x1):
    """Some |x1| <= 1, the first test of :func:`_converged16` (which is then False), without a
    branch per cell (SIMD; an early exit at an unpredictable cell costs more than the test)."""
    out = False
    for m in range(16):
        out |= abs(x1[m]) <= 1.0
    return out


@nb.njit(cache=True)
def _etd2_one(x1, x2, a, s, c, d1, d2, cf, nmax, check_every, tol, w):
    """ETD2RK in the DCT basis with the linear-region dynamics exact, in place: the reference
    (straightforward) kernel; the fast paths (:func:`_etd2_fast`, the SIMD lanes) perform its
    operations in its order on every value, and ``tests/model/test_rdcnn_fast.py`` checks them
    against it bit for bit.

    x1, x2 : flat (16,) row-major states; cf : :func:`etd_coefficients`; w : (10, 16) scratch.
    Per mode, u' = M u + R(x) with M the 2x2 linear operator (decay, diffusion, and the
    reaction's slope in the linear region) and R the saturation remainder. With
    E = exp(hM), Q = h phi1(hM), P = h phi2(hM):
    a = E u + Q R(u);  u(t + h) = a + P (R(a) - R(u)).  Returns (steps, settled).
    """
    h1 = w[0]
    h2 = w[1]
    n1 = w[2]
    n2 = w[3]
    g1 = w[4]
    g2 = w[5]
    k1 = w[6]
    k2 = w[7]
    r1 = w[8]
    r2 = w[9]
    _to_modes16(x1, h1)
    _to_modes16(x2, h2)
    for n in range(1, nmax + 1):
        _remainder16(x1, x2, a, s, c, n1, n2)
        _to_modes16(n1, g1)
        _to_modes16(n2, g2)
        _predict(cf, h1, h2, g1, g2, k1, k2)
        _from_modes16(k1, x1)
        _from_modes16(k2, x2)
        _remainder16(x1, x2, a, s, c, n1, n2)
        _to_modes16(n1, r1)
        _to_modes16(n2, r2)
        for m in range(16):
            r1[m] -= g1[m]
            r2[m] -= g2[m]
        _correct(cf, k1, k2, r1, r2, h1, h2)
        _from_modes16(h1, x1)
        _from_modes16(h2, x2)
        if n % check_every == 0 and _converged16(x1, x2, a, s, c, d1, d2, tol):
            return n, True
    return nmax, False


@nb.njit(cache=True, inline="always")
def _to_modes_t(x, out, t):
    """:func:`_to_modes16` with the row pass's results stored transposed in the scratch t
    (t[4 k + i] = row i's coefficient k), so that each pass's stores are one operation across
    four rows / columns (SIMD) -- the same operations on the same values."""
    for i in range(4):
        r = 4 * i
        t[i], t[4 + i], t[8 + i], t[12 + i] = _dct4(x[r], x[r + 1], x[r + 2], x[r + 3])
    for j in range(4):
        r = 4 * j
        out[j], out[4 + j], out[8 + j], out[12 + j] = _dct4(t[r], t[r + 1], t[r + 2], t[r + 3])


@nb.njit(cache=True, inline="always")
def _from_modes_t(xh, out, t):
    """:func:`_from_modes16` the way :func:`_to_modes_t` does it."""
    for i in range(4):
        r = 4 * i
        t[i], t[4 + i], t[8 + i], t[12 + i] = _idct4(xh[r], xh[r + 1], xh[r + 2], xh[r + 3])
    for j in range(4):
        r = 4 * j
        out[j], out[4 + j], out[8 + j], out[12 + j] = _idct4(t[r], t[r + 1], t[r + 2], t[r + 3])


@nb.njit(cache=True)
def _etd2_fast(x1, x2, a, s, c, d1, d2, ct, nmax, check_every, tol, w):
    """:func:`_etd2_one` (the same operations in the same order on every value, so the same
    bits), laid out for SIMD within one lattice: ct is :func:`etd_coefficients` transposed,
    (12, 16), one row per coefficient (so the predictor and corrector are SIMD over modes);
    w : (11, 16) or larger scratch. Returns (steps, settled).
    """
    h1 = w[0]
    h2 = w[1]
    n1 = w[2]
    n2 = w[3]
    g1 = w[4]
    g2 = w[5]
    k1 = w[6]
    k2 = w[7]
    r1 = w[8]
    r2 = w[9]
    t = w[10]
    _to_modes_t(x1, h1, t)
    _to_modes_t(x2, h2, t)
    for n in range(1, nmax + 1):
        _remainder16(x1, x2, a, s, c, n1, n2)
        _to_modes_t(n1, g1, t)
        _to_modes_t(n2, g2, t)
        for m in range(16):  # the predictor, as _predict
            a1 = h1[m]
            a2 = h2[m]
            b1 = g1[m]
            b2 = g2[m]
            k1[m] = ct[0, m] * a1 + ct[1, m] * a2 + ct[4, m] * b1 + ct[5, m] * b2
            k2[m] = ct[2, m] * a1 + ct[3, m] * a2 + ct[6, m] * b1 + ct[7, m] * b2
        _from_modes_t(k1, x1, t)
        _from_modes_t(k2, x2, t)
        _remainder16(x1, x2, a, s, c, n1, n2)
        _to_modes_t(n1, r1, t)
        _to_modes_t(n2, r2, t)
        for m in range(16):  # the corrector, as the difference then _correct
            a1 = k1[m]
            a2 = k2[m]
            b1 = r1[m] - g1[m]
            b2 = r2[m] - g2[m]
            h1[m] = a1 + 0.0 * a2 + ct[8, m] * b1 + ct[9, m] * b2
            h2[m] = 0.0 * a1 + a2 + ct[10, m] * b1 + ct[11, m] * b2
        _from_modes_t(h1, x1, t)
        _from_modes_t(h2, x2, t)
        if (n % check_every == 0 and not _any_unsaturated16(x1)
                and _converged16(x1, x2, a, s, c, d1, d2, tol)):
            return n, True
    return nmax, False


@nb.njit(cache=True)
def _settle_code(x1, x2, pf, ct):
    """One lattice, the controller's hot path: settle copies of x1, x2 (4, 4) with ETD2RK.

    pf = [a, s, c, d1, d2, deriv_tol, nmax, check_every] (see :meth:`Settler.code`); ct the
    transposed :func:`etd_coefficients` (12, 16).
    Returns (pattern code of sign(x1), steps, settled); steps = -1 if a start is not finite.
    """
    w = np.empty((13, 16))
    y1 = w[11]
    y2 = w[12]
    for i in range(4):
        for j in range(4):
            y1[4 * i + j] = x1[i, j]
            y2[4 * i + j] = x2[i, j]
    for m in range(16):
        if not (np.isfinite(y1[m]) and np.isfinite(y2[m])):
            return 0, -1, False
    n, done = _etd2_fast(y1, y2, pf[0], pf[1], pf[2], pf[3], pf[4], ct, int(pf[6]),
                         int(pf[7]), pf[5], w)
    code = 0
    for m in range(16):
        code = 2 * code + (1 if y1[m] > 0 else 0)
    return code, n, done


# ETD2RK over a batch, lanes of lattices side by side: the state is (16, LANES), a cell's values
# for LANES lattices contiguous, so every operation of one step runs as SIMD over lattices (the
# same scalar operations per lattice, so the same results as :func:`_etd2_one`). A lane whose
# lattice settles (or reaches t_max) takes the next lattice of its range at once. The
# element-wise loops run over the lanes innermost (contiguous), so they compile to SIMD over
# lattices (with the cells outermost they were strided: half the speed).
LANES = 16


@nb.njit(cache=True, inline="always")
def _cols_l(f, r0, r1, r2, r3, out, v):
    """The column pass of a 2-D transform, the rows' results r0..r3 given (4-tuples)."""
    out[0, v], out[4, v], out[8, v], out[12, v] = f(r0[0], r1[0], r2[0], r3[0])
    out[1, v], out[5, v], out[9, v], out[13, v] = f(r0[1], r1[1], r2[1], r3[1])
    out[2, v], out[6, v], out[10, v], out[14, v] = f(r0[2], r1[2], r2[2], r3[2])
    out[3, v], out[7, v], out[11, v], out[15, v] = f(r0[3], r1[3], r2[3], r3[3])


@nb.njit(cache=True, inline="always")
def _transform_l(f, x, out):
    """The 2-D transform ``f`` (:func:`_dct4` or :func:`_idct4`) of every lane: rows, then
    columns, the operations of :func:`_to_modes16` / :func:`_from_modes16`."""
    for v in range(LANES):
        r0 = f(x[0, v], x[1, v], x[2, v], x[3, v])
        r1 = f(x[4, v], x[5, v], x[6, v], x[7, v])
        r2 = f(x[8, v], x[9, v], x[10, v], x[11, v])
        r3 = f(x[12, v], x[13, v], x[14, v], x[15, v])
        _cols_l(f, r0, r1, r2, r3, out, v)


@nb.njit(cache=True, inline="always")
def _to_modes_l(x, out):
    """:func:`_to_modes16` of every lane."""
    _transform_l(_dct4, x, out)


@nb.njit(cache=True, inline="always")
def _from_modes_l(xh, out):
    """:func:`_from_modes16` of every lane."""
    _transform_l(_idct4, xh, out)


@nb.njit(cache=True, inline="always")
def _remainder_l(x1, x2, a, s, c, n1, n2):
    for m in range(16):
        for v in range(LANES):
            u1 = _clip(x1[m, v]) - x1[m, v]
            u2 = _clip(x2[m, v]) - x2[m, v]
            n1[m, v] = a * u1 - s * u2
            n2[m, v] = s * u1 + c * u2


@nb.njit(cache=True, inline="always")
def _predict_l(ct, h1, h2, g1, g2, o1, o2):
    for m in range(16):
        for v in range(LANES):
            a1 = h1[m, v]
            a2 = h2[m, v]
            b1 = g1[m, v]
            b2 = g2[m, v]
            o1[m, v] = ct[0, m] * a1 + ct[1, m] * a2 + ct[4, m] * b1 + ct[5, m] * b2
            o2[m, v] = ct[2, m] * a1 + ct[3, m] * a2 + ct[6, m] * b1 + ct[7, m] * b2


@nb.njit(cache=True, inline="always")
def _correct_l(ct, k1, k2, r1, r2, g1, g2, o1, o2):
    """o = I k + P (r - g) per mode, r - g formed first (as :func:`_etd2_one` does)."""
    for m in range(16):
        for v in range(LANES):
            a1 = k1[m, v]
            a2 = k2[m, v]
            b1 = r1[m, v] - g1[m, v]
            b2 = r2[m, v] - g2[m, v]
            o1[m, v] = a1 + 0.0 * a2 + ct[8, m] * b1 + ct[9, m] * b2
            o2[m, v] = 0.0 * a1 + a2 + ct[10, m] * b1 + ct[11, m] * b2


@nb.njit(cache=True)
def _etd2_lanes(x1, x2, lo, hi, a, s, c, d1, d2, ct, nmax, check_every, tol, steps, ok):
    """Settle lattices lo..hi-1 of the (B, 4, 4) batch in place, LANES at a time."""
    w = np.zeros((12, 16, LANES))
    s1, s2, h1, h2, n1, n2 = w[0], w[1], w[2], w[3], w[4], w[5]
    g1, g2, k1, k2, r1, r2 = w[6], w[7], w[8], w[9], w[10], w[11]
    t = np.empty((4, 16))
    idx = np.full(LANES, -1, dtype=np.int64)
    nst = np.zeros(LANES, dtype=np.int64)
    nxt = lo
    active = 0
    for v in range(LANES):
        if nxt < hi:
            _load_lane(x1, x2, nxt, v, s1, s2, h1, h2, t)
            idx[v] = nxt
            nxt += 1
            active += 1
    while active > 0:
        _remainder_l(s1, s2, a, s, c, n1, n2)
        _to_modes_l(n1, g1)
        _to_modes_l(n2, g2)
        _predict_l(ct, h1, h2, g1, g2, k1, k2)
        _from_modes_l(k1, s1)
        _from_modes_l(k2, s2)
        _remainder_l(s1, s2, a, s, c, n1, n2)
        _to_modes_l(n1, r1)
        _to_modes_l(n2, r2)
        _correct_l(ct, k1, k2, r1, r2, g1, g2, h1, h2)
        _from_modes_l(h1, s1)
        _from_modes_l(h2, s2)
        for v in range(LANES):
            b = idx[v]
            if b < 0:
                continue
            nst[v] += 1
            n = nst[v]
            done = False
            if n % check_every == 0:
                lin = False  # the first test of _converged16, without a branch per cell
                for m in range(16):
                    lin |= abs(s1[m, v]) <= 1.0
                if not lin:
                    for m in range(16):
                        t[0, m] = s1[m, v]
                        t[1, m] = s2[m, v]
                    done = _converged16(t[0], t[1], a, s, c, d1, d2, tol)
            if done or n >= nmax:
                for m in range(16):
                    x1[b, m // 4, m % 4] = s1[m, v]
                    x2[b, m // 4, m % 4] = s2[m, v]
                steps[b] = n
                ok[b] = done
                nst[v] = 0
                if nxt < hi:
                    _load_lane(x1, x2, nxt, v, s1, s2, h1, h2, t)
                    idx[v] = nxt
                    nxt += 1
                else:
                    idx[v] = -1
                    active -= 1


@nb.njit(cache=True, inline="always")
def _load_lane(x1, x2, b, v, s1, s2, h1, h2, t):
    """Put lattice b into lane v: its states and their modes (as :func:`_etd2_one` starts)."""
    for m in range(16):
        t[0, m] = x1[b, m // 4, m % 4]
        t[1, m] = x2[b, m // 4, m % 4]
    _to_modes16(t[0], t[2])
    _to_modes16(t[1], t[3])
    for m in range(16):
        s1[m, v] = t[0, m]
        s2[m, v] = t[1, m]
        h1[m, v] = t[2, m]
        h2[m, v] = t[3, m]


@nb.njit(cache=True)
def _settle_serial(x1, x2, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                   mats, steps, ok):
    """Settle every lattice of the (B, 4, 4) batch in place on one thread (``mats``: the
    :func:`etd_coefficients` transposed, (12, 16), for ETD2RK; unused by Euler)."""
    if method == 0 and x1.shape[0] >= LANES:
        _etd2_lanes(x1, x2, 0, x1.shape[0], a, s, c, d1, d2, mats, nmax, check_every, tol,
                    steps, ok)
    elif method == 0:  # fewer lattices than lanes: one at a time
        w = np.empty((13, 16))
        for b in range(x1.shape[0]):
            for m in range(16):
                w[11, m] = x1[b, m // 4, m % 4]
                w[12, m] = x2[b, m // 4, m % 4]
            steps[b], ok[b] = _etd2_fast(w[11], w[12], a, s, c, d1, d2, mats, nmax,
                                         check_every, tol, w)
            for m in range(16):
                x1[b, m // 4, m % 4] = w[11, m]
                x2[b, m // 4, m % 4] = w[12, m]
    else:
        for b in range(x1.shape[0]):
            steps[b], ok[b] = _euler_one(x1[b], x2[b], a, s, c, d1, d2, dt, nmax, check_every,
                                         tol)


#: lattices per parallel work item of :func:`_settle_batch`
CHUNK = 256


@nb.njit(cache=True, parallel=True)
def _settle_batch(x1, x2, method, a, s, c, d1, d2, dt, nmax, check_every, tol,
                  mats, steps, ok):
    """As :func:`_settle_serial`, in parallel over chunks of CHUNK lattices (many chunks per
    thread, so the threads' loads even out)."""
    b = x1.shape[0]
    nchunks = (b + CHUNK - 1) // CHUNK
    for k in nb.prange(nchunks):
        lo = k * CHUNK
        hi = min(b, lo + CHUNK)
        if method == 0:
            _etd2_lanes(x1, x2, lo, hi, a, s, c, d1, d2, mats, nmax, check_every, tol,
                        steps, ok)
        else:
            for i in range(lo, hi):
                steps[i], ok[i] = _euler_one(x1[i], x2[i], a, s, c, d1, d2, dt, nmax,
                                             check_every, tol)


# --------------------------------------------------------------------------- public API
class Settler:
    """A settle function bound to one parameter set (the ETD factors are computed once).

    ``Settler(params)(x1, x2)`` is :func:`settle` (which keeps one per parameter set).
    """

    #: below this many lattices the batch runs on one thread (one or two chunks)
    PARALLEL_MIN = 2 * CHUNK

    def __init__(self, params: RDCNNConfig | None = None):
        p = params or RDCNNConfig()
        self.params = p
        self._a = 1.0 + p.mu + p.eps
        self._c = 1.0 + p.mu - p.eps
        self._method = 0 if p.integrator == "etd2" else 1
        self._dt = p.dt
        self._nmax = max(1, int(math.ceil(p.t_max / p.dt - 1e-9)))
        self._mats = etd_matrices(p) if p.integrator == "etd2" else _NO_ETD
        self._cf = etd_coefficients(self._mats) if p.integrator == "etd2" else _NO_COEF
        #: the kernels' layout: one row per coefficient, (12, 16)
        self._ct = np.ascontiguousarray(self._cf.T)
        self._pf = np.array([self._a, p.s, self._c, p.d1, p.d2, p.deriv_tol, self._nmax,
                             p.check_every], dtype=np.float64)

    def __call__(self, x1, x2, parallel: bool | None = None) -> SettleResult:
        x1 = np.asarray(x1, dtype=np.float64)
        x2 = np.asarray(x2, dtype=np.float64)
        if x1.shape != x2.shape or x1.shape[-2:] != (N_SIDE, N_SIDE) or x1.ndim not in (2, 3):
            raise ValueError(f"x1 and x2 must both be (4, 4) or (B, 4, 4); got {x1.shape}, {x2.shape}")
        if not (np.isfinite(x1).all() and np.isfinite(x2).all()):
            raise ValueError("initial conditions must be finite")
        single = x1.ndim == 2
        s1 = np.array(x1.reshape(-1, N_SIDE, N_SIDE), order="C")
        s2 = np.array(x2.reshape(-1, N_SIDE, N_SIDE), order="C")
        b = s1.shape[0]
        steps = np.zeros(b, dtype=np.int64)
        ok = np.zeros(b, dtype=np.bool_)
        p = self.params
        kernel = _settle_batch if (parallel if parallel is not None else b >= self.PARALLEL_MIN) else _settle_serial
        kernel(s1, s2, self._method, self._a, p.s, self._c, p.d1, p.d2, p.dt, self._nmax,
               p.check_every, p.deriv_tol, self._ct, steps, ok)
        y1 = np.where(s1 > 0, 1, -1).astype(np.int8)
        codes = pattern_code(y1)
        time = steps * p.dt
        if single:
            return SettleResult(codes[0], y1[0], time[0], ok[0])
        return SettleResult(codes, y1, time, ok)

    def code(self, x1: np.ndarray, x2: np.ndarray) -> SettleCode:
        """One lattice, only what the controller reads: (code, settled, time).

        The same values as ``int(r.codes), bool(r.settled), float(r.time)`` of
        ``r = self(x1, x2)``, without the batch machinery (no y1, no result arrays) for
        (4, 4) float64 starts under ETD2RK (anything else goes through ``self(x1, x2)``).
        x1, x2 are not modified.
        """
        # plain ndarrays only, dtype by identity (a dtype equal to float64 but another object
        # takes the general path: the same values, only slower)
        if (type(x1) is np.ndarray and type(x2) is np.ndarray and x1.dtype is _F64
                and x2.dtype is _F64 and x1.shape == _SHAPE and x2.shape == _SHAPE
                and self._method == 0):
            code, n, done = _settle_code(x1, x2, self._pf, self._ct)
            if n < 0:
                raise ValueError("initial conditions must be finite")
            return _new_code((code, done, n * self._dt))
        r = self(x1, x2)
        return SettleCode(int(r.codes), bool(r.settled), float(r.time))


@functools.lru_cache(maxsize=16)
def settler_for(params: RDCNNConfig | None) -> Settler:
    """The :class:`Settler` of a parameter set (frozen, so hashable), built once per process
    (its 16 matrix exponentials take ~0.1-0.2 s; a Settler keeps no state between calls, so
    every controller and :func:`settle` share it)."""
    return Settler(params)


def settle(x1, x2, params: RDCNNConfig | None = None) -> SettleResult:
    """Integrate Eq. 1 from (x1, x2) until the lattice settles; see :class:`SettleResult`.

    x1, x2 : (4, 4) or (B, 4, 4) initial states of layers 1 and 2 [state units]
    params : :class:`cnnav.config.RDCNNConfig` (default: the paper's values, ETD2RK, dt = 0.2)

    A batch runs in parallel over its lattices. Deterministic: no randomness inside (x2's
    random start is drawn by the caller, e.g. with :func:`initial_conditions`). The ETD
    factors of each parameter set are computed once and kept (see :class:`Settler`).
    """
    return settler_for(params)(x1, x2)
