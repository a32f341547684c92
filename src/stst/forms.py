"""The compiled forms of the blocks: what a block declares so that the compiled loop can step it.

A block that the compiled loop (:mod:`stst.kernels`) can run declares its form
itself, from its own module, with a public method: its parameters and the
matrices of its step as arrays, nothing else. :mod:`stst.kernels.plan` asks a
block for its form and reads nothing else of it, so that a block's private
layout can change without the kernels knowing. A block with no method is run by
the Python loop, and the reason is said by name (:func:`why_not_compiled`).

* a linear specimen unit (``specimen_form(dt)``): :class:`UnitForm`;
* a nonlinear tank with its own kernel (``specimen_form(dt)``): :class:`TankForm`;
* a whole structure on the table, as the shaking table test carries it
  (``structure_form(dt)``): :class:`StructureForm`;
* a servo-hydraulic table (``table_form()``): :class:`TableForm`;
* a table controller (``controller_form()``): :class:`ControllerForm`;
* a delay compensation block (``compensation_form()``): :class:`CompensationForm`;
* the explicit central difference integrator (``integrator_form()``): :class:`CDMForm`.

Each role has a method of its own name, so that a block in the wrong place (a
specimen given as the controller) is told apart from one of the right role.

This module is at the bottom of the package: it imports numpy alone, so that
every block can import it.

Examples
--------
>>> from stst.specimens import RigidMass
>>> RigidMass(2.0).specimen_form(1 / 2048).direct
(0.0, 0.0, 2.0)
>>> from stst.specimens import CallableSpecimen
>>> why_not_compiled(CallableSpecimen(lambda t, d, v, a: a, mass=1.0))
'a Python callable'
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "UnitForm",
    "TankForm",
    "StructureForm",
    "TableForm",
    "ControllerForm",
    "CompensationForm",
    "CDMForm",
    "why_not_compiled",
]


def _empty() -> np.ndarray:
    return np.zeros(0)


def why_not_compiled(block, default: str = "not a linear model") -> str:
    """Why ``block`` has no compiled form: its class's ``not_compiled_because``, or ``default``.

    Examples
    --------
    >>> why_not_compiled(object(), "no kernel")
    'no kernel'
    """
    return getattr(block, "not_compiled_because", default)


@dataclass(frozen=True)
class UnitForm:
    """A linear specimen unit as the compiled loop steps it.

    The unit's state moves by its exact first-order-hold step in the table's
    acceleration a (x ← phi x + g0 a_k + g1 a_{k+1}); its force on the table is
    F = row·x + dd d + dv v + da a.

    Attributes
    ----------
    phi, g0, g1, row : numpy.ndarray
        Empty for a stateless unit.
    direct : tuple of float
        (dd, dv, da): the force's direct terms in the table's d, v, a.
    wall : numpy.ndarray
        Wall-elevation row of a linear tank (η = −wall·x), empty otherwise.
    wave_limit : float
        The wall elevation beyond which the linear tank's validity warning is due [m].
    warns : object
        The linear tank whose validity warning the loop watches for, or None.
    amplitude_damping : tuple of float
        ν c_1 (0 for none), ω_1, dt, m_1, h of a linear tank's amplitude-dependent
        first-mode damping.

    Examples
    --------
    >>> UnitForm(direct=(0.0, 0.0, 1.5)).phi.shape
    (0, 0)
    """

    direct: tuple[float, float, float]
    phi: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    g0: np.ndarray = field(default_factory=_empty)
    g1: np.ndarray = field(default_factory=_empty)
    row: np.ndarray = field(default_factory=_empty)
    wall: np.ndarray = field(default_factory=_empty)
    wave_limit: float = math.inf
    warns: object = None
    amplitude_damping: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TankForm:
    """A nonlinear tank with a kernel of its own: which kernel, its constants and its state at rest.

    Attributes
    ----------
    kernel : int
        1 the shallow-water tank, 2 the multimodal tank (the compiled loop's codes).
    constants : tuple of float
        The kernel's constants at the sample period asked for.
    state0 : numpy.ndarray
        The state at rest.
    work_size : int or None
        Length of the kernel's work array when it is not that of its state.
    adopter : object
        A tank that takes back the compiled run (its state, record and warnings) with
        ``adopt(dt, state, a_last, stacklevel)`` and makes its own refusal with
        ``divergence(value)``; None when the tank takes nothing back.

    Examples
    --------
    >>> TankForm(1, (0.1,), np.zeros(3)).work_size is None
    True
    """

    kernel: int
    constants: tuple[float, ...]
    state0: np.ndarray
    work_size: int | None = None
    adopter: object = None


@dataclass(frozen=True)
class StructureForm:
    """A structure on the table as the shaking table test's compiled loop steps it.

    Its state x = [d, ḋ] relative to the table moves by the exact first-order-hold
    step in the table's acceleration (x ← phi x + g0 a_k + g1 a_{k+1}); its
    accelerations are ẍ = −minv_k d − minv_c ḋ − influence a, its base shear
    mass_row·(ẍ + influence a).

    Attributes
    ----------
    phi, g0, g1, minv_k, minv_c, influence, mass_row : numpy.ndarray

    Examples
    --------
    >>> from stst.reference import StructureSpecimen
    >>> from stst.structure import paper_frame
    >>> StructureSpecimen(paper_frame()).structure_form(1 / 2048).phi.shape
    (6, 6)
    """

    phi: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    minv_k: np.ndarray
    minv_c: np.ndarray
    influence: np.ndarray
    mass_row: np.ndarray


@dataclass(frozen=True)
class TableForm:
    """A servo-hydraulic table as the compiled loop steps it, in laboratory units (mm, V).

    Attributes
    ----------
    ad, bd : numpy.ndarray
        Exact zero-order-hold step, inputs (valve command u, load F_r).
    acceleration_row : numpy.ndarray
        ẍ = acceleration_row·x + load_gain·F_r [mm/s²].
    load_gain : float
    command_limit_v, flow_limit_v : float
        ``inf`` when there is none.
    command_resolution_v : float
    delay_samples : int
    stroke_mm : float
        End stop, ``inf`` for none.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> form = paper_table().table_form()
    >>> form.ad.shape, form.command_limit_v
    ((3, 3), inf)
    """

    ad: np.ndarray
    bd: np.ndarray
    acceleration_row: np.ndarray
    load_gain: float
    command_limit_v: float
    command_resolution_v: float
    delay_samples: int
    flow_limit_v: float
    stroke_mm: float


@dataclass(frozen=True)
class ControllerForm:
    """A table controller as the compiled loop steps it: its kind and parameters.

    Attributes
    ----------
    kind : int
        0 PID, 1 three-variable control.
    params : numpy.ndarray
        PID: kp, ki·dt, the derivative filter's a and b, the valve limit, kvff;
        TVC: the six gains of its row, the valve limit.

    Examples
    --------
    >>> from stst.control import TABLE1_GAINS, TVCController
    >>> TVCController(TABLE1_GAINS, 2048.0).controller_form().params.size
    7
    """

    kind: int
    params: np.ndarray


@dataclass(frozen=True)
class CompensationForm:
    """A delay compensation block that is an FIR filter on the late command: x_c[k] = Σ_j w_j x[k − j].

    The displacement, velocity and acceleration of the command each pass the same weights
    (:class:`~stst.compensation.CommandCompensation`), from rest.

    Attributes
    ----------
    weights : numpy.ndarray
        w_0 (the newest sample's) first.

    Examples
    --------
    >>> from stst.compensation import InverseCompensation
    >>> InverseCompensation(1 / 2048, 2 / 2048).compensation_form().weights.tolist()
    [2.0, -1.0]
    """

    weights: np.ndarray


@dataclass(frozen=True)
class CDMForm:
    """The explicit central difference integrator's matrices, as the compiled loop steps it.

    Attributes
    ----------
    a_inv, b, d : numpy.ndarray
        The step's matrices (Eq. 4): d_{i+1} = a_inv (b d_i − d d_{i−1} + p_i).
    m_influence : numpy.ndarray
        M ι: the load p_i = −M ι a_g − e f_E takes per unit ground acceleration.
    interface : numpy.ndarray
        e, the interface force's vector.

    Examples
    --------
    >>> from stst.integrators import CentralDifference
    >>> from stst.structure import paper_frame
    >>> CentralDifference(paper_frame(), dt=1 / 256).integrator_form().a_inv.shape
    (3, 3)
    """

    a_inv: np.ndarray
    b: np.ndarray
    d: np.ndarray
    m_influence: np.ndarray
    interface: np.ndarray
