"""`himalaya bench soak`: a long run of the viewer's loop with resizes, pipeline switches,
live reloads and parameter changes every few hundred frames, checking that host memory,
GPU memory (the allocator's statistics) and the live Vulkan objects come back to where
they were once the viewer is back in its starting configuration.

Live Vulkan objects are counted where the API is called
(``himalaya.rhi.vulkan_census.VulkanCensus``); the RHI's own registry (images, buffers,
bindless slots) is reported next to it.

Every cache is filled once before the baseline: a warm-up cycle runs each event once
(the path tracer's scene and pipelines, for one, live as long as the viewer). The window
sizes are new at every resize, as a user's drags are, so a cache keyed by size has to be
bounded to pass instead of hiding behind two sizes that are always cached (the plan
cache's eight plans are most of the Python-object tolerance).

Tolerances (exit status 1 beyond them):

- Vulkan objects, RHI registry counts, GPU bytes in use and allocation count: exact.
- GPU bytes reserved: at most one allocator block (64 MiB) more than at the baseline (the
  allocator keeps one empty block per memory type, and which one stays may change).
- Host RSS (after ``malloc_trim``): at most ``RSS_TOLERANCE`` more. The driver's and
  Python's heaps still keep some pages: on lavapipe, RSS at the cycle ends of a
  10 000-frame run wanders within about 15 MiB of the baseline, with no trend.
- Python objects (after a full collection): at most ``PY_OBJECTS_TOLERANCE`` more, which
  leaves room for the plan cache to fill up to its eight plans (~320 objects each).
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import json
import os
import resource
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from himalaya.rhi.vulkan_census import VulkanCensus

PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"
PATH_TRACER = PIPELINES / "reference_pt.yaml"
RASTER = PIPELINES / "raster.yaml"
EVENTS = ("resize", "switch", "reload", "param")
# every event kind twice: resizes and switches go there and back, so the configuration
# is the starting one again at the end of each cycle
CYCLE = 2 * len(EVENTS)
PARAM = ("tonemap", "exposure", 0.5)  # pass, parameter, step of the toggle
EVENT_TIMEOUT_S = 20.0
MiB = 1024 * 1024
RSS_TOLERANCE = 48 * MiB
PY_OBJECTS_TOLERANCE = 2000


class SoakError(RuntimeError):
    """An event did not take effect (a switch failed, a resize never arrived)."""


# -- measuring ---------------------------------------------------------------------------------


def _trim_heap() -> None:
    """Hand the C heap's free pages back (glibc), so RSS is memory in use rather than
    what malloc happened to keep after the last burst of frees."""
    # not glibc: RSS includes the heap's free pages, and the tolerance covers them
    with suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def rss_bytes() -> int:
    """Resident set size now (not the peak ``getrusage`` reports)."""
    try:
        resident = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        # no procfs: the peak is the best there is, and it can only grow
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return resident * os.sysconf("SC_PAGE_SIZE")


def measure(viewer: Any, census: VulkanCensus) -> dict[str, int]:
    """Every metric, once the GPU is idle and the objects it was done with are gone (so
    two measurements of one configuration see the same frames-in-flight state)."""
    ctx = viewer.ctx
    ctx.wait_idle()
    ctx.resources.collect()
    gc.collect()
    _trim_heap()
    stats = ctx.memory.stats()
    bindless = ctx.descriptors.bindless
    values = {
        "host.rss_bytes": rss_bytes(),
        "host.python_objects": len(gc.get_objects()),
        "gpu.bytes_in_use": stats.bytes_allocated + stats.dedicated_bytes,
        "gpu.bytes_reserved": stats.bytes_reserved,
        "gpu.allocations": stats.allocation_count + stats.dedicated_count,
        "rhi.images": ctx.resources.images.live,
        "rhi.buffers": ctx.resources.buffers.live,
        "rhi.bindless_textures": bindless.texture_count,
        "rhi.bindless_cubemaps": len(bindless.cubemaps.live),
    }
    values.update({f"vk.{kind}": n for kind, n in census.counts().items()})
    return values


def _tolerance(metric: str) -> int:
    if metric == "host.rss_bytes":
        return RSS_TOLERANCE
    if metric == "host.python_objects":
        return PY_OBJECTS_TOLERANCE
    if metric == "gpu.bytes_reserved":
        from himalaya.rhi.memory import DEFAULT_BLOCK_SIZE

        return DEFAULT_BLOCK_SIZE
    return 0


# -- the events ----------------------------------------------------------------------------------


@dataclass
class _Events:
    """The viewer's configuration and the events that change it, as a user would: the
    window's size, the session's switch, a save of the pipeline file, a panel's change."""

    viewer: Any
    primary: Path  # the configuration's pipeline (a private copy)
    other: Path  # the one switched to (a private copy)
    base_size: tuple[int, int]
    base_param: float = 0.0
    index: int = 0  # events so far
    resizes: int = 0
    log: list[dict[str, Any]] = field(default_factory=list)

    def next(self) -> None:
        kind = EVENTS[self.index % len(EVENTS)]
        t0 = time.perf_counter()
        frame = self.viewer.frames
        getattr(self, f"_{kind}")()
        self.log.append({"event": kind, "frame": frame,
                         "ms": (time.perf_counter() - t0) * 1e3})
        self.index += 1

    def at_cycle_end(self) -> bool:
        return self.index % CYCLE == 0

    def restore(self, param: float) -> None:
        """Back to the baseline's configuration wherever the cycle stopped."""
        if self.viewer.renderer.size != self.base_size:
            self._resize_to(self.base_size)
        if self.viewer.session.pipeline_file != self.primary:
            self._switch_to(self.primary)
        self._set_param(param)

    def _resize(self) -> None:
        if self.viewer.renderer.size != self.base_size:
            self._resize_to(self.base_size)
            return
        # a new size every time (within a 1024x768 screen): caches keyed by size must not
        # keep every size a window was ever dragged through
        k = self.resizes % 32 + 1
        self.resizes += 1
        w, h = self.base_size
        self._resize_to((min(w + 8 * k, 1024), min(h + 6 * k, 768)))

    def _resize_to(self, size: tuple[int, int]) -> None:
        viewer = self.viewer
        viewer.window.set_size(size)
        self._until(lambda: viewer.swapchain.extent == size and viewer.renderer.size == size,
                    f"resize to {size[0]}x{size[1]}")

    def _switch(self) -> None:
        current = self.viewer.session.pipeline_file
        self._switch_to(self.other if current == self.primary else self.primary)

    def _switch_to(self, path: Path) -> None:
        if not self.viewer.session.switch_pipeline(path):
            raise SoakError(f"switch to {path.name}: {self.viewer.session.last_error()}")

    def _reload(self) -> None:
        """Save the running pipeline file unchanged: the file watcher sees the write and
        the session compiles it again, as after an editor's save."""
        session = self.viewer.session
        path = session.pipeline_file
        before = session.recompiles
        path.write_text(path.read_text())
        self._until(lambda: session.recompiles > before, f"live reload of {path.name}")
        if "pipeline" in session.errors:
            raise SoakError(f"reload of {path.name}: {session.errors['pipeline'].text}")

    def _param(self) -> None:
        value = self.param_value()
        step = PARAM[2]
        self._set_param(value - step if value > self.base_param else value + step)

    def param_value(self) -> float:
        pass_name, param, _ = PARAM
        return float(self.viewer.renderer.executor.params_of(pass_name)[param])

    def _set_param(self, value: float) -> None:
        pass_name, param, _ = PARAM
        if not self.viewer.session.set_param(pass_name, **{param: value}):
            raise SoakError(f"set {pass_name}.{param}: {self.viewer.session.last_error()}")

    def _until(self, done: Callable[[], bool], what: str) -> None:
        deadline = time.monotonic() + EVENT_TIMEOUT_S
        while not done():
            if time.monotonic() > deadline:
                raise SoakError(f"{what} did not happen within {EVENT_TIMEOUT_S:.0f} s")
            _step(self.viewer)
            time.sleep(0.002)  # lets the X server and the watcher's thread run


