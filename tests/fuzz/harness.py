"""The fuzzing harness: malformed inputs into every entry point, outcomes counted.

Each case writes one malformed input (a recording, a sidecar, a model file, a
channel map, stream frames) beside good ones, runs one command through
click's :class:`~click.testing.CliRunner`, and classifies the outcome:

- ``ok`` (exit 0), ``refused`` (exit 1 or 2 with a message): both fine;
- ``traceback``: an exception escaped the command (anything but its exit);
- ``hang``: under ``make fuzz`` (``FUZZ_CASES`` set: the counted run, a
  measurement), the case ran over :data:`HANG_SECONDS`: its alarm rang (the
  alarm's handler records that it rang, so a case whose code swallowed the
  alarm's exception is a hang all the same). In ``make test`` the few cases
  are not timed and the clock is never read: a busy machine is no hang. Only
  an alarm at :data:`GUARD_SECONDS` stays armed, so that a case that never
  ends fails the suite instead of stalling it;
- ``rss``: the process's peak resident memory passed :data:`RSS_LIMIT` during it,
  or the case ran out of memory (a MemoryError).

A case that, mishandled, would take the machine (a Parquet footer claiming
10¹² rows, a unit expression ``10**10**10``) runs through :func:`run_isolated`
instead: in a child process whose address space (:data:`ISOLATED_MEMORY`)
and CPU time (:data:`ISOLATED_CPU_SECONDS`, a clock of its own work) are
bounded, so that before the fix it fails fast, counted the same way.

Besides the byte and tree mutations, the harness makes inputs that decoders
meet rarely: a Parquet footer rewritten through a small Thrift compact-protocol
codec (:func:`claim_rows`), column names that are no UTF-8
(:func:`rename_columns`), 400-digit integers (:data:`HUGE_INT`) and unit
expressions (:data:`UNIT_BOMBS`).

The counts are kept in :data:`COUNTS` for the session's report.
"""

from __future__ import annotations

import copy
import json
import os
import random
import resource
import signal
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from click.testing import CliRunner, Result

from smarttire.cli import main
from smarttire.io import _thrift

#: A case running longer than this [s] is a hang, in the counted fuzz run.
HANG_SECONDS = 10
#: In the test suite, a case that runs longer than this [s] never ends.
GUARD_SECONDS = 600


def _timed() -> bool:
    """Whether this is the counted fuzz run (``make fuzz``), where hangs are measured."""
    return bool(os.environ.get("FUZZ_CASES"))


def _limit() -> int:
    """The alarm of one case [s]: the hang limit under ``make fuzz``, else the guard."""
    return HANG_SECONDS if _timed() else GUARD_SECONDS
#: Peak resident memory [bytes] above which a case is counted.
RSS_LIMIT = 1 << 30
#: Outcome → number of cases, for the whole session.
COUNTS: Counter[str] = Counter()
#: The first few cases of each kind that were not fine: (entry point, what, message).
BAD: list[tuple[str, str, str]] = []
KINDS: Counter[tuple[str, str, str, str]] = Counter()


class Hang(BaseException):
    """Raised by the alarm of a case that runs over :data:`HANG_SECONDS`."""


