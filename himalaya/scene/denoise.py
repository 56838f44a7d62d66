"""Denoising path-traced frames with Intel Open Image Denoise (through pyoidn), on the CPU.

What the path tracer should hand over
-------------------------------------
All images are (H, W, 3) or (H, W, 4) float arrays of the same height and width; a fourth
channel is ignored.

- ``color``: the noisy linear radiance estimate (HDR, scene-referred, not tonemapped), the
  running mean of the samples so far. ``hdr=False`` only for images already in [0, 1].
- ``albedo`` (optional): the first-hit albedo in [0, 1], averaged over the same samples.
  In the metallic-roughness model the base colour serves both dielectrics (diffuse colour)
  and metals (reflectance at normal incidence); behind perfect mirrors or glass use 1 or the
  albedo of the next non-specular hit; for rays that escape, a common choice is the
  environment radiance clamped to [0, 1]. It lets OIDN keep texture detail that it would
  otherwise blur away as noise.
- ``normal`` (optional, needs ``albedo``): the first-hit shading normal in world space,
  components in [-1, 1] (not remapped to [0, 1]), averaged over the same samples, so edges
  and anti-aliased silhouettes are soft. Unit length is not required.

Both auxiliary images are treated as noisy (OIDN's ``cleanAux=False``): with depth of field,
motion blur or a few samples per pixel they are, and OIDN then prefilters them itself.

Inputs are sanitised before OIDN sees them (it has no defined behaviour for NaN, Inf or
negative radiance): non-finite values become 0, negative colour and albedo become 0,
albedo is clamped to [0, 1] and normals to [-1, 1]. A single NaN from a degenerate sample
therefore costs one black-ish pixel that the denoiser mostly fills in, not a black frame.

Threads
-------
:class:`Denoiser` owns one OIDN CPU device and one ``RT`` filter and serialises calls with a
lock; :func:`denoise` uses a shared one created on first use. OIDN runs with the GIL
released (cffi drops it around C calls), so :class:`BackgroundDenoiser` can denoise on a
worker thread while a viewer keeps drawing.
"""

from __future__ import annotations

import atexit
import threading
from collections.abc import Callable, Hashable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Literal

import numpy as np

__all__ = [
    "BackgroundDenoiser",
    "Denoiser",
    "Quality",
    "denoise",
    "shared_denoiser",
]

Quality = Literal["fast", "balanced", "high"]

# OIDN's OIDNQuality enum (oidn.h); pyoidn exports the same numbers as OIDN_QUALITY_*.
_QUALITY: dict[str, int] = {"fast": 4, "balanced": 5, "high": 6}


def _as_image(name: str, image: Any, shape: tuple[int, int] | None) -> np.ndarray:
    """Checks one input's type and shape; returns it as an ndarray (not yet copied)."""
    if not isinstance(image, np.ndarray):
        raise TypeError(f"denoise: {name} must be a numpy array, got {type(image).__name__}")
    if not np.issubdtype(image.dtype, np.floating):
        # uint8 or integer images would silently be read as radiance in the hundreds.
        raise TypeError(f"denoise: {name} must be a float array, got dtype {image.dtype}")
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"denoise: {name} must have shape (H, W, 3) or (H, W, 4), "
                         f"got {image.shape}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise ValueError(f"denoise: {name} is empty ({image.shape})")
    if shape is not None and image.shape[:2] != shape:
        raise ValueError(f"denoise: {name} is {image.shape[1]}x{image.shape[0]} but color is "
                         f"{shape[1]}x{shape[0]} (W x H); all images must match")
    return image


def _validate(color: Any, albedo: Any, normal: Any, quality: str) -> None:
    c = _as_image("color", color, None)
    shape = (c.shape[0], c.shape[1])
    if albedo is not None:
        _as_image("albedo", albedo, shape)
    if normal is not None:
        _as_image("normal", normal, shape)
        if albedo is None:
            # OIDN's RT filter has no colour+normal model; it would fail at execute time
            # with "unsupported combination of input features".
            raise ValueError("denoise: normal needs albedo as well (OIDN supports color, "
                             "color+albedo and color+albedo+normal)")
    if quality not in _QUALITY:
        raise ValueError(f"denoise: quality must be one of {sorted(_QUALITY)}, got {quality!r}")


