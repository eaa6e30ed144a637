"""MATLAB files: v5 written by scipy.io (plain variables and a struct), v7.3
written with h5py the way MATLAB lays it out, round trips, and bad files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.io

import smarttire
from smarttire import DataError, Recording
from smarttire.io.chunked import iter_blocks

N = 500


def _arrays() -> dict[str, np.ndarray]:
    t = np.arange(N) / 500.0
    return {"time": t, "acc_radial": 3 + np.sin(t), "acc_tangential": np.cos(t)}


def test_v5_plain_variables(tmp_path: Path) -> None:
    data = _arrays()
    scipy.io.savemat(tmp_path / "run.mat", {
        **{k: v.reshape(-1, 1) for k, v in data.items()},
        "fs": 500.0, "pressure": 225.0, "driver": "A. N. Other", "calib": np.arange(3.0),
        "units": {"acc_radial": "g"},
    })
    rec = smarttire.read(tmp_path / "run.mat")
    np.testing.assert_array_equal(rec.time, data["time"])
    np.testing.assert_allclose(rec.acc_radial, data["acc_radial"] * 9.80665, rtol=1e-15)
    assert rec.sample_rate == 500.0 and not rec.sample_rate_inferred
    assert rec.constant("pressure") == 225.0
    assert rec.metadata["mat"] == {"driver": "A. N. Other"}
    assert any("left out variables of another length" in h and "calib (3)" in h
               for h in rec.history)


def test_v5_struct(tmp_path: Path) -> None:
    data = _arrays()
    scipy.io.savemat(tmp_path / "run.mat", {"rec": {**data, "sample_rate": 500.0}})
    rec = smarttire.read(tmp_path / "run.mat")
    np.testing.assert_array_equal(rec.acc_tangential, data["acc_tangential"])
    assert rec.sample_rate == 500.0


def _v73(path: Path, data: dict[str, np.ndarray], meta: str | None = None) -> None:
    """A v7.3 file as MATLAB writes it: HDF5 behind a 512-byte header, column
    vectors stored transposed, texts as uint16 with MATLAB_class 'char'."""
    import h5py
    with h5py.File(path, "w", userblock_size=512) as f:
        group = f.create_group("rec")
        group.attrs["MATLAB_class"] = np.bytes_("struct")
        for name, values in data.items():
            ds = group.create_dataset(name, data=values.reshape(1, -1), chunks=(1, 128))
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        if meta is not None:
            ds = group.create_dataset("smarttire", data=np.frombuffer(
                meta.encode("utf-16-le"), dtype=np.uint16).reshape(-1, 1))
            ds.attrs["MATLAB_class"] = np.bytes_("char")
    with open(path, "r+b") as f:
        f.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan 1 00:00:00 2024 "
                b"HDF5 schema 1.00 .".ljust(116) + bytes(12))


def test_v73(tmp_path: Path) -> None:
    data = _arrays()
    meta = json.dumps({"format": "smarttire-recording", "version": 1, "sample_rate": 500.0,
                       "tread_depth": 5.0})
    _v73(tmp_path / "run.mat", data, meta)
    rec = smarttire.read(tmp_path / "run.mat")
    np.testing.assert_array_equal(rec.time, data["time"])
    np.testing.assert_array_equal(rec.acc_radial, data["acc_radial"])
    assert rec.constant("tread_depth") == 5.0
    blocks = list(iter_blocks(tmp_path / "run.mat", block_samples=200))
    assert [b.n_samples for b in blocks] == [200, 200, 100]
    np.testing.assert_array_equal(np.concatenate([b.time for b in blocks]), data["time"])


def test_round_trip_v5(tmp_path: Path) -> None:
    rec = Recording({**_arrays(), "load": np.full(N, 5000.0), "strain": np.zeros(N)}, 500.0,
                    {"tire": {"size": "205/55R16"}, "units": {"strain": "um/m"}}, ["step"])
    path = smarttire.write(rec, tmp_path / "run.mat")
    back = smarttire.read(path)
    assert back.equals(rec) and back.history == rec.history
    raw = scipy.io.loadmat(path)  # MATLAB's view: column vectors
    assert raw["acc_radial"].shape == (N, 1)
    np.testing.assert_array_equal(raw["load"][:, 0], rec["load"])


def test_write_rejects_names_matlab_cannot_hold(tmp_path: Path) -> None:
    rec = Recording({**_arrays(), "wheel speed": np.zeros(N)}, 500.0)
    with pytest.raises(DataError, match="'wheel speed' cannot be a MATLAB variable name"):
        smarttire.write(rec, tmp_path / "run.mat")
    assert list(tmp_path.iterdir()) == []


def test_wrong_content(tmp_path: Path) -> None:
    (tmp_path / "run.mat").write_text("this is a text file\n" * 20)
    with pytest.raises(DataError, match=r"run\.mat: not a readable MATLAB file"):
        smarttire.read(tmp_path / "run.mat")


@pytest.mark.parametrize("v73", [False, True])
def test_truncated(tmp_path: Path, v73: bool) -> None:
    path = tmp_path / "run.mat"
    if v73:
        _v73(path, _arrays())
    else:
        smarttire.write(Recording(_arrays(), 500.0), path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match=r"run\.mat: .*(truncated|corrupt)"):
        smarttire.read(path)
