"""Interrupt trials: SIGINT, SIGTERM or SIGKILL at a random moment of a write, N times.

Each trial runs ``smarttire convert a.parquet out.csv`` (a CSV and its
sidecar, the pair that must be replaced together) over an older ``out.csv``
and ``out.json`` (another recording: another sample rate, duration and
seed), sends a signal after a random delay within the command's own
duration, and checks:

* the exit status: 0 or 130 after SIGINT, 0 or 143 after SIGTERM, 0 or
  killed after SIGKILL; never a traceback. Killed by SIGINT's or SIGTERM's
  default action is a signal before the entry point's first line or after
  the interpreter's end (the files on disk must still be old or new); a
  SIGINT while the interpreter imports ``site`` is Python's fatal error
  (exit 1), counted apart as ``python-start-up``;
* the pair on disk is the old one, byte for byte, or the new one, complete
  (byte for byte what an uninterrupted run writes);
* ``smarttire info out.csv`` gives the old recording's sample rate and
  metadata or the new one's (its whole output compared), or refuses the pair
  naming the sidecar mismatch (``csv_sha256``): never a mixed pair read;
* SIGINT and SIGTERM leave no temporary file; a temporary file a SIGKILL
  leaves behind is named in a ``smarttire: warning:`` by the next write into
  the folder (a small ``convert``, run at once) and kept by it. The script
  then deletes it, as a user would, so that every trial starts clean.

Every fourth trial runs ``smarttire estimate ... -o t.parquet`` the same way
instead (one file: old or new).

``--startup-trials`` more trials send SIGINT within the program's start-up
and the command's first imports (a random delay up to three times what
``smarttire --version`` takes). A SIGINT that arrives before the entry
point's first line is Python's (the interpreter's own start-up: killed by
the signal, no output, ``exit-2``) and is counted apart.

``--tracer-trials N`` runs the convert under ``strace``, which delays the
return of the first ``rename`` (the CSV's) by 2 s, and SIGKILLs the process
in that window, between the CSV's rename and the sidecar's: the pair on disk
is then the new CSV with the old sidecar, and ``smarttire info`` and
``smarttire estimate`` must refuse it with the hash message. As many more
delay the folder's ``fsync`` after both renames and send SIGINT or SIGTERM
there: exit 130 or 143, the new pair whole, no temporary file left.

``--disk-full`` mounts a 300 KiB tmpfs (root only; skipped with a message
otherwise), fills it 4 KiB more at each level from empty to full, and at each
level runs ``convert`` (a CSV pair) and ``estimate`` (a Parquet table, a CSV
table) into it over an older output: each ends with exit 0 and the new
output, or exit 1 with one ``smarttire: error:`` line naming the output, the
old output intact byte for byte and no temporary file left.

The counts printed are what each check found; the first stderr line of any
unexpected outcome is printed below them.

Run: ``.venv/bin/python benchmarks/interrupt_trials.py [--trials 200]
[--startup-trials 100] [--tracer-trials 20] [--disk-full]`` (a measurement,
not part of ``make test``: it takes minutes).
"""

from __future__ import annotations

import argparse
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

#: Names of smarttire's temporary files and of files moved aside while replaced.
_PREFIXES = (".smarttire-tmp-", ".smarttire-backup-")
#: A temporary file named in a warning line.
_WARNED = re.compile(r"smarttire: warning: (\S*?(\.smarttire-(?:tmp|backup)-[^:\s]+)):")
#: Words of the refusal of a CSV whose sidecar holds another CSV's hash.
_HASH_REFUSAL = "does not belong to"


def _smarttire() -> str:
    return str(Path(sys.executable).with_name("smarttire"))


