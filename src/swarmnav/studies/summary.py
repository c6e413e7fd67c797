"""Summaries of a sweep: for each swept parameter, how often the swarm stayed connected and
how close each guarantee came to its limit, as tables and figures.

Per value of the parameter (marginal over every other parameter; a [random] parameter is cut
into equal-width bins), over the runs that finished: ``runs``, ``failed`` (runs that did not
finish), ``kept`` (connectivity kept, share of runs) with its 95 % Wilson interval
``kept_low``..``kept_high``, the maxima of ``distance_max_ratio`` (``r/rho``),
``speed_max_ratio`` (``|u|/U_leader``) and ``acceleration_max_ratio`` (``|du/dt|/A``), the
minimum of ``min_agent_distance`` (m) and the mean of ``extent_mean`` (m, the swarm extent
averaged over each run).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..util.atomic import atomic_path

Z_95 = 1.959964
RATIOS = ("distance_max_ratio", "speed_max_ratio", "acceleration_max_ratio")
FIGURES: dict[str, tuple[str, str]] = {
    "kept": ("connectivity kept [share of runs]", "rate"),
    "distance_max_ratio": ("max r / rho", "max"),
    "speed_max_ratio": ("max |u| / U_leader", "max"),
    "acceleration_max_ratio": ("max |du/dt| / A", "max"),
    "min_agent_distance": ("min inter-agent distance [m]", "min"),
    "extent_mean": ("swarm extent, time mean [m]", "mean"),
}
"""Figure column: (axis label, how runs at one value are aggregated)."""
SPEED_AXES = ("leader.speed_factor", "speed_factor")
BINS = 5


def wilson_interval(kept: int, runs: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a proportion ``kept / runs`` (NaN when ``runs`` is 0)."""
    if runs == 0:
        return math.nan, math.nan
    p = kept / runs
    denominator = 1.0 + z * z / runs
    centre = (p + z * z / (2 * runs)) / denominator
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / denominator
    low = 0.0 if kept == 0 else max(0.0, centre - half)
    return low, 1.0 if kept == runs else min(1.0, centre + half)


def swept_parameters(frame: pd.DataFrame) -> list[str]:
    """The parameters a sweep varied (its axes, then its [random] paths), plus
    ``speed_factor`` when the leader speed was swept directly."""
    manifest = frame.attrs.get("sweep", {})
    names = [n for n in manifest.get("axes", []) + manifest.get("random", []) if n in frame]
    if "leader.speed" in names and "speed_factor" in frame:
        names.append("speed_factor")
    return names


def axis_table(frame: pd.DataFrame, parameter: str, bins: int = BINS) -> pd.DataFrame:
    """The summary of ``frame`` per value of ``parameter`` (see the module docstring)."""
    groups = _group_key(frame, parameter, bins)
    keys = sorted(groups.dropna().unique())
    rows = [_summary_row(frame[groups == key]) for key in keys]
    return pd.DataFrame(rows, index=pd.Index(keys, name=parameter))


def _group_key(frame: pd.DataFrame, parameter: str, bins: int) -> pd.Series:
    values = frame[parameter]
    binned = parameter in frame.attrs.get("sweep", {}).get("random", [])
    numeric = pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)
    if binned and numeric and values.nunique() > bins:
        edges = np.linspace(values.min(), values.max(), bins + 1)
        index = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, bins - 1)
        return pd.Series(0.5 * (edges[index] + edges[index + 1]), index=frame.index)
    return values


def _summary_row(group: pd.DataFrame) -> dict[str, float]:
    done = group[group["status"] == "done"]
    runs = len(done)
    kept = int(done["connected_always"].fillna(False).sum())
    low, high = wilson_interval(kept, runs)
    row = {
        "runs": runs,
        "failed": len(group) - runs,
        "kept": kept / runs if runs else math.nan,
        "kept_low": low,
        "kept_high": high,
    }
    for name in RATIOS:
        row[name] = _aggregate(done[name], "max")
    row["min_agent_distance"] = _aggregate(done["min_agent_distance"], "min")
    row["extent_mean"] = _aggregate(done["extent_mean"], "mean")
    return row


