"""The results folder of a sweep, written so that no finished run is ever lost::

    DIR/
      sweep.json             what the sweep is: the sweep file as parsed and its base scenario
      runs/                  a folder of Parquet parts, one row per run, one part per finished
                             batch: part-000001.parquet, ... (older sweeps: results.parquet/)
      .lock                  exists while a sweep writes here (a second one is refused)

Each part is written under a temporary name and renamed into place, so a killed sweep leaves
only complete parts (and perhaps a hidden temporary file, removed on the next start). A row
whose run id appears twice (a retried run, or a compaction cut short) counts once: the
latest part wins. :func:`load_sweep` reads the folder back as one pandas DataFrame.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pandas as pd

from ..util.atomic import atomic_path
from ..util.errors import SweepError
from ..util.lock import Busy, acquire
from .backend import INTEGRATOR, flight_settings
from .rows import FIGURE_DTYPES, FLIGHT_DTYPES
from .sweep import Sweep

MANIFEST, RESULTS, LOCK = "sweep.json", "runs", ".lock"
LEGACY_RESULTS = "results.parquet"
"""What :data:`RESULTS` was called before (format 1): still read by :func:`load_sweep`."""
FORMAT = 2
"""2: run ids p003-r1 and the parts in runs/ (1: hashed ids, results.parquet/). A sweep begun
with format 1 is not resumed (its ids would not match); load_sweep still reads it."""
IDENTITY_DTYPES = {"run_id": "string", "point": "int64", "repeat": "int64", "seed": "int64"}
STATUS_DTYPES = {"status": "string", "error": "string"}
TIMING_DTYPES = {"run_time_s": "float64", "worker": "string"}
TIMING_COLUMNS = (
    "sim_time_s",
    "run_time_s",
    "worker",
    "flight.start_s",
    "flight.real_time_factor",
)
"""Columns that differ between two runs of the same sweep (everything else is identical)."""
_PART = re.compile(r"^part-(\d+)\.parquet$")


def manifest_of(sweep: Sweep) -> dict[str, Any]:
    """What ``sweep.json`` holds: enough to refuse mixing two different sweeps."""
    spec = sweep.spec
    return _plain(
        {
            "format": FORMAT,
            "name": spec.name,
            "description": spec.description,
            "sweep": spec.raw,
            "base": sweep.base,
            "base_source": sweep.base_source,
            "axes": list(spec.axes),
            "random": list(spec.random),
            "json_parameters": _json_parameters(sweep),
            "runs": spec.points * spec.repeats,
            "backend": sweep.backend,
            "flight": flight_settings(sweep.backend),
        }
    )


def _plain(data: Any) -> Any:
    return json.loads(json.dumps(data, allow_nan=False))


def _json_parameters(sweep: Sweep) -> list[str]:
    """Parameters stored as JSON text: those whose values are not all numbers, all booleans
    or all strings (lists, tables, mixtures), so every column has one type."""
    spec = sweep.spec
    values = {**spec.axes, **{p: d.choice or [0.0] for p, d in spec.random.items()}}
    return [p for p, vs in values.items() if not _one_scalar_type(vs)]


def _one_scalar_type(values: list[Any]) -> bool:
    if all(isinstance(v, bool) for v in values):
        return True
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return True
    return all(isinstance(v, str) for v in values)


class SweepStore:
    """An open results folder: holds its lock, appends parts, knows which runs are done."""

    def __init__(self, folder: str | Path, manifest: dict[str, Any]) -> None:
        self.folder = Path(folder)
        self.manifest = manifest
        if self.folder.exists() and not self.folder.is_dir():
            raise SweepError(str(self.folder), "--out must be a folder (a file is in the way)")
        self.parts = parts_folder(self.folder)
        self.parts.mkdir(parents=True, exist_ok=True)
        self._lock = _lock(self.folder / LOCK)
        try:
            self._check_manifest()
            for stale in self.parts.glob(".part-*.tmp"):
                stale.unlink(missing_ok=True)
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def lock_fd(self) -> int:
        """The file descriptor holding the folder's lock (-1 once closed)."""
        return self._lock.fileno() if self._lock is not None else -1

    def close(self) -> None:
        """Release the lock and remove its file (none is left behind)."""
        if self._lock is not None:
            Path(self._lock.name).unlink(missing_ok=True)
            self._lock.close()
            self._lock = None

    def _check_manifest(self) -> None:
        path = self.folder / MANIFEST
        if path.exists():
            old = read_manifest(path)
            if any(old.get(k) != self.manifest[k] for k in ("format", "sweep", "base")):
                raise SweepError(
                    str(self.folder),
                    "holds the results of a different sweep (its sweep.json differs); "
                    "choose another --out",
                )
            backend = old.get("backend", INTEGRATOR)  # older folders: the integrator's
            if backend != self.manifest.get("backend", INTEGRATOR):
                raise SweepError(
                    str(self.folder),
                    f"holds the runs of this sweep on --backend {backend}; choose another --out",
                )
            return
        if part_files(self.parts):
            raise SweepError(str(self.folder), f"has {RESULTS} parts but no {MANIFEST}")
        with atomic_path(path) as temporary:
            temporary.write_text(json.dumps(self.manifest, indent=2) + "\n")

    def done_ids(self, retry_failed: bool = False) -> set[str]:
        """Run ids already recorded (failed ones too, unless ``retry_failed``)."""
        frame = _read_parts(part_files(self.parts), columns=["run_id", "status"])
        if frame.empty:
            return set()
        if retry_failed:
            frame = frame[frame["status"] == "done"]
        return set(frame["run_id"])

    def append(self, rows: list[dict[str, Any]]) -> Path:
        """Write ``rows`` as the next part, atomically; returns its path."""
        frame = rows_frame(rows, self.manifest["json_parameters"])
        return self._write_part(frame)

    def _write_part(self, frame: pd.DataFrame) -> Path:
        final = self.parts / f"part-{_next_number(self.parts):06d}.parquet"
        with atomic_path(final) as temporary:
            frame.to_parquet(temporary, index=False)
        return final

    def compact(self) -> None:
        """Merge every part into one (the old parts are removed once the new one exists)."""
        old = part_files(self.parts)
        if len(old) > 1:
            self._write_part(_latest(_read_parts(old)))
            for path in old:
                path.unlink()


