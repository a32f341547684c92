"""The STST loop (paper §3.3, steps 2–8) and the STT compiled with numba, on the arrays of :mod:`stst.kernels.plan`.

Importing this module imports numba and compiles on first call (cached on
disk). The arithmetic is that of the blocks' Python methods, operation for
operation where it matters, so that the signals agree with
:meth:`stst.hybrid.HybridTest.run` to round-off; the loop can be run in chunks
of integration steps (the state lives in the arrays between calls), which gives
the same signals as one call.

The measured channels (:func:`stst.kernels.plan.sensor_plan`) come as
``channels`` (per channel: whether it draws, its noise standard deviation, its
resolution) and ``draws`` (row m: the seeded deviates of sample m, drawn ahead
in the Python loop's order); a reading is the true value plus
``noise_std · deviate``, then quantised, as :meth:`stst.table.Sensor.read` and
:meth:`stst.specimens.ForceMeasurementTable.step` form it.

State vector ``st`` (floats), see the ``S_*`` indices: the CDM's a^I_{i−1}, the
last measurement (measured and true d, v, a), the PID's integral, derivative and
previous error, the positions of the ring buffers, the specimen's previous
table acceleration and its first-sample flag, the first wall-wave excess.

Examples
--------
>>> from stst.kernels.loop import STATUS_OK, STATUS_TRIP, STATUS_DIVERGED
>>> STATUS_OK, STATUS_TRIP, STATUS_DIVERGED
(0, 1, 2)
"""

from __future__ import annotations

import math

import numpy as np

from stst.kernels import cached_njit, require_numba
from stst.kernels.borrow import borrow
from stst.kernels.multimodal import sample as multimodal_sample
from stst.kernels.products import dot, matvec_into, sparse_matvec_into

numba = require_numba()
# error_model="numpy": a division by zero gives inf or nan as in numpy (never reached with valid
# parameters) instead of raising, which keeps exception paths, and their reference counting, out of the loop
njit = cached_njit(fastmath=False, nogil=True, error_model="numpy")
inline = cached_njit(fastmath=False, nogil=True, error_model="numpy", inline="always")

__all__ = [
    "STATUS_OK",
    "STATUS_TRIP",
    "STATUS_DIVERGED",
    "STATUS_ERROR",
    "STATE_SIZE",
    "run_steps",
    "run_ramp",
    "run_stt",
    "run_stt_ramp",
]

STATUS_OK, STATUS_TRIP, STATUS_DIVERGED = 0, 1, 2

# indices into the state vector
S_HAS_A_PREV, S_A_PREV = 0, 1
S_MEAS = 2  # 6 values: measured d, v, a, true d, v, a
S_PID_I, S_PID_D, S_PID_E = 8, 9, 10
S_LINE_POS, S_PEND_POS = 11, 12
S_SPEC_FIRST, S_SPEC_A_PREV = 13, 14
S_WARN, S_WARN_VALUE = 15, 16
S_ERROR, S_ERROR_VALUE = 17, 18  # a specimen's refusal: 1 a dry cell, 2 the Courant number above 1,
# 3 the multimodal tank diverged (the value: the table acceleration)
S_GIVEN_D, S_GIVEN_V = 19, 20  # the last target of the step before (stst.loop.TableLoop.check_commands)
STATE_SIZE = 21

# trip indices beyond the four limits (stst.envelope.LIMIT_NAMES): the command checks (COMMAND_CHECKS)
T_OUT_OF_RANGE, T_DISCONTINUOUS = 4, 5
STATUS_ERROR = 3

# the shallow-water tank's constants in the specimen parameters (sp), after the 12 of a linear unit
SP_KIND = 12  # 0 a linear unit, 1 the shallow-water tank, 2 the multimodal tank
SW_H, SW_G, SW_DX, SW_SIGMA, SW_BREAK_H, SW_G_BREAK = 13, 14, 15, 16, 17, 18
SW_LAMBDA_H, SW_LAMBDA_BREAK, SW_C_MAX, SW_SUBSTEPS, SW_DT, SW_RHO_B, SW_CELLS = 19, 20, 21, 22, 23, 24, 25

# a linear tank's amplitude-dependent first-mode damping in sp, after SP_KIND (stst.specimens.LinearTLD)
AD_COEF, AD_W1, AD_DT, AD_M1, AD_DEPTH = 13, 14, 15, 16, 17

# where the multimodal tank's constants (stst.specimens.tld_multimodal_kernel) start in sp
MM_CONSTANTS = 13

# profile kinds, in the order of stst.profiles.PROFILES
P_QUADRATIC, P_CUBIC, P_LINEAR, P_HOLD = 0, 1, 2, 3


@inline
def _quantise(value, resolution):
    if resolution == 0.0:
        return value
    return round(value / resolution) * resolution


@inline
def _read(value, m, q, channels, draws):
    """Channel q's reading of ``value`` at sample m: + noise_std · deviate where it draws, then quantised."""
    if channels[0, q] != 0.0:
        value += channels[1, q] * draws[m, q]
    return _quantise(value, channels[2, q])


