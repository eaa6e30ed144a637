"""Malformed inputs into every entry point: never a traceback, a hang or 1 GB.

Truncations, bit flips, spliced bytes, type swaps, huge and non-finite values
and deep nesting, into ``info``, ``estimate``, ``calibrate``, ``stream``,
``convert`` and ``batch`` (see :mod:`tests.fuzz.harness`); and the rarer
inputs: Parquet footers that claim 10¹² rows, column names that are no UTF-8,
400-digit integers in metadata, unit expressions such as ``10**10**10`` in a
channel map, and lines of 2 MB. The footers and the unit expressions run in a
process of bounded memory and CPU time (:func:`harness.run_isolated`).
``make test`` runs a few cases of each (``FUZZ_EXAMPLES``, default 3); ``make
fuzz`` runs 10⁴ and reports the counts.
"""

from __future__ import annotations

import json
import os
import random
import tomllib
from collections.abc import Callable
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz import harness

#: Share of the cases each entry point gets (calibrate and batch cost the most).
WEIGHTS = {"info": 3, "model": 3, "estimate": 2, "convert": 2, "stream": 3, "batch": 0.5,
           "calibrate": 0.5, "footer": 0.05, "names": 0.3, "bigint": 0.3, "units": 0.05,
           "lines": 0.1}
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


def _runner(kind: str) -> Callable[..., str]:
    """How a case that reads a recording of ``kind`` runs: a Parquet file in a
    forked child (a damaged one can abort pyarrow's compiled reader, and with
    it the process), the rest in this process."""
    return harness.run_forked if kind == "parquet" else harness.run_case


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
    _expect(_runner(kind)("info", ["info", str(path)], what=kind))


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
    _expect(_runner(kind)("estimate", args, what=kind))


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
    _expect(harness.run_forked("calibrate", args, what="campaign"))


def _read_args(command: str, path: Path, workdir: Path) -> list[str]:
    """``info PATH``, or ``estimate PATH`` with the model at ``workdir/m.json``."""
    if command == "info":
        return ["info", str(path)]
    return ["estimate", str(path), "-m", str(workdir / "m.json"), "-o",
            str(workdir / "t.csv")]


@fuzz("footer")
@given(rows=st.sampled_from(harness.HUGE_ROWS),
       where=st.sampled_from(["row_group", "file", "both"]),
       command=st.sampled_from(["info", "estimate"]))
def test_parquet_footers_that_claim_huge_row_counts(seeds, workdir: Path, rows, where,
                                                    command) -> None:
    """Row group 0 (or the file) claims 10¹² rows: read as told, that is
    terabytes; in a process whose memory and CPU time are bounded."""
    harness.write(workdir / "m.json", seeds["model"])
    path = harness.write(workdir / "r.parquet",
                         harness.claim_rows(seeds["parquet"], rows, where))
    _expect(harness.run_isolated(command, _read_args(command, path, workdir),
                                 what="footer rows"))


@fuzz("names")
@given(seed=st.integers(0, 2**32 - 1),
       column=st.sampled_from(["acc_radial", "acc_lateral", "speed", "time", "pressure"]),
       command=st.sampled_from(["info", "estimate"]))
def test_parquet_column_names_that_are_not_utf8(seeds, workdir: Path, seed, column,
                                                command) -> None:
    rng = random.Random(seed)
    harness.write(workdir / "m.json", seeds["model"])
    data = harness.rename_columns(seeds["parquet"], {column: harness.non_utf8(column, rng)})
    path = harness.write(workdir / "r.parquet", data)
    _expect(harness.run_forked(command, _read_args(command, path, workdir),
                               what="non-UTF-8 name"))


def _with_huge_int(meta: dict, key: str, sign: str) -> str:
    """``meta`` as JSON with ``key`` (dotted) a 400-digit integer."""
    meta = json.loads(json.dumps(meta))
    node = meta
    *parents, leaf = key.split(".")
    for part in parents:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    marker = "@@huge@@"
    node[leaf] = marker
    return json.dumps(meta).replace(f'"{marker}"', sign + harness.HUGE_INT)


@fuzz("bigint")
@given(kind=st.sampled_from(["sidecar", "parquet"]),
       key=st.sampled_from(["sample_rate", "version", "tire.outer_radius", "sensor.range",
                            "pressure", "tire.nominal_load"]),
       sign=st.sampled_from(["", "-"]), command=st.sampled_from(["info", "estimate"]))
def test_metadata_with_400_digit_integers(seeds, workdir: Path, kind, key, sign,
                                          command) -> None:
    """``"sample_rate": 1000…0`` (400 digits) in a CSV sidecar or in a Parquet
    file's key-value metadata: no float holds it."""
    import io

    import pyarrow.parquet as pq

    harness.write(workdir / "m.json", seeds["model"])
    if kind == "sidecar":
        text = _with_huge_int(json.loads(seeds["sidecar"]), key, sign)
        path = harness.write(workdir / "r.csv", seeds["csv"])
        harness.write(workdir / "r.json", text.encode())
    else:
        table = pq.read_table(io.BytesIO(seeds["parquet"]))
        meta = dict(table.schema.metadata or {})
        meta[b"smarttire"] = _with_huge_int(json.loads(meta[b"smarttire"]), key,
                                            sign).encode()
        out = io.BytesIO()
        pq.write_table(table.replace_schema_metadata(meta), out)
        path = harness.write(workdir / "r.parquet", out.getvalue())
    _expect(_runner(kind)(command, _read_args(command, path, workdir),
                          what=f"400-digit {kind}"))


@fuzz("units")
@given(bomb=st.sampled_from(harness.UNIT_BOMBS),
       channel=st.sampled_from(["acc_radial", "time", "pressure"]))
