"""Turning a validated test description into the objects it describes, and running them."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from stst.config.schema import (
    LIMIT_KEYS,
    PID_GAINS,
    SYNTHETIC_DURATION_S,
    TABLE_OPTIONS,
    TVC_GAINS,
    TestConfig,
    at_key,
)
from stst.config.summary import run_summary
from stst.errors import Described, ParameterError, StabilityError


@dataclass
class ConfiguredTest:
    """Every object of one configured test, ready to run.

    Attributes
    ----------
    config : TestConfig
    frame : Structure or OpenSeesSubstructure
        The frame of ``[structure]`` (an OpenSees model with ``kind = "opensees"``).
    structure : Structure
        What is integrated or carried: the frame (stst) or the frame with its
        tanks (stt, :func:`~stst.reference.structure_with_tld`).
    specimen : Specimen or None
        The physical substructure (stst) or the one tank's model (stt).
    table, controller
        The transfer system (controller ``None`` for an ideal table).
    motion : GroundMotion
        The record as scaled.
    ground : GroundKinematics
        Its baseline-corrected kinematics.
    duration : float or None
        Test length [s] (the record's when None).
    hybrid : HybridTest or None
        The hybrid test (stst only).

    Examples
    --------
    >>> from stst.config import config_from_dict
    >>> cfg = config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}})
    >>> test = build(cfg)
    >>> type(test.hybrid).__name__, test.run()["fast"].n_samples
    ('HybridTest', 1025)
    """

    config: TestConfig
    frame: Any
    structure: Any
    specimen: Any
    table: Any
    controller: Any
    motion: Any
    ground: Any
    duration: float | None
    hybrid: Any = None

    def run(
        self,
        progress: Callable[[int, int], None] | None = None,
        observer: Callable[[int, int, tuple], None] | None = None,
    ):
        """Run the test; return the :class:`~stst.results.Result` (see :func:`run_config`).

        ``observer`` as for :meth:`HybridTest.run <stst.hybrid.HybridTest.run>` (an STST only).
        """
        from stst import __version__

        if self.hybrid is not None:
            result = self.hybrid.run(
                self.ground, duration=self.duration, progress=progress, observer=observer
            )
        else:
            from stst.reference import shaking_table_test

            result = shaking_table_test(
                self.structure,
                self.table,
                self.controller,
                self.ground,
                duration=self.duration,
                progress=progress,
            )
        run = result.config
        result.config = self.config.to_dict()
        result.config["stst_version"] = __version__
        if self.config.source is not None:
            result.config["source"] = self.config.source
        result.config["run"] = run
        result.summary = run_summary(self, result)
        return result


def _builder(text: str, name: str = "structure.builder") -> Callable:
    """The function ``FUNCTION`` of the Python file ``FILE`` in ``name = "FILE:FUNCTION"``."""
    import importlib.util
    from pathlib import Path

    file, _, function_name = text.rpartition(":")
    path = Path(file)
    spec = importlib.util.spec_from_file_location(f"stst_builder_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as err:
        raise ParameterError(
            name,
            f"a Python file that runs ({path.name})",
            Described(f"{type(err).__name__}: {err}"),
        ) from err
    function = getattr(module, function_name, None)
    if not callable(function):
        defined = sorted(k for k, v in vars(module).items() if callable(v) and not k.startswith("_"))
        raise ParameterError(
            name,
            f"a function {function_name!r} in {path.name}",
            Described(f"none (it defines {', '.join(defined) or 'no function'})"),
        )
    return function


def _opensees(c: dict):
    from stst.opensees_ns import OpenSeesSubstructure, import_opensees

    names = {k: f"structure.{k}" for k in ("builder", "interface_node", "dof", "nodes", "labels")}
    names["openseespy"] = "structure.kind"
    with at_key("structure", names):
        import_opensees()  # before the builder's file runs
    builder = _builder(c["builder"])
    with at_key("structure", names):
        return OpenSeesSubstructure(
            builder, c.get("interface_node"), dof=c["dof"], nodes=c.get("nodes"), labels=c.get("labels")
        )


def _structure(c: dict):
    from stst.structure import Structure, modal_damping, paper_frame, rayleigh_damping, shear_frame

    if c.get("kind") == "opensees":
        return _opensees(c)
    if c.get("preset") == "paper-frame":
        return paper_frame()
    with at_key("structure", {"masses": "structure.masses_kg", "stiffnesses": "structure.stiffnesses_n_m"}):
        frame = shear_frame(
            c["masses_kg"], c["stiffnesses_n_m"], interface_dof=c["interface_dof"], sparse=c["sparse"]
        )
        if c["damping"] == "rayleigh":
            C = rayleigh_damping(frame.M, frame.K, c["damping_ratio"])
        elif c["damping"] == "modal":
            C = modal_damping(frame.M, frame.K, c["damping_ratio"])
        else:
            C = frame.C
        return Structure(frame.M, C, frame.K, interface_dof=c["interface_dof"])


def _unit(c: dict):
    from stst.specimens import NSDTLD, LinearOscillator, LinearTLD, RigidMass, ShallowWaterTLD, Tank

    model = c["model"]
    if model == "python":
        return _python_unit(c)
    names = {
        "n_modes": "specimen.n_modes",
        "damping_ratios": "specimen.damping_ratio",
        "surface_factor": "specimen.surface_factor",
        "amplitude_damping": "specimen.amplitude_damping",
        "n_cells": "specimen.n_cells",
        "substeps": "specimen.substeps",
        "amplitude": "specimen.amplitude_m",
        "mass": "specimen.mass_kg",
        "stiffness": "specimen.stiffness_n_m",
        "damping": "specimen.damping_n_s_m",
        "length": "specimen.tank.length_m",
        "width": "specimen.tank.width_m",
        "depth": "specimen.tank.depth_m",
    }
    with at_key("specimen", names):
        if model in ("rigid-mass", "oscillator"):
            if model == "rigid-mass":
                return RigidMass(c["mass_kg"])
            return LinearOscillator(
                c["mass_kg"], c["stiffness_n_m"], c["damping_n_s_m"], attachment=c["attachment"]
            )
        t = c["tank"]
        tank = Tank(length=t["length_m"], width=t["width_m"], depth=t["depth_m"])
        if model == "linear-tld":
            return LinearTLD(
                tank,
                n_modes=c["n_modes"],
                damping_ratios=c.get("damping_ratio"),
                surface_factor=c["surface_factor"],
                amplitude_damping=c["amplitude_damping"],
            )
        if model == "shallow-water-tld":
            return ShallowWaterTLD(
                tank, n_cells=c["n_cells"], surface_factor=c["surface_factor"], substeps=c["substeps"]
            )
        return NSDTLD(tank, amplitude=c["amplitude_m"], mass_model=c["mass_model"])


def _python_unit(c: dict):
    """``model = "python"``: the builder's specimen unit, made with ``options`` as keyword arguments."""
    from stst.specimens import Specimen

    function = _builder(c["builder"], "specimen.builder")
    try:
        unit = function(**c["options"])
    except ParameterError:
        raise
    except Exception as err:
        raise ParameterError(
            "specimen.builder", "a builder that makes its specimen", Described(f"{type(err).__name__}: {err}")
        ) from err
    if not isinstance(unit, Specimen):
        raise ParameterError(
            "specimen.builder",
            "a function returning a stst.specimens.Specimen",
            Described(type(unit).__name__),
        )
    return unit


