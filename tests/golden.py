"""Golden-image comparison: FLIP over where the reference holds content.

A golden image is a frame the renderer once made, kept to notice when its output moves.
It is a regression guard, not a correctness reference: whether a frame is right is for
the analytic and path-traced tests to say. A mean FLIP over the whole frame lets a large
local error pass when sky fills most of it (a specular highlight gone from a helmet that
covers a sixth of the frame moves the whole-frame mean by a sixth of what it does to the
helmet), so the comparison is made on the crop of the reference that holds content, and
on a high percentile of the per-pixel error as well as its mean: the mean catches a
drift spread over the content, the percentile one small region that went wrong.

The crop comes from the reference alone, so a test image cannot move it: the background
(sky or clear colour) varies with elevation but hardly along a row, so each row's
background is estimated from its outermost columns, and every pixel that differs from it
by more than a few 8-bit levels is content.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# per-pixel LDR FLIP of two 8-bit frames, computed on whole frames so the crop's edge
# sees its neighbours: the one the comparisons with the path tracer use
from himalaya.app.reference_flip import flip_map

# columns at each side of a row taken as that row's background
BORDER_COLUMNS = 3
# 8-bit levels by which a pixel must differ from its row's background to be content: over
# the sky's own variation along a row (at most 1 level in the shipped references), under
# any edge of a drawn object
CONTENT_TOLERANCE = 6
# pixels added round the content's bounding box: FLIP's spatial filters carry the error
# of a moved silhouette a few pixels out into the background
CROP_MARGIN = 4
PERCENTILE = 99.0


@dataclass(frozen=True)
class Crop:
    """Rows [top, bottom) and columns [left, right) of an image."""

    top: int
    bottom: int
    left: int
    right: int

    def of(self, image: np.ndarray) -> np.ndarray:
        return image[self.top : self.bottom, self.left : self.right]

    def fraction(self, shape: tuple[int, ...]) -> float:
        """Share of an image of ``shape`` (rows, columns, ...) the crop covers."""
        return (self.bottom - self.top) * (self.right - self.left) / (shape[0] * shape[1])


@dataclass(frozen=True)
class GoldenScore:
    crop: Crop
    mean: float  # mean per-pixel FLIP over the crop
    high: float  # PERCENTILE-th percentile of per-pixel FLIP over the crop
    whole_mean: float  # mean FLIP over the whole frame: the old measure, kept for reports

    def describe(self, shape: tuple[int, ...]) -> str:
        c = self.crop
        return (
            f"crop rows {c.top}:{c.bottom} cols {c.left}:{c.right} "
            f"({100 * c.fraction(shape):.0f}% of the frame): mean FLIP {self.mean:.5f}, "
            f"p{PERCENTILE:g} {self.high:.4f}; whole-frame mean {self.whole_mean:.5f}"
        )


def content_mask(reference: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of the reference that differ from their row's background."""
    rgb = reference[..., :3].astype(np.int32)
    if rgb.shape[1] <= 2 * BORDER_COLUMNS:
        raise ValueError(f"a {rgb.shape[1]}-pixel-wide image has no room for a background")
    border = np.concatenate([rgb[:, :BORDER_COLUMNS], rgb[:, -BORDER_COLUMNS:]], axis=1)
    background = np.median(border, axis=1)  # (H, 3)
    return (np.abs(rgb - background[:, None, :]) > CONTENT_TOLERANCE).any(axis=-1)


def content_crop(reference: np.ndarray) -> Crop:
    """The bounding box of the reference's content, grown by CROP_MARGIN, in the frame."""
    rows, cols = np.nonzero(content_mask(reference))
    if rows.size == 0:
        raise ValueError("the reference holds nothing but background: it guards nothing")
    h, w = reference.shape[:2]
    return Crop(
        top=max(0, int(rows.min()) - CROP_MARGIN),
        bottom=min(h, int(rows.max()) + 1 + CROP_MARGIN),
        left=max(0, int(cols.min()) - CROP_MARGIN),
        right=min(w, int(cols.max()) + 1 + CROP_MARGIN),
    )


def golden_score(reference: np.ndarray, test: np.ndarray) -> GoldenScore:
    crop = content_crop(reference)
    error = flip_map(reference, test)
    inside = crop.of(error)
    return GoldenScore(
        crop=crop,
        mean=float(inside.mean()),
        high=float(np.percentile(inside, PERCENTILE)),
        whole_mean=float(error.mean()),
    )


def assert_matches_golden(
    reference: np.ndarray, test: np.ndarray, *, max_mean: float, max_high: float
) -> GoldenScore:
    """Fail unless the crop's mean FLIP is at most ``max_mean`` and its PERCENTILE-th
    percentile at most ``max_high``; the message gives every number either way."""
    score = golden_score(reference, test)
    report = score.describe(reference.shape)
    assert score.mean <= max_mean, f"mean FLIP over the crop over {max_mean}: {report}"
    assert score.high <= max_high, f"p{PERCENTILE:g} FLIP over the crop over {max_high}: {report}"
    return score


# The goldens (and other frozen texels) were made on lavapipe. Another device rasterizes
# edges, picks mips and quantizes bilinear weights differently; on an NVIDIA H200 the
# crop means came to 0.013 (default), 0.016 (DamagedHelmet) and 0.034 (AlphaBlendModeTest,
# minified alpha-masked checkers), differences only at edges and in masked texels, which
# any limit loose enough for them would not catch a regression with.
REFERENCE_DEVICE_TYPE = "cpu"


def skip_unless_reference_device(ctx) -> None:
    import pytest

    if ctx.caps.device_type != REFERENCE_DEVICE_TYPE:
        pytest.skip(f"frozen lavapipe output: {ctx.caps.device_name} is not the device "
                    "the references were made on (a regression guard for CI)")
