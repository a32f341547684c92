"""Design questions answered from a sweep: the largest or smallest value stable with a probability.

A sweep file's ``[question]`` (:class:`~stst.sweep.spec.Question`) names a grid
or list parameter (the candidates, e.g. ``test.lead_s``), ``kind``
(``"largest_stable"`` or ``"smallest_stable"``) and ``probability`` (0.95).
The sweep's distributions are the uncertain parameters (e.g. the table's
identified Kv, ω0, ξ0); with ``crossed = true`` every candidate takes the same
samples of them. :func:`answer_question` counts, for each candidate, the runs
whose loop is stable (spectral radius ρ < 1 of its one-step map: no need to
simulate, ``simulate = false``), a run the configuration refused (e.g. the
table's closed-loop check) counting as not stable, and answers with the
largest (smallest) candidate whose stable fraction is at least
``probability``. Each fraction comes with its exact (Clopper–Pearson) 95 %
interval, the sampling uncertainty of the answer.

Examples
--------
>>> import pandas as pd
>>> from stst.sweep.spec import Question
>>> table = pd.DataFrame({"run": range(6), "g": [1.0, 2.0, 3.0] * 2, "status": ["built"] * 6,
...     "error": [None] * 6, "spectral_radius": [0.9, 0.9, 1.1, 0.9, 1.1, 1.1]})
>>> answer = answer_question(table, Question("largest_stable", "g", 0.5))
>>> answer["answer"], [c["fraction"] for c in answer["candidates"]]
(2.0, [1.0, 0.5, 0.0])
"""

from __future__ import annotations

import numpy as np

from stst.errors import Described, ParameterError
from stst.plots import import_pyplot

__all__ = ["answer_question", "question_figure"]


def answer_question(results, question) -> dict:
    """The answer to ``question`` from the sweep's table.

    Parameters
    ----------
    results : pandas.DataFrame
        The sweep's table (every run).
    question : Question
        The sweep's ``[question]``.

    Returns
    -------
    dict
        ``kind``, ``parameter``, ``probability``; ``candidates``: per value in
        increasing order ``value``, ``runs``, ``stable``, ``refused``,
        ``fraction``, ``ci_low``, ``ci_high``; ``answer`` (the value, or None
        if no candidate is stable with that probability), ``at_end`` (the
        answer is the last candidate of the grid on its side: the true limit
        may lie beyond), ``contiguous`` (every candidate on the safe side of the
        answer meets the probability too) and ``text`` (the answer in words).

    Raises
    ------
    ParameterError
        If a run that was built has no spectral radius (the test is not a
        linear one in :func:`stst.stability.loop_matrix`'s scope).

    Examples
    --------
    >>> import pandas as pd
    >>> from stst.sweep.spec import Question
    >>> table = pd.DataFrame({"dt": [1.0, 2.0] * 2, "status": ["built", "built", "built", "failed"],
    ...     "error": [None, None, None, "StabilityError: …"], "spectral_radius": [0.9, 0.9, 0.95, None]})
    >>> answer = answer_question(table, Question("largest_stable", "dt", 0.9))
    >>> answer["answer"], answer["candidates"][1]["refused"], answer["at_end"]
    (1.0, 1, False)
    """
    from scipy.stats import binomtest

    from stst.sweep.maps import outcomes

    name = question.parameter
    if name not in results:
        raise ParameterError("question.parameter", "a parameter of the sweep (a column of its table)", name)
    kinds = outcomes(results)
    rho = results["spectral_radius"].to_numpy(dtype=float, na_value=np.nan)
    missing = np.isnan(rho) & ~np.isin(kinds, ("refused", "failed"))
    if missing.any():
        raise ParameterError(
            "question",
            "runs with a spectral radius (a linear TLD with amplitude_damping = 0, in loop_matrix's scope)",
            Described(f"{int(missing.sum())} of {len(results)} runs without one"),
        )
    values = results[name].to_numpy(dtype=float)
    candidates = []
    for value in np.unique(values):
        mine = values == value
        n, stable = int(mine.sum()), int((rho[mine] < 1.0).sum())
        interval = binomtest(stable, n).proportion_ci(confidence_level=0.95, method="exact")
        candidates.append(
            {
                "value": float(value),
                "runs": n,
                "stable": stable,
                "refused": int(np.isin(kinds[mine], ("refused", "failed")).sum()),
                "fraction": stable / n,
                "ci_low": float(interval.low),
                "ci_high": float(interval.high),
            }
        )
    meets = [c["fraction"] >= question.probability for c in candidates]
    largest = question.kind == "largest_stable"
    order = range(len(candidates) - 1, -1, -1) if largest else range(len(candidates))
    index = next((i for i in order if meets[i]), None)
    answer = {
        "kind": question.kind,
        "parameter": name,
        "probability": question.probability,
        "candidates": candidates,
        "answer": None if index is None else candidates[index]["value"],
        "at_end": index is not None and index == (len(candidates) - 1 if largest else 0),
        "contiguous": index is not None and all(meets[: index + 1] if largest else meets[index:]),
    }
    answer["text"] = _text(answer)
    return answer


