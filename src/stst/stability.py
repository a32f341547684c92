"""Stability of the whole hybrid loop: numerical substructure, targets, table, delay and TLD.

With a linear TLD, ideal sensors and no limits the STST is a linear
discrete-time system. :func:`loop_matrix` assembles its one-step map over an
integration step Δt — the CDM's two displacement vectors, the last acceleration
target, the table (ideal, or the sampled servo loop of
:func:`~stst.control.discrete_closed_loop`'s matrices with the controller), the
command delay line, an FIR delay compensation and the specimen unit's states
(the :class:`~stst.forms.UnitForm` it declares: the sloshing modes of a linear
tank, a rigid mass, an oscillator on the table) — and :func:`stst.control.spectral_radius` says
whether free vibrations of the coupled test decay (< 1) or grow (> 1).
:func:`stability_map` evaluates it over a grid of latency and sloshing damping:
the map of where a substructure test of this structure can run at all.

Scope: any Δt that is a whole number n of controller samples 1/fs, for the
servo table and the ideal one, with or without a latency (in samples) and a
lead: within a step the map runs the n samples as the command stream gives
them (a servo table holds each command over its sample, an immediate table
reaches it at the sample's end). Profiles ``'quadratic'`` (the paper's) and
``'cubic'``. The map is of the loop :class:`~stst.hybrid.HybridTest` runs, and
is tested against it (``tests/test_stability.py``: the growth rate and
frequency of the simulated free response, at Δt = 1/fs and at 8/fs).

Examples
--------
>>> from stst.structure import paper_frame
>>> from stst.specimens import LinearTLD, paper_tank
>>> from stst.control import spectral_radius
>>> rho = spectral_radius(loop_matrix(paper_frame(), LinearTLD(paper_tank(), n_modes=2), 24, dt=1 / 2048))
>>> bool(rho < 1)
True
"""

from __future__ import annotations

import numpy as np

from stst.control import spectral_radius
from stst.errors import Described, ParameterError, check_choice, check_nonnegative, check_positive
from stst.forms import UnitForm, why_not_compiled
from stst.integrators import cdm_coefficients, stability_limit
from stst.profiles import samples_per_step
from stst.structure import Structure
from stst.units import m_to_mm, mm_to_m

__all__ = ["loop_matrix", "stability_map"]

_PROFILES = ("quadratic", "cubic")


def _unit_blocks(unit, count: float, T: float):
    """The specimen unit's declared linear form at the sample period T (:class:`~stst.forms.UnitForm`), × count.

    Its force on the table, ``count·(row·x + da·a)``, may not depend on the table's displacement or
    velocity (the map carries the table's acceleration only).
    """
    name = Described(type(unit).__name__)
    declared = getattr(unit, "specimen_form", None)
    if declared is None:
        expected = f"a linear specimen unit (one that declares specimen_form; {why_not_compiled(unit)})"
        raise ParameterError("specimen", expected, name)
    form = declared(T)
    if not isinstance(form, UnitForm):
        raise ParameterError(
            "specimen", "a linear specimen unit (a nonlinear tank has no one-step map)", name
        )
    dd, dv, da = form.direct
    if dd != 0.0 or dv != 0.0:
        expected = (
            "a unit whose force has no term in the table's displacement or velocity (e.g. not grounded)"
        )
        raise ParameterError("specimen", expected, name)
    if any(form.amplitude_damping):
        raise ParameterError("specimen", "no amplitude-dependent damping (it is not linear)", name)
    return form.phi, form.g0, form.g1, -count * form.row, count * da


def _compensation_weights(compensation) -> np.ndarray:
    """The FIR weights of a compensation block (empty for none); an adaptive block is refused."""
    if compensation is None:
        return np.zeros(0)
    block = getattr(compensation, "block", compensation)  # a CommandCompensation, or the block itself
    declared = getattr(block, "compensation_form", None)
    if declared is None:
        expected = "an FIR compensation block (an adaptive one is not time-invariant: no one-step map)"
        raise ParameterError("compensation", expected, Described(type(block).__name__))
    return np.asarray(declared().weights, dtype=float)


def _servo_blocks(table, controller):
    plant = table.linear_model()
    ad, bu, c = np.asarray(plant.A), np.asarray(plant.B)[:, 0], np.asarray(plant.C)
    ac, bc, cc, dc = (np.asarray(m) for m in controller.linear_matrices())
    return ad, bu, c, ac, bc, cc, dc


