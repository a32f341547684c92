"""Reference tests: the whole structure in one model, and the conventional shaking table test (STT).

:func:`structure_with_tld` joins a frame and the linear sloshing modes of its
tuned liquid dampers into one :class:`~stst.structure.Structure` (DOFs: the
floors relative to the ground, then each sloshing mode's displacement relative to
the tank), which can be integrated exactly (a monolithic reference) or carried by
a virtual shaking table: :func:`shaking_table_test` is the STT of the paper's
§4.4, the table with its controller tracking the ground motion and carrying the
whole structure (:class:`StructureSpecimen`), the structure driven by the table's
true motion and its base shear acting back on the table.
:func:`shaking_table_test_ode` is the same test of the frame with nonlinear
tanks (an :class:`~stst.monolithic.ODESpecimen` such as the
:class:`~stst.specimens.MultimodalTLD`): without control–structure interaction
the table's run and the structure's response on its true motion split exactly.

Combined equations for n_t tanks of water mass m_w, sloshing modes j with masses
m_j, frequencies ω_j and damping ζ_j, rigid remainder m_0 = m_w − Σ m_j:

    roof:    (M_rr + n_t m_w) ẍ_r + n_t Σ m_j q̈_j + … = −(M_rr + n_t m_w) a_g
    mode j:  n_t m_j (ẍ_r + q̈_j) + n_t c_j q̇_j + n_t k_j q_j = −n_t m_j a_g

with k_j = m_j ω_j², c_j = 2 ζ_j ω_j m_j, which is the linear TLD model of
:class:`~stst.specimens.LinearTLD` (F = m_w a + Σ m_j q̈_j) attached to the roof.

Examples
--------
>>> from stst.structure import paper_frame, modes
>>> from stst.specimens import LinearTLD, paper_tank
>>> whole = structure_with_tld(paper_frame(), LinearTLD(paper_tank(), n_modes=3), count=24)
>>> whole.n_dof, whole.labels[-1]
(6, 'slosh 3')
>>> round(whole.total_mass - paper_frame().total_mass, 1)    # 24 tanks of water
51.8
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg

from stst.arith import dot, foh_update, matvec
from stst.control import check_same_rate
from stst.discretise import foh_matrices
from stst.envelope import padded_rows, run_status
from stst.errors import Described, ParameterError, check_choice, check_integer
from stst.forms import StructureForm, UnitForm
from stst.integrators import CentralDifference
from stst.kernels import ENGINES, use_compiled
from stst.kernels.stt import check_stt_compilable, run_stt_compiled
from stst.loop import TableLoop
from stst.monolithic import METHODS, ODESpecimen, monolithic_response
from stst.motions import GroundKinematics, GroundMotion, integrate
from stst.payload import check_carried_mass, check_payload
from stst.profiles import profile_at, samples_per_step
from stst.results import Result, SignalGroup, kinematic_signals
from stst.specimens import LinearTLD, Specimen
from stst.structure import Structure
from stst.transfer import ServoTransfer

__all__ = [
    "structure_with_tld",
    "StructureSpecimen",
    "shaking_table_test",
    "shaking_table_test_ode",
    "coupled_simulation",
]


def structure_with_tld(structure: Structure, tld: LinearTLD, count: int) -> Structure:
    """The structure with ``count`` linear TLD tanks at its interface DOF, as one Structure.

    Parameters
    ----------
    structure : Structure
        The frame (relative coordinates; the tanks sit on its interface DOF).
    tld : LinearTLD
        One tank's linear sloshing model.
    count : int
        Number of tanks (24 in the paper's prototype).

    Returns
    -------
    Structure
        DOFs: the frame's, then ``slosh 1`` … ``slosh N`` (each relative to the
        tank); influence 1 on the frame's DOFs, 0 on the sloshing DOFs.

    Examples
    --------
    >>> from stst.structure import Structure
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> s = structure_with_tld(Structure([[100.0]], [[0.0]], [[1e4]]), LinearTLD(paper_tank(), n_modes=1), 1)
    >>> s.M.round(3).tolist()
    [[102.16, 1.109], [1.109, 1.109]]
    """
    if not isinstance(tld, LinearTLD):
        raise ParameterError("tld", "a stst.specimens.LinearTLD", Described(type(tld).__name__))
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise ParameterError("count", "an integer >= 1", count)
    n, m = structure.n_dof, tld.omegas.size
    r = structure.interface_dof
    masses = count * tld.tank.water_mass * tld.mass_fractions
    M = scipy.linalg.block_diag(structure.M, np.diag(masses))
    M[r, r] += count * tld.tank.water_mass
    M[r, n:] = masses
    M[n:, r] = masses
    C = scipy.linalg.block_diag(structure.C, np.diag(2 * tld.damping_ratios * tld.omegas * masses))
    K = scipy.linalg.block_diag(structure.K, np.diag(tld.omegas**2 * masses))
    influence = np.concatenate([structure.influence, np.zeros(m)])
    labels = tuple(structure.labels) + tuple(f"slosh {j + 1}" for j in range(m))
    return Structure(M, C, K, interface_dof=r, influence=influence, labels=labels)


class StructureSpecimen(Specimen):
    """A linear structure standing on the table, as a specimen (the STT's whole structure).

    The structure's relative state (to the table) is advanced exactly for a table
    acceleration that is linear between samples; the base shear is
    F = ιᵀ M (ẍ + ι a), the force the table exerts on the structure.

    Parameters
    ----------
    structure : Structure

    Attributes
    ----------
    displacement, velocity, acceleration : numpy.ndarray
        Relative displacement, velocity and acceleration (to the table) of every
        DOF at the last sample.

    Examples
    --------
    >>> from stst.structure import Structure
    >>> s = StructureSpecimen(Structure([[2.0]], [[0.0]], [[800.0]]))
    >>> s.reset(0.001)
    >>> s.step(0.0, 0.0, 1.0)        # at rest the spring carries no force yet
    0.0
    >>> forces = [s.step(0.0, 0.0, 1.0) for _ in range(20000)]   # 20 s of constant a
    >>> round(float(np.mean(forces[-1571:])), 2)   # over the last period: mean = m a
    2.0
    """

    def __init__(self, structure: Structure):
        if not isinstance(structure, Structure):
            raise ParameterError(
                "structure", "a stst.structure.Structure", Described(type(structure).__name__)
            )
        self.structure = structure
        n = structure.n_dof
        Minv = np.linalg.inv(structure.M)
        self._A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ structure.K, -Minv @ structure.C]])
        self._B = np.concatenate([np.zeros(n), -structure.influence])[:, None]
        self._Minv_K = Minv @ structure.K
        self._Minv_C = Minv @ structure.C
        self._row = structure.influence @ structure.M

    @property
    def mass(self) -> float:
        """Total mass carried [kg]."""
        return self.structure.total_mass

    def structure_form(self, dt: float) -> StructureForm:
        """The structure's exact FOH step at ``dt`` and its rows, for the shaking table test (:class:`~stst.forms.StructureForm`).

        Examples
        --------
        >>> from stst.structure import paper_frame
        >>> StructureSpecimen(paper_frame()).structure_form(1 / 2048).mass_row.size
        3
        """
        phi, g0, g1 = foh_matrices(self._A, self._B, dt)
        influence = np.asarray(self.structure.influence, dtype=float)
        return StructureForm(phi, g0[:, 0], g1[:, 0], self._Minv_K, self._Minv_C, influence, self._row)

    def specimen_form(self, dt: float) -> UnitForm:
        """The structure as a linear specimen unit (:class:`~stst.forms.UnitForm`): F = −ιᵀK d − ιᵀC ḋ.

        With ẍ = −M⁻¹K d − M⁻¹C ḋ − ι a, the base shear ιᵀM (ẍ + ι a) has no direct term.

        Examples
        --------
        >>> from stst.structure import paper_frame
        >>> StructureSpecimen(paper_frame()).specimen_form(1 / 2048).row.size
        6
        """
        form = self.structure_form(dt)
        row = np.concatenate([-(self._row @ self._Minv_K), -(self._row @ self._Minv_C)])
        return UnitForm(direct=(0.0, 0.0, 0.0), phi=form.phi, g0=form.g0, g1=form.g1, row=row)

    def reset(self, dt: float) -> None:
        """Precompute the exact FOH step for ``dt`` and put the structure at rest."""
        super().reset(dt)
        phi, g0, g1 = foh_matrices(self._A, self._B, self.dt)
        self._phi, self._g0, self._g1 = phi, g0[:, 0], g1[:, 0]
        n = self.structure.n_dof
        self._x = np.zeros(2 * n)
        self._a_prev: float | None = None
        self.displacement = np.zeros(n)
        self.velocity = np.zeros(n)
        self.acceleration = np.zeros(n)

    def step(self, d: float, v: float, a: float) -> float:
        """Advance to the next sample under table acceleration ``a`` and return the base shear [N]."""
        if self._a_prev is not None:
            self._x = foh_update(self._phi, self._g0, self._g1, self._x, self._a_prev, a)
        self._a_prev = a
        n = self.structure.n_dof
        self.displacement, self.velocity = self._x[:n], self._x[n:]
        self.acceleration = -(
            matvec(self._Minv_K, self.displacement) + matvec(self._Minv_C, self.velocity)
        ) - (self.structure.influence * a)
        return dot(self._row, self.acceleration + self.structure.influence * a)


def shaking_table_test(
    structure: Structure,
    table,
    controller,
    ground: GroundKinematics,
    *,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "auto",
) -> Result:
    """The conventional shaking table test: the table tracks the ground motion carrying the whole structure.

    The command at each controller sample is the ground's displacement, velocity
    and acceleration there (exact for the piecewise-linear record); the structure
    responds to the table's true motion, and its base shear acts on the table
    (it has an effect when the table models control–structure interaction).

    Parameters
    ----------
    structure : Structure
        The whole structure (e.g. :func:`structure_with_tld`).
    table : ShakingTable
        The servo-hydraulic table.
    controller : PIDController or TVCController
        Its controller.
    ground : GroundKinematics
        The ground motion to reproduce.
    duration : float, optional
        Test length [s]; the record's by default.
    progress : callable, optional
        Called as ``progress(done, total)`` every 256 samples (every second of
        samples on the compiled loop).
    engine : {'auto', 'python', 'compiled'}
        The loop, as for :class:`~stst.hybrid.HybridTest`.

    Returns
    -------
    Result
        One group ``'fast'``: command and measured / true table motion, valve
        command, base shear, and each DOF's relative displacement ``d_<dof>`` and
        absolute acceleration ``abs_a_<dof>``. ``summary`` holds the run's
        status: a table with an envelope is watched by the interlock exactly as
        in :class:`~stst.hybrid.HybridTest` (ramp to rest, ``"aborted"``).

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> from stst.table import paper_table
    >>> from stst.control import TABLE1_GAINS, make_controller
    >>> from stst.motions import integrate, synthetic_motion
    >>> ground = integrate(synthetic_motion(seed=0, duration=0.5))
    >>> r = shaking_table_test(paper_frame(), paper_table(), make_controller(TABLE1_GAINS, 2048.0), ground)
    >>> r["fast"].n_samples
    1025
    """
    check_choice("engine", engine, ENGINES)
    fs = table.fs
    total = int(np.floor(ground.run_length(duration) * fs + 1e-9)) + 1
    g_a, g_v, g_d = ground.at(np.arange(total) / fs)
    specimen = StructureSpecimen(structure)
    check_payload(table, specimen.mass, "structure")
    check_carried_mass(table, specimen.mass)
    check_same_rate(table, controller)
    n = structure.n_dof
    command = np.column_stack([g_d, g_v, g_a])
    measured = np.zeros((total, 3))
    true = np.zeros((total, 3))
    valve = np.zeros(total)
    shear = np.zeros(total)
    disp = np.zeros((total, n))
    acc = np.zeros((total, n))
    table.reset()
    controller.reset()
    specimen.reset(1.0 / fs)
    limits = getattr(table, "limits", None)
    arrays = (command, measured, true, valve, shear, disp, acc)
    if use_compiled(engine, lambda: check_stt_compilable(specimen, table, controller)):
        arrays, status, trip = run_stt_compiled(specimen, table, controller, arrays, progress)
    else:
        arrays, status, trip = _stt_python(specimen, table, controller, arrays, progress)
    command, measured, true, valve, shear, disp, acc = arrays
    signals = {
        **kinematic_signals("command", command),
        **kinematic_signals("table", measured),
        **kinematic_signals("table_true", true),
        "valve_command": (valve, "V"),
        "base_shear": (shear, "N"),
    }
    for j, label in enumerate(structure.labels):
        name = label.replace(" ", "_")
        signals[f"d_{name}"] = (disp[:, j], "m")
        signals[f"abs_a_{name}"] = (acc[:, j], "m/s^2")
    return Result(
        groups={"fast": SignalGroup("fast", 1.0 / fs, signals)},
        config={
            "fs_hz": fs,
            "duration_s": (total - 1) / fs,
            "test": "shaking table test",
            "limits": None if limits is None else limits.to_dict(),
        },
        summary=run_status(status, trip, true[:, 0]),
    )


def shaking_table_test_ode(
    frame: Structure,
    specimen: ODESpecimen,
    count: int,
    table,
    controller,
    ground: GroundKinematics,
    *,
    duration: float | None = None,
    method: str = "RK4",
    substeps: int = 4,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    refine: bool = True,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "auto",
) -> Result:
    """The shaking table test of the frame with ``count`` tanks of a nonlinear (ODE) model, in two parts.

    A table without control–structure interaction moves as its command and
    controller make it, whatever it carries: the payload's reaction does not
    reach it. The test therefore splits, exactly:

    1. the table's run (:func:`shaking_table_test`) carrying the frame with the
       tanks' water as rigid mass on the interface DOF (``count × specimen.mass``,
       checked against the table's payload). It gives the table's true motion,
       its measurements and valve drive, and its interlock's verdict;
    2. the frame and its tanks as one ODE (:func:`~stst.monolithic.monolithic_response`)
       driven from rest by the table's true acceleration, linear between the
       controller's samples (no baseline correction), with outputs at every sample.

    A run that the interlock aborted is integrated over what the table did, its
    ramp to rest included; a diverged one over its finite samples (the rest of
    the structure's signals are NaN). The linear tank
    (:func:`~stst.monolithic.linear_tld_ode`) gives :func:`shaking_table_test`
    of :func:`structure_with_tld` to 3e-10 of the peaks or better with RK4's 4
    sub-steps (roof displacement 2e-11, roof acceleration 3e-10, base shear
    7e-11 under 3 s of a 0.7 m/s² record; tested to 1e-8).

    Parameters
    ----------
    frame : Structure
        The frame (relative coordinates); the tanks sit on its interface DOF.
    specimen : ODESpecimen
        One tank's model (e.g. :class:`~stst.specimens.MultimodalTLD`); its
        ``mass`` [kg], if it has one, counts in the table's payload.
    count : int
        Number of identical tanks, all moving together (24 in the paper).
    table : ShakingTable
        The table, without control–structure interaction (``table_mass_kg=None``).
    controller : PIDController or TVCController
        Its controller.
    ground : GroundKinematics
        The ground motion to reproduce.
    duration : float, optional
        Test length [s]; the record's by default.
    method, substeps, rtol, atol, refine
        The integrator of part 2, as for :func:`~stst.monolithic.monolithic_response`
        (fixed-step RK4 by default, with its convergence check).
    progress : callable, optional
        ``progress(done, total)`` during the table's run.
    engine : {'auto', 'python', 'compiled'}
        The table's loop and RK4's kernel (scipy's solvers run in Python).

    Returns
    -------
    Result
        Group ``'fast'`` with the signals of :func:`shaking_table_test` (the
        frame's DOFs: ``d_<dof>`` relative to the table, ``abs_a_<dof>``), and
        ``interface_force``: ``count`` × the force the roof applies to one tank
        [N]. ``base_shear`` is the force the table exerts on the frame and its
        tanks, ιᵀM(d̈ + ι a) + ι_r ``interface_force``, as ιᵀM(ẍ + ι a) of the
        linear whole structure. ``summary``: the table run's status.
        ``config['stt_reference']``: ``method``, ``substeps`` (RK4) or ``rtol``
        and ``atol`` (scipy), ``engine``, ``rel_change_on_refinement``.

    Raises
    ------
    ParameterError
        For a table with control–structure interaction (naming ``table``), a
        bad count, method or substeps, a specimen that is not an ODE specimen,
        and the refusals of :func:`shaking_table_test` and ``monolithic_response``.
    RuntimeError
        If the structure's integration fails or diverges.

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS, make_controller
    >>> from stst.monolithic import linear_tld_ode
    >>> from stst.motions import integrate, synthetic_motion
    >>> from stst.specimens import LinearTLD, paper_tank
    >>> from stst.structure import paper_frame
    >>> from stst.table import paper_table
    >>> tank = linear_tld_ode(LinearTLD(paper_tank(), n_modes=2))
    >>> ground = integrate(synthetic_motion(seed=0, duration=0.5))
    >>> r = shaking_table_test_ode(paper_frame(), tank, 24, paper_table(),
    ...                            make_controller(TABLE1_GAINS, 2048.0), ground, engine="python")
    >>> r["fast"].n_samples, r.summary["status"], r.config["stt_reference"]["substeps"]
    (1025, 'ok', 4)
    """
    if not isinstance(frame, Structure):
        raise ParameterError("frame", "a stst.structure.Structure", Described(type(frame).__name__))
    if not isinstance(specimen, ODESpecimen):
        raise ParameterError(
            "specimen",
            "an ODE specimen with ode_state0(), ode_rates(x, a_table) and ode_force(x, a_table)",
            Described(type(specimen).__name__),
        )
    count = check_integer("count", count, 1)
    table_mass = getattr(table, "table_mass_kg", None)
    if table_mass is not None:
        raise ParameterError(
            "table",
            "a table without control-structure interaction (table_mass_kg=None): the test drives the "
            "structure with the table's motion, which the structure's reaction would change",
            Described(f"a table with table_mass_kg = {table_mass:g} kg"),
        )
    method = check_choice("method", method, METHODS)
    substeps = check_integer("substeps", substeps, 1)
    check_choice("engine", engine, ENGINES)
    mass = getattr(specimen, "mass", None)
    carried = frame.with_added_mass(0.0 if mass is None else count * float(mass))
    run = shaking_table_test(
        carried, table, controller, ground, duration=duration, progress=progress, engine=engine
    )
    fast = run["fast"]
    a_table = fast["table_true_a"]
    options = {"method": method, "rtol": rtol, "atol": atol, "substeps": substeps, "refine": refine}
    options["engine"] = engine if method == "RK4" else "python"
    diverged = run.summary["status"] == "diverged"
    disp, acc, force, info = _structure_on_table(frame, specimen, count, a_table, fast.dt, diverged, options)
    dense = frame.dense()
    r = frame.interface_dof
    shear = acc @ (frame.influence @ dense.M) + frame.influence[r] * force
    signals = {k: v for k, v in fast.signals.items() if k.startswith(("command_", "table_", "valve_"))}
    signals["base_shear"] = (shear, "N")
    for j, label in enumerate(frame.labels):
        name = label.replace(" ", "_")
        signals[f"d_{name}"] = (disp[:, j], "m")
        signals[f"abs_a_{name}"] = (acc[:, j], "m/s^2")
    signals["interface_force"] = (force, "N")
    scheme = {"substeps": substeps} if method == "RK4" else {"rtol": rtol, "atol": atol}
    reference = {
        "method": method,
        **scheme,
        "engine": info.get("engine"),
        "rel_change_on_refinement": info["rel_change_on_refinement"],
        "specimen": type(specimen).__name__,
        "count": count,
    }
    return Result(
        groups={"fast": SignalGroup("fast", fast.dt, signals)},
        config={**run.config, "stt_reference": reference},
        summary=run.summary,
    )


def _structure_on_table(frame, specimen, count, a_table, dt, diverged, options):
    """The frame with its tanks on the table's true acceleration: d, abs. acceleration, interface force, info.

    Integrated over the finite samples; NaN after them, and throughout when the
    table diverged and the structure's integration diverged with it.
    """
    bad = ~np.isfinite(a_table)  # a diverged table's last sample
    finite = int(np.argmax(bad)) if bad.any() else a_table.size
    n, size = frame.n_dof, a_table.size
    disp, acc, force = np.full((size, n), np.nan), np.full((size, n), np.nan), np.full(size, np.nan)
    if finite < 2:
        return disp, acc, force, {"rel_change_on_refinement": None}
    motion = integrate(GroundMotion(a_table[:finite], dt), baseline="none")
    try:
        response, info = monolithic_response(frame, specimen, count, motion, dt_out=dt, **options)
    except RuntimeError:
        if not diverged:
            raise
        return disp, acc, force, {"rel_change_on_refinement": None}  # the table's motion overflowed
    disp[:finite], force[:finite] = response.d, response.interface_force
    acc[:finite] = response.a + np.outer(a_table[:finite], frame.influence)
    _record_tank(specimen, response.specimen_state, dt, float(a_table[finite - 1]))
    return disp, acc, force, info


def _record_tank(specimen, states: np.ndarray, dt: float, a_last: float) -> None:
    """Let a :class:`~stst.specimens.MultimodalTLD` record the run's states and warn as its own step would.

    The tank's watch (breaking, dry bottom, lid) is replayed over the states at
    the controller's samples; the tank is then left holding the run's last state
    and record, as after a run of the compiled loop.
    """
    from stst.specimens import MultimodalTLD
    from stst.specimens import tld_multimodal_kernel as kernel

    if not isinstance(specimen, MultimodalTLD):
        return
    n = specimen.modes.size
    c, s = specimen.kernel_constants(dt), kernel.initial_state(n)
    for k, state in enumerate(states.tolist()):
        s[: 2 * n] = state
        if k:
            s[2 * n + kernel.R_T] += dt
        kernel.watch(c, s)
    specimen.adopt(dt, np.array(s), a_last, stacklevel=5)


def _stt_python(specimen, table, controller, arrays, progress):
    """The STT's reference loop: the ground motion's commands on :class:`~stst.loop.TableLoop`."""
    command, measured, true, valve, shear, disp, acc = arrays
    structure, fs, total = specimen.structure, table.fs, command.shape[0]
    loop = TableLoop(ServoTransfer(table, controller), specimen)

    def record(k: int, sample) -> None:
        measured[k] = sample.measurement[:3]
        true[k] = sample.measurement[3:]
        shear[k] = sample.force
        disp[k] = specimen.displacement
        acc[k] = specimen.acceleration + structure.influence * sample.measurement.true_acceleration

    record(0, loop.start())
    stop, last = None, total - 1
    for k in range(total - 1):
        sample = loop.step(tuple(command[k]), shear[k])
        valve[k] = sample.valve
        record(k + 1, sample)
        if sample.stop:
            stop, last = sample, k + 1
            break
        if progress is not None and k % 256 == 0:
            progress(k, total - 1)
    if stop is None:
        return arrays, "ok", None
    if stop.trip is None:
        return tuple(x[: last + 1] for x in arrays), "diverged", None
    trip = stop.trip.at(last / fs)  # the interlock ramps the command from its last value to rest
    ramp = loop.ramp(command[last - 1])
    size = last + ramp[0].size + 1
    command, measured, true, valve, shear, disp, acc = (padded_rows(x, size) for x in arrays)
    for r, (cmd, sample) in enumerate(loop.follow(ramp, shear[last])):
        command[last + r] = cmd
        valve[last + r] = sample.valve
        record(last + r + 1, sample)
    command[-1] = command[-2]
    return (command, measured, true, valve, shear, disp, acc), "aborted", trip


def coupled_simulation(
    structure: Structure,
    specimen: Specimen,
    ground: GroundKinematics,
    dt: float,
    fs: float,
    *,
    duration: float | None = None,
) -> np.ndarray:
    """The paper's explicit-target coupling with a perfect transfer system, in one plain loop.

    The numerical substructure is integrated by the CDM at ``dt``; over each
    step the specimen is driven at ``fs`` along the explicit targets of Eqs. 5–9
    plus the ground motion, and the force it returns at t_{i+1} is fed back.
    This is the partitioned algorithm without any table, controller or delay
    line: an STST through :class:`~stst.hybrid.HybridTest` with an
    :class:`~stst.ideal_table.IdealTable` must reproduce it to round-off.

    Parameters
    ----------
    structure : Structure
        Numerical substructure.
    specimen : Specimen
        Physical substructure (its output is fed back).
    ground : GroundKinematics
        Ground motion.
    dt : float
        Integration step [s], a whole multiple of 1/fs.
    fs : float
        Rate at which the specimen is stepped [Hz].
    duration : float, optional
        Length [s]; the record's by default.

    Returns
    -------
    numpy.ndarray, shape (N + 1, n)
        Relative displacement of every DOF at t_i = i·dt.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> from stst.specimens import RigidMass
    >>> from stst.motions import integrate, sine_motion
    >>> ground = integrate(sine_motion(0.3, 2.0, 1.0, 1 / 256))
    >>> coupled_simulation(paper_frame(), RigidMass(20.0), ground, 1 / 256, 2048.0).shape
    (257, 3)
    """
    n = samples_per_step(dt, fs)
    steps = int(np.floor(ground.run_length(duration) / dt + 1e-9))
    cdm = CentralDifference(structure, dt)
    specimen.reset(1.0 / fs)
    force = specimen.step(0.0, 0.0, float(ground.at(0.0)[0][0]))
    out = np.zeros((steps + 1, structure.n_dof))
    tau = np.arange(1, n + 1) / fs
    for i in range(steps + 1):
        targets = cdm.step(float(ground.at(i * dt)[0][0]), force)
        out[i] = cdm.d
        if i == steps:
            break
        d, v, a = profile_at("quadratic", targets, dt, tau)
        ga, gv, gd = ground.at(i * dt + tau)
        for k in range(n):
            force = specimen.step(d[k] + gd[k], v[k] + gv[k], a[k] + ga[k])
    return out
