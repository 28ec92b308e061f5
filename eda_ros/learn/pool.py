"""The trials a campaign can choose from: trial keys (cell, sample) in their run order, each with its Z.

A simulated campaign's pool is its whole grid (:meth:`Pool.of_grid`: every key of the configuration, Z
drawn by :meth:`CampaignConfig.sample`); a replayed one's is the recorded log's rows
(:class:`eda_ros.learn.replay.ReplayLog`). Strategies choose keys from a pool; the driver stores the
pool's Z for each key it runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eda_ros.learn.space import CampaignConfig

Key = tuple[int, int]


@dataclass(frozen=True)
class Pool:
    """``keys`` in run order and their Z (rows of ``Z`` in ``names`` order)."""

    names: list[str]
    keys: list[Key]
    Z: np.ndarray
    _index: dict[Key, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.Z.shape != (len(self.keys), len(self.names)):
            raise ValueError(f"pool: {len(self.keys)} keys but Z of shape {self.Z.shape}")
        object.__setattr__(self, "_index", {k: i for i, k in enumerate(self.keys)})

    def __len__(self) -> int:
        return len(self.keys)

    def __contains__(self, key: object) -> bool:
        return key in self._index

    def index(self, key: Key) -> int:
        """Row of ``key`` in ``Z``; ValueError if the pool does not hold it."""
        try:
            return self._index[key]
        except KeyError:
            raise ValueError(f"trial key {key}: not in this campaign's pool") from None

    def z(self, key: Key) -> dict[str, float]:
        """Z of ``key`` by parameter name."""
        row = self.Z[self.index(key)]
        return {n: float(v) for n, v in zip(self.names, row, strict=True)}

    @classmethod
    def of_grid(cls, cfg: CampaignConfig) -> Pool:
        """Every key of the campaign's grid in its seeded run order, Z as the key draws it."""
        keys = cfg.keys()
        draws = (cfg.sample(c, s)[0] for c, s in keys)
        Z = np.array([[z[n] for n in cfg.names] for z in draws], dtype=np.float64)
        return cls(cfg.names, keys, Z.reshape(len(keys), len(cfg.names)))