def loop_matrix(
    structure: Structure,
    tld,
    count: float,
    dt: float,
    *,
    table=None,
    controller=None,
    profile: str = "quadratic",
    latency_samples: int = 0,
    lead_s: float = 0.0,
    rigid_mass: float = 0.0,
    fs: float | None = None,
    compensation=None,
) -> np.ndarray:
    """The one-step map z_{i+1} = Φ z_i of the free STST (no ground motion).

    Parameters
    ----------
    structure : Structure
        Numerical substructure.
    tld : LinearTLD or another linear specimen unit
        One unit's linear model: a block that declares its
        :class:`~stst.forms.UnitForm` (``specimen_form``; a linear tank, a
        rigid mass, the NSD tank's TMD, an oscillator on the table), whose
        force has no term in the table's displacement or velocity.
    count : float
        Units whose force is fed back (24 for the paper: 4 tanks on the table × 6).
    dt : float
        Integration step [s].
    table : ShakingTable, optional
        The servo table (then ``controller`` is required); an ideal table
        stepping at 2048 Hz if omitted.
    controller : PIDController or TVCController, optional
        The table's controller.
    profile : {'quadratic', 'cubic'}
        Command profile.
    latency_samples : int
        Command delay [controller samples].
    lead_s : float
        Delay compensation [s] along the profile, as :class:`~stst.hybrid.HybridTest`'s
        ``lead_s`` (a servo table only).
    rigid_mass : float
        Mass [kg] whose inertia at the table's acceleration is fed back besides
        the water's (e.g. the tank shells and plate-mass error a force
        measurement table leaves in, times the force scale).
    fs : float, optional
        The ideal table's controller rate [Hz], 2048 Hz by default (a servo
        table's is its own).
    compensation : block, optional
        A delay compensation block on the late command that is an FIR filter
        (it declares :meth:`compensation_form`: ``PolynomialExtrapolation``,
        ``InverseCompensation``, made at 1/fs), as :class:`~stst.hybrid.HybridTest`'s
        ``compensation``.

    Returns
    -------
    numpy.ndarray
        Φ, square.

    Examples
    --------
    >>> from stst.structure import Structure
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> phi = loop_matrix(Structure([[100.0]], [[0.0]], [[1e4]]), LinearTLD(paper_tank(), n_modes=1), 1, 1 / 1024)
    >>> phi.shape
    (6, 6)
    """
    check_choice("profile", profile, _PROFILES)
    count = check_positive("count", count)
    dt = check_positive("dt", dt)
    if dt >= stability_limit(structure):
        raise ParameterError("dt", f"dt < 2/omega_max = {stability_limit(structure):.6g} s", dt)
    if isinstance(latency_samples, bool) or int(latency_samples) != latency_samples or latency_samples < 0:
        raise ParameterError("latency_samples", "an integer >= 0", latency_samples)
    latency = int(latency_samples)
    lead = check_nonnegative("lead_s", lead_s)
    if not np.isfinite(rigid_mass):
        raise ParameterError("rigid_mass", "a finite number [kg]", rigid_mass)
    if lead and table is None:
        raise ParameterError("lead_s", "0 for an ideal table (it needs no compensation)", lead_s)
    if table is not None and getattr(table, "table_mass_kg", None) is not None:
        raise ParameterError(
            "table", "a table without control-structure interaction (table_mass_kg None)", table
        )
    if table is None:
        fs = 2048.0 if fs is None else check_positive("fs", fs)
    else:
        fs = table.fs
    n = samples_per_step(dt, fs)
    if table is not None and controller is None:
        raise ParameterError("controller", "a controller for the servo table", None)
    T = dt / n
    phi_t, g0_t, g1_t, row_t, rigid_t = _unit_blocks(tld, count, T)
    rigid_t += rigid_mass
    A_inv, B, D = cdm_coefficients(structure.M, structure.C, structure.K, dt)
    e = structure.interface_vector
    k = structure.interface_dof
    nd, nt = structure.n_dof, phi_t.shape[0]
    servo = None if table is None else _servo_blocks(table, controller)
    n_servo = 0 if servo is None else servo[0].shape[0] + servo[3].shape[0]
    weights = _compensation_weights(compensation)
    # state: d_i, d_{i-1}, a^I_{i-1}, unit x, table acceleration at t_i, servo states, delay line, the
    # compensation's past commands (newest first)
    sizes = [nd, nd, 1, nt, 1, n_servo, 3 * latency, 3 * weights.size]
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    size = int(offsets[-1])

    def part(z, j):
        return z[offsets[j] : offsets[j + 1]]

    def step(z: np.ndarray) -> np.ndarray:
        d, d_prev, a_prev, x, a_table = part(z, 0), part(z, 1), part(z, 2)[0], part(z, 3), part(z, 4)[0]
        force = rigid_t * a_table - row_t @ x  # measured at t_i, fed back
        d_next = A_inv @ (-e * force - B @ d - D @ d_prev)
        v = (d_next[k] - d_prev[k]) / (2 * dt)
        a = (d_next[k] - 2 * d[k] + d_prev[k]) / dt**2
        jerk = (a - a_prev) / dt if profile == "cubic" else 0.0
        v0 = v - jerk * dt**2 / 6

        def profile_at(tau: float) -> np.ndarray:  # the step's command profile (d, v, a) at τ
            return np.array(
                [
                    d[k] + v0 * tau + 0.5 * a * tau**2 + jerk * tau**3 / 6,
                    v0 + a * tau + 0.5 * jerk * tau**2,
                    a + jerk * tau,
                ]
            )

        out = np.zeros(size)
        line = part(z, 6).reshape(latency, 3) if latency else None
        past = part(z, 7).reshape(weights.size, 3)
        previous = a_table  # the table's acceleration at the last sample
        if servo is not None:
            ad, bu, c, ac, bc, cc, dc = servo
            xs = part(z, 5)
            xp, xc = xs[: ad.shape[0]], xs[ad.shape[0] :]
        for m in range(n):  # the step's samples, as the command stream gives them (stst.loop.CommandStream)
            if servo is None:  # an immediate table reaches the command at the sample's end
                command = profile_at((m + 1) * T)
            else:  # a servo table holds the command over the sample, led along the profile
                command = m_to_mm(profile_at(m * T + lead))
            if latency:  # the command of `latency` samples ago leaves the line
                command, line = line[0], np.vstack([line[1:], command])
            if weights.size:  # the compensation's FIR filter on the late command
                past = np.vstack([command, past[:-1]])
                command = weights @ past
            if servo is None:
                a_new = command[2]
            else:
                y = c @ xp
                u = float(dc[0, :3] @ command + dc[0, 3:] @ y) + (float(cc @ xc) if xc.size else 0.0)
                xp, xc = ad @ xp + bu * u, (ac @ xc + bc[:, :3] @ command + bc[:, 3:] @ y if xc.size else xc)
                a_new = mm_to_m(float(c[2] @ xp))
            x = phi_t @ x + g0_t * previous + g1_t * a_new
            previous = a_new
        if servo is not None:
            out[offsets[5] : offsets[6]] = np.concatenate([xp, xc])
        if latency:
            out[offsets[6] : offsets[7]] = line.ravel()
        out[offsets[7] : offsets[8]] = past.ravel()
        out[offsets[0] : offsets[1]] = d_next
        out[offsets[1] : offsets[2]] = d
        out[offsets[2]] = a
        out[offsets[3] : offsets[4]] = x
        out[offsets[4]] = previous
        return out

    eye = np.eye(size)
    return np.column_stack([step(eye[:, j]) for j in range(size)])


