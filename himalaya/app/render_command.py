"""`himalaya render`: render a scene headless through a pipeline and write the image."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from himalaya.app.errors import UsageError
from himalaya.app.options import parse_overrides

if TYPE_CHECKING:
    from himalaya.app.renderer import Renderer


def add_scene_render_arguments(p: argparse.ArgumentParser) -> None:
    from himalaya.app.cli import parse_set, parse_size
    from himalaya.app.renderer import DEFAULT_PIPELINE

    p.add_argument("scene", nargs="?", help="glTF scene (.gltf/.glb); default: built-in scene")
    p.add_argument("--pipeline", default=str(DEFAULT_PIPELINE), help="pipeline YAML file")
    p.add_argument("--size", type=parse_size, default=(1280, 720), help="WxH")
    p.add_argument("--camera", type=int, default=None, help="index of the glTF camera")
    p.add_argument("--env", default="sky",
                   help="environment: an equirect .hdr, 'sky' (procedural daylight) or 'none'")
    p.add_argument("--set", dest="overrides", type=parse_set, action="append", default=[],
                   metavar="PASS.PARAM=VALUE")
    p.add_argument("--bake", default="auto", metavar="auto|none|DIR",
                   help="the scene's bake (himalaya bake) for a pipeline that reads one: "
                        "'auto' finds it by the scene's content hash in "
                        "$XDG_CACHE_HOME/himalaya/bake, 'none' renders without, or a "
                        "bake folder (--out of himalaya bake)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="render headless and write the pipeline's output")
    add_scene_render_arguments(p)
    p.add_argument("--output", required=True,
                   help=".png (display image), .exr (linear HDR before exposure and "
                        "tonemapping) or .npy (raw values of the output)")
    p.add_argument("--frames", type=int, default=1, help="frames to render before writing")
    p.add_argument("--spp", type=int, default=None,
                   help="samples per pixel of an accumulating pipeline (the path tracer "
                        "takes one per frame): the same as --frames")
    p.add_argument("--denoise", action="store_true",
                   help="denoise the path tracer's result with OIDN (albedo and normal "
                        "AOVs as guides) before writing")
    p.add_argument("--resource", help="write this graph resource instead of the first output")
    p.set_defaults(run=run)


def open_renderer(args: argparse.Namespace) -> Renderer:
    from himalaya.app.renderer import Renderer

    env = None if args.env == "none" else args.env
    return Renderer(args.scene, args.pipeline, size=args.size, env=env, camera=args.camera,
                    overrides=parse_overrides(args.overrides), bake=args.bake)


def run(args: argparse.Namespace) -> int:
    from himalaya.app.image_io import check_output, write_image

    frames = args.spp if args.spp is not None else args.frames
    if frames < 1:
        raise UsageError("--frames/--spp must be at least 1")
    exr = args.output.lower().endswith(".exr")
    check_output(args.output)  # before minutes of rendering, not after
    from himalaya.graph.executor import Job

    with open_renderer(args) as r:
        if args.resource is not None and args.resource not in {x.name for x in r.plan.resources}:
            names = ", ".join(sorted(x.name for x in r.plan.resources))
            raise UsageError(f"--resource {args.resource}: the plan has no such resource "
                             f"(it has {names})")
        # a job: a progress bar on a terminal, and persistent images made once it is done
        r.executor.run(Job(frames, name="render"), progress=sys.stderr.isatty())
        notes = r.path_tracing_notes(frames)
        if args.denoise:
            image = r.denoised(exr)
        else:
            image = r.executor.readback(r.hdr_resource() if exr and args.resource is None
                                        else args.resource)
    path = write_image(args.output, image)
    for note in notes:
        print(note)
    print(f"wrote {path} ({image.shape[1]}x{image.shape[0]}, {frames} frame(s))")
    return 0
