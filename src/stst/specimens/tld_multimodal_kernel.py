"""The per-sample arithmetic of :class:`~stst.specimens.MultimodalTLD` as pure functions on flat arrays.

:meth:`MultimodalTLD.step <stst.specimens.MultimodalTLD.step>` runs these
functions as they are; :mod:`stst.kernels.multimodal` compiles the very same
functions for the compiled loop (numba, no fastmath), so both loops do the same
floating-point operations in the same order and give the same bits. Each
function reads its arguments, writes only the sequences it is given and returns
scalars: no array is allocated, nothing is raised, numba is not imported. The sequences are
lists of floats in CPython (the quickest to index one item at a time) and float64
arrays under numba.

Layouts
-------
Constants ``c`` (indices ``C_*``; built by MultimodalTLD): the number of modes
``n`` (1, 2, 3, 5, … 2N−1), sub-steps, sample period, depth, breaking onset
``r_b`` and growth ``c_b``, lid clearance (0 for an open tank), ``σ_1``,
``μ_1…μ_3``, the linear damping ``2 μ_i σ_i ζ_i`` of modes 1–3, ``2 μ_1 σ_1``,
the stiffness ``μ_i σ_i²``, ``p_1``, ``p_3``, the water mass, the Lagrangian's
``A_1…A_3, G_1…G_5``; from :data:`C_LINEAR` on, four rows of the ``n − 3``
linear modes: ``p_i/μ_i``, ``σ_i²``, ``2 ζ_i σ_i``, ``p_i``.

State ``s`` (:func:`initial_state`): ``β_i`` then ``β̇_i`` over the modes, then the
run's record from index ``2n`` (offsets ``R_*``): time, highest wall crest, lid
contacts, time and crest of the first lid contact, time and amplitude of the
first breaking, time the bottom was first reached (``nan`` while not yet).

Work ``w`` (:func:`work_size`): the RK4 stage state, ``k_1``, ``k_2 + k_3``, ``k_3`` / ``k_4``.

Examples
--------
Three samples of the paper's tank, by hand and by its step:

>>> from stst.specimens import MultimodalTLD, paper_tank
>>> tld = MultimodalTLD(paper_tank())
>>> tld.reset(1 / 2048)
>>> n = tld.modes.size
>>> c, s, w = tld.kernel_constants(1 / 2048), initial_state(n), [0.0] * work_size(n)
>>> accelerations = [1.0, 2.0, 0.5]
>>> by_hand = [sample(c, s, w, a_prev, a, k == 0)[0]
...            for k, (a_prev, a) in enumerate(zip([0.0, *accelerations], accelerations))]
>>> by_hand == [tld.step(0.0, 0.0, a) for a in accelerations], s[2 * n + R_T] == 2 / 2048
(True, True)
"""

from __future__ import annotations

import math

__all__ = [
    "initial_state",
    "work_size",
    "breaking_ratio",
    "solve_symmetric3",
    "rates",
    "rk4_foh",
    "walls",
    "watch",
    "base_shear",
    "sample",
]

# constants c
C_N, C_SUBSTEPS, C_DT, C_DEPTH, C_ONSET, C_CB, C_LID, C_W1 = 0, 1, 2, 3, 4, 5, 6, 7
C_MU1, C_MU2, C_MU3, C_D1, C_D2, C_D3, C_BREAK, C_K = 8, 9, 10, 11, 12, 13, 14, 15
C_P1, C_P3, C_MASS = 16, 17, 18
C_A1, C_A2, C_A3, C_G1, C_G2, C_G3, C_G4, C_G5 = 19, 20, 21, 22, 23, 24, 25, 26
C_LINEAR = 27
# the record in the state, after the 2n modal values
R_T, R_CREST, R_CONTACTS, R_LID_T, R_LID_CREST, R_BREAK_T, R_BREAK_AMPLITUDE, R_BOTTOM_T = range(8)
RECORD_SIZE = 8
# what watch() saw for the first time, as bits
W_BREAKING, W_BOTTOM, W_LID = 1, 2, 4
# breaking is reported once its (uncalibrated) damping reaches this fraction of mode 1's linear damping
BREAKING_WARNING_FRACTION = 0.1