@contextmanager
def _alarm(seconds: int) -> Iterator[list[bool]]:
    """An alarm in ``seconds``; the list yielded holds True once it has rung."""
    rang: list[bool] = []

    def ring(signum: int, frame: Any) -> None:
        rang.append(True)
        raise Hang(f"over {seconds} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield rang
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _peak_rss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: kB


def run_case(entry: str, args: list[str], stdin: bytes | str | None = None,
             what: str = "") -> str:
    """Run ``smarttire ARGS`` once and count its outcome (see the module docstring)."""
    outcome, message = _classify(args, stdin)
    return _count(entry, what, outcome, message)


def _classify(args: list[str], stdin: bytes | str | None) -> tuple[str, str]:
    """Run ``smarttire ARGS`` in this process: its outcome and a message."""
    limit = _limit()
    before = _peak_rss()
    rang: list[bool] = []
    try:
        with _alarm(limit) as rang:
            result: Result = CliRunner().invoke(main, args, input=stdin)
    except Hang:
        outcome, message = "hang", f"over {limit} s"
    else:
        exc = result.exception
        if isinstance(exc, Hang):
            outcome, message = "hang", f"over {limit} s"
        elif isinstance(exc, MemoryError):
            outcome, message = "rss", f"MemoryError: {exc}"[:300]
        elif exc is not None and not isinstance(exc, SystemExit):
            outcome = "traceback"
            message = f"{type(exc).__name__}{_escaped_at(result)}: {exc}"[:300]
        elif result.exit_code == 0:
            outcome, message = "ok", ""
        elif result.exit_code in (1, 2) and "Traceback" not in result.output:
            outcome, message = "refused", ""
        else:
            outcome, message = "traceback", result.output[-300:]
    if outcome in ("ok", "refused") and _peak_rss() > RSS_LIMIT >= before:
        outcome, message = "rss", f"peak RSS {_peak_rss() / 2**20:.0f} MB"
    if rang and outcome in ("ok", "refused"):  # the alarm rang and was swallowed
        outcome, message = "hang", f"over {limit} s (the alarm's exception swallowed)"
    return outcome, message


def _escaped_at(result: Result) -> str:
    """`` in smarttire/FILE line N``: the innermost frame of the package in the
    traceback of the exception that escaped (empty without one)."""
    import traceback

    tb = result.exc_info[2] if result.exc_info else None
    for frame in reversed(traceback.extract_tb(tb) if tb is not None else []):
        if "/smarttire/" in frame.filename:
            name = frame.filename[frame.filename.rindex("smarttire/"):]
            return f" in {name} line {frame.lineno}"
    return ""


#: An isolated case's process may map this much [bytes] (``RLIMIT_AS``): past
#: it an allocation fails (a MemoryError: counted as ``rss``), the machine's
#: memory is never at risk.
ISOLATED_MEMORY = 3 << 30
#: And use this much CPU time [s] (``RLIMIT_CPU``) in ``make test``: a clock of
#: its own work, not the machine's, so a busy machine is no hang; past it the
#: process is killed (a ``hang``). Under ``make fuzz``, :data:`HANG_SECONDS`.
ISOLATED_CPU_SECONDS = 120
_RESULT = "fuzz-isolated-result: "


def run_isolated(entry: str, args: list[str], stdin: bytes | str | None = None,
                 what: str = "") -> str:
    """:func:`run_case` in a child process whose memory and CPU time are
    bounded (:data:`ISOLATED_MEMORY`, :data:`ISOLATED_CPU_SECONDS`): for the
    inputs that, mishandled, compute a number with 10¹⁰ digits or allocate a
    claimed 10¹² rows. The parent waits at most :data:`GUARD_SECONDS`."""
    import base64
    import subprocess
    import sys

    cpu = HANG_SECONDS if _timed() else ISOLATED_CPU_SECONDS
    raw = stdin.encode("utf-8", "surrogateescape") if isinstance(stdin, str) else stdin
    spec = {"args": args, "text": isinstance(stdin, str),
            "stdin": None if raw is None else base64.b64encode(raw).decode()}

    def limits() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ISOLATED_MEMORY, ISOLATED_MEMORY))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    root = Path(__file__).resolve().parents[2]
    try:
        proc = subprocess.run([sys.executable, "-m", "tests.fuzz.harness", "--isolated"],
                              input=json.dumps(spec).encode(), capture_output=True,
                              preexec_fn=limits, timeout=GUARD_SECONDS, cwd=root, env=env)
    except subprocess.TimeoutExpired:
        return _count(entry, what, "hang", f"over {GUARD_SECONDS} s")
    lines = [ln for ln in proc.stdout.decode("utf-8", "replace").splitlines()
             if ln.startswith(_RESULT)]
    if lines:
        outcome, message = json.loads(lines[-1][len(_RESULT):])
    elif proc.returncode in (-signal.SIGXCPU, -signal.SIGKILL):
        outcome, message = "hang", f"over {cpu} s of CPU"
    elif proc.returncode < 0:
        name = signal.Signals(-proc.returncode).name
        outcome, message = "traceback", (f"killed by {name}: "
                                         + proc.stderr.decode("utf-8", "replace")[-250:])
    else:
        tail = proc.stderr.decode("utf-8", "replace")[-250:]
        outcome = "rss" if "MemoryError" in tail else "traceback"
        message = f"the case's process ended {proc.returncode} with no result: {tail}"
    return _count(entry, what, outcome, message)


