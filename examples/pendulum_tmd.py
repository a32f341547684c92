"""A specimen model of one's own, in one module: a pendulum tuned mass damper on the table.

A mass m on a pendulum of length L with a viscous damper c, linearised for small swings: its
displacement x relative to the table obeys m x'' + c x' + (m g / L) x = −m a (a: the table's
acceleration), and it pushes the table with F = m (a + x''). The class gives the Python loop its
``reset``/``step`` and declares its compiled form (``specimen_form``): the compiled loop runs it and
the stability map analyses it, both from that form (docs/architecture.md, "The block contract").

examples/pendulum_tmd.toml uses it through ``[specimen] model = "python"``.
"""

from __future__ import annotations

import numpy as np

from stst.arith import dot, foh_update
from stst.discretise import foh_matrices
from stst.errors import check_nonnegative, check_positive
from stst.forms import UnitForm
from stst.specimens import Specimen

GRAVITY = 9.80665  # [m/s²]


class PendulumTMD(Specimen):
    """A pendulum damper: mass [kg], pendulum length [m], damper [N·s/m]."""

    def __init__(self, mass_kg: float, length_m: float, damping_n_s_m: float = 0.0):
        self._mass = check_positive("mass_kg", mass_kg)
        self.length = check_positive("length_m", length_m)
        self.damping = check_nonnegative("damping_n_s_m", damping_n_s_m)
        stiffness = self._mass * GRAVITY / self.length
        self._a = np.array([[0.0, 1.0], [-stiffness / self._mass, -self.damping / self._mass]])
        self._b = np.array([[0.0], [-1.0]])  # x'' = ... − a
        self._row = np.array([-stiffness, -self.damping])  # F = m (a + x'') = −k x − c x'

    @property
    def mass(self) -> float:
        """Mass the table carries [kg]."""
        return self._mass

    def specimen_form(self, dt: float) -> UnitForm:
        """The exact first-order-hold step at ``dt`` and the force row: what the compiled loop steps."""
        phi, g0, g1 = foh_matrices(self._a, self._b, dt)
        return UnitForm(direct=(0.0, 0.0, 0.0), phi=phi, g0=g0[:, 0], g1=g1[:, 0], row=self._row)

    def reset(self, dt: float) -> None:
        """At rest, with the step of ``dt`` (the same matrices as :meth:`specimen_form`)."""
        super().reset(dt)
        form = self.specimen_form(dt)
        self._phi, self._g0, self._g1 = form.phi, form.g0, form.g1
        self._x = np.zeros(2)
        self._a_prev = None

    def step(self, d: float, v: float, a: float) -> float:
        """Advance over the sample to the table acceleration ``a`` and return the force on the table [N]."""
        if self._a_prev is not None:
            self._x = foh_update(self._phi, self._g0, self._g1, self._x, self._a_prev, a)
        self._a_prev = a
        return dot(self._row, self._x)


def pendulum(mass_kg: float, length_m: float, damping_n_s_m: float = 0.0) -> PendulumTMD:
    """The builder ``[specimen] builder = "pendulum_tmd.py:pendulum"`` calls, with ``[specimen.options]``."""
    return PendulumTMD(mass_kg, length_m, damping_n_s_m)
