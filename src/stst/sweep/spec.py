"""Reading a sweep file and deriving each run's parameters from ``(seed, k)``.

A sweep file is a TOML file with a ``[sweep]`` table, a base test (``base =
"test.toml"``, a ``stst run`` file, relative to the sweep file; or an inline
``[base]`` table with the sections of one) and a ``[parameters]`` table whose
keys are dotted configuration paths (``docs/config.md``) and whose values say
how each is varied::

    [sweep]
    base = "paper_stst_tvc.toml"
    runs = 1000            # required with distributions; the grid size by default
    seed = 0
    sampling = "random"    # how distributions are sampled: "random", "lhs", "sobol", "saltelli"
    crossed = false        # true: every grid point takes the same samples
    simulate = true        # false: build each test and compute its spectral radius only
    batch_size = 100       # runs per Dask task

    [parameters]
    "controller.gains.kvf" = { uniform = { low = -0.03, high = -0.01 } }
    "controller.gains.kaf" = { normal = { mean = 6e-5, std = 1e-5 } }
    "specimen.damping_ratio" = { lognormal = { median = 0.01, sigma = 0.5 } }
    "test.profile" = { list = ["quadratic", "cubic"] }
    "specimen.units_on_table" = { grid = { start = 2, stop = 6, num = 3 } }

Grid and list parameters form a full factorial design of ``G`` points (the
first parameter varies slowest); run ``k`` takes point ``k mod G`` and sample
``s = k`` of the distributions (``s = k // G`` with ``crossed = true``, so
that every grid point takes the same ``runs / G`` samples). A sample is a
point ``u`` of the unit cube mapped through each distribution's inverse CDF:
``"random"`` draws sample ``s``'s ``u`` from ``numpy.random.default_rng([seed,
s])`` and ``"sobol"`` takes point ``s`` of the scrambled Sobol' sequence seeded
by ``seed``, so both depend on ``(seed, s)`` only; ``"lhs"`` takes row ``s`` of
the Latin hypercube of all the samples seeded by ``seed``, which depends on
``runs`` as well (a Latin hypercube is a property of the whole design).
``"saltelli"`` is the design of Sobol' indices (:mod:`stst.sweep.sobol`) for
``D`` distributions: sample ``s`` is row ``s mod (2D + 2)`` of block ``s //
(2D + 2)``, which holds ``A``, ``AB_1 … AB_D``, ``BA_1 … BA_D`` and ``B``
from point ``s // (2D + 2)`` of the scrambled Sobol' sequence of dimension
``2D`` (``A``: its first ``D`` coordinates, ``B``: the others, ``AB_i``: ``A``
with coordinate ``i`` of ``B``), the layout of SALib's ``sobol.sample``; the
samples are then ``N·(2D + 2)`` for ``N`` base points.

An optional ``[report]`` table says what ``stst sweep --report`` draws
(``map``: two parameters, ``metric``, ``sobol``) and an optional
``[question]`` asks a design question (:mod:`stst.sweep.question`)::

    [report]
    map = ["test.lead_s", "table.xi0"]
    metric = "tracking_d_nrmse_pct"
    sobol = false

    [question]
    kind = "largest_stable"   # or "smallest_stable"
    parameter = "test.lead_s" # a grid or list parameter
    probability = 0.95

Examples
--------
>>> spec = sweep_from_dict({
...     "sweep": {"runs": 4, "seed": 1},
...     "base": {"test": {"dt_s": 1 / 256, "duration_s": 0.5}, "structure": {"preset": "paper-frame"},
...              "specimen": {"model": "rigid-mass", "mass_kg": 5.0}, "table": {"kind": "ideal"},
...              "motion": {"synthetic": True}},
...     "parameters": {"specimen.mass_kg": {"list": [5.0, 10.0]},
...                    "motion.pga_m_s2": {"uniform": {"low": 0.2, "high": 0.4}}},
... })
>>> [spec.run_parameters(k)["specimen.mass_kg"] for k in range(4)]
[5.0, 10.0, 5.0, 10.0]
>>> spec.run_parameters(3) == spec.run_parameters(3)
True
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from stst.errors import Described, ParameterError, check_integer

__all__ = [
    "METRICS",
    "OUTCOMES",
    "SAMPLINGS",
    "QUESTION_KINDS",
    "Parameter",
    "ReportOptions",
    "Question",
    "SweepSpec",
    "load_sweep",
    "sweep_from_dict",
    "apply_parameters",
]

OUTCOMES = ("ok", "aborted", "diverged", "refused", "failed", "built")
"""How a run of a sweep ends (its ``status``): run to the end, stopped by the interlock, diverged,
its values refused by the configuration or the closed-loop check (a ``ParameterError``), another
error, or built and not simulated (``sweep.simulate = false``)."""

METRICS = (
    "duration_s",
    "motion_pga_m_s2",
    "peak_interface_d_m",
    "peak_interface_abs_a_m_s2",
    "peak_table_displacement_m",
    "peak_table_a_m_s2",
    "tracking_d_amplitude_deviation_pct",
    "tracking_d_correlation_pct",
    "tracking_d_nrmse_pct",
    "tracking_a_amplitude_deviation_pct",
    "tracking_a_correlation_pct",
    "tracking_a_nrmse_pct",
)
"""The numbers of ``Result.summary`` (``stst run --json``) kept in each run's row."""