def initial_state(n: int) -> list[float]:
    """The water at rest and an empty record, for ``n`` modes.

    Examples
    --------
    >>> s = initial_state(3)
    >>> len(s), s[:6], s[6 + R_LID_T]
    (14, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], nan)
    """
    record = [0.0] * RECORD_SIZE
    for k in (R_LID_T, R_BREAK_T, R_BOTTOM_T):
        record[k] = math.nan
    return [0.0] * (2 * n) + record


def work_size(n: int) -> int:
    """Length of the work array for ``n`` modes: four vectors of the state ``[β, β̇]``.

    Examples
    --------
    >>> work_size(11)
    88
    """
    return 8 * n


def breaking_ratio(c, b1: float, v1: float) -> float:
    """``ζ_b = c_b (Â/h − r_b)²`` above the onset (else 0), ``Â = √(β_1² + (β̇_1/σ_1)²)``.

    Examples
    --------
    >>> c = [0.0] * C_LINEAR
    >>> c[C_DEPTH], c[C_ONSET], c[C_CB], c[C_W1] = 0.04, 0.25, 4.0, 17.4
    >>> round(breaking_ratio(c, 0.02, 0.0), 4), breaking_ratio(c, 0.005, 0.0)   # Â/h = 0.5: 4 × 0.25²
    (0.25, 0.0)
    """
    r = v1 / c[C_W1]
    excess = math.sqrt(b1 * b1 + r * r) / c[C_DEPTH] - c[C_ONSET]
    return c[C_CB] * excess * excess if excess > 0.0 else 0.0


def solve_symmetric3(m11, m12, m13, m22, m23, m33, r1, r2, r3):
    """``x`` with ``M x = r`` for the symmetric 3 × 3 ``M``, by its adjugate; ``nan`` if ``M`` is singular.

    Examples
    --------
    >>> solve_symmetric3(2.0, 0.0, 0.0, 4.0, 0.0, 1.0, 1.0, 1.0, 1.0)
    (0.5, 0.25, 1.0)
    >>> solve_symmetric3(1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0)
    (nan, nan, nan)
    """
    i11 = m22 * m33 - m23 * m23
    i12 = m13 * m23 - m12 * m33
    i13 = m12 * m23 - m13 * m22
    i22 = m11 * m33 - m13 * m13
    i23 = m12 * m13 - m11 * m23
    i33 = m11 * m22 - m12 * m12
    det = m11 * i11 + m12 * i12 + m13 * i13
    if det == 0.0:
        return math.nan, math.nan, math.nan
    return (
        (i11 * r1 + i12 * r2 + i13 * r3) / det,
        (i12 * r1 + i22 * r2 + i23 * r3) / det,
        (i13 * r1 + i23 * r2 + i33 * r3) / det,
    )