def _aggregate(values: pd.Series, how: str) -> float:
    values = values.dropna()
    if values.empty:
        return math.nan
    return float(getattr(values, how)())


def summary_tables(frame: pd.DataFrame, bins: int = BINS) -> dict[str, pd.DataFrame]:
    """:func:`axis_table` for every swept parameter."""
    return {p: axis_table(frame, p, bins) for p in swept_parameters(frame)}


def plot_axis(frame: pd.DataFrame, parameter: str, table: pd.DataFrame) -> Figure:
    """Every figure of :data:`FIGURES` against ``parameter``: one dot per run, a line per
    value (the aggregate of the table), the guarantees' limit (ratio 1) dashed and, on a
    speed-factor axis, the bound ``speed_factor = 1`` marked."""
    fig = Figure(figsize=(12.0, 6.5), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    positions, labels = _x_positions(table.index)
    runs = frame[frame["status"] == "done"]
    run_x = _run_x(runs, parameter, table.index, positions)
    for ax, (name, (label, how)) in zip(axes, FIGURES.items(), strict=True):
        if parameter in SPEED_AXES:
            ax.axvline(
                1.0, color="C2", linestyle=":", linewidth=1.2, label="bound (speed_factor = 1)"
            )
        if name in RATIOS:
            ax.axhline(1.0, color="C3", linestyle="--", linewidth=1.0, label="limit")
        if name == "kept":
            _rate_panel(ax, positions, table)
        else:
            ax.plot(run_x, runs[name], ".", color="0.6", alpha=0.5, markersize=4, label="runs")
            ax.plot(positions, table[name], "o-", color="C0", label=how)
        ax.legend(fontsize="small", frameon=False)
        ax.set_ylabel(label)
        ax.set_xlabel(parameter)
        if labels is not None:
            ax.set_xticks(positions, labels, rotation=30, fontsize="small")
    fig.suptitle(f"{frame.attrs.get('sweep', {}).get('name', 'sweep')}: against {parameter}")
    return fig


def _rate_panel(ax: Axes, positions: np.ndarray, table: pd.DataFrame) -> None:
    below = np.clip((table["kept"] - table["kept_low"]).to_numpy(), 0.0, None)
    above = np.clip((table["kept_high"] - table["kept"]).to_numpy(), 0.0, None)
    ax.errorbar(positions, table["kept"], yerr=[below, above], fmt="o-", capsize=3, label="95 % CI")
    ax.set_ylim(-0.05, 1.05)


def _x_positions(index: pd.Index) -> tuple[np.ndarray, list[str] | None]:
    numeric = pd.api.types.is_numeric_dtype(index) and not pd.api.types.is_bool_dtype(index)
    if numeric:
        return index.to_numpy(dtype=float), None
    return np.arange(len(index), dtype=float), [str(v) for v in index]


def _run_x(
    runs: pd.DataFrame, parameter: str, index: pd.Index, positions: np.ndarray
) -> np.ndarray:
    values = runs[parameter]
    if pd.api.types.is_numeric_dtype(index) and not pd.api.types.is_bool_dtype(index):
        return values.to_numpy(dtype=float)
    lookup = dict(zip(index, positions, strict=True))
    return values.map(lookup).to_numpy(dtype=float)


def slug(parameter: str) -> str:
    """A file name for a parameter: ``followers.*.sigma`` -> ``followers-all-sigma``."""
    return re.sub(r"[^A-Za-z0-9_]+", "-", parameter.replace("*", "all")).strip("-")


def write_summary(frame: pd.DataFrame, folder: str | Path, plots: bool = True) -> list[Path]:
    """Write ``<parameter>.csv`` (and ``.png`` with ``plots``) into ``folder``; returns them."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for parameter, table in summary_tables(frame).items():
        csv = folder / f"{slug(parameter)}.csv"
        with atomic_path(csv) as temporary:
            table.to_csv(temporary)
        written.append(csv)
        if plots and len(table):
            png = folder / f"{slug(parameter)}.png"
            fig = plot_axis(frame, parameter, table)
            with atomic_path(png) as temporary:
                fig.savefig(temporary, format="png", dpi=110)
            written.append(png)
    return written
