"""Stability and accuracy maps of a sweep over two of its parameters (matplotlib, imported lazily).

The stability map colours the growth rate ``ln(ρ)/Δt`` [1/s] of the least
damped free vibration of the loop (ρ: the spectral radius of its one-step map,
the table's ``spectral_radius`` column; blue decays, red grows), draws the
boundary ρ = 1 (growth rate 0) and marks every run by its outcome
(:data:`OUTCOMES`). The accuracy map colours a metric of the runs (e.g.
``tracking_d_nrmse_pct``) with the same boundary and marks.

How the surface is made (:func:`map_surface`): when the runs' ``(x, y)``
points form a full grid (two grid or list parameters; with ``bins``, of at
most ``bins`` values per axis), filled contours on that grid, a cell with
several runs (other parameters varied too) taking their median. Otherwise (a distribution: random, Latin hypercube, Sobol' or Saltelli
points) either linear interpolation on the Delaunay triangulation of the points
(:class:`matplotlib.tri.Triangulation`, computed with each axis scaled to its
range; duplicates again take the median), when ``(x, y)`` decides the value,
or, with ``bins`` (when the sweep varies other parameters too, so that
neighbouring points differ in those), the median of the runs in each cell of
``bins`` quantile bins per axis (an axis with at most ``bins`` distinct values
keeps them), contoured like a grid: a projection on the two parameters of
whatever else the sweep varies, its boundary where half the runs of a cell
grow.

Examples
--------
>>> import pandas as pd
>>> table = pd.DataFrame({"a": [1.0, 1.0, 2.0, 2.0], "b": [0.1, 0.2, 0.1, 0.2],
...     "status": ["ok", "ok", "aborted", "failed"], "error": [None, None, None, "ParameterError: x"],
...     "spectral_radius": [0.999, 0.9995, 1.0005, None]})
>>> outcomes(table).tolist()
['ok', 'ok', 'aborted', 'refused']
>>> surface = map_surface(table["a"], table["b"], growth_rate(table, dt_s=0.001))
>>> surface.kind, surface.z.shape
('grid', (2, 2))
>>> len(stability_map_figure(table, "a", "b", dt_s=0.001).axes)
2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stst.errors import Described, ParameterError
from stst.plots import import_pyplot
from stst.sweep.spec import OUTCOMES

__all__ = [
    "OUTCOMES",
    "MapSurface",
    "outcomes",
    "growth_rate",
    "metric_values",
    "map_surface",
    "stability_map_figure",
    "accuracy_map_figure",
]


_MARKERS = {
    "ok": dict(marker="o", color="tab:green"),
    "aborted": dict(marker="x", color="tab:orange"),
    "diverged": dict(marker="^", color="tab:red"),
    "refused": dict(marker="s", color="0.35"),
    "failed": dict(marker="D", color="k"),
    "built": dict(marker=".", color="k"),
}
_LABELS = {"built": "built (not simulated)"}


@dataclass(frozen=True)
class MapSurface:
    """A surface over two parameters, from the runs.

    Attributes
    ----------
    kind : str
        ``"grid"`` (``z[i, j]`` at ``y[i], x[j]``), ``"binned"`` (the same on
        the bins' centres), ``"scattered"`` (``z`` at the points ``(x, y)``, on
        ``triangles``) or ``"none"`` (fewer than three points not on one line).
    x, y, z : numpy.ndarray
    triangles : numpy.ndarray or None
        Indices into the points, shape ``(n, 3)`` (scattered only).

    Examples
    --------
    >>> map_surface([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 2.0, 3.0]).kind
    'scattered'
    """

    kind: str
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    triangles: np.ndarray | None = None

    def crosses(self) -> bool:
        """Whether ``z`` takes both signs (a boundary z = 0 runs through the map)."""
        z = self.z[np.isfinite(self.z)]
        return bool(z.size and z.min() < 0.0 < z.max())


def outcomes(results) -> np.ndarray:
    """Each run's outcome, one of :data:`OUTCOMES`: its ``status``; of a results table written before
    the sweep recorded ``refused`` itself, a ``failed`` run whose error is a ``ParameterError``
    is ``refused``.

    Examples
    --------
    >>> import pandas as pd
    >>> outcomes(pd.DataFrame({"status": ["failed", "built"], "error": ["RuntimeError: x", None]})).tolist()
    ['failed', 'built']
    """
    status = results["status"].to_numpy(dtype=object)
    error = results["error"].fillna("").to_numpy(dtype=str)
    refused = np.char.startswith(error, "ParameterError") | np.char.startswith(error, "StabilityError")
    return np.where((status == "failed") & refused, "refused", status).astype(str)


def growth_rate(results, dt_s: float | None = None) -> np.ndarray:
    """``ln(ρ)/Δt`` [1/s] of each run (NaN without a spectral radius).

    Parameters
    ----------
    results : pandas.DataFrame
        The sweep's table.
    dt_s : float, optional
        Integration step [s], unless the table has a ``test.dt_s`` column.

    Examples
    --------
    >>> import pandas as pd
    >>> growth_rate(pd.DataFrame({"spectral_radius": [1.0, None]}), dt_s=0.5).tolist()
    [0.0, nan]
    """
    rho = results["spectral_radius"].to_numpy(dtype=float, na_value=np.nan)
    if not np.isfinite(rho).any():
        return np.full(rho.shape, np.nan)
    if "test.dt_s" in results:
        dt = results["test.dt_s"].to_numpy(dtype=float)
    elif dt_s is None:
        raise ParameterError("dt_s", "the integration step [s] (the table has no test.dt_s column)", None)
    else:
        dt = dt_s
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(rho) / dt


def metric_values(results, metric: str, dt_s: float | None = None) -> np.ndarray:
    """The values of ``metric`` (a column, or ``"growth_rate_per_s"``), NaN where missing.

    Examples
    --------
    >>> import pandas as pd
    >>> metric_values(pd.DataFrame({"peak_interface_d_m": [0.01, None]}), "peak_interface_d_m").tolist()
    [0.01, nan]
    """
    if metric == "growth_rate_per_s":
        return growth_rate(results, dt_s)
    if metric not in results:
        raise ParameterError("metric", "a column of the sweep's table", metric)
    return results[metric].to_numpy(dtype=float, na_value=np.nan)


def _median_by_point(x: np.ndarray, y: np.ndarray, z: np.ndarray):
    points, index = np.unique(np.column_stack([x, y]), axis=0, return_inverse=True)
    index = index.ravel()
    values = np.full(len(points), np.nan)
    for i in range(len(points)):
        cell = z[index == i]
        cell = cell[np.isfinite(cell)]
        if cell.size:
            values[i] = np.median(cell)
    return points[:, 0], points[:, 1], values


def _bins(v: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each value's bin and the bins' centres: the distinct values if at most ``n``, else ``n`` quantile bins."""
    unique = np.unique(v)
    if unique.size <= n:
        return np.searchsorted(unique, v), unique
    edges = np.quantile(v, np.linspace(0.0, 1.0, n + 1))
    index = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, n - 1)
    centres = np.array(
        [
            np.median(v[index == i]) if (index == i).any() else 0.5 * (edges[i] + edges[i + 1])
            for i in range(n)
        ]
    )
    return index, centres


