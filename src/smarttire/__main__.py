"""The ``smarttire`` program (``smarttire ...`` or ``python -m smarttire ...``).

Its first line installs the SIGINT handling (:mod:`smarttire.interrupt`), so
that an interrupt at any moment after it exits with status 130 and no
traceback, while click, numpy and the rest are still being imported too; then
it runs the command line (:mod:`smarttire.cli`).
"""

from __future__ import annotations


def run() -> None:
    """Run the command line with SIGINT handled from the start (the entry point)."""
    import _signal  # both are loaded by the interpreter already: imported at no cost
    import os

    if _signal.getsignal(_signal.SIGINT) != _signal.SIG_IGN:  # until the handler is in
        _signal.signal(_signal.SIGINT, lambda signum, frame: os._exit(130))
    from smarttire import interrupt

    interrupt.install()
    from smarttire.cli import main

    main()


if __name__ == "__main__":
    run()
