"""Whole-process speed of ``smarttire estimate`` against the plain reference.

Run: ``.venv/bin/python benchmarks/bench_end_to_end.py [--minutes 5 60 240] [--repeat 5]
[--repeat-long 2]``

What a user waits for is the whole process: interpreter start-up, imports,
reading the file, the estimate, writing the table. This times exactly that,
for two commands on the same file:

- **smarttire**: ``smarttire estimate FILE -m model.json -o OUT.parquet``;
- **reference**: ``python benchmarks/reference.py estimate FILE -m ref_model.json
  -o OUT.parquet``, the paper's estimator in plain numpy (see that file);
- **floor**: ``python benchmarks/reference.py floor FILE``, which starts, imports
  numpy and pyarrow.parquet, reads the columns an estimate needs block by
  block, and exits: the bound from above on any real-time factor a Python
  program reading the file with pyarrow can reach on this machine.

Each model is calibrated first on one simulated campaign (``smarttire simulate
campaign``). The 5-minute file is a simulated drive (``--scenario``, default
``straight``); longer ones tile it, cut at two contact-patch centres so that
each seam joins two patches, with a continuous uniform time column, written
one tile at a time in row groups of a million rows (never the whole file in
memory). Files are kept in ``--workdir`` and reused.

For each file: one untimed run of each command (it warms the page cache and
checks both work), then ``--repeat`` pairs (``--repeat-long`` for files over
5 minutes: a 4-hour file takes minutes a run), interleaved and alternating
which goes first; the table says how many runs each median is of. Wall time
is measured around the process; CPU time (user + system)
and peak resident memory come from ``/usr/bin/time -v`` when it exists, else
from ``os.wait4``'s resource usage of that one child (exact per process,
which ``getrusage(RUSAGE_CHILDREN)`` deltas are not for the peak memory: it
is a maximum over all children, not a sum). Medians are reported, with the
ratio reference wall / smarttire wall (above 1: smarttire is faster) and the
real-time factor, recording duration / wall.

Then the split of one smarttire run by stage, in a fresh interpreter per
repeat, through the public functions (import of ``smarttire.pipeline``,
``smarttire.io.read``, ``segment_revolutions``, ``extract_features``,
``pipeline.estimate``, ``write_table``), and the import time by top-level
package (``python -X importtime``). The pipeline is being rewritten, so each
stage that fails prints ``n/a`` and why.

Before any run the package under test is compiled to bytecode
(``python -m compileall``), as ``pip install`` does for an installed
package: an editable checkout under ``PYTHONDONTWRITEBYTECODE=1`` would
otherwise compile every smarttire module from source in every process (about
0.2 s of each run). ``--no-compile`` leaves the cache as it is; the table says
which.

Results go to ``benchmarks/results/NAME.{json,md}`` (``--name``, default
``end_to_end``; the folder is git-ignored). No number is asserted: these
machines are noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
REFERENCE = HERE / "reference.py"
TIME = shutil.which("time", path="/usr/bin:/bin")
ROW_GROUP = 1_000_000  # rows per Parquet row group of the tiled files


@dataclass
class Run:
    """One process: wall [s], CPU user + system [s], peak RSS [MB], exit status."""

    wall: float
    cpu: float
    rss_mb: float
    status: int
    output: str


def smarttire_command() -> list[str]:
    exe = Path(sys.executable).with_name("smarttire")
    if exe.exists():
        return [str(exe)]
    return [sys.executable, "-c", "from smarttire.cli import main; main()"]


def run(argv: list[str], env: dict[str, str] | None = None) -> Run:
    """Run ``argv`` to completion and measure it (see the module docstring)."""
    with tempfile.TemporaryFile("w+") as out:
        if TIME is not None:
            with tempfile.NamedTemporaryFile("r") as usage:
                start = time.perf_counter()
                status = subprocess.call([TIME, "-v", "-o", usage.name, *argv], stdout=out,
                                         stderr=subprocess.STDOUT, env=env)
                wall = time.perf_counter() - start
                text = usage.read()
            cpu = _field(text, "User time (seconds)") + _field(text, "System time (seconds)")
            rss = _field(text, "Maximum resident set size (kbytes)") / 1024
        else:
            start = time.perf_counter()
            child = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env)
            _, wait_status, usage_ = os.wait4(child.pid, 0)
            wall = time.perf_counter() - start
            child.returncode = status = os.waitstatus_to_exitcode(wait_status)
            cpu = usage_.ru_utime + usage_.ru_stime
            rss = usage_.ru_maxrss / 1024  # kB on Linux
        out.seek(0)
        return Run(wall, cpu, rss, status, out.read()[-2000:])


def _field(text: str, name: str) -> float:
    """A number of ``/usr/bin/time -v``'s report."""
    found = re.search(rf"{re.escape(name)}: ([0-9.]+)", text)
    return float(found.group(1)) if found else float("nan")