def map_surface(x, y, z, bins: int | None = None) -> MapSurface:
    """The surface of ``z`` over the points ``(x, y)`` (module docstring: grid, bins or triangulation).

    Parameters
    ----------
    x, y : array_like
        Each run's two parameters.
    z : array_like
        Each run's value (NaN: none).
    bins : int, optional
        Points that are not a grid of at most ``bins`` values per axis: the
        median in ``bins`` × ``bins`` quantile cells instead of the
        triangulation (for a projection).

    Returns
    -------
    MapSurface

    Examples
    --------
    >>> s = map_surface([1, 1, 2, 2, 2], [5, 6, 5, 6, 6], [0.0, 1.0, 2.0, 3.0, 5.0])
    >>> s.kind, s.z.tolist()
    ('grid', [[0.0, 2.0], [1.0, 4.0]])
    >>> map_surface([0, 1, 2], [0, 1, 2], [1, 2, 3]).kind  # on one line
    'none'
    >>> rng = np.random.default_rng(0)
    >>> x, y = np.repeat([1.0, 2.0], 50), rng.random(100)
    >>> s = map_surface(x, y, x - 1.5 + 0.1 * rng.standard_normal(100), bins=5)
    >>> s.kind, s.z.shape, bool((s.z[:, 0] < 0).all() and (s.z[:, 1] > 0).all())
    ('binned', (5, 2), True)
    """
    x, y, z = (np.asarray(v, dtype=float) for v in (x, y, z))
    if not x.shape == y.shape == z.shape or x.ndim != 1:
        raise ParameterError(
            "x, y, z", "1-D arrays of one length", Described(f"shapes {x.shape}, {y.shape}, {z.shape}")
        )
    px, py, pz = _median_by_point(x, y, z)
    ux, uy = np.unique(px), np.unique(py)
    coarse = bins is None or max(ux.size, uy.size) <= bins
    if coarse and ux.size >= 2 and uy.size >= 2 and px.size == ux.size * uy.size:
        grid = np.full((uy.size, ux.size), np.nan)
        grid[np.searchsorted(uy, py), np.searchsorted(ux, px)] = pz
        return MapSurface("grid", ux, uy, grid)
    if bins is not None:
        (ix, cx), (iy, cy) = _bins(x, bins), _bins(y, bins)
        if cx.size >= 2 and cy.size >= 2:
            grid = np.full((cy.size, cx.size), np.nan)
            finite = np.isfinite(z)
            for i in range(cy.size):
                for j in range(cx.size):
                    cell = z[finite & (iy == i) & (ix == j)]
                    if cell.size:
                        grid[i, j] = np.median(cell)
            return MapSurface("binned", cx, cy, grid)
    keep = np.isfinite(pz)
    px, py, pz = px[keep], py[keep], pz[keep]
    empty = MapSurface("none", px, py, pz)
    if px.size < 3:
        return empty
    scaled = np.column_stack([(v - v.min()) / (np.ptp(v) or 1.0) for v in (px, py)])
    if np.linalg.matrix_rank(scaled - scaled.mean(axis=0), tol=1e-9) < 2:
        return empty
    import matplotlib.tri as mtri

    triangles = mtri.Triangulation(scaled[:, 0], scaled[:, 1]).triangles
    return MapSurface("scattered", px, py, pz, triangles)


