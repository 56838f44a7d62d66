"""Fuzzed inputs through the command line (tools/fuzz_inputs.py): every case exits 0 or 2
with one message, never a traceback or a hang, and a render that succeeds is finite.

The cases run in a worker process that imports the CLI once and runs one case per
request, as `main(argv)` from inside the case's folder: a case that hangs or crashes the
interpreter costs its timeout, not the test session, and the worker is started again.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import resource
import select
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tools.fuzz_inputs import Case, generate_cases

REPO = Path(__file__).resolve().parents[2]
# A hang is a case past these. The slowest valid graph case (1024 passes) takes about
# 2 s, so 10 s leaves room for a loaded 2-core machine; a render at 32x32, its .hdr
# bake included, takes under 3 s.
GRAPH_TIMEOUT_S = 10.0
RENDER_TIMEOUT_S = 20.0
STARTUP_TIMEOUT_S = 60.0
# A hostile input that makes the loader allocate without bound must fail, not take the
# machine down: the graph worker's address space is capped (Vulkan drivers reserve far
# more address space than they use, so the render worker is not). One BLAS thread keeps
# the worker's own reservations small on machines with many cores.
GRAPH_MEMORY_LIMIT = 4 << 30
GRAPH_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MALLOC_ARENA_MAX": "2"}


@dataclass
class Outcome:
    code: int | None  # None: the case ran past its timeout
    stdout: str = ""
    stderr: str = ""
    native: str = ""  # what C code wrote to the process's stdout and stderr
    validation: tuple[str, ...] = ()
    seconds: float = 0.0


# -- the worker process ------------------------------------------------------------------


class _CurrentStderr(logging.Handler):
    """Logs to whatever sys.stderr is at the time, so each case's capture sees its log."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
        except Exception:
            self.handleError(record)


def serve(gpu: bool) -> None:
    """The worker's loop: a JSON request per line on stdin, a JSON outcome per line on the
    original stdout. Only the render worker opens Vulkan, once, with validation."""
    replies = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # what escapes a case's capture goes to the log, not into the replies
    if not gpu:
        resource.setrlimit(resource.RLIMIT_AS, (GRAPH_MEMORY_LIMIT, GRAPH_MEMORY_LIMIT))
    root = logging.getLogger()
    handler = _CurrentStderr()
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))  # main()'s
    root.addHandler(handler)
    root.setLevel(logging.WARNING)  # main()'s basicConfig leaves a configured root alone
    from himalaya.app.cli import main

    ctx = None
    if gpu:
        from himalaya.app import headless
        from himalaya.rhi.context import Context

        ctx = Context.create(validation=True, sync_validation=True)
        headless.open_context = lambda: contextlib.nullcontext(ctx)  # type: ignore[assignment]
    replies.write("ready\n")
    for line in sys.stdin:
        request = json.loads(line)
        outcome = _run_one(main, Path(request["dir"]), request["argv"])
        if ctx is not None:
            outcome["validation"] = list(ctx.validation.messages)
            ctx.validation.clear()
        replies.write(json.dumps(outcome) + "\n")


def _run_one(main: Any, folder: Path, argv: list[str]) -> dict[str, Any]:
    os.chdir(folder)
    start = time.perf_counter()
    with tempfile.TemporaryFile() as native:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        os.dup2(native.fileno(), 1)
        os.dup2(native.fileno(), 2)
        sys.stdout, sys.stderr = io.StringIO(), io.StringIO()
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:  # what the interpreter would print on its way out
            traceback.print_exc()
            code = 1
        finally:
            out, err = sys.stdout.getvalue(), sys.stderr.getvalue()  # type: ignore[attr-defined]
            sys.stdout, sys.stderr = sys.__stdout__, sys.__stderr__
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        native.seek(0)
        text = native.read().decode(errors="replace")
    return {"code": code, "stdout": out, "stderr": err, "native": text,
            "seconds": time.perf_counter() - start}


class Worker:
    def __init__(self, gpu: bool, log: Path) -> None:
        self.gpu = gpu
        self.log = log
        self.proc: subprocess.Popen[bytes] | None = None
        self.pending = b""

    def _start(self) -> subprocess.Popen[bytes]:
        boot = (f"import sys; sys.path.insert(0, {str(REPO)!r}); "
                f"from tests.cli.test_fuzz_inputs import serve; serve({self.gpu})")
        with self.log.open("ab") as log:
            proc = subprocess.Popen([sys.executable, "-c", boot], stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, stderr=log, cwd=REPO,
                                    env=os.environ if self.gpu else {**os.environ, **GRAPH_ENV})
        self.proc, self.pending = proc, b""
        if self._line(STARTUP_TIMEOUT_S) != "ready":
            self.stop()
            pytest.fail(f"the fuzz worker did not start; its log:\n{self.log.read_text()}")
        return proc

    def _line(self, timeout: float) -> str | None:
        assert self.proc is not None and self.proc.stdout is not None
        deadline = time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self.pending:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                return None
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                return None  # the worker died
            self.pending += chunk
        line, _, self.pending = self.pending.partition(b"\n")
        return line.decode()

    def run(self, folder: Path, argv: tuple[str, ...], timeout: float) -> Outcome:
        proc = self.proc if self.proc is not None and self.proc.poll() is None else self._start()
        assert proc.stdin is not None
        proc.stdin.write((json.dumps({"dir": str(folder), "argv": list(argv)}) + "\n").encode())
        proc.stdin.flush()
        line = self._line(timeout)
        if line is None:
            died = proc.poll() is not None
            self.stop()
            return Outcome(code=-1 if died else None, stderr=self.log.read_text()[-4000:])
        raw = json.loads(line)
        return Outcome(raw["code"], raw["stdout"], raw["stderr"], raw["native"],
                       tuple(raw.get("validation", ())), raw["seconds"])

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