@inline
def _profile(kind, d, v, a, d_next, a_prev, has_prev, dt, dt2, tau, out):
    """stst.profiles.profile_at at one offset ``tau`` (dt2 = dt**2; tau² and tau³ as products, as there)."""
    if kind == P_QUADRATIC:
        out[0] = d + v * tau + 0.5 * a * (tau * tau)
        out[1] = v + a * tau
        out[2] = a
    elif kind == P_CUBIC:
        jerk = (a - a_prev) / dt if has_prev else 0.0
        v0 = v - jerk * dt2 / 6
        out[0] = d + v0 * tau + 0.5 * a * (tau * tau) + jerk * (tau * tau * tau) / 6
        out[1] = v0 + a * tau + 0.5 * jerk * (tau * tau)
        out[2] = a + jerk * tau
    elif kind == P_LINEAR:
        slope = (d_next - d) / dt
        out[0] = d + slope * tau
        out[1] = slope
        out[2] = 0.0
    else:
        out[0] = d_next
        out[1] = 0.0
        out[2] = 0.0


@inline
def _controller(kind, cp, st, r0, r1, r2, y0, y1, y2):
    """PID (kind 0: cp = kp, ki_dt, filt_a, filt_b, limit, kvff) or TVC (kind 1: cp = row[6], limit)."""
    if kind == 0:
        e = (r0 - y0) * 1000.0
        feedforward = cp[5] * (r1 * 1000.0) if cp[5] != 0.0 else 0.0
        derivative = cp[2] * st[S_PID_D] + cp[3] * (e - st[S_PID_E])
        candidate = st[S_PID_I] + cp[1] * e
        u = cp[0] * e + candidate + derivative + feedforward
        limit = cp[4]
        if abs(u) > limit:
            if u * e > 0.0:
                candidate = st[S_PID_I]
                u = cp[0] * e + candidate + derivative + feedforward
            u = max(-limit, min(limit, u))
        st[S_PID_I] = candidate
        st[S_PID_D] = derivative
        st[S_PID_E] = e
        return u
    u = (
        cp[0] * (r0 * 1000.0)
        + cp[1] * (r1 * 1000.0)
        + cp[2] * (r2 * 1000.0)
        + cp[3] * (y0 * 1000.0)
        + cp[4] * (y1 * 1000.0)
        + cp[5] * (y2 * 1000.0)
    )
    limit = cp[6]
    return max(-limit, min(limit, u))


@inline
def _table_step(u, load, x, work, ad, bd, crow_a, d_load, tp, line, st, m, channels, draws):
    """The servo table of stst.table.ShakingTable: saturation, quantisation, delay, flow limit, end stop.

    tp = command_limit, command_resolution, delay_samples, flow_limit (V), stroke (mm);
    its sensors (channels 0–2) read sample m, the one it steps to.
    """
    if abs(u) > tp[0]:
        u = math.copysign(tp[0], u)
    u = _quantise(u, tp[1])
    n_delay = int(tp[2])
    if n_delay > 0:
        pos = int(st[S_LINE_POS])
        held = line[pos]
        line[pos] = u
        st[S_LINE_POS] = (pos + 1) % n_delay
        u = held
    if abs(u) > tp[3]:
        u = math.copysign(tp[3], u)
    matvec_into(ad, x, work)
    for r in range(x.size):
        x[r] = work[r] + (bd[r, 0] * u + bd[r, 1] * load)
    limit = tp[4]
    if abs(x[0]) > limit:
        sign_x = x[0]
        x[0] = math.copysign(limit, sign_x)
        if x[1] * sign_x > 0.0:
            x[1] = 0.0
        x[2] = x[0]
    acc = dot(crow_a, x)
    true_d = x[0] / 1000.0
    true_v = x[1] / 1000.0
    true_a = (acc + d_load * load) / 1000.0
    st[S_MEAS + 3] = true_d
    st[S_MEAS + 4] = true_v
    st[S_MEAS + 5] = true_a
    st[S_MEAS] = _read(true_d, m, 0, channels, draws)
    st[S_MEAS + 1] = _read(true_v, m, 1, channels, draws)
    st[S_MEAS + 2] = _read(true_a, m, 2, channels, draws)


@inline
def _table_at_rest(st, channels, draws):
    """The table's sensors at sample 0, at rest (stst.table.ShakingTable.reset)."""
    for q in range(3):
        st[S_MEAS + q] = _read(st[S_MEAS + 3 + q], 0, q, channels, draws)


@inline
def _ideal_follow(d, v, a, differenced, fs, st):
    if differenced:
        v = (d - st[S_MEAS]) * fs
        a = (v - st[S_MEAS + 1]) * fs
    for q in range(2):
        st[S_MEAS + 3 * q] = d
        st[S_MEAS + 3 * q + 1] = v
        st[S_MEAS + 3 * q + 2] = a


