"""`himalaya bake`: a static scene's lightmaps and reflection probes, path-traced on the
GPU through pipelines/bake.yaml as a job, written as KTX2 atlas pages, prefiltered probe
cubemaps and a manifest."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from himalaya.app.bake_shards import parse_shard
from himalaya.app.errors import UsageError

BAKE_PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "bake.yaml"
# the accumulation an interrupted bake leaves in its checkpoint: the lightmap pages' and
# the probes' (where the pipeline captures probes)
ACCUMULATING = ("lm_irradiance", "lm_sh_r", "lm_sh_g", "lm_sh_b", "lm_backface")
PROBE_ACCUMULATING = ("probe_radiance", "probe_hits")
# what is read back after the last sample: graph resource -> image name in the bake
READ = {"lightmap_irradiance": "irradiance", "lightmap_sh_r": "sh_r", "lightmap_sh_g": "sh_g",
        "lightmap_sh_b": "sh_b", "lm_backface": "backface", "lm_normal": "normal"}


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.cli import parse_set

    p = sub.add_parser("bake", help="bake the scene's lightmaps (path-traced) into KTX2 "
                                    "atlas pages and a manifest")
    p.add_argument("scene", nargs="?", help="glTF scene (.gltf/.glb); default: built-in scene")
    p.add_argument("--pipeline", default=str(BAKE_PIPELINE), help="bake pipeline YAML file")
    p.add_argument("--spp", type=int, default=64, help="samples per texel (default 64)")
    p.add_argument("--texel-density", type=float, default=None,
                   help="lightmap texels per metre (default: the pipeline's setting "
                        "lightmap_texel_density, 16)")
    p.add_argument("--padding", type=int, default=None,
                   help="texels between charts (default: lightmap_padding, 2)")
    p.add_argument("--page-size", type=int, default=None,
                   help="atlas page width and height in texels (default: "
                        "lightmap_page_size, 1024)")
    p.add_argument("--probes", default="auto", metavar="auto|FILE",
                   help="reflection probes: 'auto' (a grid over the scene, thinned where "
                        "empty; the pipeline's settings probe_spacing and probe_max) or a "
                        "YAML file (probes: [{position: [x, y, z], box: {min: [..], "
                        "max: [..]}}], box optional)")
    p.add_argument("--probe-size", type=int, default=None,
                   help="face size of the probe cubes in texels, a power of 2 (default: "
                        "the pipeline's setting probe_face_size, 64)")
    p.add_argument("--env", default="sky",
                   help="environment: an equirect .hdr, 'sky' (procedural daylight) or 'none'")
    p.add_argument("--format", choices=("bc6h", "rgba16f", "rgba32f"), default="bc6h",
                   help="texel format of the irradiance pages and the probe cubes: BC6H "
                        "(compressed, encoded on the GPU; the default) or float (rgba16f "
                        "is raised to rgba32f for a page past half-float range); the "
                        "signed harmonics are rgba16f in all but rgba32f")
    p.add_argument("--no-denoise", dest="denoise", action="store_false",
                   help="leave the irradiance as path-traced (default: OIDN with the charts "
                        "and normals as guides)")
    p.add_argument("--resume", action="store_true",
                   help="go on from the checkpoint an interrupted bake (Ctrl-C) left beside "
                        "the output folder, if it is of this scene and these settings")
    p.add_argument("--set", dest="overrides", type=parse_set, action="append", default=[],
                   metavar="PASS.PARAM=VALUE",
                   help="a pass parameter, e.g. integrate.max_bounces=4 or integrate.clamp=1e5")
    p.add_argument("--shard", metavar="I/N",
                   help="bake only part I of N of the samples, into a shard file beside the "
                        "output folder (another run, GPU or machine bakes the others)")
    p.add_argument("--merge", action="store_true",
                   help="put the N shards of this bake together and write it")
    p.add_argument("--ray", metavar="ADDRESS",
                   help="bake the shards as Ray tasks, one GPU each, and merge them here "
                        "(himalaya[cluster]): 'local' starts Ray on this machine, else a "
                        "ray.init address such as 'auto' or 'ray://host:10001' (the scene "
                        "file must be at the same path on the workers)")
    p.add_argument("--shards", type=int, default=None,
                   help="with --ray: how many shards (default: the cluster's GPUs; 2 for "
                        "--ray local)")
    p.add_argument("--out", help="output folder (default: the cache, "
                                 "$XDG_CACHE_HOME/himalaya/bake/<scene content hash>)")
    p.set_defaults(run=run)


@dataclass(frozen=True)
class BakeSetup:
    scene_hash: str
    uv: Any  # LightmapUVParams
    capture: Any  # ProbeCaptureParams, None where the pipeline captures no probes
    prepared: Any  # SceneData with lightmap UVs, its layout and its probes
    out: Path
    env: str | None
    key: str  # what checkpoints and shards must share with the bake that uses them

    def accumulating(self) -> dict[str, tuple[int, int]]:
        """The resources that accumulate samples, with their (layers, size): pages of the
        layout, six faces per probe."""
        layout = self.prepared.lightmap
        out = dict.fromkeys(ACCUMULATING, (layout.pages, layout.page_size))
        if self.prepared.probes:
            out.update(dict.fromkeys(PROBE_ACCUMULATING, (6 * len(self.prepared.probes),
                                                          self.capture.face_size)))
        return out

    def settings(self) -> dict[str, Any]:
        """What the bake gives the pipeline besides the scene's own settings."""
        return {} if self.capture is None else {"probe_face_size": self.capture.face_size}