def checked(argv: list[str]) -> str:
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    if done.returncode:
        sys.exit(f"failed: {' '.join(argv)}\n{done.stdout}{done.stderr}")
    return done.stdout


# -- data -------------------------------------------------------------------------


def prepare(workdir: Path, minutes: list[float], scenario: str, seed: int) -> dict[float, Path]:
    """Campaign, both models and one drive file per duration (reused when present)."""
    workdir.mkdir(parents=True, exist_ok=True)
    campaign = workdir / "campaign"
    st = smarttire_command()
    if not (campaign / "campaign.csv").exists():
        print(f"simulating the campaign into {campaign} ...", flush=True)
        checked([*st, "simulate", "campaign", str(campaign)])
    # Calibrated every run: cheap, and the model format follows the code under test.
    checked([*st, "calibrate", str(campaign), "-o", str(workdir / "model.json")])
    print(checked([sys.executable, str(REFERENCE), "calibrate", str(campaign),
                   "-o", str(workdir / "ref_model.json")]).strip().splitlines()[0])
    base_minutes = 5.0
    files = {}
    for m in sorted(minutes):
        if m <= base_minutes:
            path = workdir / f"drive_{scenario}_{m:g}min.parquet"
            if not path.exists():
                print(f"simulating {path.name} ...", flush=True)
                checked([*st, "simulate", "drive", str(path), "--scenario", scenario,
                         "--seed", str(seed), "--duration", str(60 * m)])
        else:
            base = workdir / f"drive_{scenario}_{base_minutes:g}min.parquet"
            if not base.exists():
                checked([*st, "simulate", "drive", str(base), "--scenario", scenario,
                         "--seed", str(seed), "--duration", str(60 * base_minutes)])
            path = workdir / f"drive_{scenario}_{m:g}min.parquet"
            if not path.exists():
                print(f"tiling {base.name} into {path.name} ...", flush=True)
                tile(base, path, m)
        files[m] = path
    return files


