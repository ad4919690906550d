"""The sweep's headline table, with 95 % confidence intervals.

One summary row per scenario x delay x density x shielded x information model
x others x ego driver: the number of runs, the collision rate (share of runs in
which the ego collided), interventions per minute of ego driving, the arrival
share (runs in which the ego reached the end of its route without a collision)
and the mean travel time of those arrivals, empty allowed sets per run.

Every rate and mean carries a 95 % interval (``*_lo``, ``*_hi``): Wilson score
intervals for the two shares (sound at 0 and 1, where a normal interval
collapses), a percentile bootstrap over runs for the mean travel time and the
interventions per minute (a ratio of sums, so no closed form; resampled with a
fixed seed, so the table is reproducible).

SUMO's own driver (``ego_driver = "sumo"``) is the reference: for every cell of
the reckless ego, the arrival share and mean travel time of SUMO's driver over
the *same* seeds (same scenario, density and ``others``: the same traffic) and
the cell's values relative to them (``arrived_vs_sumo``, ``travel_time_vs_sumo``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from sumoshield.inputs import write_atomically

if TYPE_CHECKING:
    import numpy.typing as npt
    import pandas as pd  # type: ignore[import-untyped]

GROUP: Final[tuple[str, ...]] = (
    "scenario",
    "delay",
    "density_per_h",
    "shielded",
    "info_model",
    "others",
    "ego_driver",
)
TRAFFIC: Final[tuple[str, ...]] = ("scenario", "density_per_h", "others")
"""What makes two runs with the same seed see the same traffic."""

COLUMNS: Final[tuple[str, ...]] = (
    *GROUP,
    "runs",
    "failed",
    "collision_rate",
    "collision_rate_lo",
    "collision_rate_hi",
    "arrived_rate",
    "arrived_rate_lo",
    "arrived_rate_hi",
    "travel_time_s_mean",
    "travel_time_s_lo",
    "travel_time_s_hi",
    "interventions_per_min",
    "interventions_per_min_lo",
    "interventions_per_min_hi",
    "empty_allowed_steps_mean",
    "sumo_arrived_rate",
    "sumo_travel_time_s_mean",
    "arrived_vs_sumo",
    "travel_time_vs_sumo",
)
Z95: Final[float] = 1.959963984540054
BOOTSTRAP_RESAMPLES: Final[int] = 2000
BOOTSTRAP_SEED: Final[int] = 20230207


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial share (NaNs for ``n == 0``)."""
    import math

    if n == 0:
        return math.nan, math.nan
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_ratio(
    num: npt.NDArray[Any], den: npt.NDArray[Any], seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """Percentile-bootstrap 95 % interval of ``sum(num) / sum(den)`` over runs.

    With ``den`` all ones it is the interval of the mean of ``num``. Fewer than
    two runs give NaNs (no spread to resample).
    """
    import numpy as np

    n = len(num)
    if n < 2:
        return np.nan, np.nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(BOOTSTRAP_RESAMPLES, n))
    d = den[idx].sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        stats = num[idx].sum(axis=1) / d
    stats = stats[np.isfinite(stats)]
    if not len(stats):
        return np.nan, np.nan
    lo, hi = np.percentile(stats, [2.5, 97.5])
    return float(lo), float(hi)


def _prepare(rows: pd.DataFrame) -> pd.DataFrame:
    """Per-run columns the cells aggregate (null for runs that did not finish)."""
    df = rows.copy()
    for col, default in (("ego_driver", "reckless"), ("arrived", None)):
        if col not in df:
            df[col] = default
    df["ego_driver"] = df["ego_driver"].fillna("reckless")
    df["ok"] = df["status"] == "ok"
    df["not_ok"] = ~df["ok"]
    for col in ("collisions", "interventions", "ego_travel_time_s", "empty_allowed_steps"):
        df[col] = df[col].where(df["ok"])
    # Parts written before ``arrived`` existed: arrived = got there without a collision.
    legacy = df["ego_travel_time_s"].notna() & (df["collisions"] == 0)
    arrived = df["arrived"].astype("boolean").fillna(legacy)
    df["arrived"] = arrived.astype(object).where(df["ok"])
    df["collided"] = (df["collisions"] > 0).astype(object).where(df["ok"])
    df["ego_min"] = (df["steps"] * df["decision_period_s"] / 60.0).where(df["ok"])
    # Travel time counts for arrivals only (a run that collided may still have left).
    df["arrival_time_s"] = df["ego_travel_time_s"].where(df["arrived"] == True)  # noqa: E712
    return df


