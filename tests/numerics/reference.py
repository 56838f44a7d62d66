"""Float64 numpy references for the shared GLSL, written from the literature rather than
from the shaders: where the GLSL uses an algebraically rearranged or guarded form, this
module uses the published one.

- GGX distribution: Walter et al. 2007, "Microfacet Models for Refraction through Rough
  Surfaces", eq. 33 (D = a^2 / (pi cos^4 (a^2 + tan^2)^2)) and eq. 35-36 (sampling).
- Smith masking-shadowing: Heitz 2014, "Understanding the Masking-Shadowing Function in
  Microfacet-Based BRDFs", eq. 72 (GGX Lambda) and eq. 99 (height-correlated G2).
- Visible normals: Heitz 2018, "Sampling the GGX Distribution of Visible Normals",
  D_V(H) = G1(V) max(0, V.H) D(H) / V.z.
- Fresnel: Schlick 1994, F = F0 + (F90 - F0)(1 - cos)^5.
- Material model: glTF 2.0 specification, appendix B (metallic-roughness BRDF).
- Energy compensation: Fdez-Aguera 2019 / Turquin 2019, 1 + F0 (1 / E - 1).
- ACES: Stephen Hill's fit (BakingLab ACES.hlsl), matrices as published (row-major).
- sRGB: IEC 61966-2-1 encoding; luminance with the Rec. 709 / sRGB primaries.

All functions broadcast over leading axes; vectors are (..., 3).
"""

from __future__ import annotations

import numpy as np

PI = np.pi
HALF_MAX = 65504.0  # largest finite IEEE binary16
DIELECTRIC_F0 = 0.04  # glTF: IOR 1.5

# -- vectors ------------------------------------------------------------------------------


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(np.asarray(a, np.float64) * np.asarray(b, np.float64), axis=-1)