@inline
def _sw_advance(sx, swork, sp, st, dts, a_mid):
    """stst.specimens.ShallowWaterTLD._advance on the state sx = (η, u, g_face, λ_face); False on a refusal."""
    nc = int(sp[SW_CELLS])
    h, dx = sp[SW_H], sp[SW_DX]
    eta0, u0, g0_, l0 = 0, nc, 2 * nc + 1, 3 * nc  # offsets of η (nc), u (nc + 1), g_face, λ_face (nc − 1)
    q0, w0 = 0, nc + 1  # offsets in swork: q (nc + 1), the new u (nc − 1)
    swork[q0] = 0.0
    swork[q0 + nc] = 0.0
    for f in range(1, nc):
        uf = sx[u0 + f]
        up = sx[eta0 + f - 1] if uf > 0.0 else sx[eta0 + f]
        swork[q0 + f] = (h + up) * uf
    coef = dts * sp[SW_SIGMA] / dx
    for c in range(nc):
        sx[eta0 + c] -= coef * (swork[q0 + c + 1] - swork[q0 + c])
    two_dx, dx2 = 2.0 * dx, dx**2
    half_dts = 0.5 * dts
    for j in range(nc - 1):
        depth = h + 0.5 * (sx[eta0 + j] + sx[eta0 + j + 1])
        if depth <= 0.0:
            st[S_ERROR] = 1.0
            return False
        breaking = max(abs(sx[eta0 + j]), abs(sx[eta0 + j + 1])) > sp[SW_BREAK_H]
        g_face = sp[SW_G_BREAK] if breaking else sp[SW_G]
        lam = sp[SW_LAMBDA_H] / depth + (sp[SW_LAMBDA_BREAK] if breaking else 0.0)
        f = j + 1
        ui = sx[u0 + f]
        second = (sx[u0 + f + 1] - sx[u0 + f]) - (sx[u0 + f] - sx[u0 + f - 1])
        advection = ui * (sx[u0 + f + 1] - sx[u0 + f - 1]) / two_dx - half_dts * (ui * ui) * second / dx2
        rhs = -advection - g_face * (sx[eta0 + f] - sx[eta0 + f - 1]) / dx - a_mid
        swork[w0 + j] = (ui + dts * rhs) / (1.0 + dts * lam)
        sx[g0_ + j] = g_face
        sx[l0 + j] = lam
    peak = 0.0
    for j in range(nc - 1):
        sx[u0 + j + 1] = swork[w0 + j]
    for f in range(nc + 1):
        peak = max(peak, abs(sx[u0 + f]))
    courant = (sp[SW_C_MAX] + peak) * dts / dx
    if courant > 1.0:
        st[S_ERROR] = 2.0
        st[S_ERROR_VALUE] = courant
        return False
    return True


@inline
def _sw_force(a, sx, swork, sp, st):
    """stst.specimens.ShallowWaterTLD.step: the water's sub-steps, then its base shear."""
    nc = int(sp[SW_CELLS])
    h, dx = sp[SW_H], sp[SW_DX]
    eta0, u0, g0_, l0 = 0, nc, 2 * nc + 1, 3 * nc
    if st[S_SPEC_FIRST] == 0.0:
        a_prev = st[S_SPEC_A_PREV]
        n = int(sp[SW_SUBSTEPS])
        dts = sp[SW_DT] / n
        for i in range(n):
            if not _sw_advance(sx, swork, sp, st, dts, a_prev + (a - a_prev) * (i + 0.5) / n):
                return 0.0
    st[S_SPEC_FIRST] = 0.0
    st[S_SPEC_A_PREV] = a
    interior = 0.0
    for j in range(nc - 1):
        depth = h + 0.5 * (sx[eta0 + j] + sx[eta0 + j + 1])
        term = depth * (sx[g0_ + j] * (sx[eta0 + j + 1] - sx[eta0 + j]) + sx[l0 + j] * sx[u0 + j + 1] * dx)
        interior = term if j == 0 else interior + term
    walls = dx * a * (h + 0.5 * (sx[eta0] + sx[eta0 + nc - 1]))
    return sp[SW_RHO_B] * (walls - interior)


@inline
def _multimodal(a, sx, swork, sp, st):
    """stst.specimens.MultimodalTLD.step, the same functions: RK4 sub-steps, the run's record, base shear.

    sx: the modes and the record (tld_multimodal_kernel.initial_state); swork: its work array.
    """
    first = st[S_SPEC_FIRST] != 0.0
    force, _ = multimodal_sample(sp[MM_CONSTANTS:], sx, swork, st[S_SPEC_A_PREV], a, first)
    st[S_SPEC_FIRST] = 0.0
    st[S_SPEC_A_PREV] = a
    if not math.isfinite(force) and st[S_ERROR] == 0.0:
        st[S_ERROR] = 3.0
        st[S_ERROR_VALUE] = a
    return force