def _fill(ax, surface: MapSurface, levels, **style):
    if surface.kind in ("grid", "binned"):
        return ax.contourf(surface.x, surface.y, np.ma.masked_invalid(surface.z), levels=levels, **style)
    return ax.tricontourf(surface.x, surface.y, surface.triangles, surface.z, levels=levels, **style)


def _boundary(ax, surface: MapSurface, **style) -> bool:
    """Draw the contour z = 0 of ``surface``; whether there was one."""
    if surface.kind == "none" or not surface.crosses():
        return False
    if surface.kind in ("grid", "binned"):
        ax.contour(surface.x, surface.y, np.ma.masked_invalid(surface.z), levels=[0.0], **style)
    else:
        ax.tricontour(surface.x, surface.y, surface.triangles, surface.z, levels=[0.0], **style)
    return True


def _decorate(fig, ax, results, x: str, y: str, boundary: bool, boundary_style: dict) -> None:
    kinds = outcomes(results)
    xs, ys = results[x].to_numpy(dtype=float), results[y].to_numpy(dtype=float)
    size = 14 if len(results) <= 400 else 4
    for name in OUTCOMES:
        mask = kinds == name
        if mask.any():
            style = _MARKERS[name]
            ax.scatter(
                xs[mask],
                ys[mask],
                s=size,
                marker=style["marker"],
                c=style["color"],
                linewidths=0.8,
                alpha=0.8 if len(results) <= 400 else 0.5,
                label=f"{_LABELS.get(name, name)} ({int(mask.sum())})",
                zorder=3,
            )
    if boundary:
        ax.plot([], [], label="ρ = 1", **boundary_style)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.tick_params(axis="x", labelrotation=30)
    fig.legend(loc="outside right upper", fontsize=8, frameon=False)


def _check_columns(results, *names: str) -> None:
    for name in names:
        if name not in results:
            raise ParameterError("report.map", "parameters of the sweep (columns of its table)", name)


