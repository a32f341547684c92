"""The multi-rate shaking table substructure test (paper §3.3, steps 1–8).

The numerical substructure is integrated at Δt by the explicit CDM; the table is
controlled at fs = n/Δt. Per integration step i:

2. at t_i, compute d_{i+1} from the force f_{E,i} measured at t_i (Eq. 4);
3–4. update v_i, a_i and a_EC,i+1 (Eqs. 2, 3, 6);
5. at each controller sample of [t_i, t_{i+1}) evaluate the command profile
   (Eqs. 5, 9 for explicit targets) and add the ground motion: the table follows
   the interface's *absolute* motion d^I + d_g, v^I + v_g, a^I + a_g;
6–7. the controller commands the table, sample by sample, and the specimen
   responds to the table's true motion;
8. the force measured at t_{i+1} is fed back (a :class:`~stst.specimens.Scaled`
   specimen applies a factor, as the paper multiplies its four tanks' shear by 6;
   the table itself carries the unscaled, physical force).

With an :class:`~stst.ideal_table.IdealTable` the table is at the commanded
state at each sample: at the samples τ = Δt/n … Δt of interval i (so the force
at t_{i+1} is measured at the end of the interval's trajectory). A computation
latency of L samples delays the whole command stream by L samples.

Delay compensation: either ``lead_s``, in step 5 (the explicit targets and the
ground motion taken ``lead_s`` ahead, before the latency), or a
``compensation`` block of :mod:`stst.compensation` in the controller, between
the latency and step 6: at each sample the block is given the late absolute
command (d, v, a) and, for the adaptive one, the latest measured table
displacement, and the table is given its output
(:class:`~stst.compensation.CommandCompensation`).

Steps 6–8 and the interlock are :class:`~stst.loop.TableLoop`, the table side
that the STT and the tracking tests share; this module adds steps 2–5.

Interlock: when the table carries an envelope (:class:`~stst.envelope.TableLimits`,
on by default for :func:`~stst.table.paper_table`), every measured sample and
valve drive is checked. On the first one outside, the test stops as a
controller would stop it: the numerical substructure is no longer integrated,
the command is ramped from its last value to rest
(:func:`~stst.envelope.ramp_to_rest`), the specimen keeps responding to the
table, and the result ends when the table is at rest, with
``summary["status"] == "aborted"`` and the trip in ``summary["abort"]``. A
non-finite signal ends the run at once with status ``"diverged"``.

Examples
--------
>>> from stst.structure import paper_frame
>>> from stst.specimens import RigidMass
>>> from stst.motions import integrate, synthetic_motion
>>> ground = integrate(synthetic_motion(seed=0, duration=2.0))
>>> test = HybridTest(paper_frame(), RigidMass(10.0), IdealTable(2048.0), dt=1 / 256)
>>> result = test.run(ground)
>>> result["slow"].n_samples, result["fast"].n_samples
(513, 4097)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from stst.envelope import padded_rows, run_status
from stst.errors import Described, ParameterError, check_choice, check_nonnegative
from stst.ideal_table import IdealTable
from stst.integrators_rths import check_integrator_options, make_integrator
from stst.kernels import ENGINES
from stst.loop import CommandStream, Sample, TableLoop
from stst.motions import GroundKinematics
from stst.opensees_ns import OpenSeesSubstructure
from stst.payload import check_carried_mass, check_payload
from stst.profiles import PROFILES, samples_per_step
from stst.results import Result, SignalGroup, kinematic_signals
from stst.specimens import Specimen
from stst.structure import Structure
from stst.transfer import transfer_system

__all__ = ["COMPENSATIONS", "HybridTest"]


class HybridTest:
    """A shaking table substructure test: NS + CDM at Δt, table + controller + specimen at fs.

    Parameters
    ----------
    structure : Structure or OpenSeesSubstructure
        Numerical substructure (relative coordinates, interface DOF); an
        OpenSees model (:mod:`stst.opensees_ns`) is integrated by OpenSees's
        ``CentralDifference`` (``integrator='cdm'``) on the Python loop.
    specimen : Specimen
        Physical substructure on the table (possibly wrapped in a force
        measurement table); its :meth:`~stst.specimens.Specimen.step` output is
        the measured force.
    table : ShakingTable or IdealTable
        The transfer system.
    controller : PIDController or TVCController, optional
        Required for a :class:`~stst.table.ShakingTable`; unused by an ideal table.
    dt : float
        Integration step Δt [s], a whole multiple of 1/fs.
    profile : {'quadratic', 'cubic', 'linear', 'hold'}
        Command profile (:mod:`stst.profiles`): the paper's explicit targets
        (``'quadratic'``), explicit targets with a linearly varying acceleration
        (``'cubic'``), or displacement-only targets (linear interpolation or hold).
    latency_samples : int
        Computation latency [controller samples] by which the command stream is late.
    lead_s : float
        Delay compensation [s]: the controller is given the targets ``lead_s``
        ahead, extrapolated along the step's profile (for explicit targets the
        parabola of Eq. 5 and its velocity, Eq. 9) and the ground motion at
        t + ``lead_s``. 0 (default) for none; the recorded ``target_*`` signals
        are always the uncompensated trajectory.
    allow_unstable : bool
        Run even if the analysis calls the table's control loop unstable
        (refused by default with a :class:`~stst.errors.StabilityError`). A
        controller at another rate than the table is refused regardless.

    engine : {'auto', 'python', 'compiled'}
        Which loop runs the test: the compiled one (:mod:`stst.kernels`, needs
        numba) when every block has a kernel, else the Python reference with a
        one-line :class:`~stst.kernels.FastPathNotice` saying why (``'auto'``,
        the default); always the Python reference (``'python'``); or the
        compiled one, refused before the run when it cannot be (``'compiled'``).
        Both give the same signals to round-off.
    integrator : str
        The NS's integrator, a key of :data:`~stst.integrators_rths.INTEGRATORS`:
        the paper's explicit CDM (``'cdm'``, the default) or one of
        :mod:`stst.integrators_rths` (``'cr'``, ``'kr-alpha'``, ``'chang'``,
        ``'newmark-explicit'``; ``'newmark-average'``, implicit, with the
        interface force predicted by linear extrapolation). Only the CDM has a
        compiled loop: with another, ``engine='auto'`` runs the Python loop.
    integrator_options : mapping, optional
        The integrator's options, e.g. ``{"rho_inf": 0.5}`` for ``'kr-alpha'``.
    compensation : {None, 'polynomial', 'inverse', 'ats'} or block, optional
        A delay compensation block on the command stream (:mod:`stst.compensation`),
        by name or as a ``PolynomialExtrapolation``, ``InverseCompensation`` or
        ``AdaptiveTimeSeries`` at ``dt = 1/fs``. It sits in the controller: at
        each sample it takes the absolute command (d, v, a), after the
        ``latency_samples``, and gives the table its compensated command
        (recorded as ``command_*``; ``target_*`` stay uncompensated), the
        velocity and acceleration through the same operator as the displacement
        (:class:`~stst.compensation.CommandCompensation`). The adaptive ``'ats'``
        is fitted to the latest measured table displacement at each sample, the
        previous sample's (for a servo table the one-sample transport of a held
        command; on an ideal table there is no delay to adapt to, and it sees
        the previous sample's command as one sample late). The block is given
        the late command, so the ``delay`` of ``'polynomial'`` and
        ``'inverse'`` is the table's plus the latency; ``'ats'`` adapts to the
        table's alone. Refused with ``lead_s`` > 0 (one compensation
        makes up the whole delay; the two in series would lead twice), and by
        the compiled loop: ``engine='auto'`` runs the Python loop.
    compensation_options : mapping, optional
        The named block's options (:func:`~stst.compensation.make_compensation`):
        ``delay`` [s] always (the delay to make up; for ``'ats'``, its initial
        estimate), e.g. ``{"delay": 0.0077, "order": 3}`` for ``'polynomial'``.

    A specimen heavier than the table's payload (``table.limits.payload_kg``)
    is refused.

    Examples
    --------
    >>> from stst.structure import paper_frame
    >>> from stst.specimens import RigidMass
    >>> HybridTest(paper_frame(), RigidMass(10.0), IdealTable(2048.0), dt=0.003)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: dt: expected a whole multiple of 1/fs = 1/2048 s (e.g. 0.00292969 or 0.00341797 s), got 0.003
    """

    def __init__(
        self,
        structure: Structure,
        specimen: Specimen,
        table,
        controller=None,
        *,
        dt: float,
        profile: str = "quadratic",
        latency_samples: int = 0,
        lead_s: float = 0.0,
        allow_unstable: bool = False,
        engine: str = "auto",
        integrator: str = "cdm",
        integrator_options: dict | None = None,
        compensation=None,
        compensation_options: dict | None = None,
    ):
        if not isinstance(structure, Structure | OpenSeesSubstructure):
            raise ParameterError(
                "structure",
                "a stst.structure.Structure or a stst.opensees_ns.OpenSeesSubstructure",
                Described(type(structure).__name__),
            )
        if not isinstance(specimen, Specimen):
            raise ParameterError("specimen", "a stst.specimens.Specimen", Described(type(specimen).__name__))
        self.ideal = isinstance(table, IdealTable)
        if not self.ideal and controller is None:
            raise ParameterError("controller", "a controller for a servo-hydraulic table", None)
        self.structure = structure
        self.specimen = specimen
        self.table = table
        self.controller = controller
        self.profile = check_choice("profile", profile, PROFILES)
        if self.ideal and self.profile in ("linear", "hold") and table.derivatives != "differenced":
            raise ParameterError(
                "table",
                f"IdealTable(derivatives='differenced') for displacement-only targets (profile {profile!r}), "
                "whose commanded velocity and acceleration do not describe the motion",
                Described(f"derivatives={table.derivatives!r}"),
            )
        self.fs = table.fs
        self.n = samples_per_step(dt, self.fs)
        self.dt = dt
        if (
            isinstance(latency_samples, bool)
            or int(latency_samples) != latency_samples
            or latency_samples < 0
        ):
            raise ParameterError("latency_samples", "an integer >= 0", latency_samples)
        self.latency_samples = int(latency_samples)
        self.lead_s = check_nonnegative("lead_s", lead_s)
        self.compensation, self.compensation_config = _compensation(
            compensation, compensation_options, self.fs, self.lead_s
        )
        self.engine = check_choice("engine", engine, ENGINES)
        check_payload(table, specimen.mass, "specimen")
        check_carried_mass(table, specimen.mass)
        self.transfer = transfer_system(table, controller)  # refuses a controller at another rate
        if not self.ideal and not allow_unstable:
            from stst.control import check_closed_loop_stability

            check_closed_loop_stability(table, controller)
        self.integrator_options = check_integrator_options(integrator, integrator_options)
        self.integrator_name = integrator
        self.integrator = make_integrator(integrator, structure, dt, **self.integrator_options)
        if self.engine == "compiled":
            self._compiled()  # refused now rather than at run time

    def run(
        self,
        ground: GroundKinematics,
        duration: float | None = None,
        progress: Callable[[int, int], None] | None = None,
        observer: Callable[[int, int, tuple], None] | None = None,
    ) -> Result:
        """Run the test under ``ground`` and return every signal.

        Parameters
        ----------
        ground : GroundKinematics
            Ground acceleration, velocity and displacement (baseline-corrected).
        duration : float, optional
            Test length [s]; the record's length by default.
        progress : callable, optional
            Called as ``progress(done, total)`` after each integration step.
        observer : callable, optional
            Called as ``observer(done, total, (target, measured, valve, force))``
            with the run's fast-rate record arrays so far (read-only; samples
            below ``done · n`` are final): after each integration step on the
            Python loop, every :data:`~stst.kernels.runner.OBSERVED_CHUNK_S` of
            simulated time on the compiled one. For live monitors
            (:class:`~stst.monitor.LoopTap`).

        Returns
        -------
        Result
            Groups ``'slow'`` (at Δt: NS displacement, velocity, acceleration of
            every DOF, ground motion, fed-back force) and ``'fast'`` (at fs:
            absolute target (desired) and command (given to the controller),
            measured and true table motion, valve command, fed-back and true
            specimen force, and the table's load). ``summary`` says how the run
            ended (:func:`~stst.envelope.run_status`); after a trip the fast
            group goes on through the ramp to rest, with ``target_*`` and
            ``command_*`` holding the ramp, and the slow group ends at the last
            integration step.
        """
        steps = int(np.floor(ground.run_length(duration) / self.dt + 1e-9))
        n, dt, fs = self.n, self.dt, self.fs
        total = steps * n + 1
        compiled = self._compiled()
        if compiled:
            from stst.kernels.runner import ground_at
        else:
            ground_at = GroundKinematics.at
        t_fast = np.arange(total) / fs
        g_a, g_v, g_d = ground_at(ground, t_fast)
        lead = self.lead_s
        c_a, c_v, c_d = ground_at(ground, t_fast + lead) if lead else (g_a, g_v, g_d)
        t_slow = np.arange(steps + 1) * dt
        if n == 1 and np.array_equal(t_slow, t_fast):  # Δt = 1/fs: the same instants
            ag_slow, vg_slow, dg_slow = g_a, g_v, g_d
        else:
            ag_slow, vg_slow, dg_slow = ground_at(ground, t_slow)

        target = np.zeros((total, 3))  # absolute d, v, a the table should have at each sample
        command = np.zeros((total, 3))  # what the controller (or ideal table) was given there
        measured = np.zeros((total, 3))
        true = np.zeros((total, 3))
        valve = np.zeros(total)
        force = np.zeros((total, 3))  # fed back, true F_E on the table, table load
        nd = self.structure.n_dof
        response = np.zeros((3, steps + 1, nd))  # d, v, a of the NS
        fed_back = np.zeros(steps + 1)

        signals = (target, command, measured, true, valve, force, response, fed_back)
        grounds = (g_a, g_v, g_d, c_a, c_v, c_d, ag_slow)
        limits = getattr(self.table, "limits", None)
        if compiled:
            from stst.kernels.runner import run_compiled

            signals, status, trip, last, i = run_compiled(self, steps, signals, grounds, progress, observer)
        else:
            signals, status, trip, last, i = self._run_python(steps, signals, grounds, progress, observer)
        target, command, measured, true, valve, force, response, fed_back = signals
        if status != "ok":
            target, command, measured, true, valve, force = (
                x[: last + 1] for x in (target, command, measured, true, valve, force)
            )
            if not self.transfer.immediate:
                target[-1], command[-1] = target[-2], command[-2]
            response, fed_back = response[:, : i + 1], fed_back[: i + 1]
            ag_slow, vg_slow, dg_slow = ag_slow[: i + 1], vg_slow[: i + 1], dg_slow[: i + 1]

        slow: dict[str, tuple[np.ndarray, str]] = {}
        for j, label in enumerate(self.structure.labels):
            name = label.replace(" ", "_")
            slow[f"d_{name}"] = (response[0, :, j], "m")
            slow[f"v_{name}"] = (response[1, :, j], "m/s")
            slow[f"a_{name}"] = (response[2, :, j], "m/s^2")
            slow[f"abs_a_{name}"] = (response[2, :, j] + ag_slow, "m/s^2")
        slow["ground_a"] = (ag_slow, "m/s^2")
        slow["ground_v"] = (vg_slow, "m/s")
        slow["ground_d"] = (dg_slow, "m")
        slow["interface_force"] = (fed_back, "N")
        fast = {
            **kinematic_signals("target", target),
            **kinematic_signals("command", command),
            **kinematic_signals("table", measured),
            **kinematic_signals("table_true", true),
            "valve_command": (valve, "V"),
            "specimen_force": (force[:, 0], "N"),
            "specimen_true_force": (force[:, 1], "N"),
            "table_load": (force[:, 2], "N"),
        }
        return Result(
            groups={"slow": SignalGroup("slow", dt, slow), "fast": SignalGroup("fast", 1.0 / fs, fast)},
            config={
                "dt_s": dt,
                "fs_hz": fs,
                "profile": self.profile,
                "latency_samples": self.latency_samples,
                "lead_s": self.lead_s,
                "integrator": self.integrator_name,
                "integrator_options": self.integrator_options,
                "compensation": self.compensation_config,
                "ideal_table": self.ideal,
                "duration_s": steps * dt,
                "limits": None if limits is None else limits.to_dict(),
            },
            summary=run_status(status, trip, true[:, 0]),
        )

    def _compiled(self) -> bool:
        """Whether the compiled loop runs this test (see ``engine``)."""
        from stst.kernels import use_compiled
        from stst.kernels.runner import check_compilable

        return use_compiled(self.engine, lambda: check_compilable(self))

    def _run_python(self, steps, signals, grounds, progress, observer=None):
        """The reference loop: the NS side (steps 2–5) here, the table side on :class:`~stst.loop.TableLoop`."""
        n, dt, fs, lead = self.n, self.dt, self.fs, self.lead_s
        target, command, measured, true, valve, force, response, fed_back = signals
        g_a, g_v, g_d, c_a, c_v, c_d, ag_slow = grounds
        total = target.shape[0]
        table, cdm = TableLoop(self.transfer, self.specimen), self.integrator
        cdm.reset()
        # a transfer system that is at the commanded state at once (an ideal table) is commanded
        # for the samples tau = T ... dt and starts at rest with the ground at t_0; one that holds
        # each command over its sample (a servo table) is commanded at tau = 0 ... dt - T
        shift = 1 if table.immediate else 0
        if table.immediate:
            target[0] = command[0] = g_d[0], g_v[0], g_a[0]
        _record(table.start(command[0] if table.immediate else None), 0, measured, true, force)
        stream = CommandStream(
            self.profile,
            dt,
            fs,
            table.immediate,
            (g_a, g_v, g_d),
            (c_a, c_v, c_d),
            lead,
            self.latency_samples,
            self.compensation,
        )
        stop: Sample | None = None
        last = total - 1  # the last recorded fast sample
        previous = tuple(target[0]) if table.immediate else (0.0, 0.0, 0.0)  # the last target
        for i in range(steps + 1):
            fed_back[i] = force[i * n, 0]
            targets = cdm.step(ag_slow[i], fed_back[i])
            response[:, i] = cdm.d, cdm.v, cdm.a
            if i == steps:  # the last knot: d_N, v_N, a_N recorded, nothing left to load
                break
            wanted, given = stream.step(i, targets)
            refused = table.check_commands(previous, wanted, given, dt)
            if refused is not None:  # never commanded: the ramp starts from the last command given
                last, j = i * n, i * n + shift - 1
                stop = Sample(measured[last], 0.0, 0.0, 0.0, 0.0, refused)
            else:
                previous = wanted[-1]
            for k in range(0 if refused is not None else n):
                j = i * n + k + shift  # sample the command is for
                target[j] = wanted[k]
                command[j] = cmd = stream.compensate(stream.delay(given[k]), measured[i * n + k, 0])
                sample = table.step(cmd, force[i * n + k, 2])
                valve[j] = sample.valve
                m = i * n + k + 1
                _record(sample, m, measured, true, force)
                if sample.stop:
                    last, stop = m, sample
                    break
            if progress is not None:
                progress(i + 1, steps)
            if observer is not None:
                observer(i + 1, steps, (target, measured, valve, force))
            if stop is not None:
                break
        status = "ok" if stop is None else "diverged" if stop.trip is None else "aborted"
        trip = None if stop is None or stop.trip is None else stop.trip.at(last / fs)
        if trip is not None:  # the interlock ramps the command from its last value to rest
            ramp = table.ramp(command[j] if j >= 0 else (0.0, 0.0, 0.0))  # j < 0: nothing given yet
            size = last + ramp[0].size + 1
            target, command, measured, true, valve, force = (
                padded_rows(x, size) for x in (target, command, measured, true, valve, force)
            )
            first = last + shift  # where the ramp's first command goes
            for r, (cmd, sample) in enumerate(table.follow(ramp, force[last, 2])):
                command[first + r] = target[first + r] = cmd
                valve[first + r] = sample.valve
                _record(sample, last + r + 1, measured, true, force)
            last = size - 1
        elif status == "ok" and not table.immediate:
            target[-1] = target[-2]
            command[-1] = command[-2]
        return (target, command, measured, true, valve, force, response, fed_back), status, trip, last, i


COMPENSATIONS = ("polynomial", "inverse", "ats")
"""The blocks of :data:`stst.compensation.COMPENSATIONS` a HybridTest takes by name (``'lead'`` is its ``lead_s``)."""


def _compensation(compensation, options, fs: float, lead_s: float):
    """The :class:`~stst.compensation.CommandCompensation` of ``compensation`` at 1/``fs``, and its config entry.

    Examples
    --------
    >>> _compensation("polynomial", {"delay": 0.01}, 2048.0, 0.0)[1]
    {'name': 'polynomial', 'options': {'delay': 0.01, 'order': 2}}
    >>> _compensation("lead", {"delay": 0.01}, 2048.0, 0.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: compensation: expected one of 'polynomial', 'inverse', 'ats' (the explicit-target lead is lead_s), got 'lead'
    """
    from stst.compensation import COMPENSATIONS as BLOCKS
    from stst.compensation import CommandCompensation, block_options, make_compensation

    if compensation is None:
        if options is not None:
            raise ParameterError("compensation_options", "none without a compensation", options)
        return None, None
    if lead_s > 0.0:
        raise ParameterError(
            "lead_s",
            "0 with a compensation (lead_s is itself a delay compensation: one of them makes up the whole "
            "delay, both would lead twice)",
            lead_s,
        )
    if isinstance(compensation, str):
        if compensation not in COMPENSATIONS:
            raise ParameterError(
                "compensation",
                "one of "
                + ", ".join(repr(c) for c in COMPENSATIONS)
                + " (the explicit-target lead is lead_s)",
                compensation,
            )
        if options is not None and not isinstance(options, Mapping):
            raise ParameterError("compensation_options", "a mapping of option names to values", options)
        block = make_compensation(compensation, 1.0 / fs, **(options or {}))
    else:
        if options is not None:
            raise ParameterError(
                "compensation_options", "none with a block (its options are its own)", options
            )
        block = compensation
    command = CommandCompensation(block)  # refuses anything but a block that needs no next target
    if not math.isclose(block.dt, 1.0 / fs, rel_tol=1e-9):
        raise ParameterError(
            "compensation",
            f"a block at dt = 1/fs = {1.0 / fs:g} s",
            Described(f"a block at dt = {block.dt:g} s"),
        )
    name = next(key for key, cls in BLOCKS.items() if isinstance(block, cls))
    return command, {"name": name, "options": block_options(block)}


def _record(sample: Sample, k: int, measured, true, force) -> None:
    """Store one sample of the table side at fast sample ``k``."""
    measured[k] = sample.measurement[:3]
    true[k] = sample.measurement[3:]
    force[k] = sample.force, sample.true_force, sample.load
