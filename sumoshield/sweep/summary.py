"""The sweep's headline table and plots.

One summary row per scenario x delay x density x shielded x information model
(x driver model): the number of runs, the collision rate (share of runs in which
the ego collided), interventions per minute of ego driving, the share of runs in
which the ego arrived and their mean travel time, and empty allowed sets per run.
The plots are a rerun recording (``summary.rrd``): collision rate and
interventions per minute against the delay, one line per density, shielded and
unshielded side by side.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Final

if TYPE_CHECKING:
    import pandas as pd  # type: ignore[import-untyped]

GROUP: Final[tuple[str, ...]] = (
    "scenario",
    "delay",
    "density_per_h",
    "shielded",
    "info_model",
    "others",
)
COLUMNS: Final[tuple[str, ...]] = (
    *GROUP,
    "runs",
    "failed",
    "collision_rate",
    "interventions_per_min",
    "arrived_rate",
    "travel_time_s_mean",
    "empty_allowed_steps_mean",
)


def summarise(rows: pd.DataFrame) -> pd.DataFrame:
    """The summary table of a sweep's rows (one row per run).

    ``runs`` counts the finished runs; every rate and mean is over them only
    (failed runs are counted in ``failed``). Interventions per minute divide the
    interventions by the ego's time in the network (decision steps x period).
    """
    import numpy as np
    import pandas as pd

    if rows.empty:
        return pd.DataFrame(columns=list(COLUMNS))
    df = rows.copy()
    df["ok"] = df["status"] == "ok"
    df["not_ok"] = ~df["ok"]
    for col in ("collisions", "interventions", "ego_travel_time_s", "empty_allowed_steps"):
        df[col] = df[col].where(df["ok"])  # rates and means are over finished runs
    df["collided"] = (df["collisions"] > 0).where(df["ok"])
    df["ego_min"] = (df["steps"] * df["decision_period_s"] / 60.0).where(df["ok"])
    df["arrived"] = df["ego_travel_time_s"].notna().where(df["ok"])
    g = df.groupby(list(GROUP), dropna=False, sort=True)
    out = pd.DataFrame(
        {
            "runs": g["ok"].sum().astype(int),
            "failed": g["not_ok"].sum().astype(int),
            "collision_rate": g["collided"].mean(),
            "interventions_per_min": g["interventions"].sum(min_count=1)
            / g["ego_min"].sum(min_count=1).replace(0.0, np.nan),
            "arrived_rate": g["arrived"].mean(),
            "travel_time_s_mean": g["ego_travel_time_s"].mean(),
            "empty_allowed_steps_mean": g["empty_allowed_steps"].mean(),
        }
    ).reset_index()
    return out[list(COLUMNS)]


def format_table(summary: pd.DataFrame) -> str:
    """The summary as aligned text (what ``sumoshield sweep`` prints)."""
    if summary.empty:
        return "(no runs)"
    t = summary.copy()
    t["density_per_h"] = [
        "default" if v != v else f"{v:g}"  # NaN: the scenario's own densities
        for v in t["density_per_h"]
    ]
    t["shielded"] = t["shielded"].map({True: "yes", False: "no"})
    return str(
        t.to_string(
            index=False,
            na_rep="-",
            float_format=lambda x: f"{x:.3f}",
        )
    )


def write_csv(summary: pd.DataFrame, path: Path) -> Path:
    """Write the summary as CSV atomically (temp file + rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        summary.to_csv(tmp, index=False, float_format="%.6g")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


PLOTTED: Final[tuple[tuple[str, str], ...]] = (
    ("collision_rate", "collision rate"),
    ("interventions_per_min", "interventions per minute"),
)


def write_plots(summary: pd.DataFrame, path: Path) -> Path:
    """The summary's plots as a rerun recording (open with ``rerun PATH``).

    One time-series view per scenario, information model and metric; the
    timeline is the delay (``delay_steps``); one line per density, shielded
    (solid names ``... shielded``) and unshielded.
    """
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream("sumoshield-sweep-summary", recording_id=path.stem)
    views: list[rrb.TimeSeriesView] = []
    combos = summary[["scenario", "info_model", "others"]].drop_duplicates().itertuples(index=False)
    for scenario, info, others in combos:
        for metric, title in PLOTTED:
            origin = f"/{metric}/{scenario}/{info}/{others}"
            views.append(
                rrb.TimeSeriesView(origin=origin, name=f"{scenario} {info}: {title} vs delay")
            )
    blueprint = rrb.Blueprint(rrb.Grid(*views), collapse_panels=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        rec.save(tmp, default_blueprint=blueprint)
        for (scenario, info, others, density, shielded), cell in summary.groupby(
            ["scenario", "info_model", "others", "density_per_h", "shielded"], dropna=False
        ):
            rho = "default" if density != density else f"{density:g}"
            guard = "shielded" if shielded else "unshielded"
            for metric, _ in PLOTTED:
                entity = f"/{metric}/{scenario}/{info}/{others}/{guard}/rho_{rho}"
                rec.log(entity, rr.SeriesLines(names=f"{rho}/h {guard}"), static=True)
                for delay, value in zip(cell["delay"], cell[metric], strict=True):
                    if value == value:  # NaN: no finished runs in the cell
                        rec.set_time("delay_steps", sequence=int(delay))
                        rec.log(entity, rr.Scalars(float(value)))
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
