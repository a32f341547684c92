"""Speed measurements of the blocks and loops (``stst bench``; the speeds are never asserted in tests).

Each case runs a fixed amount of simulated time at the paper's rates and reports
wall-clock seconds (best of ``repeat``), samples per second and the real-time
factor (simulated seconds per wall-clock second; above 1 the loop could run a
test in real time on this machine). The numbers are for this interpreter and
machine: they say where the time goes, they prove nothing elsewhere. Every
duration is read from :data:`clock`, which tests replace with a scripted fake.

:func:`loop_benchmarks` times the paper's whole STST on the compiled loop against wall
time and against the Python reference loop (same run, largest difference).
:func:`ns_benchmarks` measures the numerical substructure alone: the compiled
CDM against OpenSees' ``CentralDifference`` on the paper's frame under El Centro
(time ratio and largest difference), the step of a 10,000-DOF sparse shear
frame, and the largest frame whose step stays under Δt = 1/1024 s.

Examples
--------
>>> rows = run_benchmarks(["cdm"], seconds=0.05, repeat=1)
>>> rows[0]["case"], rows[0]["samples"]
('cdm', 102)
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from stst.errors import ParameterError, check_positive

__all__ = [
    "clock",
    "CASES",
    "run_benchmarks",
    "ns_benchmarks",
    "NS_KEYS",
    "loop_benchmarks",
    "LOOP_KEYS",
    "monitor_benchmark",
    "MONITOR_KEYS",
]


clock: Callable[[], float] = time.perf_counter
"""The timer of every measurement made in this process [s] (default :func:`time.perf_counter`).