# -- checks ------------------------------------------------------------------------------


def _describe(case: Case, argv: tuple[str, ...], outcome: Outcome) -> str:
    return (f"{case.name} ({case.kind}{': ' + case.detail if case.detail else ''})\n"
            f"  himalaya {' '.join(argv)}\n  exit {outcome.code} after {outcome.seconds:.2f} s\n"
            f"  stderr: {outcome.stderr.strip()[-1500:]}\n  native: {outcome.native[-500:]}")


def check(case: Case, folder: Path, argv: tuple[str, ...], outcome: Outcome) -> list[str]:
    """What is wrong with one run, empty when nothing is."""
    if outcome.code is None:
        return [f"hung (past its timeout):\n{_describe(case, argv, outcome)}"]
    problems = []
    if "Traceback" in outcome.stderr or "Traceback" in outcome.native:
        problems.append("a traceback")
    if outcome.code not in (0, 2):
        problems.append(f"exit {outcome.code}, not 0 or 2")
    if case.expect == "error" and argv == case.argv and outcome.code == 0:
        problems.append("invalid input accepted (exit 0)")
    if outcome.code == 2:
        message = outcome.stderr.strip()
        if "error:" not in message:
            problems.append("exit 2 without an error message")
        if case.mentions and case.mentions not in message:
            problems.append(f"the message does not name {case.mentions}")
    if outcome.validation:
        problems.append(f"{len(outcome.validation)} validation message(s): "
                        f"{outcome.validation[0][:300]}")
    if outcome.code == 0 and argv[0] == "render":
        problems += _check_image(folder, argv)
    return [f"{', '.join(problems)}:\n{_describe(case, argv, outcome)}"] if problems else []


def _check_image(folder: Path, argv: tuple[str, ...]) -> list[str]:
    from himalaya.app.image_io import read_exr

    output = folder / argv[argv.index("--output") + 1]
    if output.suffix != ".exr":
        return []
    if not output.is_file():
        return [f"exit 0 but no {output.name}"]
    image = read_exr(output)
    if not np.isfinite(image).all():
        return [f"{output.name} holds {int((~np.isfinite(image)).sum())} non-finite values"]
    return []


# -- the tests ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cases(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[Case, Path]]:
    root = tmp_path_factory.mktemp("fuzz")
    return [(case, case.write(root / case.name)) for case in generate_cases()]


@contextlib.contextmanager
def worker(gpu: bool, log: Path) -> Iterator[Worker]:
    w = Worker(gpu, log)
    try:
        yield w
    finally:
        w.stop()


def run_all(runs: list[tuple[Case, Path, tuple[str, ...]]], gpu: bool, timeout: float,
            log: Path) -> list[str]:
    problems: list[str] = []
    with worker(gpu, log) as w:
        for case, folder, argv in runs:
            problems += check(case, folder, argv, w.run(folder, argv, timeout))
    return problems


def test_every_case_exits_0_or_2_with_one_message(cases, tmp_path):
    runs = [(c, f, c.argv) for c, f in cases if c.command != "render"]
    assert len(runs) > 200
    problems = run_all(runs, gpu=False, timeout=GRAPH_TIMEOUT_S, log=tmp_path / "worker.log")
    assert not problems, f"{len(problems)} of {len(runs)} cases failed:\n\n" + "\n\n".join(
        problems)


@pytest.mark.gpu
def test_render_cases_and_a_sample_render_at_32x32(cases, tmp_path):
    runs = [(c, f, c.argv) for c, f in cases if c.command == "render"]
    runs += [(c, f, c.render_argv) for c, f in cases if c.render_argv is not None]
    assert sum(c.render_argv is not None for c, _ in cases) >= 8
    problems = run_all(runs, gpu=True, timeout=RENDER_TIMEOUT_S, log=tmp_path / "worker.log")
    assert not problems, f"{len(problems)} of {len(runs)} renders failed:\n\n" + "\n\n".join(
        problems)


def test_the_generator_is_deterministic_and_covers_the_issue():
    from tools.fuzz_inputs import TARGETED_CLASSES

    first, second = generate_cases(seed=3, count=20), generate_cases(seed=3, count=20)
    assert [c.manifest() for c in first] == [c.manifest() for c in second]
    assert [c.files for c in first] == [c.files for c in second]
    assert {c.kind for c in first} >= set(TARGETED_CLASSES)
    assert [c.manifest() for c in generate_cases(seed=4, count=20)] != [
        c.manifest() for c in first]
