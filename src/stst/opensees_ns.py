"""OpenSees models as the numerical substructure of a hybrid test (openseespy).

An :class:`OpenSeesSubstructure` wraps a model that a Python function builds in
OpenSees's domain; :class:`~stst.hybrid.HybridTest` runs it in place of a
:class:`~stst.structure.Structure`, integrated by OpenSees's explicit
``CentralDifference``. The materials may be nonlinear (``Steel01``,
``BoucWen`` … storey springs): OpenSees computes the restoring forces, and the
rest of the loop (command profiles, table, specimen, force feedback) is the one
stst runs for its own frames. The compiled loop (:mod:`stst.kernels`) has no
OpenSees kernel: a test on an OpenSees substructure runs on the Python loop
(``engine='auto'`` says so with a :class:`~stst.kernels.FastPathNotice`).

The builder. ``builder(ops)`` gets the ``openseespy.opensees`` module, with the
domain wiped, and defines the model: nodes, masses, materials, elements,
damping (``ops.rayleigh``, dashpot elements …), and any constant loads (gravity
with its own static analysis, ending in ``ops.loadConst('-time', 0.0)``). It
defines no ground-motion pattern and no transient analysis: stst applies the
ground motion and sets up the analysis. Every free DOF needs a mass (rotations
too: give them a rotational inertia), and the only multi-point constraints
allowed are ties (``ops.equalDOF``; OpenSees's ``Plain`` handler, which keeps
one equation per tied DOF). It may return a mapping with any of ``'nodes'``,
``'labels'``, ``'interface_node'`` (the defaults of the arguments of the same
names), or None. openseespy has no Tcl interpreter (no ``source`` command), so
a Tcl model must be translated to Python first.

The step. With the model's mass and damping matrices M, C and the influence
vector ι (ones at every free DOF ``dof``; all read from OpenSees once per
build with its ``GimmeMCK`` integrator), step i of
:meth:`OpenSeesCentralDifference.step` applies

    F_i = −M ι a_{g,i} − e_I f_{E,i}

as nodal loads of a ``Plain`` pattern that it rebuilds at each step (a
constant time series of factor 1), and lets OpenSees's ``CentralDifference``
take one step Δt: (M/Δt² + C/(2Δt)) d_{i+1} = F_i − f_s(d_i) + (2M/Δt²) d_i
− (M/Δt² − C/(2Δt)) d_{i−1}, the paper's Eq. 4 with OpenSees's restoring force
f_s. The explicit targets of the interval come from the displacements as in
:class:`~stst.integrators.CentralDifference` (Eqs. 2, 3, 6):
v_i = (d_{i+1} − d_{i−1})/(2Δt), a_i = (d_{i+1} − 2d_i + d_{i−1})/Δt².

The ground motion goes in as nodal loads rather than a ``UniformExcitation``:
the loop hands the integrator a_{g,i} one step at a time, and the loads use
exactly that number (a ``UniformExcitation`` would need the whole record as an
OpenSees time series, interpolated at OpenSees's accumulated time), so a linear
model gets the same F_i as stst's own CDM to the last bit.

The start. OpenSees starts its central differences with d_{−1} = d_0 (it warns
"assuming Ut-1 = Ut"); stst's CDM with the Taylor start-up
d_{−1} = d_0 − Δt v_0 + ½Δt² a_0, a_0 = M⁻¹ F_0 (:func:`~stst.integrators.cdm_start`).
The first step adds the load (M/Δt² − C/(2Δt))(d_0 − d_{−1}) that makes
OpenSees's first step the Taylor one. The model starts at rest (v_0 = 0) in
the state the builder leaves, in equilibrium under its own constant loads.
With a linear model of a :class:`~stst.structure.Structure` the test is then
that of the Structure, to round-off (about 1e-12 of the peaks for the paper's
frame; OpenSees's own start would differ by about 1e-4 of the peak roof
displacement under a record with a_g(0) ≠ 0).

One per process. OpenSees holds one model per process (``ops.wipe()`` clears
it), so one :class:`OpenSeesSubstructure` may be open at a time: a second is
refused while the first is open and reachable; :meth:`~OpenSeesSubstructure.close`
it (or use it in a ``with`` statement) to build another. Each
:meth:`~OpenSeesCentralDifference.reset` (each run) wipes the domain and calls
the builder again, so every run starts from the virgin model. OpenSees's
messages go to a log file (:attr:`OpenSeesSubstructure.log_path`), not to
stderr; an OpenSees error quotes its last lines.

The stability limit of the CDM, Δt < 2/ω_max, is checked with ω_max from the
model's initial M and K (a softening model stays below it; a stiffening one may
not).

Examples
--------
>>> def sdof(ops):
...     ops.model("basic", "-ndm", 1, "-ndf", 1)
...     ops.node(0, 0.0)
...     ops.fix(0, 1)
...     ops.node(1, 0.0)
...     ops.mass(1, 4.0)
...     ops.uniaxialMaterial("Elastic", 1, 100.0)
...     ops.element("zeroLength", 1, 0, 1, "-mat", 1, "-dir", 1)
>>> with OpenSeesSubstructure(sdof, interface_node=1) as ns:
...     cdm = ns.integrator(0.01)
...     theirs = [cdm.step(ag=1.0).d_next for _ in range(3)]
...     ns.n_dof, round(ns.omega_max, 12)
(1, 5.0)
>>> from stst.integrators import CentralDifference
>>> from stst.structure import Structure
>>> ours = CentralDifference(Structure([[4.0]], [[0.0]], [[100.0]]), 0.01)
>>> ours.reset()
>>> [round(abs(ours.step(ag=1.0).d_next - d), 18) for d in theirs]    # stst's own CDM, step for step
[0.0, 0.0, 0.0]
"""

