"""Reading a test description: parse, validate (:mod:`stst.config.schema`) and check that it builds."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stst.config.build import build
from stst.config.schema import TestConfig, validate_config
from stst.errors import Described, ParameterError


def config_from_dict(
    data: Mapping[str, Any],
    base: str | Path | None = None,
    *,
    check_build: bool = True,
    allow_builder_path: bool = False,
) -> TestConfig:
    """Validate a configuration given as a dict (the parsed TOML) and check that it builds.

    Parameters
    ----------
    data : mapping
        Sections as in the module docstring.
    base : str or pathlib.Path, optional
        Folder that a relative ``motion.file`` resolves against (the current
        directory by default).
    check_build : bool, optional
        Build the test once to check it (the default); False for a caller that
        builds it next anyway (a sweep), which then sees the same errors.
    allow_builder_path : bool, optional
        Allow a ``structure.builder`` outside ``base`` (and its subfolders).
        The builder is Python that runs when the test is built, with the
        rights of the user: a configuration with one is code to be trusted as
        such, and by default it may run only a file that lies beside it.

    Returns
    -------
    TestConfig

    Raises
    ------
    ParameterError
        For any bad key or value, naming its dotted key (``StabilityError`` for
        a Δt beyond the CDM limit or unstable gains).

    Examples
    --------
    >>> config_from_dict({"test": {"dt_s": "0.01"}})
    Traceback (most recent call last):
    ...
    stst.errors.ParameterError: test.dt_s: expected a number > 0 [s], got '0.01'
    """
    base = Path.cwd() if base is None else Path(base)
    config = TestConfig(validate_config(data, base, allow_builder_path))
    if check_build:
        build(config)
    return config


def load_config(path: str | Path, *, allow_builder_path: bool = False) -> TestConfig:
    """Read, validate and check a TOML test description; nothing runs but a ``structure.builder``.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file. A relative ``motion.file`` resolves against its folder.
    allow_builder_path : bool, optional
        Allow a ``structure.builder`` outside the file's folder (see
        :func:`config_from_dict`; ``--allow-builder-path`` on the command line).

    Returns
    -------
    TestConfig

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ParameterError
        For invalid TOML or any bad key or value (see :func:`config_from_dict`).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "t.toml").write_text('''
    ... [test]
    ... dt_s = 0.00390625
    ... duration_s = 1.0
    ... [structure]
    ... preset = "paper-frame"
    ... [specimen]
    ... model = "rigid-mass"
    ... mass_kg = 10.0
    ... [table]
    ... kind = "ideal"
    ... [motion]
    ... synthetic = true
    ... ''')
    >>> load_config(folder / "t.toml")["test"]["profile"]
    'quadratic'
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"configuration file not found: {path}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(str(path), "a valid TOML file", Described(str(err))) from None
    config = config_from_dict(data, base=path.resolve().parent, allow_builder_path=allow_builder_path)
    return TestConfig(config.data, source=str(path.resolve()))