Each timed function looks it up when it runs, so a test can put a scripted fake in its
place (``monkeypatch.setattr(stst.bench, "clock", fake)``) and check the reported
seconds, rates and "fastest of ``repeat``" against durations it knows. The OpenSees
child process keeps its own :func:`time.perf_counter`."""


def _ground(seconds: float):
    from stst.motions import integrate, synthetic_motion

    return integrate(synthetic_motion(seed=0, duration=max(seconds, 0.05)))


def _cdm(seconds: float) -> tuple[Callable[[], None], int]:
    from stst.integrators import CentralDifference
    from stst.structure import paper_frame

    steps = int(seconds * 2048)
    cdm = CentralDifference(paper_frame(), 1 / 2048)
    ag = np.sin(np.arange(steps) * 0.01).tolist()

    def run() -> None:
        cdm.reset()
        for a in ag:
            cdm.step(a, 0.0)

    return run, steps


def _table(controller: str) -> Callable[[float], tuple[Callable[[], None], int]]:
    def case(seconds: float) -> tuple[Callable[[], None], int]:
        from stst.control import PAPER_PID_GAINS, TABLE1_GAINS, make_controller
        from stst.table import PAPER_FS_HZ, paper_table
        from stst.tracking import track

        n = int(seconds * PAPER_FS_HZ)
        w = 2 * np.pi * 2.0
        t = np.arange(n) / PAPER_FS_HZ
        d, v, a = 0.002 * np.sin(w * t), 0.002 * w * np.cos(w * t), -0.002 * w**2 * np.sin(w * t)
        gains = TABLE1_GAINS if controller == "tvc" else PAPER_PID_GAINS
        table, ctrl = paper_table(), make_controller(gains, PAPER_FS_HZ)
        return (lambda: track(table, ctrl, d, v, a)), n

    return case


def _specimen(kind: str) -> Callable[[float], tuple[Callable[[], None], int]]:
    def case(seconds: float) -> tuple[Callable[[], None], int]:
        from stst.specimens import LinearTLD, ShallowWaterTLD, paper_measurement_table, paper_tank

        n = int(seconds * 2048)
        acc = (0.1 * np.sin(2 * np.pi * 2.0 * np.arange(n) / 2048)).tolist()
        specimen = {
            "linear-tld": lambda: LinearTLD(paper_tank()),
            "shallow-water-tld": lambda: ShallowWaterTLD(paper_tank()),
            "paper-measurement-table": paper_measurement_table,
        }[kind]()

        def run() -> None:
            specimen.reset(1 / 2048)
            for a in acc:
                specimen.step(0.0, 0.0, a)

        return run, n

    return case


_BENCH_SPECIMEN = {"tld_model": "linear", "measurement": "ideal"}
"""The paper's linear tanks with ideal sensors: the configuration of the recorded benchmarks
(``benchmarks/latest.json``), kept so that the figures stay comparable across versions."""


def _stst(table: str, dt: float) -> Callable[[float], tuple[Callable[[], None], int]]:
    def case(seconds: float) -> tuple[Callable[[], None], int]:
        from stst.experiments.earthquake import run_stst

        ground = _ground(seconds)
        options = {"dt": dt, "table": table, "duration": seconds, **_BENCH_SPECIMEN}
        return (lambda: run_stst(ground, "tvcm-vpf", **options)), int(seconds * 2048)

    return case


def _stt(seconds: float) -> tuple[Callable[[], None], int]:
    from stst.experiments.earthquake import run_stt

    ground = _ground(seconds)
    return (lambda: run_stt(ground, "tvcm-vpf", duration=seconds, **_BENCH_SPECIMEN)), int(seconds * 2048)


CASES: dict[str, tuple[str, Callable[[float], tuple[Callable[[], None], int]]]] = {
    "cdm": ("explicit CDM step, paper frame (3 DOF), Δt = 1/2048 s", _cdm),
    "table-pid": ("table + PID, 2048 Hz", _table("pid")),
    "table-tvc": ("table + TVCM-VPF, 2048 Hz", _table("tvc")),
    "linear-tld": ("linear TLD (10 modes), 2048 Hz", _specimen("linear-tld")),
    "shallow-water-tld": ("shallow-water TLD (40 cells), 2048 Hz", _specimen("shallow-water-tld")),
    "measurement-table": (
        "4 linear tanks on the measurement table, 2048 Hz",
        _specimen("paper-measurement-table"),
    ),
    "stst-ideal": ("STST loop, ideal table, Δt = 1/256 s", _stst("ideal", 1 / 256)),
    "stst-tvc": ("STST loop, TVCM-VPF table, Δt = 1/2048 s", _stst("paper", 1 / 2048)),
    "stt": ("STT of the whole structure (13 DOF), TVCM-VPF", _stt),
}
"""Benchmark cases: name → (description, builder of (callable, controller samples))."""


def run_benchmarks(
    cases: list[str] | None = None,
    seconds: float = 5.0,
    repeat: int = 3,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Time the chosen cases over ``seconds`` of simulated time, best of ``repeat``.

    Parameters
    ----------
    cases : list of str, optional
        Names from :data:`CASES`; all by default.
    seconds : float
        Simulated time per case [s].
    repeat : int
        Repetitions; the fastest is reported.
    progress : callable, optional
        Called as ``progress(done, total)`` after each case.

    Returns
    -------
    list of dict
        Keys ``case``, ``description``, ``samples``, ``seconds`` (wall clock),
        ``samples_per_s``, ``real_time_factor``.

    Examples
    --------
    >>> run_benchmarks(["warp"], seconds=0.1)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: cases: expected names from cdm, table-pid, table-tvc, linear-tld, shallow-water-tld, measurement-table, stst-ideal, stst-tvc, stt, got ['warp']
    """
    names = list(CASES) if cases is None else list(cases)
    unknown = [c for c in names if c not in CASES]
    if unknown:
        raise ParameterError("cases", "names from " + ", ".join(CASES), unknown)
    seconds = check_positive("seconds", seconds)
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ParameterError("repeat", "an integer >= 1", repeat)
    rows = []
    for name in names:
        description, build = CASES[name]
        with warnings.catch_warnings():  # model-validity warnings say nothing about speed
            warnings.simplefilter("ignore")
            run, samples = build(seconds)
            best = np.inf
            for _ in range(repeat):
                start = clock()
                run()
                best = min(best, clock() - start)
        if progress is not None:
            progress(len(rows) + 1, len(names))
        rows.append(
            {
                "case": name,
                "description": description,
                "samples": samples,
                "seconds": best,
                "samples_per_s": samples / best,
                "real_time_factor": samples / 2048 / best,
            }
        )
    return rows


# ---------------------------------------------------------------------------------------------
# The numerical substructure alone: compiled CDM vs OpenSees, and large sparse frames