def run(args: argparse.Namespace) -> int:
    if args.spp < 1:
        raise UsageError("--spp must be at least 1")
    if args.resume and (args.shard or args.merge):
        raise UsageError("--resume goes on from an interrupted one-shot bake; a shard is "
                         "baked again instead")
    if args.shard and args.merge:
        raise UsageError("--shard bakes one part, --merge puts the parts together: one at "
                         "a time")
    if args.ray and (args.shard or args.merge or args.resume):
        raise UsageError("--ray bakes every shard and merges them: without --shard, "
                         "--merge or --resume")
    if args.shards is not None and (not args.ray or args.shards < 1):
        raise UsageError("--shards N (N >= 1) goes with --ray")
    setup = _setup(args)
    if args.denoise and not args.shard:
        _check_denoiser()  # before the bake, not after it
    if args.ray:
        from himalaya.app.bake_cluster import bake_shards_on_ray

        bake_shards_on_ray(args, setup.out, args.shards)
        return _merge(args, setup)
    if args.merge:
        return _merge(args, setup)
    if args.shard:
        return _bake_shard(args, setup, *parse_shard(args.shard))
    return _bake(args, setup)


def _check_denoiser() -> None:
    from himalaya.scene.denoise import available

    if not available():
        raise UsageError("denoising needs the pyoidn package (Intel Open Image Denoise), "
                         "which is not installed: pip install pyoidn, or bake with "
                         "--no-denoise")


def _setup(args: argparse.Namespace) -> BakeSetup:
    from himalaya.app.pipeline_needs import lightmap_uv_params, probe_capture_params
    from himalaya.app.renderer import load_scene
    from himalaya.scene.bake_store import default_bake_dir
    from himalaya.scene.content_hash import scene_content_hash
    from himalaya.scene.lightmap.layout import prepare_lightmap_uvs

    # the flags over --set settings.NAME=VALUE over the pipeline file's settings
    flags = {**_cli_settings(args), **{k: v for k, v in {
        "lightmap_texel_density": args.texel_density, "lightmap_padding": args.padding,
        "lightmap_page_size": args.page_size, "probe_face_size": args.probe_size}.items()
        if v is not None}}
    uv = lightmap_uv_params(args.pipeline, flags,
                            name_of=lambda knob: "--" + knob.replace("_", "-"))
    if uv is None:
        raise UsageError(f"{args.pipeline}: no pass of it places lightmap texels (it is not "
                         "a bake pipeline)")
    scene = load_scene(args.scene)
    scene_hash = scene_content_hash(scene)
    prepared = prepare_lightmap_uvs(scene, uv).scene
    assert prepared.lightmap is not None
    if prepared.lightmap.pages == 0:
        raise UsageError(f"{args.scene or 'the built-in scene'}: no instance has surface "
                         "area to lay lightmap texels on")
    capture = probe_capture_params(
        args.pipeline, flags, name_of=lambda knob: "--probe-size" if knob == "face_size"
        else f"setting probe_{knob}")
    prepared = _with_probes(args, prepared)
    env = None if args.env == "none" else args.env
    if env is None and "emissive" not in scene.features():
        print("note: the scene has no environment and no emissive surfaces, so the "
              "lightmaps are black (the sun and punctual lights are lit in real time; "
              "only their bounces are baked)")
    out = Path(args.out) if args.out else default_bake_dir(scene_hash)
    return BakeSetup(scene_hash, uv, capture, prepared, out, env,
                     _bake_key(scene_hash, uv, capture, prepared.probes, args))