def _text(a: dict) -> str:
    word = "largest" if a["kind"] == "largest_stable" else "smallest"
    p = f"{100 * a['probability']:g} %"
    cands = a["candidates"]
    if a["answer"] is None:
        best = max(cands, key=lambda c: c["fraction"])
        return (
            f"No candidate {a['parameter']} is stable with probability ≥ {p}: the best, "
            f"{best['value']:g}, is stable in {best['stable']} of {best['runs']} runs."
        )
    i = next(i for i, c in enumerate(cands) if c["value"] == a["answer"])
    c = cands[i]
    text = (
        f"The {word} {a['parameter']} stable with probability ≥ {p} is {c['value']:g}: "
        f"{c['stable']} of {c['runs']} runs stable ({100 * c['fraction']:.1f} %, 95 % interval "
        f"{100 * c['ci_low']:.1f}–{100 * c['ci_high']:.1f} %)"
    )
    beyond = i + 1 if a["kind"] == "largest_stable" else i - 1
    if a["at_end"]:
        text += "; it is the end of the candidates, so the limit may lie beyond them."
    else:
        n = cands[beyond]
        text += f"; the next candidate, {n['value']:g}, is stable in {100 * n['fraction']:.1f} % of its runs."
    if not a["contiguous"]:
        text += " Some candidates on the safe side of it are not stable with that probability."
    return text


def question_figure(answer: dict):
    """The stable fraction of each candidate with its 95 % interval, the probability and the answer.

    Parameters
    ----------
    answer : dict
        From :func:`answer_question`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> a = {"parameter": "g", "probability": 0.9, "answer": 1.0, "candidates": [
    ...     {"value": v, "fraction": f, "ci_low": f - 0.05, "ci_high": min(f + 0.05, 1.0)}
    ...     for v, f in ((1.0, 0.95), (2.0, 0.4))]}
    >>> len(question_figure(a).axes)
    1
    """
    plt = import_pyplot()
    cands = answer["candidates"]
    x = np.array([c["value"] for c in cands])
    f = np.array([c["fraction"] for c in cands])
    err = np.array(
        [[c["fraction"] - c["ci_low"] for c in cands], [c["ci_high"] - c["fraction"] for c in cands]]
    )
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.errorbar(x, 100 * f, yerr=100 * err, fmt="o-", ms=4, capsize=2, label="stable runs (95 % interval)")
    ax.axhline(
        100 * answer["probability"],
        color="tab:red",
        ls="--",
        lw=1,
        label=f"{100 * answer['probability']:g} %",
    )
    if answer["answer"] is not None:
        ax.axvline(answer["answer"], color="k", lw=1, label=f"answer: {answer['answer']:g}")
    ax.set_xlabel(answer["parameter"])
    ax.set_ylabel("stable (ρ < 1) [% of runs]")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
