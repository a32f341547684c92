"""A TOML description of one test: schema, validation, and the objects it builds.

One file describes one test: a shaking table substructure test (``kind =
"stst"``, :class:`~stst.hybrid.HybridTest`) or a conventional shaking table
test of the whole structure (``kind = "stt"``,
:func:`~stst.reference.shaking_table_test`). :func:`load_config` parses and
validates the file *and* builds every object once, so every mistake is refused
before anything runs, with a :class:`~stst.errors.ParameterError` that names
the key by its dotted path, what was expected and what was given::

    table.kind: expected one of 'paper', 'ideal', 'custom', got 'papr'

Unknown keys are refused everywhere (the message lists the allowed ones), keys
that do not apply to the chosen variant too (``test.dt_s`` in an STT, a
``mass_kg`` for a TLD). Every dimensional key carries its unit in its name
(``dt_s``, ``fs_hz``, ``mass_kg`` …); the controller gains are in the paper's
laboratory units (V/mm, V/(mm/s), V/(mm/s²), Table 1), as in
:class:`~stst.control.TVCGains` and :class:`~stst.control.PIDGains`.

Schema (``docs/config.md`` lists every key with its type, unit and default)::

    [test]
    kind = "stst"            # "stst" (hybrid, default) or "stt" (whole structure on the table)
    dt_s = 0.00048828125     # integration step, stst only, a whole multiple of 1/fs, below the CDM limit
    fs_hz = 2048.0           # controller rate (default 2048)
    duration_s = 20.0        # optional: the record's length by default (30 s for a synthetic motion)
    seed = 0                 # synthetic motion and measurement noise (default 0)
    profile = "quadratic"    # stst only: "quadratic" (explicit targets), "cubic", "linear", "hold"
    latency_samples = 0      # stst only
    lead_s = 0.0             # stst only

    [structure]              # either a preset ...
    preset = "paper-frame"
    # ... or a shear frame: masses_kg = [...], stiffnesses_n_m = [...],
    # damping = "rayleigh" | "modal" | "none", damping_ratio = 0.02, interface_dof = n - 1

    [specimen]
    model = "linear-tld"     # "linear-tld", "shallow-water-tld", "nsd-tld", "rigid-mass", "oscillator"
    units_on_table = 4       # identical units on the table (Replicated); tanks of the structure in an STT
    force_scale = 6.0        # stst only: measured force multiplied before feedback (Scaled)
    measurement_table = true # stst only: wrap in ForceMeasurementTable (Eq. 19)
    # TLD models: [specimen.tank] length_m, width_m, depth_m (the paper's tank by default)
    # linear-tld: n_modes, damping_ratio, surface_factor, amplitude_damping
    # shallow-water-tld: n_cells, surface_factor, substeps
    # nsd-tld: amplitude_m, mass_model
    # rigid-mass: mass_kg; oscillator: mass_kg, stiffness_n_m, damping_n_s_m, attachment
    # measurement table: top_mass_kg, unit_shell_mass_kg, top_mass_estimate_kg,
    #   subtract_shells, accel_noise_std_m_s2, force_noise_std_n

    [table]
    kind = "paper"           # "paper" (calibrated plant), "ideal" (stst only), "custom"
    # custom: kv_mm_s_v, omega0_rad_s, xi0
    # paper / custom: valve_time_constant_s, delay_samples, command_limit_v,
    #   command_resolution_v, velocity_limit_m_s, stroke_limit_m, table_mass_kg
    # ideal: derivatives = "commanded" | "differenced"

    [table.limits]           # the interlock's envelope: the paper table's by default, none for the others
    enabled = true           # false: no interlock (the run goes on whatever the table does)
    stroke_m = 0.25          # each key overrides the preset: stroke_m, velocity_m_s, acceleration_m_s2,
    payload_kg = 10000.0     #   valve_v, payload_kg (a heavier specimen / whole structure is refused),
                             #   ramp_deceleration_m_s2, settle_s (the ramp to rest after a trip)

    [controller]             # required for a paper / custom table; validated but unused by an ideal one
    kind = "tvc"             # "tvc" or "pid"
    gains = "table1"         # "table1" (tvc), "paper-pid" / "paper-pid-vff" (pid), or an inline table
                             # {kdf, kvf, kaf, kdr, kvr, kar} / {kp, ki, kd, derivative_filter_s, kvff}
    allow_unstable = false   # skip the closed-loop stability check

    [motion]                 # either a record ...
    file = "$STST_MOTIONS/elcentro_1940_ns_peknold_dt002.AT2"  # env vars and ~ expanded;
                             # relative paths resolve against the TOML file's folder
    units = "g"              # "g" or "m/s2": optional for AT2 (header), required for text
    record_dt_s = 0.01       # one-column text only
    pga_m_s2 = 0.35          # optional scaling
    baseline = "polynomial"  # or "none" (see stst.motions.integrate)
    # ... or synthetic = true (seeded by test.seed; record_dt_s default 0.01, pga_m_s2 default 0.35)

Checks before a run: types, signs and choices of every key; Δt a whole
multiple of 1/fs (:func:`~stst.profiles.samples_per_step`) and below the CDM
limit 2/ω_max (:class:`~stst.errors.StabilityError` from
:class:`~stst.integrators.CentralDifference`, both numbers named); the record
file exists; the duration fits the record; the specimen (the whole structure in
an STT) is not heavier than ``table.limits.payload_kg``; the controller gains give a
stable sampled loop (:func:`~stst.control.check_closed_loop_stability`).

Examples
--------
>>> cfg = config_from_dict({
...     "test": {"dt_s": 1 / 256, "duration_s": 1.0},
...     "structure": {"preset": "paper-frame"},
...     "specimen": {"model": "rigid-mass", "mass_kg": 10.0},
...     "table": {"kind": "ideal"},
...     "motion": {"synthetic": True},
... })
>>> cfg["test"]["fs_hz"], cfg["table"]["kind"]
(2048.0, 'ideal')
>>> result = run_config(cfg)
>>> result["slow"].n_samples, result.config["stst_version"] == __import__("stst").__version__
(257, True)
>>> config_from_dict({"test": {"dt_s": 1 / 256}, "structure": {"preset": "paper-frame"},
...     "specimen": {"model": "rigid-mass", "mass_kg": 10.0},
...     "table": {"kind": "papr"}, "motion": {"synthetic": True}})
Traceback (most recent call last):
...
stst.errors.ParameterError: table.kind: expected one of 'paper', 'ideal', 'custom', got 'papr'
"""

