"""`himalaya bench view`: what the interactive viewer costs in a real window: host time
per frame with and without the panels, how long a saved pipeline edit takes to reach the
screen, how long switching between the raster and path-traced pipelines takes, and what
a "denoise now" costs the render thread until the denoised image is on screen."""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from himalaya.scene.denoise import available as denoise_available

PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"
EDIT = ("exposure: 1.0, operator: aces", "exposure: {ev:.1f}, operator: aces")


def add_parser(bsub: argparse._SubParsersAction) -> None:
    from himalaya.app.render_command import add_scene_render_arguments

    p = bsub.add_parser("view", help="viewer host ms per frame, reload and switch latency "
                                     "(needs a display; Xvfb will do)")
    add_scene_render_arguments(p)
    p.add_argument("--frames", type=int, default=60, help="frames per host-time median")
    p.add_argument("--edits", type=int, default=5, help="pipeline edits to time")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def _host_ms(viewer: Any, frames: int) -> float:
    samples = []
    for _ in range(frames):
        viewer.step()
        samples.append(viewer.status.host_ms)
    return statistics.median(samples[frames // 4:])


def bench_view(viewer: Any, pipeline: Path, frames: int, edits: int) -> dict[str, Any]:
    out: dict[str, Any] = {"width": viewer.swapchain.extent[0],
                           "height": viewer.swapchain.extent[1],
                           "device": viewer.ctx.caps.device_name}
    viewer.step()
    out["host_ms_panels"] = _host_ms(viewer, frames)
    out["gpu_ms"] = viewer.renderer.executor.timings_ms()
    viewer.ui_visible = False
    out["host_ms_no_panels"] = _host_ms(viewer, frames)
    viewer.ui_visible = True
    text = pipeline.read_text()
    if EDIT[0] not in text:
        raise ValueError(f"{pipeline} has no '{EDIT[0]}' to edit")
    latency = []
    for i in range(edits):
        before = viewer.session.recompiles
        pipeline.write_text(text.replace(EDIT[0], EDIT[1].format(ev=1.0 + 0.1 * (i + 1))))
        t0 = time.perf_counter()
        while viewer.session.recompiles == before:
            viewer.step()
        latency.append((time.perf_counter() - t0) * 1e3)
    out["edit_to_screen_ms"] = latency
    t0 = time.perf_counter()
    viewer.session.reload_pipeline()
    out["recompile_ms"] = (time.perf_counter() - t0) * 1e3
    for name, target in (("raster_to_pt_ms", PIPELINES / "reference_pt.yaml"),
                         ("pt_to_raster_ms", pipeline)):
        t0 = time.perf_counter()
        viewer.session.switch_pipeline(target)
        viewer.step()
        out[name] = (time.perf_counter() - t0) * 1e3
        if name == "raster_to_pt_ms" and denoise_available():
            out.update(_denoise(viewer))
    return out


def _denoise(viewer: Any, timeout_s: float = 120.0) -> dict[str, Any]:
    """What a "denoise now" costs the render thread, frame by frame, until the denoised
    image is on screen (OIDN itself runs on a worker)."""
    monitor = viewer.monitor
    for _ in range(3):
        viewer.step()
    t0 = time.perf_counter()
    monitor.denoise_now()
    request_ms = (time.perf_counter() - t0) * 1e3
    frames: list[float] = []
    while monitor.denoised_texture() is None:
        if time.perf_counter() - t0 > timeout_s or monitor.error:
            raise RuntimeError(monitor.error or "the denoised image never arrived")
        viewer.step()
        frames.append(viewer.status.monitor_ms)
    return {"denoise_request_ms": request_ms, "denoise_frames": len(frames),
            "denoise_monitor_ms_max": max(frames, default=0.0),
            "denoise_to_screen_ms": (time.perf_counter() - t0) * 1e3}


def run(args: argparse.Namespace) -> int:
    from himalaya.app.options import parse_overrides
    from himalaya.app.viewer.app import Viewer, ViewerOptions

    with tempfile.TemporaryDirectory() as tmp:
        # edits go to a copy, so the benchmark never touches the user's files
        pipeline = Path(tmp) / Path(args.pipeline).name
        shutil.copy(args.pipeline, pipeline)
        options = ViewerOptions(
            scene=args.scene, pipeline=pipeline,
            env=None if args.env == "none" else args.env, size=args.size,
            camera=args.camera, overrides=parse_overrides(args.overrides), vsync=False)
        with Viewer(options) as viewer:
            result = bench_view(viewer, pipeline, args.frames, args.edits)
    if args.format == "json":
        print(json.dumps(result))
        return 0
    print(f"{result['device']}: viewer {result['width']}x{result['height']}, vsync off")
    print(f"  host   {result['host_ms_panels']:.3f} ms/frame with panels, "
          f"{result['host_ms_no_panels']:.3f} ms without")
    for name, ms in result["gpu_ms"].items():
        print(f"  gpu    {name:<20} {ms:8.3f} ms")
    edits = ", ".join(f"{ms:.0f}" for ms in result["edit_to_screen_ms"])
    print(f"  edit of the pipeline file -> recompiled frame on screen: {edits} ms")
    print(f"  recompile and rebuild alone: {result['recompile_ms']:.1f} ms")
    print(f"  switch raster -> PT {result['raster_to_pt_ms']:.0f} ms (first frame included), "
          f"PT -> raster {result['pt_to_raster_ms']:.0f} ms")
    if "denoise_to_screen_ms" in result:
        print(f"  denoise now -> on screen {result['denoise_to_screen_ms']:.0f} ms over "
              f"{result['denoise_frames']} frames; render thread: request "
              f"{result['denoise_request_ms']:.2f} ms, at most "
              f"{result['denoise_monitor_ms_max']:.2f} ms in a frame")
    else:
        print("  denoise: pyoidn is not installed, not measured")
    return 0
