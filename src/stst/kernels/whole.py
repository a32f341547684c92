"""The frame with its tanks as one ODE, stepped by classical RK4: pure functions on flat arrays, compiled or not.

:func:`stst.monolithic.monolithic_response` with ``method='RK4'`` runs
:func:`run` for a tank that has a kernel here: the
:class:`~stst.specimens.MultimodalTLD` (its rates and base shear are
:mod:`stst.specimens.tld_multimodal_kernel`'s) or the linear tank of
:func:`~stst.monolithic.linear_tld_ode` (:func:`linear_tank`). The stepping
functions (:func:`linear_tank`, :func:`tank`, :func:`derivative`, :func:`run`)
read their arguments, write only the sequences they are given and return
scalars: nothing is allocated or raised. In CPython the sequences are lists of
floats (the quickest to index one item at a time); :func:`compiled_run`, the
only place that imports numba, compiles the very same functions (no fastmath,
numpy's error model), so both do the same floating-point operations in the
same order and give the same bits.

Equations (those of :mod:`stst.monolithic`): the state is y = [x, d, ḋ], one
tank's state x (the tank kernels read it from index 0) and the frame's
displacements d relative to the ground. The tank's force and rates are
evaluated at a = 0 and a = 1 (they are affine in a), the roof equation is
solved with the tanks' added mass by the Sherman–Morrison formula, and the
rates are taken at the roof's absolute acceleration a_r that results
(:func:`derivative`). Each ground sample interval is split into ``substeps``
RK4 steps with the ground acceleration linear across it.

Layouts
-------
Frame constants ``f`` (:func:`frame_constants`): the number of DOFs ``n``, the
interface DOF ``r``, the tank count n_t, ι_r, u_r; from :data:`F_MATRIX` on,
−[M⁻¹K, M⁻¹C] row by row (n × 2n), then ι, then u = M⁻¹ e_r.

Linear tank constants ``c`` (indices ``L_*``; built by
:func:`stst.monolithic.linear_tld_ode`'s adapter): the number of modes ``m``,
the rigid mass m_0, the amplitude-damping gain and ω_1, m_1; from
:data:`L_ROWS` on ω_j², 2ζ_jω_j and m_j over the modes. A multimodal tank's
constants are :meth:`MultimodalTLD.kernel_constants
<stst.specimens.MultimodalTLD>`.

Outputs of :func:`run`, flat and row by row: ``states`` the state y at every
sample (its first row is the initial state, set by the caller), ``accel`` the
frame's relative acceleration d̈ and ``force`` one tank's force F(x, a_r).

Examples
--------
24 rigid 2 kg masses (a linear tank without modes) on a 100 kg oscillator of
10 kN/m, one second of a constant ground acceleration of 1 m/s² from rest:
d = −(1 − cos ωt)/ω² with ω² = 10⁴/148.

>>> import math
>>> c = [0.0, 2.0, 0.0, 1.0, 0.0]
>>> f = frame_constants(np.array([[-100.0, 0.0]]), np.ones(1), np.array([0.01]), 0, 24).tolist()
>>> states, accel, force = [0.0] * 202, [0.0] * 101, [0.0] * 101
>>> run(LINEAR, c, f, [1.0] * 101, 0.01, 4, states, accel, force, *work(2, 0))
>>> w2 = 1e4 / 148
>>> abs(states[-2] + (1 - math.cos(math.sqrt(w2))) / w2) < 1e-9     # RK4's error: 1.7e-10 m
True
"""

from __future__ import annotations

import functools
import math

import numpy as np

from stst.kernels import cached_njit, require_numba
from stst.specimens import tld_multimodal_kernel as multimodal

__all__ = [
    "LINEAR",
    "MULTIMODAL",
    "frame_constants",
    "work",
    "linear_tank",
    "tank",
    "derivative",
    "run",
    "compiled_run",
]

LINEAR, MULTIMODAL = 0, 1
"""The tank kinds :func:`tank` dispatches on."""

# frame constants f
F_N, F_R, F_COUNT, F_IOTA_R, F_U_R, F_MATRIX = 0, 1, 2, 3, 4, 5
# linear tank constants c
L_N, L_RIGID, L_AMPLITUDE, L_W1, L_M1, L_ROWS = 0, 1, 2, 3, 4, 5


def frame_constants(frame: np.ndarray, iota: np.ndarray, u: np.ndarray, r: int, count: int) -> np.ndarray:
    """The frame constants ``f`` from −[M⁻¹K, M⁻¹C] (``frame``, n × 2n), ι, u = M⁻¹ e_r, ``r`` and the count.

    Examples
    --------
    >>> frame_constants(np.array([[-4.0, -0.1]]), np.ones(1), np.array([0.5]), 0, 24).tolist()
    [1.0, 0.0, 24.0, 1.0, 0.5, -4.0, -0.1, 1.0, 0.5]
    """
    n = iota.size
    head = [float(n), float(r), float(count), float(iota[r]), float(u[r])]
    return np.concatenate([head, np.ravel(frame), iota, u]).astype(float)


