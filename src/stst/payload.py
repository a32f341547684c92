"""What a shaking table can carry: its payload, and the mass its explicit reaction coupling bears.

Both checks run before a test starts (:class:`~stst.hybrid.HybridTest`, the
shaking table test of :mod:`stst.reference`), so that a specimen the table
cannot carry is refused with its mass and the table's, not found out by a
diverging run.
"""

from __future__ import annotations

from stst.errors import Described, ParameterError

__all__ = ["check_carried_mass", "check_payload"]


def check_carried_mass(table, mass_kg: float) -> None:
    """Refuse a carried mass that makes the table's explicit reaction coupling unstable.

    With control–structure interaction (``table_mass_kg`` set) the specimen's
    force enters the table one sample late; for a rigid mass M on a table of mass
    m_t the table acceleration then obeys a_k ≈ −(M/m_t)·a_{k−1} + …, which grows
    without bound once M ≥ m_t. A table without a mass (no interaction) or an
    ideal table accepts any mass.

    Parameters
    ----------
    table : ShakingTable or IdealTable
        The transfer system.
    mass_kg : float
        Mass it carries [kg].

    Raises
    ------
    ParameterError
        Naming ``table_mass_kg``, the carried mass and the table's.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> check_carried_mass(paper_table(table_mass_kg=2000.0), 1500.0)
    >>> check_carried_mass(paper_table(table_mass_kg=1000.0), 1500.0)
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: table_mass_kg: expected a table mass above the 1500 kg it carries (with control-structure interaction the one-sample-late reaction is unstable when the carried mass exceeds the table's), got 1000.0
    """
    table_mass = getattr(table, "table_mass_kg", None)
    if table_mass is not None and mass_kg >= table_mass:
        raise ParameterError(
            "table_mass_kg",
            f"a table mass above the {mass_kg:g} kg it carries (with control-structure interaction the "
            "one-sample-late reaction is unstable when the carried mass exceeds the table's)",
            table_mass,
        )


def check_payload(table, mass_kg: float, what: str = "specimen") -> None:
    """Refuse a load heavier than the table's payload (``table.limits.payload_kg``).

    Parameters
    ----------
    table : ShakingTable or IdealTable
        The transfer system; one without limits or payload accepts any mass.
    mass_kg : float
        Mass it would carry [kg].
    what : str
        What is carried, for the message (``"specimen"``, ``"structure"``).

    Raises
    ------
    ParameterError
        Naming ``what``, the payload and the mass.

    Examples
    --------
    >>> from stst.table import paper_table
    >>> check_payload(paper_table(), 1165.0)
    >>> check_payload(paper_table(), 12000.0, "structure")
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: structure: expected a structure of at most 10000 kg (the table's payload), got 12000 kg
    """
    limits = getattr(table, "limits", None)
    payload = None if limits is None else limits.payload_kg
    if payload is not None and mass_kg > payload:
        raise ParameterError(
            what, f"a {what} of at most {payload:g} kg (the table's payload)", Described(f"{mass_kg:g} kg")
        )