def _run(args: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run([_smarttire(), *args], cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - start


def _call(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([_smarttire(), *args], cwd=cwd, capture_output=True, text=True,
                          check=False)


def _default_sigint() -> None:
    # Started in the background by a non-interactive shell, this script (and so each
    # child) would inherit SIGINT ignored, and every SIGINT trial would run to the end:
    # each child starts with the default disposition, as from a terminal.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _hidden(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.name.startswith(_PREFIXES)}


def _warned(stderr: str) -> set[str]:
    return {m.group(2) for m in _WARNED.finditer(stderr)}


def _first_line(text: str | bytes) -> str:
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    lines = [line for line in text.strip().splitlines() if "warning:" not in line]
    return lines[0] if lines else "(no stderr)"


def _pair_state(work: Path, old: tuple[bytes, bytes], new: tuple[bytes, bytes]) -> str:
    csv = (work / "out.csv").read_bytes() if (work / "out.csv").exists() else b""
    meta = (work / "out.json").read_bytes() if (work / "out.json").exists() else b""
    names = {old[0]: "old", new[0]: "new"}
    a, b = names.get(csv, "corrupt"), {old[1]: "old", new[1]: "new"}.get(meta, "corrupt")
    return a if a == b else f"mixed(csv {a}, sidecar {b})"


def _info_state(work: Path, infos: dict[str, str]) -> tuple[str, str]:
    """What ``smarttire info out.csv`` gives: old, new, refused-hash or other."""
    done = _call(["info", "out.csv"], work)
    if done.returncode == 0:
        for name, text in infos.items():
            if done.stdout == text:
                return name, ""
        return "MIXED-READ", done.stdout.splitlines()[0] if done.stdout else ""
    if done.returncode == 1 and _HASH_REFUSAL in done.stderr and "out.json" in done.stderr:
        return "refused-hash", ""
    return f"other-exit{done.returncode}", _first_line(done.stderr)


class _Leftovers:
    """The next write after a trial that left temporary files: named and kept?"""

    def __init__(self, work: Path) -> None:
        self.work = work
        self.counts: Counter[str] = Counter()
        self.odd: list[str] = []

    def check(self, left: set[str], label: str) -> None:
        if not left:
            return
        done = _call(["convert", "small.parquet", "probe.csv"], self.work)
        warned = _warned(done.stderr)
        kept = left & _hidden(self.work)
        self.counts["temp files left"] += len(left)
        self.counts["named in a warning by the next write"] += len(left & warned)
        self.counts["kept by it"] += len(kept)
        if done.returncode != 0 or left - warned or kept != left or warned - left:
            self.odd.append(f"{label}: next write exit {done.returncode}, left "
                            f"{sorted(left)}, warned {sorted(warned)}, kept {sorted(kept)}: "
                            f"{_first_line(done.stderr)}")
        for name in left:  # the user deletes them: every trial starts clean
            (self.work / name).unlink(missing_ok=True)


def _expected_exit(sig: signal.Signals, code: int) -> bool:
    # killed by the signal's default action: before the entry point's first line, or
    # after the interpreter's end (the files on disk say which)
    if sig == signal.SIGINT:
        return code in (0, 130, -signal.SIGINT)
    if sig == signal.SIGTERM:
        return code in (0, 143, -signal.SIGTERM)
    return code in (0, -signal.SIGKILL)


def _signal_trials(args: argparse.Namespace, rng: random.Random, work: Path,
                   ref: dict[str, object]) -> list[str]:
    old: tuple[bytes, bytes] = ref["old"]  # type: ignore[assignment]
    new: tuple[bytes, bytes] = ref["new"]  # type: ignore[assignment]
    infos: dict[str, str] = ref["infos"]  # type: ignore[assignment]
    duration = float(ref["duration"])  # type: ignore[arg-type]
    table_time = float(ref["table_time"])  # type: ignore[arg-type]
    new_table: bytes = ref["new_table"]  # type: ignore[assignment]
    old_table: bytes = ref["old_table"]  # type: ignore[assignment]
    outcomes: Counter[str] = Counter()
    info: Counter[str] = Counter()
    exits: Counter[str] = Counter()
    leftovers = _Leftovers(work)
    odd: list[str] = []
    for trial in range(args.trials):
        table = trial % 4 == 3
        sig = rng.choice([signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
        if table:
            (work / "t.parquet").write_bytes(old_table)
            command = ["estimate", "a.parquet", "-m", "model.json", "-o", "t.parquet"]
            delay = rng.uniform(0.0, 1.2 * table_time)
        else:
            (work / "out.csv").write_bytes(old[0])
            (work / "out.json").write_bytes(old[1])
            command = ["convert", "a.parquet", "out.csv"]
            delay = rng.uniform(0.0, 1.2 * duration)
        before = _hidden(work)
        proc = subprocess.Popen([_smarttire(), *command], cwd=work,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                preexec_fn=_default_sigint)
        time.sleep(delay)
        proc.send_signal(sig)
        _, err = proc.communicate()
        code = proc.returncode
        exits[f"{sig.name} -> {code}"] += 1
        if table:
            now = (work / "t.parquet").read_bytes()
            state = "old" if now == old_table else "new" if now == new_table else "corrupt"
        else:
            state = _pair_state(work, old, new)
            seen, line = _info_state(work, infos)
            info[f"pair {state}, info {seen}"] += 1
            if seen not in ("old", "new", "refused-hash") or (
                    seen != state and not (seen == "refused-hash" and "mixed" in state)):
                odd.append(f"trial {trial} {sig.name}: pair {state}, info {seen}: {line}")
        if b"init_import_site" in err:  # SIGINT while the interpreter imports site
            state += "+python-start-up"  # Python's "Fatal Python error", exit 1: counted apart
        else:
            if not _expected_exit(sig, code):
                state += f"+exit{code}"
            if b"Traceback" in err:
                state += "+traceback"
            if "+" in state or state not in ("old", "new"):
                odd.append(f"trial {trial} {sig.name}: {state}: {_first_line(err)}")
        outcomes[f"{'table' if table else 'pair'} {state}"] += 1
        left = _hidden(work) - before
        if left and sig != signal.SIGKILL:
            outcomes[f"temp file left after {sig.name}"] += 1
            odd.append(f"trial {trial} {sig.name} exit {code}: left {sorted(left)}")
        leftovers.check(left, f"trial {trial} {sig.name}")
    print(f"{args.trials} trials (SIGINT, SIGTERM or SIGKILL at a random moment of convert "
          f"to CSV+sidecar, or every fourth of estimate to Parquet):")
    print("  on disk: " + ", ".join(f"{k}: {v}" for k, v in sorted(outcomes.items())))
    print("  exit statuses: " + ", ".join(f"{k}: {v}" for k, v in sorted(exits.items())))
    print("  smarttire info out.csv: " + ", ".join(
        f"{k}: {v}" for k, v in sorted(info.items())))
    print("  (python-start-up: SIGINT while the interpreter imports site, before the entry "
          "point: Python's fatal error and exit 1, which the program cannot handle)")
    print("  temp files left by SIGKILL: " + (", ".join(
        f"{k}: {v}" for k, v in leftovers.counts.items()) or "none"))
    return odd + leftovers.odd


def _startup_trials(args: argparse.Namespace, rng: random.Random, work: Path,
                    ref: dict[str, object]) -> list[str]:
    old: tuple[bytes, bytes] = ref["old"]  # type: ignore[assignment]
    new: tuple[bytes, bytes] = ref["new"]  # type: ignore[assignment]
    startup = min(_run(["--version"], work) for _ in range(5))
    early: Counter[str] = Counter()
    odd: list[str] = []
    for _ in range(args.startup_trials):
        (work / "out.csv").write_bytes(old[0])
        (work / "out.json").write_bytes(old[1])
        proc = subprocess.Popen([_smarttire(), "convert", "a.parquet", "out.csv"], cwd=work,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                preexec_fn=_default_sigint)
        time.sleep(rng.uniform(0.0, 3.0 * startup))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate()
        state = _pair_state(work, old, new)
        state += f"+exit{proc.returncode}" if proc.returncode not in (0, 130) else ""
        if b"init_import_site" in err:  # SIGINT while the interpreter imports site
            state += "+python-start-up"
        elif b"Traceback" in err:  # "in run": after the entry point's first line
            state += "+traceback" + ("-ours" if b", in run\n" in err else "-before-ours")
        if "+" in state and proc.returncode != -signal.SIGINT:
            odd.append(f"start-up {state}: {_first_line(err)}")
        early[state] += 1
    print(f"{args.startup_trials} trials (SIGINT within 3 x the start-up, {startup:.2f} s): "
          + ", ".join(f"{k}: {v}" for k, v in sorted(early.items()))
          + " (exit-2: killed by the signal's default action, before the interpreter's "
          "handler or after its end; python-start-up: a fatal error importing site)")
    return odd


def _tracee(strace_pid: int, trace: Path) -> int | None:
    """The traced smarttire process: the pid of the rename lines, else strace's child."""
    for line in trace.read_text(errors="replace").splitlines():
        if "rename(" in line and "out.csv" in line:
            return int(line.split()[0])
    try:
        children = Path(f"/proc/{strace_pid}/task/{strace_pid}/children").read_text().split()
    except OSError:
        return None
    return int(children[0]) if children else None


def _traced(strace: str, work: Path, trace: Path, syscalls: str, injects: list[str],
            seen: str) -> tuple[subprocess.Popen[bytes], int | None]:
    """``convert`` run under strace; its pid once ``seen`` is in the trace (None if never)."""
    trace.unlink(missing_ok=True)
    command = [strace, "-f", "-qq", "-o", str(trace), "-e", f"trace={syscalls}"]
    for inject in injects:
        command += ["-e", f"inject={inject}"]
    proc = subprocess.Popen([*command, _smarttire(), "convert", "a.parquet", "out.csv"],
                            cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=_default_sigint)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None:
        if trace.exists() and seen in trace.read_text(errors="replace"):
            return proc, _tracee(proc.pid, trace)
        time.sleep(0.02)
    return proc, None


def _tracer_trials(args: argparse.Namespace, work: Path, ref: dict[str, object]) -> list[str]:
    old: tuple[bytes, bytes] = ref["old"]  # type: ignore[assignment]
    new: tuple[bytes, bytes] = ref["new"]  # type: ignore[assignment]
    strace = shutil.which("strace")
    if strace is None:
        print(f"{args.tracer_trials} tracer trials: skipped (no strace on the PATH)")
        return []
    outcomes: Counter[str] = Counter()
    after: Counter[str] = Counter()
    leftovers = _Leftovers(work)
    odd: list[str] = []
    trace = work / "strace.out"
    for trial in range(args.tracer_trials):
        (work / "out.csv").write_bytes(old[0])
        (work / "out.json").write_bytes(old[1])
        before = _hidden(work)
        # os.replace is rename(2) here; its first call (the CSV's) returns 2 s late
        proc, pid = _traced(strace, work, trace, "rename,renameat,renameat2",
                            [f"{name}:delay_exit=2000000:when=1"
                             for name in ("rename", "renameat", "renameat2")],
                            '"out.csv") = 0')
        if pid is None:
            proc.kill()
            proc.communicate()
            outcomes["no rename seen (not killed)"] += 1
            odd.append(f"tracer trial {trial}: the first rename was not seen")
            continue
        os.kill(pid, signal.SIGKILL)
        proc.communicate()
        state = _pair_state(work, old, new)
        seen, line = _info_state(work, {})
        est = _call(["estimate", "out.csv", "-m", "model.json", "-o", "tracer-t.parquet"], work)
        est_refused = est.returncode == 1 and _HASH_REFUSAL in est.stderr
        result = (f"pair {state}, info {seen}, estimate "
                  f"{'refused-hash' if est_refused else f'exit{est.returncode}'}")
        outcomes[result] += 1
        if state != "mixed(csv new, sidecar old)" or seen != "refused-hash" or not est_refused:
            odd.append(f"tracer trial {trial}: {result}: {line or _first_line(est.stderr)}")
        leftovers.check(_hidden(work) - before, f"tracer trial {trial}")
    # SIGINT or SIGTERM after both renames: the folder's fsync (the third) returns 2 s late
    for trial in range(args.tracer_trials):
        sig = (signal.SIGINT, signal.SIGTERM)[trial % 2]
        (work / "out.csv").write_bytes(old[0])
        (work / "out.json").write_bytes(old[1])
        before = _hidden(work)
        proc, pid = _traced(strace, work, trace, "fsync,rename",
                            ["fsync:delay_exit=2000000:when=3"], "(DELAYED)")
        renamed = trace.read_text(errors="replace").count("rename(") if pid else 0
        if pid is None or renamed != 2:
            proc.kill()
            proc.communicate()
            after[f"{sig.name}: the folder's fsync not seen after 2 renames"] += 1
            odd.append(f"after-rename trial {trial}: {renamed} renames before the delay")
            continue
        os.kill(pid, sig)
        _, err = proc.communicate()
        left = _hidden(work) - before
        result = (f"{sig.name}: exit {proc.returncode}, pair {_pair_state(work, old, new)}"
                  + (", temp file left" if left else ""))
        after[result] += 1
        if proc.returncode != 128 + sig or left or _pair_state(work, old, new) != "new":
            odd.append(f"after-rename trial {trial}: {result}: {_first_line(err)}")
        for name in left:
            (work / name).unlink(missing_ok=True)
    trace.unlink(missing_ok=True)
    print(f"{args.tracer_trials} tracer trials (SIGKILL 2 s after the CSV's rename, before "
          "the sidecar's): " + ", ".join(f"{k}: {v}" for k, v in sorted(outcomes.items())))
    print("  temp files left: " + (", ".join(
        f"{k}: {v}" for k, v in leftovers.counts.items()) or "none"))
    print(f"{args.tracer_trials} tracer trials (SIGINT or SIGTERM after both renames, in the "
          "folder's fsync delayed 2 s): "
          + ", ".join(f"{k}: {v}" for k, v in sorted(after.items())))
    return odd + leftovers.odd


#: Size of the file system the disk-full sweep fills [bytes], and its step.
_FULL_SIZE = 300 * 1024
_FULL_STEP = 4096


def _fill(path: Path, size: int) -> int:
    """Write ``size`` bytes to ``path`` (fewer when the disk fills); the bytes written."""
    written = 0
    with open(path, "wb", buffering=0) as f:
        while written < size:
            try:
                written += f.write(b"\0" * min(_FULL_STEP, size - written))
            except OSError:
                break
    return written


def _disk_full(work: Path) -> list[str]:
    mount = Path(tempfile.mkdtemp(prefix="smarttire-full-"))
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={_FULL_SIZE // 1024}k",
                           "tmpfs", str(mount)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        mount.rmdir()
        print(f"disk-full sweep: skipped (cannot mount a tmpfs: "
              f"{_first_line(done.stderr)}; it needs root)")
        return []
    odd: list[str] = []
    outcomes: Counter[str] = Counter()
    try:
        # what each command writes when there is room, from outside the small disk
        _run(["convert", "small.parquet", "ref-full.csv"], work)
        _run(["estimate", "est.parquet", "-m", "model.json", "-o", "ref-full.parquet"], work)
        _run(["estimate", "est.parquet", "-m", "model.json", "-o", "ref-full-table.csv"], work)
        commands = {
            "convert to CSV pair": (["convert", str(work / "small.parquet"), "out.csv"],
                                    {"out.csv": "ref-full.csv", "out.json": "ref-full.json"}),
            "estimate to Parquet": (["estimate", str(work / "est.parquet"), "-m",
                                     str(work / "model.json"), "-o", "t.parquet"],
                                    {"t.parquet": "ref-full.parquet"}),
            "estimate to CSV table": (["estimate", str(work / "est.parquet"), "-m",
                                       str(work / "model.json"), "-o", "t.csv"],
                                      {"t.csv": "ref-full-table.csv",
                                       "t.json": "ref-full-table.json"}),
        }
        news = {label: {name: (work / ref).read_bytes() for name, ref in files.items()}
                for label, (_, files) in commands.items()}
        olds = {"out.csv": (work / "old-small.csv").read_bytes(),
                "out.json": (work / "old-small.json").read_bytes(),
                "t.parquet": (work / "old-table.parquet").read_bytes(),
                "t.csv": (work / "old-table.csv").read_bytes(),
                "t.json": (work / "old-table.json").read_bytes()}
        levels = 0
        for label, (command, files) in commands.items():
            for fill in range(0, _FULL_SIZE + _FULL_STEP, _FULL_STEP):
                for child in mount.iterdir():
                    child.unlink()
                for name in files:
                    (mount / name).write_bytes(olds[name])
                filled = _fill(mount / "filler", fill)
                levels += 1
                proc = _call(command, mount)
                on_disk = {name: (mount / name).read_bytes() if (mount / name).exists()
                           else None for name in files}
                left = _hidden(mount)
                errors = [ln for ln in proc.stderr.splitlines() if "warning:" not in ln]
                if proc.returncode == 0 and on_disk == news[label] and not left:
                    outcome = "new"
                elif (proc.returncode == 1 and len(errors) == 1
                      and errors[0].startswith("smarttire: error: ")
                      and any(name in errors[0] for name in files)
                      and on_disk == {name: olds[name] for name in files} and not left):
                    outcome = "refused, old intact"
                else:
                    state = ("old" if on_disk == {n: olds[n] for n in files} else
                             "new" if on_disk == news[label] else "CHANGED")
                    outcome = (f"UNEXPECTED exit {proc.returncode}, output {state}"
                               + (", temp file left" if left else ""))
                    odd.append(f"disk-full {label}, {filled} bytes filled: {outcome}: "
                               f"{_first_line(proc.stderr)}")
                outcomes[f"{label}: {outcome}"] += 1
                if proc.returncode == 1:
                    outcomes[f"{label}: message like {_message_kind(errors)}"] += 1
    finally:
        subprocess.run(["umount", str(mount)], check=False)
        mount.rmdir()
    print(f"disk-full sweep ({levels} runs: a {_FULL_SIZE // 1024} KiB tmpfs filled by "
          f"{_FULL_STEP} bytes more at each level): "
          + ", ".join(f"{k}: {v}" for k, v in sorted(outcomes.items())))
    return odd


def _message_kind(errors: list[str]) -> str:
    """An error line with its numbers and temporary names dropped, to count kinds."""
    if not errors:
        return "(none)"
    return repr(re.sub(r"\d+", "N", errors[0].split(": ", 2)[-1])[:90])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--startup-trials", type=int, default=100)
    parser.add_argument("--tracer-trials", type=int, default=0)
    parser.add_argument("--disk-full", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    from smarttire.io import write
    from smarttire.pipeline import calibrate
    from smarttire.simulate import simulate_drive, write_campaign

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        write_campaign(work / "campaign", seed=0, design="small")
        calibrate([work / "campaign"]).save(work / "model.json")
        shutil.rmtree(work / "campaign", ignore_errors=True)
        write(simulate_drive("straight", seed=1, duration=20.0), work / "a.parquet")
        # the older pair: another recording (sample rate, duration, seed)
        write(simulate_drive("straight", seed=2, duration=5.0, sample_rate=5000.0),
              work / "old.csv")
        write(simulate_drive("straight", seed=3, duration=0.1), work / "small.parquet")
        write(simulate_drive("straight", seed=4, duration=1.0), work / "est.parquet")
        write(simulate_drive("straight", seed=5, duration=0.5), work / "est-old.parquet")
        write(simulate_drive("straight", seed=6, duration=0.05, sample_rate=5000.0),
              work / "old-small.csv")
        # the new pair, as an uninterrupted run writes it
        duration = _run(["convert", "a.parquet", "new.csv"], work)
        ref: dict[str, object] = {
            "duration": duration,
            "new": ((work / "new.csv").read_bytes(), (work / "new.json").read_bytes()),
            "old": ((work / "old.csv").read_bytes(), (work / "old.json").read_bytes()),
        }
        infos = {}
        for name in ("old", "new"):
            shutil.copy(work / f"{name}.csv", work / "out.csv")
            shutil.copy(work / f"{name}.json", work / "out.json")
            infos[name] = _call(["info", "out.csv"], work).stdout
        ref["infos"] = infos
        ref["table_time"] = _run(["estimate", "a.parquet", "-m", "model.json", "-o",
                                  "t.parquet"], work)
        ref["new_table"] = (work / "t.parquet").read_bytes()
        # older tables, written by smarttire (a file it did not write is refused)
        for name in ("old-table.parquet", "old-table.csv"):
            _run(["estimate", "est-old.parquet", "-m", "model.json", "-o", name], work)
        ref["old_table"] = (work / "old-table.parquet").read_bytes()
        odd: list[str] = []
        if args.trials:
            odd += _signal_trials(args, rng, work, ref)
        if args.startup_trials:
            odd += _startup_trials(args, rng, work, ref)
        if args.tracer_trials:
            odd += _tracer_trials(args, work, ref)
        if args.disk_full:
            odd += _disk_full(work)
        print(f"unexpected outcomes: {len(odd)}")
        for line in odd:
            print(f"  {line}")


if __name__ == "__main__":
    main()