def _cell(cell: pd.DataFrame) -> dict[str, float | int]:
    import numpy as np

    ok = cell[cell["ok"]]
    n = len(ok)
    collided = int(ok["collided"].astype(bool).sum())
    arrived = int(ok["arrived"].astype(bool).sum())
    times = ok["arrival_time_s"].dropna().to_numpy(dtype=float)
    interventions = ok["interventions"].to_numpy(dtype=float)
    minutes = ok["ego_min"].to_numpy(dtype=float)
    total_min = minutes.sum()
    c_lo, c_hi = wilson(collided, n)
    a_lo, a_hi = wilson(arrived, n)
    t_lo, t_hi = bootstrap_ratio(times, np.ones_like(times))
    i_lo, i_hi = bootstrap_ratio(interventions, minutes)
    nan = float("nan")
    return {
        "runs": n,
        "failed": int(cell["not_ok"].sum()),
        "collision_rate": collided / n if n else nan,
        "collision_rate_lo": c_lo,
        "collision_rate_hi": c_hi,
        "arrived_rate": arrived / n if n else nan,
        "arrived_rate_lo": a_lo,
        "arrived_rate_hi": a_hi,
        "travel_time_s_mean": float(times.mean()) if len(times) else nan,
        "travel_time_s_lo": t_lo,
        "travel_time_s_hi": t_hi,
        "interventions_per_min": float(interventions.sum() / total_min) if total_min > 0 else nan,
        "interventions_per_min_lo": i_lo,
        "interventions_per_min_hi": i_hi,
        "empty_allowed_steps_mean": float(ok["empty_allowed_steps"].mean()) if n else nan,
    }


def _against_sumo(cell: pd.DataFrame, sumo: pd.DataFrame) -> dict[str, float]:
    """SUMO's driver over the cell's own seeds, and the cell relative to it."""
    nan = float("nan")
    out = dict.fromkeys(
        ("sumo_arrived_rate", "sumo_travel_time_s_mean", "arrived_vs_sumo", "travel_time_vs_sumo"),
        nan,
    )
    if sumo.empty or (cell["ego_driver"] == "sumo").all():
        return out
    first = cell.iloc[0]
    same = sumo
    for col in TRAFFIC:
        value = first[col]
        same = same[same[col].isna()] if value != value else same[same[col] == value]
    seeds = set(cell.loc[cell["ok"], "seed"])
    same = same[same["ok"] & same["seed"].isin(seeds)]
    if same.empty:
        return out
    ref_share = float(same["arrived"].astype(bool).mean())
    ref_times = same["arrival_time_s"].dropna()
    own = cell[cell["ok"]]
    own_share = float(own["arrived"].astype(bool).mean()) if len(own) else nan
    own_times = own["arrival_time_s"].dropna()
    out["sumo_arrived_rate"] = ref_share
    out["arrived_vs_sumo"] = own_share / ref_share if ref_share > 0 else nan
    if len(ref_times):
        out["sumo_travel_time_s_mean"] = float(ref_times.mean())
        if len(own_times):
            out["travel_time_vs_sumo"] = float(own_times.mean() / ref_times.mean())
    return out


def summarise(rows: pd.DataFrame) -> pd.DataFrame:
    """The summary table of a sweep's rows (one row per run).

    ``runs`` counts the finished runs; every rate and mean is over them only
    (failed runs are counted in ``failed``). Interventions per minute divide the
    interventions by the ego's time in the network (decision steps x period).
    """
    import pandas as pd

    if rows.empty:
        return pd.DataFrame(columns=list(COLUMNS))
    df = _prepare(rows)
    sumo = df[df["ego_driver"] == "sumo"]
    records = []
    for values, cell in df.groupby(list(GROUP), dropna=False, sort=True):
        records.append(
            {**dict(zip(GROUP, values, strict=True)), **_cell(cell), **_against_sumo(cell, sumo)}
        )
    return pd.DataFrame.from_records(records, columns=list(COLUMNS))


def format_table(summary: pd.DataFrame) -> str:
    """The summary as aligned text (what ``sumoshield sweep`` prints).

    The intervals are in ``summary.csv`` and the figures; the printed table keeps
    to the values, with the collision and arrival intervals as ``[lo, hi]``.
    """
    if summary.empty:
        return "(no runs)"
    t = summary.copy()
    t["density_per_h"] = [
        "default" if v != v else f"{v:g}"  # NaN: the scenario's own densities
        for v in t["density_per_h"]
    ]
    t["delay"] = ["-" if v != v else str(int(v)) for v in t["delay"]]
    t["shielded"] = t["shielded"].map({True: "yes", False: "no"})
    for name, col in (("collision_95", "collision_rate"), ("arrived_95", "arrived_rate")):
        t[name] = [
            "-" if lo != lo else f"[{lo:.2f}, {hi:.2f}]"
            for lo, hi in zip(t[f"{col}_lo"], t[f"{col}_hi"], strict=True)
        ]
    keep = [
        *GROUP,
        "runs",
        "failed",
        "collision_rate",
        "collision_95",
        "arrived_rate",
        "arrived_95",
        "travel_time_s_mean",
        "interventions_per_min",
        "empty_allowed_steps_mean",
        "arrived_vs_sumo",
        "travel_time_vs_sumo",
    ]
    if (summary["ego_driver"] != "sumo").all():
        keep = keep[:-2]  # no SUMO driver in this sweep: nothing to compare with
    return str(
        t[keep].to_string(
            index=False,
            na_rep="-",
            float_format=lambda x: f"{x:.3f}",
        )
    )


def write_csv(summary: pd.DataFrame, path: Path) -> Path:
    """Write the summary as CSV atomically (temp file + rename)."""
    return write_atomically(path, lambda tmp: summary.to_csv(tmp, index=False, float_format="%.6g"))
