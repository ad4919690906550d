"""What sumo-gui draws of the shield: a legend, ghosts, believed regions, zones.

Only a :class:`~sumoshield.sim.session.SumoSession` shown in sumo-gui owns a
:class:`ShieldOverlay`; a headless run (libsumo, or ``sumo`` through TraCI) has
none and makes no POI or polygon call. Each decision step the runtime hands the
session its verdict and the observations the shield decided on
(:meth:`~sumoshield.sim.session.SumoSession.show_verdict`); the overlay then,
through TraCI's ``poi``, ``polygon`` and ``gui`` domains:

* **ghosts**: one semi-transparent POI per delayed observation, where the shield
  believes the road user was (``age`` decision steps ago), labelled with that age
  in seconds; moved each step, removed when the road user is no longer in the
  view;
* **believed regions**: per ghost, the stretch of its path (a vehicle: along its
  stream's lane chain, forward only; a pedestrian: along the crossing, either
  way) it may have covered since, at its stream's top speed over the age of the
  observation: a band from its body at the ghost to the farthest it can be now;
* **conflict zones**: each conflict zone on the ego's path, filled red when some
  believed region reaches into the stream's zone (the shield must assume the
  road user may be in it now), or nothing is known (fail closed), else green.
  This is the shield's belief *now*, not over its plan's horizon: the horizon's
  occupancy is what the game solves, and its tables hold no geometry to draw;
  road users not yet seen (the shield's phantoms) are not drawn;
* **legend**: POIs with labels in the view's upper left corner: the ego's verdict
  colours (:data:`~sumoshield.sim.backend.VERDICT_COLOURS`), ghost, region, zone;
* **view**: the view frames the ego and its conflict zones together, at most
  :data:`FRAME_MAX_M` across (farther out it follows the ego in), and the view settings
  (:func:`write_view_settings`) draw pedestrians four times their size.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np

from sumoshield.sim.backend import GUI_VIEW, VERDICT_COLOURS, EgoVerdict
from sumoshield.sim.geometry import ConflictGeometry, CrossingConflict, FloatArray, Interval
from sumoshield.sim.scenario import RoadUserKind, Scenario
from sumoshield.sim.snapshot import RoadUser

Colour = tuple[int, int, int, int]

GHOST_COLOUR: Final[Colour] = (190, 190, 190, 170)
"""A ghost POI: light grey, semi-transparent (seen on the black road)."""
REGION_COLOUR: Final[Colour] = (255, 200, 0, 90)
"""A believed region: translucent amber."""
ZONE_OCCUPIED_COLOUR: Final[Colour] = (230, 0, 0, 100)
"""A conflict zone the shield believes may be occupied now (or knows nothing of)."""
ZONE_CLEAR_COLOUR: Final[Colour] = (0, 170, 0, 60)
"""A conflict zone no believed region reaches."""

PREFIX: Final = "shield."
"""Every POI and polygon the overlay adds has an id starting with this."""

PERSONS: Final = "*person"
"""The stream key of every pedestrian (a zone of a crossing is for all of them)."""

GHOST_LAYER: Final = 110
ZONE_LAYER: Final = 100
REGION_LAYER: Final = 105
LEGEND_LAYER: Final = 120

GHOST_SIZE_M: Final = 3.5
"""A ghost's marker (width and height)."""
LABEL_SIZE_M: Final = 3.0
"""The height of a POI's label (its type) in the view, in metres (sumo-gui's
``poiType_size`` without ``constantSize`` is in tenths of a metre: it scales it by
0.1; seen in screenshots)."""
TEXT_ASPECT: Final = 0.37
"""sumo-gui's label font: a character's width per unit of height (seen in screenshots)."""
NO_COLOUR: Final[Colour] = (0, 0, 0, 0)
"""A legend label's POI: only its text is drawn."""
PERSON_EXAGGERATION: Final = 4.0
"""How much larger sumo-gui draws pedestrians (the default draws them as dots
of half a metre, invisible at the zoom that shows the junction's approaches)."""
FRAME_PAD_M: Final = 25.0
"""Margin around the ego and its conflict zones when the view frames them."""
FRAME_MIN_M: Final = 110.0
"""The smallest span the view shows (so the crossing traffic's approaches stay in view)."""
FRAME_MAX_M: Final = 240.0
"""The largest span the view shows (labels stay readable)."""