@inline
def _specimen(d, v, a, sx, swork, phi, g0, g1, srow, sp, wall, st, out, m, channels, draws):
    """Unit (exact FOH state, F = srow·x + dd d + dv v + da a) × n, measurement table, × factor.

    The unit is sp[SP_KIND]'s: a linear one, the shallow-water tank or the multimodal tank.
    phi: the unit's FOH matrix as compressed columns (indptr, indices, data): the
    modes of a tank are uncoupled, so most of it is zero.

    sp = dd, dv, da, n, has_fmt, plate_and_shells, sensor_scale, subtracted, bias,
    shell_true, factor, wave_limit. The measurement table's sensors (channels 3–4) read
    sample m. Writes (fed back, true, table load) into out.
    """
    if sp[SP_KIND] == 1.0:
        unit = _sw_force(a, sx, swork, sp, st)
    elif sp[SP_KIND] == 2.0:
        unit = _multimodal(a, sx, swork, sp, st)
    else:
        unit = _linear_unit(d, v, a, sx, swork, phi, g0, g1, srow, sp, wall, st)
    _composed(unit, a, sp, out, m, channels, draws)


@inline
def _linear_unit(d, v, a, sx, swork, phi, g0, g1, srow, sp, wall, st):
    """F_unit of a linear unit: exact FOH state, F = srow·x + dd d + dv v + da a."""
    n_state = sx.size
    if st[S_SPEC_FIRST] == 0.0 and n_state > 0:  # stst.arith.foh_update
        a_prev = st[S_SPEC_A_PREV]
        sparse_matvec_into(phi[0], phi[1], phi[2], sx, swork)
        for r in range(n_state):
            sx[r] = (swork[r] + g0[r] * a_prev) + g1[r] * a
    st[S_SPEC_FIRST] = 0.0
    st[S_SPEC_A_PREV] = a
    extra = 0.0
    if sp[AD_COEF] != 0.0:  # stst.specimens.LinearTLD.step: the first mode's velocity decays
        n, w1 = n_state // 2, sp[AD_W1]
        q1, v1 = sx[0], sx[n]
        r = v1 / w1
        zeta_extra = sp[AD_COEF] * math.sqrt(q1 * q1 + r * r) / sp[AD_DEPTH]
        sx[n] = v1 * math.exp(-2.0 * zeta_extra * w1 * sp[AD_DT])
        extra = 2.0 * sp[AD_M1] * zeta_extra * w1 * sx[n]
    acc = dot(srow, sx)
    if sp[0] == 0.0 and sp[1] == 0.0:
        unit = sp[2] * a + acc - extra
    else:
        unit = sp[2] * a + sp[1] * v + sp[0] * d + acc - extra
    if st[S_WARN] == 0.0 and wall.size > 0:
        elevation = 0.0
        for c in range(wall.size):
            elevation += wall[c] * sx[c]
        if abs(-elevation) > sp[11]:
            st[S_WARN] = 1.0
            st[S_WARN_VALUE] = abs(-elevation)
    return unit


@inline
def _composed(unit, a, sp, out, m, channels, draws):
    """× n units, the measurement table (its sensors read sample m), × factor.

    Writes (fed back, true, table load) into out.
    """
    force = sp[3] * unit
    if sp[4] != 0.0:
        total = force + sp[5] * a
        a_up = _read(a + sp[8], m, 3, channels, draws)
        measured = _read(sp[6] * total, m, 4, channels, draws)
        output = measured - sp[7] * a_up
        out[0] = sp[10] * output
        out[1] = force + sp[9] * a
        out[2] = total
    else:
        out[0] = sp[10] * force
        out[1] = out[0] / sp[10]
        out[2] = out[1]


@inline
def _measure(m, sx, swork, phi, g0, g1, srow, sp, wall, st, measured, true, force, spec_out, channels, draws):
    for q in range(3):
        measured[m, q] = st[S_MEAS + q]
        true[m, q] = st[S_MEAS + 3 + q]
    d, v, a = st[S_MEAS + 3], st[S_MEAS + 4], st[S_MEAS + 5]
    _specimen(d, v, a, sx, swork, phi, g0, g1, srow, sp, wall, st, spec_out, m, channels, draws)
    for q in range(3):
        force[m, q] = spec_out[q]


@inline
def _fir(weights, past, q, value):
    """Push ``value`` into row ``q`` of ``past`` (newest first) and return Σ_j w_j past_j, summed in order."""
    for j in range(weights.size - 1, 0, -1):
        past[q, j] = past[q, j - 1]
    past[q, 0] = value
    total = 0.0
    for j in range(weights.size):
        total += weights[j] * past[q, j]
    return total


@inline
def _check(bounds, st, u):
    """Index of the first limit exceeded (stroke, velocity, acceleration, valve), or -1."""
    for q in range(3):
        if not abs(st[S_MEAS + q]) <= bounds[q]:
            return q
    if not abs(u) <= bounds[3]:
        return 3
    return -1


