"""Interrupt trials: SIGINT or SIGKILL at a random moment of a write, N times.

Each trial runs ``smarttire convert a.parquet out.csv`` (a CSV and its
sidecar, the pair that must be replaced together) over an older ``out.csv``
and ``out.json``, interrupts it after a random delay within the command's own
duration, and checks that the pair on disk is either the old one, byte for
byte, or the new one, complete (byte for byte what an uninterrupted run
writes). It also runs ``smarttire estimate ... -o table.parquet`` the same
way every fourth trial. Hidden temporary files left by a SIGKILL are counted
and must be gone after the next write into the folder.

Then ``--startup-trials`` more trials send SIGINT within the program's
start-up and the command's first imports (a random delay up to three times
what ``smarttire --version`` takes: the interpreter, the entry point, click
and the command line), where before the entry
point installed its handling first an interrupt printed a KeyboardInterrupt
traceback. A SIGINT that arrives before the entry point's first line is
Python's (the interpreter's own start-up: killed by the signal, no output,
``exit-2``) and is counted apart. The first stderr line of any other outcome
than 0 or 130 without a traceback is printed.

Run: ``.venv/bin/python benchmarks/interrupt_trials.py [--trials 200]
[--startup-trials 100]`` (a measurement, not part of ``make test``: it takes
minutes).
"""

from __future__ import annotations

import argparse
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path


def _smarttire() -> str:
    return str(Path(sys.executable).with_name("smarttire"))


def _run(args: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run([_smarttire(), *args], cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - start


def _default_sigint() -> None:
    # Started in the background by a non-interactive shell, this script (and so each
    # child) would inherit SIGINT ignored, and every SIGINT trial would run to the end:
    # each child starts with the default disposition, as from a terminal.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _hidden(folder: Path) -> list[Path]:
    prefixes = (".smarttire-tmp-", ".smarttire-backup-")
    return [p for p in folder.iterdir() if p.name.startswith(prefixes)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--startup-trials", type=int, default=100)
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
        write(simulate_drive("straight", seed=1, duration=20.0), work / "a.parquet")
        write(simulate_drive("straight", seed=2, duration=5.0), work / "old.csv")
        # the new pair, as an uninterrupted run writes it
        duration = _run(["convert", "a.parquet", "new.csv"], work)
        new = ((work / "new.csv").read_bytes(), (work / "new.json").read_bytes())
        old = ((work / "old.csv").read_bytes(), (work / "old.json").read_bytes())
        table_time = _run(["estimate", "a.parquet", "-m", "model.json", "-o", "t.parquet"],
                          work)
        new_table = (work / "t.parquet").read_bytes()
        old_table = b"PAR1 an older table, not a Parquet file, that must survive"
        outcomes: Counter[str] = Counter()
        odd: list[str] = []
        for trial in range(args.trials):
            table = trial % 4 == 3
            sig = rng.choice([signal.SIGINT, signal.SIGKILL])
            if table:
                (work / "t.parquet").write_bytes(old_table)
                command = ["estimate", "a.parquet", "-m", "model.json", "-o", "t.parquet"]
                delay = rng.uniform(0.0, 1.2 * table_time)
            else:
                (work / "out.csv").write_bytes(old[0])
                (work / "out.json").write_bytes(old[1])
                command = ["convert", "a.parquet", "out.csv"]
                delay = rng.uniform(0.0, 1.2 * duration)
            proc = subprocess.Popen([_smarttire(), *command], cwd=work,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    preexec_fn=_default_sigint)
            time.sleep(delay)
            proc.send_signal(sig)
            _, err = proc.communicate()
            if table:
                now = (work / "t.parquet").read_bytes()
                state = "old" if now == old_table else "new" if now == new_table else "corrupt"
            else:
                pair = ((work / "out.csv").read_bytes(), (work / "out.json").read_bytes())
                state = "old" if pair == old else "new" if pair == new else "corrupt"
            if sig == signal.SIGINT and proc.returncode not in (0, 130):
                state += f"+exit{proc.returncode}"
            if b"Traceback" in err:
                state += "+traceback"
            if "+" in state:
                odd.append(f"{state}: {err.decode(errors='replace').strip().splitlines()[-1:]}")
            outcomes[state] += 1
            if _hidden(work):
                outcomes[f"a temp file left by the trial or one before ({sig.name})"] += 1
        # the next write removes the stale temporary files of the killed runs
        stale = len(_hidden(work))
        _run(["convert", "a.parquet", "out.csv"], work)
        shutil.rmtree(work / "campaign", ignore_errors=True)
        print(f"{args.trials} trials (SIGINT or SIGKILL at a random moment of convert to "
              f"CSV+sidecar, or estimate to Parquet): " + ", ".join(
                  f"{k}: {v}" for k, v in sorted(outcomes.items())))
        print(f"stale temporary files before the next write: {stale}, after it: "
              f"{len(_hidden(work))}")
        startup = min(_run(["--version"], work) for _ in range(5))
        early: Counter[str] = Counter()
        for _ in range(args.startup_trials):
            (work / "out.csv").write_bytes(old[0])
            (work / "out.json").write_bytes(old[1])
            proc = subprocess.Popen([_smarttire(), "convert", "a.parquet", "out.csv"], cwd=work,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    preexec_fn=_default_sigint)
            time.sleep(rng.uniform(0.0, 3.0 * startup))
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate()
            pair = ((work / "out.csv").read_bytes(), (work / "out.json").read_bytes())
            state = "old" if pair == old else "new" if pair == new else "corrupt"
            state += f"+exit{proc.returncode}" if proc.returncode not in (0, 130) else ""
            if b"init_import_site" in err:  # SIGINT while the interpreter imports site
                state += "+python-start-up"
            elif b"Traceback" in err:  # "in run": after the entry point's first line
                state += "+traceback" + ("-ours" if b", in run\n" in err else "-before-ours")
            if "+" in state and proc.returncode != -signal.SIGINT:
                odd.append(f"{state}: {err.decode(errors='replace').strip().splitlines()[-1:]}")
            early[state] += 1
        print(f"{args.startup_trials} trials (SIGINT within 3 x the start-up, {startup:.2f} s): "
              + ", ".join(f"{k}: {v}" for k, v in sorted(early.items()))
              + " (exit-2: killed by the signal's default action, before the interpreter's "
              "handler or after its end; python-start-up: a fatal error importing site)")
        for line in odd:
            print(f"  {line}")


if __name__ == "__main__":
    main()