def _specimen(c: dict, seed: int):
    from stst.specimens import ForceMeasurementTable, Replicated, Scaled

    specimen = _unit(c)
    n = c["units_on_table"]
    if n > 1:
        specimen = Replicated(specimen, n)
    if c["measurement_table"]:
        noisy = c["accel_noise_std_m_s2"] > 0 or c["force_noise_std_n"] > 0
        specimen = ForceMeasurementTable(
            specimen,
            m_top=c["top_mass_kg"],
            shell_mass=n * c["unit_shell_mass_kg"],
            m_top_estimate=c["top_mass_estimate_kg"],
            subtract_shells=c["subtract_shells"],
            accel_noise_std=c["accel_noise_std_m_s2"],
            force_noise_std=c["force_noise_std_n"],
            rng=np.random.default_rng(seed) if noisy else None,
        )
    if c["force_scale"] != 1.0:
        specimen = Scaled(specimen, c["force_scale"])
    return specimen


def _table(c: dict, fs: float):
    from stst.envelope import TableLimits
    from stst.ideal_table import IdealTable
    from stst.table import PAPER_PLANT, PlantParameters, ShakingTable

    limits = c.get("limits")
    if limits is not None:
        with at_key("table.limits", {k: f"table.limits.{k}" for k in LIMIT_KEYS}):
            limits = TableLimits(**limits)
    if c["kind"] == "ideal":
        return IdealTable(fs, derivatives=c["derivatives"], limits=limits)
    options = {k: c[k] for k in TABLE_OPTIONS if k in c}
    options["limits"] = limits
    names = {k: f"table.{k}" for k in TABLE_OPTIONS}
    names.update(
        {"kv": "table.kv_mm_s_v", "omega0": "table.omega0_rad_s", "xi0": "table.xi0", "fs": "test.fs_hz"}
    )
    with at_key("table", names):
        if c["kind"] == "paper":
            plant = PAPER_PLANT
        else:
            plant = PlantParameters(c["kv_mm_s_v"], c["omega0_rad_s"], c["xi0"])
        return ShakingTable(plant, fs, **options)