@inline
def _refused(profile, t_d, t_v, t_a, t_next, a_prev, has_prev, dt, dt2, n, fs, ideal, lead, i,
             g_v, g_d, c_a, c_v, c_d, bounds, st, rd, ld, result):  # fmt: skip
    """stst.envelope.TableLimits.check_commands on step i's commands before any is given.

    Returns True when one is refused, with ``result`` = (·, the last sample recorded, the trip index
    T_OUT_OF_RANGE or T_DISCONTINUOUS, its value, ·, the last command index, the quantity: 0 d,
    1 v, 2 a); otherwise moves the last target (S_GIVEN_D, S_GIVEN_V) to the step's last.
    ``rd`` and ``ld`` are work arrays of 3.
    """
    d_prev, v_prev = st[S_GIVEN_D], st[S_GIVEN_V]
    shift = 1 if ideal else 0
    for k in range(n):
        tau = (k + 1) / fs if ideal else k / fs
        j = i * n + k + shift
        _profile(profile, t_d, t_v, t_a, t_next, a_prev, has_prev, dt, dt2, tau, rd)
        if lead != 0.0:
            _profile(profile, t_d, t_v, t_a, t_next, a_prev, has_prev, dt, dt2, tau + lead, ld)
        else:
            ld[0], ld[1], ld[2] = rd[0], rd[1], rd[2]
        w0, w1 = rd[0] + g_d[j], rd[1] + g_v[j]
        c0, c1, c2 = ld[0] + c_d[j], ld[1] + c_v[j], ld[2] + c_a[j]
        index, q, value = -1, 0, 0.0
        if not abs(c0) <= bounds[0]:
            index, q, value = T_OUT_OF_RANGE, 0, c0
        elif not abs(c1) <= bounds[1]:
            index, q, value = T_OUT_OF_RANGE, 1, c1
        elif not abs(c2) <= bounds[2]:
            index, q, value = T_OUT_OF_RANGE, 2, c2
        elif not abs(w0 - d_prev) * fs <= bounds[1]:
            index, q, value = T_DISCONTINUOUS, 0, (w0 - d_prev) * fs
        elif not abs(w1 - v_prev) <= bounds[2] * dt:
            index, q, value = T_DISCONTINUOUS, 1, (w1 - v_prev) / dt
        if index >= 0:
            result[1] = i * n
            result[2] = index
            result[3] = value
            result[5] = i * n + shift - 1
            result[6] = q
            return True
        d_prev, v_prev = w0, w1
    st[S_GIVEN_D], st[S_GIVEN_V] = d_prev, v_prev
    return False