def test_channel_map_unit_expressions(seeds, workdir: Path, bomb, channel) -> None:
    """``m/s^2 * 10**10**10`` (a number of 10¹⁰ digits, evaluated), a power of
    10⁸, 500 parentheses, 20000 factors: in a bounded process."""
    text = seeds["channel_map"].decode()
    unit = {"acc_radial": '"m/s^2"', "time": '"s"', "pressure": '"psi"'}[channel]
    anchor = {"acc_radial": 'source = "acc_radial"\nunit = ', "time": 'source = "time"\nunit = ',
              "pressure": "value = 32.0, unit = "}[channel]
    assert anchor + unit in text
    text = text.replace(anchor + unit, anchor + json.dumps(bomb), 1)
    source = harness.write(workdir / "in.csv", seeds["csv"])
    mapping = harness.write(workdir / "map.toml", text.encode())
    args = ["convert", str(source), str(workdir / "out.csv"), "--channels", str(mapping)]
    _expect(harness.run_isolated("convert", args, what="unit expression"))


#: A line of 2 MB (over the readers' 1 MiB cap).
LONG_LINE = 2_000_000


@fuzz("lines")
@given(seed=st.integers(0, 2**32 - 1), command=st.sampled_from(["estimate", "stream"]),
       shape=st.sampled_from(["digits", "commas", "field", "spaces"]))
def test_lines_of_2_mb(seeds, workdir: Path, seed, command, shape) -> None:
    rng = random.Random(seed)
    line = {"digits": "1" * LONG_LINE, "commas": "," * LONG_LINE,
            "field": "0.5," + "9" * LONG_LINE + ",1,2,3", "spaces": " " * LONG_LINE + "1"}[shape]
    model = harness.write(workdir / "m.json", seeds["model"])
    data = seeds["csv" if command == "estimate" else "stream_csv"].decode()
    rows = data.splitlines(keepends=True)
    at = rng.randrange(1 if command == "estimate" else 0, len(rows) + 1)
    text = "".join(rows[:at]) + line + "\n" + "".join(rows[at:])
    if command == "estimate":
        path = harness.write(workdir / "r.csv", text.encode())
        harness.write(workdir / "r.json", seeds["sidecar"])
        args = ["estimate", str(path), "-m", str(model), "-o", str(workdir / "t.csv")]
        _expect(harness.run_case("estimate", args, what="2 MB line"))
    else:
        _expect(harness.run_case("stream", ["stream", "-m", str(model)], stdin=text,
                                 what="2 MB line"))


def test_the_footer_codec_writes_back_the_same_bytes(seeds) -> None:
    """The Thrift walker decodes a footer and writes it back byte for byte,
    and a claimed row count is what pyarrow then reads."""
    import io

    import pyarrow.parquet as pq

    data = seeds["parquet"]
    assert harness.with_footer(data, harness.parquet_footer(data)) == data
    meta = pq.ParquetFile(io.BytesIO(harness.claim_rows(data, 10**12, "both"))).metadata
    assert meta.num_rows == meta.row_group(0).num_rows == 10**12


def test_an_isolated_case_runs_the_command_with_its_input(seeds, workdir: Path) -> None:
    """The child of :func:`harness.run_isolated` gets the arguments and the
    input, and its outcome comes back and is counted (then taken off again:
    the self-test is not a finding)."""
    model = harness.write(workdir / "m.json", seeds["model"])
    counts = harness.COUNTS.copy()
    text = seeds["stream_csv"].decode()
    assert harness.run_isolated("stream", ["stream", "-m", str(model)], stdin=text,
                                what="self-test") == "ok"
    assert harness.run_isolated("stream", ["stream", "-m", str(workdir / "none.json")],
                                stdin=text, what="self-test") == "refused"
    assert harness.COUNTS["cases"] == counts["cases"] + 2
    harness.COUNTS.clear()
    harness.COUNTS.update(counts)


def test_a_forked_case_that_aborts_its_process_is_counted_and_the_run_goes_on(
        monkeypatch) -> None:
    """A reader whose compiled code aborts (``std::terminate``) takes its
    process with it: in the forked child that is one ``traceback``, killed by
    SIGABRT; a case that ends normally comes back as it would in this process."""
    counts, bad = harness.COUNTS.copy(), list(harness.BAD)
    monkeypatch.setattr(harness, "_classify", lambda args, stdin: os.abort())
    assert harness.run_forked("info", ["info"], what="self-test") == "traceback"
    assert harness.BAD[-1][:2] == ("info", "self-test")
    assert harness.BAD[-1][2].startswith("killed by SIGABRT in "), harness.BAD[-1]
    monkeypatch.setattr(harness, "_classify", lambda args, stdin: ("refused", ""))
    assert harness.run_forked("info", ["info"], what="self-test") == "refused"
    harness.COUNTS.clear()
    harness.COUNTS.update(counts)
    harness.BAD[:] = bad
    for kind in [k for k in harness.KINDS if k[1] == "self-test"]:
        del harness.KINDS[kind]


def test_a_mutated_tree_is_never_a_cycle_and_leaves_the_weird_values_as_they_are() -> None:
    """A weird value put into a tree is a copy: the same ``{}`` twice, one
    inside the other, was a cycle that JSON cannot write (the run's own
    ValueError), and a mutation inside it changed :data:`harness.WEIRD_VALUES`."""
    before = json.dumps(harness.WEIRD_VALUES[:-3])  # the text ones are not JSON-safe
    tree = {"a": {"b": [1, 2, {"c": 3}]}, "d": 1}
    for seed in range(500):
        harness.dump_json(harness.mutate_tree(tree, random.Random(seed)))
    assert json.dumps(harness.WEIRD_VALUES[:-3]) == before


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