def _with_probes(args: argparse.Namespace, prepared: Any) -> Any:
    """The prepared scene with its reflection probes: the grid's, as any entry point
    places them, or the file's (none where the pipeline captures no probes)."""
    from himalaya.app.pipeline_needs import probe_placement_params, with_probes

    if args.probes == "auto":
        return with_probes(prepared, args.pipeline, _cli_settings(args))
    if probe_placement_params(args.pipeline, _cli_settings(args)) is None:
        raise UsageError(f"--probes {args.probes}: {args.pipeline} captures no reflection "
                         "probes")
    from himalaya.scene.probes.probe_file import read_probe_file

    return replace(prepared, probes=read_probe_file(args.probes))


def _bake(args: argparse.Namespace, setup: BakeSetup) -> int:
    from himalaya.scene.bake_store import checkpoint_path, read_checkpoint, write_checkpoint

    layout = setup.prepared.lightmap
    checkpoint = checkpoint_path(setup.out)
    done, earlier = 0, 0.0
    seed = None
    if args.resume:
        found = read_checkpoint(checkpoint, setup.key)
        if found is None:
            print(f"no checkpoint of this bake at {checkpoint}: baking from the start")
        else:
            done, earlier, seed = found
            if done >= args.spp:
                raise UsageError(f"the checkpoint holds {done} samples per texel; --spp "
                                 f"{args.spp} asks for no more")
            print(f"resuming after {done} of {args.spp} samples per texel")
    with _renderer(args, setup) as r:
        if seed is not None:
            r.executor.seed_history(seed, done)
        started = time.perf_counter()
        try:
            _run_job(r, args.spp - done, layout)
        except KeyboardInterrupt:
            r.executor.wait_idle()
            samples = int(r.executor.accumulated_frames)
            write_checkpoint(checkpoint, setup.key, samples,
                             earlier + time.perf_counter() - started, _accumulation(r, setup))
            print(f"interrupted after {samples} of {args.spp} samples per texel: the "
                  f"checkpoint is {checkpoint}; the same command with --resume goes on",
                  file=sys.stderr)
            return 130
        r.executor.wait_idle()  # the time to the last sample done, not submitted
        seconds = earlier + time.perf_counter() - started
        _finish(args, setup, r, seconds, r.ctx.caps.device_name)
    checkpoint.unlink(missing_ok=True)
    return 0


def _bake_shard(args: argparse.Namespace, setup: BakeSetup, index: int, count: int) -> int:
    from himalaya.app.bake_shards import Shard, sample_range, shard_file, write_shard

    layout = setup.prepared.lightmap
    first, end = sample_range(index, count, args.spp)
    if first == end:
        raise UsageError(f"--shard {index}/{count} of --spp {args.spp} holds no samples")
    with _renderer(args, setup) as r:
        # start at sample `first` with nothing accumulated: the shard's own samples only
        zeros = {name: np.zeros((layers, size, size, 4), np.float32)
                 for name, (layers, size) in setup.accumulating().items()}
        r.executor.seed_history(zeros, first)
        started = time.perf_counter()
        _run_job(r, end - first, layout)
        r.executor.wait_idle()
        seconds = time.perf_counter() - started
        shard = Shard(index, count, first, end - first, seconds, r.ctx.caps.device_name,
                      _accumulation(r, setup))
    path = shard_file(setup.out, index, count)
    write_shard(path, _shard_key(setup, args), shard)
    print(f"wrote shard {index}/{count} (samples {first}-{end - 1}) to {path}; once all "
          f"{count} are there, the same command with --merge instead of --shard writes "
          "the bake")
    return 0


def _merge(args: argparse.Namespace, setup: BakeSetup) -> int:
    import shutil

    from himalaya.app.bake_shards import merge, read_shards, shards_dir
    from himalaya.graph.executor import Job

    shards = read_shards(setup.out, _shard_key(setup, args), args.spp)
    # the integration only carries the merged accumulation over; the dilation runs on it
    overrides = _overrides(args)
    overrides.setdefault("integrate", {})["target_samples"] = args.spp
    if setup.prepared.probes:
        overrides.setdefault("probes", {})["target_samples"] = args.spp
    with _renderer(args, setup, overrides) as r:
        threshold = float(r.executor.pass_params("integrate").backface_threshold)
        r.executor.seed_history(merge(shards, threshold), args.spp)
        # a job, not a plain frame: its outputs are read back before the plan drops the
        # G-buffer's writers (a plain frame that makes persistent images rebuilds at once)
        r.executor.run(Job(1, name="merge"), progress=False)
        devices = ", ".join(sorted({s.device for s in shards}))
        _finish(args, setup, r, sum(s.seconds for s in shards), devices)
    shutil.rmtree(shards_dir(setup.out), ignore_errors=True)
    return 0