LEGEND: Final[tuple[tuple[str, Colour], ...]] = (
    ("ego: shield kept the proposal", VERDICT_COLOURS[EgoVerdict.KEPT]),
    ("ego: shield intervened", VERDICT_COLOURS[EgoVerdict.INTERVENED]),
    ("ego: fail-safe (nothing allowed)", VERDICT_COLOURS[EgoVerdict.FAIL_SAFE]),
    ("ego: unshielded", VERDICT_COLOURS[EgoVerdict.UNSHIELDED]),
    ("ghost: delayed observation", (150, 150, 150, 255)),
    ("where it may be now", (*REGION_COLOUR[:3], 255)),
    ("zone may be occupied", (*ZONE_OCCUPIED_COLOUR[:3], 255)),
    ("zone clear", (*ZONE_CLEAR_COLOUR[:3], 255)),
)
"""The legend's entries: label and colour (opaque, to read)."""


class Observed(Protocol):
    """An observation the shield decided on (the runtime's ``DelayedObservation``)."""

    @property
    def user(self) -> RoadUser:
        """The road user as observed."""
        ...

    @property
    def age(self) -> int:
        """Decision steps since it was observed."""
        ...


GUI_SCHEME: Final = "sumoshield"
"""The view settings' scheme (:data:`VIEW_SETTINGS`), selected when the ego departs."""

VIEW_SETTINGS: Final = f"""<viewsettings>
    <scheme name="{GUI_SCHEME}">
        <persons personMode="0" personQuality="2" person_minSize="1.00"
                 person_exaggeration="{PERSON_EXAGGERATION:.2f}" person_constantSize="0"/>
        <pois poi_minSize="0.00" poi_exaggeration="1.00" poi_constantSize="0"
              poiName_show="0" poiType_show="1" poiType_size="{LABEL_SIZE_M * 10:.2f}"
              poiType_color="black"
              poiType_bgColor="255,255,255,200" poiType_constantSize="0"/>
        <polys poly_minSize="0.00" poly_exaggeration="1.00" poly_constantSize="0"
               polyName_show="0" polyType_show="0"/>
    </scheme>
</viewsettings>
"""
"""sumo-gui's view settings for a shielded run (``--gui-settings-file``)."""


def write_view_settings(folder: Path) -> Path:
    """Write :data:`VIEW_SETTINGS` into ``folder``; return the file's path."""
    path = folder / "sumoshield.view.xml"
    path.write_text(VIEW_SETTINGS, encoding="utf-8")
    return path


@dataclass(frozen=True, slots=True)
class Zone:
    """A conflict zone on the ego's path, as drawn: the streams it is for, its outline."""

    id: str
    streams: frozenset[str]
    outline: tuple[tuple[float, float], ...]


def band(line: FloatArray, width_m: float) -> tuple[tuple[float, float], ...]:
    """A polygon around a centre line (at least two points), ``width_m`` wide."""
    pts = np.asarray(line, dtype=np.float64)
    d = np.gradient(pts, axis=0) if len(pts) > 2 else np.vstack([pts[1] - pts[0]] * len(pts))
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / np.where(norm > 0, norm, 1.0)
    left, right = pts + normal * width_m / 2, pts - normal * width_m / 2
    ring = np.vstack([left, right[::-1]])
    return tuple((float(x), float(y)) for x, y in ring)


def conflict_zones(geometry: ConflictGeometry, ego_width_m: float) -> tuple[Zone, ...]:
    """The conflict zones on the ego's path: one per vehicle conflict (place) and crossing."""
    path = geometry.ego_path
    width = max(ego_width_m, path.max_width_m)
    zones: list[Zone] = []
    for c in geometry.vehicles:
        line = path.centre_line(c.ego_zone)
        if line is not None and len(line) >= 2:
            zones.append(Zone(f"{PREFIX}zone.{c.key}", frozenset({c.key}), band(line, width)))
    for i, x in enumerate(geometry.crossings):
        line = path.centre_line(x.ego_zone)
        if line is not None and len(line) >= 2:
            zid = f"{PREFIX}zone.crossing{i}"
            zones.append(Zone(zid, frozenset({PERSONS}), band(line, width)))
    return tuple(zones)