def normalize(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def spherical(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Unit vectors around +Z."""
    s = np.sin(theta)
    return np.stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)], axis=-1)


def reflect(v: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The mirror direction of v (pointing away from the surface) about h."""
    return 2.0 * dot(v, h)[..., None] * h - v


# -- BRDF terms ---------------------------------------------------------------------------


def ggx_d(cos_h: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Walter 2007 eq. 33, with chi+(cos) and its limit a^2 / pi at cos = 0."""
    c = np.asarray(cos_h, np.float64)
    a2 = np.asarray(alpha, np.float64) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        tan2 = (1.0 - c * c) / (c * c)
        d = a2 / (PI * c**4 * (a2 + tan2) ** 2)
    return np.where(c > 0.0, d, np.where(c == 0.0, a2 / PI, 0.0))


def smith_lambda(cos_t: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Heitz 2014 eq. 72: Lambda(w) = (-1 + sqrt(1 + a^2 tan^2 theta)) / 2, for cos > 0."""
    c = np.asarray(cos_t, np.float64)
    tan2 = (1.0 - c * c) / (c * c)
    return 0.5 * (np.sqrt(1.0 + np.asarray(alpha, np.float64) ** 2 * tan2) - 1.0)


def smith_g1(cos_v: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + smith_lambda(cos_v, alpha))


def smith_g2_correlated(nov: np.ndarray, nol: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Heitz 2014 eq. 99, the height-correlated masking-shadowing, for N.V, N.L > 0."""
    return 1.0 / (1.0 + smith_lambda(nov, alpha) + smith_lambda(nol, alpha))


def smith_visibility(nov: np.ndarray, nol: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """V = G2 / (4 N.L N.V). Where one cosine is 0 (and the other is not) this is the limit
    1 / (2 alpha cos_other): Lambda grows like alpha / (2 cos)."""
    nov = np.asarray(nov, np.float64)
    nol = np.asarray(nol, np.float64)
    alpha = np.asarray(alpha, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = smith_g2_correlated(nov, nol, alpha) / (4.0 * nov * nol)
        limit = 0.5 / (alpha * np.maximum(nov, nol))
    return np.where((nov > 0) & (nol > 0), v, limit)


def schlick(f0: np.ndarray, f90: np.ndarray, cos_t: np.ndarray) -> np.ndarray:
    """Schlick 1994 with cos clamped to [0, 1]."""
    m = 1.0 - np.clip(np.asarray(cos_t, np.float64), 0.0, 1.0)
    return f0 + (np.asarray(f90, np.float64) - f0) * m**5


def perceptual_to_alpha(roughness: np.ndarray, min_roughness: float = 0.0) -> np.ndarray:
    r = np.clip(np.asarray(roughness, np.float64), min_roughness, 1.0)
    return r * r


def specular_f0(base: np.ndarray, metallic: np.ndarray) -> np.ndarray:
    m = np.clip(np.asarray(metallic, np.float64), 0.0, 1.0)[..., None]
    return DIELECTRIC_F0 * (1.0 - m) + np.asarray(base, np.float64) * m


def diffuse_color(base: np.ndarray, metallic: np.ndarray) -> np.ndarray:
    m = np.clip(np.asarray(metallic, np.float64), 0.0, 1.0)[..., None]
    return np.asarray(base, np.float64) * (1.0 - m)


def energy_compensation(f0: np.ndarray, albedo: np.ndarray) -> np.ndarray:
    """1 + F0 (1 / E - 1), E the directional albedo of the lobe with F0 = 1."""
    return (
        1.0 + np.asarray(f0, np.float64) * (1.0 / np.asarray(albedo, np.float64) - 1.0)[..., None]
    )


def gltf_brdf(
    n: np.ndarray,
    v: np.ndarray,
    light: np.ndarray,
    base: np.ndarray,
    metallic: np.ndarray,
    roughness: np.ndarray,
    *,
    min_nov: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(diffuse, specular) of glTF 2.0 appendix B for unit n, v, light; both 0 where
    N.L <= 0. ``roughness`` is perceptual (alpha = roughness^2); ``min_nov`` clamps N.V in
    the visibility term only, as the shader does.

    Float32 "unit" vectors are unit only to ~1e-7, which near the peak of the sharpest
    lobe (alpha^2 = 4e-6) is a 5% change in 1 - NoH^2: the cosines are taken between
    renormalized vectors. The half vector is normalize(v + light) of the vectors as given
    (renormalizing them first would move it where v is nearly -light), and n where
    v = -light exactly, the shader's choice for an undefined half vector."""
    n, v, light = np.broadcast_arrays(*(np.asarray(x, np.float64) for x in (n, v, light)))
    s = v + light
    length = np.linalg.norm(s, axis=-1, keepdims=True)
    n = normalize(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(length > 0, s / length, n)
    v, light = normalize(v), normalize(light)
    nol = dot(n, light)
    nov = np.maximum(dot(n, v), min_nov)
    alpha = perceptual_to_alpha(roughness)
    f0 = specular_f0(base, metallic)
    f = schlick(f0, 1.0, dot(v, h)[..., None])
    lit = (nol > 0.0)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        vis = smith_visibility(nov, np.maximum(nol, 1e-300), alpha)
        spec = f * (ggx_d(np.clip(dot(n, h), 0.0, 1.0), alpha) * vis)[..., None]
    diff = (1.0 - f) * diffuse_color(base, metallic) / PI
    return np.where(lit, diff, 0.0), np.where(lit, spec, 0.0)


# -- sampling -----------------------------------------------------------------------------


def bit_reverse32(i: np.ndarray) -> np.ndarray:
    x = np.asarray(i, np.uint64) & np.uint64(0xFFFFFFFF)
    out = np.zeros_like(x)
    for bit in range(32):
        out |= ((x >> np.uint64(bit)) & np.uint64(1)) << np.uint64(31 - bit)
    return out


def radical_inverse(i: np.ndarray) -> np.ndarray:
    """Van der Corput base 2, exact in float64: sum of bit k of i times 2^-(k+1)."""
    return bit_reverse32(i).astype(np.float64) / 2.0**32


def radical_inverse_f32(i: np.ndarray) -> np.ndarray:
    """The float32 the sampler promises: the radical inverse truncated to 24 bits, so the
    value is exact and below 1 (equal to radical_inverse for i < 2^24)."""
    return (np.floor(radical_inverse(i) * 2.0**24) / 2.0**24).astype(np.float32)


def cosine_pdf(w: np.ndarray) -> np.ndarray:
    return np.maximum(np.asarray(w, np.float64)[..., 2], 0.0) / PI


def ggx_half_sample(u: np.ndarray, alpha: float) -> np.ndarray:
    """Walter 2007 eq. 35-36: theta = atan(alpha sqrt(u1 / (1 - u1))), phi = 2 pi u2."""
    u = np.asarray(u, np.float64)
    theta = np.arctan(alpha * np.sqrt(u[..., 0] / (1.0 - u[..., 0])))
    return spherical(theta, 2.0 * PI * u[..., 1])


def ggx_half_pdf(h: np.ndarray, alpha: float) -> np.ndarray:
    """Density per solid angle of D(h) cos(theta_h), which integrates to 1. Directions
    are renormalized: 1 - cos^2 of a float32 "unit" vector is off by ~1e-7, which is
    most of it near the peak of a sharp lobe."""
    c = normalize(h)[..., 2]
    return ggx_d(c, alpha) * np.maximum(c, 0.0)


def ggx_vndf_pdf(v: np.ndarray, h: np.ndarray, alpha: float) -> np.ndarray:
    """Heitz 2018: D_V(h) = G1(v) max(0, v.h) D(h) / v.z, for v.z > 0 (local frame);
    renormalized like ggx_half_pdf."""
    v = normalize(v)
    h = normalize(h)
    return (
        smith_g1(v[..., 2], alpha)
        * np.maximum(dot(v, h), 0.0)
        * ggx_d(h[..., 2], alpha)
        / (v[..., 2])
    )


def ggx_vndf_sample(v: np.ndarray, u: np.ndarray, alpha: float) -> np.ndarray:
    """Heitz 2018, listing 1 (isotropic): a visible normal for v (local frame, v.z > 0).
    A different construction from the shader's spherical caps, with the same density."""
    v = np.asarray(v, np.float64)
    u = np.asarray(u, np.float64)
    vh = normalize(np.stack([alpha * v[..., 0], alpha * v[..., 1], v[..., 2]], axis=-1))
    lensq = vh[..., 0] ** 2 + vh[..., 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (
            np.stack([-vh[..., 1], vh[..., 0], np.zeros_like(lensq)], axis=-1)
            / np.sqrt(lensq)[..., None]
        )
    t1 = np.where((lensq > 0)[..., None], t1, np.array([1.0, 0.0, 0.0]))
    t2 = np.cross(vh, t1)
    r = np.sqrt(u[..., 0])
    phi = 2.0 * PI * u[..., 1]
    p1 = r * np.cos(phi)
    p2 = r * np.sin(phi)
    s = 0.5 * (1.0 + vh[..., 2])
    p2 = (1.0 - s) * np.sqrt(1.0 - p1 * p1) + s * p2
    p3 = np.sqrt(np.maximum(0.0, 1.0 - p1 * p1 - p2 * p2))
    nh = p1[..., None] * t1 + p2[..., None] * t2 + p3[..., None] * vh
    return normalize(
        np.stack([alpha * nh[..., 0], alpha * nh[..., 1], np.maximum(0.0, nh[..., 2])], axis=-1)
    )


def hemisphere_u_map(u1: np.ndarray, u2: np.ndarray, alpha: float) -> np.ndarray:
    """Inverse of the CDF coordinates used for binning: u1 = s^2 / (1 + s^2) with
    s = tan(theta) / alpha, phi = 2 pi u2 (GGX-half sampling; alpha 1 is the cosine)."""
    return ggx_half_sample(np.stack([u1, u2], axis=-1), alpha)


def u_coordinates(w: np.ndarray, alpha: float) -> np.ndarray:
    """(u1, u2) of unit directions w in the map of ``hemisphere_u_map``."""
    w = np.asarray(w, np.float64)
    rho2 = w[..., 0] ** 2 + w[..., 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = rho2 / (alpha * alpha * w[..., 2] ** 2)
        u1 = np.where(np.isinf(s2), 1.0, s2 / (1.0 + s2))
    u2 = np.mod(np.arctan2(w[..., 1], w[..., 0]) / (2.0 * PI), 1.0)
    return np.stack([u1, u2], axis=-1)


def bin_probabilities(
    pdf, u1_edges: np.ndarray, u2_edges: np.ndarray, alpha: float, order: int = 16
) -> np.ndarray:
    """Integral of a density over each cell of the (u1, u2) grid of ``hemisphere_u_map``.

    With the GGX-half density p_h the map carries du1 du2 to p_h dw, so a cell holds
    the integral of pdf / p_h over du1 du2; u1 = 1 - t^2 removes the 1 / sqrt(1 - u1)
    that pdf / p_h has at the horizon. Gauss-Legendre in t and u2 per cell."""
    x, wx = np.polynomial.legendre.leggauss(order)
    out = np.zeros((len(u1_edges) - 1, len(u2_edges) - 1))
    for i in range(len(u1_edges) - 1):
        t_lo, t_hi = np.sqrt(1.0 - u1_edges[i + 1]), np.sqrt(1.0 - u1_edges[i])
        t = 0.5 * (t_hi - t_lo) * x + 0.5 * (t_hi + t_lo)
        wt = 0.5 * (t_hi - t_lo) * wx * 2.0 * t  # du1 = 2 t dt
        for j in range(len(u2_edges) - 1):
            lo, hi = u2_edges[j], u2_edges[j + 1]
            u2 = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
            w2 = 0.5 * (hi - lo) * wx
            tt, uu = np.meshgrid(t, u2, indexing="ij")
            h = hemisphere_u_map(1.0 - tt * tt, uu, alpha)
            ratio = pdf(h) / ggx_half_pdf(h, alpha)
            out[i, j] = np.sum(ratio * wt[:, None] * w2[None, :])
    return out


# -- quadrature ---------------------------------------------------------------------------


def gauss_legendre_01(panels: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, 1.0, panels + 1)
    lo, hi = edges[:-1, None], edges[1:, None]
    return ((hi - lo) / 2 * x + (hi + lo) / 2).ravel(), ((hi - lo) / 2 * w).ravel()


def square_rule(panels: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (u1, u2) and weights of a product rule on [0, 1)^2 with u1 = 1 - t^2: every
    hemisphere warp here has sqrt(1 - u1) in it (the cosine's z, the rim of the visible
    normals' disk), and in t the integrand is smooth there."""
    t, wt = gauss_legendre_01(panels, order)
    u2, w2 = gauss_legendre_01(panels, order)
    tt, uu = np.meshgrid(t, u2, indexing="ij")
    weights = (wt * 2.0 * t)[:, None] * w2[None, :]
    return np.stack([1.0 - tt.ravel() ** 2, uu.ravel()], axis=-1), weights.ravel()


def albedo_directions(view: np.ndarray, alpha: float, u: np.ndarray) -> dict[str, np.ndarray]:
    """Light directions and 1 / pdf at the nodes u for the two lobes of a BRDF seen from
    ``view`` (local frame): cosine-weighted for the diffuse lobe, the reflections of
    visible normals (Heitz 2018) for a GGX lobe of roughness alpha. Then
    int f N.L dw = sum(weights * f * N.L * inv_pdf) lobe by lobe."""
    view = np.asarray(view, np.float64)
    diffuse = hemisphere_u_map(u[:, 0], u[:, 1], 1.0)
    h = ggx_vndf_sample(view, u, alpha)
    return {
        "diffuse": diffuse,
        "diffuse_inv_pdf": 1.0 / cosine_pdf(diffuse),
        "specular": reflect(view, h),
        "specular_inv_pdf": 4.0 * dot(view, h) / ggx_vndf_pdf(view, h, alpha),
    }


# -- colour -------------------------------------------------------------------------------

ACES_INPUT = np.array(
    [[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]]
)
ACES_OUTPUT = np.array(
    [[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]]
)


def aces_fitted(c: np.ndarray) -> np.ndarray:
    """Hill's RRTAndODTFit between the sRGB->ACES and ACES->sRGB matrices, saturated."""
    v = np.asarray(c, np.float64) @ ACES_INPUT.T
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return np.clip((a / b) @ ACES_OUTPUT.T, 0.0, 1.0)


def srgb_encode(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1: 12.92 c up to 0.0031308, then 1.055 c^(1/2.4) - 0.055; c in [0, 1]."""
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055)


def luminance(c: np.ndarray) -> np.ndarray:
    return np.asarray(c, np.float64) @ np.array([0.2126, 0.7152, 0.0722])


def sanitize(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, np.float64)
    return np.clip(np.where(np.isnan(c), 0.0, c), 0.0, HALF_MAX)
