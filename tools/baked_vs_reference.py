"""FLIP of the raster path against the converged path tracer, with and without the
scene's bake (issue #11's figures): a closed room lit by an emissive panel, the default
scene under its sky and sun, DamagedHelmet in the studio HDRI. Each scene is baked with
`himalaya bake` (into --work, reused when there), the reference comes from
himalaya.app.reference_flip (cached), and both images go through the raster pipeline's
display transform.

    python tools/baked_vs_reference.py [--size 640x480] [--spp 4096] [--bake-spp 4096]
        [--density 16] [--work DIR] [--cases room default helmet] [--no-denoise]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--spp", type=int, default=4096, help="reference samples per pixel")
    ap.add_argument("--bake-spp", type=int, default=4096)
    ap.add_argument("--density", type=float, default=16.0,
                    help="lightmap texels per metre (DamagedHelmet, a metre across: 4x)")
    ap.add_argument("--work", default="/tmp/baked_vs_reference")
    ap.add_argument("--cases", nargs="+", default=["room", "default", "helmet"])
    ap.add_argument("--no-denoise", action="store_true", help="bake without OIDN")
    ap.add_argument("--variant", action="append", default=[], metavar="PASS.PARAM=V,...",
                    help="also score the bake with these raster parameters (repeatable)")
    args = ap.parse_args()
    import os

    from himalaya.app.cli import main as cli
    from himalaya.app.options import parse_override_list
    from himalaya.app.reference_flip import flip_score, reference_radiance
    from himalaya.app.renderer import Renderer
    from himalaya.rhi.context import Context
    from tests.baked.rooms import room

    size = tuple(int(v) for v in args.size.split("x"))
    work = Path(args.work)
    assets = Path(os.environ.get("HIMALAYA_ASSETS", REPO.parent / "shared" / "assets"))
    cases = {
        "room": (lambda: room(work / "scenes"), "none"),
        "default": (lambda: None, "sky"),
        "helmet": (lambda: next((assets / "gltf" / "DamagedHelmet").rglob("*.glb")),
                   str(assets / "hdri" / "studio_small_03_1k.hdr")),
    }
    ctx = Context.create(validation=False)
    try:
        for name in args.cases:
            make, env = cases[name]
            scene = make()
            density = args.density * (4.0 if name == "helmet" else 1.0)
            out = work / f"bake_{name}_{args.bake_spp}_{density:g}"
            started = time.perf_counter()
            if not (out / "manifest.json").exists():
                flags = ["--no-denoise"] if args.no_denoise else []
                argv = ["bake", *([str(scene)] if scene is not None else []), "--env", env,
                        "--spp", str(args.bake_spp), "--texel-density", str(density),
                        "--out", str(out), *flags]
                assert cli(argv) == 0
            baked = time.perf_counter() - started
            environment = None if env == "none" else env
            started = time.perf_counter()
            ref = reference_radiance(scene, size=size, spp=args.spp, env=environment, ctx=ctx)
            traced = time.perf_counter() - started
            scores = {}
            runs = [("with", out, {}), ("without", "none", {})]
            runs += [(variant, out, parse_override_list(variant)) for variant in args.variant]
            for label, bake, overrides in runs:
                with Renderer(scene, size=size, env=environment, ctx=ctx, bake=bake,
                              overrides=overrides) as r:
                    image = r.render_hdr(2)[..., :3]
                    show = r.display_transform()
                scores[label] = flip_score(show(ref), show(image))
            print(f"{name} ({size[0]}x{size[1]}, bake {args.bake_spp} spp at "
                  f"{density:g} texels/m in {baked:.0f} s, reference {args.spp} spp in "
                  f"{traced:.0f} s): with the bake {scores['with']}; without "
                  f"{scores['without']}", flush=True)
            for variant in args.variant:
                print(f"  {name} with the bake, {variant}: {scores[variant]}", flush=True)
    finally:
        ctx.destroy()


if __name__ == "__main__":
    main()