@njit
def run_steps(
    i0, i1, steps, n, dt, fs, ideal, differenced, profile, latency, lead,
    A_inv, B, D, M, K, Mi, e_vec, k_if,
    cdm_d, cdm_d_prev,
    g_a, g_v, g_d, c_a, c_v, c_d, ag_slow,
    ckind, cp, ad, bd, crow_a, d_load, tp, line, x,
    sx, swork, phi, g0, g1, srow, sp, wall,
    watched, bounds, pending, weights, past, st, channels, draws,
    target, command, measured, true, valve, force, response, fed_back, result, scratch,
):  # fmt: skip
    """Integration steps i0 … i1−1 (i1 = steps + 1 records the last knot); see HybridTest.run.

    Writes ``result`` = (status, last recorded sample, trip limit index, trip
    value, last step index, last command index, the command check's quantity) and returns the status. ``scratch``:
    work arrays of sizes 3, 3, 3, the table's state and 5 × the NS's DOFs (see ``run_compiled``).
    """
    # views without reference counting (stst.kernels.borrow)
    A_inv, B, D, Mi, e_vec = borrow(A_inv), borrow(B), borrow(D), borrow(Mi), borrow(e_vec)
    cdm_d, cdm_d_prev, g_a, g_v = borrow(cdm_d), borrow(cdm_d_prev), borrow(g_a), borrow(g_v)
    g_d, c_a, c_v, c_d, ag_slow = borrow(g_d), borrow(c_a), borrow(c_v), borrow(c_d), borrow(ag_slow)
    cp, ad, bd, crow_a, tp = borrow(cp), borrow(ad), borrow(bd), borrow(crow_a), borrow(tp)
    line, x, sx, swork, g0, g1 = borrow(line), borrow(x), borrow(sx), borrow(swork), borrow(g0), borrow(g1)
    srow, sp, wall, bounds, pending = borrow(srow), borrow(sp), borrow(wall), borrow(bounds), borrow(pending)
    weights, past = borrow(weights), borrow(past)
    st, target, command, measured = borrow(st), borrow(target), borrow(command), borrow(measured)
    true, valve, force, response = borrow(true), borrow(valve), borrow(force), borrow(response)
    fed_back, result, channels, draws = borrow(fed_back), borrow(result), borrow(channels), borrow(draws)
    phi = (borrow(phi[0]), borrow(phi[1]), borrow(phi[2]))
    nd = cdm_d.size
    rd, ld, spec_out, twork = borrow(scratch[0]), borrow(scratch[1]), borrow(scratch[2]), borrow(scratch[3])
    f_vec, rhs, d_next = borrow(scratch[4]), borrow(scratch[5]), borrow(scratch[6])
    w_b, w_d = borrow(scratch[7]), borrow(scratch[8])
    dt2, two_dt = dt**2, 2 * dt
    if i0 == 0:
        if ideal:
            target[0, 0] = g_d[0]
            target[0, 1] = g_v[0]
            target[0, 2] = g_a[0]
            for q in range(3):
                command[0, q] = target[0, q]
            st[S_GIVEN_D], st[S_GIVEN_V] = target[0, 0], target[0, 1]
            _ideal_follow(command[0, 0], command[0, 1], command[0, 2], differenced, fs, st)
        else:
            _table_at_rest(st, channels, draws)
        _measure(
            0, sx, swork, phi, g0, g1, srow, sp, wall, st, measured, true, force, spec_out, channels, draws
        )
    for i in range(i0, i1):
        fe = force[i * n, 0]
        fed_back[i] = fe
        ag = ag_slow[i]
        for r in range(nd):
            f_vec[r] = -Mi[r] * ag - e_vec[r] * fe
        if i == 0:  # start-up from rest (stst.integrators.cdm_start with v_0 = 0)
            a0 = np.linalg.solve(M, f_vec - K @ cdm_d)
            cdm_d_prev[:] = cdm_d + 0.5 * dt2 * a0
        # d_{i+1} = A⁻¹ (F_i − B d_i − D d_{i−1}), as stst.integrators.cdm_step
        matvec_into(B, cdm_d, w_b)
        matvec_into(D, cdm_d_prev, w_d)
        for r in range(nd):
            rhs[r] = (f_vec[r] - w_b[r]) - w_d[r]
        matvec_into(A_inv, rhs, d_next)
        for r in range(nd):
            response[0, i, r] = cdm_d[r]
            response[1, i, r] = (d_next[r] - cdm_d_prev[r]) / two_dt
            response[2, i, r] = (d_next[r] - 2 * cdm_d[r] + cdm_d_prev[r]) / dt2
        t_d, t_v, t_a, t_next = cdm_d[k_if], response[1, i, k_if], response[2, i, k_if], d_next[k_if]
        has_prev = st[S_HAS_A_PREV] != 0.0
        a_prev = st[S_A_PREV]
        st[S_HAS_A_PREV] = 1.0
        st[S_A_PREV] = t_a
        for r in range(nd):
            cdm_d_prev[r] = cdm_d[r]
            cdm_d[r] = d_next[r]
        result[4] = i
        if i == steps:
            break
        if watched and _refused(
            profile, t_d, t_v, t_a, t_next, a_prev, has_prev, dt, dt2, n, fs, ideal, lead, i,
            g_v, g_d, c_a, c_v, c_d, bounds, st, rd, ld, result,
        ):  # fmt: skip
            result[0] = STATUS_TRIP
            return STATUS_TRIP
        for k in range(n):
            tau = (k + 1) / fs if ideal else k / fs
            j = i * n + k + (1 if ideal else 0)
            _profile(profile, t_d, t_v, t_a, t_next, a_prev, has_prev, dt, dt2, tau, rd)
            if lead != 0.0:
                _profile(profile, t_d, t_v, t_a, t_next, a_prev, has_prev, dt, dt2, tau + lead, ld)
            else:
                ld[0], ld[1], ld[2] = rd[0], rd[1], rd[2]
            target[j, 0] = rd[0] + g_d[j]
            target[j, 1] = rd[1] + g_v[j]
            target[j, 2] = rd[2] + g_a[j]
            c0, c1, c2 = ld[0] + c_d[j], ld[1] + c_v[j], ld[2] + c_a[j]
            if latency > 0:
                pos = int(st[S_PEND_POS])
                h0, h1, h2 = pending[pos, 0], pending[pos, 1], pending[pos, 2]
                pending[pos, 0], pending[pos, 1], pending[pos, 2] = c0, c1, c2
                st[S_PEND_POS] = (pos + 1) % latency
                c0, c1, c2 = h0, h1, h2
            if weights.size:  # the FIR compensation of the late command, as stst.compensation._FIR
                c0, c1, c2 = (
                    _fir(weights, past, 0, c0),
                    _fir(weights, past, 1, c1),
                    _fir(weights, past, 2, c2),
                )
            command[j, 0], command[j, 1], command[j, 2] = c0, c1, c2
            m = i * n + k + 1  # the sample reached
            if ideal:
                _ideal_follow(c0, c1, c2, differenced, fs, st)
            else:
                u = _controller(ckind, cp, st, c0, c1, c2, st[S_MEAS], st[S_MEAS + 1], st[S_MEAS + 2])
                valve[j] = u
                _table_step(
                    u, force[i * n + k, 2], x, twork, ad, bd, crow_a, d_load, tp, line, st, m, channels, draws
                )
            _measure(
                m,
                sx,
                swork,
                phi,
                g0,
                g1,
                srow,
                sp,
                wall,
                st,
                measured,
                true,
                force,
                spec_out,
                channels,
                draws,
            )
            result[5] = j
            if st[S_ERROR] != 0.0:
                result[0] = STATUS_ERROR
                return STATUS_ERROR
            tripped = _check(bounds, st, valve[j]) if watched else -1
            if tripped >= 0 or not math.isfinite(st[S_MEAS + 3] + force[m, 0]):
                result[1] = m
                if tripped >= 0:
                    result[0] = STATUS_TRIP
                    result[2] = tripped
                    result[3] = st[S_MEAS + tripped] if tripped < 3 else valve[j]
                else:
                    result[0] = STATUS_DIVERGED
                return int(result[0])
    result[0] = STATUS_OK
    return STATUS_OK