def work(n_y: int, n_x: int) -> tuple[list[float], ...]:
    """The work sequences of :func:`run` for a state of ``n_y`` values, ``n_x`` of them the tank's.

    The current state, the stage state, k_1, k_2 + k_3, k_3 / k_4 (``n_y`` each),
    and the tank's rates at a = 0 and a = 1 (``n_x`` each).

    Examples
    --------
    >>> [len(w) for w in work(28, 22)]
    [28, 28, 28, 28, 28, 22, 22]
    """
    return tuple([0.0] * n_y for _ in range(5)) + tuple([0.0] * n_x for _ in range(2))


def linear_tank(c, x, a: float, out) -> float:
    """The linear tank's rates at state ``x`` under support acceleration ``a`` into ``out``; returns its force [N].

    q̈_j = −ω_j² q_j − 2ζ_jω_j q̇_j − a, F = m_0 a − Σ m_j (ω_j² q_j + 2ζ_jω_j q̇_j), and
    with amplitude damping the extra deceleration 2 ζ_extra ω_1 q̇_1 of mode 1
    (and −m_1 times it in F), as :func:`~stst.monolithic.linear_tld_ode`.

    Examples
    --------
    >>> out = [0.0, 0.0]
    >>> linear_tank([1.0, 0.2, 0.0, 10.0, 1.0, 100.0, 0.5, 1.0], [0.01, 0.0], 1.0, out), out
    (-0.8, [0.0, -2.0])
    """
    m = int(c[L_N])
    force = c[L_RIGID] * a
    for j in range(m):
        restoring = c[L_ROWS + j] * x[j] + c[L_ROWS + m + j] * x[m + j]
        out[j] = x[m + j]
        out[m + j] = -restoring - a
        force = force - c[L_ROWS + 2 * m + j] * restoring
    if c[L_AMPLITUDE] > 0.0:
        w1, q1, v1 = c[L_W1], x[0], x[m]
        r = v1 / w1
        extra = 2.0 * c[L_AMPLITUDE] * math.sqrt(q1 * q1 + r * r) * w1 * v1
        out[m] = out[m] - extra
        force = force - c[L_M1] * extra
    return force


def tank(kind: int, c, x, a: float, out) -> float:
    """One tank of ``kind`` (:data:`LINEAR` or :data:`MULTIMODAL`): its rates into ``out``, its force returned.

    The multimodal tank's :func:`~stst.specimens.tld_multimodal_kernel.base_shear`
    evaluates the rates into its work sequence, here ``out``.

    Examples
    --------
    >>> from stst.specimens import MultimodalTLD, paper_tank
    >>> tld = MultimodalTLD(paper_tank(), n_modes=2)
    >>> out = [0.0] * 6
    >>> round(tank(MULTIMODAL, tld.kernel_constants(0.001), [0.0] * 6, 1.0, out), 3), round(out[3], 4)
    (1.004, 1.1262)
    """
    if kind == MULTIMODAL:
        return multimodal.base_shear(c, x, a, out)
    return linear_tank(c, x, a, out)


def derivative(kind: int, c, f, y, ag: float, out, r0, r1) -> float:
    """dy/dt at state ``y`` under ground acceleration ``ag`` into ``out``; returns one tank's force [N].

    The tank's force and rates at a = 0 and a = 1 (``r0``, ``r1`` hold the rates),
    the frame's acceleration without the added mass, the Sherman–Morrison
    correction, then the rates at the roof's absolute acceleration.

    Examples
    --------
    24 rigid 2 kg masses on a 100 kg oscillator of 10 kN/m displaced by 1 cm, the
    ground at rest: d̈ = −k d/(M + 48) and F = 2 d̈.

    >>> c = [0.0, 2.0, 0.0, 1.0, 0.0]                    # a linear tank without modes
    >>> f = frame_constants(np.array([[-100.0, 0.0]]), np.ones(1), np.array([0.01]), 0, 24).tolist()
    >>> out = [0.0, 0.0]
    >>> round(derivative(LINEAR, c, f, [0.01, 0.0], 0.0, out, [], []), 4), round(out[1], 4)
    (-1.3514, -0.6757)
    """
    n = int(f[F_N])
    r = int(f[F_R])
    m2 = len(y) - 2 * n
    count = f[F_COUNT]
    iota_r = f[F_IOTA_R]
    f0 = tank(kind, c, y, 0.0, r0)
    fa = tank(kind, c, y, 1.0, r1) - f0
    added = count * fa  # the tanks' added mass at the roof [kg]
    rigid = count * f0 + added * iota_r * ag
    iota, u = F_MATRIX + 2 * n * n, F_MATRIX + 2 * n * n + n
    for i in range(n):
        z = 0.0
        row = F_MATRIX + 2 * n * i
        for j in range(2 * n):
            z = z + f[row + j] * y[m2 + j]
        out[m2 + n + i] = z - f[iota + i] * ag - f[u + i] * rigid
    g = added * out[m2 + n + r] / (1.0 + added * f[F_U_R])  # Sherman–Morrison
    for i in range(n):
        out[m2 + i] = y[m2 + n + i]
        out[m2 + n + i] = out[m2 + n + i] - f[u + i] * g
    a_r = out[m2 + n + r] + iota_r * ag
    for i in range(m2):
        out[i] = r0[i] + (r1[i] - r0[i]) * a_r
    return f0 + fa * a_r