def _lock(path: Path) -> Any:
    try:
        return acquire(path)
    except Busy as error:
        who = f"another sweep (process {error.pid})" if error.pid else "another sweep"
        raise SweepError(
            str(path.parent), f"{who} is writing here (wait for it or use another --out)"
        ) from None


def parts_folder(folder: Path) -> Path:
    """The folder of Parquet parts of the results folder ``folder``: :data:`RESULTS`, or
    :data:`LEGACY_RESULTS` where an older sweep wrote it."""
    legacy = folder / LEGACY_RESULTS
    if legacy.is_dir() and not (folder / RESULTS).exists():
        return legacy
    return folder / RESULTS


def part_files(parts: Path) -> list[Path]:
    """The complete part files of a results folder, oldest first."""
    if not parts.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in parts.iterdir() if (m := _PART.match(p.name))]
    return [p for _, p in sorted(found)]


def _next_number(parts: Path) -> int:
    existing = part_files(parts)
    return 1 + (int(_PART.match(existing[-1].name).group(1)) if existing else 0)


def rows_frame(rows: list[dict[str, Any]], json_parameters: list[str]) -> pd.DataFrame:
    """Rows as a DataFrame with the fixed column types (JSON text for list parameters)."""
    frame = pd.DataFrame(rows)
    for name in json_parameters:
        if name in frame:
            frame[name] = frame[name].map(lambda v: json.dumps(v)).astype("string")
    return _typed(frame)


def _typed(frame: pd.DataFrame) -> pd.DataFrame:
    dtypes = {**IDENTITY_DTYPES, **STATUS_DTYPES, **FIGURE_DTYPES, **TIMING_DTYPES}
    for name, dtype in dtypes.items():
        frame[name] = frame[name].astype(dtype) if name in frame else pd.Series(dtype=dtype)
    for name, dtype in FLIGHT_DTYPES.items():  # flown runs only
        if name in frame:
            frame[name] = frame[name].astype(dtype)
    return frame


def _read_parts(paths: list[Path], columns: list[str] | None = None) -> pd.DataFrame:
    frames = [_read_part(p, columns) for p in paths]
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame(columns=columns or [])
    return pd.concat(frames, ignore_index=True)


def _read_part(path: Path, columns: list[str] | None) -> pd.DataFrame:
    try:
        return pd.read_parquet(path, columns=columns)
    except Exception as error:  # pyarrow raises many kinds; all mean a damaged part
        message = " ".join(str(error).split())[:200] or type(error).__name__
        raise SweepError(
            str(path),
            f"cannot be read ({message}); delete it and run the sweep again to redo its runs",
        ) from None


def read_manifest(path: Path) -> dict[str, Any]:
    """A results folder's ``sweep.json``; :class:`SweepError` when it is damaged."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as error:
        raise SweepError(str(path), f"is not valid JSON ({error})") from None
    if not isinstance(data, dict):
        raise SweepError(str(path), "is not a sweep manifest (not a JSON object)")
    return data


def _latest(frame: pd.DataFrame) -> pd.DataFrame:
    frame = frame.drop_duplicates(subset="run_id", keep="last")
    return _typed(frame.sort_values(["point", "repeat"], kind="stable").reset_index(drop=True))


def load_sweep(folder: str | Path) -> pd.DataFrame:
    """The results of a sweep folder (or its folder of parts) as a DataFrame.

    One row per run, sorted by point then repeat, whatever the number of workers or
    interruptions; columns as in :mod:`swarmnav.studies.worker` and :mod:`swarmnav.studies.rows`.
    ``attrs["sweep"]`` holds ``sweep.json`` (the axes, the random parameters, the name).
    """
    folder = Path(folder)
    if folder.name in (RESULTS, LEGACY_RESULTS) and (folder.parent / MANIFEST).is_file():
        folder = folder.parent
    manifest_path = folder / MANIFEST
    if not manifest_path.is_file():
        raise SweepError(str(folder), f"not a sweep results folder (no {MANIFEST})")
    manifest = read_manifest(manifest_path)
    frame = _read_parts(part_files(parts_folder(folder)))
    frame = _typed(frame) if frame.empty else _latest(frame)
    frame.attrs["sweep"] = manifest
    return frame
