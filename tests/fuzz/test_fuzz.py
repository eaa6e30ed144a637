"""Malformed inputs into every entry point: never a traceback, a hang or 1 GB.

Truncations, bit flips, spliced bytes, type swaps, huge and non-finite values
and deep nesting, into ``info``, ``estimate``, ``calibrate``, ``stream``,
``convert`` and ``batch`` (see :mod:`tests.fuzz.harness`). ``make test`` runs a
few cases of each (``FUZZ_EXAMPLES``, default 3); ``make fuzz`` runs 10⁴ and
reports the counts.
"""

from __future__ import annotations

import json
import os
import random
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz import harness

#: Share of the cases each entry point gets (calibrate and batch cost the most).
WEIGHTS = {"info": 3, "model": 3, "estimate": 2, "convert": 2, "stream": 3, "batch": 0.5,
           "calibrate": 0.5}
FINE = ("ok", "refused")


def _expect(outcome: str) -> None:
    """A case's outcome is fine; under ``make fuzz`` every case runs and is counted
    (the report says how many were not), so the count is of all 10⁴."""
    if not os.environ.get("FUZZ_CASES"):
        assert outcome in FINE, harness.BAD[-1] if harness.BAD else outcome


def fuzz(name: str) -> settings:
    """Settings of one entry point's test: ``FUZZ_CASES`` (``make fuzz``) shared by
    :data:`WEIGHTS`, random; else ``FUZZ_EXAMPLES`` (default 3) each, the same every run."""
    total = os.environ.get("FUZZ_CASES")
    if total:
        n = max(1, round(int(total) * WEIGHTS[name] / sum(WEIGHTS.values())))
    else:
        n = int(os.environ.get("FUZZ_EXAMPLES", "3"))
    return settings(max_examples=n, deadline=None, database=None, derandomize=not total,
                    suppress_health_check=list(HealthCheck), print_blob=False)


def _json_or_bytes(data: bytes, rng: random.Random) -> bytes:
    """Half the time a structural mutation of the JSON, else a byte-level one."""
    if rng.random() < 0.5:
        return harness.dump_json(harness.mutate_tree(json.loads(data), rng))
    return harness.mutate_bytes(data, rng)


def _toml_or_bytes(data: bytes, rng: random.Random) -> bytes:
    if rng.random() < 0.5:
        tree = harness.mutate_tree(tomllib.loads(data.decode()), rng)
        return _toml(tree).encode("utf-8", "surrogatepass")
    return harness.mutate_bytes(data, rng)


def _toml(tree: object, prefix: str = "") -> str:
    """A tiny TOML writer for the mutated maps (values as JSON literals, which TOML
    mostly shares; what it does not is a malformed map, also worth sending)."""
    if not isinstance(tree, dict):
        try:
            return f"x = {json.dumps(tree)}\n"
        except (RecursionError, ValueError):
            return "x = " + "[" * 5000 + "]" * 5000 + "\n"
    scalars, tables = [], []
    for key, value in tree.items():
        name = json.dumps(str(key))
        if isinstance(value, dict):
            tables.append(f"[{prefix}{name}]\n" + _toml(value, f"{prefix}{name}.")[0:])
        else:
            try:
                text = json.dumps(value).replace("NaN", "nan").replace("Infinity", "inf")
            except (RecursionError, ValueError):
                text = "[" * 5000 + "]" * 5000
            scalars.append(f"{name} = {text}\n")
    return "".join(scalars) + "".join(tables)


@fuzz("info")
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["parquet", "csv",
                                                                      "sidecar"]))
def test_info_on_malformed_recordings(seeds, workdir: Path, seed, kind) -> None:
    rng = random.Random(seed)
    if kind == "parquet":
        path = harness.write(workdir / "r.parquet", harness.mutate_bytes(seeds["parquet"], rng))
    else:
        csv, sidecar = seeds["csv"], seeds["sidecar"]
        if kind == "csv":
            csv = harness.mutate_bytes(csv, rng)
        else:
            sidecar = _json_or_bytes(sidecar, rng)
        path = harness.write(workdir / "r.csv", csv)
        harness.write(workdir / "r.json", sidecar)
    _expect(harness.run_case("info", ["info", str(path)], what=kind))


@fuzz("model")
@given(seed=st.integers(0, 2**32 - 1), command=st.sampled_from(["info", "estimate"]))
def test_malformed_model_files(seeds, workdir: Path, seed, command) -> None:
    rng = random.Random(seed)
    model = harness.write(workdir / "m.json", _json_or_bytes(seeds["model"], rng))
    rec = harness.write(workdir / "r.parquet", seeds["parquet"])
    args = (["info", str(model)] if command == "info" else
            ["estimate", str(rec), "-m", str(model), "-o", str(workdir / "t.csv")])
    _expect(harness.run_case(command, args, what="model"))


