"""ambient_occlusion.glsl, the ground-truth ambient occlusion terms (Jimenez et al. 2016),
over grids of ordinary and extreme inputs, against float64 references computed here by
quadrature of the defining integrals rather than from the shader's closed forms:

- the slice integrals: visibility  = int_{h-}^{h+} cos(theta - n) |sin theta| d theta and
  bent normal = int_{h-}^{h+} (cos theta, sin theta) cos(theta - n) |sin theta| d theta,
  by Gauss-Legendre on each side of theta = 0 (smooth there, so exact to float64);
- the estimator of shaders/screen/gtao.comp: over slices phi in [0, pi),
  (1 / pi) int len_n open(n) d phi = 1 and (1 / pi) int len_n bent d phi = (2 / 3) N, the
  cosine-weighted hemisphere and its first moment; with a cone of half-angle h0 around V
  as the horizon, the visibility is the cosine-weighted solid angle of that cone;
- the multi-bounce fit as published (Jimenez et al. 2016, the cubic in x with
  a = 2.0404 albedo - 0.3324, b = -4.7951 albedo + 0.6417, c = 2.7552 albedo + 0.6903);
- spherical-cap intersection: the true shared solid angle, integrating over the rings of
  the first cap the arc of each inside the second (Gauss-Legendre after a substitution
  that smooths the square-root ends, checked against scipy's adaptive quad), and Oat and
  Sander's (2007) smoothstep approximation written from the paper for a tight comparison;
- specular occlusion: the visibility cone is the cone whose cosine-weighted solid angle
  fraction, sin^2(half-angle), is the visibility; the specular cone has half-angle
  2 atan(alpha) (at most pi / 2); the occlusion is the fraction of it inside the former.

Tolerances (measured on lavapipe, noted at each bound): float32 trigonometry and the
cancellation in the closed forms near theta = 0 make the slice errors absolute, a few
1e-7 of the slice's open integral (which is 1 to pi / 2). Oat and Sander's smoothstep is
an approximation: against the true intersection its worst error is 16.05 % of the
smaller cap (two equal small caps, 28.5 % of the way from containment to tangency), and
the shader's results stay within that plus the float32 bound (worst seen 15.99 % on the
cap grid, 15.78 % of the lobe for specular occlusion). lavapipe's acos is off by up to
3.1e-4 of the angle; the cap comparisons with the smoothstep itself propagate that.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad

from tests.numerics.checks import F32_EPS, assert_all_finite, assert_close
from tests.numerics.harness import Batch, Case

gpu = pytest.mark.gpu

SHADER = "tests/numerics_ambient_occlusion.comp"
OP_SLICE, OP_MULTIBOUNCE, OP_CAP, OP_SPEC_CONE, OP_SPEC_OCC, OP_ACOS, OP_SPEC_VIS = range(7)
PI = np.pi
HALF_PI = np.float32(np.pi / 2)  # AO_HALF_PI as the shader holds it (1.5707964)
MIRROR_COS = np.float32(0.9999)  # gtao_specular_occlusion's mirror threshold on cos_s
# lavapipe's acos is a low-order fit: over [-1, 1] its error is at most 1.6e-4 rad (at
# -0.3) and 3.1e-4 of the angle (at the float below 1), measured on a 2e5-point grid; the
# cap tests propagate this bound, which a more accurate acos also meets
ACOS_REL = 3.5e-4
# measured max |approx - true| / smaller cap over caps up to a hemisphere: 0.16052, for
# equal caps in the planar limit (a = b -> 0) with d = 0.57 a (28.5 % of the way from
# containment to tangency), where the smoothstep says 0.79 and the true lens is 0.63
OAT_SANDER_WORST = 0.161
ONE_BELOW = np.nextafter(np.float32(1.0), np.float32(0.0))
# slice integrals, absolute: float32 sin / cos of angles up to pi, and the cancellation in
# 0.5 h - 0.25 sin 2h (~ h^3 / 3) and in the bent antiderivatives less their value at 0;
# worst seen 2.2e-7 (visibility) and 1.5e-7 (bent) on lavapipe, of integrals up to pi / 2
ATOL_SLICE = 1e-6
# the slice sums over 512 slices: worst seen 1.6e-6, nearly all of it the midpoint rules'
# own error (float64 slice values give 1.5e-6)
ATOL_ESTIMATOR = 1e-5

# slice normals: the whole range, exactly +-AO_HALF_PI included, and values near 0 and ends
NORMALS = np.unique(
    np.r_[
        np.linspace(-1.0, 1.0, 17) * np.pi / 2,
        [-HALF_PI, HALF_PI, -1e-6, 1e-6, 0.0],
        HALF_PI - np.array([1e-6, 1e-4, 1e-2]),
        -HALF_PI + np.array([1e-6, 1e-4, 1e-2]),
    ].astype(np.float32)
)
# where each horizon sits between V (0) and the hemisphere's edge (1, the clamp itself)
HORIZON_FRACTIONS = np.array(
    [0.0, 1e-6, 1e-3, 0.05, 0.25, 0.5, 0.75, 0.95, 0.999, 1 - 1e-6, 1.0], np.float64
)


def _grid(*axes: np.ndarray) -> list[np.ndarray]:
    return [g.ravel() for g in np.meshgrid(*axes, indexing="ij")]


# -- references ---------------------------------------------------------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)
_GL64_X, _GL64_W = np.polynomial.legendre.leggauss(64)


def _side_integral(f, lo: np.ndarray, hi: np.ndarray, n: np.ndarray) -> np.ndarray:
    """int_lo^hi f(theta, n) d theta per row by 48-point Gauss-Legendre; f must be smooth
    on [lo, hi] (each slice side is: |sin| has its kink at the shared end 0)."""
    half = 0.5 * (hi - lo)[:, None]
    theta = 0.5 * (hi + lo)[:, None] + half * _GL_X[None, :]
    return np.sum(f(theta, n[:, None]) * _GL_W, axis=-1) * half[:, 0]


def _slice_integrals(h_minus, h_plus, n) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(visibility, bent along V, bent along the slice axis) in float64."""
    h_minus, h_plus, n = (np.asarray(x, np.float64) for x in (h_minus, h_plus, n))
    zero = np.zeros_like(n)

    def weight(theta, nn):
        return np.cos(theta - nn) * np.abs(np.sin(theta))

    out = []
    for g in (lambda t, nn: weight(t, nn), lambda t, nn: np.cos(t) * weight(t, nn),
              lambda t, nn: np.sin(t) * weight(t, nn)):
        out.append(_side_integral(g, h_minus, zero, n) + _side_integral(g, zero, h_plus, n))
    return out[0], out[1], out[2]


