"""eval_brdf against glTF 2.0 appendix B (reference.gltf_brdf) on a grid of view and light
directions, roughness, metalness and colours, in axis-aligned and random frames, near the
peak of the sharpest lobe, and integrated into directional albedos (white furnace).

The reference is applied to the shader's deliberate clamps: perceptual roughness at least
MIN_PERCEPTUAL_ROUGHNESS, N.V at least MIN_N_DOT_V; the clamps are tested on their own.

Tolerances: relative 1e-4 for both lobes, with one documented exception. When V is within
a degree of -L, V.H = |V + L| / 2 is a small number the shader gets from float32 dot
products of unit vectors, good to ~eps, so its relative error is ~eps / V.H; the diffuse
lobe is proportional to 1 - F, which vanishes like 5 V.H, and inherits that. There the
diffuse bound is 1e-4 + 2 eps / |V + L|. Likewise F = f0 + (1 - f0)(1 - V.H)^5 is known
to ~5 eps (1 - f0) absolute, which is all of it for a black metal (f0 = 0) at V.H ~ 1: the
specular bound has an absolute floor of 10 eps (1 - f0) D Vis. Otherwise the specular lobe
meets 1e-4 everywhere, the sharpest lobe included, because the shader takes 1 - NoH^2 from
|N x H|^2.

White furnace: the albedo is integrated lobe by lobe with a 64 x 64 Gauss-Legendre rule
in each lobe's own importance map (reference.square_rule, reference.albedo_directions),
from the shader's values and from the reference's at the same directions.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.numerics import reference as ref
from tests.numerics.checks import F32_EPS, assert_all_finite, assert_close
from tests.numerics.harness import Batch, Case

pytestmark = pytest.mark.gpu

OP_EVAL = 7
MIN_ROUGHNESS = 0.045
MIN_N_DOT_V = 1e-4
NOV = np.array([1, 0.7, 0.3, 0.05, 1e-3, 1e-4, 0, -1e-4, -0.1])
NOL = np.array([1, 0.5, 0.1, 1e-3, 0, -1e-6, -0.2])
DPHI = np.array([0, np.pi / 2, np.pi])  # pi with N.V = N.L is the mirror configuration
ROUGHNESS = np.array([0, MIN_ROUGHNESS, 0.1, 0.25, 0.5, 1])
METALLIC = np.array([0, 0.5, 1])
BASES = np.array([[1, 1, 1], [0.8, 0.2, 0.1], [0, 0, 0]])
WHITE = np.ones(3)

# white furnace: configurations and the quadrature
FURNACE_ROUGHNESS = (0.0, 0.1, 0.25, 0.5, 1.0)
FURNACE_NOV = (1.0, 0.5, 0.1, 0.02)
PANELS, ORDER = 16, 4  # composite Gauss-Legendre per axis: 64 x 64 nodes per lobe


def _rotation(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def _direction(cos_t: np.ndarray, phi: np.ndarray) -> np.ndarray:
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    return np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1)


def _grid_rows(rng: np.random.Generator) -> dict[str, np.ndarray]:
    axes = np.meshgrid(NOV, NOL, DPHI, ROUGHNESS, METALLIC, np.arange(len(BASES)), indexing="ij")
    nov, nol, dphi, rough, metal, base = (a.ravel() for a in axes)
    n = len(nov)
    normal = np.tile([0.0, 0.0, 1.0], (n, 1))
    view = _direction(nov, np.zeros(n))
    light = _direction(nol, dphi)
    # every other row in a random frame: no exact zeros, no axis-aligned rounding
    turn = np.arange(n) % 2 == 1
    rot = _rotation(rng, int(turn.sum()))
    for v in (normal, view, light):
        v[turn] = np.einsum("nij,nj->ni", rot, v[turn])
    return {"n": normal, "v": view, "l": light, "rough": rough, "metal": metal, "base": base}


def _peak_rows(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Around the mirror direction of the sharpest lobes, at offsets of a few alpha."""
    rough = np.repeat([0.0, MIN_ROUGHNESS, 0.06, 0.1], 160)
    n = len(rough)
    alpha = np.maximum(rough, MIN_ROUGHNESS) ** 2
    offset = np.tile(np.repeat([0, 0.25, 0.5, 1, 2, 4, 8, 16], 20), 4) * alpha
    rot = _rotation(rng, n)
    normal = rot[:, :, 2]
    view = np.einsum("nij,nj->ni", rot, _direction(rng.uniform(0.05, 1, n), np.zeros(n)))
    h = np.einsum("nij,nj->ni", rot, _direction(np.cos(offset), rng.uniform(0, 2 * np.pi, n)))
    light = ref.reflect(view, h)
    keep = ref.dot(normal, light) > 1e-3
    return {
        "n": normal[keep],
        "v": view[keep],
        "l": light[keep],
        "rough": rough[keep],
        "metal": rng.choice(METALLIC, size=n)[keep],
        "base": rng.integers(0, 2, size=n)[keep],
    }


