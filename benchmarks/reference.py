"""A plain reference implementation of the paper's load and slip angle estimator.

Run::

    python benchmarks/reference.py calibrate CAMPAIGN_DIR -o ref_model.json
    python benchmarks/reference.py estimate FILE.parquet -m ref_model.json -o out.parquet
    python benchmarks/reference.py floor FILE.parquet

What a competent engineer writes in an afternoon from Singh & Taheri (2019),
"Accelerometer based method for tire load and slip angle estimation",
Vibration 2(2), 174-186, using numpy and pyarrow only, vectorised over
revolutions, without smarttire: it is the yardstick ``bench_end_to_end.py``
times ``smarttire estimate`` against.

1. Read the needed columns of a Parquet file straight into numpy (pyarrow).
2. Contact patches: dips of the smoothed radial acceleration below half of its
   local level (median of 0.1 s blocks); the patch centre is the midpoint of
   the two threshold crossings, interpolated between samples.
3. Revolution ``k`` runs between the midpoints to the neighbouring patch centres,
   resampled to 1024 angles (one vectorised linear interpolation for all).
4. Radial and lateral deflection: integrate twice in the frequency domain,
   harmonics 0 and 1 dropped (one 2-D FFT): ``D_k = -A_k / (2πk/T)²``.
5. Peak radial deflection d [m] at the patch; equation (1),
   ``d = p00 + p10·F + p01·P + p11·F·P + p02·P²`` (F load [N], P pressure
   [kPa]), fitted by least squares on a campaign and inverted for F.
6. Load tracked by a scalar recursive least squares with forgetting (an
   exponential smoother of the per-revolution loads).
7. Slip angle [deg]: linear regression on the peak lateral deflection and its
   initial slope over the leading half of the patch.

``floor`` does nothing of this: it starts, imports numpy and pyarrow.parquet,
reads the columns an estimate needs (time, the three axes, pressure) as
float64 arrays in blocks of :data:`FLOOR_BLOCK` rows on one thread, as
``smarttire estimate`` reads them, and exits. No Python program that reads
this file with pyarrow can be faster, so its wall time bounds every
real-time factor from above.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

N_ANGLES = 1024  # points per revolution
PATCH = 40  # half-width of the contact patch window [points of N_ANGLES], about ±14°
FORGETTING = 0.2  # RLS forgetting factor per revolution (steady gain 1 - λ = 0.8)
BATCH = 4096  # revolutions resampled and integrated at a time (bounds the memory)
FLOOR_COLUMNS = ("time", "acc_radial", "acc_tangential", "acc_lateral", "pressure")
FLOOR_BLOCK = 1 << 18  # rows a block (smarttire's read block)


def read(path: Path, names: list[str]) -> tuple[dict[str, np.ndarray], dict, float]:
    """Columns ``names`` that the file has [SI, kPa, deg], its metadata, sample rate [Hz]."""
    f = pq.ParquetFile(path)
    table = f.read(columns=[n for n in names if n in f.schema_arrow.names])
    cols = {}
    for name, column in zip(table.column_names, table.columns, strict=True):
        a = column.combine_chunks()
        if a.type == pa.float64() and a.null_count == 0:  # ``to_numpy`` imports pandas
            cols[name] = np.frombuffer(a.buffers()[1], np.float64, len(a), 8 * a.offset)
        else:
            cols[name] = np.asarray(a.to_numpy(zero_copy_only=False), dtype=np.float64)
    meta = json.loads((f.schema_arrow.metadata or {}).get(b"smarttire", b"{}"))
    rate = meta.get("sample_rate") or 1.0 / np.median(np.diff(cols["time"]))
    return cols, meta, float(rate)


def patch_centres(radial: np.ndarray, fs: float) -> np.ndarray:
    """Contact patch centres [samples, fractional] from the radial acceleration [m/s²]."""
    w = max(1, round(0.0005 * fs))
    smooth = np.convolve(radial, np.full(w, 1.0 / w), mode="same")
    block = round(0.1 * fs)
    nb = radial.size // block
    level = np.median(radial[: nb * block].reshape(nb, block), axis=1)
    level = np.repeat(np.r_[level, level[-1:]], block)[: radial.size]
    rel = smooth - 0.5 * level
    edge = np.diff((rel < 0).astype(np.int8))
    down, up = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
    up = up[up > down[0]] if down.size else up
    down = down[: up.size]
    t_down = down + rel[down] / (rel[down] - rel[down + 1])
    t_up = up + rel[up] / (rel[up] - rel[up + 1])
    keep = t_up - t_down > 0.001 * fs  # a patch lasts milliseconds; shorter is noise
    return 0.5 * (t_down + t_up)[keep]


def features(cols: dict[str, np.ndarray], fs: float) -> dict[str, np.ndarray]:
    """Per revolution: centre time [s], period [s], peak radial deflection [m],
    peak lateral deflection [m] and its initial slope [m/rad]."""
    c = patch_centres(cols["acc_radial"], fs)
    start, stop = 0.5 * (c[:-2] + c[1:-1]), 0.5 * (c[1:-1] + c[2:])
    ok = (stop - start > 0.02 * fs) & (stop - start < 1.0 * fs)
    start, stop, centre = start[ok], stop[ok], c[1:-1][ok]
    t = cols["time"]
    parts = [_patch_deflections(cols, fs, start[i : i + BATCH], stop[i : i + BATCH],
                                centre[i : i + BATCH]) for i in range(0, centre.size, BATCH)]
    radial, lateral = (np.vstack([p[j] for p in parts]) if parts
                       else np.zeros((0, 2 * PATCH + 1)) for j in (0, 1))
    phi = 2 * np.pi * np.arange(PATCH + 1) / N_ANGLES  # leading half of the patch [rad]
    y = lateral[:, : PATCH + 1]
    slope = ((phi - phi.mean()) * (y - y.mean(axis=1, keepdims=True))).sum(axis=1)
    return {
        "time": np.interp(centre, np.arange(t.size), t),
        "period": (stop - start) / fs,
        # Radial acceleration is positive toward the axis, and so is the deflection.
        "deflection": radial.max(axis=1),
        "lateral_peak": lateral[np.arange(len(lateral)), np.abs(lateral).argmax(axis=1)],
        "lateral_slope": slope / ((phi - phi.mean()) ** 2).sum(),
    }


def _patch_deflections(cols: dict[str, np.ndarray], fs: float, start: np.ndarray,
                       stop: np.ndarray, centre: np.ndarray) -> list[np.ndarray]:
    """Radial and lateral deflection [m] around the patch of a batch of revolutions
    (batches keep the (revolutions × 1024) arrays to a few tens of MB)."""
    pos = start[:, None] + (stop - start)[:, None] * (np.arange(N_ANGLES) / N_ANGLES)
    i0 = pos.astype(np.int64)
    frac = pos - i0
    k = np.arange(N_ANGLES // 2 + 1)
    omega = 2 * np.pi * k / ((stop - start)[:, None] / fs)
    gain = np.where(k > 1, -1.0 / np.maximum(omega, 1e-12) ** 2, 0.0)
    mid = np.rint(N_ANGLES * (centre - start) / (stop - start)).astype(np.int64)
    window = mid[:, None] + np.arange(-PATCH, PATCH + 1)
    rows = np.arange(centre.size)[:, None]
    out = []
    for axis in ("radial", "lateral"):
        x = cols[f"acc_{axis}"]
        acc = x[i0] * (1 - frac) + x[i0 + 1] * frac  # (revolutions, N_ANGLES)
        d = np.fft.irfft(np.fft.rfft(acc, axis=1) * gain, N_ANGLES, axis=1)
        out.append(d[rows, window])
    return out


def value(cols: dict[str, np.ndarray], meta: dict, name: str, at: np.ndarray) -> np.ndarray:
    """Channel ``name`` at the times ``at`` [s] (from its column, or its metadata constant)."""
    if name in cols:
        return np.interp(at, cols["time"], cols[name])
    return np.full(at.size, float(meta[name]))


def floor(path: Path) -> int:
    """Read :data:`FLOOR_COLUMNS` (those the file has) as float64 in blocks; the rows read."""
    f = pq.ParquetFile(path)
    names = [n for n in FLOOR_COLUMNS if n in f.schema_arrow.names]
    rows = 0
    for batch in f.iter_batches(batch_size=FLOOR_BLOCK, columns=names, use_threads=False):
        for column in batch.columns:
            if column.type == pa.float64() and column.null_count == 0:
                np.frombuffer(column.buffers()[1], np.float64, len(column), 8 * column.offset)
            else:
                np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.float64)
        rows += batch.num_rows
    return rows


def eq1_terms(f: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones_like(f), f, p, f * p, p**2])


def calibrate(folder: Path) -> dict:
    """Fit equation (1) and the slip regression on every Parquet file of ``folder``."""
    rows = []
    for path in sorted(folder.glob("*.parquet")):
        cols, meta, fs = read(path, ["time", "acc_radial", "acc_lateral", "pressure", "load",
                                     "slip_angle"])
        feat = features(cols, fs)
        rows.append(np.column_stack([feat["deflection"], feat["lateral_peak"],
                                     feat["lateral_slope"]]
                                    + [value(cols, meta, n, feat["time"])
                                       for n in ("load", "pressure", "slip_angle")]))
    d, lat, slope, f, p, alpha = np.vstack(rows).T
    p_eq1 = np.linalg.lstsq(eq1_terms(f, p), d, rcond=None)[0]
    x_slip = np.column_stack([np.ones_like(lat), lat, slope])
    p_slip = np.linalg.lstsq(x_slip, alpha, rcond=None)[0]
    r2 = [1 - np.var(y - x @ b) / np.var(y)
          for x, b, y in ((eq1_terms(f, p), p_eq1, d), (x_slip, p_slip, alpha))]
    print(f"{d.size} revolutions; R² deflection {r2[0]:.4f}, slip angle {r2[1]:.4f}")
    return {"eq1": p_eq1.tolist(), "slip": p_slip.tolist(), "forgetting": FORGETTING}


def estimate(path: Path, model: dict) -> dict[str, np.ndarray]:
    """Per revolution: time [s], deflection [m], load raw and tracked [N], slip [deg]."""
    cols, meta, fs = read(path, ["time", "acc_radial", "acc_lateral", "pressure"])
    feat = features(cols, fs)
    p = value(cols, meta, "pressure", feat["time"])
    p00, p10, p01, p11, p02 = model["eq1"]
    raw = (feat["deflection"] - p00 - p01 * p - p02 * p**2) / (p10 + p11 * p)
    # Scalar RLS with forgetting λ: gain = P/(λ + P), P <- P(1 - gain)/λ.
    lam, cov, est = model["forgetting"], 1e6, raw[0] if raw.size else 0.0
    tracked = np.empty_like(raw)
    for i, y in enumerate(raw.tolist()):
        g = cov / (lam + cov)
        est += g * (y - est)
        cov = (1 - g) * cov / lam
        tracked[i] = est
    b0, b1, b2 = model["slip"]
    slip = b0 + b1 * feat["lateral_peak"] + b2 * feat["lateral_slope"]
    return {"time": feat["time"], "radial_deflection": feat["deflection"],
            "load_raw": raw, "load": tracked, "slip_angle": slip}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    cal = sub.add_parser("calibrate", help="fit equation (1) and the slip regression")
    cal.add_argument("campaign", type=Path)
    cal.add_argument("-o", "--output", type=Path, required=True)
    est = sub.add_parser("estimate", help="per-revolution load and slip angle")
    est.add_argument("recording", type=Path)
    est.add_argument("-m", "--model", type=Path, required=True)
    est.add_argument("-o", "--output", type=Path, required=True)
    flo = sub.add_parser("floor", help="only read what an estimate needs (a lower bound)")
    flo.add_argument("recording", type=Path)
    args = parser.parse_args()
    if args.command == "floor":
        print(f"read {floor(args.recording)} rows")
    elif args.command == "calibrate":
        args.output.write_text(json.dumps(calibrate(args.campaign), indent=2))
        print(f"wrote {args.output}")
    else:
        out = estimate(args.recording, json.loads(args.model.read_text()))
        # From the buffers: pa.array(ndarray) and pa.table(dict) import pandas (0.2 s+).
        arrays = [pa.Array.from_buffers(pa.float64(), v.size, [None, pa.py_buffer(
            np.ascontiguousarray(v, dtype=np.float64))]) for v in out.values()]
        pq.write_table(pa.Table.from_arrays(arrays, names=list(out)), args.output)
        print(f"wrote {args.output}: {out['time'].size} revolutions")


if __name__ == "__main__":
    main()