def _multibounce(v: np.ndarray, albedo: np.ndarray) -> np.ndarray:
    """Jimenez et al. 2016's fit, expanded: a x^3 + b x^2 + c x, at least x."""
    x = np.clip(np.asarray(v, np.float64), 0.0, 1.0)[:, None]
    albedo = np.asarray(albedo, np.float64)
    a = 2.0404 * albedo - 0.3324
    b = -4.7951 * albedo + 0.6417
    c = 2.7552 * albedo + 0.6903
    return np.maximum(x, a * x**3 + b * x**2 + c * x)


def _cap_area(half_angle: np.ndarray) -> np.ndarray:
    return 2.0 * PI * (1.0 - np.cos(half_angle))


def _true_cap_intersection(a, b, d) -> np.ndarray:
    """Solid angle shared by caps of half-angles a, b whose axes are d apart, per row: over
    the rings theta of cap A (around A's axis), 2 sin(theta) times the arc of the ring
    inside cap B, |psi| <= acos((cos b - cos theta cos d) / (sin theta sin d)). Rings with
    theta + d <= b lie wholly inside B, rings with |theta - d| >= b wholly outside; between
    |b - d| and b + d the arc is smooth but for square roots at both ends, which
    theta = lo + (hi - lo)(1 - cos u) / 2 smooths for 64-point Gauss-Legendre in u."""
    a, b, d = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, np.float64)) for x in (a, b, d)))
    inner = np.clip(b - d, 0.0, a)  # the rings wholly inside
    lo = np.maximum(np.abs(b - d), inner)
    hi = np.maximum(np.minimum(a, b + d), lo)
    u = 0.5 * PI * (_GL64_X + 1.0)
    theta = lo[:, None] + (hi - lo)[:, None] * 0.5 * (1.0 - np.cos(u))
    jacobian = (hi - lo)[:, None] * 0.5 * np.sin(u) * 0.5 * PI
    st = np.sin(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = (np.cos(b)[:, None] - np.cos(theta) * np.cos(d)[:, None]) / (st * np.sin(d)[:, None])
    ring = np.where(st > 0, 2.0 * st * np.arccos(np.clip(np.nan_to_num(c), -1.0, 1.0)), 0.0)
    partial = np.sum(ring * jacobian * _GL64_W, axis=1)
    area = _cap_area(inner) + partial
    area = np.where(d <= np.abs(a - b), _cap_area(np.minimum(a, b)), area)
    return np.where(d >= a + b, 0.0, area)


def _true_cap_intersection_quad(a: float, b: float, d: float) -> float:
    """The same integral by scipy's adaptive quadrature, to check the rule above."""
    if d <= abs(a - b):
        return float(_cap_area(min(a, b)))
    if d >= a + b:
        return 0.0

    def ring(theta: float) -> float:
        st = np.sin(theta)
        c = (np.cos(b) - np.cos(theta) * np.cos(d)) / (st * np.sin(d)) if st > 0 else 1.0
        return 2.0 * st * np.arccos(np.clip(c, -1.0, 1.0))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IntegrationWarning)
        value, _ = quad(ring, 0.0, a, points=[abs(b - d), b + d], limit=200, epsabs=1e-13)
    return float(value)


def _oat_sander(a: np.ndarray, b: np.ndarray, d: np.ndarray,
                smaller: np.ndarray | None = None) -> np.ndarray:
    """Oat and Sander 2007 ("Ambient Aperture Lighting", section 4.1): the smaller cap in
    containment, 0 when disjoint, else that area times smoothstep(0, 1, 1 - (d - |a - b|)
    / (a + b - |a - b|)). ``smaller`` overrides the smaller cap's area."""
    a, b, d = (np.asarray(x, np.float64) for x in (a, b, d))
    if smaller is None:
        smaller = _cap_area(np.minimum(a, b))
    delta = np.abs(a - b)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.clip(1.0 - (d - delta) / (a + b - delta), 0.0, 1.0)
    ramp = smaller * x * x * (3.0 - 2.0 * x)
    return np.where(d <= delta, smaller, np.where(d >= a + b, 0.0, ramp))


