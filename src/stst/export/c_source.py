"""Portable C99 source of a numerical substructure, its explicit CDM and its command profile.

:func:`c_source` turns a :class:`~stst.structure.Structure`, a step Δt and a
profile kind (:mod:`stst.profiles`) into a header ``stst_ns.h`` and a source
``stst_ns.c`` (a :class:`CSource`; nothing is written until
:meth:`CSource.write`). The code is self-contained C99: no allocation, no I/O,
no library call (not even libm), fixed-size arrays sized by ``#define`` from the
model and the matrices as ``static const double`` arrays printed with every
digit (``%.17g``, which reads back to the same double). Its API:

``void stst_ns_init(stst_ns_state *s)``
    at rest at t_0;
``void stst_ns_step(stst_ns_state *s, double ground_acc, double measured_force, stst_targets *out)``
    one step of :meth:`stst.integrators.CentralDifference.step` (``ag``, ``fe``),
    the start-up d_{−1} = d_0 − Δt v_0 + ½Δt² a_0 included at step 0;
``void stst_ns_profile(const stst_targets *t, double tau, double out[3])``
    the configured profile (:func:`stst.profiles.profile_at`) at the offset τ;
``void stst_ns_response(const stst_ns_state *s, double d[], double v[], double a[])``
    d_i, v_i, a_i of every DOF after the last step (``CentralDifference.d``, ``.v``, ``.a``).

Bitwise agreement
-----------------
Each value is formed by the operations of the Python step in its order: the
force −(Mι) a_g − e_I f_E, the products B d_i, D d_{i−1} and A⁻¹ r summed
along each row from its first term (:func:`stst.arith.matvec`), r = (F − B d) − D d_{−},
v = (d_{i+1} − d_{i−1})/(2Δt), a = ((d_{i+1} − 2 d_i) + d_{i−1})/Δt², with
2Δt, Δt² and ½Δt² the very doubles Python uses, and the profile's
polynomials as :func:`~stst.profiles.profile_at` groups them. Compiled without
contraction into fused multiply–adds (``-ffp-contract=off``, see :data:`CFLAGS`)
on an IEEE-754 target that evaluates doubles in double (``FLT_EVAL_METHOD == 0``:
x86-64, AArch64), the results equal Python's to the bit, with two exceptions
where Python calls a solver whose rounding is the library's own:

* the start-up's a_0 = M⁻¹ F_0 (``np.linalg.solve``): for a lumped (diagonal)
  M the C code divides by the masses, as LAPACK's triangular solve does
  (a sparse lumped M: multiplies by the reciprocal masses, as
  :class:`~stst.integrators.SparseInverse`); for a consistent M it multiplies
  by M⁻¹, which can differ from the solver in the last bit of a_0;
* a sparse structure whose A = M/Δt² + C/(2Δt) is not diagonal (factorised
  by SuperLU in Python): the C code multiplies by the dense A⁻¹.

Both start as last-bit differences, but the CDM does not forget them: once
two trajectories differ in one bit their later roundings differ too, and the
second difference a = (d_{i+1} − 2d_i + d_{i−1})/Δt² magnifies displacement
rounding by about 4/(ωΔt)², so over a record of 10⁴ steps the accelerations
of such a model differ by some 1e-11 to 1e-10 of their peak
(:attr:`CSource.bitwise` is False). The code of a dense structure with lumped
mass — every configured one — is bitwise; :func:`stst.export.c_check.check_c`
measures the difference.

Dense arrays cost 3n² multiply–adds a step and some 4n² × 25 bytes of source,
so models of more than :data:`MAX_DOF` DOFs are refused.

Examples
--------
>>> from stst.structure import paper_frame
>>> code = c_source(paper_frame(), 1 / 2048, "quadratic", fs=2048.0)
>>> code.file_names
('stst_ns.h', 'stst_ns.c')
>>> "#define STST_NS_N_DOF 3" in code.header, "static const double STST_NS_A_INV[" in code.source
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np
import scipy.sparse

from stst.errors import Described, ParameterError, check_choice, check_positive
from stst.integrators import CentralDifference, SparseInverse, cdm_coefficients
from stst.profiles import PROFILES, samples_per_step
from stst.structure import Structure

__all__ = ["MAX_DOF", "CFLAGS", "BASENAME", "CSource", "c_source", "config_c_source"]

MAX_DOF = 256
"""Largest model exported: its dense A⁻¹, B, D cost 3n² multiply–adds a step (≈ 0.2 Mflop at 256 DOFs) and ≈ 7 MB of source."""

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-ffp-contract=off")
"""Compiler flags the generated code is written for (GCC / Clang): strict C99, and no fused multiply–adds."""

BASENAME = "stst_ns"
"""Stem of the generated files: ``stst_ns.h`` and ``stst_ns.c``."""

_PROFILE_TEXT = {
    "quadratic": "explicit targets, paper Eqs. 5 and 9: d_i + v_i tau + a tau^2/2",
    "cubic": "explicit targets with a linearly varying acceleration (the jerk of the last two steps)",
    "linear": "displacement-only target, linear from d_i to d_i+1",
    "hold": "displacement-only target d_i+1, held over the step",
}


@dataclass(frozen=True, eq=False)
class CSource:
    """The generated header and source of one numerical substructure, and what they were made from.

    Attributes
    ----------
    header, source : str
        The texts of ``stst_ns.h`` and ``stst_ns.c``.
    structure : Structure
    dt : float
        Integration step [s].
    profile : str
        One of :data:`stst.profiles.PROFILES`.
    fs : float or None
        Controller rate [Hz], if given (then ``STST_NS_FS_HZ`` and
        ``STST_NS_SAMPLES_PER_STEP`` are defined).
    bitwise : bool
        Whether every operation is the Python one (a dense or diagonal A and
        a lumped M; see the module docstring), so that the C results should
        equal Python's to the bit.

    Examples
    --------
    >>> import tempfile
    >>> from stst.structure import paper_frame
    >>> code = c_source(paper_frame(), 1 / 256, "hold")
    >>> [p.name for p in code.write(Path(tempfile.mkdtemp()))]
    ['stst_ns.h', 'stst_ns.c']
    """

    header: str
    source: str
    structure: Structure
    dt: float
    profile: str
    fs: float | None = None
    bitwise: bool = True

    @property
    def file_names(self) -> tuple[str, str]:
        """``('stst_ns.h', 'stst_ns.c')``."""
        return f"{BASENAME}.h", f"{BASENAME}.c"

    def write(self, folder: str | Path) -> list[Path]:
        """Write the header and the source into ``folder`` (created if needed); return their paths.

        Each file is written to a temporary file beside it and renamed over
        the target (:func:`stst.results.atomic_path`), so neither is ever seen
        half-written.
        """
        from stst.results import atomic_path

        folder = Path(folder)
        written = []
        for name, text in zip(self.file_names, (self.header, self.source), strict=True):
            path = folder / name
            with atomic_path(path) as tmp:
                tmp.write_text(text, encoding="ascii")
            written.append(path)
        return written


def _c_double(x: float) -> str:
    """A C double literal that reads back to ``x`` exactly (``%.17g``; the sign of zero kept)."""
    x = float(x)
    if x == 0.0:
        return "-0.0" if np.signbit(x) else "0.0"
    text = f"{x:.17g}"
    return text if any(c in text for c in ".e") else text + ".0"


def _c_vector(name: str, values: np.ndarray, comment: str) -> str:
    body = _wrapped(values, "    ")
    return f"/* {comment} */\nstatic const double {name}[STST_NS_N_DOF] = {{\n{body}\n}};\n"


def _c_matrix(name: str, matrix: np.ndarray, comment: str) -> str:
    if matrix.shape[0] <= 4:  # a row on a line
        rows = ",\n".join("    {" + ", ".join(_c_double(v) for v in row) + "}" for row in matrix)
    else:
        rows = ",\n".join("    {\n" + _wrapped(row, "        ") + "\n    }" for row in matrix)
    return f"/* {comment} */\nstatic const double {name}[STST_NS_N_DOF][STST_NS_N_DOF] = {{\n{rows}\n}};\n"


def _wrapped(values: np.ndarray, indent: str, per_line: int = 4) -> str:
    items = [_c_double(v) for v in values]
    lines = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
    return ",\n".join(indent + line for line in lines)


def _seconds(dt: float) -> str:
    """``'0.00048828125 s (1/2048 s)'``: the step, and its reciprocal when that is a whole number."""
    exact = Fraction(dt)
    text = f"{dt!r} s"
    return f"{text} (1/{exact.denominator} s)" if exact.numerator == 1 else text


def _mass_start(structure: Structure) -> tuple[str, str, str, bool]:
    """(constant, C statements for a0 = M⁻¹ force, description of M, whether they are Python's)."""
    M = structure.M
    loop = "    for (i = 0; i < STST_NS_N_DOF; ++i) {{\n        {}\n    }}\n"
    if scipy.sparse.issparse(M):
        inverse = SparseInverse(M)
        if inverse.diagonal:  # SparseInverse: reciprocal * r
            return (
                _c_vector("STST_NS_MASS_RECIP", inverse.reciprocal, "1 / M_ii (lumped mass)"),
                loop.format("a0[i] = STST_NS_MASS_RECIP[i] * force[i];"),
                "lumped (sparse)",
                True,
            )
        M = M.toarray()
    elif structure.lumped_mass:  # LAPACK's triangular solve of a diagonal system divides
        return (
            _c_vector("STST_NS_MASS", np.diag(M), "M_ii (lumped mass)"),
            loop.format("a0[i] = force[i] / STST_NS_MASS[i];"),
            "lumped",
            True,
        )
    return (  # Python's np.linalg.solve: the inverse agrees to rounding
        _c_matrix("STST_NS_M_INV", np.linalg.inv(M), "M^-1 (consistent mass)"),
        "    stst_ns_matvec(STST_NS_M_INV, force, a0);\n",
        "consistent",
        False,
    )


def _solve_a(A_inv: object) -> tuple[str, str, bool]:
    """(constant, C statements for next = A⁻¹ r, whether they are Python's)."""
    if isinstance(A_inv, SparseInverse):
        if A_inv.diagonal:
            return (
                _c_vector("STST_NS_A_RECIP", A_inv.reciprocal, "1 / A_ii, A = M/dt^2 + C/(2 dt) (diagonal)"),
                "    for (i = 0; i < STST_NS_N_DOF; ++i) {\n"
                "        next[i] = STST_NS_A_RECIP[i] * r[i];\n"
                "    }\n",
                True,
            )
        return (  # Python solves by SuperLU: the dense inverse agrees to rounding
            _c_matrix("STST_NS_A_INV", np.linalg.inv(A_inv.A.toarray()), "A^-1, A = M/dt^2 + C/(2 dt)"),
            "    stst_ns_matvec(STST_NS_A_INV, r, next);\n",
            False,
        )
    return (
        _c_matrix("STST_NS_A_INV", A_inv, "A^-1, A = M/dt^2 + C/(2 dt)"),
        "    stst_ns_matvec(STST_NS_A_INV, r, next);\n",
        True,
    )


_PROFILE_BODY = {
    "quadratic": (
        "    out[0] = (t->d + t->v * tau) + (0.5 * t->a) * (tau * tau);\n"
        "    out[1] = t->v + t->a * tau;\n"
        "    out[2] = t->a;\n"
    ),
    "cubic": (
        "    double jerk = t->has_a_prev ? (t->a - t->a_prev) / STST_NS_DT : 0.0;\n"
        "    double v0 = t->v - (jerk * STST_NS_DT2) / 6.0;\n"
        "    out[0] = ((t->d + v0 * tau) + (0.5 * t->a) * (tau * tau)) + (jerk * ((tau * tau) * tau)) / 6.0;\n"
        "    out[1] = (v0 + t->a * tau) + (0.5 * jerk) * (tau * tau);\n"
        "    out[2] = t->a + jerk * tau;\n"
    ),
    "linear": (
        "    double slope = (t->d_next - t->d) / STST_NS_DT;\n"
        "    out[0] = t->d + slope * tau;\n"
        "    out[1] = slope;\n"
        "    out[2] = 0.0;\n"
    ),
    "hold": ("    (void)tau;\n    out[0] = t->d_next;\n    out[1] = 0.0;\n    out[2] = 0.0;\n"),
}


def _header(
    structure: Structure, dt: float, profile: str, fs: float | None, origin: str, mass: str, bitwise: bool
) -> str:
    from stst import __version__

    n, k = structure.n_dof, structure.interface_dof
    controller = defines = samples = ""
    if fs is not None:
        per_step = samples_per_step(dt, fs)
        controller = f" *   controller   {fs:g} Hz, {per_step} sample(s) per step\n"
        defines = f"#define STST_NS_FS_HZ {_c_double(fs)}\n#define STST_NS_SAMPLES_PER_STEP {per_step}\n"
        samples = " * (tau = k / STST_NS_FS_HZ reproduces the Python samples k / fs exactly.)\n"
    influence = "ones" if np.all(structure.influence == 1.0) else "given"
    agreement = (
        "the results equal the Python ones to the bit."
        if bitwise
        else (
            "the results equal the Python ones to rounding only: Python\n"
            " * solves M a_0 = F_0 (a consistent mass) or A d = r (SuperLU) where this\n"
            " * code multiplies by the inverse, and the CDM's second difference lets\n"
            " * such last-bit differences grow to some 1e-10 of the accelerations."
        )
    )
    return f"""\
/*
 * {BASENAME}.h -- GENERATED by stst {__version__} (`stst export c`); do not edit.
 *
 * The numerical substructure of a shaking table substructure test, integrated
 * by the explicit central difference method (CDM, Eqs. 2-6 of Xu et al.), and
 * the table's command profile within each step.
 *
 *   config       {origin}
 *   model        {n} DOF(s), {mass} mass, interface DOF {k} ({structure.labels[k]}),
 *                influence vector {influence}
 *   time step    dt = {_seconds(dt)}
 *   profile      {profile} ({_PROFILE_TEXT[profile]})
{controller} *   stst         {__version__}
 *
 * Units are SI (m, s, kg, N). The ground motion is not part of this code:
 * each step takes the ground acceleration a_g,i [m/s^2] and the measured
 * interface force f_E,i [N] at t_i = i dt and returns the targets of the
 * interval [t_i, t_i+1], relative to the ground (the table's absolute
 * command adds the ground's displacement, velocity and acceleration).
 *
 *     stst_ns_state s;
 *     stst_targets t;
 *     double cmd[3];
 *     stst_ns_init(&s);                        at rest at t_0
 *     each step:  stst_ns_step(&s, ag, fe, &t);
 *                 each controller sample tau in [0, dt]:
 *                     stst_ns_profile(&t, tau, cmd);     d, v, a at t_i + tau
 *
{samples} * No allocation, no I/O, no library function. The arithmetic repeats that of
 * stst.integrators.CentralDifference.step and stst.profiles.profile_at, in
 * their order: {agreement}
 * That needs IEEE-754 doubles evaluated in double (FLT_EVAL_METHOD == 0:
 * x86-64, AArch64) and no contraction into fused multiply-adds nor
 * reassociation:
 *
 *     cc {" ".join(CFLAGS)} -c {BASENAME}.c
 *
 * (never -ffast-math).
 */
#ifndef STST_NS_H
#define STST_NS_H

#ifdef __cplusplus
extern "C" {{
#endif

#define STST_NS_N_DOF {n}
#define STST_NS_INTERFACE_DOF {k}
#define STST_NS_DT {_c_double(dt)}
#define STST_NS_PROFILE "{profile}"
{defines}
/* State of the CDM (read-only for the caller). The last step, from t_j, left: */
typedef struct {{
    double d[STST_NS_N_DOF];      /* d_j+1 [m]: the displacement the next step starts from */
    double d_prev[STST_NS_N_DOF]; /* d_j [m] */
    double v[STST_NS_N_DOF];      /* v_j [m/s] (Eq. 2) */
    double a[STST_NS_N_DOF];      /* a_j [m/s^2] (Eq. 3) */
    double a_prev;                /* a^I_j, its acceleration target [m/s^2] */
    long step;                    /* j + 1: the number of steps taken */
}} stst_ns_state;

/* Targets of the interval [t_i, t_i+1] (stst.integrators.StepTargets). */
typedef struct {{
    double t;      /* t_i [s] */
    double d;      /* d_EC,i = d^I_i [m] */
    double v;      /* v_EC,i = v^I_i [m/s] (Eq. 2) */
    double a;      /* a_EC,i+1 = a^I_i [m/s^2] (Eq. 6) */
    double d_next; /* d^I_i+1 [m], the displacement-only target */
    double a_prev; /* a^I_i-1 [m/s^2]; 0 when has_a_prev is 0 (the first step) */
    int has_a_prev;
}} stst_targets;

/* At rest at t_0 (d_0 = v_0 = 0). */
void stst_ns_init(stst_ns_state *s);

/* One CDM step from t_i: d_i+1 from a_g,i and f_E,i, then v_i, a_i and the
   interval's targets (the start-up d_-1 = d_0 - dt v_0 + dt^2/2 a_0 at step 0). */
void stst_ns_step(stst_ns_state *s, double ground_acc, double measured_force, stst_targets *out);

/* The {profile} profile's command d, v, a at the offset tau [s] from t_i. */
void stst_ns_profile(const stst_targets *t, double tau, double out[3]);

/* d_i, v_i, a_i of every DOF at the last step's t_i (zeros before the first). */
void stst_ns_response(const stst_ns_state *s, double d[STST_NS_N_DOF], double v[STST_NS_N_DOF],
                      double a[STST_NS_N_DOF]);

#ifdef __cplusplus
}}
#endif

#endif /* STST_NS_H */
"""


def _source(structure: Structure, dt: float, profile: str) -> tuple[str, str, bool]:
    """(the text of stst_ns.c, the mass matrix's description, whether it is bitwise Python's)."""
    A_inv, B, D = cdm_coefficients(structure.M, structure.C, structure.K, dt)
    if scipy.sparse.issparse(B):
        B, D = B.toarray(), D.toarray()
    a_constant, solve, exact_solve = _solve_a(A_inv)
    m_constant, start, mass, exact_start = _mass_start(structure)
    Mi = np.asarray(structure.M @ structure.influence, dtype=float)
    constants = "\n".join(
        (
            a_constant,
            _c_matrix("STST_NS_B", B, "B = K - 2 M/dt^2"),
            _c_matrix("STST_NS_D", D, "D = M/dt^2 - C/(2 dt)"),
            _c_vector("STST_NS_MI", Mi, "M iota: the ground force is -M iota a_g"),
            _c_vector("STST_NS_E", structure.interface_vector, "e_I: the interface force acts here"),
            m_constant,
        )
    )
    text = f"""\
/* {BASENAME}.c -- GENERATED by stst (`stst export c`); do not edit. See {BASENAME}.h. */
#include "{BASENAME}.h"

{constants}
/* 2 dt, dt^2 and dt^2/2 as Python forms them (2 * dt, dt**2, 0.5 * dt**2) */
static const double STST_NS_TWO_DT = {_c_double(2 * dt)};
static const double STST_NS_DT2 = {_c_double(dt**2)};
static const double STST_NS_HALF_DT2 = {_c_double(0.5 * dt**2)};

/* y = a x, each row summed from its first term to its last (stst.arith.matvec) */
static void stst_ns_matvec(const double a[STST_NS_N_DOF][STST_NS_N_DOF], const double x[STST_NS_N_DOF],
                           double y[STST_NS_N_DOF])
{{
    int i, j;
    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        double s = a[i][0] * x[0];
        for (j = 1; j < STST_NS_N_DOF; ++j) {{
            s += a[i][j] * x[j];
        }}
        y[i] = s;
    }}
}}

void stst_ns_init(stst_ns_state *s)
{{
    int i;
    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        s->d[i] = 0.0;
        s->d_prev[i] = 0.0;
        s->v[i] = 0.0;
        s->a[i] = 0.0;
    }}
    s->a_prev = 0.0;
    s->step = 0;
}}

/* start-up from rest (stst.integrators.cdm_start): a_0 = M^-1 F_0, d_-1 = d_0 + dt^2/2 a_0 */
static void stst_ns_start(stst_ns_state *s, const double force[STST_NS_N_DOF])
{{
    double a0[STST_NS_N_DOF];
    int i;
{start}    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        s->d_prev[i] = s->d[i] + STST_NS_HALF_DT2 * a0[i];
    }}
}}

void stst_ns_step(stst_ns_state *s, double ground_acc, double measured_force, stst_targets *out)
{{
    double force[STST_NS_N_DOF], bd[STST_NS_N_DOF], dd[STST_NS_N_DOF], r[STST_NS_N_DOF];
    double next[STST_NS_N_DOF];
    int i;
    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        force[i] = -STST_NS_MI[i] * ground_acc - STST_NS_E[i] * measured_force;
    }}
    if (s->step == 0) {{
        stst_ns_start(s, force);
    }}
    stst_ns_matvec(STST_NS_B, s->d, bd);
    stst_ns_matvec(STST_NS_D, s->d_prev, dd);
    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        r[i] = (force[i] - bd[i]) - dd[i];
    }}
{solve}    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        s->v[i] = (next[i] - s->d_prev[i]) / STST_NS_TWO_DT;
        s->a[i] = ((next[i] - 2.0 * s->d[i]) + s->d_prev[i]) / STST_NS_DT2;
    }}
    out->t = (double)s->step * STST_NS_DT;
    out->d = s->d[STST_NS_INTERFACE_DOF];
    out->v = s->v[STST_NS_INTERFACE_DOF];
    out->a = s->a[STST_NS_INTERFACE_DOF];
    out->d_next = next[STST_NS_INTERFACE_DOF];
    out->has_a_prev = s->step > 0;
    out->a_prev = out->has_a_prev ? s->a_prev : 0.0;
    s->a_prev = out->a;
    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        s->d_prev[i] = s->d[i];
        s->d[i] = next[i];
    }}
    s->step += 1;
}}

/* {profile}: {_PROFILE_TEXT[profile]} (stst.profiles.profile_at) */
void stst_ns_profile(const stst_targets *t, double tau, double out[3])
{{
{_PROFILE_BODY[profile]}}}

void stst_ns_response(const stst_ns_state *s, double d[STST_NS_N_DOF], double v[STST_NS_N_DOF],
                      double a[STST_NS_N_DOF])
{{
    int i;
    for (i = 0; i < STST_NS_N_DOF; ++i) {{
        d[i] = s->d_prev[i];
        v[i] = s->v[i];
        a[i] = s->a[i];
    }}
}}
"""
    return text, mass, exact_solve and exact_start


def c_source(
    structure: Structure,
    dt: float,
    profile: str = "quadratic",
    *,
    fs: float | None = None,
    origin: str = "(none: built from a Structure)",
) -> CSource:
    """Generate the C99 header and source of ``structure`` integrated at ``dt`` with ``profile``.

    Parameters
    ----------
    structure : Structure
        The numerical substructure, dense or sparse (densified), at most
        :data:`MAX_DOF` DOFs.
    dt : float
        Integration step [s], below the CDM limit 2/ω_max.
    profile : {'quadratic', 'cubic', 'linear', 'hold'}
        The command profile compiled into ``stst_ns_profile``.
    fs : float, optional
        Controller rate [Hz], a whole multiple of 1/Δt; defines
        ``STST_NS_FS_HZ`` and ``STST_NS_SAMPLES_PER_STEP``.
    origin : str
        What the model came from (the configuration file), for the header comment.

    Returns
    -------
    CSource

    Raises
    ------
    ParameterError
        More than :data:`MAX_DOF` DOFs, a bad profile, or Δt not a whole
        number of controller samples.
    StabilityError
        Δt at or beyond the CDM stability limit.

    Examples
    --------
    >>> from stst.structure import paper_frame, uniform_shear_frame
    >>> code = c_source(paper_frame(), 1 / 256, "cubic", origin="example")
    >>> print(code.header.splitlines()[1])
     * stst_ns.h -- GENERATED by stst 0.1.0 (`stst export c`); do not edit.
    >>> "STST_NS_MASS[i]" in code.source              # lumped mass: a_0 = F_0 / M_ii
    True
    >>> c_source(uniform_shear_frame(300, 357.5, 586_500.0), 1 / 1024)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: structure: expected at most 256 DOFs for the dense C export, got 300 DOFs
    """
    if not isinstance(structure, Structure):
        raise ParameterError("structure", "a stst.structure.Structure", Described(type(structure).__name__))
    if structure.n_dof > MAX_DOF:
        raise ParameterError(
            "structure",
            f"at most {MAX_DOF} DOFs for the dense C export",
            Described(f"{structure.n_dof} DOFs"),
        )
    check_choice("profile", profile, PROFILES)
    dt = check_positive("dt", dt)
    fs = None if fs is None else check_positive("fs", fs)
    CentralDifference(structure, dt)  # refuses a dt beyond the stability limit, as the Python test does
    source, mass, bitwise = _source(structure, dt, profile)
    header = _header(structure, dt, profile, fs, origin, mass, bitwise)
    return CSource(header, source, structure, dt, profile, fs, bitwise)


def config_c_source(test) -> CSource:
    """:func:`c_source` of a configured STST: its frame, ``test.dt_s``, ``test.profile``, ``test.fs_hz``.

    Parameters
    ----------
    test : stst.config.ConfiguredTest
        From :func:`stst.config.build`; an STST (``test.kind = "stst"``).

    Returns
    -------
    CSource

    Raises
    ------
    ParameterError
        For an STT, which has no numerical substructure.

    Examples
    --------
    >>> from stst.config import build, config_from_dict
    >>> cfg = config_from_dict({"test": {"dt_s": 1 / 256, "duration_s": 0.5, "profile": "linear"},
    ...     "structure": {"preset": "paper-frame"}, "specimen": {"model": "rigid-mass", "mass_kg": 5.0},
    ...     "table": {"kind": "ideal", "derivatives": "differenced"}, "motion": {"synthetic": True}})
    >>> code = config_c_source(build(cfg))
    >>> code.profile, "#define STST_NS_SAMPLES_PER_STEP 8" in code.header
    ('linear', True)
    """
    hybrid = test.hybrid
    if hybrid is None:
        raise ParameterError(
            "test.kind",
            "'stst' (an STT has no numerical substructure to export)",
            test.config["test"]["kind"],
        )
    t = test.config["test"]
    if t["integrator"] != "cdm":
        expected = "'cdm' (the C export writes the paper's explicit CDM; run the others in Python)"
        raise ParameterError("test.integrator", expected, t["integrator"])
    origin = test.config.source or "(a configuration given as a dict)"
    if t["compensation"] is not None:
        origin += f"; test.compensation = {t['compensation']!r} is for the controller to apply"
    if t["lead_s"] or t["latency_samples"]:
        origin += (
            f"; test.lead_s = {t['lead_s']:g} s and test.latency_samples = {t['latency_samples']}"
            " are for the controller to apply"
        )
    return c_source(test.frame, hybrid.dt, hybrid.profile, fs=hybrid.fs, origin=origin)
