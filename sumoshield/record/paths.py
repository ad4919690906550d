"""Entity paths and timelines of a recording, named in one place.

Tests and the blueprint refer to these names; the recording layout is::

    map                       the camera: a translation and scale per step that keep
                              the ego and the nearest junction's zones in view
    map/                      top-down scene (screen coordinates: SUMO's y flipped)
      roads, walkways, crossings, ego_path, conflict_zones   (static)
      zone_labels             one label per conflict zone, at its entry (static)
      ego                     oriented box, green / orange (intervened) / red (emergency)
      ego_label               the ego's speed, distance to its next zone, intervention
      others                  true bodies of the other road users
      ghosts                  their delayed observations, as the shield has them
      forward_sets/vehicles   where each vehicle may be now according to the shield
      forward_sets/pedestrians  the same for pedestrians (discs)
      collisions              SUMO's collision points
    plots/                    time series
      speed/ego, acceleration/ego, distance/{ego_to_zone,nearest_other},
      shield/actions (proposed, applied), shield/verdict (allowed, intervened),
      scores (D, S, A), decide_us
    shield/decision           the decision of each step, as a document
    events/                   text events
      intervention, empty_allowed, stale, collision
"""

from __future__ import annotations

from typing import Final

STEP: Final = "step"
SIM_TIME: Final = "sim_time"

MAP: Final = "map"
MAP_ROADS: Final = "map/roads"
MAP_WALKWAYS: Final = "map/walkways"
MAP_CROSSINGS: Final = "map/crossings"
MAP_EGO_PATH: Final = "map/ego_path"
MAP_ZONES: Final = "map/conflict_zones"
MAP_EGO: Final = "map/ego"
MAP_EGO_LABEL: Final = "map/ego_label"
MAP_OTHERS: Final = "map/others"
MAP_GHOSTS: Final = "map/ghosts"
MAP_ZONE_LABELS: Final = "map/zone_labels"
MAP_FORWARD: Final = "map/forward_sets"
MAP_FORWARD_VEHICLES: Final = "map/forward_sets/vehicles"
MAP_FORWARD_PEDESTRIANS: Final = "map/forward_sets/pedestrians"
MAP_COLLISIONS: Final = "map/collisions"

PLOTS: Final = "plots"
PLOT_SPEED: Final = "plots/speed"
PLOT_ACCEL: Final = "plots/acceleration"
PLOT_DISTANCE: Final = "plots/distance"
PLOT_SHIELD: Final = "plots/shield"
PLOT_SCORES: Final = "plots/scores"
PLOT_DECIDE: Final = "plots/decide_us"
SPEED_EGO: Final = "plots/speed/ego"
ACCEL_EGO: Final = "plots/acceleration/ego"
DIST_EGO_ZONE: Final = "plots/distance/ego_to_zone"
DIST_NEAREST: Final = "plots/distance/nearest_other"
SHIELD_ACTIONS: Final = "plots/shield/actions"
SHIELD_VERDICT: Final = "plots/shield/verdict"
DECIDE_US: Final = "plots/decide_us"

DECISION: Final = "shield/decision"

EVENTS: Final = "events"
EV_INTERVENTION: Final = "events/intervention"
EV_EMPTY: Final = "events/empty_allowed"
EV_STALE: Final = "events/stale"
EV_COLLISION: Final = "events/collision"