def run(
    kind: int, c, f, acc, dt: float, substeps: int, states, accel, force, y, ys, k1, k23, k, r0, r1
) -> None:
    """RK4 over every sample interval of ``acc`` (``substeps`` steps each), the outputs at every sample.

    ``states`` holds the initial state in its first row; ``y`` … ``r1`` are
    :func:`work`. The ground acceleration is linear across each interval.

    Examples
    --------
    A rigid 2 kg mass on a 100 kg oscillator of 10 kN/m, the ground at 1 m/s² for one
    sample: the frame lags the ground (relative acceleration −1 m/s² at rest).

    >>> f = frame_constants(np.array([[-100.0, 0.0]]), np.ones(1), np.array([0.01]), 0, 1).tolist()
    >>> states, accel, force = [0.0] * 4, [0.0] * 2, [0.0] * 2
    >>> run(LINEAR, [0.0, 2.0, 0.0, 1.0, 0.0], f, [1.0, 1.0], 0.01, 4, states, accel, force, *work(2, 0))
    >>> accel[0], [round(v, 6) for v in states[2:]]          # d ≈ −t²/2, ḋ ≈ −t
    (-1.0, [-5e-05, -0.009984])
    """
    n_y = len(y)
    n = int(f[F_N])
    m2 = n_y - 2 * n
    h = dt / substeps
    half, sixth = 0.5 * h, h / 6.0
    for i in range(n_y):
        y[i] = states[i]
    force[0] = derivative(kind, c, f, y, acc[0], k1, r0, r1)
    for i in range(n):
        accel[i] = k1[m2 + n + i]
    for s in range(len(acc) - 1):
        a0 = acc[s]
        slope = (acc[s + 1] - a0) / substeps
        for j in range(substeps):
            a_start = a0 + slope * j
            a_mid = a_start + 0.5 * slope
            derivative(kind, c, f, y, a_start, k1, r0, r1)
            for i in range(n_y):
                ys[i] = y[i] + half * k1[i]
            derivative(kind, c, f, ys, a_mid, k23, r0, r1)
            for i in range(n_y):
                ys[i] = y[i] + half * k23[i]
            derivative(kind, c, f, ys, a_mid, k, r0, r1)
            for i in range(n_y):
                k23[i] = k23[i] + k[i]
                ys[i] = y[i] + h * k[i]
            derivative(kind, c, f, ys, a_start + slope, k, r0, r1)
            for i in range(n_y):
                y[i] = y[i] + sixth * (k1[i] + 2.0 * k23[i] + k[i])
        force[s + 1] = derivative(kind, c, f, y, acc[s + 1], k1, r0, r1)
        for i in range(n_y):
            states[(s + 1) * n_y + i] = y[i]
        for i in range(n):
            accel[(s + 1) * n + i] = k1[m2 + n + i]


@functools.cache
def compiled_run():
    """:func:`run` compiled with numba (cached on disk), calling the same functions compiled.

    Raises
    ------
    FastPathUnavailable
        Without numba.

    Examples
    --------
    >>> from stst.kernels import numba_or_none
    >>> numba_or_none() is None or compiled_run().py_func is run
    True
    """
    require_numba()
    from numba.extending import register_jitable

    import stst.kernels.multimodal  # noqa: F401  (registers the multimodal tank's functions with numba)

    for function, inline in ((linear_tank, "always"), (tank, "always"), (derivative, "never")):
        register_jitable(inline=inline, fastmath=False, nogil=True, error_model="numpy")(function)
    return cached_njit(fastmath=False, nogil=True, error_model="numpy")(run)