def _sanitized(image: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """A fresh contiguous float32 RGB copy with NaN/Inf -> 0 and values clamped to [lo, hi]."""
    out = np.array(image[..., :3], dtype=np.float32, order="C", copy=True)
    np.nan_to_num(out, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
    np.clip(out, lo, hi, out=out)
    return out


def available() -> bool:
    """Whether OIDN (the pyoidn package) loads: asked before work that would end in a
    denoise, so that a missing or broken install is said first."""
    try:
        _load_pyoidn()
    except RuntimeError:
        return False
    return True


def _load_pyoidn() -> Any:
    try:
        import pyoidn
    except ImportError as exc:
        raise RuntimeError(
            "denoise: the 'pyoidn' package (Intel Open Image Denoise binding) is not "
            f"installed; install it with `pip install pyoidn` ({exc})") from exc
    return pyoidn


class Denoiser:
    """One OIDN CPU device plus one ``RT`` filter, reused for every call.

    ``num_threads=0`` lets OIDN use every core; a viewer that denoises in the background may
    want fewer so that recording and presenting keep a core. Thread-safe: calls are
    serialised, since an OIDN filter holds one set of bound images at a time.
    """

    def __init__(self, *, num_threads: int = 0) -> None:
        if num_threads < 0:
            raise ValueError(f"Denoiser: num_threads must be >= 0, got {num_threads}")
        self._lock = threading.Lock()
        self._num_threads = num_threads
        self._pyoidn: Any = None
        self._device: Any = None
        self._filter: Any = None
        self._closed = False

    # -- OIDN plumbing ------------------------------------------------------------------

    def _check(self, what: str) -> None:
        # pyoidn exposes no error callback, so every call is followed by oidnGetDeviceError,
        # which returns (and clears) the first error since the last query.
        message = self._device.get_error()
        if message is not None:
            raise RuntimeError(f"OIDN {what} failed: {message}")

    def _ensure_filter(self) -> Any:
        """Creates the device and filter on first use (caller holds the lock)."""
        if self._closed:
            raise RuntimeError("Denoiser is closed")
        if self._filter is not None:
            return self._filter
        pyoidn = _load_pyoidn()
        try:
            cpu_ok = bool(pyoidn.Device.is_cpu_available())
        except OSError as exc:
            # pyoidn dlopens its bundled libOpenImageDenoise on the first C call.
            raise RuntimeError(f"denoise: could not load the OIDN library bundled with "
                               f"pyoidn: {exc}") from exc
        if not cpu_ok:
            raise RuntimeError("denoise: OIDN reports that its CPU device is not supported on "
                               "this machine (it needs x86-64 with SSE4.1, or ARM64)")
        device = pyoidn.Device(pyoidn.OIDN_DEVICE_TYPE_CPU)
        self._device = device
        try:
            self._check("CPU device creation")
            device.set_int("numThreads", self._num_threads)
            device.commit()
            self._check("device commit")
            flt = pyoidn.Filter(device, pyoidn.OIDN_FILTER_TYPE_RT)
            self._check("RT filter creation")
        except BaseException:
            device.release()
            self._device = None
            raise
        self._pyoidn = pyoidn
        self._filter = flt
        return flt

    # -- public API ---------------------------------------------------------------------

    def denoise(self, color: np.ndarray, *, albedo: np.ndarray | None = None,
                normal: np.ndarray | None = None, hdr: bool = True,
                quality: Quality = "high") -> np.ndarray:
        """Denoises one frame; returns a new (H, W, 3) float32 array, finite and >= 0.

        See the module docstring for what ``color``, ``albedo`` and ``normal`` should hold.
        Raises ValueError for mismatched or malformed shapes, TypeError for non-float
        arrays and RuntimeError when OIDN is unavailable or reports an error.
        """
        _validate(color, albedo, normal, quality)
        # Sanitised copies double as the buffers OIDN reads, so the caller's arrays are
        # never touched and may be non-contiguous or float16/float64.
        images: dict[str, np.ndarray] = {
            "color": _sanitized(color, 0.0, np.inf if hdr else 1.0)}
        if albedo is not None:
            images["albedo"] = _sanitized(albedo, 0.0, 1.0)
        if normal is not None:
            images["normal"] = _sanitized(normal, -1.0, 1.0)
        output = np.empty_like(images["color"])
        with self._lock:
            flt = self._ensure_filter()
            fmt = self._pyoidn.OIDN_FORMAT_FLOAT3
            for name in ("albedo", "normal"):
                if name not in images:
                    # The previous call may have bound one, and OIDN would read the stale
                    # pointer (and pick the colour+albedo model) on this execute.
                    flt.unset_image(name)
            for name, image in images.items():
                flt.set_image(name, image, fmt)
            flt.set_image("output", output, fmt)
            flt.set_bool("hdr", hdr)
            flt.set_bool("cleanAux", False)
            flt.set_int("quality", _QUALITY[quality])
            self._check("filter setup")
            # With unchanged sizes and settings a commit only rebinds pointers (~10 us); a
            # new size or input set rebuilds the network plan (a few ms).
            flt.commit()
            self._check("filter commit")
            flt.execute()
            self._check("filter execution")
        # OIDN's network can overshoot slightly below zero next to sharp dark edges.
        np.maximum(output, 0.0, out=output)
        return output

    def close(self) -> None:
        """Releases the filter and device; later calls raise RuntimeError. Idempotent."""
        with self._lock:
            self._closed = True
            if self._filter is not None:
                self._filter.release()
                self._filter = None
            if self._device is not None:
                self._device.release()
                self._device = None

    def __enter__(self) -> Denoiser:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


_shared: Denoiser | None = None
_shared_lock = threading.Lock()


def shared_denoiser() -> Denoiser:
    """The process-wide Denoiser behind :func:`denoise`, created on first use."""
    global _shared
    with _shared_lock:
        if _shared is None:
            _shared = Denoiser()
            # Threads of ThreadPoolExecutor are joined before atexit handlers run, so no
            # background job still uses the device when it is released.
            atexit.register(_shared.close)
        return _shared


def denoise(color: np.ndarray, *, albedo: np.ndarray | None = None,
            normal: np.ndarray | None = None, hdr: bool = True,
            quality: Quality = "high") -> np.ndarray:
    """Denoises one frame with OIDN's RT filter on the CPU; returns (H, W, 3) float32.

    Uses the shared :class:`Denoiser` (one OIDN device for the whole process). ``color``
    is linear HDR radiance, ``albedo`` the first-hit albedo in [0, 1] and ``normal`` the
    first-hit world-space normal in [-1, 1]; both auxiliary images are optional (normal
    needs albedo) and treated as noisy. NaN/Inf become 0 and negatives are clamped to 0
    before OIDN sees them. Raises ValueError when shapes differ and RuntimeError when OIDN
    is unavailable or reports an error (with OIDN's message).
    """
    return shared_denoiser().denoise(color, albedo=albedo, normal=normal, hdr=hdr,
                                     quality=quality)


@dataclass(frozen=True)
class _Job:
    color: np.ndarray
    albedo: np.ndarray | None
    normal: np.ndarray | None
    tag: Hashable
    then: Callable[[np.ndarray], np.ndarray] | None = None
    done: Callable[[], None] | None = None


def _finished(job: _Job | None) -> None:
    if job is not None and job.done is not None:
        job.done()


class BackgroundDenoiser:
    """Denoises on one worker thread, keeping only the newest request.

    A viewer calls :meth:`submit` whenever it has a new accumulation and :meth:`result`
    every frame; neither blocks on OIDN. A submission that has not started when a newer one
    arrives is dropped (counted in :attr:`dropped`): only the latest image is worth
    denoising. The job being denoised always finishes. Thread-safe.

    An error raised by a job (RuntimeError from OIDN) is re-raised by the next
    :meth:`result` or :meth:`wait`.
    """

    def __init__(self, denoiser: Denoiser | None = None, *, hdr: bool = True,
                 quality: Quality = "high") -> None:
        if quality not in _QUALITY:
            raise ValueError(f"BackgroundDenoiser: quality must be one of {sorted(_QUALITY)}, "
                             f"got {quality!r}")
        self._denoiser = denoiser if denoiser is not None else shared_denoiser()
        self._hdr = hdr
        self._quality: Quality = quality
        self._cond = threading.Condition()
        self._pending: _Job | None = None
        self._busy = False          # a drain task is scheduled or running
        self._result: tuple[Hashable, np.ndarray] | None = None
        self._error: BaseException | None = None
        self._submitted = 0
        self._completed = 0
        self._dropped = 0
        self._closed = False
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="himalaya-denoise")

    @property
    def submitted(self) -> int:
        with self._cond:
            return self._submitted

    @property
    def completed(self) -> int:
        """Jobs denoised (successfully or not)."""
        with self._cond:
            return self._completed

    @property
    def dropped(self) -> int:
        """Jobs superseded by a newer submission before they started."""
        with self._cond:
            return self._dropped

    def submit(self, color: np.ndarray, albedo: np.ndarray | None = None,
               normal: np.ndarray | None = None, tag: Hashable = None, *,
               then: Callable[[np.ndarray], np.ndarray] | None = None,
               owned: bool = False, done: Callable[[], None] | None = None) -> None:
        """Queues a frame, replacing any queued one that has not started.

        Shapes are checked here (ValueError/TypeError at the call site). The arrays are
        copied, so the caller may reuse or overwrite its readback buffers right away;
        ``owned`` hands them over instead (the caller never touches them again), which
        saves the copy on the caller's thread. ``then`` runs on the worker on the
        denoised image, and its return value is the result (e.g. tonemapping it for
        display, which would otherwise cost the caller's thread as much again). ``done``
        is called once the job no longer reads its arrays: denoised, failed, or dropped
        for a newer one (on the worker or the calling thread); with ``owned`` it lets the
        caller free memory the arrays view.
        """
        _validate(color, albedo, normal, self._quality)

        def take(a: np.ndarray | None) -> np.ndarray | None:
            return a if a is None or owned else np.array(a, copy=True)

        job = _Job(take(color), take(albedo), take(normal), tag,  # type: ignore[arg-type]
                   then, done)
        with self._cond:
            if self._closed:
                raise RuntimeError("BackgroundDenoiser is closed")
            self._submitted += 1
            dropped, self._pending = self._pending, job
            if dropped is not None:
                self._dropped += 1
            if not self._busy:
                self._busy = True
                self._pool.submit(self._drain)
        _finished(dropped)

    def _drain(self) -> None:
        # One long-lived task per burst instead of one future per submission, so superseded
        # jobs never reach the pool's queue and there is nothing to cancel.
        while True:
            with self._cond:
                job = self._pending
                self._pending = None
                if job is None:
                    self._busy = False
                    self._cond.notify_all()
                    return
            try:
                try:
                    image = self._denoiser.denoise(job.color, albedo=job.albedo,
                                                   normal=job.normal, hdr=self._hdr,
                                                   quality=self._quality)
                    if job.then is not None:
                        image = job.then(image)
                finally:
                    _finished(job)
            except Exception as exc:  # surfaced on the caller's thread, not lost here
                with self._cond:
                    self._completed += 1
                    self._error = exc
                    self._cond.notify_all()
                continue
            with self._cond:
                self._completed += 1
                self._result = (job.tag, image)
                self._cond.notify_all()

    def _take(self) -> tuple[Hashable, np.ndarray] | None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error
        result, self._result = self._result, None
        return result

    def result(self) -> tuple[Hashable, np.ndarray] | None:
        """The newest finished ``(tag, image)`` not yet returned, else None. Never blocks."""
        with self._cond:
            return self._take()

    def wait(self, timeout: float | None = None) -> tuple[Hashable, np.ndarray] | None:
        """Blocks until nothing is queued or running (or ``timeout`` seconds pass), then
        returns what :meth:`result` would: None on timeout with nothing new finished."""
        with self._cond:
            self._cond.wait_for(lambda: not self._busy, timeout)
            return self._take()

    @property
    def idle(self) -> bool:
        """True when no job is queued or running."""
        with self._cond:
            return not self._busy

    def close(self) -> None:
        """Drops the queued job, waits for the running one and stops the worker.

        Does not close the Denoiser (it may be the shared one). Idempotent.
        """
        with self._cond:
            if self._closed:
                return
            self._closed = True
            dropped, self._pending = self._pending, None
            if dropped is not None:
                self._dropped += 1
        _finished(dropped)
        self._pool.shutdown(wait=True)

    def __enter__(self) -> BackgroundDenoiser:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
