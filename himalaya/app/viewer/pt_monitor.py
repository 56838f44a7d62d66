"""The viewer's side of the path tracer: its sample count, its rejected samples, and
OIDN denoising on a worker thread, so that the render loop never waits for OIDN.

Reading the accumulation back waits for the GPU, so it happens only every
``check_every`` samples, when a denoise is due, or when asked for.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger("himalaya.viewer")


@dataclass(frozen=True)
class Accumulation:
    """Which accumulation an image belongs to: a new one starts at every history reset
    and every rebuild (the executor's history epoch), and with every new executor."""

    executor: int
    epoch: int
    samples: int


class DenoisedImage:
    """The latest denoised frame as a bindless RGBA8 texture the overlay can draw."""

    def __init__(self, ctx: Any, size: tuple[int, int]) -> None:
        from himalaya.rhi.desc import ImageDesc
        from himalaya.rhi.vk import VK_IMAGE_USAGE_SAMPLED_BIT, VK_IMAGE_USAGE_TRANSFER_DST_BIT

        self.ctx = ctx
        self.size = size
        self.handle = ctx.resources.create_image(
            "viewer.denoised", ImageDesc("rgba8", size[0], size[1],
                                         usage=VK_IMAGE_USAGE_SAMPLED_BIT
                                         | VK_IMAGE_USAGE_TRANSFER_DST_BIT))
        self.index = ctx.descriptors.register_texture(ctx.resources.image(self.handle),
                                                      "linear_clamp")
        self.uploaded = False

    def upload(self, pixels: np.ndarray) -> None:
        from himalaya.rhi.transfer import upload_image

        # the previous frames may still sample it
        self.ctx.wait_idle()
        upload_image(self.ctx, self.handle, np.ascontiguousarray(pixels),
                     "SHADER_READ_ONLY_OPTIMAL")
        self.uploaded = True

    def destroy(self) -> None:
        self.ctx.wait_idle()
        self.ctx.descriptors.release_texture(self.index)
        self.ctx.resources.destroy(self.handle)


class PathTracingMonitor:
    def __init__(self, renderer: Any, *, check_every: int = 64) -> None:
        self.renderer = renderer
        self.check_every = check_every
        self.auto_every = 0  # denoise every that many samples; 0: only when asked
        self.show_denoised = True
        self.rejected = 0
        self.clamp = 0.0
        self._denoiser: Any = None
        self._image: DenoisedImage | None = None
        self._shown: Accumulation | None = None  # what the texture holds
        self._checked: Accumulation | None = None
        self._submitted: Accumulation | None = None
        self.error: str | None = None

    # -- state ------------------------------------------------------------------------------

    @property
    def active(self) -> bool:
        return self.renderer.path_tracer() is not None

    @property
    def samples(self) -> int:
        """Samples per pixel in the accumulation (it stops at the pass's target_samples)."""
        if not self.active:
            return 0
        target, n = self.target, int(self.renderer.executor.history_frames)
        return min(n, target) if target else n

    @property
    def target(self) -> int:
        """The pass's target_samples (0: none)."""
        return int(self._param("target_samples", 0))

    def _param(self, name: str, default: Any) -> Any:
        pt = self.renderer.path_tracer()
        if pt is None:
            return default
        return self.renderer.executor.params_of(pt.name).get(name, default)

    def current(self) -> Accumulation:
        ex = self.renderer.executor
        return Accumulation(id(ex), ex.history_epoch, self.samples)

    def denoised_texture(self) -> int | None:
        """The bindless index of the denoised image of the current accumulation, or None
        (none yet, or the view changed since)."""
        if self._image is None or self._shown is None or not self.show_denoised:
            return None
        now = self.current()
        if (self._shown.executor, self._shown.epoch) != (now.executor, now.epoch):
            return None
        return self._image.index

    @property
    def denoised_samples(self) -> int:
        return self._shown.samples if self._shown is not None else 0

    # -- per frame --------------------------------------------------------------------------

    def update(self) -> None:
        """After a frame: count rejected samples now and then, queue a due denoise, pick
        up a finished one."""
        if not self.active:
            return
        now = self.current()
        if now.samples and (self._checked is None or _restarted(self._checked, now)
                            or now.samples - self._checked.samples >= self.check_every):
            self._check(now)
        if (self.auto_every and now.samples and now.samples % self.auto_every == 0
                and self._submitted != now):
            self.denoise_now()
        self._collect()

    def denoise_now(self) -> None:
        if not self.active or not self.samples:
            return
        try:
            if self._denoiser is None:
                from himalaya.scene.denoise import BackgroundDenoiser

                self._denoiser = BackgroundDenoiser()
            color, albedo, normal = self.renderer.path_tracing_aovs()
            now = self.current()
            self._denoiser.submit(color[..., :3], albedo[..., :3], normal[..., :3], tag=now)
            self._submitted = now
        except (RuntimeError, ImportError, ValueError) as exc:
            self.error = f"denoising failed: {exc}"
            log.error("%s", self.error)

    def wait(self, timeout: float = 60.0) -> None:
        """Wait for a queued denoise (scripted runs and tests)."""
        if self._denoiser is not None:
            result = self._denoiser.wait(timeout)
            if result is not None:
                self._show(*result)

    def close(self) -> None:
        if self._denoiser is not None:
            self._denoiser.close()
            self._denoiser = None
        if self._image is not None:
            self._image.destroy()
            self._image = None

    # -- internals --------------------------------------------------------------------------

    def _check(self, now: Accumulation) -> None:
        self.rejected = self.renderer.rejected_samples(now.samples)
        self.clamp = float(self._param("clamp", 0.0))
        self._checked = now

    def _collect(self) -> None:
        if self._denoiser is None:
            return
        try:
            result = self._denoiser.result()
        except RuntimeError as exc:
            self.error = f"denoising failed: {exc}"
            return
        if result is not None:
            self._show(*result)

    def _show(self, tag: Accumulation, clean: np.ndarray) -> None:
        now = self.current()
        if (tag.executor, tag.epoch) != (now.executor, now.epoch):
            return  # the view moved on while OIDN worked
        pixels = self.renderer.to_display(clean)
        h, w = pixels.shape[:2]
        if self._image is None or self._image.size != (w, h):
            if self._image is not None:
                self._image.destroy()
            self._image = DenoisedImage(self.renderer.ctx, (w, h))
        self._image.upload(pixels)
        self._shown = tag
        self.error = None


def _restarted(old: Accumulation, new: Accumulation) -> bool:
    return (old.executor, old.epoch) != (new.executor, new.epoch) or new.samples < old.samples