from __future__ import annotations

import copy
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stst.errors import Described, ParameterError, StabilityError

__all__ = [
    "TEST_KINDS",
    "SPECIMEN_MODELS",
    "TABLE_KINDS",
    "CONTROLLER_KINDS",
    "TestConfig",
    "ConfiguredTest",
    "load_config",
    "config_from_dict",
    "build",
    "run_config",
]

TEST_KINDS = ("stst", "stt")
"""``test.kind``: the hybrid test, or the conventional shaking table test of the whole structure."""
STRUCTURE_PRESETS = ("paper-frame",)
DAMPING_KINDS = ("rayleigh", "modal", "none")
SPECIMEN_MODELS = ("linear-tld", "shallow-water-tld", "nsd-tld", "rigid-mass", "oscillator")
"""``specimen.model``."""
TABLE_KINDS = ("paper", "ideal", "custom")
"""``table.kind``."""
CONTROLLER_KINDS = ("tvc", "pid")
"""``controller.kind``."""
GAIN_PRESETS = {"tvc": ("table1",), "pid": ("paper-pid", "paper-pid-vff")}
TVC_GAINS = ("kdf", "kvf", "kaf", "kdr", "kvr", "kar")
PID_GAINS = ("kp", "ki", "kd", "derivative_filter_s", "kvff")
TABLE_OPTIONS = (
    "valve_time_constant_s",
    "delay_samples",
    "command_limit_v",
    "command_resolution_v",
    "velocity_limit_m_s",
    "stroke_limit_m",
    "table_mass_kg",
)
MEASUREMENT_OPTIONS = (
    "top_mass_kg",
    "unit_shell_mass_kg",
    "top_mass_estimate_kg",
    "subtract_shells",
    "accel_noise_std_m_s2",
    "force_noise_std_n",
)
TANK_KEYS = ("length_m", "width_m", "depth_m")
MODEL_KEYS = {
    "linear-tld": ("tank", "n_modes", "damping_ratio", "surface_factor", "amplitude_damping"),
    "shallow-water-tld": ("tank", "n_cells", "surface_factor", "substeps"),
    "nsd-tld": ("tank", "amplitude_m", "mass_model"),
    "rigid-mass": ("mass_kg",),
    "oscillator": ("mass_kg", "stiffness_n_m", "damping_n_s_m", "attachment"),
}
SECTIONS = ("test", "structure", "specimen", "table", "controller", "motion")
SYNTHETIC_DURATION_S = 30.0
"""Length of a synthetic motion when ``test.duration_s`` is not given [s]."""