def _add(b: Batch, name: str, rows: dict[str, np.ndarray]) -> None:
    b.add(
        name,
        OP_EVAL,
        len(rows["n"]),
        a=np.c_[rows["n"], rows["metal"]],
        b=np.c_[rows["v"], rows["rough"]],
        c=rows["l"],
        d=BASES[rows["base"]],
    )


def furnace_directions(nov: float, rough: float) -> dict[str, np.ndarray]:
    view = np.array([np.sqrt(1.0 - nov * nov), 0.0, nov])
    u, _ = ref.square_rule(PANELS, ORDER)
    return {"view": view, **ref.albedo_directions(view, max(rough, MIN_ROUGHNESS) ** 2, u)}


def _furnace_configs():
    for metal in (0.0, 1.0):
        for rough in FURNACE_ROUGHNESS:
            for nov in FURNACE_NOV:
                yield metal, rough, nov


def _furnace_name(metal: float, rough: float, nov: float, lobe: str) -> str:
    return f"furnace m{metal:g} r{rough:g} nov{nov:g} {lobe}"


@pytest.fixture(scope="module")
def run(vk_ctx) -> dict[str, Case]:
    rng = np.random.default_rng(11)
    b = Batch("tests/numerics_brdf.comp")
    _add(b, "grid", _grid_rows(rng))
    _add(b, "peak", _peak_rows(rng))
    # the clamps: below the minimum roughness, and N.V below its minimum, shade exactly
    # like the minimum itself
    n = 64
    rows = _grid_rows(rng)
    pick = rng.choice(len(rows["n"]), n, replace=False)
    clamp = {k: np.repeat(v[pick], 4, axis=0) for k, v in rows.items()}
    clamp["rough"] = np.tile([MIN_ROUGHNESS, 0.0, 0.01, -1.0], n)
    _add(b, "clamp_roughness", clamp)
    k = 5
    nov = np.tile([MIN_N_DOT_V, 0.0, 1e-6, -1e-2, -1.0], k * 4)
    z = np.tile([0.0, 0.0, 1.0], (len(nov), 1))
    view = _direction(nov, np.zeros(len(nov)))
    light = _direction(np.repeat(rng.uniform(0.1, 1, 4 * k), 5), np.full(len(nov), 2.0))
    _add(
        b,
        "clamp_nov",
        {
            "n": z,
            "v": view,
            "l": light,
            # the clamp only shows in lobes narrow enough for N.V = 1e-4 to matter
            "rough": np.repeat(rng.choice([0.0, MIN_ROUGHNESS, 0.1], 4 * k), 5),
            "metal": np.repeat(rng.choice(METALLIC, 4 * k), 5),
            "base": np.zeros(len(nov), int),
        },
    )
    for metal, rough, nov in _furnace_configs():
        dirs = furnace_directions(nov, rough)
        for lobe in _lobes(metal):
            m = len(dirs[lobe])
            b.add(
                _furnace_name(metal, rough, nov, lobe),
                OP_EVAL,
                m,
                a=[0.0, 0.0, 1.0, metal],
                b=[*dirs["view"], rough],
                c=dirs[lobe],
                d=WHITE,
            )
    return b.run(vk_ctx)