from __future__ import annotations

import gc
import importlib
import os
import tempfile
import weakref
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import scipy.linalg

from stst.errors import Described, ParameterError, StabilityError, check_positive
from stst.integrators import StepTargets

__all__ = ["OpenSeesSubstructure", "OpenSeesCentralDifference", "import_opensees"]

_OPEN: weakref.ref | None = None
"""The open :class:`OpenSeesSubstructure` of this process (OpenSees holds one model), if any."""

_INFO_KEYS = ("nodes", "labels", "interface_node")
"""What a builder may return (in a mapping): defaults of the arguments of the same names."""


def import_opensees():
    """The ``openseespy.opensees`` module, or a clear error naming the extra that installs it.

    Returns
    -------
    module

    Raises
    ------
    ParameterError
        openseespy is not installed, or cannot load (it needs the system BLAS
        and LAPACK libraries).

    Examples
    --------
    >>> import_opensees().__name__
    'openseespy.opensees'
    """
    try:
        return importlib.import_module("openseespy.opensees")
    except ImportError as err:
        raise ParameterError(
            "openseespy",
            "openseespy installed for an OpenSees substructure: pip install 'stst[opensees]' "
            "(it needs the system BLAS and LAPACK libraries)",
            Described(f"an import error ({err})"),
        ) from None