# --------------------------------------------------------------------------- reading helpers

_MISSING = Described("nothing (the key is missing)")


def _fmt(options) -> str:
    return ", ".join(repr(o) for o in options)


class _Section:
    """One TOML table being read: typed getters that name the dotted key, and the unknown-key check."""

    def __init__(self, data: Any, path: str):
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ParameterError(path, "a table (a [section] or {key = value, ...})", data)
        self.data = {k: v for k, v in data.items() if v is not None}
        self.path = path
        self.out: dict[str, Any] = {}

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        return name in self.data

    def allow(self, allowed, context: str = "") -> None:
        allowed = tuple(allowed)
        for name in self.data:
            if name not in allowed:
                where = f"[{self.path}]" if self.path else "the top level"
                raise ParameterError(
                    self.key(name),
                    f"a key of {where}{context} (one of {_fmt(allowed)})",
                    Described("an unknown key"),
                )

    def refuse(self, name: str, reason: str) -> None:
        if name in self.data:
            raise ParameterError(self.key(name), f"no {name!r} {reason}", self.data[name])

    def _get(self, name: str, default: Any, required: str | None) -> Any:
        if name in self.data:
            return self.data[name]
        if required is not None:
            raise ParameterError(self.key(name), required, _MISSING)
        return default

    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        low: float | None = 0.0,
        strict: bool = True,
        high: float | None = None,
        required: bool = False,
        what: str = "",
    ) -> float | None:
        if low is not None and high is not None:
            expected = f"a number in {'(' if strict else '['}{low:g}, {high:g}]"
        elif low is not None:
            expected = f"a number {'>' if strict else '>='} {low:g}"
        else:
            expected = "a number" if high is None else f"a number <= {high:g}"
        expected += f" {what}" if what else ""
        value = self._get(name, default, expected + " (required)" if required else None)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ParameterError(self.key(name), expected, value)
        value = float(value)
        if low is not None and (value <= low if strict else value < low):
            raise ParameterError(self.key(name), expected, value)
        if high is not None and value > high:
            raise ParameterError(self.key(name), expected, value)
        self.out[name] = value
        return value

    def integer(self, name: str, default: int | None = None, *, low: int = 0, required: bool = False) -> int:
        expected = f"an integer >= {low}"
        value = self._get(name, default, expected + " (required)" if required else None)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ParameterError(self.key(name), expected, value)
        self.out[name] = int(value)
        return int(value)

    def boolean(self, name: str, default: bool = False) -> bool:
        value = self._get(name, default, None)
        if not isinstance(value, bool):
            raise ParameterError(self.key(name), "true or false", value)
        self.out[name] = value
        return value

    def choice(self, name: str, options, default: str | None = None, *, required: bool = False) -> str:
        options = tuple(options)
        value = self._get(name, default, f"one of {_fmt(options)} (required)" if required else None)
        if value is None:
            return None
        if value not in options:
            raise ParameterError(self.key(name), f"one of {_fmt(options)}", value)
        self.out[name] = value
        return value

    def string(self, name: str, *, required: bool = False, what: str = "a string") -> str | None:
        value = self._get(name, None, what + " (required)" if required else None)
        if value is None:
            return None
        if not isinstance(value, str) or not value:
            raise ParameterError(self.key(name), what, value)
        self.out[name] = value
        return value

    def array(self, name: str, *, required: bool = False, what: str) -> list[float] | None:
        value = self._get(name, None, what + " (required)" if required else None)
        if value is None:
            return None
        if not isinstance(value, list) or not value:
            raise ParameterError(self.key(name), what, value)
        for i, item in enumerate(value):
            if (
                isinstance(item, bool)
                or not isinstance(item, int | float)
                or not math.isfinite(item)
                or item <= 0
            ):
                raise ParameterError(f"{self.key(name)}[{i}]", "a number > 0", item)
        self.out[name] = [float(v) for v in value]
        return self.out[name]


