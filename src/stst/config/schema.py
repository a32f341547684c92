"""The schema of a test description: its keys, their defaults, and the validation of each section.

:func:`~stst.config.config_from_dict` and :func:`~stst.config.load_config` run
this validation, then build the objects (:mod:`stst.config.build`).
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stst.errors import Described, ParameterError

TEST_KINDS = ("stst", "stt")
"""``test.kind``: the hybrid test, or the conventional shaking table test of the whole structure."""
STRUCTURE_PRESETS = ("paper-frame",)
STRUCTURE_KINDS = ("opensees",)
"""``structure.kind``: absent for a preset or a shear frame; ``"opensees"`` for an OpenSees model."""
OPENSEES_KEYS = ("kind", "builder", "interface_node", "dof", "nodes", "labels")
"""The keys of ``[structure]`` with ``kind = "opensees"`` (:class:`~stst.opensees_ns.OpenSeesSubstructure`)."""
DAMPING_KINDS = ("rayleigh", "modal", "none")
SPECIMEN_MODELS = ("linear-tld", "shallow-water-tld", "nsd-tld", "rigid-mass", "oscillator", "python")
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
    "python": ("builder", "options"),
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
                close = difflib.get_close_matches(name, allowed, n=1)
                given = f"an unknown key (did you mean {close[0]!r}?)" if close else "an unknown key"
                raise ParameterError(
                    self.key(name),
                    f"a key of {where}{context} (one of {_fmt(allowed)})",
                    Described(given),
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
def at_key(name: str, names: Mapping[str, str] | None = None) -> Iterator[None]:
    """Re-raise a ParameterError from the library under the dotted key of the configuration.

    Parameters
    ----------
    name : str
        The dotted key of the section or value being built (``"table"``,
        ``"test.dt_s"``).
    names : mapping of str to str, optional
        The dotted key for each parameter name the library may report
        (``{"kv": "table.kv_mm_s_v"}``). A name not in it is reported as
        ``name`` itself when it is the last part of ``name``, else as
        ``"name (parameter)"``.

    Yields
    ------
    None

    Raises
    ------
    ParameterError
        Of the same type as the one raised inside, under the configuration's
        key, chained to it.

    Examples
    --------
    >>> from stst.errors import ParameterError
    >>> with at_key("table", {"kv": "table.kv_mm_s_v"}):
    ...     raise ParameterError("kv", "a number > 0", -1.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: table.kv_mm_s_v: expected a number > 0, got -1.0
    >>> with at_key("table"):
    ...     raise ParameterError("xi0", "a number > 0", 0.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: table (xi0): expected a number > 0, got 0.0
    """
    try:
        yield
    except ParameterError as err:
        key = (names or {}).get(err.name)
        if key is None:
            key = name if err.name == name.rsplit(".", 1)[-1] else f"{name} ({err.name})"
        raise type(err)(key, err.expected, err.given) from err


# --------------------------------------------------------------------------- validation


def _compensation_keys(s: _Section, fs: float) -> None:
    """``test.compensation`` (a block of :data:`stst.hybrid.COMPENSATIONS`) and ``[test.compensation_options]``."""
    from stst.compensation import make_compensation
    from stst.hybrid import COMPENSATIONS

    name = s.choice("compensation", COMPENSATIONS)
    options = s.data.get("compensation_options")
    if name is None:
        if options is not None:
            raise ParameterError("test.compensation_options", "no options without test.compensation", options)
        s.out["compensation"] = s.out["compensation_options"] = None
        return
    if options is None:
        options = {}
    if not isinstance(options, Mapping):
        raise ParameterError("test.compensation_options", "a table ([test.compensation_options])", options)
    if s.out["lead_s"] > 0.0:
        raise ParameterError(
            "test.lead_s", "0 with test.compensation (both would lead the command)", s.out["lead_s"]
        )
    with at_key("test.compensation_options", {k: f"test.compensation_options.{k}" for k in options}):
        make_compensation(name, 1.0 / fs, **options)
    s.out["compensation_options"] = dict(options)


def _test_section(data: Any) -> dict:
    s = _Section(data, "test")
    kind = s.choice("kind", TEST_KINDS, "stst")
    hybrid_only = (
        "dt_s",
        "profile",
        "latency_samples",
        "lead_s",
        "integrator",
        "integrator_options",
        "compensation",
        "compensation_options",
    )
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
        from stst.integrators_rths import INTEGRATORS, check_integrator_options

        name = s.choice("integrator", INTEGRATORS, "cdm")
        options = s.data.get("integrator_options", {})
        if not isinstance(options, Mapping):
            raise ParameterError("test.integrator_options", "a table ([test.integrator_options])", options)
        with at_key("test.integrator_options", {"rho_inf": "test.integrator_options.rho_inf"}):
            s.out["integrator_options"] = check_integrator_options(name, options)
        _compensation_keys(s, fs)
        from stst.profiles import samples_per_step

        with at_key("test.dt_s", {"dt": "test.dt_s", "fs": "test.fs_hz"}):
            samples_per_step(s.out["dt_s"], fs)
    return s.out


def _builder_key(s: _Section, base: Path | None, allow_builder_path: bool) -> None:
    """A section's ``builder = "FILE.py:FUNCTION"``: the file exists and, unless allowed, lies in the config's folder.

    The builder is Python that runs when the configuration loads: code that must be trusted.
    """
    name = s.key("builder")
    what = "'FILE.py:FUNCTION', a Python file (relative to the TOML file's folder) and its builder function"
    text = s.string("builder", required=True, what=what)
    file, _, function = text.rpartition(":")
    if not file or not function.isidentifier():
        raise ParameterError(name, what, text)
    path, note = _resolve(file, base)
    if not path.is_file():
        raise ParameterError(name, f"{what} (no file {path}{note})", text)
    folder = Path.cwd() if base is None else base
    if not allow_builder_path and not path.resolve().is_relative_to(folder.resolve()):
        raise ParameterError(
            name,
            f"a Python file in the configuration's folder {folder} or below it (the builder is code that "
            "runs when the configuration loads; --allow-builder-path, or allow_builder_path=True, runs "
            "one from elsewhere)",
            Described(f"{text!r}, which is {path.resolve()}"),
        )
    s.out["builder"] = f"{path}:{function}"


def _opensees_section(s: _Section, base: Path | None, allow_builder_path: bool = False) -> dict:
    """``[structure]`` with ``kind = "opensees"``: the builder's file and function, the interface, the recorded nodes.

    The builder is Python that runs when the configuration loads: it must lie in the
    configuration's folder (or below it) unless ``allow_builder_path``.
    """
    s.choice("kind", STRUCTURE_KINDS)
    s.allow(OPENSEES_KEYS, " with kind = 'opensees'")
    _builder_key(s, base, allow_builder_path)
    if s.has("interface_node"):
        s.integer("interface_node")
    s.integer("dof", 1, low=1)
    nodes = s.data.get("nodes")
    if nodes is not None:
        if not isinstance(nodes, list) or not nodes:
            raise ParameterError("structure.nodes", "a non-empty array of node tags", nodes)
        for i, tag in enumerate(nodes):
            if isinstance(tag, bool) or not isinstance(tag, int) or tag < 0:
                raise ParameterError(f"structure.nodes[{i}]", "a node tag (an integer >= 0)", tag)
        s.out["nodes"] = list(nodes)
    labels = s.data.get("labels")
    if labels is not None:
        if not isinstance(labels, list) or not all(isinstance(x, str) and x for x in labels):
            raise ParameterError("structure.labels", "an array of non-empty strings (one per node)", labels)
        s.out["labels"] = list(labels)
    return s.out


def _structure_section(data: Any, base: Path | None = None, allow_builder_path: bool = False) -> dict:
    s = _Section(data, "structure")
    frame_keys = ("masses_kg", "stiffnesses_n_m", "damping", "damping_ratio", "interface_dof", "sparse")
    if s.has("kind"):
        return _opensees_section(s, base, allow_builder_path)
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
    s.boolean("sparse", False)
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


def _specimen_section(
    data: Any, kind: str, base: Path | None = None, allow_builder_path: bool = False
) -> dict:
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
    elif model == "python":
        _builder_key(s, base, allow_builder_path)
        options = s.data.get("options", {})
        if not isinstance(options, dict) or not all(isinstance(k, str) and k.isidentifier() for k in options):
            raise ParameterError("specimen.options", "a table of the builder's keyword arguments", options)
        s.out["options"] = dict(options)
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


PLAUSIBLE = {
    # what a shaking table's envelope can be, and the slip of units that gives a larger number
    "stroke_m": (2.0, "m", "a shaking table's stroke is of the order of ±0.05 to ±1 m", "millimetres", 1e-3),
    "stroke_limit_m": (
        2.0,
        "m",
        "a shaking table's stroke is of the order of ±0.05 to ±1 m",
        "millimetres",
        1e-3,
    ),
    "velocity_m_s": (5.0, "m/s", "a shaking table moves at most a few m/s", "mm/s", 1e-3),
    "velocity_limit_m_s": (5.0, "m/s", "a shaking table moves at most a few m/s", "mm/s", 1e-3),
    "acceleration_m_s2": (500.0, "m/s²", "a shaking table accelerates at most some 50 g", "mm/s²", 1e-3),
    "valve_v": (100.0, "V", "a servo-valve drive is of the order of ±10 V", "millivolts", 1e-3),
    "payload_kg": (1e7, "kg", "the largest tables carry some 1,000 t", "grams", 1e-3),
}
"""Largest plausible value of an envelope key, its unit, why, and the smaller unit it was likely typed in."""


def _plausible(s: _Section, name: str) -> None:
    """Refuse a value of ``name`` beyond :data:`PLAUSIBLE`, saying which unit it looks typed in."""
    value = s.out.get(name)
    if value is None or name not in PLAUSIBLE:
        return
    high, unit, why, typed, factor = PLAUSIBLE[name]
    if value > high:
        expected = (
            f"at most {high:g} {unit} ({why}; was it typed in {typed}? "
            f"{value:g} {typed} = {value * factor:g} {unit})"
        )
        raise ParameterError(s.key(name), expected, Described(f"{value:g} {unit}"))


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
        _plausible(s, name)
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
        _plausible(s, "velocity_limit_m_s")
        s.number("stroke_limit_m", what="[m]")
        _plausible(s, "stroke_limit_m")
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


def validate_config(data: Any, base: Path | None, allow_builder_path: bool = False) -> dict:
    """Validate every section of a parsed test description and fill in its defaults.

    Only the schema is checked here; :func:`~stst.config.config_from_dict`
    also builds the test once (:mod:`stst.config.build`).

    Parameters
    ----------
    data : mapping
        The parsed TOML: the sections ``test``, ``structure``, ``specimen``,
        ``table``, ``controller`` (optional) and ``motion``.
    base : pathlib.Path or None
        Folder that a relative ``motion.file`` or ``structure.builder``
        resolves against.
    allow_builder_path : bool, optional
        Allow a ``structure.builder`` outside ``base``.

    Returns
    -------
    dict
        The normalised sections, every default filled in (the data of a
        :class:`TestConfig`).

    Raises
    ------
    ParameterError
        For any missing section or bad key or value, naming its dotted key.

    Examples
    --------
    >>> out = validate_config({"test": {"kind": "stt"}, "structure": {"preset": "paper-frame"},
    ...     "specimen": {"model": "linear-tld", "units_on_table": 24},
    ...     "table": {"kind": "paper"}, "controller": {"kind": "tvc"}, "motion": {"synthetic": True}}, None)
    >>> out["controller"]["gains"], out["specimen"]["n_modes"]
    ('table1', 10)
    >>> validate_config({"test": {}}, None)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: test.dt_s: expected a number > 0 [s] (required), got nothing (the key is missing)
    """
    top = _Section(data, "")
    top.allow(SECTIONS, " (a section)")

    def section(name: str) -> Any:
        if name not in top.data:
            raise ParameterError(name, f"a [{name}] table", _MISSING)
        return top.data[name]

    test = _test_section(section("test"))
    kind = test["kind"]
    out = {"test": test, "structure": _structure_section(section("structure"), base, allow_builder_path)}
    if kind == "stt" and "kind" in out["structure"]:
        raise ParameterError(
            "structure.kind",
            "no kind for test.kind 'stt' (the whole structure joins the tanks to a preset's or shear "
            "frame's matrices)",
            out["structure"]["kind"],
        )
    out["specimen"] = _specimen_section(section("specimen"), kind, base, allow_builder_path)
    out["table"] = _table_section(section("table"), kind)
    controller = _controller_section(top.data.get("controller"), out["table"]["kind"])
    if controller is not None:
        out["controller"] = controller
    out["motion"] = _motion_section(section("motion"), base)
    return out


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
    >>> from stst.config import config_from_dict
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
