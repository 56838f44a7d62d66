"""OIDN denoising on the CPU: quality against a known clean image, sanitising, errors, and
the background worker's keep-only-the-latest behaviour."""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

from himalaya.scene.denoise import BackgroundDenoiser, Denoiser, denoise, shared_denoiser

SIZE = 256


def synthetic_scene(size: int, textured: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(clean HDR colour, albedo, world normal): gradients, a shaded sphere-like disc and a
    tilted box, optionally on an 8-pixel checker the denoiser cannot recover from noise."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float32)
    u, v = (x + 0.5) / size, (y + 0.5) / size
    checker = ((x // 8 + y // 8) % 2) if textured else np.zeros_like(x)
    albedo = np.stack([0.25 + 0.5 * u, 0.3 + 0.4 * v, 0.6 - 0.3 * u], axis=-1)
    albedo *= (0.55 + 0.45 * checker)[..., None]
    normal = np.zeros((size, size, 3), np.float32)
    normal[..., 2] = 1.0
    r2 = (u - 0.35) ** 2 + (v - 0.4) ** 2
    disc = r2 < 0.2**2
    albedo[disc] = (0.9, 0.2, 0.1)
    bulge = np.stack([(u - 0.35) / 0.2, (v - 0.4) / 0.2,
                      np.sqrt(np.clip(0.04 - r2, 0.0, None)) / 0.2], axis=-1)
    normal[disc] = bulge[disc]
    box = (u > 0.6) & (u < 0.9) & (v > 0.55) & (v < 0.85)
    albedo[box] = (0.1, 0.8, 0.3)
    normal[box] = (0.0, 0.6, 0.8)
    shade = 0.4 + 2.0 * np.clip(normal @ np.array([0.3, 0.5, 0.8], np.float32), 0.0, None)
    clean = albedo * shade[..., None]
    return clean.astype(np.float32), albedo.astype(np.float32), normal.astype(np.float32)


def noisy_version(clean: np.ndarray, seed: int, spp: int = 8) -> np.ndarray:
    """Shot noise like an spp-sample Monte Carlo estimate: Poisson counts, so variance grows
    with brightness and dark pixels are often exactly 0."""
    rng = np.random.default_rng(seed)
    return (rng.poisson(clean * spp) / spp).astype(np.float32)


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def assert_valid_output(out: np.ndarray, h: int, w: int) -> None:
    assert out.shape == (h, w, 3) and out.dtype == np.float32
    assert np.isfinite(out).all()
    assert (out >= 0.0).all()


@pytest.fixture(scope="module")
def smooth() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    clean, albedo, normal = synthetic_scene(SIZE, textured=False)
    return clean, noisy_version(clean, seed=1), albedo, normal


def test_denoise_cuts_error_at_least_3x(smooth) -> None:
    clean, noisy, _, _ = smooth
    out = denoise(noisy)
    assert_valid_output(out, SIZE, SIZE)
    before, after = rmse(noisy, clean), rmse(out, clean)
    assert after * 3.0 <= before, f"RMSE {before:.4f} -> {after:.4f}"


@pytest.mark.parametrize("quality", ["fast", "balanced"])
def test_lower_qualities_still_denoise(smooth, quality) -> None:
    clean, noisy, _, _ = smooth
    out = denoise(noisy, quality=quality)
    assert_valid_output(out, SIZE, SIZE)
    assert rmse(out, clean) * 3.0 <= rmse(noisy, clean)


def test_aux_images_are_at_least_as_good(smooth) -> None:
    clean, noisy, albedo, normal = smooth
    plain = rmse(denoise(noisy), clean)
    with_aux = denoise(noisy, albedo=albedo, normal=normal)
    assert_valid_output(with_aux, SIZE, SIZE)
    assert rmse(with_aux, clean) <= plain
    assert rmse(denoise(noisy, albedo=albedo), clean) <= plain


def test_aux_keeps_texture_detail() -> None:
    # An 8-pixel checker under 8 spp is lost in the noise; the albedo image carries it.
    clean, albedo, normal = synthetic_scene(SIZE, textured=True)
    noisy = noisy_version(clean, seed=2)
    rng = np.random.default_rng(3)
    noisy_albedo = np.clip(albedo + rng.normal(0.0, 0.02, albedo.shape), 0.0, 1.0)
    plain = rmse(denoise(noisy), clean)
    with_aux = rmse(denoise(noisy, albedo=noisy_albedo.astype(np.float32), normal=normal),
                    clean)
    assert with_aux * 1.5 <= plain, f"plain {plain:.4f}, with aux {with_aux:.4f}"


def test_rgba_and_other_float_dtypes_accepted(smooth) -> None:
    clean, noisy, albedo, _ = smooth
    rgb = denoise(noisy, albedo=albedo)
    rgba = np.concatenate([noisy, np.full((SIZE, SIZE, 1), 7.0, np.float32)], axis=-1)
    np.testing.assert_array_equal(denoise(rgba, albedo=albedo), rgb)
    as64 = denoise(noisy.astype(np.float64), albedo=albedo.astype(np.float16))
    assert_valid_output(as64, SIZE, SIZE)
    assert rmse(as64, clean) * 3.0 <= rmse(noisy, clean)


def test_nan_inf_and_negatives_are_sanitised(smooth) -> None:
    clean, noisy, albedo, normal = smooth
    rng = np.random.default_rng(4)
    bad_color, bad_albedo, bad_normal = noisy.copy(), albedo.copy(), normal.copy()
    for image, values in ((bad_color, (np.nan, np.inf, -np.inf, -5.0)),
                          (bad_albedo, (np.nan, np.inf, -1.0, 3.0)),
                          (bad_normal, (np.nan, -np.inf, 4.0))):
        for value in values:
            ys, xs = rng.integers(0, SIZE, 40), rng.integers(0, SIZE, 40)
            image[ys, xs, rng.integers(0, 3, 40)] = value
    before = (bad_color.copy(), bad_albedo.copy(), bad_normal.copy())
    out = denoise(bad_color, albedo=bad_albedo, normal=bad_normal)
    assert_valid_output(out, SIZE, SIZE)
    # A few hundred poisoned samples must not spread: the frame still denoises well.
    assert rmse(out, clean) * 3.0 <= rmse(noisy, clean)
    for original, copy in zip((bad_color, bad_albedo, bad_normal), before, strict=True):
        np.testing.assert_array_equal(original, copy)   # caller's arrays untouched


def test_all_nan_frame_gives_black() -> None:
    out = denoise(np.full((32, 48, 3), np.nan, np.float32))
    assert_valid_output(out, 32, 48)
    # The network's biases leave ~1e-6 on an all-zero input; far below one 8-bit step.
    assert out.max() < 1e-4


@pytest.mark.parametrize("kwargs, match", [
    ({"albedo": np.zeros((64, 32, 3), np.float32)}, "albedo is 32x64"),
    ({"albedo": np.zeros((32, 32, 3), np.float32),
      "normal": np.zeros((32, 31, 3), np.float32)}, "normal is 31x32"),
    ({"normal": np.zeros((32, 32, 3), np.float32)}, "normal needs albedo"),
    ({"albedo": np.zeros((32, 32, 2), np.float32)}, r"\(H, W, 3\)"),
    ({"quality": "ultra"}, "quality"),
])
def test_bad_arguments_raise_value_error(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        denoise(np.zeros((32, 32, 3), np.float32), **kwargs)


def test_bad_color_raises() -> None:
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        denoise(np.zeros((32, 32), np.float32))
    with pytest.raises(ValueError, match="empty"):
        denoise(np.zeros((0, 32, 3), np.float32))
    with pytest.raises(TypeError, match="float"):
        denoise(np.zeros((32, 32, 3), np.uint8))


def test_device_is_reused_and_rebinding_is_clean(smooth) -> None:
    _, noisy, albedo, normal = smooth
    shared = shared_denoiser()
    assert shared_denoiser() is shared
    # Alternate sizes and input sets on the shared filter; each result must match a fresh
    # Denoiser's, so no image or setting from an earlier call leaks into a later one.
    calls = [dict(color=noisy, albedo=albedo, normal=normal),
             dict(color=noisy[:96, :80]),
             dict(color=noisy, albedo=albedo),
             dict(color=noisy[:96, :80], albedo=albedo[:96, :80], normal=normal[:96, :80])]
    shared_out = [denoise(c.pop("color"), **c) for c in [dict(x) for x in calls]]
    for call, got in zip(calls, shared_out, strict=True):
        with Denoiser() as fresh:
            want = fresh.denoise(call.pop("color"), **call)
        np.testing.assert_array_equal(got, want)
    assert shared_denoiser() is shared


def test_oidn_errors_carry_oidns_message() -> None:
    # Our validation keeps bad inputs away from OIDN, so provoke OIDN directly through the
    # filter this Denoiser owns and check that its message comes out of _check.
    with Denoiser() as den:
        flt = den._ensure_filter()
        import pyoidn

        flt.set_image("color", np.zeros((8, 8, 3), np.float32), pyoidn.OIDN_FORMAT_FLOAT3)
        flt.set_image("output", np.zeros((4, 4, 3), np.float32), pyoidn.OIDN_FORMAT_FLOAT3)
        flt.commit()
        with pytest.raises(RuntimeError, match="OIDN commit failed: image size mismatch"):
            den._check("commit")
        # The error was consumed; the same Denoiser works again.
        assert_valid_output(den.denoise(np.ones((8, 8, 3), np.float32)), 8, 8)


def test_closed_denoiser_raises() -> None:
    den = Denoiser()
    den.denoise(np.ones((8, 8, 3), np.float32))
    den.close()
    den.close()
    with pytest.raises(RuntimeError, match="closed"):
        den.denoise(np.ones((8, 8, 3), np.float32))


def test_missing_pyoidn_is_a_clear_runtime_error(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pyoidn", None)    # makes `import pyoidn` fail
    with pytest.raises(RuntimeError, match=r"'pyoidn' package .* not installed"):
        Denoiser().denoise(np.ones((8, 8, 3), np.float32))


# -- BackgroundDenoiser ------------------------------------------------------------------


class GatedDenoiser(Denoiser):
    """Blocks each job until released, so the test decides what is pending when."""

    def __init__(self) -> None:
        super().__init__()
        self.started = threading.Event()
        self.release = threading.Event()
        self.seen: list[float] = []
        self.inputs: list[np.ndarray] = []

    def denoise(self, color, **kwargs):  # type: ignore[override]
        self.seen.append(float(color[0, 0, 0]))
        self.inputs.append(color)
        self.started.set()
        assert self.release.wait(10.0)
        return super().denoise(color, **kwargs)


def test_background_keeps_only_the_latest(smooth) -> None:
    clean, noisy, albedo, normal = smooth
    gated = GatedDenoiser()
    with BackgroundDenoiser(gated) as bg:
        assert bg.result() is None and bg.idle
        first = noisy.copy()
        first[0, 0, 0] = 0.0
        bg.submit(first, albedo, normal, tag="frame-0")
        assert gated.started.wait(10.0)          # frame-0 is running, blocked on the gate
        for i in range(1, 5):
            img = noisy.copy()
            img[0, 0, 0] = float(i)
            bg.submit(img, albedo, normal, tag=f"frame-{i}")
            img[:] = np.nan                       # submit copied; the caller may reuse it
        assert bg.result() is None                # non-blocking while work is in flight
        assert not bg.idle
        gated.release.set()
        got = bg.wait(timeout=10.0)
        assert got is not None
        tag, image = got
        assert tag == "frame-4"
        assert gated.seen == [0.0, 4.0]           # frames 1-3 were superseded, never run
        assert (bg.submitted, bg.completed, bg.dropped) == (5, 2, 3)
        assert_valid_output(image, SIZE, SIZE)
        assert rmse(image, clean) * 3.0 <= rmse(noisy, clean)
        assert bg.result() is None                # each result is handed out once
    gated.close()


def test_background_with_the_real_denoiser(smooth) -> None:
    _, noisy, _, _ = smooth
    with BackgroundDenoiser(quality="fast") as bg:
        for i in range(4):
            bg.submit(noisy, tag=i)
        got = bg.wait(timeout=10.0)
        assert got is not None and got[0] == 3
        assert_valid_output(got[1], SIZE, SIZE)
        assert bg.completed + bg.dropped == bg.submitted == 4
        assert bg.dropped >= 2        # a denoise takes far longer than three submits
        assert bg.idle and bg.wait(timeout=0.0) is None


def test_background_then_runs_on_the_worker_and_owned_arrays_are_not_copied(smooth) -> None:
    _, noisy, albedo, normal = smooth
    gated = GatedDenoiser()
    gated.release.set()
    threads: list[str] = []

    def to_display(image: np.ndarray) -> np.ndarray:
        threads.append(threading.current_thread().name)
        return (np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)

    color = noisy.copy()
    done: list[str] = []
    with BackgroundDenoiser(gated) as bg:
        bg.submit(color, albedo, normal, tag="owned", then=to_display, owned=True,
                  done=lambda: done.append(threading.current_thread().name))
        got = bg.wait(timeout=10.0)
    assert got is not None and got[0] == "owned" and got[1].dtype == np.uint8
    assert threads and threads[0].startswith("himalaya-denoise")
    assert gated.inputs[0] is color  # handed over, not copied
    assert len(done) == 1 and done[0].startswith("himalaya-denoise")
    gated.close()


def test_background_done_is_called_once_for_every_job_denoised_failed_or_dropped() -> None:
    gated = GatedDenoiser()
    done: list[str] = []
    bg = BackgroundDenoiser(gated)
    image = np.ones((16, 16, 3), np.float32)
    bg.submit(image, tag="running", done=lambda: done.append("running"))
    assert gated.started.wait(10.0)
    bg.submit(image, tag="dropped", done=lambda: done.append("dropped"))
    bg.submit(image, tag="closed", done=lambda: done.append("closed"))
    assert done == ["dropped"]  # superseded before it started: at once
    gated.release.set()
    bg.close()  # the queued one is dropped, the running one finishes
    assert sorted(done) == ["closed", "dropped", "running"]
    gated.close()
    failing = Denoiser()
    failing.close()
    with BackgroundDenoiser(failing) as bg:
        bg.submit(image, tag="fails", done=lambda: done.append("fails"))
        with pytest.raises(RuntimeError):
            bg.wait(timeout=10.0)
    assert done[-1] == "fails"


def test_background_errors_surface_on_the_callers_thread() -> None:
    den = Denoiser()
    den.close()                        # every job on it fails with RuntimeError
    with BackgroundDenoiser(den) as bg:
        with pytest.raises(ValueError, match="albedo is"):
            bg.submit(np.ones((8, 8, 3), np.float32), np.ones((4, 8, 3), np.float32))
        bg.submit(np.ones((8, 8, 3), np.float32), tag="x")
        with pytest.raises(RuntimeError, match="Denoiser is closed"):
            bg.wait(timeout=10.0)
        assert bg.result() is None
    with pytest.raises(RuntimeError, match="BackgroundDenoiser is closed"):
        bg.submit(np.ones((8, 8, 3), np.float32))


def test_background_close_drops_pending_and_waits_for_running() -> None:
    gated = GatedDenoiser()
    bg = BackgroundDenoiser(gated)
    bg.submit(np.ones((16, 16, 3), np.float32), tag="running")
    assert gated.started.wait(10.0)
    bg.submit(np.ones((16, 16, 3), np.float32), tag="pending")
    closer = threading.Thread(target=bg.close)
    closer.start()
    closer.join(0.2)
    assert closer.is_alive()                     # close waits for the running job
    gated.release.set()
    closer.join(10.0)
    assert not closer.is_alive()
    assert (bg.submitted, bg.completed, bg.dropped) == (2, 1, 1)
    got = bg.result()
    assert got is not None and got[0] == "running"
    bg.close()
    gated.close()
