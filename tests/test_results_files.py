"""HDF5 results files: lossless chunked compression, standard filters only, the same layout."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from stst.results import HDF5_CHUNK, Result, SignalGroup, load_hdf5

DEFLATE, SHUFFLE = h5py.h5z.FILTER_DEFLATE, h5py.h5z.FILTER_SHUFFLE


def _awkward() -> np.ndarray:
    """Values whose bits a lossy or float32 store would change."""
    rng = np.random.default_rng(1)
    x = rng.standard_normal(70_000) * 1e-3  # longer than one chunk
    x[:5] = [np.nan, np.inf, -np.inf, -0.0, 5e-324]  # NaN, infinities, signed zero, a denormal
    x[5] = 1.0 + 2.0**-52  # needs the full float64 mantissa
    return x


@pytest.fixture
def result() -> Result:
    t = np.arange(70_000) / 2048.0
    fast = SignalGroup(
        "fast",
        1 / 2048,
        {
            "noise": (_awkward(), "m"),
            "smooth": (np.sin(2 * np.pi * 1.5 * t), "m/s"),
            "zeros": (np.zeros(t.size), "N"),
            "copy": (np.sin(2 * np.pi * 1.5 * t), "m/s"),  # identical to smooth: stored once
            "same_values_other_unit": (np.zeros(t.size), "V"),
        },
    )
    slow = SignalGroup("slow", 1 / 256, {"d": (np.linspace(0, 1, 300), "m")}, t0=0.5)
    return Result({"fast": fast, "slow": slow}, config={"case": "test"}, summary={"peak": 1.5})


def test_round_trip_is_bit_identical(result, tmp_path):
    path = tmp_path / "r.h5"
    result.save_hdf5(path)
    back = load_hdf5(path)
    with h5py.File(path) as f:
        for g in result.groups.values():
            assert np.array_equal(f[g.name]["time"][()], g.time)
            for name, (values, unit) in g.signals.items():
                stored = f[g.name][name][()]
                assert stored.dtype == np.float64
                assert np.array_equal(stored.view(np.uint64), values.view(np.uint64))  # bit for bit, NaN too
                assert np.array_equal(stored, values, equal_nan=True)
                assert f[g.name][name].attrs["units"] == unit
                assert np.array_equal(back[g.name][name].view(np.uint64), values.view(np.uint64))
    assert back.config == {"case": "test"} and back.summary == {"peak": 1.5}
    assert back["slow"].t0 == 0.5 and back["slow"].dt == 1 / 256


def test_every_dataset_is_chunked_shuffled_and_gzipped_with_standard_filters(result, tmp_path):
    path = tmp_path / "r.h5"
    result.save_hdf5(path)
    seen = []
    with h5py.File(path) as f:
        for group in f.values():
            for obj in group.values():  # every name, hard links included
                seen.append(obj.name.lstrip("/"))
                assert obj.chunks is not None and obj.chunks[0] <= HDF5_CHUNK
                assert obj.compression == "gzip" and obj.shuffle
                plist = obj.id.get_create_plist()
                filters = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
                assert filters == [SHUFFLE, DEFLATE]  # no plugin: MATLAB's h5read reads it as is
        assert f.attrs["stst_version"] and "config_json" in f.attrs
        assert set(f["fast"]) == {"time", "noise", "smooth", "zeros", "copy", "same_values_other_unit"}
        assert set(f["slow"]) == {"time", "d"}
    assert len(seen) == 8


def test_identical_signals_are_stored_once_and_read_under_both_names(result, tmp_path):
    path = tmp_path / "r.h5"
    result.save_hdf5(path)
    with h5py.File(path) as f:
        fast = f["fast"]
        assert fast["copy"] == fast["smooth"]  # a hard link: one dataset
        assert fast["zeros"] != fast["same_values_other_unit"]  # different units: two datasets
        assert fast["same_values_other_unit"].attrs["units"] == "V"
    frame = load_hdf5(path).to_pandas("fast")
    assert np.array_equal(frame["copy [m/s]"], frame["smooth [m/s]"])


def test_compression_shrinks_smooth_and_constant_signals(tmp_path):
    t = np.arange(61_441) / 2048.0
    zeros = Result({"fast": SignalGroup("fast", 1 / 2048, {"z": (np.zeros(t.size), "m")})})
    smooth = Result({"fast": SignalGroup("fast", 1 / 2048, {"s": (np.sin(t) * np.exp(-t / 9), "m")})})
    zeros.save_hdf5(tmp_path / "z.h5")
    smooth.save_hdf5(tmp_path / "s.h5")
    raw = 2 * t.size * 8  # time and one signal
    assert (tmp_path / "z.h5").stat().st_size < 0.05 * raw
    assert (tmp_path / "s.h5").stat().st_size < 0.75 * raw


def test_an_empty_group_round_trips(tmp_path):
    r = Result({"slow": SignalGroup("slow", 0.1, {"d": (np.zeros(0), "m")})})
    r.save_hdf5(tmp_path / "e.h5")
    back = load_hdf5(tmp_path / "e.h5")
    assert back["slow"].n_samples == 0 and back["slow"].units == {"d": "m"}


def test_a_failed_write_leaves_no_file(result, tmp_path, monkeypatch):
    create = h5py.Group.create_dataset
    calls = {"n": 0}

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 2:
            raise OSError("disk full")
        return create(self, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(OSError, match="disk full"):
        result.save_hdf5(tmp_path / "r.h5")
    assert list(tmp_path.iterdir()) == []