def _roughness(case: Case) -> np.ndarray:
    return np.maximum(case.arg("b")[:, 3], MIN_ROUGHNESS)


def _reference(case: Case, min_nov: float = MIN_N_DOT_V) -> tuple[np.ndarray, np.ndarray]:
    """The float64 BRDF of the case's inputs, N.V clamped as the shader does (0: not)."""
    return ref.gltf_brdf(
        case.arg("a", 3),
        case.arg("b", 3),
        case.arg("c", 3),
        case.arg("d", 3),
        case.arg("a")[:, 3],
        _roughness(case),
        min_nov=min_nov,
    )


def test_no_nan_or_inf_in_any_output(run):
    assert_all_finite(run)


@pytest.mark.parametrize("name", ["grid", "peak"])
def test_eval_brdf_matches_glTF_appendix_b(run, name):
    case = run[name]
    n, v, light = case.arg("a", 3), case.arg("b", 3), case.arg("c", 3)
    nol = ref.dot(ref.normalize(n), ref.normalize(light))
    # within float32 rounding of the horizon the shader and float64 may disagree on
    # whether L is lit; those rows are covered by the finiteness test
    lit = nol > 1e-6
    unlit = nol < -1e-6
    diffuse, specular = case.result("x", 3), case.result("y", 3)
    assert np.all(diffuse[unlit] == 0) and np.all(specular[unlit] == 0)
    assert np.all(diffuse >= 0) and np.all(specular >= 0)
    want_d, want_s = _reference(case)
    inputs = {
        "N": n[lit],
        "V": v[lit],
        "L": light[lit],
        "rough": case.arg("b")[lit, 3],
        "metal": case.arg("a")[lit, 3],
    }
    # F = f0 + (1 - f0)(1 - V.H)^5 with 1 - V.H from a float32 dot: good to ~eps absolute,
    # so F to ~5 eps (1 - f0), which only shows where f0 = 0 (a black metal) and V.H ~ 1
    f0 = ref.specular_f0(case.arg("d", 3), case.arg("a")[:, 3])
    _, d_times_v = ref.gltf_brdf(n, v, light, WHITE, 1.0, _roughness(case), min_nov=MIN_N_DOT_V)
    assert_close(
        specular[lit],
        want_s[lit],
        rtol=1e-4,
        atol=(10 * F32_EPS * (1 - f0) * d_times_v)[lit],
        what=f"{name} specular",
        inputs=inputs,
    )
    opposite = np.maximum(np.linalg.norm(v + light, axis=1), F32_EPS)[lit, None]
    assert_close(
        diffuse[lit],
        want_d[lit],
        rtol=1e-4 + 2 * F32_EPS / opposite,
        what=f"{name} diffuse",
        inputs=inputs,
    )


def test_roughness_clamp(run):
    """Perceptual roughness 0, 0.01 and -1 shade exactly like MIN_PERCEPTUAL_ROUGHNESS."""
    case = run["clamp_roughness"]
    for field in ("x", "y"):
        out = case.raw(field).reshape(-1, 4, 4)
        for k in range(1, 4):
            np.testing.assert_array_equal(out[:, k], out[:, 0])


