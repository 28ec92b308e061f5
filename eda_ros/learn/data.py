"""Training data: a campaign store (SQLite) or the real-robot TSV export.

TSV: a header ``k_x k_y k_z k_A k_B k_C damp_t damp_r success partialSuccess`` (whitespace or tab
separated), booleans ``true``/``false`` (any case; ``1``/``0`` too); the label columns may be missing for
data to predict on. Lines whose first character (after blanks) is ``#`` are comments, before the header
too. UTF-8, with or without a byte-order mark. Malformed rows are reported with their line numbers.
"""

from __future__ import annotations

import hashlib
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eda_ros.learn.space import KNOWN_PARAMETERS
from eda_ros.learn.store import is_store, read_store

LABEL_COLUMNS = ("success", "partialSuccess")
_BOOLS = {"true": 1, "false": 0, "1": 1, "0": 0}


@dataclass
class Dataset:
    """Z rows (n x d) with column names; labels (n,) or None; for a campaign store also each trial's hole
    displacement (n x 3: dx [mm], dy [mm], yaw [deg]), which a real-robot log does not record."""

    names: list[str]
    X: np.ndarray
    y: np.ndarray | None
    partial: np.ndarray | None
    source: str
    hole: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.X.shape[0])

    def digest(self) -> str:
        """sha256 (16 hex digits) of the names, Z rows and labels: the same data read again, from any path,
        gives the same digest."""
        h = hashlib.sha256("\t".join(self.names).encode())
        h.update(np.ascontiguousarray(self.X, dtype=np.float64).tobytes())
        if self.y is not None:
            h.update(np.ascontiguousarray(self.y, dtype=np.int64).tobytes())
        return h.hexdigest()[:16]


class MalformedData(ValueError):
    """Rows that could not be read; ``errors`` lists (line number, message)."""

    def __init__(self, path: Path, errors: list[tuple[int, str]]) -> None:
        self.errors = errors
        shown = "; ".join(f"line {n}: {m}" for n, m in errors[:20])
        more = f" (and {len(errors) - 20} more)" if len(errors) > 20 else ""
        super().__init__(f"{path}: {len(errors)} malformed row(s): {shown}{more}")


def _comment(line: str) -> bool:
    return line.lstrip().startswith("#")


def read_tsv(path: Path, skip_bad: bool = False) -> tuple[Dataset, list[tuple[int, str]]]:
    """The TSV as a dataset and the malformed rows (raise MalformedData on any unless ``skip_bad``)."""
    try:
        # split at newlines only: splitlines() also splits at form feeds and other separators, and then
        # the line numbers of the messages would be wrong
        lines = path.read_text(encoding="utf-8-sig").split("\n")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    header_at = next((i for i, ln in enumerate(lines) if ln.strip() and not _comment(ln)), None)
    if header_at is None:
        raise ValueError(f"{path}: empty file")
    header = lines[header_at].split()
    unknown = [h for h in header if h not in KNOWN_PARAMETERS and h not in LABEL_COLUMNS]
    if unknown:
        raise ValueError(
            f"{path}: line {header_at + 1}: unknown columns {', '.join(unknown)} "
            f"(known: {', '.join([*KNOWN_PARAMETERS, *LABEL_COLUMNS])})"
        )
    if len(set(header)) != len(header):
        raise ValueError(f"{path}: line {header_at + 1}: repeated column names")
    names = [h for h in header if h in KNOWN_PARAMETERS]
    if not names:
        raise ValueError(f"{path}: line {header_at + 1}: no parameter columns")
    has_labels = "success" in header
    X: list[list[float]] = []
    y: list[int] = []
    part: list[int] = []
    errors: list[tuple[int, str]] = []
    for i in range(header_at + 1, len(lines)):
        fields = lines[i].split()
        if not fields or _comment(lines[i]):
            continue
        lineno = i + 1
        if len(fields) != len(header):
            errors.append((lineno, f"{len(fields)} fields, expected {len(header)}"))
            continue
        row: dict[str, str] = dict(zip(header, fields, strict=True))
        try:
            z = []
            for n in names:
                try:
                    if "_" in row[n]:  # float() reads 1_00 as 100
                        raise ValueError
                    v = float(row[n])
                except ValueError:
                    raise ValueError(f"{n}: not a number: {row[n]!r}") from None
                if not math.isfinite(v):
                    raise ValueError(f"{n}: not finite: {row[n]!r}")
                z.append(v)
            labels = []
            for c in LABEL_COLUMNS:
                if c in row:
                    if row[c].lower() not in _BOOLS:
                        raise ValueError(f"{c}: expected true/false, got {row[c]!r}")
                    labels.append(_BOOLS[row[c].lower()])
        except ValueError as exc:
            errors.append((lineno, str(exc)))
            continue
        X.append(z)
        if has_labels:
            y.append(labels[0])
            part.append(labels[1] if len(labels) > 1 else 0)
    if errors and not skip_bad:
        raise MalformedData(path, errors)
    if not X:
        raise ValueError(f"{path}: no data rows")
    ds = Dataset(
        names,
        np.asarray(X, dtype=np.float64),
        np.asarray(y, dtype=np.int64) if has_labels else None,
        np.asarray(part, dtype=np.int64) if has_labels else None,
        str(path),
    )
    return ds, errors


def load_dataset(path: Path, skip_bad: bool = False) -> Dataset:
    """A campaign store (``campaign.sqlite`` or a directory holding one) or a TSV file."""
    if path.is_dir():
        path = path / "campaign.sqlite"
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if is_store(path):
        names, X, y, partial, hole = read_store(path)
        if not X:
            raise ValueError(f"{path}: the store holds no finished trials")
        holes = np.asarray(hole, dtype=np.float64)
        known = bool(np.isfinite(holes).all())  # else some records left the hole out: none is used
        return Dataset(
            names, np.asarray(X), np.asarray(y), np.asarray(partial), str(path), holes if known else None
        )
    ds, errors = read_tsv(path, skip_bad)
    for n, m in errors:
        print(f"{path}: line {n}: skipped: {m}", file=sys.stderr)
    return ds