def stability_map_figure(
    results, x: str, y: str, *, dt_s: float | None = None, bins: int | None = None, title: str = ""
):
    """The growth rate ln(ρ)/Δt over parameters ``x`` and ``y``, the boundary ρ = 1 and every run.

    Parameters
    ----------
    results : pandas.DataFrame
        The sweep's table (:func:`stst.sweep.read_results`).
    x, y : str
        Two of its parameters (dotted keys).
    dt_s : float, optional
        Integration step [s] unless the table has a ``test.dt_s`` column.
    bins : int, optional
        Scattered points: medians in quantile bins instead of a triangulation (:func:`map_surface`).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import pandas as pd
    >>> rng = np.random.default_rng(0)
    >>> table = pd.DataFrame({"lead": rng.random(60), "xi0": rng.random(60), "status": "built", "error": None})
    >>> table["spectral_radius"] = np.exp((table["lead"] - table["xi0"]) / 2048)
    >>> fig = stability_map_figure(table, "lead", "xi0", dt_s=1 / 2048)  # the boundary lead = xi0
    >>> fig.axes[0].get_xlabel(), fig.axes[1].get_ylabel()
    ('lead', 'growth rate ln(ρ)/Δt [1/s]')
    """
    _check_columns(results, x, y)
    plt = import_pyplot()
    rate = growth_rate(results, dt_s)
    surface = map_surface(results[x], results[y], rate, bins)
    fig, ax = plt.subplots(figsize=(8.5, 5.0), layout="constrained")
    notes = [title or "Stability map"]
    drawn = False
    if surface.kind == "none" or not np.isfinite(surface.z).any():
        notes.append("no surface: fewer than 3 runs with a spectral radius off one line")
    else:
        finite = surface.z[np.isfinite(surface.z)]
        limit = float(np.max(np.abs(finite))) or 1.0
        image = _fill(ax, surface, np.linspace(-limit, limit, 21), cmap="RdBu_r")
        fig.colorbar(image, ax=ax, label="growth rate ln(ρ)/Δt [1/s]")
        drawn = _boundary(ax, surface, colors="k", linewidths=1.6)
        if not drawn:
            side = "stable (ρ < 1)" if finite.max() < 0 else "unstable (ρ ≥ 1)"
            notes.append(f"no boundary ρ = 1 in the swept range: all {side}")
    _decorate(fig, ax, results, x, y, drawn, dict(color="k", lw=1.6))
    ax.set_title("\n".join(notes), fontsize=10)
    return fig


def accuracy_map_figure(
    results,
    x: str,
    y: str,
    metric: str,
    *,
    dt_s: float | None = None,
    bins: int | None = None,
    title: str = "",
):
    """A metric of the runs over parameters ``x`` and ``y``, with the boundary ρ = 1 and every run.

    Parameters
    ----------
    results : pandas.DataFrame
        The sweep's table.
    x, y : str
        Two of its parameters.
    metric : str
        A column of the table (``tracking_d_nrmse_pct``, …) or ``"growth_rate_per_s"``.
    dt_s : float, optional
        Integration step [s] for the growth rate, unless the table has a ``test.dt_s`` column.
    bins : int, optional
        Scattered points: medians in quantile bins instead of a triangulation (:func:`map_surface`).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import pandas as pd
    >>> table = pd.DataFrame({"a": [1.0, 1.0, 2.0], "b": [0.1, 0.2, 0.1], "status": ["ok"] * 3,
    ...     "error": [None] * 3, "spectral_radius": [None] * 3, "tracking_d_nrmse_pct": [1.0, 2.0, 4.0]})
    >>> len(accuracy_map_figure(table, "a", "b", "tracking_d_nrmse_pct", dt_s=0.001).axes)
    2
    """
    _check_columns(results, x, y)
    plt = import_pyplot()
    values = metric_values(results, metric, dt_s)
    surface = map_surface(results[x], results[y], values, bins)
    fig, ax = plt.subplots(figsize=(8.5, 5.0), layout="constrained")
    notes = [title or f"Accuracy map: {metric}"]
    if surface.kind == "none" or not np.isfinite(surface.z).any():
        notes.append(f"no surface: fewer than 3 runs with {metric} off one line")
    else:
        finite = surface.z[np.isfinite(surface.z)]
        lo, hi = float(finite.min()), float(finite.max())
        levels = np.linspace(lo, hi, 21) if hi > lo else np.array([lo - 0.5, lo + 0.5])
        image = _fill(ax, surface, levels, cmap="viridis")
        fig.colorbar(image, ax=ax, label=metric)
    stability = map_surface(results[x], results[y], growth_rate(results, dt_s), bins)
    style = dict(colors="k", linewidths=1.4, linestyles="--")
    drawn = _boundary(ax, stability, **style)
    _decorate(fig, ax, results, x, y, drawn, dict(color="k", lw=1.4, ls="--"))
    ax.set_title("\n".join(notes), fontsize=10)
    return fig
