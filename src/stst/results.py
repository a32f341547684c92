"""Results of a simulated test: named signals with units, and the files they are saved to.

A :class:`Result` holds one or more :class:`SignalGroup` s, each a set of
signals on one uniform time grid (a hybrid test has two: the controller rate
``fast`` and the integration step ``slow``), plus the test's configuration and
scalar summaries. Files are written atomically: to a temporary name in the same
folder, renamed when complete, so a crash never leaves a file that looks
complete.

Formats: HDF5 (``.h5``: one group per signal group, a dataset per signal with a
``units`` attribute, the configuration as JSON and the package version as root
attributes), CSV (one file per group, units in the header) and MATLAB
(``.mat``: one struct per group, readable by ``load`` and
:func:`scipy.io.loadmat`).

Examples
--------
>>> import numpy as np
>>> g = SignalGroup("fast", dt=0.5, signals={"x": (np.arange(3.0), "m")})
>>> r = Result(groups={"fast": g}, config={"case": "demo"})
>>> r.to_pandas("fast").columns.tolist()
['time [s]', 'x [m]']
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stst.errors import Described, ParameterError, check_positive

__all__ = [
    "SignalGroup",
    "Result",
    "atomic_path",
    "kinematic_signals",
    "load_hdf5",
    "json_default",
    "HDF5_CHUNK",
    "HDF5_GZIP_LEVEL",
]

#: Samples per HDF5 chunk (512 KiB of float64): large enough for the shuffle and
#: gzip filters to work well, small enough for the default 1 MiB chunk caches.
HDF5_CHUNK = 65536
#: gzip (deflate) level of the HDF5 datasets; higher levels gain < 1 % and take twice as long.
HDF5_GZIP_LEVEL = 4


def _hdf5_storage(values: np.ndarray) -> dict[str, Any]:
    """h5py ``create_dataset`` keywords: chunked, shuffled and gzip-compressed (lossless)."""
    if values.size == 0:
        return {}  # an empty dataset cannot be chunked; nothing to compress
    return {
        "chunks": (min(values.size, HDF5_CHUNK),),
        "compression": "gzip",
        "compression_opts": HDF5_GZIP_LEVEL,
        "shuffle": True,
    }


def kinematic_signals(prefix: str, motion: np.ndarray) -> dict[str, tuple[np.ndarray, str]]:
    """Name the columns of a (N, 3) displacement–velocity–acceleration array as signals.

    Examples
    --------
    >>> import numpy as np
    >>> sorted(kinematic_signals("table", np.zeros((2, 3))))
    ['table_a', 'table_d', 'table_v']
    """
    return {
        f"{prefix}_d": (motion[:, 0], "m"),
        f"{prefix}_v": (motion[:, 1], "m/s"),
        f"{prefix}_a": (motion[:, 2], "m/s^2"),
    }


@dataclass(frozen=True)
class SignalGroup:
    """Signals sampled on one uniform grid t_k = t0 + k·dt.

    Parameters
    ----------
    name : str
        Group name (``'fast'``, ``'slow'``, …), a valid identifier.
    dt : float
        Sample interval [s].
    signals : mapping of str to (array, str)
        Signal name → (1-D array, unit). All arrays have the same length.
    t0 : float
        Time of the first sample [s].

    Examples
    --------
    >>> g = SignalGroup("slow", 0.1, {"d": ([0.0, 1.0], "m"), "v": ([1.0, 1.0], "m/s")})
    >>> g.time.tolist(), g.units["v"]
    ([0.0, 0.1], 'm/s')
    """

    name: str
    dt: float
    signals: Mapping[str, tuple[Any, str]]
    t0: float = 0.0

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ParameterError("name", "a valid identifier", self.name)
        check_positive("dt", self.dt)
        arrays: dict[str, tuple[np.ndarray, str]] = {}
        length = None
        for key, (values, unit) in self.signals.items():
            array = np.asarray(values, dtype=float)
            if array.ndim != 1:
                raise ParameterError(f"signals[{key!r}]", "a 1-D array", Described(f"shape {array.shape}"))
            if length is None:
                length = array.size
            elif array.size != length:
                raise ParameterError(
                    f"signals[{key!r}]", f"{length} samples like the others", Described(f"{array.size}")
                )
            arrays[key] = (array, str(unit))
        object.__setattr__(self, "signals", arrays)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return next(iter(self.signals.values()))[0].size if self.signals else 0

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self.t0 + np.arange(self.n_samples) * self.dt

    @property
    def units(self) -> dict[str, str]:
        """Signal name → unit."""
        return {k: u for k, (_, u) in self.signals.items()}

    def __getitem__(self, key: str) -> np.ndarray:
        try:
            return self.signals[key][0]
        except KeyError:
            raise ParameterError("signal", "one of " + ", ".join(self.signals), key) from None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; rename it to ``path`` only if the block succeeds.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("done")
    >>> target.read_text()
    'done'
    >>> oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())
    True
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(handle)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes the file private; give it the usual mode
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


@dataclass
class Result:
    """Recorded signals of one simulated test, its configuration and scalar summaries.

    Parameters
    ----------
    groups : dict of str to SignalGroup
    config : dict
        The full configuration of the test (JSON-serialisable).
    summary : dict
        Scalar results (metrics) of the test.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> g = SignalGroup("fast", 0.01, {"force": (np.ones(4), "N")})
    >>> r = Result({"fast": g}, config={"seed": 1}, summary={"peak": 1.0})
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> r.save_hdf5(folder / "run.h5")
    >>> load_hdf5(folder / "run.h5").summary["peak"]
    1.0
    """

    groups: dict[str, SignalGroup]
    config: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> SignalGroup:
        try:
            return self.groups[key]
        except KeyError:
            raise ParameterError("group", "one of " + ", ".join(self.groups), key) from None

    def to_pandas(self, group: str):
        """The signals of ``group`` as a :class:`pandas.DataFrame`, columns ``'name [unit]'``."""
        import pandas as pd

        g = self[group]
        data = {"time [s]": g.time}
        data.update({f"{k} [{u}]": v for k, (v, u) in g.signals.items()})
        return pd.DataFrame(data)

    def _attrs(self) -> dict[str, str]:
        from stst import __version__

        return {
            "stst_version": __version__,
            "config_json": json.dumps(self.config, default=json_default),
            "summary_json": json.dumps(self.summary, default=json_default),
        }

    def save_hdf5(self, path: str | Path) -> None:
        """Write all groups, the configuration and the version to an HDF5 file (atomically).

        Every dataset is chunked (:data:`HDF5_CHUNK` samples at most) and
        compressed losslessly with the filters every HDF5 reader has (byte
        shuffle, then gzip level :data:`HDF5_GZIP_LEVEL`): reading back gives
        the same float64 arrays bit for bit, and MATLAB's ``h5read``, h5py and
        pandas read the file without plugins. A signal identical to one already
        written (same samples and unit, e.g. a command equal to its target) is
        stored once and hard-linked under its second name: both names read
        as ordinary datasets.

        Parameters
        ----------
        path : str or pathlib.Path
            The ``.h5`` file; its folder is created if missing.

        Examples
        --------
        >>> import numpy as np, tempfile, pathlib, h5py
        >>> x = np.sin(np.arange(5000) * 0.01)
        >>> r = Result({"fast": SignalGroup("fast", 0.01, {"x": (x, "m"), "y": (x, "m")})})
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "r.h5"
        >>> r.save_hdf5(path)
        >>> with h5py.File(path) as f:
        ...     ds = f["fast/x"]
        ...     ds.compression, ds.shuffle, ds.dtype.name, np.array_equal(ds[()], x), f["fast/y"] == ds
        ('gzip', True, 'float64', True, True)
        """
        import h5py

        with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
            for key, value in self._attrs().items():
                f.attrs[key] = value
            written: dict[tuple[bytes, str], list[tuple[np.ndarray, Any]]] = {}

            def put(grp, name: str, values: np.ndarray, unit: str) -> None:
                values = np.ascontiguousarray(values)
                key = (hashlib.blake2b(values.tobytes(), digest_size=16).digest(), unit)
                for other, dataset in written.get(key, []):
                    if (
                        other.dtype == values.dtype
                        and other.shape == values.shape
                        and other.tobytes() == values.tobytes()
                    ):
                        grp[name] = dataset  # a hard link: the same dataset under a second name
                        return
                dataset = grp.create_dataset(name, data=values, **_hdf5_storage(values))
                dataset.attrs["units"] = unit
                written.setdefault(key, []).append((values, dataset))

            for g in self.groups.values():
                grp = f.create_group(g.name)
                grp.attrs["dt"] = g.dt
                grp.attrs["t0"] = g.t0
                put(grp, "time", g.time, "s")
                for name, (values, unit) in g.signals.items():
                    put(grp, name, values, unit)

    def save_csv(self, folder: str | Path, stem: str = "result") -> list[Path]:
        """Write one CSV per group, ``<stem>_<group>.csv``; return the paths."""
        paths = []
        for name in self.groups:
            path = Path(folder) / f"{stem}_{name}.csv"
            frame = self.to_pandas(name)
            _atomic_write(path, lambda tmp, fr=frame: fr.to_csv(tmp, index=False, float_format="%.10g"))
            paths.append(path)
        return paths

    def save_mat(self, path: str | Path) -> None:
        """Write a MATLAB ``.mat`` file: one struct per group (``time`` and signals) and ``units``."""
        import scipy.io

        content: dict[str, Any] = {}
        for g in self.groups.values():
            struct = {"time": g.time}
            struct.update({k: v for k, (v, _) in g.signals.items()})
            content[g.name] = struct
            content[f"{g.name}_units"] = {k: u for k, (_, u) in g.signals.items()}
        content.update(self._attrs())
        _atomic_write(path, lambda tmp: scipy.io.savemat(tmp, content, long_field_names=True))


def _atomic_write(path: str | Path, write: Callable[[Path], Any]) -> None:
    with atomic_path(path) as tmp:
        write(tmp)


def json_default(value: Any) -> Any:
    """The ``default`` of :func:`json.dumps` for the configurations and summaries of a result.

    Parameters
    ----------
    value : object
        A value :mod:`json` cannot write itself.

    Returns
    -------
    object
        A numpy array as a list, a numpy scalar as its Python value, a path as
        its string.

    Raises
    ------
    TypeError
        For any other type (as :func:`json.dumps` expects).

    Examples
    --------
    >>> import json
    >>> json.dumps({"k": np.arange(2), "dt": np.float64(0.5), "file": Path("a.AT2")}, default=json_default)
    '{"k": [0, 1], "dt": 0.5, "file": "a.AT2"}'
    >>> json.dumps({1j}, default=json_default)
    Traceback (most recent call last):
    ...
    TypeError: not JSON serialisable: set
    """
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def load_hdf5(path: str | Path) -> Result:
    """Read a :class:`Result` written by :meth:`Result.save_hdf5`.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    Result

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "r.h5"
    >>> Result({"slow": SignalGroup("slow", 0.1, {"d": (np.zeros(2), "m")})}).save_hdf5(path)
    >>> load_hdf5(path)["slow"].units
    {'d': 'm'}
    """
    import h5py

    groups = {}
    with h5py.File(path, "r") as f:
        config = json.loads(f.attrs["config_json"])
        summary = json.loads(f.attrs["summary_json"])
        for name, grp in f.items():
            signals = {k: (grp[k][()], grp[k].attrs["units"]) for k in grp if k != "time"}
            groups[name] = SignalGroup(name, float(grp.attrs["dt"]), signals, float(grp.attrs["t0"]))
    return Result(groups, config=config, summary=summary)