@contextmanager
def _at(name: str, names: Mapping[str, str] | None = None) -> Iterator[None]:
    """Re-raise a ParameterError from the library under the dotted key of the configuration."""
    try:
        yield
    except ParameterError as err:
        key = (names or {}).get(err.name)
        if key is None:
            key = name if err.name == name.rsplit(".", 1)[-1] else f"{name} ({err.name})"
        raise type(err)(key, err.expected, err.given) from err


# --------------------------------------------------------------------------- validation


def _test_section(data: Any) -> dict:
    s = _Section(data, "test")
    kind = s.choice("kind", TEST_KINDS, "stst")
    hybrid_only = ("dt_s", "profile", "latency_samples", "lead_s")
    if kind == "stt":
        for name in hybrid_only:
            s.refuse(name, "for kind 'stt' (only the hybrid test, kind 'stst', integrates a substructure)")
    s.allow(("kind", "fs_hz", "duration_s", "seed") + (hybrid_only if kind == "stst" else ()))
    if kind == "stst":
        s.number("dt_s", required=True, what="[s]")
    fs = s.number("fs_hz", 2048.0, what="[Hz]")
    s.number("duration_s", what="[s]")
    s.integer("seed", 0)
    if kind == "stst":
        from stst.profiles import PROFILES

        s.choice("profile", PROFILES, "quadratic")
        s.integer("latency_samples", 0)
        s.number("lead_s", 0.0, strict=False, what="[s]")
        from stst.profiles import samples_per_step

        with _at("test.dt_s", {"dt": "test.dt_s", "fs": "test.fs_hz"}):
            samples_per_step(s.out["dt_s"], fs)
    return s.out


def _structure_section(data: Any) -> dict:
    s = _Section(data, "structure")
    frame_keys = ("masses_kg", "stiffnesses_n_m", "damping", "damping_ratio", "interface_dof")
    if s.has("preset"):
        s.allow(("preset",), " with a preset")
        s.choice("preset", STRUCTURE_PRESETS)
        return s.out
    s.allow(("preset",) + frame_keys)
    what = "a non-empty array of numbers > 0"
    masses = s.array("masses_kg", required=True, what=what + " [kg] (or preset = 'paper-frame')")
    stiff = s.array("stiffnesses_n_m", required=True, what=what + " [N/m]")
    if len(stiff) != len(masses):
        raise ParameterError(
            "structure.stiffnesses_n_m",
            f"{len(masses)} values (one per storey, like masses_kg)",
            Described(f"{len(stiff)} values"),
        )
    damping = s.choice("damping", DAMPING_KINDS, "rayleigh")
    if damping == "none":
        s.refuse("damping_ratio", "with damping = 'none'")
    else:
        s.number("damping_ratio", 0.02, strict=False)
    if damping == "rayleigh" and len(masses) < 2:
        raise ParameterError("structure.damping", "'modal' or 'none' for a single storey", damping)
    dof = s.integer("interface_dof", len(masses) - 1)
    if dof >= len(masses):
        raise ParameterError("structure.interface_dof", f"an integer in [0, {len(masses) - 1}]", dof)
    return s.out


def _tank_section(data: Any) -> dict:
    s = _Section(data, "specimen.tank")
    s.allow(TANK_KEYS)
    from stst.specimens import paper_tank

    tank = paper_tank()
    s.number("length_m", tank.length, what="[m]")
    s.number("width_m", tank.width, what="[m]")
    s.number("depth_m", tank.depth, what="[m]")
    return s.out


