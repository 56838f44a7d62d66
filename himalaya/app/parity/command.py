"""`himalaya parity`: does the raster path see the scene the path tracer sees?"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.cli import parse_size
    from himalaya.app.parity.render import PATH_TRACER, RASTER

    p = sub.add_parser(
        "parity", help="compare the first surfaces the raster path and the path tracer see")
    p.add_argument("scene", nargs="?", help="glTF scene (.gltf/.glb); default: built-in scene")
    p.add_argument("--raster", default=str(RASTER), help="raster pipeline YAML file")
    p.add_argument("--path-tracer", default=str(PATH_TRACER), help="path-tracing pipeline YAML")
    p.add_argument("--size", type=parse_size, default=(256, 256), help="WxH")
    p.add_argument("--camera", type=int, default=None, help="index of the glTF camera")
    p.add_argument("--out", default="out/parity", help="folder for mismatch.png")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from himalaya.app.image_io import write_image
    from himalaya.app.parity.compare import AGREEMENT, compare_first_hits
    from himalaya.app.parity.render import render_first_hits

    raster, pt, materials = render_first_hits(
        args.scene, size=args.size, camera=args.camera, raster=args.raster,
        path_tracer=args.path_tracer)
    report = compare_first_hits(raster, pt, materials)
    print(report.summary())
    path = write_image(Path(args.out) / "mismatch.png", report.mismatch_image())
    failures = report.failures()
    print(f"wrote {path}: raster albedo, path-traced albedo, then one panel per check "
          "(green: agree, red: differ, black: not compared)")
    if failures:
        print(f"the paths disagree (below {100 * AGREEMENT:.0f} %): " + "; ".join(failures))
        return 1
    print("the paths see the same scene")
    return 0