def stability_map(
    structure: Structure,
    tld_factory,
    count: float,
    dt: float,
    latencies: list[int],
    damping_ratios: list[float],
    **options,
) -> np.ndarray:
    """Spectral radius over a grid of command latency and sloshing damping.

    Parameters
    ----------
    structure : Structure
        Numerical substructure.
    tld_factory : callable
        ``tld_factory(damping_ratio) -> LinearTLD``.
    count : float
        Tanks fed back.
    dt : float
        Integration step [s], a whole number of controller samples.
    latencies : list of int
        Command delays [samples].
    damping_ratios : list of float
        Sloshing damping ratios.
    **options
        ``table``, ``controller``, ``profile`` as for :func:`loop_matrix`.

    Returns
    -------
    numpy.ndarray, shape (len(latencies), len(damping_ratios))

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> grid = stability_map(paper_frame(), lambda z: LinearTLD(paper_tank(), n_modes=1, damping_ratios=z),
    ...                      24, 1 / 2048, [0, 8], [0.005, 0.05])
    >>> grid.shape
    (2, 2)
    """
    for z in damping_ratios:
        check_nonnegative("damping_ratios", z)
    return np.array(
        [
            [
                spectral_radius(
                    loop_matrix(structure, tld_factory(z), count, dt, latency_samples=L, **options)
                )
                for z in damping_ratios
            ]
            for L in latencies
        ]
    )