def _specimen_section(data: Any, kind: str) -> dict:
    s = _Section(data, "specimen")
    model = s.choice("model", SPECIMEN_MODELS, required=True)
    common = ("model", "units_on_table")
    wrap = ("force_scale", "measurement_table")
    measured = s.data.get("measurement_table") is True
    if kind == "stt":
        if model != "linear-tld":
            raise ParameterError(
                "specimen.model",
                "'linear-tld' for kind 'stt' (only linear TLDs join the whole structure, "
                "stst.reference.structure_with_tld)",
                model,
            )
        for name in wrap + MEASUREMENT_OPTIONS:
            s.refuse(name, "for kind 'stt' (the whole structure stands on the table)")
    allowed = common + MODEL_KEYS[model]
    if kind == "stst":
        allowed += wrap + (MEASUREMENT_OPTIONS if measured else ())
    s.allow(allowed, f" for model {model!r}" + (" with measurement_table = true" if measured else ""))
    s.integer("units_on_table", 1, low=1)
    if "tank" in MODEL_KEYS[model]:
        s.out["tank"] = _tank_section(s.data.get("tank"))
    if model == "linear-tld":
        s.integer("n_modes", 10, low=1)
        s.number("damping_ratio", strict=False)
        s.number("surface_factor", 1.0)
        s.number("amplitude_damping", 0.0, strict=False)
    elif model == "shallow-water-tld":
        s.integer("n_cells", 40, low=4)
        s.number("surface_factor", 1.0)
        s.integer("substeps", 1, low=1)
    elif model == "nsd-tld":
        s.number("amplitude_m", required=True, what="[m]")
        s.choice("mass_model", ("water", "first-mode"), "water")
    else:
        s.number("mass_kg", required=True, what="[kg]")
        if model == "oscillator":
            s.number("stiffness_n_m", required=True, what="[N/m]")
            s.number("damping_n_s_m", 0.0, strict=False, what="[N s/m]")
            s.choice("attachment", ("table", "ground"), "table")
    if kind == "stst":
        s.number("force_scale", 1.0)
        if s.boolean("measurement_table", False):
            from stst.specimens import PAPER_SHELL_MASS, PAPER_TOP_MASS

            top = s.number("top_mass_kg", PAPER_TOP_MASS, strict=False, what="[kg]")
            s.number("unit_shell_mass_kg", PAPER_SHELL_MASS, strict=False, what="[kg]")
            s.number("top_mass_estimate_kg", top, strict=False, what="[kg]")
            s.boolean("subtract_shells", False)
            s.number("accel_noise_std_m_s2", 0.0, strict=False, what="[m/s2]")
            s.number("force_noise_std_n", 0.0, strict=False, what="[N]")
    return s.out


LIMIT_KEYS = (
    "stroke_m",
    "velocity_m_s",
    "acceleration_m_s2",
    "valve_v",
    "payload_kg",
    "ramp_deceleration_m_s2",
    "settle_s",
)
"""``[table.limits]``: the envelope (:class:`~stst.envelope.TableLimits`), plus ``enabled``."""


def _limits_section(data: Any, table_kind: str) -> dict | None:
    s = _Section(data, "table.limits")
    s.allow(("enabled",) + LIMIT_KEYS)
    if not s.boolean("enabled", True):
        for name in LIMIT_KEYS:
            s.refuse(name, "with enabled = false")
        return None
    if table_kind == "paper":  # the preset's envelope, key by key overridable
        from stst.envelope import PAPER_TABLE_LIMITS

        defaults = PAPER_TABLE_LIMITS.to_dict()
    else:
        defaults = {"ramp_deceleration_m_s2": 2.0, "settle_s": 0.25}
    units = ("[m]", "[m/s]", "[m/s2]", "[V]", "[kg]", "[m/s2]", "[s]")
    for name, what in zip(LIMIT_KEYS, units, strict=True):
        s.number(name, defaults.get(name), strict=name != "settle_s", what=what)
    s.out.pop("enabled")
    return s.out


def _table_section(data: Any, kind: str) -> dict:
    s = _Section(data, "table")
    table_kind = s.choice("kind", TABLE_KINDS, required=True)
    if kind == "stt" and table_kind == "ideal":
        raise ParameterError(
            "table.kind", "'paper' or 'custom' for kind 'stt' (an STT needs a servo table)", table_kind
        )
    if table_kind == "ideal":
        s.allow(("kind", "limits", "derivatives"), " for kind 'ideal'")
        s.choice("derivatives", ("commanded", "differenced"), "commanded")
    else:
        plant = ("kv_mm_s_v", "omega0_rad_s", "xi0") if table_kind == "custom" else ()
        s.allow(("kind", "limits") + plant + TABLE_OPTIONS, f" for kind {table_kind!r}")
        if table_kind == "custom":
            s.number("kv_mm_s_v", required=True, what="[(mm/s)/V]")
            s.number("omega0_rad_s", required=True, what="[rad/s]")
            s.number("xi0", required=True, high=1.0)
        s.number("valve_time_constant_s", 0.0, strict=False, what="[s]")
        s.integer("delay_samples", 0)
        s.number("command_limit_v", what="[V]")
        s.number("command_resolution_v", 0.0, strict=False, what="[V]")
        s.number("velocity_limit_m_s", what="[m/s]")
        s.number("stroke_limit_m", what="[m]")
        s.number("table_mass_kg", what="[kg]")
    if table_kind == "paper" or s.has("limits"):
        s.out["limits"] = _limits_section(s.data.get("limits"), table_kind)
    return s.out