NS_KEYS = (
    "ns_time_ratio_vs_opensees",
    "ns_max_rel_diff_vs_opensees",
    "large_ns_dofs",
    "large_ns_step_us",
    "large_ns_max_realtime_dofs",
)
"""The top-level keys :func:`ns_benchmarks` adds to ``stst bench --json``."""

NS_DT = 1 / 2048
"""Step of the OpenSees comparison [s]."""

LARGE_NS_DT = 1 / 1024
"""Step of the large-frame measurements [s]: the real-time budget of one step."""

LARGE_NS_DOFS = 10_000

ELCENTRO = "elcentro_1940_ns_peknold_dt002.AT2"

# Large frames: the paper's roof storey (357.5 kg, 586 500 N/m) repeated, 2 % Rayleigh damping.
_STOREY_KG, _STOREY_N_M, _ZETA = 357.5, 586_500.0, 0.02

# Run in a child process (OpenSees prints on exit): the same M, C, K as zeroLength springs and
# dashpots (an Elastic material with damping tangent eta) between the DOFs and to the ground, the
# record as a UniformExcitation, CentralDifference with a once-factorised Linear algorithm; one
# analyze(N) call timed (best of `repeat` fresh models), then one more with a recorder for the roof.
_OPENSEES_CHILD = r"""
import json, os, sys, tempfile, time
import openseespy.opensees as ops

case = json.load(sys.stdin)
M, C, K, ag, dt = case["M"], case["C"], case["K"], case["ag"], case["dt"]
n = len(M)

def build():
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    ops.node(0, 0.0)
    ops.fix(0, 1)
    for i in range(n):
        ops.node(i + 1, 0.0)
        ops.mass(i + 1, M[i][i])
    links = [(0, i + 1, sum(K[i]), sum(C[i])) for i in range(n)]
    links += [(i + 1, j + 1, -K[i][j], -C[i][j]) for i in range(n) for j in range(i + 1, n)
              if K[i][j] != 0 or C[i][j] != 0]
    for tag, (a, b, k, c) in enumerate(links, start=1):
        ops.uniaxialMaterial("Elastic", tag, k, c)
        ops.element("zeroLength", tag, a, b, "-mat", tag, "-dir", 1)
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *ag)
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("CentralDifference")
    ops.analysis("Transient")

best = float("inf")
for _ in range(case["repeat"]):
    build()
    start = time.perf_counter()
    ops.analyze(len(ag) - 1, dt)
    best = min(best, time.perf_counter() - start)
build()
path = os.path.join(tempfile.mkdtemp(), "roof.out")
ops.recorder("Node", "-file", path, "-precision", 17, "-time", "-node", n, "-dof", 1, "disp")
ops.analyze(len(ag) - 1, dt)
ops.wipe()
with open(path) as f:
    rows = [[float(x) for x in line.split()] for line in f if line.strip()]
json.dump({"seconds": best, "roof": [r[1] for r in rows], "time": [r[0] for r in rows]}, sys.stdout)
"""


def _motions_dir() -> Path:
    shared = os.environ.get("STST_SHARED")
    root = Path(shared) if shared else Path(__file__).resolve().parents[3] / "shared"
    return root / "data" / "motions"


