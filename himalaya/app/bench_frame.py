"""`himalaya bench frame`: host milliseconds per frame and GPU milliseconds per pass.

Host time runs from the start of a frame to the return of its submit, with the wait for
the GPU (a frame slot coming free) and the timestamp read-back outside the measurement.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from himalaya.scene.scene_data import Instance, SceneData

PT_PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"


def replicate(scene: SceneData, copies: int) -> SceneData:
    """The scene with every instance repeated ``copies`` times side by side, to show
    that host time per frame does not grow with the object count."""
    if copies <= 1:
        return scene
    lo, hi = scene.bounds()
    step = float(max(hi - lo)) * 1.1 or 1.0
    grid = int(np.ceil(np.sqrt(copies)))
    instances = []
    for k in range(copies):
        offset = np.eye(4)
        offset[0, 3], offset[2, 3] = (k % grid) * step, (k // grid) * step
        instances.extend(Instance(i.mesh, offset @ i.transform, i.name) for i in scene.instances)
    return replace(scene, instances=instances)


def add_parser(bsub: argparse._SubParsersAction) -> None:
    from himalaya.app.render_command import add_scene_render_arguments

    p = bsub.add_parser("frame", help="host ms per frame and GPU ms per pass")
    add_scene_render_arguments(p)
    p.add_argument("--frames", type=int, default=200, help="frames to measure")
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--replicate", type=int, default=1,
                   help="repeat every instance this many times")
    p.add_argument("--ui", action="store_true",
                   help="end the frame with the viewer's ImGui overlay drawing ImGui's demo "
                        "window (host time then includes building the UI and recording it)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def add_pt_parser(bsub: argparse._SubParsersAction) -> None:
    from himalaya.app.render_command import add_scene_render_arguments

    p = bsub.add_parser("pt", help="path-tracing throughput: million paths per second")
    add_scene_render_arguments(p)
    p.set_defaults(pipeline=str(PT_PIPELINE), size=(256, 256))
    p.add_argument("--frames", type=int, default=32, help="frames (one path per pixel)")
    p.add_argument("--warmup", type=int, default=4)
    p.add_argument("--max-bounces", type=int, default=8)
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run_pt)


@contextlib.contextmanager
def path_tracing_renderer(args: argparse.Namespace,
                          overrides: dict[str, dict[str, object]]) -> Iterator[Any]:
    """A Renderer of the command line's scene and pipeline, which must path trace."""
    from himalaya.app.errors import UsageError
    from himalaya.app.renderer import Renderer

    env = None if args.env == "none" else args.env
    with Renderer(args.scene, args.pipeline, size=args.size, env=env, camera=args.camera,
                  overrides=overrides, bake=args.bake) as r:
        if r.path_tracer() is None:
            raise UsageError(f"{args.pipeline} has no path-tracing pass")
        yield r


def run_pt(args: argparse.Namespace) -> int:
    from himalaya.app.options import parse_overrides

    overrides = parse_overrides(args.overrides)
    overrides.setdefault("trace", {})["max_bounces"] = args.max_bounces
    with path_tracing_renderer(args, overrides) as r:
        pt = r.path_tracer()
        result = bench_frame(r, args.frames, args.warmup)
    ms = result["gpu_ms"][pt.name]  # type: ignore[index]
    w, h = result["width"], result["height"]
    out = {
        "mpaths_per_s": w * h / (ms * 1e-3) / 1e6,  # type: ignore[operator]
        "width": w, "height": h, "max_bounces": args.max_bounces,
        "trace_ms_median": ms, "device": result["device"],
    }
    if args.format == "json":
        print(json.dumps(out))
    else:
        print(f"{out['device']}: {w}x{h}, max {args.max_bounces} bounces: "
              f"{out['mpaths_per_s']:.2f} Mpaths/s ({ms:.3f} ms per frame of one path "
              "per pixel)")
    return 0


