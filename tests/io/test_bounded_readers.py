"""Readers bounded by the file: a forged Parquet footer, names that are not UTF-8,
integers of hundreds of digits in metadata, CSV lines and messages of any length,
and MAT v5 vectors read by slices."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire import recording as recording_module
from smarttire.cli import main
from smarttire.errors import DataError
from smarttire.io import parquet, read, write
from smarttire.recording import Recording, validated_sample_rate
from tests.fuzz.harness import parquet_footer, with_footer

# -- a Parquet footer rewritten (Thrift compact protocol) --------------------------------


#: FileMetaData.num_rows, and RowGroup.num_rows of row group 0 (row_groups is field 4).
FILE_ROWS, GROUP_ROWS = (3,), (4, 0, 3)


def forge_footer(path: Path, values: dict[tuple, int]) -> None:
    """Rewrite integers of the Parquet footer of ``path``, in place.

    Each key is a path of field ids through the footer's structs, with a
    list's index where a list comes (``(4, 0, 3)``: field 4, the row groups;
    its item 0; that row group's field 3, ``num_rows``). The footer is decoded
    and written again by the fuzz harness's Thrift compact codec.
    """
    data = path.read_bytes()
    fields = parquet_footer(data)
    for field_path, value in values.items():
        node: Any = fields  # a struct: a list of [field id, type, value]
        steps = list(field_path)
        while len(steps) > 1:
            fid = steps.pop(0)
            node = next(f for f in node if f[0] == fid)[2]
            if isinstance(node, tuple):  # a list, (element type, items): an index follows
                node = node[1][steps.pop(0)]
        next(f for f in node if f[0] == steps[0])[2] = value
    path.write_bytes(with_footer(data, fields))


def _drive(n: int = 30000, rate: float = 10000.0) -> Recording:
    from smarttire.simulate import simulate_drive

    return simulate_drive("straight", seed=3, duration=n / rate)


@pytest.fixture(scope="module")
def drive_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bounded") / "drive.parquet"
    write(_drive(), path)
    return path


FORGERIES = {"row group": {GROUP_ROWS: 10**12}, "file": {FILE_ROWS: 10**12},
             "both": {GROUP_ROWS: 10**12, FILE_ROWS: 10**12}}


@pytest.mark.parametrize("forgery", sorted(FORGERIES))
def test_the_forged_footer_is_what_pyarrow_reads(drive_file, tmp_path, forgery):
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(drive_file.read_bytes())
    forge_footer(bad, FORGERIES[forgery])
    meta = pq.ParquetFile(bad).metadata
    rows = (meta.num_rows, meta.row_group(0).num_rows)
    assert 10**12 in rows
    with pytest.raises(DataError, match=r"^the file's footer claims 1000000000000 rows in "
                       rf"{bad.stat().st_size} bytes: the file is damaged$"):
        parquet.check_footer(bad, meta)


#: Each command that reads a recording, with {rec}, {model} and {out}.
COMMANDS = {
    "info": ["info", "{rec}"],
    "estimate": ["estimate", "{rec}", "-m", "{model}", "-o", "{out}.csv"],
    "estimate --in-memory": ["estimate", "--in-memory", "{rec}", "-m", "{model}", "-o",
                             "{out}.csv"],
    "evaluate": ["evaluate", "{rec}", "-m", "{model}"],
    "convert": ["convert", "{rec}", "{out}.csv"],
    "report": ["report", "{rec}", "-m", "{model}", "-o", "{out}.html"],
}
#: Address space of the subprocess: a reader that allocates by the footer fails
#: inside it instead of taking the machine.
MEMORY_CAP = 3 << 30


def _capped() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_refuses_a_footer_that_claims_1e12_rows(drive_file, tmp_path,
                                                              small_model_file, command):
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(drive_file.read_bytes())
    forge_footer(bad, FORGERIES["row group"])
    args = [a.format(rec=bad, model=small_model_file, out=tmp_path / "out")
            for a in COMMANDS[command]]
    done = subprocess.run([sys.executable, "-m", "smarttire", *args], capture_output=True,
                          text=True, timeout=300, preexec_fn=_capped,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert done.returncode == 1, done.stderr[-2000:]
    assert done.stderr == (f"smarttire: error: {bad}: the file's footer claims 1000000000000 "
                           f"rows in {bad.stat().st_size} bytes: the file is damaged\n")
    assert not list(tmp_path.glob("out*"))


def test_a_per_revolution_table_with_a_forged_footer_is_refused(tmp_path):
    from smarttire.io.tables import write_table

    table = tmp_path / "table.parquet"
    import pandas as pd

    write_table(pd.DataFrame({"time": np.arange(500) * 0.1, "revolution": np.arange(500),
                              "load": np.full(500, 4000.0), "flags": [""] * 500}), table)
    forge_footer(table, FORGERIES["both"])
    # In a subprocess under the memory cap: a reader that allocates by the footer
    # must fail there, not take this machine.
    code = ("import sys\nfrom smarttire.io.tables import read_table\n"
            "from smarttire.errors import DataError\n"
            "try:\n    read_table(sys.argv[1])\nexcept DataError as exc:\n"
            "    print(exc.source, exc.message, sep='|')\n")
    done = subprocess.run([sys.executable, "-c", code, str(table)], capture_output=True,
                          text=True, timeout=300, preexec_fn=_capped)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout == (f"{table}|the file's footer claims 1000000000000 rows in "
                           f"{table.stat().st_size} bytes: the file is damaged\n")


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 3000), constant=st.booleans(), nulls=st.booleans(),
       compression=st.sampled_from(["snappy", "zstd", "gzip", "none"]),
       dictionary=st.booleans(), row_group=st.integers(1, 4000))
def test_what_pyarrow_writes_passes_the_footer_check(tmp_path_factory, n, constant, nulls,
                                                     compression, dictionary, row_group):
    values = np.zeros(n) if constant else np.random.default_rng(n).normal(size=n)
    table = pa.table({
        "time": np.arange(n) / 1000.0, "x": values,
        "empty": pa.array([None] * n, pa.float64()) if nulls else values,
        "flag": np.ones(n, bool), "count": np.arange(n) % 3,
    })
    path = tmp_path_factory.mktemp("valid") / "t.parquet"
    pq.write_table(table, path, compression=compression, use_dictionary=dictionary,
                   row_group_size=row_group)
    parquet.check_footer(path, pq.ParquetFile(path).metadata)


def test_a_long_constant_column_passes_the_footer_check(tmp_path):
    n = 4_000_000  # one row group of a constant column: a few bytes per 20,000 rows
    path = tmp_path / "long.parquet"
    pq.write_table(pa.table({"time": np.zeros(n), "none": pa.nulls(n, pa.float64())}), path,
                   compression="zstd", row_group_size=n)
    parquet.check_footer(path, pq.ParquetFile(path).metadata)


def test_a_column_chunk_beyond_the_end_of_the_file_is_refused(drive_file, tmp_path):
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(drive_file.read_bytes())
    # ColumnChunk 0 of row group 0: meta_data (field 3) . total_compressed_size (field 7)
    forge_footer(bad, {(4, 0, 1, 0, 3, 7): 10**9})
    with pytest.raises(DataError, match=r"footer puts column 'time' of row group 0 at bytes"):
        parquet.check_footer(bad, pq.ParquetFile(bad).metadata)


# -- names and numbers ---------------------------------------------------------------------


def _not_utf8_parquet(path: Path) -> Path:
    n = 1000
    table = pa.table({"time": np.arange(n) / 1000.0, "acc_radial": np.ones(n),
                      "acc_tangential": np.zeros(n), "QQQQcol": np.zeros(n)})
    pq.write_table(table, path, store_schema=False)
    data = path.read_bytes()
    path.write_bytes(data.replace(b"QQQQcol", b"\xff\xfeQQcol"))
    return path


@pytest.mark.parametrize("command", ["info", "convert"])
def test_a_column_name_that_is_not_utf8_is_one_line(tmp_path, command):
    bad = _not_utf8_parquet(tmp_path / "names.parquet")
    args = [command, str(bad)] + ([str(tmp_path / "out.csv")] if command == "convert" else [])
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 1, res.output
    assert res.output == (f"smarttire: error: {bad}: column name b'\\xff\\xfeQQcol' is not "
                          "UTF-8: the file is damaged, or its writer did not encode its names "
                          "as Parquet requires\n")


HUGE = "1" + "0" * 400


def test_a_400_digit_sample_rate_in_a_sidecar_is_out_of_range(tmp_path):
    path = tmp_path / "run.csv"
    write(_drive(2000), path)
    sidecar = path.with_suffix(".json")
    meta = json.loads(sidecar.read_text())
    meta.pop("csv_sha256", None)
    meta["sample_rate"] = 0
    sidecar.write_text(json.dumps(meta).replace('"sample_rate": 0', f'"sample_rate": {HUGE}'))
    res = CliRunner().invoke(main, ["info", str(path)])
    assert res.exit_code == 1, res.output
    assert res.output == f"smarttire: error: {path}: sample_rate 1e+400 out of range\n"


def _parquet_with_metadata(path: Path, text: str) -> Path:
    n = 1000
    table = pa.table({"time": np.arange(n) / 1000.0, "acc_radial": np.ones(n),
                      "acc_tangential": np.zeros(n)})
    pq.write_table(table.replace_schema_metadata({b"smarttire": text.encode()}), path)
    return path


def test_a_400_digit_sample_rate_in_parquet_metadata_is_out_of_range(tmp_path):
    path = _parquet_with_metadata(tmp_path / "run.parquet", '{"format": '
                                  f'"smarttire-recording", "version": 1, "sample_rate": {HUGE}}}')
    with pytest.raises(DataError, match=r": sample_rate 1e\+400 out of range$"):
        read(path)


def test_a_400_digit_constant_in_parquet_metadata_is_refused_in_one_line(tmp_path):
    path = _parquet_with_metadata(
        tmp_path / "run.parquet", '{"format": "smarttire-recording", "version": 1, '
        f'"sample_rate": 1000, "pressure": {HUGE}}}')
    with pytest.raises(DataError, match=r": metadata constant 'pressure' must be finite, "
                       r"not 1e\+400$"):
        read(path)


def test_a_400_digit_sample_rate_in_an_mdf_comment_is_out_of_range(tmp_path):
    from asammdf import MDF

    path = tmp_path / "run.mf4"
    write(_drive(2000), path)
    mdf = MDF(path)
    meta = json.loads(mdf.header.description)
    meta["sample_rate"] = 0
    mdf.header.description = json.dumps(meta).replace('"sample_rate": 0',
                                                      f'"sample_rate": {HUGE}')
    forged = tmp_path / "forged.mf4"
    mdf.save(forged, overwrite=True)
    mdf.close()
    with pytest.raises(DataError, match=r"sample_rate 1e\+400 out of range"):
        read(forged)


@given(st.integers() | st.integers(min_value=10**300, max_value=10**1000).map(
    lambda v: v * (-1) ** (v % 2)))
def test_validated_sample_rate_raises_only_data_errors(value):
    try:
        assert validated_sample_rate(value) > 0
    except DataError as exc:
        assert len(str(exc)) < 200


@given(st.one_of(st.integers(), st.text(), st.binary(), st.floats()))
def test_quoted_values_are_short(value):
    assert len(recording_module.quoted_value(value)) <= 80


def test_a_time_base_off_by_1e300_percent_is_a_short_line():
    from smarttire.timebase import rate_mismatch

    line = rate_mismatch(np.arange(1000) / 5000.0, 1e-300)
    assert line is not None and len(line) < 200, line
    assert "5e+305 %" in line


# -- CSV -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def csv_lines(tmp_path_factory) -> tuple[Path, list[str]]:
    path = tmp_path_factory.mktemp("csv") / "run.csv"
    write(_drive(6000), path)
    meta = json.loads(path.with_suffix(".json").read_text())
    meta.pop("csv_sha256", None)  # the tests change the CSV
    path.with_suffix(".json").write_text(json.dumps(meta))
    return path, path.read_text().splitlines(keepends=True)


def _with_field(tmp_path: Path, csv_lines, row: int, column: int, value: str) -> Path:
    source, lines = csv_lines
    lines = list(lines)
    fields = lines[row].split(",")
    fields[column] = value
    lines[row] = ",".join(fields)
    path = tmp_path / "run.csv"
    path.write_text("".join(lines))
    path.with_suffix(".json").write_text(source.with_suffix(".json").read_text())
    return path


@pytest.mark.parametrize("block", [None, 1000])
def test_a_value_that_is_not_a_number_is_named_with_its_row(tmp_path, csv_lines, block):
    from smarttire.io.csv import CsvSource

    path = _with_field(tmp_path, csv_lines, 4321, 2, "oops")
    with CsvSource(path) as source:
        source.select(source.columns, ["acc_radial"])
        with pytest.raises(DataError, match=r"^column 'acc_tangential' is not numeric: row "
                           r"4321 holds 'oops'$"):
            list(source.blocks(block))


def test_a_900_kb_field_is_quoted_in_under_1_kb(tmp_path, csv_lines, small_model_file):
    path = _with_field(tmp_path, csv_lines, 10, 1, "x" * 900_000)
    res = CliRunner().invoke(main, ["estimate", str(path), "-m", str(small_model_file), "-o",
                                    str(tmp_path / "t.csv")])
    assert res.exit_code == 1, res.output[:500]
    assert len(res.output.encode()) < 1024, res.output[:500]
    assert "column 'acc_radial' is not numeric: row 10 holds 'xxx" in res.output


def test_a_50_mb_field_is_refused_by_the_line_cap_in_under_1_kb(tmp_path, csv_lines,
                                                               small_model_file):
    path = _with_field(tmp_path, csv_lines, 10, 1, "x" * 50_000_000)
    res = CliRunner().invoke(main, ["estimate", str(path), "-m", str(small_model_file), "-o",
                                    str(tmp_path / "t.csv")])
    assert res.exit_code == 1, res.output[:500]
    assert len(res.output.encode()) < 1024
    assert "line 11 is longer than 1 MiB" in res.output, res.output


@pytest.mark.parametrize("size", [(1 << 20) - 200, 1 << 20, (1 << 20) + 1, 3 << 20])
def test_the_line_cap_is_exact(tmp_path, size):
    """A line of ``size`` bytes before its line end, after 1.2 MB of short lines."""
    from smarttire.io.csv import MAX_LINE_BYTES, check_line_lengths

    path = tmp_path / "lines.csv"
    path.write_bytes(b"a,b\n" + b"1,2\n" * 300_000 + b"1," + b"9" * (size - 2) + b"\n1,2\n")
    if size <= MAX_LINE_BYTES:
        check_line_lengths(path)
    else:
        with pytest.raises(DataError, match=r"^line 300002 is longer than 1 MiB"):
            check_line_lengths(path)


@pytest.mark.parametrize(("sep", "what"), [(";", "';'"), ("\t", "tabs")])
def test_a_csv_of_another_separator_says_so(tmp_path, csv_lines, sep, what):
    _, lines = csv_lines
    path = tmp_path / "other.csv"
    path.write_text("".join(line.replace(",", sep) for line in lines[:200]))
    with pytest.raises(DataError, match=rf": the header has one column 'time.*: is the file "
                       rf"separated by {what}\? smarttire reads comma-separated CSV"):
        read(path)


# -- MAT v5 by slices --------------------------------------------------------------------


@pytest.mark.parametrize("layout", ["column", "row", "compressed", "struct", "mixed"])
def test_mat_v5_by_slices_reads_what_scipy_reads(tmp_path, monkeypatch, layout):
    import scipy.io

    from smarttire.io import mat

    n = 3000
    t = np.arange(n) / 1000.0
    variables: dict = {"time": t, "acc_radial": np.sin(t), "acc_tangential": np.cos(t)}
    if layout == "mixed":
        variables.update(counts=np.arange(n, dtype=np.int16), flag=np.arange(n) % 2 == 0,
                         fs=1000.0, pressure=220.0, note="a text", short=np.ones(7),
                         z=np.ones(n) * 1j, units={"acc_radial": "g"})
    if layout == "struct":
        variables = {"rec": variables}
    path = tmp_path / "run.mat"
    scipy.io.savemat(path, variables, oned_as="row" if layout == "row" else "column",
                     do_compression=layout == "compressed")
    by_slices = read(path)
    monkeypatch.setattr(mat, "_v5_vectors", lambda path: None)
    whole = read(path)
    assert by_slices.equals(whole)
    assert by_slices.channel_names == whole.channel_names


def test_mat_v5_vectors_are_not_loaded_by_scipy(tmp_path, monkeypatch):
    import scipy.io

    path = tmp_path / "run.mat"
    write(_drive(3000), path)
    asked: list = []
    loadmat = scipy.io.loadmat

    def spy(*args, **kwargs):
        asked.append(kwargs.get("variable_names"))
        return loadmat(*args, **kwargs)

    monkeypatch.setattr(scipy.io, "loadmat", spy)
    from smarttire.io.mat import MatSource

    with MatSource(path) as source:
        source.select(["time", "acc_radial"], ["acc_radial"])
        blocks = list(source.blocks(1000))
    assert asked == [["units", "smarttire"]]
    assert [b["time"].size for b in blocks] == [1000, 1000, 1000]
    assert np.array_equal(np.concatenate([b["acc_radial"] for b in blocks]),
                          read(path)["acc_radial"])


def test_a_truncated_mat_v5_vector_is_a_data_error(tmp_path):
    path = tmp_path / "run.mat"
    write(_drive(3000), path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError):
        read(path)


def test_a_file_of_5000_columns_is_listed_in_a_short_message(tmp_path):
    path = tmp_path / "wide.csv"
    names = ["time", "acc_radial", *(f"channel_{i}" for i in range(5000))]
    path.write_text(",".join(names) + "\n" + "\n".join(
        ",".join([str(k / 1000.0)] + ["0"] * (len(names) - 1)) for k in range(5)) + "\n")
    with pytest.raises(DataError, match=r"missing column acc_tangential; found columns: time, "
                       r"acc_radial, channel_0, .*, … \(5002 in all\)") as info:
        read(path)
    assert len(str(info.value)) < 1024


def test_a_per_revolution_table_with_a_2_mb_line_is_refused(tmp_path):
    from smarttire.io.tables import read_table

    path = tmp_path / "table.csv"
    path.write_text("time,revolution,flags\n0.0,0,\n0.1,1," + "x" * (2 << 20) + "\n")
    with pytest.raises(DataError, match="line 3 is longer than 1 MiB") as info:
        read_table(path)
    assert info.value.source == str(path)


def test_a_drive_without_a_tyre_size_says_the_tyre_could_not_be_checked(small_model):
    from smarttire.pipeline import world_lines

    size = small_model.campaign["tire"]["size"]
    told = [line for line in world_lines(10000.0, {}, small_model, {})
            if "tyre" in line]
    assert told == [f"the drive gives no tyre size (no tire.size in its metadata): whether "
                    f"it is the {size} tyre of the model could not be checked"]
    same = world_lines(10000.0, {"tire": {"size": size}}, small_model, {})
    assert not [line for line in same if "tyre" in line]


def test_a_compressed_mat_v5_file_is_inflated_by_slices(tmp_path):
    import scipy.io

    from smarttire.io import mat

    n = 300_000  # several blocks of the inflater, so slices cross them
    t = np.arange(n) / 10000.0
    noise = np.random.default_rng(0).normal(size=n)
    path = tmp_path / "run.mat"
    scipy.io.savemat(path, {"time": t, "acc_radial": noise, "acc_tangential": -noise,
                            "flag": noise > 0, "fs": 10000.0}, oned_as="column",
                     do_compression=True)
    vectors = mat._v5_vectors(path)
    assert vectors is not None
    assert {k: type(v).__name__ for k, v in vectors.items()} == {
        "time": "_DeflatedVector", "acc_radial": "_DeflatedVector",
        "acc_tangential": "_DeflatedVector", "flag": "_DeflatedVector", "fs": "NoneType"}
    radial = vectors["acc_radial"]
    step = 65_537
    parts = [radial.read(i, min(i + step, n)) for i in range(0, n, step)]
    assert np.array_equal(np.concatenate(parts), noise)
    assert np.array_equal(radial.read(10, 20), noise[10:20])  # backwards: starts over
    assert np.array_equal(vectors["flag"].read(n - 5, n), noise[-5:] > 0)
    with mat.MatSource(path) as source:
        source.select(["time", "acc_radial"], ["acc_radial"])
        blocks = list(source.blocks(100_000))
    assert np.array_equal(np.concatenate([b["time"] for b in blocks]), t)


def test_a_truncated_compressed_mat_v5_file_is_a_data_error(tmp_path):
    import scipy.io

    path = tmp_path / "run.mat"
    n = 50_000
    scipy.io.savemat(path, {"time": np.arange(n) / 1e3, "acc_radial": np.zeros(n),
                            "acc_tangential": np.random.default_rng(1).normal(size=n)},
                     oned_as="column", do_compression=True)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 20_000])
    with pytest.raises(DataError):
        read(path)


def _bad_level_histogram(source: Path, path: Path) -> Path:
    """``source`` with one more entry in a column chunk's definition level histogram
    (ColumnMetaData.size_statistics, field 16, its field 3) than the schema allows."""
    data = source.read_bytes()
    fields = parquet_footer(data)
    chunk = next(f for f in next(f for f in fields if f[0] == 4)[2][1][0] if f[0] == 1)[2][1][1]
    meta = next(f for f in chunk if f[0] == 3)[2]
    stats = next((f for f in meta if f[0] == 16), None)
    if stats is None:
        pytest.skip("this pyarrow writes no size statistics")
    histogram = next((f for f in stats[2] if f[0] == 3), None)
    if histogram is None:
        pytest.skip("this pyarrow writes no definition level histogram")
    histogram[2][1].append(0)
    path.write_bytes(with_footer(data, fields))
    return path


@pytest.mark.parametrize("command", ["info", "estimate"])
def test_a_damaged_column_chunk_is_an_error_not_an_abort(drive_file, tmp_path, command,
                                                         small_model_file):
    # pyarrow's metadata accessor ends the process (std::terminate) on this chunk;
    # the footer check reads the chunks itself, and the reader's error names the file.
    bad = _bad_level_histogram(drive_file, tmp_path / "bad.parquet")
    args = {"info": ["info", str(bad)],
            "estimate": ["estimate", str(bad), "-m", str(small_model_file), "-o",
                         str(tmp_path / "t.parquet")]}[command]
    run = subprocess.run([sys.executable, "-m", "smarttire", *args], capture_output=True,
                         text=True, preexec_fn=_capped)
    assert run.returncode == 1, run.stderr
    assert run.stderr.startswith(f"smarttire: error: {bad}:"), run.stderr
    assert "Traceback" not in run.stderr and "terminate" not in run.stderr