def _oat_sander_cos(cos_a, cos_b, cos_d, ka=1.0, kb=1.0, kd=1.0) -> np.ndarray:
    """Oat-Sander from the caps' cosines as cap_intersection takes them; ka, kb, kd scale
    the angles, to propagate the error of the platform's acos."""
    ca, cb, cd = (np.clip(np.asarray(x, np.float64), -1.0, 1.0) for x in (cos_a, cos_b, cos_d))
    smaller = 2.0 * PI * (1.0 - np.maximum(ca, cb))
    return _oat_sander(np.arccos(ca) * ka, np.arccos(cb) * kb, np.arccos(cd) * kd, smaller)


def _propagated(f, args: list[np.ndarray], steps: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """f(*args) and the sum over arguments of the largest change one step either way
    makes: a first-order bound on the output's error from the arguments' errors."""
    base = f(*args)
    spread = np.zeros_like(base)
    for i, step in enumerate(steps):
        if step == 0.0:
            continue
        dev = [np.abs(f(*args[:i], args[i] + sign * step, *args[i + 1:]) - base)
               for sign in (1.0, -1.0)]
        spread += np.maximum(*dev)
    return base, spread


def _visibility_half_angle(visibility: np.ndarray) -> np.ndarray:
    """The cone around the normal whose cosine-weighted solid angle is the visibility's
    share of the hemisphere's: int_0^a 2 pi cos sin / pi = sin^2 a."""
    return np.arcsin(np.sqrt(np.clip(np.asarray(visibility, np.float64), 0.0, 1.0)))


def _specular_half_angle(alpha: np.ndarray) -> np.ndarray:
    return np.minimum(2.0 * np.arctan(np.abs(np.asarray(alpha, np.float64))), PI / 2)


# -- the gtao.comp estimator geometry -----------------------------------------------------

SLICES = 512
TILTS = np.array([0.0, 0.3, 0.7, 1.2, 1.5, np.pi / 2])  # angle of N from V
CONES = np.array([0.2, 0.8, 1.4, 2.5])  # half-angles of the horizon cone around V
V = np.array([0.0, 0.0, 1.0])


def _slice_geometry(tilt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per slice phi (midpoints of [0, pi)), as gtao.comp: the slice axis, len_n and n."""
    phi = (np.arange(SLICES) + 0.5) * PI / SLICES
    axis = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], -1)
    plane = np.cross(axis, V)
    N = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    proj = N - plane * (plane @ N)[:, None]
    len_n = np.linalg.norm(proj, axis=1)
    cos_n = np.clip(proj @ V / np.maximum(len_n, 1e-300), -1.0, 1.0)
    n = np.where(np.sum(proj * axis, 1) < 0, -1.0, 1.0) * np.arccos(cos_n)
    return axis, len_n, np.clip(n, -HALF_PI, HALF_PI)


def _cone_moments(tilt: float, h0: float, m: int = 4000) -> tuple[float, np.ndarray]:
    """(1 / pi) int w^k max(0, N.w) dw over the directions w within h0 of V, k = 0 and 1,
    for the normal tilted by ``tilt`` toward +x. Around V the ring at theta has
    N.w = A cos psi + B (A = sin(tilt) sin(theta), B = cos(tilt) cos(theta)), positive for
    |psi| < psi0 = acos(-B / A): the rings are integrated exactly, theta by midpoints."""
    theta = (np.arange(m) + 0.5) * h0 / m
    A = np.sin(tilt) * np.sin(theta)
    B = np.cos(tilt) * np.cos(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        psi0 = np.where(A > 0, np.arccos(np.clip(-B / np.where(A > 0, A, 1.0), -1.0, 1.0)),
                        np.where(B > 0, PI, 0.0))
    ring = 2.0 * (A * np.sin(psi0) + B * psi0)  # int max(0, A cos + B) d psi
    ring_x = A * (psi0 + np.sin(psi0) * np.cos(psi0)) + 2.0 * B * np.sin(psi0)  # times cos
    w = np.sin(theta) * h0 / m / PI
    bent = np.array([np.sum(ring_x * np.sin(theta) * w), 0.0, np.sum(ring * np.cos(theta) * w)])
    return float(np.sum(ring * w)), bent


# -- the batch ----------------------------------------------------------------------------

MB_VISIBILITY = np.unique(
    np.r_[np.linspace(0, 1, 101), [-1.0, -1e-30, 1e-6, ONE_BELOW, 1.0000001, 2.0]].astype(
        np.float32
    )
)
MB_ALBEDO = np.array(
    [[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5], [0.04, 0.2, 0.8], [0.9, 0.01, 0.3]], np.float32
)

CAP_COS = np.array(
    [1.0, ONE_BELOW, 0.99999, 0.9999, 0.999, 0.99, 0.95, 0.9, 0.8, 0.6, 0.4, 0.2, 0.05, 0.0,
     -0.3, -0.7, -1.0],
    np.float32,
)
CAP_COS_D = np.unique(
    np.r_[np.cos(np.linspace(0.0, np.pi, 121)), np.cos(np.geomspace(1e-4, 1e-1, 13)),
          [1.0, ONE_BELOW, 0.0, -1.0]].astype(np.float32)
)
# a subset (caps up to a hemisphere, the specular occlusion's domain) for the quadrature
CAP_TRUE_COS = np.array([0.9999, 0.99, 0.9, 0.6, 0.2, 0.0], np.float32)

SPEC_ALPHA = np.array([0.0, 1e-3, 0.045**2, 0.007, 0.0071, 0.01, 0.05, 0.1, 0.3, 0.5, 0.8, 1.0],
                      np.float32)
SPEC_VIS = np.array([-0.5, 0.0, 1e-6, 0.01, 0.1, 0.3, 0.5, 0.8, 0.99, 1.0, 1.5], np.float32)
SPEC_ANGLES = np.array([0.0, 1e-3, 0.05, 0.1, 0.3, 0.6, 1.0, 1.4, np.pi / 2 - 1e-3, np.pi / 2,
                        2.0, 2.8, np.pi])  # of R from the bent normal
CONE_ALPHA = np.unique(
    np.r_[np.linspace(0, 1, 101), [1e-6, 1e-3, 0.045**2, 0.00707, 0.00708, 1.0000001, 1.5, 10.0,
                                   1e3]].astype(np.float32)
)


def _perpendicular(bent: np.ndarray) -> np.ndarray:
    t = np.cross(bent, [0.0, 1.0, 0.0] if abs(bent[1]) < 0.9 else [1.0, 0.0, 0.0])
    return t / np.linalg.norm(t)


BENTS = [np.array([0.0, 0.0, 1.0]), np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])]


def _spec_rows() -> tuple[np.ndarray, np.ndarray]:
    """(a, b) columns for OP_SPEC_OCC: bent, visibility, R at SPEC_ANGLES from it, alpha."""
    a_rows, b_rows = [], []
    for bent in BENTS:
        t = _perpendicular(bent)
        b32 = bent.astype(np.float32)
        for gamma in SPEC_ANGLES:
            R = b32.copy() if gamma == 0.0 else (np.cos(gamma) * bent + np.sin(gamma) * t)
            R = -b32 if gamma == np.pi else R
            for vis in SPEC_VIS:
                for alpha in SPEC_ALPHA:
                    a_rows.append(np.r_[b32, vis])
                    b_rows.append(np.r_[R, alpha])
    return np.array(a_rows, np.float32), np.array(b_rows, np.float32)


def _batch() -> Batch:
    b = Batch(SHADER)
    n, fm, fp = _grid(NORMALS, HORIZON_FRACTIONS, HORIZON_FRACTIONS)
    # the clamps as the shader computes them, in float32: n -+ AO_HALF_PI
    low, high = n - HALF_PI, n + HALF_PI
    h_minus = np.where(fm == 1.0, low, (fm * low).astype(np.float32))
    h_plus = np.where(fp == 1.0, high, (fp * high).astype(np.float32))
    b.add("slice", OP_SLICE, len(n), a=np.c_[h_minus, h_plus, n])

    for tilt in TILTS:
        _, _, sn = _slice_geometry(tilt)
        sn32 = sn.astype(np.float32)
        b.add(f"open {tilt:.3f}", OP_SLICE, SLICES, a=np.c_[sn32 - HALF_PI, sn32 + HALF_PI, sn32])
        for h0 in CONES:
            hm = np.maximum(np.float32(-h0), sn32 - HALF_PI)
            hp = np.minimum(np.float32(h0), sn32 + HALF_PI)
            b.add(f"cone {tilt:.3f} {h0}", OP_SLICE, SLICES, a=np.c_[hm, hp, sn32])

    k, v = _grid(np.arange(len(MB_ALBEDO)), MB_VISIBILITY)
    b.add("multibounce", OP_MULTIBOUNCE, len(k), a=v, b=MB_ALBEDO[k])

    ca, cb, cd = _grid(CAP_COS, CAP_COS, CAP_COS_D)
    b.add("cap", OP_CAP, len(ca), a=np.c_[ca, cb, cd])

    b.add("cone_cos", OP_SPEC_CONE, len(CONE_ALPHA), a=CONE_ALPHA)

    a_rows, b_rows = _spec_rows()
    b.add("specular", OP_SPEC_OCC, len(a_rows), a=a_rows, b=b_rows)
    # the lighting's ratio: the same rows against normals at 0, 30 and 60 degrees from
    # the bent normal
    for k, tilt in enumerate((0.0, np.pi / 6, np.pi / 3)):
        bent = a_rows[:, :3].astype(np.float64)
        side = np.stack([_perpendicular(v) for v in bent])
        normal = (np.cos(tilt) * bent + np.sin(tilt) * side).astype(np.float32)
        b.add(f"specular_visibility {k}", OP_SPEC_VIS, len(a_rows), a=a_rows, b=b_rows,
              c=np.c_[normal, np.zeros(len(a_rows), np.float32)])

    x = np.unique(np.r_[np.linspace(-1, 1, 20001), CAP_COS, CAP_COS_D].astype(np.float32))
    b.add("acos", OP_ACOS, len(x), a=x)
    return b


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    return _batch().run(vk_ctx)


# -- references checked on their own (no GPU) ---------------------------------------------


def test_slice_reference_against_adaptive_quadrature():
    """The Gauss-Legendre slice integrals against scipy's quad on random horizons, and the
    open slice against its closed form (Jimenez et al. 2016): cos n + n sin n."""
    n = np.linspace(-PI / 2, PI / 2, 9)
    vis, _, _ = _slice_integrals(n - PI / 2, n + PI / 2, n)
    np.testing.assert_allclose(vis, np.cos(n) + n * np.sin(n), rtol=1e-13)
    rng = np.random.default_rng(5)
    n = rng.uniform(-PI / 2, PI / 2, 12)
    h_minus = (n - PI / 2) * rng.uniform(0, 1, 12)
    h_plus = (n + PI / 2) * rng.uniform(0, 1, 12)
    got = np.stack(_slice_integrals(h_minus, h_plus, n), 1)
    for k in range(len(n)):
        for j, comp in enumerate((np.ones_like, np.cos, np.sin)):
            def f(t, c=comp, nn=n[k]):
                return c(t) * np.cos(t - nn) * abs(np.sin(t))
            want = quad(f, h_minus[k], h_plus[k], points=[0.0], epsabs=1e-14)[0]
            assert abs(got[k, j] - want) < 1e-12, (k, j, got[k, j], want)


def test_cap_reference_against_known_areas():
    # perpendicular hemispheres share a quarter of the sphere
    assert abs(_true_cap_intersection(PI / 2, PI / 2, PI / 2) - PI) < 1e-9
    # tiny caps are planar discs: the lens of two radius-r discs d apart
    r, d = 1e-3, 1.2e-3
    lens = 2 * r * r * np.arccos(d / (2 * r)) - 0.5 * d * np.sqrt(4 * r * r - d * d)
    assert abs(_true_cap_intersection(r, r, d) / lens - 1) < 1e-5
    # a cap and a hemisphere through its centre: half of it, by symmetry
    assert abs(_true_cap_intersection(0.4, PI / 2, PI / 2) / _cap_area(0.4) - 0.5) < 1e-9


def test_cap_rule_against_adaptive_quadrature():
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0.001, PI / 2, (2, 40))
    d = np.abs(a - b) + rng.uniform(0, 1, 40) * (a + b - np.abs(a - b))
    got = _true_cap_intersection(a, b, d)
    want = np.array([_true_cap_intersection_quad(*x) for x in zip(a, b, d, strict=True)])
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-12)


def test_oat_sander_error_bound_holds_on_a_dense_grid():
    """The measured worst error of the approximation (OAT_SANDER_WORST), over caps up to a
    hemisphere: equal caps are worst (16.05 % of the cap at a, b -> 0 and d = 0.57 a)."""
    a, b, s = _grid(np.linspace(0.01, PI / 2, 24), np.linspace(0.01, PI / 2, 24),
                    np.linspace(0, 1, 81))
    d = np.abs(a - b) + s * (a + b - np.abs(a - b))
    err = np.abs(_oat_sander(a, b, d) - _true_cap_intersection(a, b, d)) / _cap_area(
        np.minimum(a, b))
    assert 0.16 < err.max() <= OAT_SANDER_WORST, err.max()


def test_cone_reference_covers_the_hemisphere():
    """A horizon cone wider than the normal's hemisphere is no occlusion at all."""
    for tilt in (0.0, 0.4, 1.0):
        for h0 in (PI / 2 + tilt + 1e-3, PI):
            vis, bent = _cone_moments(tilt, h0, m=20000)
            assert abs(vis - 1.0) < 1e-6, (tilt, h0, vis)
            np.testing.assert_allclose(bent, 2 / 3 * np.array([np.sin(tilt), 0, np.cos(tilt)]),
                                       atol=1e-6)


def test_estimator_normalisation_in_float64():
    """gtao.comp divides sum len_n visibility by sum len_n open: the denominator's integral
    over slices is pi for every normal facing V, and the bent sum is (2 / 3) pi N."""
    for tilt in TILTS:
        axis, len_n, n = _slice_geometry(tilt)
        vis, bx, by = _slice_integrals(n - PI / 2, n + PI / 2, n)
        assert abs(np.sum(len_n * vis) / SLICES - 1.0) < 2e-6, tilt
        bent = np.sum(len_n[:, None] * (bx[:, None] * V + by[:, None] * axis), 0) / SLICES
        N = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
        np.testing.assert_allclose(bent, 2 / 3 * N, atol=2e-6)


# -- the shader ---------------------------------------------------------------------------


@gpu
def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


@gpu
def test_slice_visibility_and_bent_match_the_integrals(run):
    case = run["slice"]
    h_minus, h_plus, n = (case.arg("a")[:, k] for k in range(3))
    vis, bx, by = _slice_integrals(h_minus, h_plus, n)
    got = case.result("x")
    inputs = {"h_minus": h_minus, "h_plus": h_plus, "n": n}
    # absolute: float32 sin/cos of angles up to pi and 0.5 h - 0.25 sin 2h ~ h^3 / 3
    m = assert_close(got[:, 0], vis, rtol=0, atol=ATOL_SLICE, what="visibility", inputs=inputs)
    mb = assert_close(case.result("y", 2), np.c_[bx, by], rtol=0, atol=ATOL_SLICE,
                      what="bent", inputs=inputs)
    print(f"slice margins: visibility {m:.3f}, bent {mb:.3f} of {ATOL_SLICE:g}")
    # the two arcs add up to it, and open is the visibility at the clamps
    np.testing.assert_allclose(got[:, 2] + got[:, 3], got[:, 0], atol=2 * F32_EPS)
    open_vis, _, _ = _slice_integrals(n - PI / 2, n + PI / 2, n)
    assert_close(got[:, 1], open_vis, rtol=0, atol=ATOL_SLICE, what="open", inputs={"n": n})


@gpu
def test_slice_visibility_is_within_zero_and_open(run):
    case = run["slice"]
    vis, open_ = case.result("x")[:, 0], case.result("x")[:, 1]
    assert np.all(vis >= -ATOL_SLICE)
    assert np.all(vis <= open_ + ATOL_SLICE)
    # nothing visible when both horizons sit on V, all of it when both sit on the clamps
    h_minus, h_plus = case.arg("a")[:, 0], case.arg("a")[:, 1]
    assert np.all(np.abs(vis[(h_minus == 0) & (h_plus == 0)]) <= F32_EPS)


@gpu
def test_open_slice_is_visibility_at_the_clamps(run):
    """gtao_slice_open(n) against gtao_slice_visibility(n - pi/2, n + pi/2, n), both from
    the shader, on the rows where the horizons are the clamps."""
    case = run["slice"]
    h_minus, h_plus, n = (case.arg("a")[:, k] for k in range(3))
    at_clamps = (h_minus == np.float32(n) - HALF_PI) & (h_plus == np.float32(n) + HALF_PI)
    assert np.count_nonzero(at_clamps) >= len(NORMALS)
    got = case.result("x")[at_clamps]
    np.testing.assert_allclose(got[:, 1], got[:, 0], rtol=0, atol=ATOL_SLICE)
    # and the clamps gtao.comp takes from AO_HALF_PI are n -+ pi / 2 to the float
    clamps = case.result("y")[:, 2:]
    np.testing.assert_array_equal(clamps, np.c_[np.float32(n) - HALF_PI,
                                                np.float32(n) + HALF_PI])


@gpu
@pytest.mark.parametrize("tilt", TILTS)
def test_estimator_of_the_shader_is_normalised(run, tilt):
    """The slice sums of gtao.comp with the shader's slice values: unoccluded, the open sum
    is pi (visibility 1) and the bent sum (2 / 3) pi N; inside a horizon cone around V, the
    cone's cosine-weighted solid angle and first moment."""
    axis, len_n, _ = _slice_geometry(tilt)
    N = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    case = run[f"open {tilt:.3f}"]
    open_ = np.sum(len_n * case.result("x")[:, 1]) / SLICES
    vis = np.sum(len_n * case.result("x")[:, 0]) / SLICES
    b = case.result("y", 2)
    bent = np.sum(len_n[:, None] * (b[:, :1] * V + b[:, 1:2] * axis), 0) / SLICES
    assert abs(open_ - 1.0) < ATOL_ESTIMATOR, open_
    assert abs(vis - 1.0) < ATOL_ESTIMATOR, vis
    np.testing.assert_allclose(bent, 2 / 3 * N, atol=ATOL_ESTIMATOR)
    for h0 in CONES:
        case = run[f"cone {tilt:.3f} {h0}"]
        vis = np.sum(len_n * case.result("x")[:, 0]) / SLICES
        b = case.result("y", 2)
        bent = np.sum(len_n[:, None] * (b[:, :1] * V + b[:, 1:2] * axis), 0) / SLICES
        want_vis, want_bent = _cone_moments(tilt, h0)
        assert abs(vis - want_vis) < ATOL_ESTIMATOR, (h0, vis, want_vis)
        np.testing.assert_allclose(bent, want_bent, atol=ATOL_ESTIMATOR, err_msg=str(h0))


@gpu
def test_multibounce_matches_the_published_fit(run):
    case = run["multibounce"]
    v, albedo = case.arg("a")[:, 0], case.arg("b", 3)
    got = case.result("x", 3)
    want = _multibounce(v, albedo)
    m = assert_close(got, want, rtol=4 * F32_EPS, atol=4 * F32_EPS, what="multibounce",
                     inputs={"v": v, "albedo": albedo})
    print(f"multibounce margin {m:.3f}")
    assert np.all(got >= np.clip(v, 0, 1)[:, None].astype(np.float32))
    for k in range(len(MB_ALBEDO)):
        rows = np.flatnonzero(np.all(albedo == MB_ALBEDO[k], axis=1))
        order = rows[np.argsort(v[rows], kind="stable")]
        # one float32 step of slack: the cubic's slope at v = 1 is 0.33 for albedo 0.9, so
        # from the float below 1 to 1 it rises 2e-8, under half an ulp, and rounds 1 ulp down
        assert np.all(np.diff(got[order], axis=0) >= -F32_EPS * got[order][1:]), MB_ALBEDO[k]
        at_one = got[rows][v[rows] >= 1.0]
        assert np.all(np.abs(at_one - 1.0) <= 1e-3), (MB_ALBEDO[k], at_one)
        assert np.all(got[rows][v[rows] <= 0.0] == 0.0)


@gpu
def test_cap_containment_and_disjointness_are_exact(run):
    case = run["cap"]
    ca, cb, cd = (case.arg("a")[:, k] for k in range(3))
    a, b, d = np.arccos(ca), np.arccos(cb), np.arccos(cd)
    got = case.result("x")[:, 0]
    smaller = 2 * PI * (1 - np.maximum(ca, cb))
    inside = d <= np.abs(a - b) - 1e-3
    assert np.count_nonzero(inside) > 100
    assert_close(got[inside], smaller[inside], rtol=4 * F32_EPS, atol=0, what="containment",
                 inputs={"cos_a": ca[inside], "cos_b": cb[inside], "cos_d": cd[inside]})
    # equal axes: containment whatever the caps
    same = cd == 1.0
    assert_close(got[same], smaller[same], rtol=4 * F32_EPS, atol=0, what="d = 0")
    apart = d >= a + b + 1e-3
    assert np.count_nonzero(apart) > 100
    assert np.all(got[apart] == 0.0)


@gpu
def test_cap_is_bounded_and_monotone_in_the_distance(run):
    case = run["cap"]
    ca, cb, cd = (case.arg("a")[:, k] for k in range(3))
    got = case.result("x")[:, 0]
    smaller = 2 * PI * (1 - np.maximum(ca, cb))
    assert np.all(got >= 0)
    assert np.all(got <= smaller * (1 + 4 * F32_EPS))
    for x in CAP_COS:
        for y in CAP_COS:
            rows = np.flatnonzero((ca == x) & (cb == y))
            order = rows[np.argsort(-cd[rows], kind="stable")]  # increasing d
            step = np.diff(got[order])
            assert np.all(step <= 4 * F32_EPS * smaller[rows[0]]), (x, y, step.max())


@gpu
def test_platform_acos_is_within_the_assumed_error(run):
    """The bound the cap tests propagate (ACOS_REL of the angle); a tighter acos passes."""
    case = run["acos"]
    x = case.arg("a")[:, 0]
    want = np.arccos(x)
    err = np.abs(case.result("x")[:, 0] - want)
    print(f"acos: worst {err.max():.3g} rad, {np.max(err / np.maximum(want, 1e-30)):.3g} "
          f"of the angle")
    assert np.all(err <= ACOS_REL * want)


@gpu
def test_cap_against_oat_sander_and_the_true_area(run):
    case = run["cap"]
    ca, cb, cd = (case.arg("a")[:, k] for k in range(3))
    got = case.result("x")[:, 0]
    one = np.ones_like(ca)
    want, spread = _propagated(_oat_sander_cos, [ca, cb, cd, one, one, one],
                               [0.0, 0.0, 0.0, ACOS_REL, ACOS_REL, ACOS_REL])
    smaller = 2 * PI * (1 - np.maximum(ca, cb))
    hemi = (ca >= 0) & (cb >= 0)
    atol = 1.5 * spread + 4 * F32_EPS * smaller + 1e-7
    m = assert_close(got[hemi], want[hemi], rtol=0, atol=atol[hemi], what="Oat-Sander",
                     inputs={"cos_a": ca[hemi], "cos_b": cb[hemi], "cos_d": cd[hemi]})
    print(f"Oat-Sander margin {m:.3f}")
    a, b, d = np.arccos(ca), np.arccos(cb), np.arccos(cd)
    rows = np.flatnonzero(np.isin(ca, CAP_TRUE_COS) & np.isin(cb, CAP_TRUE_COS)
                          & (d > np.abs(a - b)) & (d < a + b))
    true = _true_cap_intersection(a[rows], b[rows], d[rows])
    err = np.abs(got[rows] - true) / smaller[rows]
    slack = atol[rows] / smaller[rows]
    print(f"cap vs true intersection: worst {err.max():.4f} of the smaller cap "
          f"({np.max(err - slack):.4f} less the float32 bound) over {len(rows)} configurations")
    assert np.all(err <= OAT_SANDER_WORST + slack)


@gpu
def test_specular_cone_cos(run):
    case = run["cone_cos"]
    alpha = case.arg("a")[:, 0]
    got = case.result("x")[:, 0]
    want = np.maximum(np.cos(2 * np.arctan(alpha)), 0.0)
    assert_close(got, want, rtol=0, atol=2 * F32_EPS, what="specular_cone_cos",
                 inputs={"alpha": alpha})
    assert np.all(got[alpha >= 1] == 0.0)
    assert np.all(got[alpha == 0] == 1.0)


def _spec_reference(case: Case) -> dict[str, np.ndarray]:
    bent, vis = case.arg("a", 3), case.arg("a")[:, 3]
    R, alpha = case.arg("b", 3), case.arg("b")[:, 3]
    cos_d = np.clip(np.sum(bent * R, 1) / np.linalg.norm(bent, axis=1)
                    / np.linalg.norm(R, axis=1), -1, 1)
    return {"vis": vis, "alpha": alpha, "cos_d": cos_d, "gamma": np.arccos(cos_d),
            "a": _visibility_half_angle(vis), "b": _specular_half_angle(alpha),
            "mirror": (1 - alpha**2) / (1 + alpha**2) > MIRROR_COS}


@gpu
def test_specular_occlusion_bounds_and_hard_cases(run):
    case = run["specular"]
    got = case.result("x")[:, 0]
    r = _spec_reference(case)
    assert np.all((got >= 0) & (got <= 1))
    gamma, vis, alpha = r["gamma"], r["vis"], r["alpha"]
    along = gamma < 1e-6
    # nothing occluded and R on the bent normal: all of the lobe is open
    full = along & (vis >= 1)
    assert np.count_nonzero(full) >= 2 * 2 * len(SPEC_ALPHA)
    assert np.all(got[full] >= 1 - 1e-6), got[full]
    # nothing visible: nothing open, for every lobe of any width (R exactly on the bent
    # normal of a mirror-like lobe has a test of its own below)
    closed = (vis <= 0) & (alpha > 0)
    ok = got[closed] == 0.0
    assert np.all(ok), list(zip(gamma[closed][~ok], alpha[closed][~ok], got[closed][~ok],
                                strict=True))
    # R opposite to the bent normal: closed, whatever the cones (neither exceeds pi / 2)
    assert np.all(got[gamma > PI - 1e-6] == 0.0)
    # grazing R (perpendicular to the bent normal): at most half of the lobe is open
    # unless nothing is occluded
    grazing = (np.abs(gamma - PI / 2) < 1e-6) & (vis < 1) & ~r["mirror"]
    assert np.all(got[grazing] <= 0.5 + 1e-6)


@gpu
@pytest.mark.parametrize("k", [0, 1, 2])
def test_the_lightings_specular_visibility_is_the_occlusion_relative_to_open(run, k):
    """gtao_specular_visibility: 1 where (nearly) nothing occludes, else the lobe's open
    share under the bent cone over its share under the open hemisphere of N, in [0, 1];
    the visibility itself where the open hemisphere leaves the lobe nothing."""
    case = run[f"specular_visibility {k}"]
    got, seen, open_ = (case.result("x")[:, i] for i in range(3))
    vis = case.arg("a")[:, 3]
    assert np.isfinite(got).all() and (got >= 0).all() and (got <= 1).all()
    assert (got[vis >= 0.999] == 1.0).all()
    rest = (vis < 0.999) & (open_ > 1e-4)
    np.testing.assert_allclose(got[rest], np.clip(seen[rest] / open_[rest], 0, 1),
                               rtol=1e-6, atol=1e-7)
    closed = (vis < 0.999) & (open_ <= 1e-4)
    np.testing.assert_allclose(got[closed], np.clip(vis[closed], 0, 1))


@gpu
def test_specular_occlusion_of_a_mirror_at_zero_visibility(run):
    """Visibility 0 leaves a cone of no width: a lobe of alpha > 0 (here those the shader
    treats as mirrors, alpha <= 0.00707, the 0.045^2 clamp among them) must be closed even
    for R exactly on the bent normal (the case a strict comparison in the mirror branch
    gets right)."""
    case = run["specular"]
    got = case.result("x")[:, 0]
    r = _spec_reference(case)
    rows = (r["vis"] == 0) & (r["alpha"] > 0) & r["mirror"] & (r["cos_d"] >= 1.0)
    assert np.count_nonzero(rows) > 0
    assert np.all(got[rows] == 0.0), got[rows]


@gpu
def test_specular_occlusion_matches_the_cone_overlap(run):
    case = run["specular"]
    got = case.result("x")[:, 0]
    r = _spec_reference(case)
    a, b, gamma, mirror = r["a"], r["b"], r["gamma"], r["mirror"]
    # a mirror: open where R is inside the visibility cone (ties left out)
    clear = mirror & (np.abs(gamma - a) > 1e-3)
    np.testing.assert_array_equal(got[clear], (gamma[clear] <= a[clear]).astype(np.float32))
    lobe = ~mirror
    cos_v = np.cos(a[lobe])
    cos_s = np.cos(b[lobe])
    one = np.ones_like(cos_v)

    def ratio(cv, cs, cd, ka, kb, kd):
        cs = np.clip(cs, -1.0, 1.0)
        return _oat_sander_cos(cv, cs, cd, ka, kb, kd) / (2 * PI * (1 - cs))

    # the cosines come from float32 arithmetic (sqrt(1 - v), (1 - a^2) / (1 + a^2), a dot
    # product): a couple of float32 steps each, which for the narrowest lobes and the
    # smallest visibilities is much of 1 - cos
    eps = 2 * F32_EPS
    want, spread = _propagated(ratio, [cos_v, cos_s, r["cos_d"][lobe], one, one, one],
                               [eps, eps, eps, ACOS_REL, ACOS_REL, ACOS_REL])
    atol = 1.5 * spread + 8 * F32_EPS
    m = assert_close(got[lobe], want, rtol=0, atol=atol, what="specular vs Oat-Sander",
                     inputs={"vis": r["vis"][lobe], "alpha": r["alpha"][lobe],
                             "gamma": gamma[lobe]})
    print(f"specular vs Oat-Sander margin {m:.3f}")
    true = _true_cap_intersection(a[lobe], b[lobe], gamma[lobe]) / _cap_area(b[lobe])
    err = np.abs(got[lobe] - true)
    print(f"specular vs true overlap: worst {err.max():.4f} of the lobe "
          f"({np.max(err - atol):.4f} less the float32 bound)")
    assert np.all(err <= OAT_SANDER_WORST + atol)

