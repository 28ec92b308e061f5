"""SQLite result store of a campaign: one row per trial key (cell, sample), written as results arrive.

The primary key makes a duplicate impossible; each result is its own transaction, so a killed driver
loses at most the trials still running, and a re-run skips every key already present. The store holds
the campaign configuration and its hash; a store of another configuration is refused, naming the values
that differ.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from pathlib import Path
from typing import Any

from eda_ros.learn.space import CampaignConfig

RESULT_COLUMNS: tuple[tuple[str, str], ...] = (
    ("shape", "TEXT"),
    ("hole_dx_mm", "REAL"),
    ("hole_dy_mm", "REAL"),
    ("hole_yaw_deg", "REAL"),
    ("seed", "INTEGER"),
    ("success", "INTEGER"),
    ("partial_success", "INTEGER"),
    ("reason", "TEXT"),
    ("error", "INTEGER"),
    ("sim_time_s", "REAL"),
    ("wall_time_s", "REAL"),
    ("cpu_time_s", "REAL"),
    ("final_depth_mm", "REAL"),
    ("max_force_n", "REAL"),
    ("package_version", "TEXT"),
    ("git_revision", "TEXT"),
    ("finished_unix", "REAL"),
    ("bag_path", "TEXT"),  # the trial's rosbag2 bag (eda-ros campaign --bags), NULL when not recorded
)
#: The columns of a trial's hole displacement, in the order ``read_store`` returns them.
HOLE_COLUMNS = ("hole_dx_mm", "hole_dy_mm", "hole_yaw_deg")


# A trial spoiled by a fault (the controller's watchdog, a refused start, lost joint states or wrench, a
# driver restart, the operator's stop) is kept here with its reason, never as an outcome in ``trials``:
# the key is run again, and nothing that learns from a store reads this table.
FAULTS_TABLE = (
    "CREATE TABLE IF NOT EXISTS faults (cell INTEGER NOT NULL, sample INTEGER NOT NULL, "
    "reason TEXT NOT NULL, finished_unix REAL NOT NULL)"
)

MAX_DIFFERENCES = 6  # differing values a StoreMismatch names
_MAX_VALUE_CHARS = 60


def _short(value: Any) -> str:
    text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
    return text if len(text) <= _MAX_VALUE_CHARS else text[: _MAX_VALUE_CHARS - 3] + "..."


def config_differences(stored: Any, now: Any, key: str = "") -> list[str]:
    """``key: store A, now B`` for each value of two configurations (JSON values) that differs, keys
    dotted (``overrides.force_threshold``), list entries indexed where both lists have the same length;
    8 and 8.0 differ (they hash differently)."""
    if isinstance(stored, dict) and isinstance(now, dict):
        out: list[str] = []
        for k in sorted(set(stored) | set(now), key=str):
            sub = f"{key}.{k}" if key else str(k)
            if k not in stored:
                out.append(f"{sub}: store not set, now {_short(now[k])}")
            elif k not in now:
                out.append(f"{sub}: store {_short(stored[k])}, now not set")
            else:
                out += config_differences(stored[k], now[k], sub)
        return out
    if isinstance(stored, list) and isinstance(now, list) and len(stored) == len(now):
        return [
            d
            for i, (a, b) in enumerate(zip(stored, now, strict=True))
            for d in config_differences(a, b, f"{key}[{i}]")
        ]
    if stored != now or type(stored) is not type(now):
        return [f"{key or 'configuration'}: store {_short(stored)}, now {_short(now)}"]
    return []


class StoreMismatch(ValueError):
    """The store on disk was made by another campaign configuration."""


def is_store(path: Path) -> bool:
    """True if ``path`` starts with the SQLite magic."""
    try:
        with open(path, "rb") as f:
            return f.read(16) == b"SQLite format 3\x00"
    except OSError:
        return False


class CampaignStore:
    """Open (creating if needed) ``path`` for ``config`` on ``shape``."""

    def __init__(self, path: Path, config: CampaignConfig, shape: str) -> None:
        self.path = path
        self.config = config
        self.names = config.names
        self.config_hash = config.config_hash(shape)
        self.skipped: set[tuple[int, int]] = set()  # keys given up on after faults, in this run
        if path.exists() and path.stat().st_size > 0 and not is_store(path):
            raise ValueError(f"{path}: exists and is not a campaign store (SQLite); use another --out")
        self.db = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            row = self.db.execute("SELECT value FROM meta WHERE key='config_hash'").fetchone()
            if row is None:
                self._create(shape)
            elif row[0] == self.config_hash:
                self._add_missing_columns()
            elif self._holds_nothing():  # e.g. made by a run whose robot did not answer: nothing to keep
                self.db.execute("DROP TABLE trials")
                self.db.execute("DELETE FROM meta")
                self._create(shape)
            else:
                other = self.db.execute("SELECT value FROM meta WHERE key='config'").fetchone()
                raise StoreMismatch(
                    f"{path}: made by another campaign configuration "
                    f"({self._differences(other[0] if other else None, row[0], shape)}); "
                    "use another --out or --force to start over"
                )
            self.db.execute(FAULTS_TABLE)
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            self.db.close()
            raise

    def _holds_nothing(self) -> bool:
        """No trial and no fault stored: another configuration may take the store over."""
        faults = self.db.execute(
            "SELECT COUNT(*) FROM sqlite_master WHERE type='table' AND name='faults'").fetchone()[0]
        return (self.db.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 0
                and (not faults or self.db.execute("SELECT COUNT(*) FROM faults").fetchone()[0] == 0))

    def _config_json(self, shape: str) -> str:
        """The configuration as the store keeps it (meta ``config``): the shape and the design, JSON."""
        return json.dumps({"shape": shape, **self.config.design_dict()}, sort_keys=True)

    def _differences(self, stored: str | None, stored_hash: str, shape: str) -> str:
        """The values of the stored configuration (JSON) that differ from this one, short; the two hashes
        if it cannot be read or nothing differs."""
        now = json.loads(self._config_json(shape))
        try:
            diffs = config_differences(json.loads(stored), now) if stored is not None else []
        except ValueError:
            diffs = []
        if not diffs:
            return f"hash {stored_hash}, this one {self.config_hash}"
        shown = "; ".join(diffs[:MAX_DIFFERENCES])
        more = f"; and {len(diffs) - MAX_DIFFERENCES} more" if len(diffs) > MAX_DIFFERENCES else ""
        return shown + more

    def _add_missing_columns(self) -> None:
        """Result columns added since the store was made (e.g. bag_path), NULL in its earlier rows."""
        have = {str(r[1]) for r in self.db.execute("PRAGMA table_info(trials)")}
        for name, kind in RESULT_COLUMNS:
            if name not in have:
                self.db.execute(f"ALTER TABLE trials ADD COLUMN {name} {kind}")

    def _create(self, shape: str) -> None:
        params = ", ".join(f"{n} REAL NOT NULL" for n in self.names)
        results = ", ".join(f"{n} {t}" for n, t in RESULT_COLUMNS)
        self.db.execute(
            f"CREATE TABLE trials (cell INTEGER NOT NULL, sample INTEGER NOT NULL, {params}, {results}, "
            "PRIMARY KEY (cell, sample))"
        )
        meta = {
            "config_hash": self.config_hash,
            "config": self._config_json(shape),
            "parameters": json.dumps(self.names),
            "created_unix": str(time.time()),
        }
        self.db.executemany("INSERT INTO meta VALUES (?, ?)", list(meta.items()))

    def done_keys(self) -> set[tuple[int, int]]:
        return {(int(c), int(s)) for c, s in self.db.execute("SELECT cell, sample FROM trials")}

    def closed_keys(self) -> set[tuple[int, int]]:
        """Keys a strategy must not choose: those stored, and those this run gave up on after faults
        (``skipped``; not kept on disk, so a re-run tries them again)."""
        return self.done_keys() | self.skipped

    def labelled(
        self, in_run_order: bool = False
    ) -> tuple[list[tuple[int, int]], list[list[float]], list[int]]:
        """(keys, Z rows in ``names`` order, success labels) of the stored trials that did not raise,
        ordered by key, or ``in_run_order`` (the order they were stored)."""
        order = "rowid" if in_run_order else "cell, sample"
        rows = self.db.execute(
            f"SELECT cell, sample, {', '.join(self.names)}, success FROM trials "
            f"WHERE error IS NULL OR error = 0 ORDER BY {order}"
        ).fetchall()
        return (
            [(int(r[0]), int(r[1])) for r in rows],
            [list(map(float, r[2:-1])) for r in rows],
            [int(r[-1] or 0) for r in rows],
        )

    def set_meta(self, key: str, value: Any) -> None:
        """Keep ``value`` (JSON) under ``key`` in the store's meta table (e.g. the prior a campaign used)."""
        with self.db:
            self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))

    def add_fault(self, cell: int, sample: int, reason: str) -> None:
        """Record a faulted attempt of key (cell, sample): its reason, not an outcome."""
        with self.db:
            self.db.execute("BEGIN IMMEDIATE")
            self.db.execute("INSERT INTO faults VALUES (?, ?, ?, ?)", (cell, sample, reason, time.time()))

    def faults(self) -> list[tuple[int, int, str]]:
        """Every faulted attempt (cell, sample, reason), in the order they happened."""
        rows = self.db.execute("SELECT cell, sample, reason FROM faults ORDER BY rowid").fetchall()
        return [(int(c), int(s), str(r)) for c, s, r in rows]

    def successes(self) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM trials WHERE success = 1").fetchone()[0])

    def count(self) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM trials").fetchone()[0])

    def add(self, cell: int, sample: int, z: dict[str, float], result: dict[str, Any]) -> None:
        """Insert one trial in its own transaction (IntegrityError if the key exists)."""
        cols = ["cell", "sample", *self.names, *(n for n, _ in RESULT_COLUMNS)]
        vals = [cell, sample, *(z[n] for n in self.names), *(result.get(n) for n, _ in RESULT_COLUMNS)]
        marks = ", ".join("?" * len(cols))
        with self.db:
            self.db.execute("BEGIN IMMEDIATE")
            self.db.execute(f"INSERT INTO trials ({', '.join(cols)}) VALUES ({marks})", vals)

    def close(self) -> None:
        self.db.close()


