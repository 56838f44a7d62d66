"""Jobs: work that is not a frame. A job renders its pipeline for N iterations, each with
its index in the GlobalUBO (``iteration``: a tile, a probe, a face, a sample), and hands
images to *sinks* once the iteration that made them has finished on the GPU, without
ever waiting for it before the next submission. Persistent images the job makes are
marked made when it is done, not after its first frame.

``Executor.run(job)`` runs one to the end with a progress bar; ``Executor.start(job)``
gives a ``JobRun`` to step from a loop of one's own (a viewer, one iteration a frame).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from himalaya.graph.executor.executor import Executor
    from himalaya.graph.executor.readback import FrameReadback

SinkWrite = Callable[[int, dict[str, np.ndarray]], None]


@dataclass(frozen=True)
class Sink:
    """Receives ``resources`` (images, by name) as iteration ``i`` left them: ``write(i,
    images)``, on the thread that steps the job, after that iteration's fence. ``every``:
    after every that many iterations and after the last; 0: after the last only."""

    resources: tuple[str, ...]
    write: SinkWrite
    every: int = 0

    def wants(self, iteration: int, iterations: int) -> bool:
        last = iteration == iterations - 1
        return last or (self.every > 0 and (iteration + 1) % self.every == 0)


@dataclass(frozen=True)
class Job:
    iterations: int
    sinks: Sequence[Sink] = ()
    name: str = "job"

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise ValueError(f"a job needs at least one iteration, not {self.iterations}")


@dataclass
class JobRun:
    """One job on one executor: ``step`` submits the next iteration and writes whatever
    sinks have become ready; ``finish`` waits for the rest."""

    executor: Executor
    job: Job
    submitted: int = 0
    written: int = 0  # sink deliveries made
    _pending: list[tuple[int, Sink, FrameReadback]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.executor._in_job = True

    @property
    def deliveries(self) -> int:
        """How many sink deliveries the whole job makes."""
        n = self.job.iterations
        return sum(1 for s in self.job.sinks for i in range(n) if s.wants(i, n))

    def progress(self) -> float:
        """The share of iterations submitted, in [0, 1]."""
        return self.submitted / self.job.iterations

    def done(self) -> bool:
        return self.submitted == self.job.iterations and not self._pending

    def step(self) -> bool:
        """Submit the next iteration (if any) and deliver finished sinks; False once
        everything is submitted."""
        ex = self.executor
        if self.submitted < self.job.iterations:
            i = self.submitted
            ex.frame_data["iteration"] = i
            ex.render_frame()
            for sink in self.job.sinks:
                if sink.wants(i, self.job.iterations):
                    self._pending.append((i, sink, ex.read_later(sink.resources)))
            self.submitted += 1
        self._deliver(block=False)
        return self.submitted < self.job.iterations

    def finish(self) -> None:
        """Submit what is left, wait for the last sinks, and mark the persistent images
        the job made as made."""
        while self.step():
            pass
        self._deliver(block=True)
        ex = self.executor
        ex._in_job = False
        ex.frame_data["iteration"] = 0
        ex.finish_persistent()

    def cancel(self) -> None:
        """Stop here: nothing more is delivered and no persistent image counts as made."""
        for _, _, readback in self._pending:
            readback.discard()
        self._pending.clear()
        self.executor._in_job = False
        self.executor.frame_data["iteration"] = 0

    def _deliver(self, *, block: bool) -> None:
        keep = []
        for i, sink, readback in self._pending:
            if block:
                readback.wait()
            if readback.ready():
                sink.write(i, readback.result())
                self.written += 1
            else:
                keep.append((i, sink, readback))
        self._pending = keep


def run_to_end(run: JobRun, *, progress: bool) -> JobRun:
    """Step ``run`` to its end and finish it, with a tqdm bar unless ``progress`` is off;
    on any failure (a sink's included) the rest is cancelled."""
    from tqdm import tqdm

    n = run.job.iterations
    with tqdm(total=n, desc=run.job.name, unit="it", disable=not progress, leave=False) as bar:
        try:
            while run.step():
                bar.update(1)
            bar.update(n - bar.n)
            run.finish()
        except BaseException:
            run.cancel()
            raise
    return run