def _controller(c: dict, table, fs: float):
    from stst.control import (
        PAPER_PID_GAINS,
        PAPER_PID_VFF_GAINS,
        TABLE1_GAINS,
        PIDGains,
        TVCGains,
        check_closed_loop_stability,
        make_controller,
    )

    gains = c["gains"]
    names = {k: f"controller.gains.{k}" for k in TVC_GAINS + PID_GAINS}
    names.update({"gains": "controller.gains", "fs": "test.fs_hz"})
    with at_key("controller", names):
        if gains == "table1":
            gains = TABLE1_GAINS
        elif gains == "paper-pid":
            gains = PAPER_PID_GAINS
        elif gains == "paper-pid-vff":
            gains = PAPER_PID_VFF_GAINS
        elif c["kind"] == "tvc":
            gains = TVCGains(**gains)
        else:
            gains = PIDGains(**gains)
        controller = make_controller(gains, fs)
    if not c["allow_unstable"]:
        try:
            check_closed_loop_stability(table, controller)
        except StabilityError as err:
            expected = err.expected.replace(
                "pass allow_unstable=True", "set controller.allow_unstable = true"
            )
            raise StabilityError("controller.gains", expected, err.given) from err
    return controller


def _motion(c: dict, test: dict):
    from stst.motions import integrate, load_motion

    names = {"dt": "motion.record_dt_s", "units": "motion.units", "pga": "motion.pga_m_s2"}
    with at_key("motion", names):
        if c.get("synthetic"):
            duration = test.get("duration_s", SYNTHETIC_DURATION_S)
            return _synthetic(test["seed"], c["pga_m_s2"], duration, c["record_dt_s"], c["baseline"])
        motion = load_motion(c["file"], units=c.get("units"), dt=c.get("record_dt_s"))
        if "pga_m_s2" in c:
            motion = motion.scaled_to_pga(c["pga_m_s2"])
        ground = integrate(motion, baseline=c["baseline"])
    return motion, ground


@functools.lru_cache(maxsize=16)
def _synthetic(seed, pga, duration, dt, baseline):
    """A seeded synthetic motion and its ground kinematics, made once for the runs that share them
    (a sweep builds thousands of tests on one motion; nothing mutates either)."""
    from stst.motions import integrate, synthetic_motion

    motion = synthetic_motion(seed=seed, pga=pga, duration=duration, dt=dt)
    return motion, integrate(motion, baseline=baseline)


def _payload(c: dict, mass: float, name: str, what: str) -> None:
    payload = (c.get("limits") or {}).get("payload_kg")
    if payload is not None and mass > payload:
        raise ParameterError(
            name,
            f"{what} of at most {payload:g} kg (table.limits.payload_kg)",
            Described(f"{mass:g} kg"),
        )


def _inside_envelope(c: dict, ground, duration: float | None, kind: str) -> None:
    """Refuse a ground motion whose peak the table's envelope cannot carry, before any run.

    The table carries the ground motion (an STT) or the interface's absolute motion, ground
    included (an STST), so a ground acceleration, velocity or displacement beyond the envelope
    would only trip the interlock during the run.
    """
    limits = c["table"].get("limits")
    if not limits:
        return
    end = ground.acceleration.size if duration is None else int(np.floor(duration / ground.dt + 1e-9)) + 1
    carried = "the ground motion" if kind == "stt" else "the interface's absolute motion, ground included"
    for name, signal, unit in (
        ("acceleration_m_s2", ground.acceleration, "m/s²"),
        ("velocity_m_s", ground.velocity, "m/s"),
        ("stroke_m", ground.displacement, "m"),
    ):
        limit = limits.get(name)
        peak = float(np.max(np.abs(signal[:end])))
        if limit is not None and peak > limit:
            quantity = {"stroke_m": "displacement", "velocity_m_s": "velocity"}.get(name, "acceleration")
            expected = (
                f"a ground motion the table can carry ({carried}): its peak {quantity} {peak:.3g} {unit} "
                f"is beyond table.limits.{name} = {limit:g} {unit}; scale it down (motion.pga_m_s2) or "
                "change the limit"
            )
            raise ParameterError("motion", expected, Described(f"a peak {quantity} of {peak:.3g} {unit}"))


