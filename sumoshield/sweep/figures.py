"""The sweep's figures: four metrics against the delay, with 95 % intervals.

One figure per scenario, information model and ``others`` mode, written as PNG
(for a look) and SVG (for a paper), with four panels against the injected delay:
collision rate, arrival share, mean travel time of arrivals, interventions per
minute. One colour per density; the shielded ego solid with round markers, the
unshielded reckless ego dashed with crosses, each a little to the side of the
delay so that intervals do not hide each other; SUMO's own driver (when the
sweep has it) a dotted horizontal reference line, since it ignores the delay.
Intervals (error bars; a band around the reference) are the summary's 95 %
intervals (Wilson for the shares, bootstrap for the means). Matplotlib runs on
its Agg backend: no display is needed or touched.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from sumoshield.inputs import write_atomically

if TYPE_CHECKING:
    import pandas as pd  # type: ignore[import-untyped]

PANELS: Final[tuple[tuple[str, str, str, str], ...]] = (
    ("collision_rate", "collision_rate_lo", "collision_rate_hi", "collision rate"),
    ("arrived_rate", "arrived_rate_lo", "arrived_rate_hi", "arrival share"),
    ("travel_time_s_mean", "travel_time_s_lo", "travel_time_s_hi", "travel time of arrivals [s]"),
    (
        "interventions_per_min",
        "interventions_per_min_lo",
        "interventions_per_min_hi",
        "interventions per minute",
    ),
)
FORMATS: Final[tuple[str, ...]] = ("png", "svg")
SHARES: Final[frozenset[str]] = frozenset({"collision_rate", "arrived_rate"})


def figure_name(scenario: str, info_model: str, others: str) -> str:
    """The file stem of one figure, e.g. ``intersection-ego-exact``."""
    return f"{scenario}-{info_model}" + ("" if others == "sumo" else f"-{others}")


def _density_label(value: float) -> str:
    return "default density" if value != value else f"{value:g}/h"


def write_figures(summary: pd.DataFrame, out_dir: Path) -> list[Path]:
    """Write every figure of a summary into ``out_dir``; returns the files written.

    Files are written through a temporary name and renamed, so a reader never
    sees half a figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    reckless = summary[summary["ego_driver"] != "sumo"]
    sumo = summary[summary["ego_driver"] == "sumo"]
    written: list[Path] = []
    combos = reckless[["scenario", "others"]].drop_duplicates().itertuples(index=False)
    for scenario, others in combos:
        cells = reckless[(reckless["scenario"] == scenario) & (reckless["others"] == others)]
        models = sorted(m for m in cells["info_model"].dropna().unique())
        reference = sumo[(sumo["scenario"] == scenario) & (sumo["others"] == others)]
        for info_model in models:
            # Unshielded runs ignore the information model: drawn in every figure.
            mine = cells[(cells["info_model"] == info_model) | ~cells["shielded"].astype(bool)]
            mine = mine.drop_duplicates(subset=["delay", "density_per_h", "shielded"])
            fig = _figure(plt, mine, reference, f"{scenario} · {info_model} · others: {others}")
            stem = figure_name(scenario, info_model, others)
            for fmt in FORMATS:
                path = out_dir / f"{stem}.{fmt}"
                write_atomically(path, functools.partial(_save, fig, fmt))
                written.append(path)
            plt.close(fig)
    return written


def _figure(plt: Any, cells: pd.DataFrame, reference: pd.DataFrame, title: str) -> Any:
    densities = sorted(cells["density_per_h"].unique(), key=lambda v: (v != v, v))
    import numpy as np

    colours = plt.get_cmap("tab10").colors
    delays = sorted(int(d) for d in cells["delay"].dropna().unique())
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.2), sharex=True)
    handles: dict[str, Any] = {}
    for ax, (metric, lo, hi, label) in zip(axes.flat, PANELS, strict=True):
        for i, density in enumerate(densities):
            colour = colours[i % len(colours)]
            same = cells[
                cells["density_per_h"].isna()
                if density != density
                else cells["density_per_h"] == density
            ]
            for shielded in (True, False):
                if metric == "interventions_per_min" and not shielded:
                    continue  # the unshielded ego never intervenes: a line at 0 says nothing
                line = same[same["shielded"].astype(bool) == shielded].sort_values("delay")
                if line.empty:
                    continue
                # Side by side at each delay (per density, shielded or not), not on top.
                shift = (i - (len(densities) - 1) / 2) * 0.1 + (-0.025 if shielded else 0.025)
                x = line["delay"].to_numpy(dtype=float) + shift
                y = line[metric].to_numpy(dtype=float)
                below = np.clip(y - line[lo].to_numpy(dtype=float), 0, None)
                above = np.clip(line[hi].to_numpy(dtype=float) - y, 0, None)
                name = f"{_density_label(density)}, {'shielded' if shielded else 'unshielded'}"
                h = ax.errorbar(
                    x,
                    y,
                    yerr=np.nan_to_num(np.vstack([below, above])),
                    color=colour,
                    linestyle="-" if shielded else "--",
                    marker="o" if shielded else "x",
                    capsize=3,
                    alpha=1.0 if shielded else 0.75,
                    label=name,
                )
                handles.setdefault(name, h)
            ref = reference[
                reference["density_per_h"].isna()
                if density != density
                else reference["density_per_h"] == density
            ]
            if not ref.empty and metric != "interventions_per_min" and delays:
                r = ref.iloc[0]
                span = [delays[0] - 0.2, delays[-1] + 0.2]
                name = f"{_density_label(density)}, SUMO's driver"
                (h,) = ax.plot(span, [r[metric]] * 2, color=colour, linestyle=":", label=name)
                ax.fill_between(span, [r[lo]] * 2, [r[hi]] * 2, color=colour, alpha=0.06)
                handles.setdefault(name, h)
        ax.set_title(label)
        ax.set_xticks(delays)
        if metric in SHARES:
            ax.set_ylim(-0.03, 1.03)
        else:
            ax.set_ylim(0, max(ax.get_ylim()[1], 1e-9) * 1.06)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("injected observation delay [decision steps]")
    fig.suptitle(
        f"{title}\n(error bars and the reference band: 95 % intervals; "
        "Wilson for shares, bootstrap for means)"
    )
    # The legend below the panels: it never covers a line.
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="lower center",
        ncol=max(1, len(densities)),
        frameon=False,
        fontsize="small",
    )
    rows = -(-len(handles) // max(1, len(densities)))
    fig.tight_layout(rect=(0, 0.04 + 0.035 * rows, 1, 1))
    return fig


def _save(fig: Any, fmt: str, path: Path) -> None:
    fig.savefig(path, format=fmt, dpi=110)
