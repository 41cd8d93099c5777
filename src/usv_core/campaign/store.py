"""The results store of a campaign: one SQLite database, a row per run, written as each run
finishes (one transaction per row, WAL journal, synchronous FULL), so a campaign killed at any
moment loses at most the runs in flight and resumes by running only what is not stored.

Table `runs`: run_id (primary key), cell, replicate, seed, status ('ok' | 'failed'), error, the
full run spec (JSON: factor values and the scenario parameters they set), git commit, host,
execution, wall time (s), finished (ISO time), and every metric (JSON, plus one column per metric
the spec names, for SQL). Table `campaign`: the spec as loaded (JSON) and its name.
Export: CSV and Parquet (one column per field and per metric).
"""
from __future__ import annotations

import csv
import datetime
import json
import math
import sqlite3
from pathlib import Path
from typing import Any, Iterable

_BASE_COLUMNS = ("run_id", "cell", "replicate", "seed", "status", "error", "spec", "git_commit", "host",
                 "execution", "wall_time_s", "finished", "metrics")


def _json_default(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):   # numpy scalars
        return value.item()
    if isinstance(value, (tuple, set)):
        return list(value)
    return str(value)


class ResultStore:
    """See the module docstring. Use as a context manager or call close()."""

    def __init__(self, path: str | Path, metric_names: Iterable[str] = ()):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.metric_names = tuple(metric_names)
        self._db = sqlite3.connect(self.path, isolation_level=None, timeout=60.0)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        cols = ", ".join(f'"m_{m}"' for m in self.metric_names)
        self._db.execute(
            "CREATE TABLE IF NOT EXISTS runs (run_id TEXT PRIMARY KEY, cell INTEGER, replicate INTEGER, "
            "seed INTEGER, status TEXT, error TEXT, spec TEXT, git_commit TEXT, host TEXT, execution TEXT, "
            "wall_time_s REAL, finished TEXT, metrics TEXT" + (f", {cols}" if cols else "") + ")")
        existing = {row[1] for row in self._db.execute("PRAGMA table_info(runs)")}
        for m in self.metric_names:
            if f"m_{m}" not in existing:
                self._db.execute(f'ALTER TABLE runs ADD COLUMN "m_{m}"')
        self._db.execute("CREATE TABLE IF NOT EXISTS campaign (name TEXT, spec TEXT)")

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._db.close()

    # --- writing ---------------------------------------------------------------------------------
    def set_campaign(self, name: str, spec: dict) -> None:
        self._transaction([("DELETE FROM campaign", ()),
                           ("INSERT INTO campaign VALUES (?, ?)", (name, json.dumps(spec, default=_json_default)))])

    def _transaction(self, statements) -> None:
        """Run (sql, args) statements in one committed transaction."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            for sql, args in statements:
                self._db.execute(sql, args)
            self._db.execute("COMMIT")
        except BaseException:
            self._db.execute("ROLLBACK")
            raise

    def record(self, run: dict[str, Any], status: str, metrics: dict[str, Any] | None, *, error: str = "",
               wall_time: float = math.nan, git_commit: str = "", host: str = "", execution: str = "") -> None:
        """Store one finished run (replacing an earlier row of the same run_id, e.g. a failure
        run again), in its own committed transaction."""
        metrics = metrics or {}
        row = {"run_id": run["run_id"], "cell": run["cell"], "replicate": run["replicate"], "seed": run["seed"],
               "status": status, "error": error, "spec": json.dumps(run, default=_json_default),
               "git_commit": git_commit, "host": host, "execution": execution, "wall_time_s": wall_time,
               "finished": datetime.datetime.now().isoformat(timespec="seconds"),
               "metrics": json.dumps(metrics, default=_json_default)}
        for m in self.metric_names:
            value = metrics.get(m)
            row[f"m_{m}"] = value if isinstance(value, (int, float, str)) or value is None \
                else json.dumps(value, default=_json_default)
        names = ", ".join(f'"{k}"' for k in row)
        marks = ", ".join("?" for _ in row)
        self._transaction([(f"INSERT OR REPLACE INTO runs ({names}) VALUES ({marks})", list(row.values()))])

    # --- reading ---------------------------------------------------------------------------------
    def done(self, include_failed: bool = True) -> set[str]:
        """run_ids already stored (with include_failed=False: only the successful ones)."""
        q = "SELECT run_id FROM runs" + ("" if include_failed else " WHERE status = 'ok'")
        return {r[0] for r in self._db.execute(q)}

    def rows(self) -> list[dict[str, Any]]:
        """Every run as a dict: its columns, the spec and the metrics parsed."""
        cur = self._db.execute(f"SELECT {', '.join(_BASE_COLUMNS)} FROM runs ORDER BY run_id")
        out = []
        for values in cur:
            row = dict(zip(_BASE_COLUMNS, values))
            row["spec"] = json.loads(row["spec"])
            row["metrics"] = json.loads(row["metrics"])
            out.append(row)
        return out

    def counts(self) -> dict[str, int]:
        return dict(self._db.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall())

    # --- export ----------------------------------------------------------------------------------
    def flat_rows(self) -> list[dict[str, Any]]:
        """One flat dict per run: the columns, the factor values (f_<name>) and the metrics (m_<name>)."""
        out = []
        for row in self.rows():
            flat = {k: row[k] for k in _BASE_COLUMNS if k not in ("spec", "metrics")}
            for name, value in (row["spec"].get("values") or {}).items():
                flat[f"f_{name}"] = value
            for name, value in row["metrics"].items():
                flat[f"m_{name}"] = value if not isinstance(value, (list, dict)) else json.dumps(value)
            out.append(flat)
        return out

    def export_csv(self, path: str | Path) -> Path:
        rows = self.flat_rows()
        fields = sorted({k for r in rows for k in r}, key=lambda k: (k[:2] in ("f_", "m_"), k))
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)
        return Path(path)

    def export_parquet(self, path: str | Path) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq
        rows = self.flat_rows()
        fields = sorted({k for r in rows for k in r}, key=lambda k: (k[:2] in ("f_", "m_"), k))
        columns = {}
        for k in fields:
            values = [r.get(k) for r in rows]
            kinds = {type(v) for v in values if v is not None}
            if kinds <= {int, float} and float in kinds:
                values = [float(v) if v is not None else None for v in values]
            elif len(kinds) > 1:
                values = [json.dumps(v) if v is not None else None for v in values]
            columns[k] = values
        pq.write_table(pa.table(columns), path)
        return Path(path)