def _tag(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ParameterError(name, "an integer node tag", value)
    return int(value)


class OpenSeesSubstructure:
    """A numerical substructure modelled in OpenSees, built by a Python function.

    See the module's docstring for what the builder does and how the model is
    stepped. At most one may be open per process (OpenSees holds one model).

    Parameters
    ----------
    builder : callable
        ``builder(ops)`` builds the model in the (wiped) domain of
        ``openseespy.opensees``; returns None or a mapping with any of
        ``'nodes'``, ``'labels'``, ``'interface_node'`` (defaults of the
        arguments below).
    interface_node : int, optional
        Tag of the node where the experimental substructure acts (its force
        f_E is applied there, along ``dof``); required here or from the builder.
    dof : int
        OpenSees DOF number (1 … ndf) of the ground motion, the interface force
        and the recorded response: 1 (x) by default.
    nodes : sequence of int, optional
        Nodes whose DOF ``dof`` is recorded, in order (the "floors" of the
        result: ``d_<label>`` …); every node with a free ``dof``, by tag, by
        default. Must include ``interface_node``.
    labels : sequence of str, optional
        Their names in results; ``"node <tag>"`` by default.

    Attributes
    ----------
    nodes : tuple of int
    labels : tuple of str
    interface_node, dof : int
    interface_dof : int
        Index of ``interface_node`` in ``nodes`` (as :attr:`Structure.interface_dof
        <stst.structure.Structure.interface_dof>`).
    M, C, K : numpy.ndarray
        The model's mass, damping and initial stiffness matrices over its free
        DOFs (OpenSees's equations; ``equations`` maps (node, DOF) to a row).
    equations : dict
        ``{(node, dof): equation}`` of every free DOF.
    omega_max : float
        Highest circular frequency of (K, M) [rad/s].
    log_path : str
        The file OpenSees writes its messages to.

    Raises
    ------
    ParameterError
        openseespy missing (naming ``pip install 'stst[opensees]'``), another
        open OpenSees substructure, a builder that is not callable or fails in
        OpenSees, a node that does not exist or has no free ``dof``, a free DOF
        without mass.

    Examples
    --------
    >>> def frame(ops):
    ...     ops.model("basic", "-ndm", 1, "-ndf", 1)
    ...     ops.node(0, 0.0)
    ...     ops.fix(0, 1)
    ...     ops.uniaxialMaterial("Elastic", 1, 1000.0)
    ...     for i in (1, 2):
    ...         ops.node(i, 0.0)
    ...         ops.mass(i, 10.0)
    ...         ops.element("zeroLength", i, i - 1, i, "-mat", 1, "-dir", 1)
    ...     return {"labels": ["floor 1", "roof"], "interface_node": 2}
    >>> ns = OpenSeesSubstructure(frame)
    >>> ns.nodes, ns.labels, ns.interface_dof, ns.K.tolist()
    ((1, 2), ('floor 1', 'roof'), 1, [[1000.0, -1000.0], [-1000.0, 2000.0]])
    >>> OpenSeesSubstructure(frame)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: OpenSeesSubstructure: expected one open OpenSees substructure per process (OpenSees holds one model): close() the other one first, got a second one
    >>> ns.close()
    >>> OpenSeesSubstructure(frame, interface_node=7)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: interface_node: expected one of the recorded nodes (1, 2), got 7
    """

    def __init__(
        self,
        builder: Callable,
        interface_node: int | None = None,
        *,
        dof: int = 1,
        nodes: Sequence[int] | None = None,
        labels: Sequence[str] | None = None,
    ):
        global _OPEN
        ops = import_opensees()
        if not callable(builder):
            raise ParameterError("builder", "a function builder(ops) that builds the model", builder)
        if isinstance(dof, bool) or not isinstance(dof, int | np.integer) or dof < 1:
            raise ParameterError("dof", "an OpenSees DOF number >= 1", dof)
        other = None if _OPEN is None else _OPEN()
        if other is not None and not other.closed:
            gc.collect()  # an unreachable one (a reference cycle) does not count
            other = None if _OPEN is None else _OPEN()
            if other is not None and not other.closed:
                raise ParameterError(
                    "OpenSeesSubstructure",
                    "one open OpenSees substructure per process (OpenSees holds one model): "
                    "close() the other one first",
                    Described("a second one"),
                )
        self._ops = ops
        self._builder = builder
        self.dof = int(dof)
        self.closed = False
        self.equations: dict | None = None
        self._resets = 0  # which integrator may step: the one reset last (a count, not a reference cycle)
        handle, self.log_path = tempfile.mkstemp(prefix="stst-opensees-", suffix=".log")
        os.close(handle)
        self._finalizer = weakref.finalize(self, _remove, self.log_path)
        _OPEN = weakref.ref(self)
        try:
            info = self._build()
            self._resolve(info, interface_node, nodes, labels)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ the model

    def _build(self) -> Mapping:
        """Wipe the domain, run the builder, read M, C, K and the equations; return the builder's info."""
        ops = self._ops
        ops.logFile(self.log_path, "-noEcho")
        ops.wipe()
        try:
            info = self._builder(ops)
        except ops.OpenSeesError:
            raise ParameterError(
                "builder", "a function that builds an OpenSees model", Described(self._failure())
            ) from None
        if info is None:
            info = {}
        if not isinstance(info, Mapping) or any(k not in _INFO_KEYS for k in info):
            raise ParameterError(
                "builder",
                "a function returning None or a mapping of " + ", ".join(repr(k) for k in _INFO_KEYS),
                Described(f"it returned {info!r}"),
            )
        self.M, self.C, self.K = (
            self._matrix(*w) for w in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        )
        if self.M.size == 0:
            raise ParameterError("builder", "a model with free DOFs", Described("a model without any"))
        self._check_ties()
        equations, owned, self._load_nodes = {}, set(), []
        for node, eqs in self._node_equations:
            for j, eq in enumerate(eqs.tolist(), start=1):
                if eq >= 0:
                    equations[(node, j)] = eq
            # each equation is loaded at one node: a DOF tied by equalDOF shares its retained node's
            mine = np.array([eq >= 0 and eq not in owned for eq in eqs.tolist()])
            owned.update(eqs[mine].tolist())
            if mine.any():
                self._load_nodes.append((node, np.where(mine, eqs, -1)))
        self._check_mass(equations)
        if self.equations is not None and self.equations != equations:
            raise ParameterError(
                "builder", "a function that builds the same model at every call", Described("another model")
            )
        self.equations = equations
        self.omega_max = float(np.sqrt(max(scipy.linalg.eigh(self.K, self.M, eigvals_only=True).max(), 0.0)))
        self._iota = np.zeros(self.M.shape[0])
        for (_, j), eq in equations.items():
            if j == self.dof:
                self._iota[eq] = 1.0
        self._Mi = self.M @ self._iota
        return info

    def _matrix(self, m: float, c: float, k: float) -> np.ndarray:
        """m M + c C + k K over the free DOFs, from OpenSees's ``GimmeMCK`` integrator (the state is kept).

        Also reads each node's equations (``ops.nodeDOFs``, only known while an analysis is set up).
        """
        ops = self._ops
        ops.wipeAnalysis()
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("FullGeneral")
        ops.algorithm("Linear")
        ops.integrator("GimmeMCK", m, c, k)
        ops.analysis("Transient")
        ops.analyze(1, 0.0)  # forms the matrix; its solve may fail (a massless DOF, refused below)
        n = ops.systemSize()
        matrix = np.array(ops.printA("-ret"), dtype=float).reshape(n, n)
        nodes = ((node, np.array(ops.nodeDOFs(node), dtype=int)) for node in ops.getNodeTags())
        self._node_equations = [(node, eqs) for node, eqs in nodes if np.any(eqs >= 0)]
        ops.wipeAnalysis()
        return matrix

    def _check_ties(self) -> None:
        """Refuse multi-point constraints that OpenSees's Plain handler ignores (all but equalDOF ties)."""
        ops, eqs = self._ops, dict(self._node_equations)
        for tied, kept in zip(ops.getConstrainedNodes(), ops.getRetainedNodes(), strict=False):
            for dof in ops.getConstrainedDOFs(tied, kept):
                if eqs[tied][dof - 1] not in eqs.get(kept, ()):
                    raise ParameterError(
                        "builder",
                        "a model whose multi-point constraints are equalDOF ties (the Plain handler; "
                        "rigidLink and rigidDiaphragm are not supported)",
                        Described(f"a constraint of node {tied} DOF {dof} on node {kept} that is not a tie"),
                    )

    def _check_mass(self, equations: dict) -> None:
        try:
            scipy.linalg.cholesky(self.M)
        except np.linalg.LinAlgError:
            light = int(np.argmin(np.diag(self.M)))
            where = next(f"node {n} DOF {j}" for (n, j), eq in equations.items() if eq == light)
            raise ParameterError(
                "builder",
                "a model with mass at every free DOF (OpenSees's CentralDifference solves "
                "(M/dt^2 + C/(2 dt)) d = r)",
                Described(f"a mass matrix that is not positive definite (see {where})"),
            ) from None

    def _resolve(self, info: Mapping, interface_node, nodes, labels) -> None:
        """Settle the recorded nodes, their labels and the interface from the arguments or the builder's info."""
        interface_node = info.get("interface_node") if interface_node is None else interface_node
        nodes = info.get("nodes") if nodes is None else nodes
        labels = info.get("labels") if labels is None else labels
        if nodes is None:
            nodes = sorted(n for (n, j) in self.equations if j == self.dof)
        if isinstance(nodes, str | bytes) or not isinstance(nodes, Sequence) or not nodes:
            raise ParameterError("nodes", "a non-empty sequence of node tags", nodes)
        nodes = tuple(_tag("nodes", n) for n in nodes)
        existing = set(self._ops.getNodeTags())
        for n in nodes:
            if n not in existing:
                raise ParameterError("nodes", f"tags of nodes of the model ({len(existing)} nodes)", n)
            if (n, self.dof) not in self.equations:
                raise ParameterError("nodes", f"nodes with a free DOF {self.dof}", Described(f"node {n}"))
        if len(set(nodes)) != len(nodes):
            raise ParameterError("nodes", "distinct node tags", nodes)
        if interface_node is None:
            raise ParameterError("interface_node", "the tag of the interface node", None)
        interface_node = _tag("interface_node", interface_node)
        if interface_node not in nodes:
            raise ParameterError("interface_node", f"one of the recorded nodes {nodes}", interface_node)
        labels = tuple(f"node {n}" for n in nodes) if labels is None else labels
        if (
            isinstance(labels, str)
            or not isinstance(labels, Sequence)
            or len(labels) != len(nodes)
            or not all(isinstance(x, str) for x in labels)
        ):
            raise ParameterError("labels", f"{len(nodes)} strings (one per recorded node)", labels)
        self.nodes, self.labels, self.interface_node = nodes, tuple(labels), interface_node
        self.interface_dof = nodes.index(interface_node)
        self._recorded = np.array([self.equations[(n, self.dof)] for n in nodes])
        self._e = np.zeros(self.M.shape[0])
        self._e[self.equations[(interface_node, self.dof)]] = 1.0

    def _failure(self) -> str:
        """The last lines OpenSees wrote to its log."""
        with open(self.log_path, encoding="utf-8", errors="replace") as log:
            lines = [line.strip() for line in log if line.strip()]
        return "OpenSees said: " + " | ".join(lines[-3:]) if lines else "OpenSees gave no message"

    # ------------------------------------------------------------------ the public side

    @property
    def n_dof(self) -> int:
        """Number of recorded DOFs (``len(nodes)``)."""
        return len(self.nodes)

    def integrator(self, dt: float, name: str = "cdm") -> OpenSeesCentralDifference:
        """The stepping block of this model at step ``dt`` (OpenSees's ``CentralDifference``).

        Parameters
        ----------
        dt : float
            Integration step Δt [s], below 2/ω_max.
        name : str
            ``'cdm'``, the only integrator (others are refused, naming it).

        Returns
        -------
        OpenSeesCentralDifference
        """
        return OpenSeesCentralDifference(self, dt, name)

    # ------------------------------------------------------------------ what its integrator asks of it

    def check_open(self) -> None:
        """Refuse a closed substructure.

        Raises
        ------
        ParameterError
            The substructure was closed.
        """
        if self.closed:
            raise ParameterError("OpenSeesSubstructure", "an open substructure", Described("a closed one"))

    def start_run(self) -> tuple[int, int, int, np.ndarray]:
        """Rebuild the model (wipe, builder) and set up OpenSees's ``CentralDifference`` transient analysis.

        The run started last is the only one that may step (see :meth:`is_current`).

        Returns
        -------
        run : int
            The number of this run (how many were started).
        pattern, series : int
            Tags of the ``Plain`` load pattern and of its constant time series (tags the builder left free).
        d : numpy.ndarray
            The displacements of all free DOFs (OpenSees's equations) in the state the builder leaves.
        """
        self.check_open()
        self._build()
        ops = self._ops
        pattern = max(ops.getPatterns(), default=0) + 1
        series = 1
        while True:  # a time-series tag the builder did not take (OpenSees lists none)
            try:
                ops.timeSeries("Constant", series)
                break
            except ops.OpenSeesError:
                series += 1
        ops.pattern("Plain", pattern, series)
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("BandGeneral")
        ops.algorithm("Linear")
        ops.integrator("CentralDifference")
        ops.analysis("Transient")
        d = np.zeros(self.M.shape[0])
        for (node, j), eq in self.equations.items():
            d[eq] = ops.nodeDisp(node, j)
        self._resets += 1
        return self._resets, pattern, series, d

    def is_current(self, run: int) -> bool:
        """Whether run ``run`` (of :meth:`start_run`) may step: the last one started, and the model is open."""
        return run == self._resets and not self.closed

    def loads(self, ag: float, fe: float) -> np.ndarray:
        """The step's loads F = −M ι a_g − e_I f_E over all free DOFs (OpenSees's equations)."""
        return -self._Mi * ag - self._e * fe

    def recorded(self, values: np.ndarray) -> np.ndarray:
        """The entries of ``values`` (over all free DOFs) at the recorded DOFs, in the order of :attr:`nodes`."""
        return values[self._recorded]

    def advance(self, pattern: int, series: int, load: np.ndarray, dt: float, i: int) -> np.ndarray:
        """Take OpenSees's step ``i`` of ``dt`` under the nodal loads ``load`` (over all free DOFs).

        The loads replace those of load pattern ``pattern`` (time series ``series``) of :meth:`start_run`.

        Returns
        -------
        numpy.ndarray
            The displacements of the recorded DOFs at the step's end.

        Raises
        ------
        RuntimeError
            OpenSees could not take the step (quoting its last messages).
        """
        ops = self._ops
        ops.remove("loadPattern", pattern)
        ops.pattern("Plain", pattern, series)
        for node, eqs in self._load_nodes:
            values = np.where(eqs >= 0, load[eqs], 0.0)
            if np.any(values):
                ops.load(node, *values.tolist())
        if ops.analyze(1, dt) != 0:
            raise RuntimeError(f"OpenSees could not take step {i} (t = {i * dt:g} s): {self._failure()}")
        return np.array([ops.nodeDisp(node, self.dof) for node in self.nodes])

    def close(self) -> None:
        """Wipe OpenSees's domain and let another OpenSees substructure be built (idempotent)."""
        global _OPEN
        if self.closed:
            return
        self.closed = True
        self._ops.wipe()
        self._ops.logFile(os.devnull)  # OpenSees's messages echo to stderr again
        self._finalizer()
        if _OPEN is not None and _OPEN() is self:
            _OPEN = None

    def __enter__(self) -> OpenSeesSubstructure:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else f"{self.M.shape[0]} free DOFs"
        return f"OpenSeesSubstructure(interface node {self.interface_node}, {state})"


def _remove(path: str) -> None:
    if os.path.exists(path):
        os.remove(path)


class OpenSeesCentralDifference:
    """An :class:`OpenSeesSubstructure` stepped by OpenSees's ``CentralDifference``, as a hybrid test steps its CDM.

    The interface of :class:`~stst.integrators.CentralDifference`
    (:meth:`reset`, ``step(ag, fe) -> StepTargets``, ``d``, ``v``, ``a`` over
    the recorded DOFs, ``step_index``); see the module's docstring for the
    step. Built by :meth:`OpenSeesSubstructure.integrator` (or
    :func:`~stst.integrators_rths.make_integrator` with ``'cdm'``).

    Parameters
    ----------
    structure : OpenSeesSubstructure
    dt : float
        Δt [s], below 2/ω_max of the model's initial M and K.
    name : str
        ``'cdm'``.

    Raises
    ------
    StabilityError
        ``dt`` ≥ 2/ω_max.

    Examples
    --------
    >>> def sdof(ops):
    ...     ops.model("basic", "-ndm", 1, "-ndf", 1)
    ...     ops.node(0, 0.0)
    ...     ops.fix(0, 1)
    ...     ops.node(1, 0.0)
    ...     ops.mass(1, 1.0)
    ...     ops.uniaxialMaterial("Elastic", 1, 10_000.0)
    ...     ops.element("zeroLength", 1, 0, 1, "-mat", 1, "-dir", 1)
    >>> with OpenSeesSubstructure(sdof, 1) as ns:
    ...     ns.integrator(0.03)
    Traceback (most recent call last):
    ...
    stst.errors.StabilityError: dt: expected dt < 2/omega_max = 0.020000 s (omega_max = 100.00 rad/s, from the OpenSees model's initial M and K), got 0.03
    """

    def __init__(self, structure: OpenSeesSubstructure, dt: float, name: str = "cdm"):
        if not isinstance(structure, OpenSeesSubstructure):
            raise ParameterError(
                "structure", "a stst.opensees_ns.OpenSeesSubstructure", Described(type(structure).__name__)
            )
        if name != "cdm":
            raise ParameterError(
                "integrator",
                "'cdm' for an OpenSees substructure (OpenSees's CentralDifference steps it)",
                name,
            )
        structure.check_open()
        self.structure = structure
        self.dt = check_positive("dt", dt)
        w = structure.omega_max
        limit = np.inf if w == 0 else 2.0 / w
        if self.dt >= limit:
            raise StabilityError(
                "dt",
                f"dt < 2/omega_max = {limit:.6f} s (omega_max = {w:.2f} rad/s, "
                "from the OpenSees model's initial M and K)",
                dt,
            )
        self.reset()

    def reset(self) -> None:
        """Rebuild the model (wipe, builder) and restart at t_0 from rest in the state the builder leaves.

        The integrator last reset (or built) is the one that may step: resetting another integrator of
        the same model makes this one refuse to step until it is reset again.
        """
        s = self.structure
        self._epoch, self._pattern, self._series, self._d_all = s.start_run()
        self._d = s.recorded(self._d_all).copy()
        self.d, self.v, self.a = self._d.copy(), np.zeros(s.n_dof), np.zeros(s.n_dof)
        self._i = 0
        self._a_prev: float | None = None

    @property
    def step_index(self) -> int:
        """Index i of the next step (the number of steps taken)."""
        return self._i

    def step(self, ag: float, fe: float = 0.0) -> StepTargets:
        """Advance one step from t_i with a_{g,i} and the measured interface force f_{E,i}.

        Parameters
        ----------
        ag : float
            Ground acceleration at t_i [m/s²].
        fe : float
            Measured interface force f_{E,i} [N].

        Returns
        -------
        StepTargets
            Targets of [t_i, t_{i+1}]; afterwards ``d``, ``v``, ``a`` hold d_i, v_i, a_i.
        """
        s, dt = self.structure, self.dt
        if not s.is_current(self._epoch):
            raise ParameterError(
                "integrator",
                "reset() before stepping (and after another integrator of the model was reset)",
                None,
            )
        load = s.loads(ag, fe)
        if self._i == 0:  # the Taylor start-up of stst's CDM: d_-1 = d_0 + dt^2 a_0 / 2 (from rest)
            d_start = self._d_all + 0.5 * dt**2 * np.linalg.solve(s.M, load)
            self._d_prev = s.recorded(d_start)
            load = load + (s.M / dt**2 - s.C / (2 * dt)) @ (self._d_all - d_start)
        d_next = s.advance(self._pattern, self._series, load, dt, self._i)
        self.d = self._d
        self.v = (d_next - self._d_prev) / (2 * dt)
        self.a = (d_next - 2 * self._d + self._d_prev) / dt**2
        k = s.interface_dof
        targets = StepTargets(
            t=self._i * dt,
            d=float(self._d[k]),
            v=float(self.v[k]),
            a=float(self.a[k]),
            d_next=float(d_next[k]),
            a_prev=self._a_prev,
        )
        self._a_prev = targets.a
        self._d_prev, self._d = self._d, d_next
        self._i += 1
        return targets