def build(config: TestConfig) -> ConfiguredTest:
    """Build every object of a validated configuration (checks that need them run here).

    Parameters
    ----------
    config : TestConfig

    Returns
    -------
    ConfiguredTest
        Call its ``run(progress=None)``.

    Raises
    ------
    ParameterError
        Duration beyond the record, specimen heavier than the payload, a
        parameter the models refuse (under its dotted key).
    StabilityError
        Δt beyond the CDM limit (``test.dt_s``), unstable gains (``controller.gains``).

    Examples
    --------
    >>> from stst.config import config_from_dict
    >>> cfg = config_from_dict({"test": {"kind": "stt", "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"},
    ...     "specimen": {"model": "linear-tld", "units_on_table": 24},
    ...     "table": {"kind": "paper"}, "controller": {"kind": "tvc"}, "motion": {"synthetic": True}})
    >>> build(cfg).structure.n_dof
    13
    """
    if not isinstance(config, TestConfig):
        raise ParameterError("config", "a stst.config.TestConfig", Described(type(config).__name__))
    test, c = config["test"], config.data
    fs = test["fs_hz"]
    frame = _structure(c["structure"])
    motion, ground = _motion(c["motion"], test)
    duration = test.get("duration_s")
    if duration is not None and duration > motion.duration + 1e-9:
        raise ParameterError("test.duration_s", f"at most the record's {motion.duration:g} s", duration)
    _inside_envelope(c, ground, duration, test["kind"])
    table = _table(c["table"], fs)
    # an ideal table needs no controller: its [controller] is validated, recorded and unused
    controller = None if c["table"]["kind"] == "ideal" else _controller(c["controller"], table, fs)
    if test["kind"] == "stt":
        from stst.reference import structure_with_tld

        tld = _unit(c["specimen"])
        whole = structure_with_tld(frame, tld, c["specimen"]["units_on_table"])
        _payload(c["table"], whole.total_mass, "structure", "a whole structure (frame and tanks)")
        return ConfiguredTest(config, frame, whole, tld, table, controller, motion, ground, duration)
    from stst.hybrid import HybridTest

    specimen = _specimen(c["specimen"], test["seed"])
    _payload(c["table"], specimen.mass, "specimen", "a specimen")
    with at_key("test", {"dt": "test.dt_s", "profile": "test.profile", "lead_s": "test.lead_s"}):
        hybrid = HybridTest(
            frame,
            specimen,
            table,
            controller,
            dt=test["dt_s"],
            profile=test["profile"],
            latency_samples=test["latency_samples"],
            lead_s=test["lead_s"],
            integrator=test["integrator"],
            integrator_options=test["integrator_options"],
            compensation=test["compensation"],
            compensation_options=test["compensation_options"],
            allow_unstable=True,  # the loop was checked above, under its dotted key
        )
    return ConfiguredTest(config, frame, frame, specimen, table, controller, motion, ground, duration, hybrid)


def run_config(config: TestConfig, progress: Callable[[int, int], None] | None = None):
    """Build and run a configured test.

    Parameters
    ----------
    config : TestConfig
    progress : callable, optional
        Called as ``progress(done, total)`` while the test runs.

    Returns
    -------
    Result
        The signals of :meth:`HybridTest.run <stst.hybrid.HybridTest.run>`
        (stst) or :func:`~stst.reference.shaking_table_test` (stt). Its
        ``config`` is the full normalised configuration plus ``stst_version``,
        ``source`` (the TOML file, if any) and ``run`` (what the engine
        recorded); its ``summary`` holds the peak interface (roof) response and
        the table's tracking of its reference (target for stst, command for
        stt): amplitude deviation, correlation and normalised RMS error [%] of
        displacement and acceleration.

    Examples
    --------
    >>> from stst.config import config_from_dict
    >>> cfg = config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}})
    >>> round(run_config(cfg).summary["tracking_d_correlation_pct"], 6)
    100.0
    """
    return build(config).run(progress)