def _opensees_comparison(repeat: int) -> dict:
    """Compiled CDM vs OpenSees' CentralDifference: paper frame, El Centro, Δt = 1/2048 s."""
    from stst.kernels.cdm import cdm_arrays, cdm_run
    from stst.motions import integrate, load_motion
    from stst.structure import paper_frame

    record = _motions_dir() / ELCENTRO
    if not record.is_file():
        return {"ns_note": f"record {record} not found (set STST_SHARED to the shared/ folder)"}
    probe = subprocess.run(
        [sys.executable, "-c", "import openseespy.opensees"], capture_output=True, text=True
    )
    if probe.returncode != 0:
        return {"ns_note": "openseespy not available: " + probe.stderr.strip()[-200:]}
    kin = integrate(load_motion(record))
    n_steps = int(round(kin.duration / NS_DT)) + 1
    ag = kin.at(np.arange(n_steps) * NS_DT)[0]
    frame = paper_frame()
    case = {"M": frame.M.tolist(), "C": frame.C.tolist(), "K": frame.K.tolist(), "ag": ag.tolist()}
    case.update(dt=NS_DT, repeat=repeat)
    child = subprocess.run(
        [sys.executable, "-c", _OPENSEES_CHILD], input=json.dumps(case), capture_output=True, text=True
    )
    if child.returncode != 0:
        return {"ns_note": "OpenSees run failed: " + child.stderr.strip()[-300:]}
    result = json.loads(child.stdout)
    theirs = np.concatenate([[0.0], result["roof"]])
    arrays = cdm_arrays(frame, NS_DT)
    roof = frame.interface_dof

    def ours() -> np.ndarray:  # OpenSees' start-up d_{-1} = d_0, so that the difference is arithmetic
        return cdm_run(arrays, ag, dofs=[roof], start="constant")[:, 0]

    ours()  # compile (or load the cache) outside the timing
    best = np.inf
    for _ in range(repeat):
        start = clock()
        mine = ours()
        best = min(best, clock() - start)
    if theirs.size != mine.size:
        return {"ns_note": f"OpenSees recorded {theirs.size} samples, we {mine.size}"}
    return {
        "ns_time_ratio_vs_opensees": best / result["seconds"],
        "ns_max_rel_diff_vs_opensees": float(np.max(np.abs(mine - theirs)) / np.max(np.abs(theirs))),
        "ns_steps": int(n_steps - 1),
        "ns_seconds_ours": best,
        "ns_seconds_opensees": result["seconds"],
        "ns_note": None,
    }


def _large_frame_step_us(n_dof: int, min_steps: int = 200, seconds: float = 0.25) -> float:
    """Median wall time [µs] of one compiled CDM step with the interface force, n-storey frame."""
    from stst.kernels.cdm import cdm_arrays, cdm_step_tridiagonal_ground
    from stst.structure import uniform_shear_frame

    frame = uniform_shear_frame(n_dof, _STOREY_KG, _STOREY_N_M, damping_ratio=_ZETA)
    arrays = cdm_arrays(frame, LARGE_NS_DT)
    tri, Mi, k = arrays.tri, arrays.Mi, arrays.interface_dof
    d, d_prev, out = np.zeros(n_dof), np.zeros(n_dof), np.zeros(n_dof)
    w = 2 * np.pi * 2.0 * LARGE_NS_DT
    cdm_step_tridiagonal_ground(*tri, Mi, 0.0, k, 0.0, d, d_prev, out)  # compile / load the cache
    times = []
    i = 0
    timer = clock  # the module's timer, bound once outside the timed steps
    spent = 0.0
    while i < min_steps or spent < seconds:
        ag, fe = np.sin(w * i), 10.0 * np.cos(w * i)  # a 2 Hz ground motion and interface force
        start = timer()
        cdm_step_tridiagonal_ground(*tri, Mi, ag, k, fe, d, d_prev, out)
        elapsed = timer() - start
        times.append(elapsed)
        spent += elapsed
        d_prev, d, out = d, out, d_prev
        i += 1
        if i >= 20 * min_steps:
            break
    return float(np.median(times) * 1e6)


def _max_realtime_dofs(budget_us: float, start: int = LARGE_NS_DOFS, grid: float = 0.05) -> tuple[int, dict]:
    """Largest frame whose median step is under ``budget_us``: doubling, then bisection to ``grid``."""
    measured: dict[int, float] = {}

    def fits(n: int) -> bool:
        measured[n] = _large_frame_step_us(n, min_steps=100, seconds=0.15)
        return measured[n] < budget_us

    low, high = 0, start
    while fits(high):
        low, high = high, 2 * high
        if high > 50_000_000:
            return low, measured
    while low and high - low > grid * low:
        mid = int(round((low + high) / 2, -3))
        if mid in (low, high):
            break
        if fits(mid):
            low = mid
        else:
            high = mid
    return low, measured