@njit
def run_ramp(
    first, last, rd, rv, ra, ideal, differenced, fs,
    ckind, cp, ad, bd, crow_a, d_load, tp, line, x,
    sx, swork, phi, g0, g1, srow, sp, wall, st, channels, draws,
    target, command, measured, true, valve, force, scratch,
):  # fmt: skip
    """Drive the table along the interlock's ramp (stst.loop.TableLoop.follow), recording each sample."""
    rd, rv, ra, cp, ad, bd = borrow(rd), borrow(rv), borrow(ra), borrow(cp), borrow(ad), borrow(bd)
    crow_a, tp, line, x, sx = borrow(crow_a), borrow(tp), borrow(line), borrow(x), borrow(sx)
    swork, g0, g1, srow, sp = borrow(swork), borrow(g0), borrow(g1), borrow(srow), borrow(sp)
    wall, st, target, command = borrow(wall), borrow(st), borrow(target), borrow(command)
    measured, true, valve, force = borrow(measured), borrow(true), borrow(valve), borrow(force)
    channels, draws = borrow(channels), borrow(draws)
    phi = (borrow(phi[0]), borrow(phi[1]), borrow(phi[2]))
    spec_out, twork = borrow(scratch[2]), borrow(scratch[3])
    load = force[last, 2]
    for r in range(rd.size):
        c0, c1, c2 = rd[r], rv[r], ra[r]
        m = last + r + 1
        if ideal:
            u = 0.0
            _ideal_follow(c0, c1, c2, differenced, fs, st)
        else:
            u = _controller(ckind, cp, st, c0, c1, c2, st[S_MEAS], st[S_MEAS + 1], st[S_MEAS + 2])
            _table_step(u, load, x, twork, ad, bd, crow_a, d_load, tp, line, st, m, channels, draws)
        command[first + r, 0], command[first + r, 1], command[first + r, 2] = c0, c1, c2
        target[first + r, 0], target[first + r, 1], target[first + r, 2] = c0, c1, c2
        valve[first + r] = u
        _measure(
            m, sx, swork, phi, g0, g1, srow, sp, wall, st, measured, true, force, spec_out, channels, draws
        )
        if st[S_ERROR] != 0.0:  # the specimen refused: the caller raises its error
            return
        load = force[m, 2]


@inline
def _structure(k, a, sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row, st, disp, acc, w_k, w_c):
    """The STT's whole structure (stst.reference.StructureSpecimen.step) at sample k; returns the base shear."""
    n_state = sx.size
    n = n_state // 2
    if st[S_SPEC_FIRST] == 0.0:
        a_prev = st[S_SPEC_A_PREV]
        matvec_into(phi_t, sx, swork)
        for r in range(n_state):
            sx[r] = (swork[r] + g0[r] * a_prev) + g1[r] * a
    st[S_SPEC_FIRST] = 0.0
    st[S_SPEC_A_PREV] = a
    matvec_into(mk_t, sx, w_k, 0)
    matvec_into(mc_t, sx, w_c, n)
    shear = 0.0
    for r in range(n):
        disp[k, r] = sx[r]
        total = (-(w_k[r] + w_c[r]) - infl[r] * a) + infl[r] * a
        acc[k, r] = total
        shear = row[r] * total if r == 0 else shear + row[r] * total
    return shear


@inline
def _stt_record(
    k, sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row, st, measured, true, shear, disp, acc, w_k, w_c
):
    for q in range(3):
        measured[k, q] = st[S_MEAS + q]
        true[k, q] = st[S_MEAS + 3 + q]
    a = st[S_MEAS + 5]
    shear[k] = _structure(k, a, sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row, st, disp, acc, w_k, w_c)