def test_n_dot_v_clamp(run):
    """N.V at or below MIN_N_DOT_V (0, 1e-6, negative) uses MIN_N_DOT_V in the visibility
    term: compared with the reference at the clamp, which differs from the unclamped one
    (infinite at 0, negative below it)."""
    case = run["clamp_nov"]
    want_d, want_s = _reference(case)
    assert_close(case.result("y", 3), want_s, rtol=1e-4, what="specular at clamped N.V")
    assert_close(case.result("x", 3), want_d, rtol=1e-4, atol=1e-9, what="diffuse")
    nov = case.arg("b")[:, 2]
    assert np.all(nov[::5] == np.float32(MIN_N_DOT_V))
    below = nov < np.float32(MIN_N_DOT_V)
    with np.errstate(all="ignore"):
        _, unclamped = _reference(case, min_nov=0.0)
        differs = ~np.isclose(unclamped[below], want_s[below], rtol=1e-3)
    assert np.all(differs | ~np.isfinite(unclamped[below]))


def _lobes(metal: float) -> tuple[str, ...]:
    return ("diffuse", "specular") if metal == 0.0 else ("specular",)


def _albedo(run, metal: float, rough: float, nov: float, reference: bool) -> float:
    """Directional albedo int (diffuse + specular) N.L dw, lobe by lobe, each from the
    evaluations at the nodes of its own importance map."""
    _, weights = ref.square_rule(PANELS, ORDER)
    dirs = furnace_directions(nov, rough)
    total = 0.0
    for lobe in _lobes(metal):
        case = run[_furnace_name(metal, rough, nov, lobe)]
        k = ("diffuse", "specular").index(lobe)
        value = _reference(case)[k] if reference else case.result("xy"[k], 3)
        nol = np.maximum(dirs[lobe][:, 2], 0.0)
        total += float(np.sum(weights * value[:, 0] * nol * dirs[f"{lobe}_inv_pdf"]))
    return total


@pytest.mark.parametrize("metal", [0.0, 1.0])
def test_white_furnace_matches_the_reference_integral(run, metal):
    for rough in FURNACE_ROUGHNESS:
        for nov in FURNACE_NOV:
            got = _albedo(run, metal, rough, nov, reference=False)
            want = _albedo(run, metal, rough, nov, reference=True)
            assert abs(got - want) <= 1e-3, (metal, rough, nov, got, want)


def test_white_furnace_metal_never_gains_energy(run):
    """F0 = 1 and single scattering: the albedo is at most 1 (the quadrature is good to
    ~2e-4, measured against a 4x finer rule and 1 - ln 2 at alpha = 1, N.V = 1)."""
    for rough in FURNACE_ROUGHNESS:
        for nov in FURNACE_NOV:
            albedo = _albedo(run, 1.0, rough, nov, reference=False)
            assert 0.0 < albedo <= 1.0 + 5e-4, (rough, nov, albedo)
    assert _albedo(run, 1.0, 0.0, 1.0, reference=False) == pytest.approx(1.0, abs=1e-3)
    assert _albedo(run, 1.0, 1.0, 1.0, reference=False) == pytest.approx(1 - np.log(2), abs=1e-3)


def test_white_furnace_dielectric_at_normal_incidence(run):
    """At N.V = 1 the white dielectric stays at or below 1. It does not at grazing view:
    glTF's fresnel_mix weights the diffuse lobe by 1 - F(V.H) of each light direction,
    not by what the specular lobe reflected, so a smooth white dielectric reflects
    1.025 at N.V = 0.5 and 1.8 at N.V = 0.02 in the model itself (the reference agrees:
    see test_white_furnace_matches_the_reference_integral)."""
    for rough in FURNACE_ROUGHNESS:
        albedo = _albedo(run, 0.0, rough, 1.0, reference=False)
        assert 0.95 < albedo <= 1.0 + 5e-4, (rough, albedo)


def test_white_furnace_diffuse_lobe_of_a_metal_is_zero(run):
    for rough in FURNACE_ROUGHNESS:
        for nov in FURNACE_NOV:
            case = run[_furnace_name(1.0, rough, nov, "specular")]
            assert np.all(case.result("x", 3) == 0)