def run_forked(entry: str, args: list[str], stdin: bytes | str | None = None,
               what: str = "") -> str:
    """:func:`run_case` in a forked child (the modules loaded already, about
    30 ms a case): for the inputs a reader's compiled code parses (a damaged
    Parquet file), where a fault aborts the process itself (a C++ exception
    that escapes: ``std::terminate``). The case is then a ``traceback``
    ("killed by SIGABRT"), counted, and the run goes on."""
    import faulthandler
    import tempfile

    read_end, write_end = os.pipe()
    dump = tempfile.TemporaryFile()  # where the child's fatal signal shows its stack
    pid = os.fork()
    if pid == 0:  # the child: one case, its outcome down the pipe, and out
        payload = b""
        try:
            os.close(read_end)
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
            faulthandler.enable(file=dump, all_threads=False)
            payload = json.dumps(list(_classify(args, stdin))).encode()
        except BaseException as exc:  # whatever it is, it is the outcome
            payload = json.dumps(["traceback", f"{type(exc).__name__}: {exc}"[:300]]).encode()
        finally:
            try:
                os.write(write_end, payload)
            finally:
                os._exit(0)
    os.close(write_end)
    chunks = []
    while chunk := os.read(read_end, 1 << 16):
        chunks.append(chunk)
    os.close(read_end)
    _, status = os.waitpid(pid, 0)
    if chunks:
        outcome, message = json.loads(b"".join(chunks))
    elif os.WIFSIGNALED(status):
        outcome = "traceback"
        message = f"killed by {signal.Signals(os.WTERMSIG(status)).name}" + _where(dump)
    else:
        outcome, message = "traceback", "the case's process ended with no result"
    dump.close()
    return _count(entry, what, outcome, message)


def _where(dump: Any) -> str:
    """`` in FILE line N``: the innermost frame of the package (else the
    innermost of all) in the stack faulthandler wrote to ``dump`` (empty
    without one)."""
    import re

    dump.seek(0)
    frames = re.findall(r'File "([^"]*)", line (\d+)',
                        dump.read().decode("utf-8", "replace"))  # innermost first
    for path, line in frames:
        if "/smarttire/" in path:
            return f" in {path[path.rindex('smarttire/'):]} line {line}"
    return f" in {Path(frames[0][0]).name} line {frames[0][1]}" if frames else ""


def _isolated_main() -> None:
    """The child of :func:`run_isolated`: one case from stdin, its outcome on stdout."""
    import base64
    import sys
    import warnings

    # as the test suite's configuration does (pyproject.toml's filterwarnings)
    warnings.filterwarnings("error", category=RuntimeWarning, module="smarttire.*")
    spec = json.loads(sys.stdin.read())
    stdin: bytes | str | None = None
    if spec["stdin"] is not None:
        raw = base64.b64decode(spec["stdin"])
        stdin = raw.decode("utf-8", "surrogateescape") if spec["text"] else raw
    try:
        outcome, message = _classify(spec["args"], stdin)
    except MemoryError as exc:
        outcome, message = "rss", f"MemoryError: {exc}"[:300]
    print(_RESULT + json.dumps([outcome, message]), flush=True)


def _count(entry: str, what: str, outcome: str, message: str) -> str:
    """Count one case's outcome (and keep a few of each kind that is not fine)."""
    COUNTS[outcome] += 1
    COUNTS["cases"] += 1
    if outcome not in ("ok", "refused"):
        kind = (entry, what, outcome, message.split(":")[0])
        KINDS[kind] += 1
        if KINDS[kind] <= 2 and len(BAD) < 40:  # a few of each kind, for the report
            BAD.append((entry, what, message))
    return outcome


# -- mutations ---------------------------------------------------------------------

#: Values a JSON or TOML leaf may be swapped for: type swaps, huge and
#: non-finite numbers, deep nesting.
WEIRD_VALUES: list[Any] = [
    None, True, False, "", "x", "512", "false", 0, -1, 2**63, 10**30, 1e308, -1e308,
    float("nan"), float("inf"), float("-inf"), 1e-320, [], {}, [1, 2], {"a": 1},
    [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]],
    "\x00", "🛞" * 50,
]


def truncate(data: bytes, rng: random.Random) -> bytes:
    """Cut ``data`` at a random point (a file still being written, a disk full)."""
    return data[: rng.randrange(0, max(1, len(data)))]


def flip_bits(data: bytes, rng: random.Random) -> bytes:
    """Flip 1 to 8 random bits."""
    if not data:
        return data
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(out))
        out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


def splice(data: bytes, rng: random.Random) -> bytes:
    """Replace a random slice by random bytes, or by a copy of another slice."""
    if not data:
        return bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
    i = rng.randrange(len(data))
    j = min(len(data), i + rng.randint(1, 256))
    if rng.random() < 0.5:
        new = bytes(rng.randrange(256) for _ in range(rng.randint(0, 64)))
    else:
        k = rng.randrange(len(data))
        new = data[k : k + rng.randint(1, 512)]
    return data[:i] + new + data[j:]


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if len(prefix) > 40:  # inside a deep nest made by an earlier mutation
        return out
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node[:4]):
            out += _paths(v, (*prefix, i))
    return out