@njit
def run_stt(
    k0, k1, total, command,
    ckind, cp, ad, bd, crow_a, d_load, tp, line, x,
    sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row,
    watched, bounds, st, channels, draws,
    measured, true, valve, shear, disp, acc, result, scratch,
):  # fmt: skip
    """Samples k0 … k1−1 of the STT (stst.reference.shaking_table_test); ``result`` as in :func:`run_steps`."""
    # views without reference counting (stst.kernels.borrow)
    command, cp, ad, bd, crow_a = borrow(command), borrow(cp), borrow(ad), borrow(bd), borrow(crow_a)
    tp, line, x, sx, swork = borrow(tp), borrow(line), borrow(x), borrow(sx), borrow(swork)
    phi_t, g0, g1, mk_t, mc_t = borrow(phi_t), borrow(g0), borrow(g1), borrow(mk_t), borrow(mc_t)
    infl, row, bounds, st, measured = borrow(infl), borrow(row), borrow(bounds), borrow(st), borrow(measured)
    true, valve, shear, disp, acc = borrow(true), borrow(valve), borrow(shear), borrow(disp), borrow(acc)
    result, channels, draws = borrow(result), borrow(channels), borrow(draws)
    w_k, w_c, twork = borrow(scratch[0]), borrow(scratch[1]), borrow(scratch[2])
    if k0 == 0:
        _table_at_rest(st, channels, draws)
    for k in range(k0, k1):
        _stt_record(
            k, sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row, st, measured, true, shear, disp, acc, w_k, w_c
        )
        tripped = _check(bounds, st, valve[k - 1]) if (watched and k > 0) else -1
        if tripped >= 0 or not math.isfinite(st[S_MEAS + 3] + shear[k]):
            result[1] = k
            if tripped >= 0:
                result[0] = STATUS_TRIP
                result[2] = tripped
                result[3] = st[S_MEAS + tripped] if tripped < 3 else valve[k - 1]
            else:
                result[0] = STATUS_DIVERGED
            return int(result[0])
        if k == total - 1:
            break
        u = _controller(
            ckind,
            cp,
            st,
            command[k, 0],
            command[k, 1],
            command[k, 2],
            st[S_MEAS],
            st[S_MEAS + 1],
            st[S_MEAS + 2],
        )
        valve[k] = u
        _table_step(u, shear[k], x, twork, ad, bd, crow_a, d_load, tp, line, st, k + 1, channels, draws)
    result[0] = STATUS_OK
    return STATUS_OK


@njit
def run_stt_ramp(
    last, rd, rv, ra,
    ckind, cp, ad, bd, crow_a, d_load, tp, line, x,
    sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row, st, channels, draws,
    command, measured, true, valve, shear, disp, acc, scratch,
):  # fmt: skip
    """The interlock's ramp after an STT trip (stst.loop.TableLoop.follow), recording each sample."""
    # views without reference counting (stst.kernels.borrow)
    rd, rv, ra, cp, ad, bd = borrow(rd), borrow(rv), borrow(ra), borrow(cp), borrow(ad), borrow(bd)
    crow_a, tp, line, x, sx = borrow(crow_a), borrow(tp), borrow(line), borrow(x), borrow(sx)
    swork, phi_t, g0, g1, mk_t = borrow(swork), borrow(phi_t), borrow(g0), borrow(g1), borrow(mk_t)
    mc_t, infl, row, st, command = borrow(mc_t), borrow(infl), borrow(row), borrow(st), borrow(command)
    measured, true, valve, shear = borrow(measured), borrow(true), borrow(valve), borrow(shear)
    disp, acc, channels, draws = borrow(disp), borrow(acc), borrow(channels), borrow(draws)
    w_k, w_c, twork = borrow(scratch[0]), borrow(scratch[1]), borrow(scratch[2])
    load = shear[last]
    for r in range(rd.size):
        k = last + r + 1
        u = _controller(ckind, cp, st, rd[r], rv[r], ra[r], st[S_MEAS], st[S_MEAS + 1], st[S_MEAS + 2])
        _table_step(u, load, x, twork, ad, bd, crow_a, d_load, tp, line, st, k, channels, draws)
        command[last + r, 0], command[last + r, 1], command[last + r, 2] = rd[r], rv[r], ra[r]
        valve[last + r] = u
        _stt_record(
            k, sx, swork, phi_t, g0, g1, mk_t, mc_t, infl, row, st, measured, true, shear, disp, acc, w_k, w_c
        )
        load = shear[k]


@njit
def ground_at(acc, vel, disp, dt, t, out_a, out_v, out_d):
    """stst.motions.GroundKinematics.at, sample by sample, with the same arithmetic."""
    n = acc.size
    t_end = (n - 1) * dt
    v_end, d_end0 = vel[n - 1], disp[n - 1]
    for i in range(t.size):
        ti = t[i]
        k = min(max(int(math.floor(ti / dt + 1e-12)), 0), n - 2)
        tau = max(ti - k * dt, 0.0)
        if ti > t_end:
            out_a[i] = 0.0
            out_v[i] = v_end
            out_d[i] = d_end0 + v_end * (ti - t_end)
            continue
        a0 = acc[k]
        slope = (acc[k + 1] - a0) / dt
        out_a[i] = a0 + slope * tau
        out_v[i] = vel[k] + a0 * tau + slope * (tau * tau) / 2
        out_d[i] = disp[k] + vel[k] * tau + a0 * (tau * tau) / 2 + slope * (tau * tau * tau) / 6