@fuzz("estimate")
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["parquet", "csv",
                                                                      "sidecar"]))
def test_estimate_on_malformed_recordings(seeds, workdir: Path, seed, kind) -> None:
    rng = random.Random(seed)
    model = harness.write(workdir / "m.json", seeds["model"])
    if kind == "parquet":
        path = harness.write(workdir / "r.parquet", harness.mutate_bytes(seeds["parquet"], rng))
    else:
        csv = harness.mutate_bytes(seeds["csv"], rng) if kind == "csv" else seeds["csv"]
        sidecar = (_json_or_bytes(seeds["sidecar"], rng) if kind == "sidecar"
                   else seeds["sidecar"])
        path = harness.write(workdir / "r.csv", csv)
        harness.write(workdir / "r.json", sidecar)
    args = ["estimate", str(path), "-m", str(model), "-o", str(workdir / "t.parquet")]
    _expect(harness.run_case("estimate", args, what=kind))


@fuzz("convert")
@given(seed=st.integers(0, 2**32 - 1), mangle=st.sampled_from(["map", "recording"]))
def test_convert_with_malformed_channel_maps_and_recordings(seeds, workdir: Path, seed,
                                                            mangle) -> None:
    rng = random.Random(seed)
    cmap = seeds["channel_map"]
    csv = seeds["csv"]
    if mangle == "map":
        cmap = _toml_or_bytes(cmap, rng)
    else:
        csv = harness.mutate_bytes(csv, rng)
    source = harness.write(workdir / "in.csv", csv)  # no sidecar: the map says the rest
    mapping = harness.write(workdir / "map.toml", cmap)
    args = ["convert", str(source), str(workdir / "out.csv"), "--channels", str(mapping)]
    _expect(harness.run_case("convert", args, what=mangle))


@fuzz("stream")
@given(seed=st.integers(0, 2**32 - 1), binary=st.booleans())
def test_stream_on_malformed_frames(seeds, workdir: Path, seed, binary) -> None:
    rng = random.Random(seed)
    model = harness.write(workdir / "m.json", seeds["model"])
    data = seeds["stream_binary" if binary else "stream_csv"]
    for _ in range(rng.randint(1, 4)):
        data = harness.mutate_bytes(data, rng)
    args = ["stream", "-m", str(model)]
    if binary:
        args += ["--binary", "--sample-rate", "10000", "--with-pressure"]
    stdin: bytes | str = data if binary else data.decode("utf-8", "replace")
    _expect(harness.run_case("stream", args, stdin=stdin, what="frames"))


@fuzz("batch")
@given(seed=st.integers(0, 2**32 - 1))
def test_batch_with_one_malformed_recording(seeds, workdir: Path, seed) -> None:
    rng = random.Random(seed)
    model = harness.write(workdir / "m.json", seeds["model"])
    good = harness.write(workdir / "in" / "good.parquet", seeds["parquet"])
    bad = harness.write(workdir / "in" / "bad.csv", harness.mutate_bytes(seeds["csv"], rng))
    harness.write(workdir / "in" / "bad.json", seeds["sidecar"])
    # one worker: the recordings in this process (the pool's own path is tests/test_batch.py's)
    args = ["batch", str(good), str(bad), "-m", str(model), "-o", str(workdir / "out"),
            "--workers", "1"]
    _expect(harness.run_case("batch", args, what="recording"))


@fuzz("calibrate")
@given(seed=st.integers(0, 2**32 - 1))
def test_calibrate_on_a_campaign_with_a_malformed_file(seeds, workdir: Path, seed) -> None:
    rng = random.Random(seed)
    names = sorted(k for k in seeds if k.startswith("campaign/"))
    victim = rng.choice(names)
    for name in names:
        data = seeds[name] if name != victim else harness.mutate_bytes(seeds[name], rng)
        harness.write(workdir / name, data)
    args = ["calibrate", str(workdir / "campaign"), "-o", str(workdir / "m.json"),
            "--methods", "deflection_rls,lateral_mlr"]
    _expect(harness.run_case("calibrate", args, what="campaign"))


def test_the_alarm_records_that_it_rang_even_when_its_exception_is_swallowed() -> None:
    """A case whose code catches the alarm's exception is still a hang: the alarm's
    own record says it rang (the signal is sent here, no clock is read)."""
    import signal

    with harness._alarm(harness.GUARD_SECONDS) as rang:
        assert rang == []
        try:
            os.kill(os.getpid(), signal.SIGALRM)
        except harness.Hang:
            pass  # swallowed, as a case's code might
    assert rang == [True]
