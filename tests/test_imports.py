"""Start-up: the estimation path imports no heavy optional library.

``scipy.signal`` alone takes about a second to import, matplotlib and
scikit-learn similar; a command that estimates loads and slip angles needs none
of them (they serve the report's figures and the learned Table 1 methods,
which import them when used). Each check runs in a fresh interpreter, since
this test session has long imported them all, and looks at which modules got
imported, never at how long that took.
"""

from __future__ import annotations

import json
import subprocess
import sys

#: Modules the estimation path must not import.
HEAVY = ("scipy.signal", "matplotlib", "sklearn")


def _heavy_modules_after(statement: str, heavy: tuple[str, ...] = HEAVY) -> list[str]:
    """The modules of ``heavy`` in ``sys.modules`` after ``statement``, fresh."""
    code = (
        "import json, sys\n"
        f"{statement}\n"
        f"print(json.dumps([m for m in {list(heavy)!r} if m in sys.modules]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    return list(json.loads(done.stdout.strip().splitlines()[-1]))


def test_the_processing_core_imports_no_heavy_library():
    imported = _heavy_modules_after(
        "import smarttire.signal, smarttire.revolutions, smarttire.recording, smarttire.io"
    )
    assert imported == []


def test_features_import_no_heavy_library():
    assert _heavy_modules_after("import smarttire.features") == []


def test_the_pipeline_imports_no_heavy_library():
    assert _heavy_modules_after("import smarttire.pipeline") == []


def test_the_pipeline_does_not_import_pandas():
    # pandas takes about a quarter of a second: the estimate path's table is columns
    assert _heavy_modules_after("import smarttire.pipeline", ("pandas",)) == []


def test_estimate_to_parquet_never_imports_pandas(tmp_path, small_model_file):
    """The whole ``smarttire estimate FILE -o TABLE.parquet`` process, read to write."""
    import smarttire
    from smarttire.simulate import simulate_drive

    drive = smarttire.write(simulate_drive("straight", seed=1, duration=2.0),
                            tmp_path / "drive.parquet")
    out = tmp_path / "table.parquet"
    imported = _heavy_modules_after(
        "import sys, runpy\n"
        f"sys.argv = ['smarttire', 'estimate', {str(drive)!r}, '-m', "
        f"{str(small_model_file)!r}, '-o', {str(out)!r}]\n"
        "try:\n"
        "    runpy.run_module('smarttire', run_name='__main__')\n"
        "except SystemExit as exc:\n"
        "    assert not exc.code, exc.code",
        ("pandas", *HEAVY))
    assert imported == []
    from smarttire.io.tables import read_table

    assert len(read_table(out)) > 10