def tile(base: Path, out: Path, minutes: float) -> None:
    """Repeat ``base`` to ``minutes`` of recording, seams at contact-patch centres."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    sys.path.insert(0, str(HERE))
    from reference import patch_centres, read  # a sibling script, not a package

    cols, meta, fs = read(base, ["time", "acc_radial"])
    centres = patch_centres(cols["acc_radial"], fs)
    lo, hi = (int(np.ceil(c)) for c in (centres[0], centres[-1]))
    table = pq.ParquetFile(base).read().slice(lo, hi - lo)
    n_total = round(60 * minutes * fs)
    meta = {**meta, "duration": n_total / fs, "processing": [
        *meta.get("processing", []),
        f"tiled by benchmarks/bench_end_to_end.py: samples {lo}..{hi} of {base.name} "
        f"repeated to {minutes:g} min, time made continuous"]}
    schema = table.schema.with_metadata({b"smarttire": json.dumps(meta).encode()})
    i_time = schema.get_field_index("time")
    tmp = out.with_name(f".{out.name}.tmp")
    with pq.ParquetWriter(tmp, schema) as writer:
        written = 0
        while written < n_total:
            n = min(table.num_rows, n_total - written)
            time_ = (written + np.arange(n)) / fs
            part = table.slice(0, n).set_column(i_time, schema.field("time"), pa.array(time_))
            writer.write_table(part, row_group_size=ROW_GROUP)
            written += n
    os.replace(tmp, out)


def duration_of(path: Path) -> float:
    """Recording duration [s] from the Parquet footer (samples / sample rate)."""
    import pyarrow.parquet as pq

    f = pq.ParquetFile(path)
    meta = json.loads(f.schema_arrow.metadata[b"smarttire"])
    return f.metadata.num_rows / float(meta["sample_rate"])


# -- whole processes --------------------------------------------------------------


def compare(path: Path, workdir: Path, repeat: int,
            reference_max_minutes: float = float("inf")) -> dict[str, Any]:
    """Interleaved pairs of smarttire and the reference on ``path`` (smarttire alone
    for a file longer than ``reference_max_minutes``: the reference holds the whole
    recording in memory)."""
    commands = {
        "smarttire": [*smarttire_command(), "estimate", str(path), "-m",
                      str(workdir / "model.json"), "-o", str(workdir / "out_smarttire.parquet")],
        "reference": [sys.executable, str(REFERENCE), "estimate", str(path), "-m",
                      str(workdir / "ref_model.json"), "-o",
                      str(workdir / "out_reference.parquet")],
        "floor": [sys.executable, str(REFERENCE), "floor", str(path)],
    }
    runs: dict[str, list[Run]] = {name: [] for name in commands}
    failed: dict[str, str] = {}
    if duration_of(path) > 60 * reference_max_minutes:
        failed["reference"] = (f"not run: longer than --reference-max-minutes "
                               f"{reference_max_minutes:g} (it reads the whole file into memory)")
    for name, argv in commands.items():  # untimed: page cache, and a check
        if name in failed:
            continue
        first = run(argv)
        if first.status:
            failed[name] = f"exit status {first.status}: {first.output.strip()[-300:]}"
        else:
            print(f"  {name}: {first.output.strip().splitlines()[-1]}", flush=True)
    for r in range(repeat):
        order = list(commands) if r % 2 == 0 else list(commands)[::-1]
        for name in order:
            if name in failed:
                continue
            one = run(commands[name])
            if one.status:
                failed[name] = f"exit status {one.status}: {one.output.strip()[-300:]}"
                continue
            runs[name].append(one)
    duration = duration_of(path)
    out: dict[str, Any] = {"file": path.name, "duration": duration, "tools": {}}
    for name, got in runs.items():
        if not got:
            out["tools"][name] = {"failed": failed.get(name, "no run")}
            continue
        wall = statistics.median(r.wall for r in got)
        out["tools"][name] = {
            "wall": wall, "cpu": statistics.median(r.cpu for r in got),
            "rss_mb": statistics.median(r.rss_mb for r in got),
            "realtime_factor": duration / wall, "n": len(got),
            "walls": [r.wall for r in got],
        }
    tools = out["tools"]
    if "wall" in tools["smarttire"] and "wall" in tools["reference"]:
        out["ratio"] = tools["reference"]["wall"] / tools["smarttire"]["wall"]
    if "wall" in tools["floor"]:
        out["floor_factor"] = duration / tools["floor"]["wall"]
    return out


# -- stages -----------------------------------------------------------------------


def stages_child(path: Path, model_path: Path, out: Path) -> None:
    """Print the stage times of one smarttire estimate, as JSON (a fresh interpreter)."""
    result: dict[str, Any] = {}

    def stage(name: str, fn: Any) -> Any:
        start = time.perf_counter()
        try:
            value = fn()
        except Exception as exc:  # the pipeline is being rewritten: say why, go on
            result[name] = {"why": f"{type(exc).__name__}: {exc}"[:200]}
            return None
        result[name] = {"seconds": time.perf_counter() - start}
        return value

    def imports() -> Any:
        import smarttire.io
        import smarttire.pipeline

        return smarttire.io, smarttire.pipeline

    modules = stage("import smarttire.pipeline", imports)
    heavy = ("scipy.signal", "matplotlib", "sklearn", "pandas", "pyarrow.dataset")
    result["heavy modules after import"] = [m for m in heavy if m in sys.modules]
    if modules is None:
        print(json.dumps(result))
        return
    io, pipeline = modules

    def read() -> Any:
        # As the CLI reads: only the channels the estimate uses, where the
        # code under test can say which.
        names = getattr(pipeline, "estimate_channels", None)
        if names is None:
            return io.read(path)
        from smarttire.cli import _load_model

        return io.read(path, columns=names(_load_model(model_path)))

    rec = stage("read (with importing pyarrow)", read)

    def segmentation() -> Any:
        from smarttire.revolutions import segment_revolutions

        return segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential,
                                   rec.sample_rate)

    def features() -> Any:
        from smarttire.features import extract_features

        return extract_features(rec)

    def model() -> Any:
        from smarttire.cli import _load_model

        return _load_model(model_path)

    def write(table: Any) -> Any:
        from smarttire.io.tables import write_table

        return write_table(table, out)

    if rec is not None:
        loaded = stage("load model", model)
        # As the command does it: the first call pays pandas' and numpy's
        # first-use costs (lazy imports, FFT plans) besides the work.
        estimated = stage("pipeline.estimate (first call, as the CLI)",
                          lambda: pipeline.estimate(rec, loaded))
        if estimated is not None:
            stage("write", lambda: write(estimated.table))
        # The split of the estimate, warm: each stage's own work.
        stage("segmentation", segmentation)
        stage("extract_features (with segmentation)", features)
        stage("pipeline.estimate (again, warm)", lambda: pipeline.estimate(rec, loaded))
        chunked = getattr(pipeline, "estimate_chunked_result", None)
        if chunked is not None:  # what the CLI runs by default: read in blocks, warm
            stage("estimate_chunked_result (read + estimate in blocks, as the CLI)",
                  lambda: chunked(path, loaded))
    print(json.dumps(result))


def import_breakdown(env: dict[str, str] | None = None) -> dict[str, float]:
    """Self import time [s] summed by top-level package, for what the CLI imports."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c",
         "import smarttire.cli, smarttire.pipeline, smarttire.io, smarttire.io.tables"],
        capture_output=True, text=True, check=False, env=env,
    )
    totals: dict[str, float] = {}
    for line in done.stderr.splitlines():
        parts = line.split("|")
        if len(parts) != 3 or not parts[0].startswith("import time:"):
            continue
        try:
            self_us = int(parts[0].split(":")[1])
        except ValueError:
            continue  # the header line
        root = parts[2].strip().split(".")[0]
        totals[root] = totals.get(root, 0.0) + self_us / 1e6
    return dict(sorted(totals.items(), key=lambda kv: -kv[1]))