SAMPLINGS = ("random", "lhs", "sobol", "saltelli")
"""``sweep.sampling``: how the distributions are sampled."""

QUESTION_KINDS = ("largest_stable", "smallest_stable")
"""``question.kind``: the largest or the smallest candidate value stable with the given probability."""

_DISCRETE = ("grid", "list")
_DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}
_SWEEP_KEYS = ("base", "runs", "seed", "sampling", "crossed", "simulate", "batch_size")
_DERIVED = ("spectral_radius", "growth_rate_per_s")
_DEFAULT_BATCH = 100
_PRESET_GAINS = {
    "table1": "TABLE1_GAINS",
    "paper-pid": "PAPER_PID_GAINS",
    "paper-pid-vff": "PAPER_PID_VFF_GAINS",
}


def _number(key: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParameterError(key, "a finite number" + (" > 0" if positive else ""), value)
    if positive and value <= 0:
        raise ParameterError(key, "a finite number > 0", value)
    return float(value)


def _table(key: str, value: Any, allowed: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise ParameterError(key, f"a table of {', '.join(map(repr, allowed))}", value)
    for name in value:
        if name not in allowed:
            raise ParameterError(
                f"{key}.{name}", f"one of {', '.join(map(repr, allowed))}", Described("an unknown key")
            )
    return value


@dataclass(frozen=True)
class Parameter:
    """One varied configuration key.

    Attributes
    ----------
    path : str
        Dotted configuration path (``"controller.gains.kvf"``).
    kind : str
        ``"grid"``, ``"list"``, ``"uniform"``, ``"normal"`` or ``"lognormal"``.
    values : tuple
        The values of a grid or a list (empty for a distribution).
    args : tuple of float
        A distribution's two numbers (low, high / mean, std / median, sigma).

    Examples
    --------
    >>> Parameter("x", "uniform", (), (1.0, 3.0)).transform(np.array([0.0, 0.5]))
    array([1., 2.])
    """

    path: str
    kind: str
    values: tuple = ()
    args: tuple[float, ...] = ()

    @property
    def discrete(self) -> bool:
        """Whether it is a grid or a list (a factor of the full factorial design)."""
        return self.kind in _DISCRETE

    def transform(self, u: np.ndarray) -> np.ndarray:
        """Map unit-cube samples ``u`` through the distribution's inverse CDF."""
        from scipy.stats import norm

        a, b = self.args
        if self.kind == "uniform":
            return a + (b - a) * u
        if self.kind == "normal":
            return norm.ppf(u, loc=a, scale=b)
        return a * np.exp(b * norm.ppf(u))

    @property
    def arrow_type(self) -> str:
        """``"float64"``, ``"int64"``, ``"bool"`` or ``"string"``: the column type of its values."""
        if not self.discrete or all(isinstance(v, float) for v in self.values):
            return "float64"
        for name, kinds in (("bool", bool), ("int64", int), ("string", str)):
            if all(type(v) is kinds for v in self.values):
                return name
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values):
            return "float64"
        raise ParameterError(
            f"parameters.{self.path}.list", "values of one type (numbers, booleans or strings)", self.values
        )

    @property
    def numeric(self) -> bool:
        """Whether its values are numbers (a distribution, a grid, a list of numbers)."""
        return self.arrow_type in ("float64", "int64")


@dataclass(frozen=True)
class ReportOptions:
    """The ``[report]`` table: what ``stst sweep --report`` draws (:mod:`stst.sweep.report`).

    Attributes
    ----------
    map : tuple of str or None
        The two parameters of the stability and accuracy maps (x, y); None:
        the sweep's first two numeric parameters, or no maps if it has fewer.
    metric : str
        The accuracy metric (a column of the table, or ``"growth_rate_per_s"``)
        of the accuracy map and of the Sobol' indices.
    sobol : bool
        Whether the report gives Sobol' indices (``sampling = "saltelli"``).

    Examples
    --------
    >>> ReportOptions().metric
    'tracking_d_nrmse_pct'
    """

    map: tuple[str, str] | None = None
    metric: str = "tracking_d_nrmse_pct"
    sobol: bool = False


@dataclass(frozen=True)
class Question:
    """The ``[question]`` table: a design question answered from the spectral radii of the runs.

    Attributes
    ----------
    kind : str
        One of :data:`QUESTION_KINDS`.
    parameter : str
        The grid or list parameter whose candidate values are compared.
    probability : float
        The fraction of a candidate's runs that must be stable (ρ < 1).

    Examples
    --------
    >>> Question("largest_stable", "test.lead_s").probability
    0.95
    """

    kind: str
    parameter: str
    probability: float = 0.95


def _parameter(path: str, value: Any) -> Parameter:
    key = f"parameters.{path}"
    kinds = (*_DISCRETE, *_DISTRIBUTIONS)
    value = _table(key, value, kinds)
    if len(value) != 1:
        raise ParameterError(key, f"a table with exactly one of {', '.join(map(repr, kinds))}", value)
    ((kind, body),) = value.items()
    key = f"{key}.{kind}"
    if kind == "list":
        if not isinstance(body, list) or not body or any(isinstance(v, list | dict) for v in body):
            raise ParameterError(key, "a non-empty array of numbers, booleans or strings", body)
        p = Parameter(path, "list", tuple(body))
        p.arrow_type  # noqa: B018  (refuses mixed types now, not in the middle of the sweep)
        return p
    if kind == "grid":
        body = _table(key, body, ("start", "stop", "num", "log"))
        for name in ("start", "stop", "num"):
            if name not in body:
                raise ParameterError(f"{key}.{name}", "a value (start, stop and num are required)", None)
        start, stop = _number(f"{key}.start", body["start"]), _number(f"{key}.stop", body["stop"])
        num = check_integer(f"{key}.num", body["num"], 1)
        log = body.get("log", False)
        if not isinstance(log, bool):
            raise ParameterError(f"{key}.log", "true or false", log)
        if log:
            _number(f"{key}.start", start, positive=True)
            _number(f"{key}.stop", stop, positive=True)
            points = np.geomspace(start, stop, num)
        else:
            points = np.linspace(start, stop, num)
        return Parameter(path, "grid", tuple(float(v) for v in points))
    names = _DISTRIBUTIONS[kind]
    body = _table(key, body, names)
    for name in names:
        if name not in body:
            raise ParameterError(f"{key}.{name}", f"a number ({' and '.join(names)} are required)", None)
    a = _number(f"{key}.{names[0]}", body[names[0]], positive=kind == "lognormal")
    b = _number(f"{key}.{names[1]}", body[names[1]], positive=kind != "uniform")
    if kind == "uniform" and not b > a:
        raise ParameterError(f"{key}.high", f"a number > low = {a:g}", b)
    return Parameter(path, kind, (), (a, b))


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base test, the parameters and how they are sampled.

    Build one with :func:`load_sweep` or :func:`sweep_from_dict`.

    Attributes
    ----------
    base : dict
        The base test as parsed TOML (not yet validated per run).
    base_dir : str
        Folder a relative ``motion.file`` of the base resolves against.
    parameters : tuple of Parameter
    runs : int
    seed : int
    sampling : str
        One of :data:`SAMPLINGS`.
    batch_size : int
        Runs per task.
    crossed : bool
        Every grid point takes the same samples (run ``k``: sample ``k // G``).
    simulate : bool
        Run each test (else only build it and compute its spectral radius).
    report : ReportOptions
        The ``[report]`` table (not part of :attr:`fingerprint`).
    question : Question or None
        The ``[question]`` table (not part of :attr:`fingerprint`).
    source : str or None
        The sweep file it was read from.

    Examples
    --------
    >>> p = Parameter("motion.pga_m_s2", "uniform", (), (0.2, 0.4))
    >>> spec = SweepSpec({}, ".", (p,), runs=250, batch_size=100)
    >>> spec.n_batches, spec.batch(2)
    (3, range(200, 250))
    """

    base: dict
    base_dir: str
    parameters: tuple[Parameter, ...]
    runs: int
    seed: int = 0
    sampling: str = "random"
    batch_size: int = _DEFAULT_BATCH
    crossed: bool = False
    simulate: bool = True
    report: ReportOptions = ReportOptions()
    question: Question | None = None
    source: str | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def factors(self) -> tuple[Parameter, ...]:
        """The grid and list parameters, in file order."""
        return tuple(p for p in self.parameters if p.discrete)

    @property
    def distributions(self) -> tuple[Parameter, ...]:
        """The sampled parameters, in file order."""
        return tuple(p for p in self.parameters if not p.discrete)

    @property
    def grid_size(self) -> int:
        """``G``: the points of the full factorial design of the grids and lists (1 without any)."""
        return math.prod(len(p.values) for p in self.factors)

    @property
    def n_samples(self) -> int:
        """The distinct samples of the distributions: ``runs``, or ``runs / G`` when crossed."""
        return self.runs // self.grid_size if self.crossed else self.runs

    @property
    def n_batches(self) -> int:
        """Number of batches (the last may be short)."""
        return -(-self.runs // self.batch_size)

    def batch(self, index: int) -> range:
        """The run indices of batch ``index``."""
        return range(index * self.batch_size, min((index + 1) * self.batch_size, self.runs))

    @cached_property
    def fingerprint(self) -> str:
        """A hash of everything that decides the runs (a resumed sweep must have the same)."""
        data = {
            "base": self.base,
            "base_dir": self.base_dir,
            "parameters": [(p.path, p.kind, list(p.values), list(p.args)) for p in self.parameters],
            "runs": self.runs,
            "seed": self.seed,
            "sampling": self.sampling,
            "batch_size": self.batch_size,
        }
        # only when set, so that the folders of sweeps from before these keys keep their fingerprint
        if self.crossed:
            data["crossed"] = True
        if not self.simulate:
            data["simulate"] = False
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def sample_indices(self, ks) -> np.ndarray:
        """The sample index of each run of ``ks``: ``k``, or ``k // G`` when crossed.

        Examples
        --------
        >>> g = Parameter("g", "list", (1.0, 2.0))
        >>> u = Parameter("u", "uniform", (), (0.0, 1.0))
        >>> SweepSpec({}, ".", (g, u), runs=6, crossed=True).sample_indices(range(6)).tolist()
        [0, 0, 1, 1, 2, 2]
        """
        ks = np.asarray(ks, dtype=int)
        return ks // self.grid_size if self.crossed else ks

    def unit_samples(self, ss) -> np.ndarray:
        """The unit-cube points of samples ``ss`` for the distributions, shape ``(len(ss), n)``.

        Examples
        --------
        >>> from scipy.stats import qmc
        >>> u = Parameter("x", "uniform", (), (0.0, 1.0))
        >>> spec = SweepSpec({}, ".", (u, u), runs=8, seed=3, sampling="sobol")
        >>> bool(np.allclose(spec.unit_samples(range(8)), qmc.Sobol(2, rng=3).random(8)))
        True

        Saltelli's design: ``A``, ``AB_1``, ``AB_2``, ``BA_1``, ``BA_2``, ``B`` per base point.

        >>> spec = SweepSpec({}, ".", (u, u), runs=12, seed=3, sampling="saltelli")
        >>> a, b = np.hsplit(qmc.Sobol(4, rng=3).random(2), 2)
        >>> block = spec.unit_samples(range(6, 12))
        >>> bool(np.allclose(block[[0, 5]], [a[1], b[1]])), bool(np.allclose(block[1], [b[1, 0], a[1, 1]]))
        (True, True)
        """
        from scipy.stats import qmc

        ss = np.asarray(ss, dtype=int)
        d = len(self.distributions)
        if d == 0 or ss.size == 0:
            return np.zeros((ss.size, d))
        if self.sampling == "random":
            return np.array([np.random.default_rng([self.seed, int(s)]).random(d) for s in ss])
        if self.sampling == "lhs":
            if "lhs" not in self._cache:
                self._cache["lhs"] = qmc.LatinHypercube(d, rng=self.seed).random(self.n_samples)
            return self._cache["lhs"][ss]
        if self.sampling == "sobol":
            return _sobol_points(d, self.seed, ss)
        width = 2 * d + 2
        position = (ss % width)[:, None]
        a, b = np.hsplit(_sobol_points(2 * d, self.seed, ss // width), 2)
        j = np.arange(1, d + 1)
        from_b = (position == j) | ((position > d) & (position != j + d))
        return np.where(from_b, b, a)

    def parameters_of(self, ks) -> list[dict[str, Any]]:
        """The parameters of runs ``ks``: one ``{path: value}`` per run (plain Python values)."""
        ks = [int(k) for k in ks]
        for k in ks:
            if not 0 <= k < self.runs:
                raise ParameterError("k", f"a run index in [0, {self.runs})", k)
        factors, sizes = self.factors, [len(p.values) for p in self.factors]
        samples = self.unit_samples(self.sample_indices(ks))
        columns = [p.transform(samples[:, j]) for j, p in enumerate(self.distributions)]
        out = []
        for i, k in enumerate(ks):
            point = np.unravel_index(k % self.grid_size, sizes) if factors else ()
            values = {p.path: p.values[int(j)] for p, j in zip(factors, point, strict=True)}
            values.update({p.path: float(c[i]) for p, c in zip(self.distributions, columns, strict=True)})
            out.append({p.path: values[p.path] for p in self.parameters})
        return out

    def run_parameters(self, k: int) -> dict[str, Any]:
        """The parameters of run ``k``."""
        return self.parameters_of([k])[0]


def _sobol_points(d: int, seed: int, ss: np.ndarray) -> np.ndarray:
    """Points ``ss`` of the scrambled Sobol' sequence of dimension ``d`` seeded by ``seed``."""
    from scipy.stats import qmc

    first, last = int(ss.min()), int(ss.max())
    sobol = qmc.Sobol(d, rng=seed)
    if first:
        sobol.fast_forward(first)
    with warnings.catch_warnings():  # the balance warning for a count that is not a power of 2
        warnings.filterwarnings("ignore", message=".*balance properties of Sobol", category=UserWarning)
        return sobol.random(last - first + 1)[ss - first]


def _set(data: dict, path: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``path = "a.b.c"``, expanding a gain preset on the way."""
    *parents, leaf = path.split(".")
    node = data
    for depth, name in enumerate(parents):
        child = node.get(name)
        gains = ".".join(parents[: depth + 1]) == "controller.gains"
        if child is None and gains:  # the kind's default preset
            from stst.config.schema import GAIN_PRESETS

            child = node[name] = _preset_gains(GAIN_PRESETS.get(node.get("kind"), ("table1",))[0])
        elif child is None:
            child = node[name] = {}
        elif isinstance(child, str) and gains:
            child = node[name] = _preset_gains(child)
        elif not isinstance(child, dict):
            raise ParameterError(
                f"parameters.{path}",
                f"a path through tables ({'.'.join(parents[: depth + 1])} is not a table)",
                child,
            )
        node = child
    node[leaf] = value


def _preset_gains(name: str) -> dict:
    import dataclasses

    from stst import control

    if name not in _PRESET_GAINS:
        raise ParameterError("controller.gains", f"one of {', '.join(map(repr, _PRESET_GAINS))}", name)
    return dataclasses.asdict(getattr(control, _PRESET_GAINS[name]))


def apply_parameters(base: dict, values: dict[str, Any]) -> dict:
    """A copy of ``base`` with each dotted path of ``values`` set.

    A path into a gain preset (``controller.gains.kvf`` with ``gains =
    "table1"``) first replaces the preset by its inline table.

    Examples
    --------
    >>> apply_parameters({"controller": {"kind": "tvc", "gains": "table1"}},
    ...     {"controller.gains.kvf": -0.01})["controller"]["gains"]["kvf"]
    -0.01
    """
    data = copy.deepcopy(base)
    for path, value in values.items():
        _set(data, path, value)
    return data


def _check_paths(spec: SweepSpec) -> None:
    """Refuse a parameter the base configuration does not accept (an unknown key)."""
    from stst.config.load import config_from_dict

    first = spec.run_parameters(0)
    try:
        config_from_dict(spec.base, base=spec.base_dir)
    except ParameterError as err:
        raise ParameterError(f"base ({err.name})", err.expected, err.given) from err
    for path, value in first.items():
        try:
            config_from_dict(apply_parameters(spec.base, {path: value}), base=spec.base_dir)
        except ParameterError as err:
            if str(err.given).startswith("an unknown key") and isinstance(err.given, Described):
                raise ParameterError(
                    f"parameters.{path}", f"a key the base test accepts ({err.expected})", Described(err.name)
                ) from err
        # any other refusal depends on the value and is recorded as that run's failure


def _boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(key, "true or false", value)
    return value


def _check_saltelli(runs: int, d: int, grid: int, crossed: bool) -> None:
    """Refuse a Saltelli design that is not ``N·(2D + 2)`` samples of ``D >= 1`` distributions per grid point."""
    if d == 0:
        raise ParameterError("sweep.sampling", "'saltelli' with at least one distribution", "saltelli")
    if grid > 1 and not crossed:
        raise ParameterError(
            "sweep.crossed",
            "true with sampling = 'saltelli' and grid or list parameters (each grid point takes the whole design)",
            False,
        )
    width = 2 * d + 2
    if runs % (grid * width):
        per = f" per grid point (a multiple of {grid * width})" if grid > 1 else ""
        raise ParameterError(
            "sweep.runs",
            f"N·(2D + 2) = N·{width} runs{per} for sampling 'saltelli' with D = {d} distributions",
            runs,
        )


def _numeric_parameter(key: str, path: Any, parameters: tuple[Parameter, ...], *, discrete: bool = False):
    allowed = [p.path for p in parameters if p.numeric and (p.discrete or not discrete)]
    what = "a numeric grid or list parameter" if discrete else "a numeric parameter"
    names = ", ".join(map(repr, allowed)) or "none"
    if not isinstance(path, str) or path not in allowed:
        raise ParameterError(key, f"{what} of the sweep ({names})", path)
    return path


def _report_options(data: Any, parameters: tuple[Parameter, ...], sampling: str) -> ReportOptions:
    data = _table("report", data, ("map", "metric", "sobol"))
    numeric = [p.path for p in parameters if p.numeric]
    if "map" in data:
        pair = data["map"]
        if not isinstance(pair, list) or len(pair) != 2 or pair[0] == pair[1]:
            raise ParameterError("report.map", "two different parameters of the sweep [x, y]", pair)
        pair = tuple(_numeric_parameter("report.map", p, parameters) for p in pair)
    else:
        pair = tuple(numeric[:2]) if len(numeric) >= 2 else None
    metric = data.get("metric", ReportOptions.metric)
    metrics = (*METRICS, *_DERIVED)
    if metric not in metrics:
        raise ParameterError("report.metric", f"one of {', '.join(map(repr, metrics))}", metric)
    sobol = _boolean("report.sobol", data.get("sobol", sampling == "saltelli"))
    if sobol and sampling != "saltelli":
        raise ParameterError("report.sobol", "false unless sweep.sampling = 'saltelli'", sobol)
    return ReportOptions(pair, metric, sobol)


def _question(data: Any, parameters: tuple[Parameter, ...]) -> Question:
    data = _table("question", data, ("kind", "parameter", "probability"))
    kind = data.get("kind")
    if kind not in QUESTION_KINDS:
        raise ParameterError("question.kind", f"one of {', '.join(map(repr, QUESTION_KINDS))}", kind)
    parameter = _numeric_parameter("question.parameter", data.get("parameter"), parameters, discrete=True)
    probability = _number("question.probability", data.get("probability", 0.95), positive=True)
    if probability > 1:
        raise ParameterError("question.probability", "a probability in (0, 1]", probability)
    return Question(kind, parameter, probability)


def sweep_from_dict(
    data: dict, base_dir: str | Path | None = None, *, check: bool = True, source: str | None = None
) -> SweepSpec:
    """Validate a sweep given as a dict (the parsed TOML).

    Parameters
    ----------
    data : dict
        ``{"sweep": {...}, "parameters": {...}}``, ``"base"`` and optionally
        ``"report"`` and ``"question"`` (see the module docstring).
    base_dir : str or pathlib.Path, optional
        Folder a relative ``sweep.base`` and ``motion.file`` resolve against (the current one).
    check : bool
        Also validate the base test and that it accepts every parameter's key.
    source : str, optional
        The sweep file it was read from (for the report).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ParameterError
        Naming the key, what was expected and what was given.

    Examples
    --------
    >>> sweep_from_dict({"sweep": {"runs": 2}, "base": {}, "parameters": {"x": {"uniform": {"low": 1}}}})
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: parameters.x.uniform.high: expected a number (low and high are required), got nothing
    """
    base_dir = Path.cwd() if base_dir is None else Path(base_dir)
    data = _table("the sweep file", data, ("sweep", "base", "parameters", "report", "question"))
    sweep = _table("sweep", data.get("sweep", {}), _SWEEP_KEYS)
    if "base" in sweep and "base" in data:
        raise ParameterError(
            "sweep.base",
            "a stst run file (sweep.base) or an inline [base] table, not both",
            Described("both"),
        )
    if "base" not in sweep and "base" not in data:
        raise ParameterError("sweep.base", "a stst run file (sweep.base) or an inline [base] table", None)
    if "base" in sweep:
        if not isinstance(sweep["base"], str):
            raise ParameterError("sweep.base", "a path to a stst run TOML file", sweep["base"])
        path = (base_dir / Path(sweep["base"]).expanduser()).resolve()
        if not path.is_file():
            raise FileNotFoundError(f"sweep.base: base test file not found: {path}")
        try:
            base = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as err:
            raise ParameterError("sweep.base", "a valid TOML file", Described(str(err))) from None
        base_dir = path.parent
    else:
        base = data["base"]
        if not isinstance(base, dict):
            raise ParameterError("base", "a table with the sections of a stst run file", base)
    raw = data.get("parameters")
    if not isinstance(raw, dict) or not raw:
        raise ParameterError("parameters", "a table of at least one dotted configuration key", raw)
    parameters = tuple(_parameter(path, value) for path, value in raw.items())
    grid = math.prod(len(p.values) for p in parameters if p.discrete)
    n_sampled = sum(not p.discrete for p in parameters)
    crossed = _boolean("sweep.crossed", sweep.get("crossed", False))
    if "runs" in sweep:
        runs = check_integer("sweep.runs", sweep["runs"], 1)
    elif n_sampled:
        raise ParameterError("sweep.runs", "a number of runs (required with a distribution)", None)
    else:
        runs = grid
    if crossed and runs % grid:
        raise ParameterError("sweep.runs", f"a multiple of the {grid} grid points (crossed = true)", runs)
    sampling = sweep.get("sampling", "random")
    if sampling not in SAMPLINGS:
        raise ParameterError("sweep.sampling", f"one of {', '.join(map(repr, SAMPLINGS))}", sampling)
    if sampling == "saltelli":
        _check_saltelli(runs, n_sampled, grid, crossed)
    spec = SweepSpec(
        base=base,
        base_dir=str(base_dir.resolve()),
        parameters=parameters,
        runs=runs,
        seed=check_integer("sweep.seed", sweep.get("seed", 0), 0),
        sampling=sampling,
        batch_size=check_integer("sweep.batch_size", sweep.get("batch_size", _DEFAULT_BATCH), 1),
        crossed=crossed,
        simulate=_boolean("sweep.simulate", sweep.get("simulate", True)),
        report=_report_options(data.get("report", {}), parameters, sampling),
        question=None if "question" not in data else _question(data["question"], parameters),
        source=source,
    )
    if check:
        _check_paths(spec)
    return spec


def load_sweep(path: str | Path, *, check: bool = True) -> SweepSpec:
    """Read and validate a sweep file (see the module docstring and ``docs/sweep.md``).

    Parameters
    ----------
    path : str or pathlib.Path
    check : bool
        Also validate the base test and every parameter's key against it.

    Returns
    -------
    SweepSpec

    Raises
    ------
    FileNotFoundError
        If ``path`` (or its base test file) does not exist.
    ParameterError
        For invalid TOML or any bad key or value.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "s.toml").write_text('''
    ... [sweep]
    ... runs = 8
    ... sampling = "lhs"
    ... [parameters]
    ... "specimen.mass_kg" = { uniform = { low = 4.0, high = 6.0 } }
    ... [base.test]
    ... dt_s = 0.00390625
    ... [base.structure]
    ... preset = "paper-frame"
    ... [base.specimen]
    ... model = "rigid-mass"
    ... mass_kg = 5.0
    ... [base.table]
    ... kind = "ideal"
    ... [base.motion]
    ... synthetic = true
    ... ''')
    >>> spec = load_sweep(folder / "s.toml")
    >>> spec.runs, spec.sampling, 4.0 <= spec.run_parameters(7)["specimen.mass_kg"] < 6.0
    (8, 'lhs', True)
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"sweep file not found: {path}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(str(path), "a valid TOML file", Described(str(err))) from None
    return sweep_from_dict(data, base_dir=path.resolve().parent, check=check, source=str(path))