def rates(c, x, xo: int, a: float, out, oo: int) -> None:
    """``dx/dt`` of the state at ``x[xo:]`` under the table acceleration ``a``, into ``out[oo:]``.

    ``β̈_1…β̈_3`` from the 3 × 3 Euler–Lagrange system ``M(β) β̈ = p a + f(β, β̇)``
    (:func:`solve_symmetric3`), the linear modes from their oscillators.

    Examples
    --------
    >>> from stst.specimens import MultimodalTLD, paper_tank
    >>> tld = MultimodalTLD(paper_tank(), n_modes=2)
    >>> out = [0.0] * 6
    >>> rates(tld._c, [0.0] * 6, 0, 1.0, out, 0)
    >>> [round(v, 4) for v in out]       # β̈_i = (4 T_i/(iπ)) a at rest
    [0.0, 0.0, 0.0, 1.1262, 0.0, 0.4242]
    """
    n = int(c[C_N])
    for i in range(n):
        out[oo + i] = x[xo + n + i]
    b1, b2, b3 = x[xo], x[xo + 1], x[xo + 2]
    v1, v2, v3 = x[xo + n], x[xo + n + 1], x[xo + n + 2]
    A1, A2, A3 = c[C_A1], c[C_A2], c[C_A3]
    G1, G2, G3, G4, G5 = c[C_G1], c[C_G2], c[C_G3], c[C_G4], c[C_G5]
    m11 = c[C_MU1] + 2.0 * (A1 * b2 + A3 * b1 * b1 + G4 * b1 * b3)
    m12 = A2 * b1 + G2 * b3
    m13 = G1 * b2 + G3 * b1 * b1
    m22, m23, m33 = c[C_MU2], G5 * b1, c[C_MU3]
    # Ṁ β̇ − ½ β̇ᵀ (∂_i M) β̇: the velocity-quadratic (gyroscopic and centripetal) terms
    dm11 = (4.0 * A3 * b1 + 2.0 * G4 * b3) * v1 + 2.0 * A1 * v2 + 2.0 * G4 * b1 * v3
    dm12 = A2 * v1 + G2 * v3
    dm13 = 2.0 * G3 * b1 * v1 + G1 * v2
    c1 = (
        dm11 * v1
        + dm12 * v2
        + dm13 * v3
        - ((2.0 * A3 * b1 + G4 * b3) * v1 * v1 + A2 * v1 * v2 + 2.0 * G3 * b1 * v1 * v3 + G5 * v2 * v3)
    )
    c2 = (A2 - A1) * v1 * v1 + (G2 + G5 - G1) * v1 * v3
    c3 = (2.0 * G3 - G4) * b1 * v1 * v1 + (G1 + G5 - G2) * v1 * v2
    damp1 = c[C_D1] + c[C_BREAK] * breaking_ratio(c, b1, v1)
    k = c[C_K]
    r1 = c[C_P1] * a - k * b1 - damp1 * v1 - c1
    r2 = -k * b2 - c[C_D2] * v2 - c2
    r3 = c[C_P3] * a - k * b3 - c[C_D3] * v3 - c3
    acc1, acc2, acc3 = solve_symmetric3(m11, m12, m13, m22, m23, m33, r1, r2, r3)
    out[oo + n] = acc1
    out[oo + n + 1] = acc2
    out[oo + n + 2] = acc3
    m = n - 3
    for j in range(m):
        gain, w2, damping = c[C_LINEAR + j], c[C_LINEAR + m + j], c[C_LINEAR + 2 * m + j]
        out[oo + n + 3 + j] = gain * a - w2 * x[xo + 3 + j] - damping * x[xo + n + 3 + j]


def rk4_foh(c, x, w, a0: float, a1: float) -> None:
    """Advance the state ``x`` over one sample: classical RK4 sub-steps, the acceleration linear from ``a0`` to ``a1``.

    Examples
    --------
    >>> from stst.specimens import MultimodalTLD, paper_tank
    >>> tld = MultimodalTLD(paper_tank(), n_modes=2)
    >>> tld.reset(1 / 2048)
    >>> x = [0.0] * 6
    >>> rk4_foh(tld._c, x, [0.0] * work_size(3), 1.0, 1.0)
    >>> [round(v * 1e3, 5) for v in x[3:]]          # β̇ ≈ β̈ dt [mm/s]
    [0.54989, 0.0, 0.2071]
    """
    n2 = 2 * int(c[C_N])
    k1, k23, k = n2, 2 * n2, 3 * n2  # offsets in w; the stage state is at 0
    substeps = int(c[C_SUBSTEPS])
    h = c[C_DT] / substeps
    half, sixth = 0.5 * h, h / 6.0
    slope = (a1 - a0) / substeps
    for j in range(substeps):
        a_start = a0 + slope * j
        a_mid = a_start + 0.5 * slope
        rates(c, x, 0, a_start, w, k1)
        for i in range(n2):
            w[i] = x[i] + half * w[k1 + i]
        rates(c, w, 0, a_mid, w, k23)
        for i in range(n2):
            w[i] = x[i] + half * w[k23 + i]
        rates(c, w, 0, a_mid, w, k)
        for i in range(n2):
            w[k23 + i] = w[k23 + i] + w[k + i]
            w[i] = x[i] + h * w[k + i]
        rates(c, w, 0, a_start + slope, w, k)
        for i in range(n2):
            x[i] = x[i] + sixth * (w[k1 + i] + 2.0 * w[k23 + i] + w[k + i])


def walls(c, x):
    """Free-surface elevations ``(η(0), η(L))`` at the two walls: ``Σ β_i`` and ``Σ cos(iπ) β_i``.

    Examples
    --------
    >>> walls([3.0], [0.01, 0.002, 0.0, 0.0, 0.0, 0.0])
    (0.012, -0.008)
    """
    n = int(c[C_N])
    near = x[0]
    far = -x[0]
    for i in range(1, n):
        near = near + x[i]
        far = far + x[i] if i == 1 else far - x[i]  # modes 1, 2, 3, 5, 7, …: only mode 2 is even
    return near, far