def _finish(args: argparse.Namespace, setup: BakeSetup, r: Any, seconds: float,
            device: str) -> None:
    """Read the pages and probes back, denoise, stitch, prefilter, write the bake folder
    and say so."""
    from himalaya.app.bake_files import bake_files
    from himalaya.scene.bake_store import write_bake

    layout = setup.prepared.lightmap
    pages, masks = [], []
    for page in range(layout.pages):
        images = {key: r.executor.readback(resource, layer=page)
                  for resource, key in READ.items()}
        covered, valid = texel_masks(images.pop("backface"))
        normal = images.pop("normal")
        if args.denoise:
            from himalaya.scene.lightmap.denoise_atlas import denoise_page

            images["irradiance"] = denoise_page(images["irradiance"], normal, covered)
        pages.append(images)
        masks.append((int(covered.sum()), int(valid.sum())))
    from himalaya.scene.lightmap.seams import find_seams, stitch_pages

    integrate = r.executor.pass_params("integrate")
    radius = int(r.executor.pass_params("dilate").radius)
    # after OIDN, which filters each chart on its own and would open the seams again; the
    # gutters filled from texels the stitch moved are filled again
    pages = stitch_pages(pages, find_seams(setup.prepared), radius)
    manifest = _manifest(args, setup.uv, setup.scene_hash, layout, pages, masks, seconds,
                         device, int(integrate.max_bounces), float(integrate.clamp), radius)
    if args.format == "bc6h":
        from himalaya.scene.bake_store import HALF_MAX

        bright = sum(int((p["irradiance"][..., :3] > HALF_MAX).any(axis=-1).sum())
                     for p in pages)
        if bright:
            print(f"note: {bright} texel(s) hold more irradiance than BC6H can (65504 "
                  "W/m², the half-float range): clamped there; --format rgba32f keeps "
                  "them", file=sys.stderr)
    probes: list[list[np.ndarray]] = []
    if setup.prepared.probes:
        records, probe_settings, probes = _finish_probes(setup, r, args.format)
        manifest = manifest.model_copy(update={"probes": records,
                                               "probe_settings": probe_settings})
    write_bake(setup.out, manifest, bake_files(r.ctx, manifest, pages, probes))
    valid = sum(p.valid_texels for p in manifest.pages)
    kept = f", {len(probes)} reflection probe(s)" if setup.prepared.probes else ""
    print(f"wrote {setup.out}: {layout.pages} page(s) of {layout.page_size}², {valid} "
          f"texels{kept}, {args.spp} samples per texel in {seconds:.1f} s")


def _finish_probes(setup: BakeSetup, r: Any,
                   fmt: str) -> tuple[list[Any], Any, list[list[np.ndarray]]]:
    """The probes' records, settings and prefiltered mips: those inside geometry left
    out (and said so), the others' parallax boxes measured."""
    from himalaya.scene.bake_store import ProbeRecord, ProbeSettings, probe_file
    from himalaya.scene.probes.prefilter import prefilter_probes
    from himalaya.scene.probes.proxy import measure_probes

    probes, capture = setup.prepared.probes, setup.capture
    n = capture.face_size
    shape = (len(probes), 6, n, n, 4)
    radiance = _all_pages(r, "probe_radiance", 6 * len(probes)).reshape(shape)
    hits = _all_pages(r, "probe_hits", 6 * len(probes)).reshape(shape)
    params = r.executor.pass_params("probes")
    measured = measure_probes(probes, hits, setup.prepared.bounds(),
                              float(params.backface_threshold))
    kept = [i for i, m in enumerate(measured) if m.valid]
    left_out = len(probes) - len(kept)
    if left_out:
        where = ", ".join(f"{i} at ({', '.join(f'{c:.3g}' for c in probes[i].position)})"
                          for i, m in enumerate(measured) if not m.valid)
        print(f"note: {left_out} of {len(probes)} reflection probes are inside geometry "
              f"(their rays see the back of surfaces) and are left out: {where}",
              file=sys.stderr)
    mips = [] if not kept else prefilter_probes(r.ctx, radiance[kept], capture.chain_mips,
                                                capture.filter_samples)
    per_probe = [[level[k] for level in mips] for k in range(len(kept))]
    records = []
    for index, i in enumerate(kept):
        m = measured[i]
        assert m.probe.box is not None
        records.append(ProbeRecord(
            index=index, file=probe_file(index), format="bc6h" if fmt == "bc6h" else "rgba16f",
            position=m.probe.position,
            box_min=m.probe.box[0], box_max=m.probe.box[1], origin=m.probe.origin,
            open_faces=m.probe.open_faces,
            backface_share=round(m.backface_share, 6)))
    settings = ProbeSettings(face_size=n, mips=capture.chain_mips,
                             filter_samples=capture.filter_samples,
                             max_bounces=int(params.max_bounces), clamp=float(params.clamp),
                             backface_threshold=float(params.backface_threshold),
                             placed=len(probes), left_out=left_out)
    return records, settings, per_probe


