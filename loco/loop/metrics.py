"""Run metrics: `metrics.csv` (one row per collector batch) and `eval.csv`, plus optional
wandb/TensorBoard backends through TorchRL's loggers.

CSV files are appended row by row and flushed, so a killed run keeps every row up to the
kill; on resume, rows past the checkpoint's frame count are dropped before training
continues, so the files never hold duplicate or missing frames.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any


class CsvTable:
    """Append-only CSV whose header grows when a new column appears (the file is rewritten)."""

    def __init__(self, path: Path):
        self.path = path
        self.columns: list[str] = []
        if path.is_file():
            with path.open(newline="") as f:
                self.columns = next(csv.reader(f), [])

    def rows(self) -> list[dict[str, str]]:
        if not self.path.is_file():
            return []
        with self.path.open(newline="") as f:
            return list(csv.DictReader(f))

    def _rewrite(self, rows: Iterable[Mapping[str, Any]]) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, self.path)

    def append(self, row: Mapping[str, Any]) -> None:
        new = [k for k in row if k not in self.columns]
        if new or not self.path.is_file():
            old_rows = self.rows()
            self.columns += new
            self._rewrite(old_rows)
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore").writerow(
                {k: _fmt(v) for k, v in row.items()}
            )

    def drop_rows(self, column: str, value: Any) -> None:
        """Remove the rows whose `column` equals `value` (as written)."""
        rows = self.rows()
        kept = [r for r in rows if r.get(column) != _fmt(value)]
        if len(kept) < len(rows):
            self._rewrite(kept)

    def truncate_after(self, frames: int) -> None:
        """Keep only rows whose `frames` column is <= frames."""
        if self.path.is_file():
            self._rewrite(r for r in self.rows() if int(float(r["frames"])) <= frames)


def _fmt(value: Any) -> Any:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


class Metrics:
    """Fan one metrics row out to the chosen backends (`logger.backends`)."""

    def __init__(self, run_dir: Path, backends: Iterable[str], logger_cfg: Mapping[str, Any]):
        self.backends = list(backends)
        unknown = set(self.backends) - {"csv", "wandb", "tensorboard"}
        if unknown:
            raise ValueError(
                f"unknown logger backend(s) {sorted(unknown)}; choose from csv, wandb, "
                "tensorboard (conf/logger/)."
            )
        self.train = CsvTable(run_dir / "metrics.csv")
        self.eval = CsvTable(run_dir / "eval.csv")
        self._torchrl_loggers = []
        if "wandb" in self.backends:
            from torchrl.record.loggers import WandbLogger

            wandb_cfg = dict(logger_cfg.get("wandb", {}))
            os.environ.setdefault("WANDB_SILENT", "true")
            self._torchrl_loggers.append(
                WandbLogger(
                    exp_name=run_dir.name,
                    offline=wandb_cfg.get("mode", "offline") == "offline",
                    save_dir=str(run_dir),
                    project=wandb_cfg.get("project", "loco"),
                    log_env_packages=False,
                )
            )
        if "tensorboard" in self.backends:
            from torchrl.record.loggers import TensorboardLogger

            self._torchrl_loggers.append(
                TensorboardLogger(exp_name="tensorboard", log_dir=str(run_dir))
            )

    def _scalars(self, row: Mapping[str, Any], prefix: str, step: int) -> None:
        for logger in self._torchrl_loggers:
            for key, value in row.items():
                if key != "frames" and isinstance(value, (int, float)) and not (
                    isinstance(value, float) and math.isnan(value)
                ):
                    logger.log_scalar(f"{prefix}{key}", value, step=step)

    def log_train(self, row: Mapping[str, Any]) -> None:
        if "csv" in self.backends:
            self.train.append(row)
        self._scalars(row, "train/", int(row["frames"]))

    def log_eval(self, row: Mapping[str, Any]) -> None:
        if "csv" in self.backends:
            self.eval.append(row)
        self._scalars(row, "eval/", int(row["frames"]))

    def drop_rows(self, column: str, value: Any) -> None:
        """Remove the rows whose `column` equals `value` (as written)."""
        rows = self.rows()
        kept = [r for r in rows if r.get(column) != _fmt(value)]
        if len(kept) < len(rows):
            self._rewrite(kept)

    def truncate_after(self, frames: int) -> None:
        self.train.truncate_after(frames)
        self.eval.truncate_after(frames)

    def close(self) -> None:
        for logger in self._torchrl_loggers:
            experiment = getattr(logger, "experiment", None)
            if hasattr(experiment, "finish"):
                experiment.finish()
            elif hasattr(experiment, "close"):
                experiment.close()
