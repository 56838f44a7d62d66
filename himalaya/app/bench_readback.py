"""`himalaya bench readback`: what reading the path tracer's accumulation back costs the
render thread: the blocking readback right after a frame (which waits for that frame)
against ``Executor.read_later`` (a request after the frame, a pick-up of the finished
copies in place a frame later), as the viewer's denoise and rejected-sample count do."""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any


def add_parser(bsub: argparse._SubParsersAction) -> None:
    from himalaya.app.bench_frame import PT_PIPELINE
    from himalaya.app.render_command import add_scene_render_arguments

    p = bsub.add_parser("readback", help="render-thread ms of the path tracer's AOV "
                                         "readback: blocking against read_later")
    add_scene_render_arguments(p)
    p.set_defaults(pipeline=str(PT_PIPELINE), size=(1280, 720))
    p.add_argument("--repeat", type=int, default=3, help="measurements of each (median)")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(run=run)


def bench_readback(renderer: Any, repeat: int) -> dict[str, Any]:
    from himalaya.app.pt_output import rejected_samples

    ex = renderer.executor
    images = renderer.path_tracing_images()
    ex.render(3)
    blocking, request, pickup = [], [], []
    for _ in range(repeat):
        ex.render_frame()
        t0 = time.perf_counter()
        renderer.path_tracing_aovs()
        blocking.append((time.perf_counter() - t0) * 1e3)
        ex.render_frame()
        t0 = time.perf_counter()
        later = ex.read_later(list(images.values()))
        request.append((time.perf_counter() - t0) * 1e3)
        ex.render_frame()
        later.wait()  # outside the timing: a viewer polls ready() instead
        t0 = time.perf_counter()
        views = later.views()
        rejected_samples(views[images["radiance"]], 1)
        pickup.append((time.perf_counter() - t0) * 1e3)
        later.release()
    w, h = ex.plan.viewport
    return {"width": w, "height": h, "device": renderer.ctx.caps.device_name,
            "blocking_ms": statistics.median(blocking),
            "read_later_request_ms": statistics.median(request),
            "read_later_pickup_ms": statistics.median(pickup)}


def run(args: argparse.Namespace) -> int:
    from himalaya.app.bench_frame import path_tracing_renderer
    from himalaya.app.options import parse_overrides

    with path_tracing_renderer(args, parse_overrides(args.overrides)) as r:
        out = bench_readback(r, args.repeat)
    if args.format == "json":
        print(json.dumps(out))
        return 0
    print(f"{out['device']}: path tracer's radiance, albedo and normal at "
          f"{out['width']}x{out['height']}, render-thread ms (median of {args.repeat})")
    print(f"  blocking readback right after a frame  {out['blocking_ms']:9.2f} ms")
    print(f"  read_later request                     {out['read_later_request_ms']:9.2f} ms")
    print(f"  read_later pick-up (views, rejected)   {out['read_later_pickup_ms']:9.2f} ms")
    return 0