def read_store(
    path: Path,
) -> tuple[list[str], list[list[float]], list[int], list[int], list[list[float]]]:
    """(parameter names, Z rows, success labels, partial labels, hole rows (dx [mm], dy [mm], yaw [deg]),
    nan where a record left them out) of a store, trials that raised excluded."""
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        row = db.execute("SELECT value FROM meta WHERE key='parameters'").fetchone()
        if row is None:
            raise ValueError(f"{path}: not a campaign store (no parameter list)")
        names = list(json.loads(row[0]))
        rows = db.execute(
            f"SELECT {', '.join(names)}, success, partial_success, {', '.join(HOLE_COLUMNS)} FROM trials "
            "WHERE error IS NULL OR error = 0 ORDER BY cell, sample"
        ).fetchall()
    except sqlite3.DatabaseError as exc:
        raise ValueError(f"{path}: not a campaign store: {exc}") from None
    finally:
        db.close()
    n = len(names)
    return (
        names,
        [list(map(float, r[:n])) for r in rows],
        [int(r[n] or 0) for r in rows],
        [int(r[n + 1] or 0) for r in rows],
        [[math.nan if v is None else float(v) for v in r[n + 2 :]] for r in rows],
    )


def read_store_meta(path: Path, key: str) -> Any:
    """The JSON value a store keeps under ``key`` (:meth:`CampaignStore.set_meta`), None if it has none."""
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        row = db.execute("SELECT value FROM meta WHERE key=?", (key,)).fetchone()
    except sqlite3.DatabaseError as exc:
        raise ValueError(f"{path}: not a campaign store: {exc}") from None
    finally:
        db.close()
    return None if row is None else json.loads(row[0])


def read_store_config(path: Path) -> dict[str, Any]:
    """The configuration a store was made for (its meta ``config``: the shape and the design, e.g.
    ``parameters.k_x.bins``); ValueError if ``path`` is not a campaign store."""
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        row = db.execute("SELECT value FROM meta WHERE key='config'").fetchone()
    except sqlite3.DatabaseError as exc:
        raise ValueError(f"{path}: not a campaign store: {exc}") from None
    finally:
        db.close()
    if row is None:
        raise ValueError(f"{path}: not a campaign store (no configuration)")
    return dict(json.loads(row[0]))