class ShieldOverlay:
    """Draws the shield in sumo-gui (see the module docstring); one per GUI session.

    Args:
        scenario: The run's scenario (top speeds, decision period, the ego's width).
        geometry: Its conflict geometry (zones, the streams' lane chains, crossings).
    """

    def __init__(self, scenario: Scenario, geometry: ConflictGeometry) -> None:
        self.scenario = scenario
        self.geometry = geometry
        self.period_s = scenario.decision_period_s
        self.places = {c.key: c for c in geometry.vehicles}
        self.flows = {f.id: f for f in scenario.flows}
        self.zones = conflict_zones(geometry, scenario.ego.width_m)
        self._ghosts: set[str] = set()
        self._regions: set[str] = set()
        self._zones_added = False
        self._legend_added = False
        self._frame = self._zones_box()

    # -- drawing -----------------------------------------------------------
    def draw(self, api: Any, ego: RoadUser | None, ghosts: Sequence[Observed] | None) -> None:
        """One decision step in sumo-gui: frame the view (:meth:`frame_view`), draw
        the belief (:meth:`draw_belief`), place the legend (:meth:`place_legend`)."""
        if ego is not None:
            self.frame_view(api, ego)
        self.draw_belief(api, ghosts)
        self.place_legend(api)

    def draw_belief(self, api: Any, ghosts: Sequence[Observed] | None) -> None:
        """Ghosts, believed regions and the zones' colours (``poi`` and ``polygon``
        domains only: the ``sumo`` binary has them too, through TraCI).

        ``ghosts`` None means nothing is known (the shield fails closed): every
        zone is drawn as possibly occupied.
        """
        if not self._zones_added:
            self._zones_added = True
            for zone in self.zones:
                api.polygon.add(
                    zone.id, zone.outline, ZONE_CLEAR_COLOUR, fill=True, layer=ZONE_LAYER
                )
        occupied = self._draw_ghosts(api, () if ghosts is None else ghosts)
        for zone in self.zones:
            hit = ghosts is None or bool(zone.streams & occupied)
            api.polygon.setColor(zone.id, ZONE_OCCUPIED_COLOUR if hit else ZONE_CLEAR_COLOUR)

    def _draw_ghosts(self, api: Any, seen: Sequence[Observed]) -> set[str]:
        """Ghost POIs and region polygons for this step's view; the streams (conflict
        keys, :data:`PERSONS` for pedestrians) whose region reaches into their zone."""
        ghosts: set[str] = set()
        regions: set[str] = set()
        occupied: set[str] = set()
        for obs in seen:
            user, age = obs.user, obs.age
            pid = f"{PREFIX}ghost.{user.id}"
            label = f"{age * self.period_s:.1f} s ago"  # short: it must not hide the ego
            # The label on a POI of its own above the marker: a label is drawn centred
            # on its POI, its background would hide the marker.
            lx, ly = user.x_m, user.y_m + GHOST_SIZE_M / 2 + LABEL_SIZE_M
            if pid in self._ghosts:
                api.poi.setPosition(pid, user.x_m, user.y_m)
                api.poi.setPosition(pid + ".label", lx, ly)
                api.poi.setType(pid + ".label", label)
            else:
                api.poi.add(
                    pid, user.x_m, user.y_m, GHOST_COLOUR, layer=GHOST_LAYER,
                    width=GHOST_SIZE_M, height=GHOST_SIZE_M,
                )  # fmt: skip
                api.poi.add(
                    pid + ".label", lx, ly, NO_COLOUR, poiType=label, layer=GHOST_LAYER,
                    width=0.1, height=0.1,
                )  # fmt: skip
            ghosts.add(pid)
            for key, outline, inside in self.believed(user, age):
                rid = f"{PREFIX}region.{user.id}.{key}"
                if inside:
                    occupied.add(key)
                if outline is None:
                    continue
                if rid in self._regions:
                    api.polygon.setShape(rid, outline)
                else:
                    api.polygon.add(rid, outline, REGION_COLOUR, fill=True, layer=REGION_LAYER)
                regions.add(rid)
        for pid in self._ghosts - ghosts:
            api.poi.remove(pid, GHOST_LAYER)
            api.poi.remove(pid + ".label", GHOST_LAYER)
        for rid in self._regions - regions:
            api.polygon.remove(rid, REGION_LAYER)
        self._ghosts, self._regions = ghosts, regions
        return occupied

    def believed(
        self, user: RoadUser, age: int
    ) -> list[tuple[str, tuple[tuple[float, float], ...] | None, bool]]:
        """Per conflict of the road user: (key, its believed region's outline or None,
        whether that region reaches into the conflict's zone)."""
        flow = self.flows.get(user.stream_id)
        if flow is None:
            return []
        elapsed = age * self.period_s
        if user.kind is RoadUserKind.PERSON:
            reach = flow.max_speed_mps * flow.speed_factor_max * elapsed
            return [self._person_region(user, reach, x) for x in self.geometry.crossings[:1]]
        out: list[tuple[str, tuple[tuple[float, float], ...] | None, bool]] = []
        for place in user.at_places():
            c = self.places.get(place.stream_id)
            if c is None:
                continue
            top = min(c.top_speed_mps, flow.max_speed_mps * flow.speed_factor_max)
            reach = top * elapsed
            d = place.dist_to_zone_m
            inside = d - reach <= 0.0 and d >= -(place.zone_length_m + place.length_m)
            outline = None
            if c.place == 0:  # one band per road user: along its first place's chain
                front = c.other_zone.entry_m - d
                line = c.path.centre_line(Interval(front - place.length_m, front + reach))
                if line is not None and len(line) >= 2:
                    outline = band(line, max(flow.width_m, 1.0))
            out.append((c.key, outline, inside))
        return out

    def _person_region(
        self, user: RoadUser, reach: float, crossing: CrossingConflict
    ) -> tuple[str, tuple[tuple[float, float], ...] | None, bool]:
        half = user.length_m / 2 + reach
        coord = crossing.crossing_coordinate(user.x_m, user.y_m)
        lo, hi = coord - half, coord + half
        zone = crossing.pedestrian_zone
        inside = lo <= zone.exit_m and hi >= zone.entry_m
        ox, oy = crossing.origin
        ax, ay = crossing.axis
        # Across the axis the pedestrian keeps its offset from the centre line.
        off = (user.x_m - ox) * -ay + (user.y_m - oy) * ax
        cx, cy = ox - ay * off, oy + ax * off
        line = np.array([[cx + ax * lo, cy + ay * lo], [cx + ax * hi, cy + ay * hi]])
        return PERSONS, band(line, max(user.length_m, 1.0)), inside

    def _add_legend(self, api: Any) -> None:
        for i, (label, colour) in enumerate(LEGEND):
            api.poi.add(
                f"{PREFIX}legend.{i}", 0.0, 0.0, colour, layer=LEGEND_LAYER,
                width=GHOST_SIZE_M, height=GHOST_SIZE_M,
            )  # fmt: skip
            api.poi.add(
                f"{PREFIX}legend.{i}.label", 0.0, 0.0, NO_COLOUR, poiType=label,
                layer=LEGEND_LAYER, width=0.1, height=0.1,
            )  # fmt: skip

    # -- view --------------------------------------------------------------
    def _zones_box(self) -> tuple[float, float, float, float] | None:
        pts = [p for zone in self.zones for p in zone.outline]
        if not pts:
            return None
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        return min(xs), min(ys), max(xs), max(ys)

    def frame_view(self, api: Any, ego: RoadUser) -> None:
        """Show the ego and its conflict zones together, :data:`FRAME_MIN_M` to
        :data:`FRAME_MAX_M` across; an ego farther out is kept near the view's edge
        on the side of the zones (the view follows it in, then holds the junction)."""
        x0, y0, x1, y1 = self._frame or (ego.x_m, ego.y_m, ego.x_m, ego.y_m)
        x0, x1 = min(x0, ego.x_m) - FRAME_PAD_M, max(x1, ego.x_m) + FRAME_PAD_M
        y0, y1 = min(y0, ego.y_m) - FRAME_PAD_M, max(y1, ego.y_m) + FRAME_PAD_M
        span = max(x1 - x0, y1 - y0, FRAME_MIN_M)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        if span > FRAME_MAX_M:
            span = FRAME_MAX_M
            dx, dy = cx - ego.x_m, cy - ego.y_m
            far = max(abs(dx), abs(dy))
            shift = span / 2 - FRAME_PAD_M  # from the ego towards the zones
            cx, cy = ego.x_m + dx * shift / far, ego.y_m + dy * shift / far
        api.gui.setBoundary(GUI_VIEW, cx - span / 2, cy - span / 2, cx + span / 2, cy + span / 2)

    def place_legend(self, api: Any) -> None:
        """The legend's POIs down the view's left edge, from its top (added the first time)."""
        if not self._legend_added:
            self._legend_added = True
            self._add_legend(api)
        (x0, _), (_, y1) = api.gui.getBoundary(GUI_VIEW)
        step = 1.6 * GHOST_SIZE_M
        for i, (label, _) in enumerate(LEGEND):
            x, y = x0 + step, y1 - step * (i + 1)
            api.poi.setPosition(f"{PREFIX}legend.{i}", x, y)
            # A label is centred on its POI: move it right by half its width.
            half = len(label) * LABEL_SIZE_M * TEXT_ASPECT / 2
            api.poi.setPosition(f"{PREFIX}legend.{i}.label", x + GHOST_SIZE_M + half, y)
