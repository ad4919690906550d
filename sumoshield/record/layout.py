"""The recording's blueprint: how the viewer lays out the map, plots and logs.

The map view's size and the camera margin live here too: the per-step camera
(:mod:`sumoshield.record.entities`) keeps its subjects inside this view.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import rerun.blueprint as rrb

from sumoshield.record import paths as P

MAP_HALF_EXTENT_M: Final = 45.0
"""Half the side of the map view: the zones and the last ~40 m of every approach."""

CAMERA_MARGIN_M: Final = 12.0
"""How far inside the map view's edge the camera keeps the ego and the nearest zone."""

FOCUS_LEAD_S: Final = 3.0
"""How long before the first intervention the recording's loop starts."""

FOCUS_TAIL_S: Final = 3.0
"""How long after the first intervention's end the loop ends."""


@dataclass(frozen=True, slots=True)
class Focus:
    """Where a recording opens: a span of simulation time, in seconds.

    The rerun blueprint has no field for the time cursor (rerun's "Control the
    viewer" guide: "The time panel blueprint has no field for the position of
    the time cursor"), so the blueprint selects this span on the ``sim_time``
    timeline and plays it in a loop: the viewer opens inside it (at the first
    intervention) whatever the cursor's start.
    """

    start_s: float
    end_s: float

    @classmethod
    def around(cls, start_s: float, end_s: float) -> Focus:
        """The span of an intervention with :data:`FOCUS_LEAD_S` / :data:`FOCUS_TAIL_S` around."""
        return cls(max(0.0, start_s - FOCUS_LEAD_S), end_s + FOCUS_TAIL_S)


def _ns(seconds: float) -> int:
    return round(seconds * 1e9)


def _plot(name: str, origin: str, y_range: tuple[float, float] | None = None) -> rrb.TimeSeriesView:
    # The legend names each series (SeriesLines names), in the corner where the
    # lines start least often.
    return rrb.TimeSeriesView(
        name=name,
        origin=origin,
        plot_legend=rrb.PlotLegend(rrb.Corner2D.RightTop, visible=True),
        axis_y=None if y_range is None else rrb.ScalarAxis(range=y_range, zoom_lock=False),
    )


def _time_panel(focus: Focus | None) -> rrb.TimePanel:
    if focus is None:
        return rrb.TimePanel(state="collapsed", timeline=P.SIM_TIME)
    return rrb.TimePanel(
        state="collapsed",
        timeline=P.SIM_TIME,
        play_state="playing",
        loop_mode="selection",
        time_selection=rrb.components.AbsoluteTimeRange(_ns(focus.start_s), _ns(focus.end_s)),
    )


def blueprint(
    half_extent_m: float = MAP_HALF_EXTENT_M, focus: Focus | None = None
) -> rrb.Blueprint:
    """The default layout: map, time series and event log side by side.

    The map view shows the root frame, in which the ``map`` entity is moved and
    scaled by the camera (:func:`~sumoshield.record.scene.frame`): the view
    stays put and holds the ego and the nearest junction's zones, from the
    ego's departure ~250 m out to past the zones. Every plot's time axis is
    ``sim_time`` (seconds); with a ``focus`` (the first intervention), the
    time panel loops over it.
    """
    h = half_extent_m
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(
                name="Map (holds the ego and the nearest conflict zones)",
                origin="/",
                contents=f"/{P.MAP}/**",
                visual_bounds=rrb.VisualBounds2D(x_range=[-h, h], y_range=[-h, h]),
                background=(30, 34, 30),
            ),
            rrb.Vertical(
                _plot("Ego speed [m/s]", P.PLOT_SPEED),
                _plot("Ego acceleration [m/s²]", P.PLOT_ACCEL),
                _plot("Distance [m]", P.PLOT_DISTANCE),
                _plot(
                    "Actions: 2 A(ccelerate), 1 S(tay), 0 D(ecelerate), −1 emergency",
                    P.SHIELD_ACTIONS,
                    (-1.3, 2.3),
                ),
                _plot("Shield verdict", P.SHIELD_VERDICT, (-0.3, 3.3)),
                _plot("Candidate scores", P.PLOT_SCORES),
                _plot("Shield decision time [µs]", P.PLOT_DECIDE),
            ),
            rrb.Vertical(
                rrb.TextLogView(
                    name="Events",
                    origin=P.EVENTS,
                    columns=rrb.archetypes.TextLogColumns(
                        timeline_columns=[rrb.encodings.TimelineColumn(P.SIM_TIME)],
                        text_log_columns=[
                            rrb.encodings.TextLogColumn("LogLevel"),
                            rrb.encodings.TextLogColumn("Body"),
                            rrb.encodings.TextLogColumn("EntityPath", visible=False),
                        ],
                    ),
                ),
                rrb.TextDocumentView(name="Decision", origin=P.DECISION),
                row_shares=[3, 2],
            ),
            column_shares=[5, 4, 4],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        _time_panel(focus),
    )