def ns_benchmarks(repeat: int = 3, search: bool = True) -> dict:
    """The numerical-substructure keys of ``stst bench --json`` (see :data:`NS_KEYS`).

    * ``ns_time_ratio_vs_opensees`` — wall time of our compiled :func:`stst.kernels.cdm.cdm_run`
      over OpenSees' ``analyze(N)`` with ``CentralDifference``, the paper's frame (M, C, K as
      printed) under the whole El Centro record resampled linearly to Δt = 1/2048 s, best of
      ``repeat``; model building and numba compilation excluded on both sides. Target ≤ 0.1.
    * ``ns_max_rel_diff_vs_opensees`` — max |d_ours − d_OpenSees| / max |d_OpenSees| of the roof,
      both started with d_{−1} = d_0 (OpenSees' start-up). Target ≤ 1e-8.
    * ``large_ns_dofs``, ``large_ns_step_us`` — the median time of one compiled CDM step with
      the interface force of a 10,000-storey sparse shear frame at Δt = 1/1024 s, per Python call.
    * ``large_ns_max_realtime_dofs`` — the largest such frame whose median step stays under
      Δt = 1/1024 s (sizes doubled from 10,000, then bisected to 5 %). Target ≥ 100,000.

    A part that cannot run gives ``None`` and says why in ``ns_note`` (the record or openseespy
    missing) or ``large_ns_note`` (numba missing).

    Parameters
    ----------
    repeat : int
        Repetitions of the OpenSees comparison; the fastest is kept on each side.
    search : bool
        Also search the largest real-time frame (some ten seconds).

    Returns
    -------
    dict
        The :data:`NS_KEYS`, the notes, and details: ``ns_steps``, ``ns_seconds_ours``,
        ``ns_seconds_opensees``, ``large_ns_dt_s``, ``large_ns_search_us`` (size → µs).

    Examples
    --------
    >>> "large_ns_max_realtime_dofs" in NS_KEYS
    True
    >>> r = ns_benchmarks(repeat=1, search=False)   # doctest: +SKIP
    >>> r["ns_time_ratio_vs_opensees"] < 0.1, r["ns_max_rel_diff_vs_opensees"] < 1e-8   # doctest: +SKIP
    (True, True)
    """
    result: dict = dict.fromkeys(NS_KEYS)
    try:
        import stst.kernels.cdm  # noqa: F401  (numba)
    except ImportError as exc:
        result["ns_note"] = result["large_ns_note"] = str(exc)
        return result
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result.update(_opensees_comparison(repeat))
        result["large_ns_dofs"] = LARGE_NS_DOFS
        result["large_ns_step_us"] = _large_frame_step_us(LARGE_NS_DOFS)
        result["large_ns_dt_s"] = LARGE_NS_DT
        if search:
            best, measured = _max_realtime_dofs(LARGE_NS_DT * 1e6)
            result["large_ns_max_realtime_dofs"] = best
            result["large_ns_search_us"] = {str(n): t for n, t in sorted(measured.items())}
        result["large_ns_note"] = None
    return result


LOOP_KEYS = (
    "realtime_factor",
    "realtime_factor_shallow_water",
    "speedup_vs_reference",
    "fast_vs_reference_max_rel_diff",
)
"""The whole-loop keys of ``stst bench --json`` (:func:`loop_benchmarks`)."""

LOOP_SECONDS = 60.0
"""Length of the paper's STST that :func:`loop_benchmarks` times [s]."""


def _paper_stst(specimen, engine: str):
    from stst.control import TABLE1_GAINS, make_controller
    from stst.hybrid import HybridTest
    from stst.structure import paper_frame
    from stst.table import PAPER_FS_HZ, paper_table

    controller = make_controller(TABLE1_GAINS, PAPER_FS_HZ)
    return HybridTest(paper_frame(), specimen, paper_table(), controller, dt=1 / PAPER_FS_HZ, engine=engine)


def _best_run(test, ground, repeat: int):
    best, result = np.inf, None
    for _ in range(repeat):
        start = clock()
        result = test.run(ground, duration=LOOP_SECONDS)
        best = min(best, clock() - start)
    return best, result


def _max_rel_diff(a, b) -> float:
    worst = 0.0
    for group in ("fast", "slow"):
        for name, (values, _) in a[group].signals.items():
            other = b[group].signals[name][0]
            scale = max(float(np.max(np.abs(values))), np.finfo(float).tiny)
            worst = max(worst, float(np.max(np.abs(values - other))) / scale)
    return worst


