"""`himalaya render`: render a pipeline headless and write its output."""

from __future__ import annotations

import argparse

from himalaya.app.errors import UsageError
from himalaya.app.options import add_scene_arguments, parse_overrides, scene_features


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.cli import parse_set, parse_size

    p = sub.add_parser("render", help="render headless and write the pipeline's output")
    p.add_argument("--pipeline", required=True, help="pipeline YAML file")
    p.add_argument("--output", required=True, help="image file: .png (display) or .npy (raw)")
    p.add_argument("--size", type=parse_size, default=(1280, 720), help="WxH")
    p.add_argument("--frames", type=int, default=1, help="frames to render before writing")
    p.add_argument("--resource", help="write this graph resource instead of the first output")
    add_scene_arguments(p)
    p.add_argument("--set", dest="overrides", type=parse_set, action="append", default=[],
                   metavar="PASS.PARAM=VALUE")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from himalaya.app.headless import render_pipeline
    from himalaya.app.image_io import write_image

    if args.frames < 1:
        raise UsageError("--frames must be at least 1")
    image = render_pipeline(
        args.pipeline,
        size=args.size,
        frames=args.frames,
        overrides=parse_overrides(args.overrides),
        features=scene_features(args.scene, args.features),
        output=args.resource,
    )
    path = write_image(args.output, image)
    print(f"wrote {path} ({image.shape[1]}x{image.shape[0]}, {args.frames} frame(s))")
    return 0