def _step(viewer: Any) -> None:
    if not viewer.step():
        raise SoakError("the viewer's window was closed")


def _frames(viewer: Any, n: int) -> None:
    target = viewer.frames + n
    while viewer.frames < target:
        _step(viewer)


# -- the run -------------------------------------------------------------------------------------


def soak(viewer: Any, census: VulkanCensus, primary: Path, other: Path, *, frames: int,
         every: int, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """``frames`` frames of the viewer's loop with an event every ``every`` frames, after
    a warm-up cycle; the metrics at its start, the baseline, every event and the end."""
    if frames < 1 or every < 1:
        raise ValueError("frames and every must be positive")
    events = _Events(viewer, primary, other, viewer.renderer.size)
    events.base_param = events.param_value()
    t_start = time.perf_counter()
    # each path-traced stretch of the warm-up reaches the monitor's first readback, so
    # what the events and their frames fill (the path tracer's scene and pipelines,
    # readback memory) is there at the baseline without a whole cycle at full spacing
    warmup = min(every, viewer.monitor.check_every + 8)
    _frames(viewer, warmup)
    start = measure(viewer, census)
    for _ in range(CYCLE):
        events.next()
        _frames(viewer, warmup)
    baseline_param = events.param_value()
    baseline = measure(viewer, census)
    samples = [baseline]
    cycles = [{"frame": 0, **_trend(baseline)}]
    first = viewer.frames
    t0 = time.perf_counter()
    next_event = first + every
    while viewer.frames - first < frames:
        _step(viewer)
        if viewer.frames >= next_event and viewer.frames - first < frames:
            samples.append(measure(viewer, census))
            if events.at_cycle_end():
                cycles.append({"frame": viewer.frames - first, **_trend(samples[-1])})
                if progress is not None:
                    progress(_progress_line(viewer.frames - first, frames, t0, samples[-1],
                                            baseline))
            events.next()
            while next_event <= viewer.frames:
                next_event += every
    run_s = time.perf_counter() - t0
    measured = viewer.frames - first
    events.restore(baseline_param)
    _frames(viewer, every)
    end = measure(viewer, census)
    samples.append(end)
    return {
        "device": viewer.ctx.caps.device_name,
        "width": events.base_size[0], "height": events.base_size[1],
        "frames": measured, "every": every, "events": events.index - CYCLE,
        "warmup_events": CYCLE, "run_s": run_s,
        "total_s": time.perf_counter() - t_start,
        "ms_per_frame": run_s * 1e3 / max(1, measured),
        "metrics": _compare(start, baseline, end, samples),
        "cycles": cycles,
        "event_ms_max": _event_ms_max(events.log),
        "census_errors": list(census.errors),
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    }


def _trend(values: dict[str, int]) -> dict[str, int]:
    return {"rss_bytes": values["host.rss_bytes"], "python_objects": values["host.python_objects"],
            "gpu_bytes_in_use": values["gpu.bytes_in_use"],
            "vk_objects": sum(v for k, v in values.items() if k.startswith("vk."))}


def _progress_line(done: int, frames: int, t0: float, now: dict[str, int],
                   baseline: dict[str, int]) -> str:
    rate = done / max(1e-9, time.perf_counter() - t0)
    trend, base = _trend(now), _trend(baseline)
    return (f"soak: {done}/{frames} frames ({rate:.0f} fps), rss "
            f"{(trend['rss_bytes'] - base['rss_bytes']) / MiB:+.1f} MiB, vk objects "
            f"{trend['vk_objects'] - base['vk_objects']:+d}, gpu "
            f"{(trend['gpu_bytes_in_use'] - base['gpu_bytes_in_use']) / MiB:+.1f} MiB")


def _event_ms_max(log: list[dict[str, Any]]) -> dict[str, float]:
    out: dict[str, float] = {}
    for entry in log:
        out[entry["event"]] = max(out.get(entry["event"], 0.0), entry["ms"])
    return out


def _compare(start: dict[str, int], baseline: dict[str, int], end: dict[str, int],
             samples: list[dict[str, int]]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for metric in sorted({*start, *baseline, *end}):
        b, e = baseline.get(metric, 0), end.get(metric, 0)
        tolerance = _tolerance(metric)
        out[metric] = {
            "start": start.get(metric, 0), "baseline": b, "end": e,
            "max": max(s.get(metric, 0) for s in samples), "delta": e - b,
            "tolerance": tolerance, "ok": e - b <= tolerance and (tolerance > 0 or e == b),
        }
    return out


def failures(result: dict[str, Any]) -> list[str]:
    out = [f"{m}: {v['baseline']} at the baseline, {v['end']} at the end "
           f"(tolerance {v['tolerance']})"
           for m, v in result["metrics"].items() if not v["ok"]]
    left = result.get("vk_objects_after_close", {})
    if left:
        out.append(f"Vulkan objects left after the viewer closed: {left}")
    out += [f"census: {e}" for e in result["census_errors"]]
    if result.get("validation_messages"):
        out.append(f"{result['validation_messages']} validation messages")
    return out


# -- the command ---------------------------------------------------------------------------------


def add_parser(bsub: argparse._SubParsersAction) -> None:
    from himalaya.app.render_command import add_scene_render_arguments

    p = bsub.add_parser("soak", help="a long viewer run with resizes, switches, reloads and "
                                     "parameter changes; memory and Vulkan objects must "
                                     "return to baseline (needs a display; Xvfb will do)")
    add_scene_render_arguments(p)
    p.set_defaults(size=(256, 144))
    p.add_argument("--frames", type=int, default=10000, help="frames after the warm-up")
    p.add_argument("--every", type=int, default=300, help="frames between events")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


@contextmanager
def _private_pipelines(pipeline: Path) -> Iterator[tuple[Path, Path]]:
    """Copies of the pipeline and the one switched to: reloads write them, never the
    user's files. They share a folder, which the viewer's watcher watches."""
    other = PATH_TRACER if pipeline.resolve() != PATH_TRACER.resolve() else RASTER
    with tempfile.TemporaryDirectory(prefix="himalaya-soak-") as tmp:
        primary = Path(tmp) / pipeline.name
        second = Path(tmp) / ("other-" + other.name)
        shutil.copy(pipeline, primary)
        shutil.copy(other, second)
        yield primary, second


def run_soak(args: argparse.Namespace, progress: Callable[[str], None] | None) -> dict[str, Any]:
    from himalaya.app.options import parse_overrides
    from himalaya.app.viewer.app import Viewer, ViewerOptions

    with _private_pipelines(Path(args.pipeline)) as (primary, other), VulkanCensus() as census:
        options = ViewerOptions(
            scene=args.scene, pipeline=primary,
            env=None if args.env == "none" else args.env, size=args.size,
            camera=args.camera, overrides=parse_overrides(args.overrides), vsync=False)
        with Viewer(options) as viewer:
            result = soak(viewer, census, primary, other, frames=args.frames,
                          every=args.every, progress=progress)
            validation = viewer.ctx.validation
        # everything the viewer made is gone once it closed (its surface is GLFW's)
        result["vk_objects_after_close"] = census.counts()
        result["validation_messages"] = len(validation.messages)
    return result


def run(args: argparse.Namespace) -> int:
    from himalaya.app.errors import UsageError

    if args.frames < 1 or args.every < 1:
        raise UsageError(f"--frames and --every must be positive, not {args.frames} and "
                         f"{args.every}")

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    try:
        result = run_soak(args, progress if args.format == "text" else None)
    except SoakError as exc:
        print(f"himalaya: soak: {exc}", file=sys.stderr)
        return 2
    failed = failures(result)
    result["failures"] = failed
    if args.format == "json":
        print(json.dumps(result))
    else:
        _print_text(result)
    return 1 if failed else 0


def _fmt(metric: str, value: int, signed: bool = False) -> str:
    if "bytes" in metric:
        return f"{value / MiB:+.1f}M" if signed else f"{value / MiB:.1f}M"
    return f"{value:+d}" if signed else str(value)


def _print_text(result: dict[str, Any]) -> None:
    print(f"{result['device']}: viewer {result['width']}x{result['height']}, "
          f"{result['frames']} frames, {result['events']} events (one every "
          f"{result['every']} frames) after a warm-up cycle of {result['warmup_events']}, "
          f"{result['run_s']:.0f} s ({result['ms_per_frame']:.2f} ms/frame; "
          f"{result['total_s']:.0f} s with the warm-up)")
    print(f"  {'metric':<28} {'start':>10} {'baseline':>10} {'end':>10} {'max':>10} "
          f"{'delta':>9}  check")
    for metric, v in result["metrics"].items():
        check = "ok" if v["ok"] else "FAIL"
        if v["tolerance"]:
            check += f" (<= {_fmt(metric, v['tolerance'], True)})"
        print(f"  {metric:<28} {_fmt(metric, v['start']):>10} {_fmt(metric, v['baseline']):>10} "
              f"{_fmt(metric, v['end']):>10} {_fmt(metric, v['max']):>10} "
              f"{_fmt(metric, v['delta'], True):>9}  {check}")
    slowest = ", ".join(f"{k} {ms:.0f} ms" for k, ms in result["event_ms_max"].items())
    print(f"  slowest event of each kind: {slowest}")
    print(f"  peak RSS {result['peak_rss_bytes'] / MiB:.0f} MiB; Vulkan objects left after "
          f"close: {sum(result['vk_objects_after_close'].values())}")
    for line in result["failures"]:
        print(f"  FAIL {line}")
