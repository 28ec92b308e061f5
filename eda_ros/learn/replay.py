"""A recorded campaign that answers trials again: the replay robot of ``eda-ros campaign --backend replay``.

The log is a real-robot TSV (the authors' format, :func:`eda_ros.learn.data.read_tsv`) or one of our
campaign stores. Each row becomes a trial key of the campaign's grid: its cell is the one whose bins
hold its Z, its sample the row's rank among the log's rows of that cell. A strategy chooses among these
keys, and a trial's answer is the recorded outcome, so a strategy is measured against a real robot
offline with the same driver, store and resume as every other campaign.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eda_ros.learn.data import Dataset, load_dataset
from eda_ros.learn.pool import Key, Pool
from eda_ros.learn.space import CampaignConfig


@dataclass(frozen=True)
class ReplayLog:
    """The log's rows as trial keys (in the log's order), their Z (``names`` order) and outcomes."""

    source: str
    digest: str
    names: list[str]
    keys: list[Key]
    Z: np.ndarray
    success: np.ndarray
    partial: np.ndarray
    _rows: dict[Key, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_rows", {k: i for i, k in enumerate(self.keys)})

    @classmethod
    def load(cls, path: Path, cfg: CampaignConfig) -> ReplayLog:
        """Read ``path`` for the campaign ``cfg``; ValueError names what does not fit: missing or extra
        parameter columns, no outcome column, a row whose Z lies outside the campaign's bins."""
        return cls.of_dataset(load_dataset(path), cfg)

    @classmethod
    def of_dataset(cls, data: Dataset, cfg: CampaignConfig) -> ReplayLog:
        if data.y is None:
            raise ValueError(f"--log: {data.source}: no success column: a log to replay needs outcomes")
        missing = [n for n in cfg.names if n not in data.names]
        extra = [n for n in data.names if n not in cfg.names]
        if missing or extra:
            raise ValueError(
                f"--log: {data.source}: its parameters are not the campaign's ({', '.join(cfg.names)}); "
                f"missing: {', '.join(missing) or '-'}; not in the campaign: {', '.join(extra) or '-'}"
            )
        Z = data.X[:, [data.names.index(n) for n in cfg.names]]
        seen: dict[int, int] = {}
        keys: list[Key] = []
        for i, z in enumerate(Z):
            try:
                cell = cfg.cell_of_z([float(v) for v in z])
            except ValueError as exc:
                raise ValueError(f"--log: {data.source}: trial {i + 1} (data row {i + 1}): {exc}") from None
            sample = seen.get(cell, 0)
            seen[cell] = sample + 1
            keys.append((cell, sample))
        partial = data.partial if data.partial is not None else np.zeros(len(Z), dtype=np.int64)
        return cls(data.source, data.digest(), cfg.names, keys, Z, np.asarray(data.y), np.asarray(partial))

    def __len__(self) -> int:
        return len(self.keys)

    def pool(self, seed: int) -> Pool:
        """The log's keys in a run order shuffled by ``seed`` (a grid strategy's ``--limit N`` then runs N
        trials drawn at random from the log)."""
        order = np.random.default_rng([seed, 2**22]).permutation(len(self.keys))
        return Pool(self.names, [self.keys[i] for i in order], self.Z[order])

    def outcome(self, key: Key) -> tuple[int, int]:
        """(success, partial success) recorded for ``key``; ValueError if the log does not hold it."""
        i = self._rows.get(key)
        if i is None:
            raise ValueError(f"trial key {key}: not in the log {self.source}")
        return int(self.success[i]), int(self.partial[i])