def _weird(rng: random.Random) -> Any:
    """One of :data:`WEIRD_VALUES`, a copy: the same list or dict put in a tree
    twice (or a tree put into itself by a later mutation) would be a cycle,
    and a mutation inside it would change the list for every later case."""
    return copy.deepcopy(rng.choice(WEIRD_VALUES))


def mutate_tree(tree: Any, rng: random.Random) -> Any:
    """A JSON-like tree with 1 to 3 nodes swapped, deleted, or nested deep."""
    tree = json.loads(json.dumps(tree))
    for _ in range(rng.randint(1, 3)):
        paths = _paths(tree)
        path = rng.choice(paths)
        if not path:
            return _weird(rng)
        parent = tree
        for part in path[:-1]:
            parent = parent[part]
        key = path[-1]
        roll = rng.random()
        if roll < 0.15 and isinstance(parent, dict):
            del parent[key]
        elif roll < 0.25 and isinstance(parent, dict):
            parent[f"{key}_unknown"] = 1
        elif roll < 0.32:
            deep: Any = 1
            for _ in range(rng.choice([40, 1000, 100_000])):
                deep = [deep]
            parent[key] = deep
        else:
            parent[key] = _weird(rng)
    return tree


def dump_json(tree: Any) -> bytes:
    """``tree`` as JSON text (NaN and Infinity as Python writes them; deep nesting by hand)."""
    try:
        return json.dumps(tree, allow_nan=True).encode("utf-8", "surrogatepass")
    except RecursionError:
        return (b"[" * 100_000) + b"1" + (b"]" * 100_000)


def mutate_bytes(data: bytes, rng: random.Random) -> bytes:
    """One of the byte mutations, at random."""
    op: Callable[[bytes, random.Random], bytes] = rng.choice([truncate, flip_bits, splice])
    return op(data, rng)


