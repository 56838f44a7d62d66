"""The raster path with the scene's bake against the path tracer (issue #11): a closed
room lit only by an emissive panel, which without the bake the raster path leaves black,
comes within FLIP 0.05 of the converged reference with it; a near-mirror floor reflects
the room's walls where the path tracer shows them, which only the probe's parallax
correction gets right. The bakes are made the way a user makes them (`himalaya bake`),
with one probe whose box is the room (a file), and the same path length as the
reference (4 bounces) to keep lavapipe's time down."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest

from himalaya.app.cli import main
from himalaya.app.reference_flip import flip_score, reference_radiance
from himalaya.app.renderer import Renderer
from tests.baked.rooms import room, room_bounds

pytestmark = [pytest.mark.gpu, pytest.mark.skipif(
    __import__("importlib").util.find_spec("pyoidn") is None,
    reason="a bake and a reference this close at lavapipe's sample counts need OIDN "
           "(pyoidn)")]
SIZE = (128, 96)
BOUNCES = 4


@pytest.fixture(scope="module")
def cli_ctx(vk_ctx):
    """`himalaya bake` on the session's validated context."""
    from himalaya.app import headless

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(headless, "open_context", lambda: contextlib.nullcontext(vk_ctx))
        yield vk_ctx


def probe_file(folder: Path) -> Path:
    lo, hi = room_bounds()
    path = folder / "probe.yaml"
    path.write_text("probes:\n  - position: [0.0, 1.5, 0.0]\n"
                    f"    box: {{min: {lo.tolist()}, max: {hi.tolist()}}}\n")
    return path


def bake(scene: Path, out: Path, *, spp: int, density: float, probe_size: int) -> Path:
    code = main(["bake", str(scene), "--env", "none", "--spp", str(spp), "--texel-density",
                 str(density), "--page-size", "512", "--probe-size", str(probe_size),
                 "--probes", str(probe_file(out.parent)), "--out", str(out),
                 "--set", f"integrate.max_bounces={BOUNCES}",
                 "--set", f"probes.max_bounces={BOUNCES}"])
    assert code == 0
    return out


def raster(ctx, scene: Path, bake_dir: Path | str, **params: float):
    """(radiance, display transform, plan) of raster.yaml with or without the bake."""
    overrides = {"forward_baked": params} if params else None
    with Renderer(scene, size=SIZE, env=None, ctx=ctx, bake=bake_dir,
                  overrides=overrides) as r:
        hdr = r.render_hdr(1)[..., :3]
        return hdr, r.display_transform(), r.plan


def reference(ctx, scene: Path) -> np.ndarray:
    return reference_radiance(scene, size=SIZE, spp=256, env=None, ctx=ctx,
                              max_bounces=BOUNCES)


def test_a_closed_room_lit_by_a_panel(cli_ctx, tmp_path):
    scene = room(tmp_path)
    baked = bake(scene, tmp_path / "bake", spp=256, density=16.0, probe_size=16)
    ref = reference(cli_ctx, scene)
    with_bake, show, plan = raster(cli_ctx, scene, baked)
    assert "forward_baked" in [p.name for p in plan.passes]
    without, _, plan = raster(cli_ctx, scene, "none")
    culled = {c.name: c.reason for c in plan.culled}
    assert culled["forward_baked"] == ("requires lightmapped: no bake for this scene: run "
                                       "himalaya bake SCENE")
    assert np.isfinite(with_bake).all()
    scores = {name: flip_score(show(ref), show(image))
              for name, image in (("with", with_bake), ("without", without))}
    print(f"closed room: with its bake {scores['with']}, without {scores['without']}")
    assert scores["with"].mean <= 0.05, scores
    assert scores["without"].mean > 0.5  # only the panel's own light: black walls
    # the frame is as bright as the reference's (a missing lobe would show here first)
    ratio = float(np.median(with_bake.mean(-1) / np.maximum(ref.mean(-1), 1e-6)))
    assert ratio == pytest.approx(1.0, abs=0.03)


def test_a_mirror_floor_reflects_the_walls_where_they_are(cli_ctx, tmp_path):
    """The floor (metal, roughness 0.02) under walls of three colours: per floor pixel,
    which colour dominates the reflection. Box-projected, the probe's cube agrees with
    the path tracer on most of the floor; looked up along the reflected ray alone
    (parallax 0: surroundings at infinity) it reflects the wrong walls."""
    scene = room(tmp_path, "mirror", mirror_floor=True)
    baked = bake(scene, tmp_path / "bake", spp=256, density=8.0, probe_size=32)
    ref = reference(cli_ctx, scene)
    floor = slice(SIZE[1] * 5 // 8, SIZE[1])  # rows below the far wall's foot
    found = {}
    for parallax in (1.0, 0.0):
        image, show, _ = raster(cli_ctx, scene, baked, parallax=parallax)
        shown, truth = show(image)[floor, :, :3], show(ref)[floor, :, :3]
        agree = float((shown.argmax(-1) == truth.argmax(-1)).mean())
        error = float(np.abs(shown.astype(float) - truth.astype(float)).mean())
        found[parallax] = (agree, error)
    print(f"mirror floor (share of pixels whose dominant colour agrees, mean abs error "
          f"in 8-bit levels): parallax-corrected {found[1.0]}, not {found[0.0]}")
    assert found[1.0][0] >= 0.75 and found[0.0][0] < found[1.0][0] - 0.15
    assert found[1.0][1] < 0.7 * found[0.0][1]
