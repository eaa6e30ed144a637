"""SIGINT (Ctrl-C) for the ``smarttire`` program: exit status 130, never a traceback.

The entry point (:mod:`smarttire.__main__`) calls :func:`install` before it
imports anything else of ours. From then on a SIGINT ends the process at once
with status 130 and nothing on stderr (while the interpreter imports numpy and
click, say: nothing has been written yet, so there is nothing to clean up),
except while a command runs (:class:`command_running`, entered by the command
line's group): there it is a :class:`KeyboardInterrupt`, so that a write in
progress removes its temporary file, and the group prints ``smarttire:
interrupted`` and exits with status 130.

A SIGINT before the entry point's first statement (which sets SIGINT to
exit 130 with what the interpreter has loaded already, before this module
is imported) is Python's: during the interpreter's own start-up (killed by
the signal, no output; or, while it imports ``site``, "Fatal Python error"
and status 1) or while it imports the package's ``__init__`` and
``__main__`` (a ``KeyboardInterrupt`` traceback). Neither can be helped
from here.

SIGTERM (``kill``, a service manager stopping the program) is handled the
same way, with exit status 143: while a command runs it is a
:class:`Terminated` (a :class:`KeyboardInterrupt`), so that a write in
progress removes its temporary files before the program ends.

A library caller, or a test, that never calls :func:`install` keeps its own
SIGINT and SIGTERM handling: :class:`command_running` changes nothing then.
"""

from __future__ import annotations

# ``_signal`` rather than ``signal``: the latter imports enum, which the
# interpreter has not imported yet at this point (3 ms of start-up unguarded).
import _signal
import os

__all__ = ["EXIT_INTERRUPTED", "EXIT_TERMINATED", "Terminated", "command_running", "install"]

#: Exit status after an interrupt (SIGINT): 128 + its number, as shells report it.
EXIT_INTERRUPTED = 130
#: Exit status after SIGTERM: 128 + its number.
EXIT_TERMINATED = 128 + int(_signal.SIGTERM)

_running = 0


class Terminated(KeyboardInterrupt):
    """SIGTERM while a command runs: unwinds as an interrupt (temporary files removed)."""

    #: The program's exit status.
    status = EXIT_TERMINATED


def _on_sigint(signum: int, frame: object) -> None:
    if _running:
        raise KeyboardInterrupt
    os._exit(EXIT_INTERRUPTED)


#: The process that installed the handlers (a forked worker inherits them).
_installer: int | None = None
_terminating = False


def _on_sigterm(signum: int, frame: object) -> None:
    # Once, and in the process that installed it: a second SIGTERM (a cleanup
    # that takes too long) or one sent to a forked worker ends it at once.
    global _terminating
    if _running and not _terminating and os.getpid() == _installer:
        _terminating = True
        raise Terminated
    os._exit(EXIT_TERMINATED)


def install() -> bool:
    """Handle SIGINT and SIGTERM from now on as the module says; False (nothing
    done for SIGINT) when SIGINT is ignored, as in a job started in the
    background by a shell. An ignored SIGTERM stays ignored."""
    global _installer
    _installer = os.getpid()
    if _signal.getsignal(_signal.SIGTERM) != _signal.SIG_IGN:
        _signal.signal(_signal.SIGTERM, _on_sigterm)
    if _signal.getsignal(_signal.SIGINT) == _signal.SIG_IGN:
        return False
    _signal.signal(_signal.SIGINT, _on_sigint)
    return True


class command_running:
    """While inside, a SIGINT is a :class:`KeyboardInterrupt` (after :func:`install`)."""

    def __enter__(self) -> None:
        global _running
        _running += 1

    def __exit__(self, *exc: object) -> None:
        global _running
        _running -= 1