def watch(c, s) -> int:
    """Record the sample in the state's record; the :data:`W_BREAKING`, :data:`W_BOTTOM`, :data:`W_LID` seen first now.

    Breaking counts from the first sample at which its damping ratio reaches
    ``BREAKING_WARNING_FRACTION`` (10 %) of mode 1's linear one: just above the
    onset it adds nothing (it grows from 0 as the square of the excess), so the
    response does not yet depend on the uncalibrated ``c_b``.

    Examples
    --------
    >>> from stst.specimens import MultimodalTLD, paper_tank
    >>> tld = MultimodalTLD(paper_tank(), n_modes=2, lid_clearance=0.01)
    >>> s = initial_state(3)
    >>> s[0] = 0.02                                      # a 2 cm first mode: breaking, lid
    >>> watch(tld._c, s) == W_BREAKING | W_LID, watch(tld._c, s), s[6 + R_CONTACTS]
    (True, 0, 2.0)
    """
    n = int(c[C_N])
    r = 2 * n
    h = c[C_DEPTH]
    near, far = walls(c, s)
    crest = far if far > near else near
    trough = far if far < near else near
    if crest > s[r + R_CREST]:
        s[r + R_CREST] = crest
    t = s[r + R_T]
    b1, v1 = s[0], s[n] / c[C_W1]
    amplitude = math.sqrt(b1 * b1 + v1 * v1)
    seen = 0
    breaking = breaking_ratio(c, s[0], s[n])
    if breaking > 0.0 and breaking >= BREAKING_WARNING_FRACTION * c[C_D1] / c[C_BREAK]:
        if math.isnan(s[r + R_BREAK_T]):
            s[r + R_BREAK_T] = t
            s[r + R_BREAK_AMPLITUDE] = amplitude
            seen += W_BREAKING
    if trough <= -h and math.isnan(s[r + R_BOTTOM_T]):
        s[r + R_BOTTOM_T] = t
        seen += W_BOTTOM
    lid = c[C_LID]
    if lid > 0.0 and crest >= lid:
        s[r + R_CONTACTS] = s[r + R_CONTACTS] + 1.0
        if math.isnan(s[r + R_LID_T]):
            s[r + R_LID_T] = t
            s[r + R_LID_CREST] = crest
            seen += W_LID
    return seen


def base_shear(c, x, a: float, w) -> float:
    """``F = m_w a − Σ p_i β̈_i`` [N] at the state ``x`` (``w``: work for the rates).

    Examples
    --------
    >>> from stst.specimens import MultimodalTLD, paper_tank
    >>> tld = MultimodalTLD(paper_tank())
    >>> round(base_shear(tld._c, initial_state(11), 1.0, [0.0] * 22), 3)
    0.987
    """
    n = int(c[C_N])
    rates(c, x, 0, a, w, 0)
    m = n - 3
    linear = 0.0
    for j in range(m):
        linear = linear + c[C_LINEAR + 3 * m + j] * w[n + 3 + j]
    return c[C_MASS] * a - (c[C_P1] * w[n] + c[C_P3] * w[n + 2] + linear)


def sample(c, s, w, a_prev: float, a: float, first: bool):
    """One sample of the tank: advance from ``a_prev`` to ``a`` (unless ``first``), record, base shear.

    Returns
    -------
    force : float
        The base shear [N], not finite if the modal system diverged.
    seen : int
        What :func:`watch` saw for the first time.

    Examples
    --------
    >>> from stst.specimens import MultimodalTLD, paper_tank
    >>> tld = MultimodalTLD(paper_tank())
    >>> tld.reset(1 / 2048)
    >>> s, w = initial_state(11), [0.0] * work_size(11)
    >>> [round(sample(tld._c, s, w, 0.0, 1.0, k == 0)[0], 3) for k in range(3)]
    [0.987, 0.987, 0.987]
    """
    if not first:
        rk4_foh(c, s, w, a_prev, a)
        r = 2 * int(c[C_N])
        s[r + R_T] = s[r + R_T] + c[C_DT]
    seen = watch(c, s)
    return base_shear(c, s, a, w), seen
