"""pt_common.glsl's helpers, which GLSL mutation testing (tools/mutate_glsl.py) found
reachable only through noisy renders: the R2 low-discrepancy sequence (Roberts 2018),
the robust ray origin (Wächter & Binder, Ray Tracing Gems ch. 6) and the power heuristic.
A small compute shader written here calls them over rows of the numerics harness; the
references are float64 numpy (and float32 bit arithmetic) from those papers."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from himalaya.rhi.shaders import default_shader_root
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

OP_LD, OP_OFFSET, OP_POWER = 0, 1, 2
HARNESS = """#version 460
#include "{pt_common}"

layout(local_size_x = 64) in;

struct Row {{
    uvec4 head;  // x: op; yzw: integer arguments
    vec4 a;
    vec4 b;
    vec4 c;
    vec4 d;
}};
layout(set = 2, binding = 0, std430) readonly buffer In {{ Row rows[]; }} in_;
layout(set = 2, binding = 1, std430) writeonly buffer Out {{ vec4 v[]; }} out_;

void main() {{
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    vec4 x = vec4(0.0);
    switch (r.head.x) {{
    case 0u: x.xy = ld_sample(r.head.y, r.head.z, r.head.w); break;
    case 1u: x.xyz = offset_ray(r.a.xyz, r.b.xyz); break;
    case 2u: x.x = power_heuristic(r.a.x, r.a.y); break;
    default: x = vec4(-1.0); break;
    }}
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = vec4(0.0);
}}
"""

SEED = 12345
SAMPLES = 16
DIMENSIONS = (0, 1, 5)
# |p| >= 1/32 moves by whole ULPs, |p| < 1/32 by 1/65536 along n; 1/32 itself is "far"
POINTS = np.array([[1.0, 2.0, -3.0], [-1.5, 100.0, 0.25], [0.01, -0.02, 0.0],
                   [1.0 / 32.0, -1.0 / 32.0, 0.5], [-2.0, -1.0, -4.0]], np.float32)
NORMALS = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.6, 0.0, 0.8],
                    [0.0, 0.6, -0.8], [0.8, -0.6, 0.0]], np.float32)
PDFS = np.array([[1.0, 1.0], [2.0, 1.0], [0.0, 3.0], [0.0, 0.0], [3.0, 4.0]], np.float32)


@pytest.fixture(scope="module")
def run(vk_ctx, tmp_path_factory) -> dict[str, Case]:
    # the shader root the renderer compiles from (a mutation run points it at its copy)
    folder = Path(tmp_path_factory.mktemp("pt_harness"))
    # glslc resolves "#include" beside the including file, never from an absolute path
    pt_common = os.path.relpath(default_shader_root() / "pt" / "pt_common.glsl", folder)
    shader = folder / "pt_common_harness.comp"
    shader.write_text(HARNESS.format(pt_common=Path(pt_common).as_posix()))
    b = Batch(str(shader))
    for d in DIMENSIONS:
        ints = np.c_[np.full(SAMPLES, SEED), np.arange(SAMPLES), np.full(SAMPLES, d)]
        b.add(f"ld {d}", OP_LD, SAMPLES, ints=ints)
    b.add("offset", OP_OFFSET, len(POINTS), a=POINTS, b=NORMALS)
    b.add("power", OP_POWER, len(PDFS), a=PDFS)
    return b.run(vk_ctx)


def _plastic_number() -> float:
    """The real root of x^3 = x + 1."""
    roots = np.roots([1.0, 0.0, -1.0, -1.0])
    return float(roots[np.abs(roots.imag) < 1e-12].real[0])


@pytest.mark.parametrize("dimension", DIMENSIONS)
def test_ld_samples_step_by_the_r2_increment(run, dimension):
    g = _plastic_number()
    alpha = np.array([1.0 / g, 1.0 / g**2])
    # each dimension pair has its own irrational step: alpha (1 + d / golden ratio)
    step = (alpha * (1.0 + dimension * 0.618033988749895)) % 1.0
    x = run[f"ld {dimension}"].result("x", 2)
    assert np.all((x >= 0.0) & (x < 1.0))
    # the per-pixel rotation cancels in the difference of consecutive samples (mod 1)
    diff = (np.diff(x, axis=0) - step) % 1.0
    circular = np.minimum(diff, 1.0 - diff)
    assert circular.max() < 2e-5


def _ulp_moved(p: np.float32, n: float) -> np.float32:
    """p moved by int(16 n) units in the last place, away from zero when n points away."""
    k = int(16.0 * n)
    bits = np.array([p], np.float32).view(np.int32)[0]
    return np.array([bits + (-k if p < 0 else k)], np.int32).view(np.float32)[0]


def test_ray_origins_move_along_the_normal_by_ulps_or_a_fixed_step(run):
    got = run["offset"].result("x", 3)
    for p, n, g in zip(POINTS, NORMALS, got, strict=True):
        for axis in range(3):
            if abs(float(p[axis])) < 1.0 / 32.0:
                want = float(p[axis]) + float(n[axis]) / 65536.0
                assert g[axis] == pytest.approx(want, abs=1e-9), (p, n, axis)
            else:
                assert g[axis] == _ulp_moved(p[axis], float(n[axis])), (p, n, axis)


def test_the_power_heuristic_and_its_zero_case(run):
    got = run["power"].result("x")[:, 0]
    a, b = PDFS[:, 0].astype(np.float64), PDFS[:, 1].astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        want = np.where(a * a + b * b > 0.0, a * a / (a * a + b * b), 0.0)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)


def test_a_dim_emitter_is_still_sampled(vk_ctx):
    """An emitter of total power below 1 W (here 0.13 W) is light like any other: its
    image is the bright quad's, scaled by the radiance, under the same tolerance."""
    from tests.pt.test_pt_analytic import (
        LE,
        QUAD_SPP,
        _pixel_points,
        _quad_expected,
        _quad_scene,
        _quad_tolerance,
        _traced,
    )

    dim = 0.002
    got, one = _traced(vk_ctx, _quad_scene(radiance=LE * dim), QUAD_SPP, first=True)
    assert one is not None
    want, _ = _quad_expected(_pixel_points())
    want = want * dim
    ratio = float(got.mean() / want.mean())
    assert abs(ratio - 1.0) < _quad_tolerance(one, want, QUAD_SPP, got.size), ratio
