"""The viewer's side of the path tracer: its accumulation as a job, its sample count,
its rejected samples, and OIDN denoising, none of which makes the render loop wait.

Each accumulation (one ``Executor.accumulation_epoch``) is a JobRun of target_samples
iterations, open-ended at 0, whose iterations are the viewer's frames (``render_frame``):
it measures the rate and the time left, and ends the accumulation at its target, after
which the viewer renders plain frames (the path tracer keeps the image as it is).

The accumulation is read back with ``Executor.read_later``: copies made on the GPU right
after a frame, picked up by a later frame once they are done. The denoiser's worker
reads them in place, in the mapped readback memory, and that memory is freed once it is
done with them. OIDN and the tonemapping of its result run on that worker, and the
denoised image is uploaded inside the next overlay frame (an ImGui user texture). What
remains on the render thread is the rejected-sample sum.
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from himalaya.graph.executor.jobs import JobRun

log = logging.getLogger("himalaya.viewer")


@dataclass(frozen=True)
class Accumulation:
    """Which accumulation an image belongs to: the executor's history epoch, a new value
    at every history reset and every rebuild, unique in the process (so a new executor
    never repeats one), and its sample count then."""

    epoch: int
    samples: int

    def same_as(self, other: Accumulation) -> bool:
        return self.epoch == other.epoch


@dataclass
class _Reading:
    """A readback in flight: the radiance (and, to denoise, the albedo and normal)."""

    readback: Any  # a FrameReadback
    tag: Accumulation
    images: dict[str, str]  # slot -> graph image
    display: Any = None  # the tonemapping of the denoised image, when denoising


class PathTracingMonitor:
    def __init__(self, renderer: Any, *, check_every: int = 64) -> None:
        self.renderer = renderer
        self.check_every = check_every
        self.auto_every = 0  # denoise every that many samples; 0: only when asked
        self.show_denoised = True
        self.rejected = 0
        self.clamp = 0.0
        self._denoiser: Any = None
        self._texture: Any = None  # the overlay's UserTexture showing the denoised frame
        self._shown: Accumulation | None = None  # what the texture holds
        self._checked: Accumulation | None = None
        self._submitted: Accumulation | None = None  # the last accumulation sent to OIDN
        self._reading: _Reading | None = None
        self._asked = False  # "denoise now" waits for the readback in flight
        # readbacks the denoiser has finished reading (appended on its worker thread),
        # freed here on the render thread
        self._finished: deque[Any] = deque()
        self.error: str | None = None
        self.run: JobRun | None = None  # the job of the accumulation ``render_frame`` adds to
        self._run_epoch: int | None = None  # the accumulation ``run`` was decided for

    # -- state ------------------------------------------------------------------------------

    @property
    def active(self) -> bool:
        return self.renderer.path_tracer() is not None

    @property
    def samples(self) -> int:
        """Samples per pixel in the accumulation (it stops at the pass's target_samples)."""
        if not self.active:
            return 0
        target, n = self.target, int(self.renderer.executor.accumulated_frames)
        return min(n, target) if target else n

    @property
    def target(self) -> int:
        """The pass's target_samples (0: none)."""
        return int(self._param("target_samples", 0))

    @property
    def rejected_at(self) -> int:
        """The sample count ``rejected`` was counted at (0: not yet)."""
        return self._checked.samples if self._checked is not None else 0

    @property
    def reading(self) -> bool:
        """A readback of the accumulation is in flight."""
        return self._reading is not None

    def _param(self, name: str, default: Any) -> Any:
        pt = self.renderer.path_tracer()
        if pt is None:
            return default
        return self.renderer.executor.params_of(pt.name).get(name, default)

    def current(self) -> Accumulation:
        return Accumulation(self.renderer.executor.accumulation_epoch, self.samples)

    def denoised_texture(self) -> int | None:
        """The bindless index of the denoised image of the current accumulation, or None
        (none yet, or the view changed since)."""
        if self._texture is None or self._shown is None or not self.show_denoised:
            return None
        if not self._shown.same_as(self.current()):
            return None
        return int(self._texture.index)

    @property
    def denoised_samples(self) -> int:
        return self._shown.samples if self._shown is not None else 0

    @property
    def rate(self) -> float | None:
        """Samples per second of the current accumulation (None: not measured yet)."""
        run = self._current_run()
        return run.rate() if run is not None else None

    @property
    def eta(self) -> float | None:
        """Seconds until the target is reached (None: no target, or no rate yet)."""
        run = self._current_run()
        return run.eta() if run is not None else None

    @property
    def complete(self) -> bool:
        """The current accumulation's job has taken its last sample (its target)."""
        run = self._current_run()
        return run is not None and run.done()

    # -- per frame --------------------------------------------------------------------------

    def render_frame(self, target: Any = None) -> None:
        """The viewer's frame (``target``: its PresentTarget): the next iteration of the
        current accumulation's job, or a plain frame where there is none (the plan does
        not path trace) or it is done."""
        run = self._accumulation()
        if run is None or run.done():
            self.renderer.executor.render_frame(target)
            return
        run.step(target)
        if run.done():
            run.finish()  # no sinks, no persistent images (see _accumulation): no waiting

    def update(self) -> None:
        """After a frame: pick up a finished readback, start a due one (a rejected-sample
        count now and then and at the job's end, a denoise when asked or due), pick up a
        denoised image."""
        if not self.active:
            self._drop_reading()
            self._free_finished()
            return
        now = self.current()
        self._collect_reading(now)
        if self._reading is None and now.samples:
            auto = self._auto_due(now)
            if self._asked or auto or self._check_due(now):
                self._start(now, denoise=self._asked or auto)
        self._collect_denoised()

    def _check_due(self, now: Accumulation) -> bool:
        """A rejected-sample count: the first of this accumulation, ``check_every``
        samples after the last, and of its last sample once its job is done."""
        last = self._checked
        if last is None or not last.same_as(now) or now.samples < last.samples:
            return True
        if self.complete and now.samples != last.samples:
            return True
        return now.samples - last.samples >= self.check_every

    def _auto_due(self, now: Accumulation) -> bool:
        """A multiple of ``auto_every`` samples has been passed since the last denoise of
        this accumulation, or its job has taken the last sample since (on the first frame
        after either that has no readback in flight)."""
        n = self.auto_every
        if n <= 0 or now.samples < n:
            return False
        last = self._submitted
        if last is None or not last.same_as(now):
            return True
        if self.complete and now.samples != last.samples:
            return True
        return now.samples // n > last.samples // n

    def denoise_now(self) -> None:
        """Denoise the accumulation as the last frame left it (once the readback in
        flight, if any, is done)."""
        if not self.active or not self.samples:
            return
        self._asked = True
        if self._reading is None:
            self._start(self.current(), denoise=True)

    def wait(self, timeout: float = 60.0) -> None:
        """Wait for the readback in flight and a queued denoise (scripted runs, tests)."""
        self._finish_reading()
        if self._asked and self._reading is None:
            self.denoise_now()
            self._finish_reading()
        if self._denoiser is not None:
            result = self._denoiser.wait(timeout)
            self._free_finished()
            if result is not None:
                self._show(*result)

    def close(self) -> None:
        self._cancel_run()
        self._drop_reading()
        if self._denoiser is not None:
            self._denoiser.close()  # the running job finishes; a queued one is dropped
            self._denoiser = None
        self._free_finished()
        if self._texture is not None:
            self._texture.release()
            self._texture = None

    # -- the accumulation's job -------------------------------------------------------------

    def _accumulation(self) -> JobRun | None:
        """The job of the accumulation the next frame adds to, decided once per epoch (a
        camera move, a parameter change, a rebuild start a new one; the previous job is
        cancelled): the samples still to take, None where the plan does not path trace
        or still makes persistent images (a job would keep them unmade until its end;
        the plain frame that makes them rebuilds, which starts a new accumulation)."""
        ex = self.renderer.executor
        epoch = ex.accumulation_epoch
        if epoch == self._run_epoch:
            return self.run
        self._cancel_run()
        self._run_epoch = epoch
        if not self.active or any(r.store == "persistent" for r in ex.plan.resources):
            return None
        from himalaya.graph.executor.jobs import Job

        target = self.target
        # frames of this accumulation rendered before (by a script) count as its samples
        left = target - int(ex.accumulated_frames) if target else None
        if left is not None and left < 1:
            return None
        self.run = ex.start(Job(left, name="accumulation"))
        return self.run

    def _current_run(self) -> JobRun | None:
        """``run`` when it is the current accumulation's (not one the view left since)."""
        if self._run_epoch != self.renderer.executor.accumulation_epoch:
            return None
        return self.run

    def _cancel_run(self) -> None:
        if self.run is not None and not self.run.done():
            self.run.cancel()  # a finished one has left its executor already
        self.run = None
        self._run_epoch = None

    # -- internals --------------------------------------------------------------------------

    def _start(self, now: Accumulation, *, denoise: bool) -> None:
        ex = self.renderer.executor
        images = self.renderer.path_tracing_images()
        wanted = ["radiance", "albedo", "normal"] if denoise else ["radiance"]
        try:
            readback = ex.read_later([images[slot] for slot in wanted])
        except (RuntimeError, ValueError) as exc:
            self.error = f"reading the accumulation back failed: {exc}"
            log.error("%s", self.error)
            self._asked = False
            return
        display = self.renderer.display_transform() if denoise else None
        self._reading = _Reading(readback, now, {s: images[s] for s in wanted}, display)
        if denoise:
            self._asked = False
            self._submitted = now

    def _finish_reading(self) -> None:
        if self._reading is not None:
            self._reading.readback.wait()
            self._collect_reading(self.current())

    def _collect_reading(self, now: Accumulation) -> None:
        reading = self._reading
        if reading is None:
            return
        if not reading.tag.same_as(now):
            self._drop_reading()  # the view moved on: that accumulation is gone
            return
        if not reading.readback.ready():
            return
        self._reading = None
        views = reading.readback.views()
        got = {slot: views[name] for slot, name in reading.images.items()}
        self._count_rejected(reading.tag, got["radiance"])
        if reading.display is None or not self._submit(reading, got):
            reading.readback.release()

    def _count_rejected(self, tag: Accumulation, radiance: np.ndarray) -> None:
        from himalaya.app.pt_output import rejected_samples

        self.rejected = rejected_samples(radiance, tag.samples)
        self.clamp = float(self._param("clamp", 0.0))
        self._checked = tag

    def _submit(self, reading: _Reading, got: dict[str, np.ndarray]) -> bool:
        """Hand the AOVs, in place, to the denoiser; True when it took them (it then says
        when it is done with them)."""
        try:
            if self._denoiser is None:
                from himalaya.scene.denoise import BackgroundDenoiser

                self._denoiser = BackgroundDenoiser()
            self._denoiser.submit(got["radiance"][..., :3], got["albedo"][..., :3],
                                  got["normal"][..., :3], tag=reading.tag,
                                  then=reading.display, owned=True,
                                  done=lambda: self._finished.append(reading.readback))
        except (RuntimeError, ImportError, ValueError) as exc:
            self.error = f"denoising failed: {exc}"
            log.error("%s", self.error)
            return False
        return True

    def _free_finished(self) -> None:
        while self._finished:
            self._finished.popleft().release()

    def _drop_reading(self) -> None:
        if self._reading is not None:
            self._reading.readback.discard()
            self._reading = None

    def _collect_denoised(self) -> None:
        self._free_finished()
        if self._denoiser is None:
            return
        try:
            result = self._denoiser.result()
        except RuntimeError as exc:
            self.error = f"denoising failed: {exc}"
            return
        if result is not None:
            self._show(*result)

    def _show(self, tag: Accumulation, pixels: np.ndarray) -> None:
        """``pixels``: the denoised frame, tonemapped for display by the worker."""
        from himalaya.passes.ui.imgui_backend import backend

        if not tag.same_as(self.current()):
            return  # the view moved on while OIDN worked
        h, w = pixels.shape[:2]
        if self._texture is None or self._texture.size != (w, h):
            if self._texture is not None:
                self._texture.release()
            self._texture = backend(self.renderer.ctx).user_texture("pt_denoised", w, h)
        self._texture.set(pixels)
        self._shown = tag
        self.error = None