def _controller_section(data: Any, table_kind: str) -> dict | None:
    if data is None:
        if table_kind != "ideal":
            raise ParameterError(
                "controller", f"a [controller] table for table.kind = {table_kind!r}", _MISSING
            )
        return None
    s = _Section(data, "controller")
    s.allow(("kind", "gains", "allow_unstable"))
    kind = s.choice("kind", CONTROLLER_KINDS, required=True)
    gains = s.data.get("gains", GAIN_PRESETS[kind][0])
    names = TVC_GAINS if kind == "tvc" else PID_GAINS
    if isinstance(gains, str):
        if gains not in GAIN_PRESETS[kind]:
            raise ParameterError(
                "controller.gains",
                f"one of {_fmt(GAIN_PRESETS[kind])} or an inline table of {_fmt(names)} for kind {kind!r}",
                gains,
            )
        s.out["gains"] = gains
    else:
        g = _Section(gains, "controller.gains")
        g.allow(names, f" for kind {kind!r}")
        if kind == "tvc":
            for name in TVC_GAINS:
                g.number(name, required=True, low=None, what="(Table 1 units: V/mm, V/(mm/s), V/(mm/s2))")
        else:
            g.number("kp", required=True, what="[V/mm]")
            g.number("ki", 0.0, strict=False, what="[V/(mm s)]")
            g.number("kd", 0.0, strict=False, what="[V s/mm]")
            g.number("derivative_filter_s", 0.002, strict=False, what="[s]")
            g.number("kvff", 0.0, strict=False, what="[V/(mm/s)]")
        s.out["gains"] = g.out
    s.boolean("allow_unstable", False)
    return s.out


def _resolve(text: str, base: Path | None) -> tuple[Path, str]:
    # A path written relative in the file resolves against the file's folder; one that starts
    # with an environment variable resolves as the variable says (relative to the current folder).
    expanded = os.path.expanduser(os.path.expandvars(text))
    path = Path(expanded)
    if not path.is_absolute() and base is not None and not text.startswith("$"):
        path = base / path
    unset = [
        name for name in re.findall(r"\$\{?([A-Za-z_][A-Za-z0-9_]*)\}?", expanded) if name not in os.environ
    ]
    note = f"; {', '.join(unset)} not set" if unset else ""
    return path.resolve(), note


def _motion_section(data: Any, base: Path | None) -> dict:
    s = _Section(data, "motion")
    synthetic = s.data.get("synthetic", False)
    if synthetic is True:
        s.allow(("synthetic", "record_dt_s", "pga_m_s2", "baseline"), " for synthetic = true")
        s.boolean("synthetic")
        s.number("record_dt_s", 0.01, what="[s]")
        s.number("pga_m_s2", 0.35, what="[m/s2]")
    else:
        s.allow(("file", "synthetic", "units", "record_dt_s", "pga_m_s2", "baseline"))
        if s.has("synthetic"):
            s.boolean("synthetic")
        text = s.string("file", required=True, what="a record file path (or synthetic = true)")
        path, note = _resolve(text, base)
        if not path.is_file():
            raise ParameterError("motion.file", f"an existing record file (looked for {path}{note})", text)
        s.out["file"] = str(path)
        s.choice("units", ("g", "m/s2"))
        s.number("record_dt_s", what="[s]")
        s.number("pga_m_s2", what="[m/s2]")
    s.choice("baseline", ("polynomial", "none"), "polynomial")
    return s.out


def _validate(data: Any, base: Path | None) -> dict:
    top = _Section(data, "")
    top.allow(SECTIONS, " (a section)")

    def section(name: str) -> Any:
        if name not in top.data:
            raise ParameterError(name, f"a [{name}] table", _MISSING)
        return top.data[name]

    test = _test_section(section("test"))
    kind = test["kind"]
    out = {"test": test, "structure": _structure_section(section("structure"))}
    out["specimen"] = _specimen_section(section("specimen"), kind)
    out["table"] = _table_section(section("table"), kind)
    controller = _controller_section(top.data.get("controller"), out["table"]["kind"])
    if controller is not None:
        out["controller"] = controller
    out["motion"] = _motion_section(section("motion"), base)
    return out


# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class TestConfig:
    """A validated, normalised test description (every default filled in).

    Build one with :func:`load_config` or :func:`config_from_dict`; index it
    like the dict (``cfg["test"]["dt_s"]``).

    Parameters
    ----------
    data : dict
        The normalised sections ``test``, ``structure``, ``specimen``,
        ``table``, ``controller`` (absent for an ideal table without one) and
        ``motion`` (with the record's resolved absolute path).
    source : str, optional
        The TOML file it was read from.

    Examples
    --------
    >>> cfg = config_from_dict({"test": {"kind": "stt"}, "structure": {"preset": "paper-frame"},
    ...     "specimen": {"model": "linear-tld", "units_on_table": 24},
    ...     "table": {"kind": "paper"}, "controller": {"kind": "tvc"}, "motion": {"synthetic": True}})
    >>> cfg["controller"]["gains"], cfg.to_dict()["specimen"]["n_modes"]
    ('table1', 10)
    """

    __test__ = False  # not a pytest test class

    data: dict[str, Any]
    source: str | None = field(default=None)

    def __getitem__(self, key: str) -> Any:
        return self.data[key]

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the normalised configuration (JSON-serialisable, loadable again)."""
        return copy.deepcopy(self.data)


def config_from_dict(data: Mapping[str, Any], base: str | Path | None = None) -> TestConfig:
    """Validate a configuration given as a dict (the parsed TOML) and check that it builds.

    Parameters
    ----------
    data : mapping
        Sections as in the module docstring.
    base : str or pathlib.Path, optional
        Folder that a relative ``motion.file`` resolves against (the current
        directory by default).

    Returns
    -------
    TestConfig

    Raises
    ------
    ParameterError
        For any bad key or value, naming its dotted key (``StabilityError`` for
        a Δt beyond the CDM limit or unstable gains).

    Examples
    --------
    >>> config_from_dict({"test": {"dt_s": "0.01"}})
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: test.dt_s: expected a number > 0 [s], got '0.01'
    """
    base = Path.cwd() if base is None else Path(base)
    config = TestConfig(_validate(data, base))
    build(config)
    return config


def load_config(path: str | Path) -> TestConfig:
    """Read, validate and check a TOML test description; nothing runs.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file. A relative ``motion.file`` resolves against its folder.

    Returns
    -------
    TestConfig

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ParameterError
        For invalid TOML or any bad key or value (see :func:`config_from_dict`).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "t.toml").write_text('''
    ... [test]
    ... dt_s = 0.00390625
    ... duration_s = 1.0
    ... [structure]
    ... preset = "paper-frame"
    ... [specimen]
    ... model = "rigid-mass"
    ... mass_kg = 10.0
    ... [table]
    ... kind = "ideal"
    ... [motion]
    ... synthetic = true
    ... ''')
    >>> load_config(folder / "t.toml")["test"]["profile"]
    'quadratic'
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"configuration file not found: {path}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(str(path), "a valid TOML file", Described(str(err))) from None
    config = config_from_dict(data, base=path.resolve().parent)
    return TestConfig(config.data, source=str(path.resolve()))


# --------------------------------------------------------------------------- building