def write(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` (creating the folder)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


# -- Parquet footers (Thrift compact protocol) -------------------------------------

# Decoding is the package's own (smarttire.io._thrift, which the footer check uses):
# a struct is a list of [field id, type, value]. Encoding is here, for the mutations.
_BOOL_TRUE, _BOOL_FALSE, _BYTE, _I16, _I32, _I64, _DOUBLE, _BINARY, _LIST, _SET, _MAP, \
    _STRUCT = (_thrift.BOOL_TRUE, _thrift.BOOL_FALSE, _thrift.BYTE, _thrift.I16, _thrift.I32,
               _thrift.I64, _thrift.DOUBLE, _thrift.BINARY, _thrift.LIST, _thrift.SET,
               _thrift.MAP, _thrift.STRUCT)
_read_struct = _thrift.read_struct


def _put_varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _put_int(n: int) -> bytes:
    return _put_varint((n << 1) ^ (n >> 63) if n < 0 else n << 1)


def _write_value(kind: int, value: Any) -> bytes:
    if kind in (_BOOL_TRUE, _BOOL_FALSE):
        return bytes([_BOOL_TRUE if value else _BOOL_FALSE])
    if kind == _BYTE:
        return bytes([value])
    if kind in (_I16, _I32, _I64):
        return _put_int(value)
    if kind == _DOUBLE:
        return bytes(value)
    if kind == _BINARY:
        return _put_varint(len(value)) + bytes(value)
    if kind in (_LIST, _SET):
        elem, items = value
        head = (bytes([(len(items) << 4) | elem]) if len(items) < 15
                else bytes([0xF0 | elem]) + _put_varint(len(items)))
        return head + b"".join(_write_value(elem, v) for v in items)
    if kind == _MAP:
        kt, vt, pairs = value
        if not pairs:
            return b"\x00"
        return (_put_varint(len(pairs)) + bytes([(kt << 4) | vt])
                + b"".join(_write_value(kt, k) + _write_value(vt, v) for k, v in pairs))
    if kind == _STRUCT:
        return _write_struct(value)
    raise ValueError(f"thrift: unknown type {kind}")


def _write_struct(fields: list[list[Any]]) -> bytes:
    out = bytearray()
    last = 0
    for fid, kind, value in fields:
        wire = (_BOOL_TRUE if value else _BOOL_FALSE) if kind in (_BOOL_TRUE,
                                                                   _BOOL_FALSE) else kind
        if 0 < fid - last <= 15:
            out.append(((fid - last) << 4) | wire)
        else:
            out.append(wire)
            out += _put_int(fid)
        if kind not in (_BOOL_TRUE, _BOOL_FALSE):
            out += _write_value(kind, value)
        last = fid
    out.append(0)
    return bytes(out)


def parquet_footer(data: bytes) -> list[list[Any]]:
    """The FileMetaData of a Parquet file, decoded (fields as [id, type, value])."""
    if data[-4:] != b"PAR1":
        raise ValueError("not a Parquet file")
    n = int.from_bytes(data[-8:-4], "little")
    fields, _ = _read_struct(data[-8 - n : -8], 0)
    return fields


def with_footer(data: bytes, fields: list[list[Any]]) -> bytes:
    """``data`` with its footer replaced by ``fields`` (and its length fixed)."""
    n = int.from_bytes(data[-8:-4], "little")
    footer = _write_struct(fields)
    return data[: -8 - n] + footer + len(footer).to_bytes(4, "little") + b"PAR1"


def _field(fields: list[list[Any]], fid: int) -> list[Any]:
    return next(f for f in fields if f[0] == fid)


#: Row counts a footer may claim.
HUGE_ROWS = [10**12, 2**62, 2**31, 2**63 - 1, -1, 0]


def claim_rows(data: bytes, rows: int, where: str = "row_group") -> bytes:
    """A Parquet file whose footer claims ``rows`` rows: row group 0's
    ``num_rows`` (``where="row_group"``), the file's (``"file"``), or both."""
    fields = parquet_footer(data)
    if where in ("file", "both"):
        _field(fields, 3)[2] = rows  # FileMetaData.num_rows
    if where in ("row_group", "both"):
        groups = _field(fields, 4)[2][1]  # FileMetaData.row_groups
        _field(groups[0], 3)[2] = rows  # RowGroup.num_rows
    return with_footer(data, fields)


def rename_columns(data: bytes, names: dict[str, bytes]) -> bytes:
    """A Parquet file whose footer names columns ``names`` (old -> new bytes,
    same length: a byte patch of every place the footer has the name)."""
    n = int.from_bytes(data[-8:-4], "little")
    footer = data[-8 - n : -8]
    for old, new in names.items():
        assert len(new) == len(old.encode())
        footer = footer.replace(old.encode(), new)
    return data[: -8 - n] + footer + data[-8:]


def non_utf8(name: str, rng: random.Random) -> bytes:
    """Bytes of ``name``'s length that are no UTF-8 (a lone continuation or 0xff)."""
    pool = [b"\xff", b"\xfe", b"\x80", b"\xc3", b"\xed"]
    out = b"\xff\xfe" + b"".join(rng.choice(pool) for _ in range(len(name) - 2))
    return out[: len(name)]


#: A number with 400 digits, as JSON (no float holds it).
HUGE_INT = "1" + "0" * 400
#: Unit expressions a channel map's unit may be.
UNIT_BOMBS = ["m/s^2 * 10**10**10", "m/s^2 ** 99999999", "(" * 500 + "m/s^2" + ")" * 500,
              "m/s^2*" * 20000, "m/s^2 * 10**400", "m/s^2 ^ 99999999", "10**-400 * m/s^2"]


def report(path: str) -> str:
    """The counts of a session's report file, in one paragraph."""
    data = json.loads(Path(path).read_text())
    lines = [f"fuzz: {data.get('cases', 0)} cases: {data.get('ok', 0)} ok, "
             f"{data.get('refused', 0)} refused with a message; "
             f"{data.get('traceback', 0)} tracebacks, {data.get('hang', 0)} hangs over "
             f"{HANG_SECONDS} s, {data.get('rss', 0)} over {RSS_LIMIT >> 30} GB of RSS"
             + ("" if data.get("finished", True) else
                " (the run did not finish: the counts so far)")]
    lines += [f"  {n} x {entry} ({what}): {outcome} {first}"
              for entry, what, outcome, first, n in data.get("kinds", [])]
    lines += [f"  e.g. {entry} ({what}): {message}" for entry, what, message in data.get("bad", [])]
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["--isolated"]:
        _isolated_main()
        sys.exit(0)
    if not Path(sys.argv[1]).exists():
        sys.exit("fuzz: no report written")
    print(report(sys.argv[1]))
    counts = json.loads(Path(sys.argv[1]).read_text())
    sys.exit(1 if any(counts.get(k, 0) for k in ("traceback", "hang", "rss")) else 0)
