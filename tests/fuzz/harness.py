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
- ``rss``: the process's peak resident memory passed :data:`RSS_LIMIT` during it.

The counts are kept in :data:`COUNTS` for the session's report.
"""

from __future__ import annotations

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
        elif exc is not None and not isinstance(exc, SystemExit):
            outcome, message = "traceback", f"{type(exc).__name__}: {exc}"[:300]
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


def mutate_tree(tree: Any, rng: random.Random) -> Any:
    """A JSON-like tree with 1 to 3 nodes swapped, deleted, or nested deep."""
    tree = json.loads(json.dumps(tree))
    for _ in range(rng.randint(1, 3)):
        paths = _paths(tree)
        path = rng.choice(paths)
        if not path:
            return rng.choice(WEIRD_VALUES)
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
            parent[key] = rng.choice(WEIRD_VALUES)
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


def report(path: str) -> str:
    """The counts of a session's report file, in one paragraph."""
    data = json.loads(Path(path).read_text())
    lines = [f"fuzz: {data.get('cases', 0)} cases: {data.get('ok', 0)} ok, "
             f"{data.get('refused', 0)} refused with a message; "
             f"{data.get('traceback', 0)} tracebacks, {data.get('hang', 0)} hangs over "
             f"{HANG_SECONDS} s, {data.get('rss', 0)} over {RSS_LIMIT >> 30} GB of RSS"]
    lines += [f"  {n} x {entry} ({what}): {outcome} {first}"
              for entry, what, outcome, first, n in data.get("kinds", [])]
    lines += [f"  e.g. {entry} ({what}): {message}" for entry, what, message in data.get("bad", [])]
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    if not Path(sys.argv[1]).exists():
        sys.exit("fuzz: no report written")
    print(report(sys.argv[1]))
    counts = json.loads(Path(sys.argv[1]).read_text())
    sys.exit(1 if any(counts.get(k, 0) for k in ("traceback", "hang", "rss")) else 0)
