"""The raster path's screen-space effects against the path tracer (issue #12's figures):
FLIP of the raster image against the converged path tracer with GTAO and contact shadows
on and off, and GTAO's ambient occlusion against the path tracer's (pipelines/
reference_ao.yaml: cosine rays to the same radius, binary visibility) as a mean absolute
error over the pixels that show geometry. Scenes: the default scene under its sky and
sun, DamagedHelmet, Suzanne and a machined bracket (tests/screen/scenes.py) in the
studio HDRI. No bake is used.

    python tools/screen_space_vs_reference.py [--size 640x480] [--spp 4096]
        [--ao-spp 1024] [--cases default helmet suzanne part] [--variant PASS.PARAM=V,...]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
REFERENCE_AO = REPO / "pipelines" / "reference_ao.yaml"
OFF = {"gtao": {"enabled": False}, "contact_shadows": {"enabled": False}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--spp", type=int, default=4096, help="reference samples per pixel")
    ap.add_argument("--ao-spp", type=int, default=1024, help="reference AO samples")
    ap.add_argument("--frames", type=int, default=32, help="raster frames (the AO's history)")
    ap.add_argument("--cases", nargs="+", default=["default", "helmet", "suzanne", "part"])
    ap.add_argument("--work", default="/tmp/screen_space_vs_reference")
    ap.add_argument("--variant", action="append", default=[], metavar="PASS.PARAM=V,...",
                    help="also score the raster path with these parameters (repeatable)")
    args = ap.parse_args()
    from himalaya.app.options import parse_override_list
    from himalaya.app.reference_flip import flip_score, reference_radiance
    from himalaya.app.renderer import Renderer
    from himalaya.rhi.context import Context
    from himalaya.scene.environment import LUMINANCE
    from tests.screen.scenes import machine_part

    size = tuple(int(v) for v in args.size.split("x"))
    assets = Path(os.environ.get("HIMALAYA_ASSETS", REPO.parent / "shared" / "assets"))
    studio = str(assets / "hdri" / "studio_small_03_1k.hdr")
    cases: dict[str, tuple[Any, str]] = {
        "default": (None, "sky"),
        "helmet": (assets / "gltf" / "DamagedHelmet" / "DamagedHelmet.glb", studio),
        "suzanne": (assets / "gltf" / "Suzanne" / "Suzanne.gltf", studio),
        "part": (machine_part(Path(args.work)), studio),
    }
    ctx = Context.create(validation=False)
    try:
        for name in args.cases:
            scene, env = cases[name]
            started = time.perf_counter()
            ref = reference_radiance(scene, size=size, spp=args.spp, env=env, ctx=ctx)
            traced = time.perf_counter() - started
            runs: list[tuple[str, dict[str, dict[str, Any]]]] = [("on", {}), ("off", OFF)]
            runs += [(v, parse_override_list(v)) for v in args.variant]
            scores = {}
            brightness: dict[str, float] = {}
            ao = depth = None
            for label, overrides in runs:
                settings = {"aliasing": False} if label == "on" else None
                with Renderer(scene, size=size, env=env, ctx=ctx, bake="none",
                              overrides=overrides, settings=settings) as r:
                    image = r.render_hdr(args.frames)[..., :3]
                    show = r.display_transform()
                    if label == "on":
                        ao = r.executor.readback("ao")[..., 3].astype(np.float64)
                        depth = r.executor.readback("depth")[..., 0]
                scores[label] = flip_score(show(ref), show(image))
                brightness[label] = (image @ LUMINANCE).mean() / (ref @ LUMINANCE).mean() - 1.0
            with Renderer(scene, REFERENCE_AO, size=size, env=None, ctx=ctx,
                          bake="none") as r:
                r.render(args.ao_spp)
                ref_ao = r.executor.readback("ao")
            assert ao is not None and depth is not None
            seen = (ref_ao[..., 1] > 0.5) & (depth > 0.0)
            error = np.abs(ao - ref_ao[..., 0])[seen]
            print(f"{name} ({size[0]}x{size[1]}, reference {args.spp} spp in {traced:.0f} s):"
                  f" FLIP with GTAO and contact shadows {scores['on']} (mean luminance "
                  f"{brightness['on']:+.1%} of the reference's); without {scores['off']} "
                  f"({brightness['off']:+.1%}); GTAO vs traced AO ({args.ao_spp} spp): "
                  f"mean abs error "
                  f"{error.mean():.4f}, bias {(ao - ref_ao[..., 0])[seen].mean():+.4f} over "
                  f"{seen.mean():.0%} of the view", flush=True)
            for v in args.variant:
                print(f"  {name}, {v}: {scores[v]} ({brightness[v]:+.1%})", flush=True)
    finally:
        ctx.destroy()


if __name__ == "__main__":
    main()