@dataclass
class ConfiguredTest:
    """Every object of one configured test, ready to run.

    Attributes
    ----------
    config : TestConfig
    frame : Structure
        The frame of ``[structure]``.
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

    def run(self, progress: Callable[[int, int], None] | None = None):
        """Run the test; return the :class:`~stst.results.Result` (see :func:`run_config`)."""
        from stst import __version__

        if self.hybrid is not None:
            result = self.hybrid.run(self.ground, duration=self.duration, progress=progress)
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
        result.summary = _summary(self, result)
        return result


def _structure(c: dict):
    from stst.structure import Structure, modal_damping, paper_frame, rayleigh_damping, shear_frame

    if c.get("preset") == "paper-frame":
        return paper_frame()
    with _at("structure", {"masses": "structure.masses_kg", "stiffnesses": "structure.stiffnesses_n_m"}):
        frame = shear_frame(c["masses_kg"], c["stiffnesses_n_m"], interface_dof=c["interface_dof"])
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
    with _at("specimen", names):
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
        with _at("table.limits", {k: f"table.limits.{k}" for k in LIMIT_KEYS}):
            limits = TableLimits(**limits)
    if c["kind"] == "ideal":
        return IdealTable(fs, derivatives=c["derivatives"], limits=limits)
    options = {k: c[k] for k in TABLE_OPTIONS if k in c}
    options["limits"] = limits
    names = {k: f"table.{k}" for k in TABLE_OPTIONS}
    names.update(
        {"kv": "table.kv_mm_s_v", "omega0": "table.omega0_rad_s", "xi0": "table.xi0", "fs": "test.fs_hz"}
    )
    with _at("table", names):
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
    with _at("controller", names):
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
    from stst.motions import integrate, load_motion, synthetic_motion

    names = {"dt": "motion.record_dt_s", "units": "motion.units", "pga": "motion.pga_m_s2"}
    with _at("motion", names):
        if c.get("synthetic"):
            motion = synthetic_motion(
                seed=test["seed"],
                pga=c["pga_m_s2"],
                duration=test.get("duration_s", SYNTHETIC_DURATION_S),
                dt=c["record_dt_s"],
            )
        else:
            motion = load_motion(c["file"], units=c.get("units"), dt=c.get("record_dt_s"))
            if "pga_m_s2" in c:
                motion = motion.scaled_to_pga(c["pga_m_s2"])
        ground = integrate(motion, baseline=c["baseline"])
    return motion, ground


def _payload(c: dict, mass: float, name: str, what: str) -> None:
    payload = (c.get("limits") or {}).get("payload_kg")
    if payload is not None and mass > payload:
        raise ParameterError(
            name,
            f"{what} of at most {payload:g} kg (table.limits.payload_kg)",
            Described(f"{mass:g} kg"),
        )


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
    with _at("test", {"dt": "test.dt_s", "profile": "test.profile", "lead_s": "test.lead_s"}):
        hybrid = HybridTest(
            frame,
            specimen,
            table,
            controller,
            dt=test["dt_s"],
            profile=test["profile"],
            latency_samples=test["latency_samples"],
            lead_s=test["lead_s"],
            allow_unstable=True,  # the loop was checked above, under its dotted key
        )
    return ConfiguredTest(config, frame, frame, specimen, table, controller, motion, ground, duration, hybrid)


def _summary(test: ConfiguredTest, result) -> dict[str, Any]:
    from stst.metrics import amplitude_deviation, correlation, normalised_rms_error

    label = test.frame.labels[test.frame.interface_dof].replace(" ", "_")
    hybrid = test.hybrid is not None
    slow = result["slow"] if hybrid else result["fast"]
    fast = result["fast"]
    ref = "target" if hybrid else "command"
    summary: dict[str, Any] = {
        "kind": test.config["test"]["kind"],
        "duration_s": result.config["run"]["duration_s"],
        "interface": label,
        "peak_interface_d_m": float(np.max(np.abs(slow[f"d_{label}"]))),
        "peak_interface_abs_a_m_s2": float(np.max(np.abs(slow[f"abs_a_{label}"]))),
        "peak_table_a_m_s2": float(np.max(np.abs(fast["table_a"]))),
        "motion_pga_m_s2": test.motion.pga,
        **result.summary,  # status, abort, peak_table_displacement_m from the loop
    }
    ok = result.summary["status"] == "ok"
    for short, channel in (("d", "d"), ("a", "a")):
        r, y = fast[f"{ref}_{channel}"], fast[f"table_{channel}"]
        try:
            if not ok:  # an aborted or diverged test has no tracking to quote
                raise ParameterError("status", "ok", result.summary["status"])
            summary[f"tracking_{short}_amplitude_deviation_pct"] = amplitude_deviation(r, y)
            summary[f"tracking_{short}_correlation_pct"] = correlation(r, y)
            summary[f"tracking_{short}_nrmse_pct"] = normalised_rms_error(r, y)
        except ParameterError:  # not ok, or a reference that is identically zero: no tracking to measure
            summary[f"tracking_{short}_amplitude_deviation_pct"] = None
            summary[f"tracking_{short}_correlation_pct"] = None
            summary[f"tracking_{short}_nrmse_pct"] = None
    return summary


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
    >>> cfg = config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal"}, "motion": {"synthetic": True}})
    >>> round(run_config(cfg).summary["tracking_d_correlation_pct"], 6)
    100.0
    """
    return build(config).run(progress)