def _renderer(args: argparse.Namespace, setup: BakeSetup,
              overrides: dict[str, dict[str, object]] | None = None) -> Any:
    """The bake pipeline on the prepared scene (the viewport does not matter: the
    images are pages)."""
    from himalaya.app.renderer import Renderer

    return Renderer(setup.prepared, args.pipeline, size=(64, 64), env=setup.env,
                    overrides=_overrides(args) if overrides is None else overrides,
                    settings=setup.settings())


def texel_masks(backface: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(covered, valid) of a page from its back-face image: r the back-face share, g 1
    for a texel that counts (on a surface, not inside geometry); zero where no surface."""
    valid = backface[..., 1] > 0.5
    return valid | (backface[..., 0] > 0.0), valid


def _accumulation(r: Any, setup: BakeSetup) -> dict[str, np.ndarray]:
    return {name: _all_pages(r, name, layers)
            for name, (layers, _) in setup.accumulating().items()}


def _cli_settings(args: argparse.Namespace) -> dict[str, Any]:
    return dict(_overrides(args).get("settings", {}))


def _overrides(args: argparse.Namespace) -> dict[str, dict[str, object]]:
    from himalaya.app.options import parse_overrides

    return parse_overrides(args.overrides)


def _all_pages(r: Any, resource: str, layers: int) -> np.ndarray:
    return np.stack([r.executor.readback(resource, layer=layer) for layer in range(layers)])


def _bake_key(scene_hash: str, uv: Any, capture: Any, probes: Any,
              args: argparse.Namespace) -> str:
    """What a checkpoint must share with the bake that resumes it."""
    import hashlib

    pipeline = Path(args.pipeline).read_bytes()
    text = json.dumps([scene_hash, uv.model_dump(),
                       None if capture is None else capture.model_dump(),
                       [asdict(p) for p in probes], args.env, sorted(args.overrides),
                       hashlib.sha256(pipeline).hexdigest()], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _shard_key(setup: BakeSetup, args: argparse.Namespace) -> str:
    """A shard also shares the split of the samples: --spp."""
    return f"{setup.key}/spp{args.spp}"


def _run_job(r: Any, spp: int, layout: Any) -> None:
    from himalaya.graph.executor import Job

    texels = sum(p.width * p.height for p in layout.placements if p is not None)

    def rate(run: Any) -> str | None:
        per_s = run.rate()
        return None if per_s is None else f"{per_s * texels / 1e6:.2f} Mtexel·samples/s"

    r.executor.run(Job(spp, name="bake"), progress=sys.stderr.isatty(), describe=rate)


def _manifest(args: argparse.Namespace, uv: Any, scene_hash: str, layout: Any,
              pages: list[dict[str, np.ndarray]], masks: list[tuple[int, int]],
              seconds: float, device: str, max_bounces: int, clamp: float,
              radius: int) -> Any:
    from himalaya.scene.bake_store import (
        BakeManifest,
        BakeSettings,
        PageRecord,
        PlacementRecord,
        page_files,
        page_formats,
    )

    records = [PageRecord(index=index, files=page_files(index),
                          formats=page_formats(images, args.format), covered_texels=covered,
                          valid_texels=valid)
               for index, (images, (covered, valid)) in enumerate(zip(pages, masks,
                                                                      strict=True))]
    placements = [None if p is None else PlacementRecord(**asdict(p))
                  for p in layout.placements]
    settings = BakeSettings(spp=args.spp, texel_density=uv.texel_density,
                            padding=uv.padding, page_size=uv.page_size,
                            max_bounces=max_bounces, clamp=clamp, dilate_radius=radius,
                            denoised=args.denoise)
    from himalaya.scene.environment import environment_identity

    env = None if args.env == "none" else args.env
    return BakeManifest(scene_hash=scene_hash, scene=str(args.scene or "builtin:default"),
                        environment=environment_identity(env),
                        settings=settings, samples=args.spp, seconds=round(seconds, 6),
                        device=device, pages=records, placements=placements)