def stages(path: Path, workdir: Path, repeat: int) -> dict[str, Any]:
    """Median stage times over ``repeat`` fresh interpreters, and derived stages."""
    argv = [sys.executable, str(Path(__file__).resolve()), "--stages-child", str(path),
            str(workdir / "model.json"), str(workdir / "out_stages.parquet")]
    runs = []
    for _ in range(repeat):
        done = subprocess.run(argv, capture_output=True, text=True, check=False)
        try:
            runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
        except (IndexError, json.JSONDecodeError):
            return {"why": f"the stage run failed: {done.stderr.strip()[-300:]}"}
    merged: dict[str, Any] = {}
    for name, first in runs[0].items():
        if isinstance(first, dict) and "seconds" in first:
            merged[name] = statistics.median(r[name]["seconds"] for r in runs)
        else:
            merged[name] = first.get("why") if isinstance(first, dict) else first
    seconds = {k: v for k, v in merged.items() if isinstance(v, float)}
    if {"segmentation", "extract_features (with segmentation)"} <= seconds.keys():
        merged["features (extract_features - segmentation)"] = (
            seconds["extract_features (with segmentation)"] - seconds["segmentation"])
    warm, cold = "pipeline.estimate (again, warm)", "pipeline.estimate (first call, as the CLI)"
    if {warm, "extract_features (with segmentation)"} <= seconds.keys():
        merged["methods + trackers (warm estimate - extract_features)"] = (
            seconds[warm] - seconds["extract_features (with segmentation)"])
    if {warm, cold} <= seconds.keys():
        merged["first-call overhead (first - warm estimate)"] = seconds[cold] - seconds[warm]
    bare = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=False)
        bare.append(time.perf_counter() - t0)
    merged["interpreter start-up (python -c pass)"] = statistics.median(bare)
    merged["imports by package (self time, -X importtime)"] = {
        k: round(v, 4) for k, v in list(import_breakdown().items())[:8]}
    return merged


# -- report -----------------------------------------------------------------------


def markdown(results: list[dict[str, Any]], stage_times: dict[str, Any], info: dict) -> str:
    lines = [f"# End-to-end: `smarttire estimate` vs the plain reference ({info['date']})", "",
             f"{info['host']}; medians of interleaved runs (runs: how many); smarttire "
             f"from {info['smarttire']}; measured by {info['measured by']}; bytecode "
             f"{info['bytecode']}", "",
             "| recording | tool | runs | wall [s] | CPU [s] | peak RSS [MB] | real-time factor |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for res in results:
        for name, t in res["tools"].items():
            if "failed" in t:
                lines.append(f"| {res['duration'] / 60:g} min | {name} | | failed: "
                             f"{t['failed'][:80]} | | | |")
            else:
                lines.append(f"| {res['duration'] / 60:g} min | {name} | {t['n']} | "
                             f"{t['wall']:.2f} | "
                             f"{t['cpu']:.2f} | {t['rss_mb']:.0f} | {t['realtime_factor']:.0f} |")
    lines.append("")
    for res in results:
        if "ratio" in res:
            lines.append(f"- {res['duration'] / 60:g} min: reference wall / smarttire wall = "
                         f"{res['ratio']:.2f}")
        if "floor_factor" in res:
            lines.append(f"- {res['duration'] / 60:g} min: the floor (start, import numpy and "
                         f"pyarrow.parquet, read the estimate's columns, nothing else) runs at "
                         f"{res['floor_factor']:.0f}× real time: no pyarrow-based Python "
                         f"program can do better on this machine")
    if stage_times:
        lines += ["", f"## smarttire by stage ({stage_times.get('file', '')})", ""]
    for name, value in stage_times.items():
        if name == "file":
            continue
        if isinstance(value, float):
            lines.append(f"- {name}: {value:.3f} s")
        elif isinstance(value, dict):
            parts = ", ".join(f"{k} {v:.3f}" for k, v in value.items())
            lines.append(f"- {name}: {parts}")
        else:
            lines.append(f"- {name}: n/a ({value})" if isinstance(value, str)
                         else f"- {name}: {value}")
    return "\n".join(lines) + "\n"


def compile_bytecode() -> str:
    """Compile the package under test to bytecode, as an install does; what was done."""
    done = subprocess.run([sys.executable, "-c", "import smarttire; print(smarttire.__file__)"],
                          capture_output=True, text=True, check=False)
    if done.returncode:
        return "not compiled: smarttire does not import"
    package = Path(done.stdout.strip()).parent
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=False)
    return f"compiled to bytecode first ({package})"