def loop_benchmarks(repeat: int = 3) -> dict:
    """The whole-loop keys of ``stst bench --json`` (see :data:`LOOP_KEYS`).

    * ``realtime_factor`` — 60 s of the paper's STST (TVCM-VPF with Table 1's gains; the paper's
      specimen: 4 linear tanks of 10 modes on the measurement table, × 6; Δt = 1/2048 s,
      fs = 2048 Hz) under a seeded synthetic motion, over the wall time of ``HybridTest.run``
      (compiled loop, compilation excluded, best of ``repeat``). Target ≥ 1000.
    * ``realtime_factor_shallow_water`` — the same with the shallow-water tank on 40 cells
      (compiled too). Target ≥ 200.
    * ``speedup_vs_reference`` — wall time of the Python reference loop over the compiled one on
      the paper's run; ``fast_vs_reference_max_rel_diff`` — the largest difference of any signal
      between the two, relative to the signal's peak. Target ≤ 1e-12.

    Without numba the compiled keys are None and ``loop_note`` says why.

    Parameters
    ----------
    repeat : int
        Repetitions of the compiled runs; the fastest is kept (the reference run is timed once).

    Returns
    -------
    dict
        The :data:`LOOP_KEYS`, ``loop_note``, ``loop_seconds_compiled``, ``loop_seconds_reference``,
        ``loop_seconds_shallow_water``.

    Examples
    --------
    >>> "realtime_factor" in LOOP_KEYS
    True
    >>> loop_benchmarks(repeat=1)["realtime_factor"] > 1   # doctest: +SKIP
    True
    """
    from stst.experiments.earthquake import paper_specimen
    from stst.kernels import numba_or_none
    from stst.specimens import ShallowWaterTLD, paper_measurement_table, paper_tank

    result: dict = dict.fromkeys(LOOP_KEYS)
    result["loop_note"] = None
    ground = _ground(LOOP_SECONDS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shallow = paper_measurement_table(ShallowWaterTLD(paper_tank(), n_cells=40), subtract_shells=True)
        shallow_test = _paper_stst(shallow, "auto")
        shallow_test.run(ground, duration=min(1.0, LOOP_SECONDS))  # compile outside the timing
        seconds, _ = _best_run(shallow_test, ground, repeat)
        result["realtime_factor_shallow_water"] = LOOP_SECONDS / seconds
        result["loop_seconds_shallow_water"] = seconds
        if numba_or_none() is None:
            result["loop_note"] = "numba is not installed: pip install 'stst[fast]'"
            return result
        compiled = _paper_stst(paper_specimen(**_BENCH_SPECIMEN), "compiled")
        compiled.run(
            ground, duration=min(1.0, LOOP_SECONDS)
        )  # compile (or load the cache) outside the timing
        fast_seconds, fast = _best_run(compiled, ground, repeat)
        slow_seconds, slow = _best_run(_paper_stst(paper_specimen(**_BENCH_SPECIMEN), "python"), ground, 1)
    result["realtime_factor"] = LOOP_SECONDS / fast_seconds
    result["speedup_vs_reference"] = slow_seconds / fast_seconds
    result["fast_vs_reference_max_rel_diff"] = _max_rel_diff(slow, fast)
    result["loop_seconds_compiled"] = fast_seconds
    result["loop_seconds_reference"] = slow_seconds
    return result


MONITOR_KEYS = (
    "monitor_overhead_pct",
    "monitor_tap_pct",
    "realtime_factor_monitored",
    "realtime_factor_unmonitored",
    "monitor_frames_dropped",
    "monitor_page_server",
)
"""The monitor's keys of ``stst bench --json`` (:func:`monitor_benchmark`)."""

MONITOR_SECONDS = 10.0
"""Length of the run :func:`monitor_benchmark` times [s]."""

MONITOR_REPEAT = 7
"""Runs of each kind ``stst bench`` times for :func:`monitor_benchmark` at least (the fastest counts: runs
of the same loop on a 2-vCPU virtual machine differ by up to 20 %, the monitor costs some 2 %)."""


def monitor_benchmark(repeat: int = 3) -> dict:
    """The loop's cost of the live monitor (:mod:`stst.monitor`): ``monitor_overhead_pct`` and the two factors.

    10 s of the paper's STST on the Python loop (the loop the monitor taps),
    unpaced, without an observer and with the monitor attached as ``stst run
    --monitor`` attaches it: a :class:`~stst.monitor.LoopTap` offering its
    frames to a started :class:`~stst.monitor.process.PageProcess`, whose
    child process builds the page's state and serves it (Bokeh). Without
    Bokeh (the ``monitor`` extra) a thread of this process takes the frames
    from a :class:`~stst.monitor.FrameBuffer` and builds the state, and
    ``monitor_page_server`` is False. No browser is attached (one on the same
    two cores competes with the loop for them, whatever the loop runs).
    ``repeat`` runs of each, in pairs (the order alternating from pair to
    pair), after a 1 s run that compiles the specimen's kernels; the fastest
    run of each counts (a shared host only ever adds time: runs of the same
    loop on a 2-vCPU virtual machine differ by up to 20 %, and by a factor 2
    when the host is busy).

    ``realtime_factor_monitored`` and ``realtime_factor_unmonitored`` are
    simulated over wall seconds; ``monitor_overhead_pct`` = 100·(unmonitored /
    monitored factor − 1), target ≤ 5. ``monitor_tap_pct`` is the part spent
    in the tap's calls, in the loop's thread (timed), over the unmonitored
    run's time (the fastest of each); ``monitor_frames_dropped`` the frames
    the page's socket had no room for in the last monitored run.

    Examples
    --------
    >>> sorted(monitor_benchmark(repeat=1))   # doctest: +SKIP
    ['monitor_frames_dropped', 'monitor_overhead_pct', 'monitor_page_server', 'monitor_tap_pct', \
'realtime_factor_monitored', 'realtime_factor_unmonitored']
    """
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ParameterError("repeat", "an integer >= 1", repeat)
    from stst.experiments.earthquake import paper_specimen
    from stst.monitor import LoopTap

    try:
        from stst.monitor.page import require_bokeh

        require_bokeh()
        page_server = True
    except ImportError:
        page_server = False
    ground = _ground(MONITOR_SECONDS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        test = _paper_stst(paper_specimen(**_BENCH_SPECIMEN), "python")
        test.run(ground, duration=1.0)  # compiled kernels of the specimen: not timed
        plain, tapped, in_tap = [], [], []  # wall seconds of each run, and of the tap's calls
        for i in range(repeat):
            for monitored in (False, True) if i % 2 == 0 else (True, False):
                if not monitored:
                    start = clock()
                    test.run(ground, duration=MONITOR_SECONDS)
                    plain.append(clock() - start)
                    continue
                with _monitor_attached(test, page_server) as sink:
                    tap = _TimedTap(LoopTap(sink, test))
                    start = clock()
                    test.run(ground, duration=MONITOR_SECONDS, observer=tap)
                    tapped.append(clock() - start)
                    in_tap.append(tap.seconds)
                dropped = sink.dropped
    return {
        "monitor_overhead_pct": 100.0 * (min(tapped) / min(plain) - 1.0),
        "monitor_tap_pct": 100.0 * min(in_tap) / min(plain),
        "realtime_factor_monitored": MONITOR_SECONDS / min(tapped),
        "realtime_factor_unmonitored": MONITOR_SECONDS / min(plain),
        "monitor_frames_dropped": dropped,
        "monitor_page_server": page_server,
    }


class _TimedTap:
    """A tap that adds up the time the loop spends in it (for :func:`monitor_benchmark`)."""

    def __init__(self, tap):
        self.tap, self.seconds = tap, 0.0

    def __call__(self, *args) -> None:
        start = clock()
        self.tap(*args)
        self.seconds += clock() - start


@contextlib.contextmanager
def _monitor_attached(test, page_server: bool):
    """Where :func:`monitor_benchmark`'s tap sends its frames: a started page process, or a state built here."""
    limits = getattr(test.table, "limits", None)
    if page_server:
        from stst.monitor.process import PageProcess

        page = PageProcess(fs=test.fs, limits=limits)
        page.start()
        try:
            time.sleep(0.5)  # the child's start-up settles (Tornado's and Bokeh's first tasks): not timed
            yield page
        finally:
            page.stop()
        return
    import threading

    from stst.monitor import FrameBuffer, MonitorState

    buffer, state, stop = FrameBuffer(), MonitorState(test.fs, limits), threading.Event()

    def consume() -> None:
        while not stop.is_set():
            if (frame := buffer.take(timeout=0.05)) is not None:
                state.consume(frame)

    thread = threading.Thread(target=consume, daemon=True)
    thread.start()
    try:
        yield buffer
    finally:
        stop.set()
        thread.join()
