"""A user's body checked in a child process, so a hostile or broken MJCF costs a bounded
child and never the process that asked.

``inspect_declaration(decl)`` runs ``python -m synergy_core.bodies.sandbox`` with the
declaration's JSON on stdin; the child caps its own address space (``RLIMIT_AS``) and CPU
time (``RLIMIT_CPU``) before it reads a byte of it, works in an empty folder with a bare
environment, compiles the model (``declared_body``) and writes ``describe()`` (or the
refusal) as JSON on stdout. The parent compiles nothing: it kills the child past the wall
clock limit and turns every way the child can end into the body's description or a
``BodyError`` that says what went wrong (MuJoCo's own message for a model it refuses).

The declaration's own checks (``declared``: no file, no DTD, what ``<replicate>`` would
make counted before MuJoCo compiles it) run in the child too; the parent only looks at
the text as a string first (``check_plain_text``), so a text that is not XML at all costs
no child.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from ..params import BodyDeclaration
from .body import BodyError
from .declared import check_plain_text, declared_body

TIMEOUT_S = 20.0
MEMORY_MB = 1024
# The variables the child keeps: enough to find the interpreter and the package, and one
# thread per numerical library (their pools would each reserve address space).
_KEPT_ENV = ("PATH", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "LANG", "LC_ALL", "LC_CTYPE", "SYSTEMROOT")
_ONE_THREAD = {v: "1" for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")}
# Messages of an allocation that failed under RLIMIT_AS (MuJoCo's own, and the bindings'
# text for a C++ exception they do not map).
_OUT_OF_MEMORY = ("could not allocate memory", "caught an unknown exception", "bad_alloc", "cannot allocate memory")
_CRASHES = (-signal.SIGSEGV, -signal.SIGABRT, -signal.SIGBUS)


class CheckerError(RuntimeError):
    """The checker itself failed (it could not start, or died of something that is not the
    body's fault): the service's trouble, not the upload's."""


def _child_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k in _KEPT_ENV} | _ONE_THREAD
    # The child imports this very copy of the package, however this process found it.
    here = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([here, *filter(None, env.get("PYTHONPATH", "").split(os.pathsep))])
    return env


def inspect_declaration(decl: BodyDeclaration, timeout_s: float = TIMEOUT_S, memory_mb: int = MEMORY_MB) -> dict[str, Any]:
    """``declared_body(decl).describe()``, computed in a child process with at most
    ``memory_mb`` of address space and ``timeout_s`` of wall-clock (and CPU) time.
    Raises ``BodyError`` naming the problem, the time limit or the memory limit, and
    ``CheckerError`` when the checker itself fails."""
    check_plain_text(decl.mjcf)  # most broken uploads end here, without a child's start-up (~0.3 s)
    env = _child_env()
    cpu_s = max(1, int(timeout_s + 0.999))
    with tempfile.TemporaryDirectory(prefix="synergy-body-") as empty:
        env["HOME"] = env["TMPDIR"] = empty
        try:
            done = subprocess.run(
                [sys.executable, "-m", __name__, str(memory_mb), str(cpu_s)],
                input=decl.model_dump_json().encode(),
                capture_output=True,
                timeout=timeout_s,
                cwd=empty,
                env=env,
            )
        except subprocess.TimeoutExpired:  # run() has killed the child
            raise BodyError(f"mjcf: checking the body took longer than {timeout_s:g} s") from None
    return _outcome(done.returncode, done.stdout, done.stderr, timeout_s, memory_mb)


def _outcome(code: int, out: bytes, err: bytes, timeout_s: float, memory_mb: int) -> dict[str, Any]:
    try:
        answer = json.loads(out)
    except ValueError:
        answer = None
    if code == 0 and isinstance(answer, dict):
        if "body" in answer and isinstance(answer["body"], dict):
            described: dict[str, Any] = answer["body"]
            return described
        error = str(answer.get("error") or "")
        if answer.get("refused") == "memory":
            said = error.removeprefix("mjcf: ")
            raise BodyError(f"mjcf: checking the body ran out of memory (limit {memory_mb} MB)" + (f": {said}" if said else ""))
        raise BodyError(error or "mjcf: the body was refused")
    if code in (-signal.SIGXCPU, -signal.SIGKILL):
        raise BodyError(f"mjcf: checking the body took longer than {timeout_s:g} s")
    text = err.decode(errors="replace").lower()
    if any(m in text for m in (*_OUT_OF_MEMORY, "memoryerror")):
        raise BodyError(f"mjcf: checking the body ran out of memory (limit {memory_mb} MB)")
    if code in _CRASHES:
        raise BodyError(f"mjcf: checking the body crashed ({signal.Signals(-code).name}, with a memory limit of {memory_mb} MB)")
    raise CheckerError(f"the body checker exited with status {code}: {err.decode(errors='replace')[-2000:]}")


# --- the child ------------------------------------------------------------------------------


def _limit(memory_mb: int, cpu_s: int) -> None:
    import resource

    memory = memory_mb * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))  # SIGXCPU, then SIGKILL
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _describe(raw: bytes) -> dict[str, Any]:
    return declared_body(BodyDeclaration.model_validate_json(raw)).describe()


def main(argv: list[str]) -> int:
    memory_mb, cpu_s = int(argv[0]), int(argv[1])
    _limit(memory_mb, cpu_s)
    answer: dict[str, Any]
    try:
        answer = {"body": _describe(sys.stdin.buffer.read())}
    except MemoryError:
        answer = {"refused": "memory", "error": ""}
    except Exception as e:  # a BodyError names the problem; anything else is named by its type
        said = str(e) if isinstance(e, BodyError) else f"{type(e).__name__}: {e}"
        if any(m in said.lower() for m in _OUT_OF_MEMORY):
            answer = {"refused": "memory", "error": said}
        else:
            answer = {"refused": "body", "error": said if isinstance(e, BodyError) else f"mjcf: the body could not be checked: {said}"}
    sys.stdout.write(json.dumps(answer))
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