def bench_frame(renderer: object, frames: int, warmup: int,
                before_frame: Callable[[], None] | None = None) -> dict[str, object]:
    """``before_frame``: host work that belongs to every frame (building a UI), timed."""
    ex = renderer.executor  # type: ignore[attr-defined]
    for _ in range(warmup):
        if before_frame is not None:
            before_frame()
        ex.render_frame()
    host = []
    gpu: dict[str, list[float]] = {}
    for _ in range(frames):
        ex.wait_for_next_slot()
        for name, ms in ex.read_timings().items():
            gpu.setdefault(name, []).append(ms)
        t0 = time.perf_counter()
        if before_frame is not None:
            before_frame()
        ex.render_frame()
        host.append(time.perf_counter() - t0)
    ex.wait_idle()
    stats = renderer.gpu_scene.stats()  # type: ignore[attr-defined]
    return {
        "host_ms_median": statistics.median(host) * 1e3,
        "gpu_ms": {name: statistics.median(v) for name, v in gpu.items()},
        "gpu_ms_total": sum(statistics.median(v) for v in gpu.values()),
        "frames": frames,
        "width": ex.plan.viewport[0],
        "height": ex.plan.viewport[1],
        "instances": stats.instances,
        "draws": stats.draws,
        "triangles": stats.triangles,
        "device": renderer.ctx.caps.device_name,  # type: ignore[attr-defined]
    }


@contextlib.contextmanager
def _demo_ui(size: tuple[int, int]) -> Iterator[tuple[Callable, Callable[[], None]]]:
    """The viewer's overlay after the pipeline, into an offscreen image, drawing ImGui's
    demo window: the cost of the UI without a window."""
    from imgui_bundle import imgui

    from himalaya.app.viewer.compose import compose
    from himalaya.passes.ui.imgui_backend import configure_io

    context = imgui.create_context()
    io = imgui.get_io()
    io.set_ini_filename(None)
    configure_io(io)
    io.display_size = imgui.ImVec2(*size)
    io.delta_time = 1 / 60

    def frame() -> None:
        imgui.new_frame()
        imgui.set_next_window_size(imgui.ImVec2(520, 640), imgui.Cond_.always)
        imgui.show_demo_window()
        imgui.render()

    def compose_ui(doc: Any) -> Any:
        return compose(doc, target_format="rgba8")

    try:
        yield compose_ui, frame
    finally:
        imgui.destroy_context(context)


def run(args: argparse.Namespace) -> int:
    from himalaya.app.options import parse_overrides
    from himalaya.app.renderer import Renderer, load_scene

    scene = replicate(load_scene(args.scene), args.replicate)
    env = None if args.env == "none" else args.env
    with contextlib.ExitStack() as stack:
        compose, before_frame = None, None
        if args.ui:
            compose, before_frame = stack.enter_context(_demo_ui(args.size))
        r = stack.enter_context(Renderer(
            scene, args.pipeline, size=args.size, env=env, camera=args.camera,
            overrides=parse_overrides(args.overrides), compose=compose, bake=args.bake))
        if args.ui:
            from himalaya.passes.ui.imgui_backend import shutdown

            stack.callback(shutdown, r.ctx)  # the overlay's textures, before the context
        result = bench_frame(r, args.frames, args.warmup, before_frame)
    if args.format == "json":
        print(json.dumps(result))
        return 0
    print(f"{result['device']}: {result['width']}x{result['height']}, "
          f"{result['instances']} instances, {result['draws']} draws, "
          f"{result['triangles']} triangles")
    print(f"  host   {result['host_ms_median']:.3f} ms/frame (median of {args.frames})")
    for name, ms in result["gpu_ms"].items():  # type: ignore[union-attr]
        print(f"  gpu    {name:<20} {ms:8.3f} ms")
    print(f"  gpu    {'total':<20} {result['gpu_ms_total']:8.3f} ms")
    return 0
