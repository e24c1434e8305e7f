"""Test hooks of the study runner: fault injection that the test suite switches on.

Nothing here acts unless its environment variable is set, which only tests do:

  AGGLODEM_STUDY_KILL_ONCE=PATH  (`KILL_ONCE_ENV`) the path of a marker file. A worker that runs a
      point while it is set, and the marker does not exist yet, creates the marker and kills its
      own process (SIGKILL) as soon as the point has written its first checkpoint; the marker
      makes it happen once. Used by the killed-worker test of tests/test_study.py;
      `study_execution._run_point` calls the hook at the start of every point.
"""

from __future__ import annotations

import os
import signal
import threading
import time as wallclock
from pathlib import Path

#: Environment variable for the killed-worker test: the path of a marker file. A worker that
#: runs a point while it is set (and the marker does not exist yet) creates the marker and
#: kills its own process as soon as the point has written its first checkpoint.
KILL_ONCE_ENV = "AGGLODEM_STUDY_KILL_ONCE"


def _kill_once_when_checkpointed(run_dir: Path):
    """Fault injection for tests (KILL_ONCE_ENV): kill this worker process mid-run, once."""
    marker = os.environ.get(KILL_ONCE_ENV)
    if not marker or Path(marker).exists():
        return

    def watch():
        while not (run_dir / "checkpoint.h5").exists():
            if (run_dir / "summary.json").exists():
                return
            wallclock.sleep(0.01)
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return
        os.write(fd, f"{run_dir.name} {os.getpid()}\n".encode())
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watch, daemon=True).start()
