"""The embedded worker of ``synergy serve``, kept alive: when it exits, serve says why and
starts another after a pause that grows with each quick death; after too many quick
deaths in a row it gives up and stops the whole service, since an API whose jobs nobody
runs only looks healthy."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence

from synergy_store.settings import Settings

# Pauses before restarting after the 1st, 2nd, ... quick death in a row (the last repeats).
RESTART_DELAYS_S = (0.5, 1.0, 2.0, 4.0, 8.0)
# A worker that lived shorter than this died of something a restart may not cure.
QUICK_DEATH_S = 30.0
MAX_QUICK_DEATHS = 5
STOP_GRACE_S = 30.0


def exit_reason(returncode: int) -> str:
    if returncode < 0:
        try:
            return f"was killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"was killed by signal {-returncode}"
    return f"exited with status {returncode}"


def say(line: str) -> None:
    print(f"synergy serve: {line}", file=sys.stderr, flush=True)


class EmbeddedWorker:
    """Starts ``cmd`` and watches it from a thread. ``on_give_up`` is called (from that
    thread) with the readable reason once restarting is pointless."""

    def __init__(self, cmd: Sequence[str], settings: Settings, on_give_up: Callable[[str], None], preexec: Callable[[], None] | None = None):
        self.cmd, self.settings, self.on_give_up, self.preexec = list(cmd), settings, on_give_up, preexec
        self.child: subprocess.Popen[bytes] | None = None
        self.gave_up: str | None = None
        self.restarts = 0
        self._stopping = threading.Event()
        self._lock = threading.Lock()
        self._watcher = threading.Thread(target=self._watch, name="synergy-embedded-worker", daemon=True)

    @property
    def pid(self) -> int | None:
        return self.child.pid if self.child is not None else None

    def start(self) -> int:
        self._spawn()
        self._watcher.start()
        assert self.child is not None
        return self.child.pid

    def _spawn(self) -> None:
        with self._lock:
            if not self._stopping.is_set():
                self.child = subprocess.Popen(self.cmd, preexec_fn=self.preexec)

    def _watch(self) -> None:
        quick = 0
        while True:
            child = self.child
            assert child is not None
            began = time.monotonic()
            code = child.wait()
            if self._stopping.is_set():
                return
            lived = time.monotonic() - began
            self._forget(child.pid)
            quick = quick + 1 if lived < QUICK_DEATH_S else 1
            why = f"the embedded worker (pid {child.pid}) {exit_reason(code)} after {lived:.1f} s"
            if quick >= MAX_QUICK_DEATHS:
                self.gave_up = (
                    f"{why}: it died {quick} times in a row, each within {QUICK_DEATH_S:.0f} s of starting, so serve stops rather "
                    "than accept jobs nobody runs; its own log lines above say why (`synergy worker` alone shows the same)"
                )
                say(self.gave_up)
                self.on_give_up(self.gave_up)
                return
            pause = RESTART_DELAYS_S[min(quick, len(RESTART_DELAYS_S)) - 1]
            say(f"{why}; starting another in {pause:g} s")
            if self._stopping.wait(pause):
                return
            self._spawn()
            self.restarts += 1
            if self.child is not None and not self._stopping.is_set():
                print(f"worker: embedded, pid {self.child.pid} (restart {self.restarts})", flush=True)

    def _forget(self, pid: int) -> None:
        """The dead worker's row goes now, not two heartbeats later: readiness turns 503 at
        once and comes back as its successor writes its own."""
        from synergy_store import workers
        from synergy_store.db import session_scope

        try:
            with session_scope(self.settings.database_url) as s:
                workers.forget_process(s, socket.gethostname(), pid)
        except Exception as e:  # the row then ages out by itself
            say(f"could not remove the dead worker's row: {type(e).__name__}")

    def stop(self) -> None:
        """SIGTERM (warm shutdown: a running task goes back on the queue), then SIGKILL."""
        with self._lock:
            self._stopping.set()
            child = self.child
        if child is None or child.poll() is not None:
            return
        child.send_signal(signal.SIGTERM)
        try:
            child.wait(timeout=STOP_GRACE_S)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
