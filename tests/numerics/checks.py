"""Comparisons for the numerics tests that name the worst input when they fail."""

from __future__ import annotations

import numpy as np

from tests.numerics.harness import Case

F32_EPS = float(np.finfo(np.float32).eps)  # 2^-23


def assert_all_finite(cases: dict[str, Case]) -> None:
    """No NaN or Inf in any output of any row, whatever the inputs were."""
    bad = []
    for name, case in cases.items():
        assert case.out is not None
        for field in ("x", "y"):
            rows = np.flatnonzero(~np.all(np.isfinite(case.out[field]), axis=1))
            if rows.size:
                i = rows[0]
                bad.append(
                    f"{name}[{i}] ({rows.size} rows) {field}={case.out[field][i]} "
                    f"from a={case.rows['a'][i]} b={case.rows['b'][i]} c={case.rows['c'][i]} "
                    f"d={case.rows['d'][i]} head={case.rows['head'][i]}"
                )
    assert not bad, "non-finite outputs:\n" + "\n".join(bad)


def assert_close(
    got: np.ndarray,
    want: np.ndarray,
    *,
    rtol: float | np.ndarray,
    atol: float | np.ndarray = 0.0,
    what: str = "",
    inputs: dict[str, np.ndarray] | None = None,
) -> float:
    """|got - want| <= rtol |want| + atol elementwise; returns the largest relative error
    (relative to the bound), so tests can also say how much margin they have."""
    got = np.asarray(got, np.float64)
    want = np.asarray(want, np.float64)
    assert got.shape == want.shape, f"{what}: shape {got.shape} != {want.shape}"
    assert np.all(np.isfinite(want)), f"{what}: reference not finite (bad test inputs)"
    bound = rtol * np.abs(want) + atol
    err = np.abs(got - want)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(bound > 0, err / bound, np.where(err > 0, np.inf, 0.0))
    flat = ratio.reshape(len(ratio), -1).max(axis=1) if ratio.ndim > 1 else ratio
    worst = int(np.argmax(flat)) if flat.size else 0
    if flat.size and not flat[worst] <= 1.0:
        detail = ""
        if inputs:
            detail = " at " + ", ".join(f"{k}={np.asarray(v)[worst]}" for k, v in inputs.items())
        raise AssertionError(
            f"{what}: {np.count_nonzero(flat > 1.0)} of {flat.size} rows out of tolerance "
            f"(rtol {np.max(rtol):g}, atol {np.max(atol):g}); worst row {worst}: got {got[worst]}, "
            f"want {want[worst]}{detail}"
        )
    return float(flat.max()) if flat.size else 0.0


def unit_rows(v: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.asarray(v, np.float64), axis=-1)
