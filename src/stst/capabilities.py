"""What each engine runs: the feature × engine table of ``docs/architecture.md``, found by asking the engines.

A *feature* is one setting of a test description (an integrator, a specimen model, a
table, a compensation block, …), applied to the paper's STST (:data:`BASE`). For each
feature the test is built (:func:`stst.config.build`) and each *engine* is asked whether
it takes it, with the same check it makes before a run:

``Python``
    the reference loop (:class:`~stst.hybrid.HybridTest`, ``engine="python"``): runs every
    test it builds;
``compiled``
    the compiled loop (:func:`stst.kernels.runner.compiled_refusal`: a block with no compiled
    form), whatever is installed;
``stability map``
    the linear one-step map (:func:`stst.config.linearised.loop_matrix_of`);
``real time``
    the table side of a real-time test (:class:`~stst.realtime.tableside.TableSide`); the
    client integrates with the configured integrator;
``C export``
    ``stst export c`` (:func:`stst.export.c_source.config_c_source`).

An engine that refuses gives its reason, which the table shows. Nothing is run and no
socket is opened, so the table is the same on every machine.

Examples
--------
>>> refusals({"test": {"integrator": "chang"}})["compiled"]
'the integrator Chang has no compiled kernel'
>>> refusals({})["real time"] is None
True
"""

from __future__ import annotations

import copy
import warnings
from typing import Any

from stst.errors import ParameterError

__all__ = ["ENGINES", "BASE", "FEATURES", "refusals", "feature_table", "feature_markdown"]

ENGINES = ("Python", "compiled", "stability map", "real time", "C export")
"""The engines of the table, in its column order."""

BASE: dict[str, Any] = {
    "test": {"dt_s": 1 / 2048, "duration_s": 0.25},
    "structure": {"preset": "paper-frame"},
    "specimen": {"model": "linear-tld", "units_on_table": 4, "force_scale": 6.0},
    "table": {"kind": "paper"},
    "controller": {"kind": "tvc"},
    "motion": {"synthetic": True},
}
"""The paper's STST (TVCM-VPF, 4 linear tanks × 6) at Δt = 1/fs, a synthetic motion: what a feature changes."""


class _Section(dict):
    """A section that replaces :data:`BASE`'s instead of changing some of its keys."""


_SHEAR = _Section(masses_kg=[2000.0] * 20, stiffnesses_n_m=[2.0e7] * 20, sparse=True)

FEATURES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("integrator", "explicit CDM (the paper's)", {}),
    ("integrator", "explicit Newmark", {"test": {"integrator": "newmark-explicit"}}),
    ("integrator", "Chang", {"test": {"integrator": "chang"}}),
    ("integrator", "CR", {"test": {"integrator": "cr"}}),
    ("integrator", "KR-α", {"test": {"integrator": "kr-alpha"}}),
    ("integrator", "Newmark average acceleration", {"test": {"integrator": "newmark-average"}}),
    ("numerical substructure", "the paper's frame (dense M, C, K)", {}),
    ("numerical substructure", "a shear frame, sparse matrices", {"structure": _SHEAR}),
    ("specimen", "linear TLD", {}),
    ("specimen", "linear TLD, amplitude-dependent damping", {"specimen": {"amplitude_damping": 0.5}}),
    ("specimen", "shallow-water TLD", {"specimen": {"model": "shallow-water-tld"}}),
    ("specimen", "NSD TLD", {"specimen": {"model": "nsd-tld", "amplitude_m": 0.01}}),
    ("specimen", "rigid mass", {"specimen": {"model": "rigid-mass", "mass_kg": 50.0}}),
    (
        "specimen",
        "oscillator on the table",
        {"specimen": {"model": "oscillator", "mass_kg": 50.0, "stiffness_n_m": 2.0e4}},
    ),
    ("specimen", "force measurement table", {"specimen": {"measurement_table": True}}),
    (
        "specimen",
        "measurement-table sensor noise",
        {"specimen": {"measurement_table": True, "accel_noise_std_m_s2": 0.01}},
    ),
    ("table", "servo table (the paper's plant)", {}),
    ("table", "ideal table", {"table": {"kind": "ideal"}, "controller": None}),
    ("controller", "TVCM-VPF", {}),
    ("controller", "PID", {"controller": {"kind": "pid"}}),
    ("command", "quadratic profile (Eqs. 5, 9)", {}),
    ("command", "cubic profile", {"test": {"profile": "cubic"}}),
    ("command", "linear profile", {"test": {"profile": "linear"}}),
    ("command", "hold profile", {"test": {"profile": "hold"}}),
    ("command", "latency (2 samples)", {"test": {"latency_samples": 2}}),
    ("command", "lead (7.5 ms)", {"test": {"lead_s": 0.0075}}),
    ("command", "Δt = 8/fs (1/256 s, the real-time rehearsal's)", {"test": {"dt_s": 1 / 256}}),
    (
        "compensation",
        "polynomial",
        {"test": {"compensation": "polynomial", "compensation_options": {"delay": 0.0075}}},
    ),
    (
        "compensation",
        "inverse",
        {"test": {"compensation": "inverse", "compensation_options": {"delay": 0.0075}}},
    ),
    ("compensation", "ATS", {"test": {"compensation": "ats", "compensation_options": {"delay": 0.0075}}}),
)
"""Each feature: (group, name, what it changes in :data:`BASE`; ``None`` removes a section)."""