def code_under_test() -> str:
    """Where the smarttire under test is imported from, and its git revision.

    It need not be this checkout: ``PYTHONPATH=OTHER/src`` benchmarks another tree.
    """
    done = subprocess.run([sys.executable, "-c", "import smarttire; print(smarttire.__file__)"],
                          capture_output=True, text=True, check=False)
    if done.returncode:
        return "smarttire does not import"
    src = Path(done.stdout.strip()).parent
    try:
        rev = subprocess.run(["git", "-C", str(src), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--", "."],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return str(src)
    return f"{src} at {rev}" + (" with uncommitted changes" if dirty else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[5.0],
                        help="recording durations [min] (default: 5)")
    parser.add_argument("--repeat", type=int, default=5,
                        help="timed pairs per file of up to 5 minutes")
    parser.add_argument("--repeat-long", type=int, default=2,
                        help="timed pairs per longer file")
    parser.add_argument("--reference-max-minutes", type=float, default=60.0,
                        help="run the reference only on files up to this long (it holds the "
                             "whole recording in memory, which grows with its length)")
    parser.add_argument("--scenario", default="straight", help="simulated drive scenario")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workdir", type=Path, default=RESULTS / "end_to_end_data",
                        help="campaign, models and recordings (reused)")
    parser.add_argument("--no-stages", action="store_true", help="skip the split by stage")
    parser.add_argument("--name", default="end_to_end",
                        help="results file name in benchmarks/results (.json and .md)")
    parser.add_argument("--no-compile", action="store_true",
                        help="do not compile the package to bytecode first")
    parser.add_argument("--stages-child", nargs=3, type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.stages_child:
        stages_child(*args.stages_child)
        return
    bytecode = "as found" if args.no_compile else compile_bytecode()
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        bytecode += "; PYTHONDONTWRITEBYTECODE is set"
    files = prepare(args.workdir, args.minutes, args.scenario, args.seed)
    info = {"bytecode": bytecode, "date": time.strftime("%Y-%m-%d %H:%M"), "repeat": args.repeat,
            "host": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
                    f"Python {platform.python_version()}",
            "smarttire": code_under_test(),
            "measured by": "/usr/bin/time -v" if TIME else "os.wait4"}
    results = []
    for minutes, path in files.items():
        print(f"\n{path.name} ({minutes:g} min):", flush=True)
        res = compare(path, args.workdir, args.repeat if minutes <= 5 else args.repeat_long,
                      args.reference_max_minutes)
        results.append(res)
        for name, t in res["tools"].items():
            if "failed" in t:
                print(f"  {name:10s} failed: {t['failed']}")
            else:
                print(f"  {name:10s} wall {t['wall']:7.2f} s  CPU {t['cpu']:7.2f} s  "
                      f"peak RSS {t['rss_mb']:7.0f} MB  real-time factor "
                      f"{t['realtime_factor']:6.0f}")
        if "ratio" in res:
            print(f"  reference wall / smarttire wall = {res['ratio']:.2f}")
    stage_times: dict[str, Any] = {}
    if not args.no_stages:
        first = files[min(files)]
        stage_times = {"file": first.name, **stages(first, args.workdir, min(args.repeat, 3))}
    text = markdown(results, stage_times, info)
    print("\n" + text)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps(
        {"info": info, "results": results, "stages": stage_times}, indent=2))
    (RESULTS / f"{args.name}.md").write_text(text)
    print(f"wrote {RESULTS / args.name}.md and .json")


if __name__ == "__main__":
    main()
