"""Figures like the paper's Figures 7–11 and the Δt study, drawn from results (matplotlib, imported lazily).

Every function returns a :class:`matplotlib.figure.Figure` and draws nothing
unless asked; :func:`save` writes a figure atomically as PNG.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, 1, 200)
>>> fig = overlay(t, [("displacement", "mm", np.sin(6 * t), np.sin(6 * t - 0.1))], "command", "response")
>>> len(fig.axes)
2
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stst.errors import Described, ParameterError, check_positive
from stst.results import atomic_path

__all__ = ["overlay", "strong_motion_window", "dt_study_figure", "stability_figure", "save", "import_pyplot"]


def import_pyplot():
    """Import :mod:`matplotlib.pyplot`, on the non-interactive Agg backend unless one was chosen.

    Matplotlib is imported only when a figure is drawn, so that the rest of
    :mod:`stst` imports without it.

    Returns
    -------
    module
        :mod:`matplotlib.pyplot`.

    Raises
    ------
    ImportError
        If matplotlib is not installed (saying how to install it).

    Examples
    --------
    >>> plt = import_pyplot()
    >>> plt.__name__
    'matplotlib.pyplot'
    >>> fig, ax = plt.subplots()
    >>> plt.close(fig)
    """
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("plots need matplotlib: pip install matplotlib") from err
    return plt


def strong_motion_window(
    time: np.ndarray,
    signal: np.ndarray,
    fraction: tuple[float, float] = (0.05, 0.95),
    max_duration: float = 10.0,
) -> tuple[float, float]:
    """The strong-motion window of a record: where its cumulative energy ∫a² dt rises from 5 % to 95 %.

    This is the significant duration of an Arias-intensity curve. A window longer
    than ``max_duration`` is cut to ``max_duration`` around the peak of
    ``|signal|``, kept inside the 5–95 % window, so that a zoomed panel stays
    readable.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times [s], increasing.
    signal : numpy.ndarray
        The signal on ``time`` (usually the ground acceleration); non-finite
        samples count as zero.
    fraction : (float, float)
        The cumulative-energy fractions that open and close the window.
    max_duration : float
        The longest window returned [s].

    Returns
    -------
    (float, float)
        Start and end of the window [s]; the whole record (up to
        ``max_duration``) when the signal is identically zero.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 40, 0.01)
    >>> a = np.exp(-((t - 15) / 2) ** 2) * np.sin(2 * np.pi * 2 * t)
    >>> [round(x, 1) for x in strong_motion_window(t, a)]  # ±1.645 σ of the energy envelope
    [13.4, 16.6]
    >>> [round(x, 2) for x in strong_motion_window(t, a, max_duration=2.0)]  # centred on the peak
    [14.12, 16.12]
    """
    t = np.asarray(time, dtype=float)
    a = np.asarray(signal, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError("time", "a 1-D array of at least 2 samples", Described(f"shape {t.shape}"))
    if a.shape != t.shape:
        raise ParameterError(
            "signal", f"an array of shape {t.shape} like time", Described(f"shape {a.shape}")
        )
    lo, hi = (float(f) for f in fraction)
    if not 0.0 <= lo < hi <= 1.0:
        raise ParameterError("fraction", "(low, high) with 0 <= low < high <= 1", fraction)
    max_duration = check_positive("max_duration", max_duration)
    a = np.where(np.isfinite(a), a, 0.0)
    energy = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] ** 2 + a[:-1] ** 2) * np.diff(t))])
    total = energy[-1]
    if not total > 0.0:
        return float(t[0]), float(min(t[-1], t[0] + max_duration))
    start = float(t[np.searchsorted(energy, lo * total, side="left")])
    end = float(t[min(np.searchsorted(energy, hi * total, side="left"), t.size - 1)])
    if end <= start:  # all the energy in one step
        k = int(np.searchsorted(t, start))
        start, end = float(t[max(k - 1, 0)]), float(t[min(k + 1, t.size - 1)])
    if end - start > max_duration:
        peak = float(t[np.argmax(np.abs(a))])
        start = float(np.clip(peak - 0.5 * max_duration, start, end - max_duration))
        end = start + max_duration
    return start, end


def _limits(arrays, mask: np.ndarray) -> tuple[float, float] | None:
    """y-limits with a 5 % margin covering the finite values of ``arrays`` where ``mask``; None if none."""
    values = np.concatenate([np.asarray(x, dtype=float)[mask] for x in arrays])
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None
    lo, hi = float(values.min()), float(values.max())
    margin = 0.05 * (hi - lo) if hi > lo else (0.05 * abs(hi) or 1.0)
    return lo - margin, hi + margin


def overlay(
    time: np.ndarray,
    panels: list[tuple[str, str, np.ndarray, np.ndarray]],
    reference_label: str,
    value_label: str,
    title: str = "",
    zoom: tuple[float, float] | None = None,
    abort: tuple[float, str] | None = None,
):
    """Reference vs value, one panel per quantity, each with the error below it.

    The legend sits below the panels, outside every axes, so it never hides a trace.

    Parameters
    ----------
    time : numpy.ndarray
        Time [s].
    panels : list of (name, unit, reference, value)
        One entry per quantity, arrays on ``time``.
    reference_label, value_label : str
        Legend entries (e.g. ``'command'``, ``'response'``, or ``'STT'``, ``'STST'``).
    title : str
        Figure title (the caller adds the paper's figure number).
    zoom : (float, float), optional
        A time window [s], e.g. from :func:`strong_motion_window`: each quantity
        gets a second column showing only that window (y-limits from the data in
        it), and the window is shaded on the full history.
    abort : (float, str), optional
        Time [s] at which the test was aborted and why: the title gets the note
        ``'aborted at t = 12.34 s: stroke limit'``, a dashed vertical line marks
        the time, and the y-limits come from the data before it, so a diverging
        tail does not flatten the rest. Nothing is drawn past the last sample.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 30, 0.01)
    >>> d = np.sin(t) * np.exp(-((t - 12) / 4) ** 2)
    >>> len(overlay(t, [("d", "mm", d, d), ("a", "m/s²", d, d)], "STT", "STST").axes)
    4
    >>> fig = overlay(t, [("d", "mm", d, 1.01 * d)], "STT", "STST", zoom=strong_motion_window(t, d),
    ...               abort=(25.0, "stroke limit"))
    >>> len(fig.axes), fig.get_suptitle().splitlines()[-1]
    (4, 'aborted at t = 25.00 s: stroke limit')
    """
    plt = import_pyplot()
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError("time", "a 1-D array of at least 2 samples", Described(f"shape {t.shape}"))
    if not panels:
        raise ParameterError("panels", "at least one (name, unit, reference, value)", panels)
    if zoom is not None:
        z0, z1 = (float(x) for x in zoom)
        if not (z0 < z1 and z0 < t[-1] and z1 > t[0]):
            raise ParameterError(
                "zoom", f"(start, end) with start < end overlapping {t[0]:g}–{t[-1]:g} s", zoom
            )
        z0, z1 = max(z0, float(t[0])), min(z1, float(t[-1]))
    before = np.ones(t.size, dtype=bool)
    notes = [title] if title else []
    if abort is not None:
        t_abort, reason = float(abort[0]), str(abort[1])
        before = t <= t_abort
        if not before.any():
            before[0] = True
        notes.append(f"aborted at t = {t_abort:.2f} s" + (f": {reason}" if reason else ""))

    n_cols = 1 if zoom is None else 2
    fig, axes = plt.subplots(
        2 * len(panels),
        n_cols,
        figsize=(8 if zoom is None else 13, 2.6 * len(panels) + 1.2),
        squeeze=False,
        sharex="col",
        layout="constrained",
        gridspec_kw={"height_ratios": [3, 1] * len(panels), "width_ratios": [1] if zoom is None else [3, 2]},
    )
    windows = [(float(t[0]), float(t[-1]))] + ([] if zoom is None else [(z0, z1)])
    for col, (w0, w1) in enumerate(windows):
        # the samples in the window, plus one each side so the traces reach its edges
        k0 = max(int(np.searchsorted(t, w0, side="right")) - 1, 0)
        k1 = min(int(np.searchsorted(t, w1, side="left")) + 1, t.size)
        sl = slice(k0, k1)
        shown = before[sl] & (t[sl] >= w0) & (t[sl] <= w1)
        if not shown.any():
            shown = np.ones(k1 - k0, dtype=bool)
        for j, (name, unit, reference, value) in enumerate(panels):
            reference = np.asarray(reference, dtype=float)
            value = np.asarray(value, dtype=float)
            error = value - reference
            top, bottom = axes[2 * j, col], axes[2 * j + 1, col]
            top.plot(t[sl], reference[sl], color="k", lw=1.0, label=reference_label)
            top.plot(t[sl], value[sl], color="tab:red", lw=0.8, ls="--", label=value_label)
            bottom.plot(
                t[sl], error[sl], color="tab:blue", lw=0.7, label=f"{value_label} − {reference_label}"
            )
            for ax, arrays in ((top, (reference[sl], value[sl])), (bottom, (error[sl],))):
                ax.set_xlim(w0, w1)
                limits = _limits(arrays, shown)
                if limits is not None:
                    ax.set_ylim(*limits)
                ax.grid(alpha=0.3)
                if zoom is not None and col == 0:
                    ax.axvspan(z0, z1, color="0.85", alpha=0.5, lw=0, zorder=0)
                if abort is not None and w0 <= t_abort <= w1:
                    ax.axvline(t_abort, color="0.3", ls="--", lw=1.2, zorder=3)
            if col == 0:
                top.set_ylabel(f"{name} [{unit}]")
                bottom.set_ylabel(f"error [{unit}]", fontsize=8)
        axes[-1, col].set_xlabel("time [s]" if col == 0 else f"time [s], zoom {w0:.1f}–{w1:.1f} s")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += axes[1, 0].get_lines()[:1]
    labels += [f"error ({value_label} − {reference_label})"]
    if zoom is not None:
        handles.append(plt.Rectangle((0, 0), 1, 1, color="0.85", alpha=0.5, lw=0))
        labels.append("zoomed window")
    if abort is not None:
        handles.append(plt.Line2D([], [], color="0.3", ls="--", lw=1.2))
        labels.append("abort")
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8, frameon=False)
    if notes:
        fig.suptitle("\n".join(notes), fontsize=10)
    return fig


def dt_study_figure(rows: list[dict]):
    """Normalised RMS error of the roof response against Δt, per target kind and table, and per integrator (log-log).

    Parameters
    ----------
    rows : list of dict
        Output of :func:`stst.experiments.dt_study.dt_study` (a row without an
        ``integrator`` is the CDM's): a line per integrator, target kind and table.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> rows = [{"dt_s": d, "targets": "explicit", "table": "ideal", "roof_displacement_nrmse_pct": 100 * d,
    ...          "roof_acceleration_nrmse_pct": 90 * d} for d in (0.001, 0.002)]
    >>> len(dt_study_figure(rows).axes)
    2
    >>> rows += [{**r, "integrator": "cr"} for r in rows]
    >>> [t.get_text() for t in dt_study_figure(rows).legends[0].get_texts()]
    ['explicit targets, ideal table', 'cr, explicit targets, ideal table']
    """
    plt = import_pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.0), sharex=True, layout="constrained")

    def integrator(r):
        return r.get("integrator", "cdm")

    keys = sorted({(integrator(r) != "cdm", integrator(r), r["table"], r["targets"]) for r in rows})
    styles = {"explicit": "-o", "displacement": "--s"}
    for other, name, table, targets in keys:
        sel = sorted(
            (r for r in rows if (integrator(r), r["table"], r["targets"]) == (name, table, targets)),
            key=lambda r: r["dt_s"],
        )
        dt = [r["dt_s"] for r in sel]
        label = f"{name}, {targets} targets, {table} table" if other else f"{targets} targets, {table} table"
        for ax, key in zip(axes, ("roof_displacement_nrmse_pct", "roof_acceleration_nrmse_pct"), strict=True):
            ax.loglog(
                dt,
                [np.nan if r[key] is None else r[key] for r in sel],  # an aborted run: a gap
                ":^" if other else styles.get(targets, "-"),
                ms=4,
                label=label,
            )
    for ax, name in zip(axes, ("roof displacement", "roof acceleration"), strict=True):
        ax.set_xlabel("integration step Δt [s]")
        ax.set_ylabel(f"NRMSE of {name} [%]")
        ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside lower center", ncols=min(len(labels), 3), fontsize=7, frameon=False
    )
    fig.suptitle("STST error against the exact whole structure", fontsize=10)
    return fig


def stability_figure(latencies, damping_ratios, growth_rate, title: str = "STST loop stability"):
    """A map of the loop's growth rate [1/s] over command latency and sloshing damping.

    Parameters
    ----------
    latencies : sequence of int
        Command latencies [samples] (rows of ``growth_rate``).
    damping_ratios : sequence of float
        Sloshing damping ratios (columns).
    growth_rate : numpy.ndarray
        ln(ρ)·fs per cell; blue decays, red grows.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> len(stability_figure([0, 4], [0.01, 0.05], np.array([[0.1, -0.2], [0.2, -0.1]])).axes)
    2
    """
    plt = import_pyplot()
    rate = np.asarray(growth_rate, dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4))
    limit = float(np.max(np.abs(rate))) or 1.0
    image = ax.pcolormesh(
        np.arange(len(damping_ratios) + 1),
        np.arange(len(latencies) + 1),
        rate,
        cmap="RdBu_r",
        vmin=-limit,
        vmax=limit,
    )
    ax.set_xticks(np.arange(len(damping_ratios)) + 0.5, [f"{100 * z:g}" for z in damping_ratios])
    ax.set_yticks(np.arange(len(latencies)) + 0.5, [str(L) for L in latencies])
    ax.set_xlabel("sloshing damping ratio [%]")
    ax.set_ylabel("command latency [samples]")
    ax.set_title(f"{title} (growth rate [1/s])", fontsize=10)
    fig.colorbar(image, ax=ax)
    fig.tight_layout()
    return fig


def save(fig, path: str | Path, dpi: int = 150) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically, close it, and return the path.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> fig = overlay(np.arange(3.0), [("d", "m", np.zeros(3), np.ones(3))], "a", "b")
    >>> save(fig, pathlib.Path(tempfile.mkdtemp()) / "f.png").suffix
    '.png'
    """
    plt = import_pyplot()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path