def _merged(base: dict, change: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in change.items():
        if value is None:
            out.pop(key, None)
        elif isinstance(value, dict) and not isinstance(value, _Section) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(dict(value) if isinstance(value, _Section) else value)
    return out


def _compiled(test) -> str | None:
    from stst.kernels.runner import compiled_refusal

    return compiled_refusal(test.hybrid)


def _stability(test) -> None:
    from stst.config.linearised import loop_matrix_of

    loop_matrix_of(test)


def _real_time(test) -> None:
    from stst.realtime.tableside import TableSide

    TableSide(test.hybrid, test.ground, 1)


def _c_export(test) -> None:
    from stst.export.c_source import config_c_source

    config_c_source(test)


_CHECKS = {"compiled": _compiled, "stability map": _stability, "real time": _real_time, "C export": _c_export}


def refusals(change: dict[str, Any]) -> dict[str, str | None]:
    """Each engine's refusal of :data:`BASE` with ``change`` (None: it runs the test).

    Parameters
    ----------
    change : dict
        Sections and keys to change (``None`` removes a section).

    Returns
    -------
    dict of str to str or None
        Keyed by :data:`ENGINES`.

    Raises
    ------
    ParameterError
        When the changed test does not build.

    Examples
    --------
    >>> refusals({"table": {"kind": "ideal"}, "controller": None})["compiled"] is None
    True
    """
    from stst.config import build, config_from_dict

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # validity notes of the models: the engines are asked, nothing runs
        test = build(config_from_dict(_merged(BASE, change)))
        out: dict[str, str | None] = {"Python": None}
        for engine, check in _CHECKS.items():
            try:
                out[engine] = check(test)
            except ParameterError as refusal:
                out[engine] = str(refusal)
    return out


def feature_table() -> list[tuple[str, str, dict[str, str | None]]]:
    """(group, feature, :func:`refusals`) of every feature of :data:`FEATURES`.

    Examples
    --------
    >>> group, name, found = feature_table()[0]
    >>> group, found["Python"]
    ('integrator', None)
    """
    return [(group, name, refusals(change)) for group, name, change in FEATURES]


def feature_markdown() -> str:
    """The feature × engine table as Markdown: ✓, or ✗ with a note saying why (the engine's own words).

    Examples
    --------
    >>> feature_markdown().splitlines()[0]
    '| group | feature | Python | compiled | stability map | real time | C export |'
    """
    notes: dict[str, int] = {}
    rows = ["| group | feature | " + " | ".join(ENGINES) + " |", "|---|---|" + "---|" * len(ENGINES)]
    for group, name, found in feature_table():
        cells = []
        for engine in ENGINES:
            why = found[engine]
            if why is None:
                cells.append("✓")
            else:
                number = notes.setdefault(why, len(notes) + 1)
                cells.append(f"✗ ({number})")
        rows.append(f"| {group} | {name} | " + " | ".join(cells) + " |")
    rows += ["", "Why an engine refuses:", ""]
    rows += [f"{number}. {why.replace('|', '/')}" for why, number in notes.items()]
    return "\n".join(rows) + "\n"
