"""Input validation at the boundary: every check raises ``ValueError`` naming the field and the value."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def finite_array(name: str, value: ArrayLike, shape: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array after checking shape and finiteness.

    Raises:
        ValueError: wrong shape, non-numeric content, NaN or inf; the message names ``name``.
    """
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":  # not booleans, strings or objects read as numbers
            raise TypeError
        arr = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {value!r}") from exc
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape} ({_short(value)})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {_short(value)}")
    return arr


def sum_is_finite(a: NDArray[np.float64]) -> bool:
    """The cheap finiteness check of a hot path: True if the sum of ``a`` is finite (every element is, and
    the sum does not overflow). np.add.reduce is what np.sum runs, without its Python-level dispatch."""
    return math.isfinite(np.add.reduce(a, axis=None))


def finite_vector(name: str, value: ArrayLike, n: int) -> NDArray[np.float64]:
    """:func:`finite_array` of shape (n,), but ``value`` itself (no copy) when it already is a float64 (n,)
    array passing :func:`sum_is_finite` (a sum that overflows takes the full check)."""
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.shape == (n,)
        and sum_is_finite(value)
    ):
        return value
    return finite_array(name, value, (n,))


def finite_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite float (booleans and strings are not numbers here)."""
    if isinstance(value, bool | str | bytes | np.bool_):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a number, got {value!r}") from exc
    if not np.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return out


def positive(name: str, value: Any) -> float:
    """A finite scalar > 0."""
    out = finite_scalar(name, value)
    if out <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {out!r}")
    return out


def non_negative(name: str, value: Any) -> float:
    """A finite scalar >= 0."""
    out = finite_scalar(name, value)
    if out < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {out!r}")
    return out


def in_range(name: str, value: Any, low: float, high: float) -> float:
    """A finite scalar in the closed interval [low, high]."""
    out = finite_scalar(name, value)
    if not low <= out <= high:
        raise ValueError(f"{name}: must be in [{low}, {high}], got {out!r}")
    return out


def array_in_range(
    name: str, value: ArrayLike, shape: tuple[int, ...], low: float, high: float
) -> NDArray[np.float64]:
    """A finite array of ``shape`` whose every element lies in [low, high]."""
    arr = finite_array(name, value, shape)
    bad = np.flatnonzero((arr < low) | (arr > high))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}[{i}]: must be in [{low}, {high}], got {arr.flat[i]!r}")
    return arr


def non_negative_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A finite array of ``shape`` with no negative element."""
    return array_in_range(name, value, shape, 0.0, np.inf)


def spd_matrix(name: str, value: ArrayLike, n: int, semi: bool = True) -> NDArray[np.float64]:
    """A symmetric positive (semi-)definite n x n matrix (row-major flat input of n*n accepted).

    Raises:
        ValueError: wrong size, NaN/inf, asymmetric (relative 1e-9) or with a negative (or, with
        ``semi=False``, non-positive) eigenvalue.
    """
    arr = finite_array(name, value)
    if arr.shape == (n * n,):
        arr = arr.reshape(n, n)
    if arr.shape != (n, n):
        raise ValueError(f"{name}: expected {n}x{n} (or {n * n} row-major values), got shape {arr.shape}")
    scale = max(1.0, float(np.max(np.abs(arr))))
    if not np.allclose(arr, arr.T, rtol=0.0, atol=1e-9 * scale):
        raise ValueError(f"{name}: must be symmetric")
    low = float(np.linalg.eigvalsh(arr)[0])
    if (semi and low < -1e-9 * scale) or (not semi and low <= 0.0):
        kind = "positive semi-definite" if semi else "positive definite"
        raise ValueError(f"{name}: must be {kind}, smallest eigenvalue {low:.6g}")
    return arr


def one_of(name: str, value: Any, choices: Iterable[str]) -> str:
    """A string from ``choices``."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name}: must be one of {', '.join(options)}; got {value!r}")
    return value


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
