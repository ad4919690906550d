"""The SUMO-facing subcommands: ``run`` (and the recording and sweep commands)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sumoshield import inputs
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.sim.files import SCENARIO_NAMES
from sumoshield.sim.ids import EGO_ID

if TYPE_CHECKING:
    from sumoshield.abstraction.binding import ShieldCache
    from sumoshield.runtime.loop import Comparison, RunConfig, RunResult

DEFAULT_SCENARIO = "intersection"
DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``run --connect`` streams by default: a viewer started with ``rerun``."""


def build_config(args: argparse.Namespace, cache: ShieldCache | None = None) -> Any:
    """A :class:`~sumoshield.runtime.loop.RunConfig` from ``run``'s arguments (its
    scenario loaded through ``cache`` if given, where the run's shield finds it)."""
    from sumoshield.runtime.loop import EgoDriver, RunConfig
    from sumoshield.sim.scenario import PedestrianSignals, RightOfWay, load_scenario
    from sumoshield.sim.session import OthersMode

    launch = build_launch(args)

    where = _scenario_arg(args)
    scenario = load_scenario(where) if cache is None else cache.scenario(where)
    scenario = scenario.with_overrides(
        delay=args.delay,
        seed=args.seed,
        right_of_way=None if args.right_of_way is None else RightOfWay(args.right_of_way),
        pedestrian_signals=None
        if args.pedestrian_signals is None
        else PedestrianSignals(args.pedestrian_signals),
    )
    if args.duration is not None:
        if scenario.ego.depart_s >= scenario.begin_s + args.duration:
            raise ConfigError(
                f"--duration must be more than {scenario.ego.depart_s - scenario.begin_s:g} s "
                f"(the ego of scenario {scenario.source.name} departs then, after its begin). "
                f"Got {args.duration:g} instead."
            )
        scenario = dataclasses.replace(scenario, duration_s=args.duration)
    if args.density is not None:
        if all(f.from_demand for f in scenario.flows):
            raise ConfigError(
                f"--density sets the TOML flows' density, but the traffic of scenario "
                f"{scenario.source.name} all comes from its demand files; leave it out."
            )
        scenario = scenario.with_overrides(density_per_h=args.density)
    return RunConfig(
        scenario=scenario,
        shielded=not args.no_shield,
        info_model=InfoModel(args.info_model),
        others=OthersMode(args.others),
        shield_spec=_shield_spec(args.shield) if args.shield else None,
        shield_delay=args.shield_delay,
        allow_unsound=args.allow_unsound,
        ego_driver=EgoDriver(args.ego),
        sumo=launch,
        agent=None if args.agent is None else _agent(args, scenario),
    )


def _agent(args: argparse.Namespace, scenario: Any) -> Any:
    """``--agent MODULE:FACTORY``: the controller, built for the scenario as run."""
    from sumoshield.runtime.agent import load_agent

    if args.ego == "sumo":
        raise ConfigError("--agent and --ego sumo exclude each other: SUMO drives the ego.")
    return load_agent(args.agent, scenario)


def _scenario_arg(args: argparse.Namespace) -> str | Path:
    """``run``'s scenario: a name or TOML path, or a ``.sumocfg`` with ``--ego-id``."""
    from sumoshield.sim.sumocfg import is_sumocfg, scenario_file

    if is_sumocfg(args.scenario):
        if not args.ego_id:
            raise ConfigError(
                f"--ego-id is required with a SUMO configuration ({Path(args.scenario).name}): "
                "the id of the vehicle of its route files to drive as the ego."
            )
        return scenario_file(Path(args.scenario), args.ego_id)
    if args.ego_id:
        raise ConfigError(
            "--ego-id picks the ego from a SUMO configuration's demand; with a TOML "
            "scenario, set [ego] id in it instead."
        )
    return str(args.scenario)


def cmd_scenario(args: argparse.Namespace) -> int:
    """``sumoshield scenario CFG.sumocfg --ego-id ID``: the equivalent scenario TOML."""
    from sumoshield.sim.scenario import load_scenario
    from sumoshield.sim.sumocfg import read_sumocfg, scenario_toml

    cfg = read_sumocfg(Path(args.config))
    if args.out is None:
        text = scenario_toml(cfg, args.ego_id)
        print(text, end="")
        return 0
    out = inputs.check_output_path(Path(args.out), "--out path")
    text = scenario_toml(cfg, args.ego_id, out.parent)

    def write(part: Path) -> None:
        part.write_text(text, encoding="utf-8")
        load_scenario(part)  # it loads: a bad ego or demand is one line now, and no file

    out.parent.mkdir(parents=True, exist_ok=True)
    inputs.write_atomically(out, write)
    print(f"wrote {out}: sumoshield run {out}")
    return 0


def _shield_spec(value: str) -> Path:
    """``--shield``: a spec file, or a bundled spec's name or path (:func:`locate`)."""
    from sumoshield.data import bundled_names, locate

    path = locate(value, "shields")
    if not path.is_file():
        raise ConfigError(
            f"--shield must be a shield spec TOML file or a bundled spec "
            f"({', '.join(n for n in bundled_names('shields') if n.startswith('sumo-'))}). "
            f"Got {value!r} instead."
        )
    return path.resolve()


def build_launch(args: argparse.Namespace) -> Any:
    """The :class:`~sumoshield.sim.backend.SumoLaunch` of ``run``'s SUMO options."""
    from sumoshield.errors import ConfigError
    from sumoshield.sim.backend import DEFAULT_GUI_DELAY_MS, Backend, SumoLaunch
    from sumoshield.sim.replay import check_keep_dir
    from sumoshield.sim.sumo_args import split_sumo_args

    backend = Backend.GUI if args.gui else Backend(args.backend)
    if args.gui_delay is not None and backend is not Backend.GUI:
        raise ConfigError(
            f"--gui-delay is sumo-gui's delay; it needs --gui (got --backend {backend.value})."
        )
    options = split_sumo_args(" ".join(args.sumo_args or ()), "--sumo-args")
    keep = None if args.keep_sumo_files is None else check_keep_dir(Path(args.keep_sumo_files))
    return SumoLaunch(
        backend=backend,
        gui_delay_ms=DEFAULT_GUI_DELAY_MS if args.gui_delay is None else args.gui_delay,
        options=options,
        keep_files=keep,
    )


def cmd_run(args: argparse.Namespace) -> int:
    from sumoshield.abstraction.binding import ShieldCache
    from sumoshield.runtime.loop import run

    if args.connect is not None or args.spawn:
        import os

        from sumoshield.record.live import check_spawn, check_viewer

        # Before anything loads: a missing viewer is one line now, not a traceback later.
        if args.spawn:
            check_spawn(os.environ)
        if args.connect is not None:
            check_viewer(args.connect)
    cache = ShieldCache()
    config = build_config(args, cache)
    sink = None
    if args.record is not None or args.connect is not None or args.spawn:
        from sumoshield.record import RerunSink, recording_path

        path = (
            None
            if args.record is None
            else inputs.check_output_path(recording_path(args.record, config), "--record path")
        )
        sink = RerunSink(path, connect=args.connect, spawn=args.spawn)
    result = run(config, sink, quiet=args.json, cache=cache)
    wanted = not args.json if args.compare is None else args.compare
    compared = compare(config, cache, quiet=args.json) if wanted else []
    if args.json:
        out = result.as_json()
        if wanted:
            out["comparison"] = {c.comparison.value: c.as_json() for c in compared}
        print(json.dumps(out))
    else:
        period = config.scenario.decision_period_s
        print("\n".join(describe(result, period, others_of(config), compared)))
    return 0


@dataclasses.dataclass(frozen=True, slots=True)
class ComparisonRun:
    """One way of driving the ego run in a run's traffic: its result, or why it did not run.

    Attributes:
        comparison: Which way of driving.
        result: What it measured (None if it was refused).
        error: The one line it was refused with (a shield that cannot be bound), else None.
    """

    comparison: Comparison
    result: RunResult | None
    error: str | None = None

    def as_json(self) -> dict[str, Any]:
        """``run --json --compare``'s object for it: the run's, or ``{"error": ...}``."""
        return {"error": self.error} if self.result is None else self.result.as_json()


def compare(config: RunConfig, cache: ShieldCache, quiet: bool = False) -> list[ComparisonRun]:
    """SUMO's driver and the reckless ego (:func:`~sumoshield.runtime.loop.comparisons`)
    in the traffic of ``config``: unrecorded and viewerless (no sink), in libsumo, with
    ``cache`` (the run's: the geometry is not worked out again)."""
    from sumoshield.errors import SumoShieldError
    from sumoshield.runtime.loop import comparisons, run

    out = []
    for one in comparisons(config):
        try:
            out.append(ComparisonRun(one, run(one.config(config), None, quiet=quiet, cache=cache)))
        except SumoShieldError as exc:
            out.append(ComparisonRun(one, None, inputs.one_line(str(exc))))
    return out


def others_of(config: RunConfig) -> str:
    """Who the other road users of a run are, in words: whose models drive them, and
    which kinds the scenario has."""
    from sumoshield.sim.modes import OthersMode
    from sumoshield.sim.scenario import RoadUserKind

    kinds = {f.kind for f in config.scenario.flows}
    names = [
        name
        for kind, name in ((RoadUserKind.VEHICLE, "drivers"), (RoadUserKind.PERSON, "walkers"))
        if kind in kinds
    ]
    if not names:
        return "none"
    if config.others is OthersMode.STRESS:
        return f"stress {' and '.join(names)} (at random within the shield's bounds)"
    return f"SUMO's {' and '.join(names)}"


MIN_DISTANCE_NOTE = (
    "min distance: from the ego's front to the nearest other road user's front (a walker's "
    "centre), each decision step"
)
"""What ``min distance`` is (:func:`~sumoshield.runtime.loop.drive` works it out from
SUMO's reference points: a vehicle's front bumper, a person's centre)."""


def describe(
    r: RunResult, decision_period_s: float, others: str, compared: Sequence[ComparisonRun] = ()
) -> list[str]:
    """The human-readable summary of a run: what ran, what the shield did, and the
    outcome next to that of the other ways of driving in the same traffic.

    Args:
        r: The run's result.
        decision_period_s: The scenario's decision period (the delay's unit).
        others: Who the other road users are (:func:`others_of`).
        compared: The other ways of driving in the same traffic (:func:`compare`).
    """
    lines = [_headline(r, others), f"  {_delay_line(r, decision_period_s)}"]
    if r.shielded:
        ego = "controller" if r.agent is not None else "reckless ego"
        lines.append(
            f"  {r.steps} decision steps, {r.interventions} interventions (the shield overrode "
            f"the {ego}),"
        )
        counts = (
            f"  {r.empty_allowed_steps} empty allowed sets (no action safe: fail-safe), "
            f"{r.stale_observation_steps} stale steps (observations older than the delay)"
        )
        if r.beyond_bound_steps:
            counts += f", {r.beyond_bound_steps} steps beyond the loss bound (nothing known)"
        lines.append(counts)
    else:
        lines.append(f"  {r.steps} decision steps, no shield")
    rows: list[tuple[str, RunResult | ComparisonRun]] = [(f"this run: {_who(r)}", r)]
    rows += [(_who_of(c.comparison), c) for c in compared]
    width = max(len(label) for label, _ in rows)
    lines.append(f"  in the same traffic (seed {r.seed}):" if compared else "  outcome:")
    for label, row in rows:
        lines.append(f"    {label:<{width}}  {_row(row)}")
    lines.append(f"  {MIN_DISTANCE_NOTE}")
    timing = f"  wall {r.wall_s:.2f} s"
    if r.shield_decide_us_mean is not None:
        timing += f", shield decision {r.shield_decide_us_mean:.0f} us per step"
    ran = [c.result.wall_s for c in compared if c.result is not None]
    if ran:
        timing += f"; the comparison {sum(ran):.2f} s more"
    lines.append(timing)
    return lines


def _headline(r: RunResult, others: str) -> str:
    if r.ego_driver == "sumo":
        state = "SUMO's own driver (unshielded)"
    elif not r.shielded:
        state = "UNSHIELDED"
    elif r.unsound:
        state = f"shielded, UNSOUND: injected delay {r.delay} > shield bound {r.shield_delay}"
    else:
        state = "shielded"
    line = f"{r.scenario}: {state}, seed {r.seed}, others: {others}"
    if r.agent is not None:
        line += f", controller {r.agent}"
    if r.shielded and r.assumptions and "right-of-way" in r.assumptions:
        line += f" (assumes {r.assumptions})"  # an opt-in assumption: say it
    return line


def _delay_line(r: RunResult, decision_period_s: float) -> str:
    """The delay in decision steps and seconds, and who sees what that late."""
    if r.ego_driver == "sumo":
        # SUMO's driver sees everything at once: the delay and information model are not its.
        return "perfect information: SUMO's driver sees every road user at once (no delay)"
    steps = "decision step" if r.delay == 1 else "decision steps"
    line = f"delay {r.delay} {steps} = {_seconds(r.delay * decision_period_s)}"
    if r.shielded:
        who = "the shield sees"
    elif r.agent is not None:
        who = "the controller sees"
    else:
        return f"{line} (unused: the reckless ego looks at no one)"
    if r.info_model == "full-state":
        line += f" ({r.info_model}: {who} everything that late, the ego too)"
    else:
        line += f" ({r.info_model}: {who} the others that late, the ego at once)"
    if r.shielded and r.shield_delay is not None and r.shield_delay > r.delay:
        line += f", shield solved for up to {r.shield_delay}"
    return line


def _seconds(value: float) -> str:
    """``1.0 s``, ``0.75 s``: at least one decimal, no float noise."""
    text = f"{value:.3f}".rstrip("0")
    return f"{text}0 s" if text.endswith(".") else f"{text} s"


def _who(r: RunResult) -> str:
    """Who drove the ego of a run, as a row of the comparison names it."""
    if r.ego_driver == "sumo":
        return "SUMO's own driver"
    ego = "controller" if r.agent is not None else "reckless ego"
    return f"{ego}, {'shielded' if r.shielded else 'unshielded'}"


def _who_of(comparison: Comparison) -> str:
    from sumoshield.runtime.loop import Comparison

    return {
        Comparison.SUMO_DRIVER: "SUMO's own driver",
        Comparison.RECKLESS_UNSHIELDED: "reckless ego, unshielded",
        Comparison.RECKLESS_SHIELDED: "reckless ego, shielded",
    }[comparison]


def _row(row: RunResult | ComparisonRun) -> str:
    """One way of driving's outcome: collisions, arrival, waiting, closest approach."""
    if isinstance(row, ComparisonRun):
        if row.result is None:
            return f"not run: {row.error}"
        row = row.result
    if row.arrived:
        outcome = f"arrived in {row.ego_travel_time_s:.1f} s"
    elif row.collision_records:
        t, collider, victim, _ = row.collision_records[0]
        other = victim if collider == EGO_ID else collider
        outcome = f"collided with {other} at t = {t:.1f} s"
    elif row.collisions:
        outcome = "collided"
    else:
        outcome = "did not arrive"
    dist = "-" if row.min_distance_m is None else f"{row.min_distance_m:.3f} m"
    plural = "" if row.collisions == 1 else "s"
    return (
        f"{row.collisions} collision{plural}, {outcome}, waited {row.waited_s:.1f} s, "
        f"min distance {dist}"
    )


def cmd_view(args: argparse.Namespace) -> int:
    from sumoshield.record import view

    return view(Path(args.recording), web=args.web)


def register(sub: Any) -> None:
    run = sub.add_parser("run", help="a shielded SUMO run (default: intersection, delay 2)")
    run.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help=f"bundled scenario name ({', '.join(SCENARIO_NAMES)}), TOML path, or a SUMO "
        "configuration (.sumocfg, with --ego-id)",
    )
    run.add_argument(
        "--delay",
        type=inputs.int_in(0),
        help="injected observation delay in decision steps of the scenario's "
        "decision_period_s (the bundled scenarios: 0.5 s, so 2 = 1 s; default: its "
        "delay_steps)",
    )
    run.add_argument(
        "--seed",
        type=inputs.int_in(0, 2**31 - 1),
        help="random seed of the traffic (its departures) and of SUMO (default: the "
        "scenario's seed, 0)",
    )
    run.add_argument(
        "--duration",
        type=inputs.float_in(0, 86400, " s", lo_open=True),
        metavar="S",
        help="simulated seconds from the scenario's begin (default: its duration_s; a "
        ".sumocfg's end - begin)",
    )
    run.add_argument(
        "--ego-id",
        metavar="ID",
        help="with a .sumocfg: the vehicle of its route files to drive as the ego",
    )
    run.add_argument(
        "--density",
        # sim.scenario.MAX_DENSITY_PER_H (not imported here: the CLI starts fast)
        type=inputs.float_in(0, 20000, " per hour"),
        help="road users per hour per direction",
    )
    run.add_argument("--no-shield", action="store_true", help="let the reckless agent drive")
    run.add_argument(
        "--info-model",
        choices=[m.value for m in InfoModel],
        default="ego-exact",
        help="what the delay hides from the shield: ego-exact = only the other road users "
        "(the ego's own state is current; default); full-state = the whole state, the ego's "
        "too (the paper's)",
    )
    run.add_argument(
        "--others",
        choices=["sumo", "stress"],
        default="sumo",
        help="who drives the other road users: sumo = SUMO's own models (default); stress = "
        "drivers at random within exactly the bounds the shield assumes of them",
    )
    run.add_argument(
        "--right-of-way",
        choices=["none", "minor-green", "priority"],  # RightOfWay's (not imported here)
        help="what the shield assumes of right of way (default: the scenario's "
        "right_of_way, none): minor-green = at a traffic light, vehicles on a minor-green "
        "link yield to the ego on a major-green one while they can stop; priority = that, "
        "and at junctions without a light, vehicles whose link must yield to the ego's "
        "(minor road, stop sign, left turn) do so while they can stop (docs/soundness.md)",
    )
    run.add_argument(
        "--pedestrian-signals",
        choices=["not-assumed", "obeyed"],  # PedestrianSignals' (not imported here)
        help="what the shield assumes of walkers at traffic lights (default: the "
        "scenario's pedestrian_signals, not-assumed): obeyed = a walker does not step onto "
        "a crossing its fixed-time light shows red (SUMO's walkers do so unless jammed in a "
        "crowd; docs/soundness.md)",
    )
    run.add_argument(
        "--ego",
        choices=["reckless", "sumo"],
        default="reckless",
        help="who drives the ego: the reckless agent (shielded unless --no-shield) or "
        "SUMO's own driver model (right of way, perfect information, no shield: the baseline)",
    )
    run.add_argument(
        "--agent",
        metavar="MODULE:FACTORY",
        help="drive the ego with your own controller: FACTORY(scenario) in MODULE (an "
        "importable module or a .py file) returns an object with propose(ego, view) "
        "(sumoshield/runtime/agent.py); shielded unless --no-shield",
    )
    run.add_argument("--shield", help="shield spec (default: the scenario's)")
    run.add_argument(
        "--shield-delay",
        type=inputs.int_in(0, 8),
        help="the shield's delay bound, in [0, 8] like --delay (default: --delay)",
    )
    run.add_argument(
        "--allow-unsound",
        action="store_true",
        help="allow an injected delay above the shield's bound",
    )
    run.add_argument(
        "--record",
        nargs="?",
        const="",
        default=None,
        metavar="PATH.rrd",
        help="write a rerun recording (default name under runs/)",
    )
    run.add_argument(
        "--connect",
        nargs="?",
        const=DEFAULT_VIEWER_URL,
        default=None,
        metavar="URL",
        help=f"stream the recording live to a running rerun viewer (default {DEFAULT_VIEWER_URL})",
    )
    run.add_argument(
        "--spawn",
        action="store_true",
        help="start a rerun viewer and stream the recording to it live",
    )
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    run.add_argument(
        "--compare",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="also run SUMO's own driver and the reckless ego unshielded (shielded, in place "
        "of the way this run drives) in the same traffic and seed, unrecorded, and print "
        "their outcome next to the run's (with --json: a 'comparison' object); default: "
        "yes for the human summary, no with --json",
    )
    sumo = run.add_argument_group(
        "SUMO", "which SUMO runs the loop, options passed through to it, replay files"
    )
    which = sumo.add_mutually_exclusive_group()
    which.add_argument(
        "--backend",
        choices=["libsumo", "traci", "gui"],
        default="libsumo",
        help="libsumo: in-process, headless (default); traci: the sumo binary through "
        "TraCI, headless; gui: sumo-gui through TraCI (same results, slower)",
    )
    which.add_argument(
        "--gui",
        action="store_true",
        help="watch the run in sumo-gui (= --backend gui): it starts at once, frames the ego "
        "and its conflict zones, and closes when the run ends; the ego is green while the "
        "shield keeps the agent's action, orange when it intervenes, red when nothing is "
        "allowed (fail-safe), magenta unshielded; grey ghosts are the delayed observations, "
        "amber bands where those road users may be now, a zone is red while one may be in "
        "it (legend in the view's corner)",
    )
    sumo.add_argument(
        "--gui-delay",
        type=inputs.float_in(0, 10000, " ms"),
        metavar="MS",
        help="sumo-gui's --delay: ms of wall time per simulated second (default 1000: real "
        "time; 0: as fast as it goes)",
    )
    sumo.add_argument(
        "--sumo-args",
        action="append",
        metavar="'OPTIONS'",
        help="SUMO output options passed through, e.g. --sumo-args '--fcd-output fcd.xml "
        "--tripinfo-output trips.xml' (outputs, measuring devices, logs only; options the "
        "harness sets, like --step-length, are refused); may be repeated",
    )
    sumo.add_argument(
        "--keep-sumo-files",
        metavar="DIR",
        help="write DIR/run.sumocfg and DIR/routes.rou.xml: `sumo-gui -c DIR/run.sumocfg` "
        "replays the traffic (SUMO drives the ego there, not the shield)",
    )
    run.set_defaults(func=cmd_run)

    scen = sub.add_parser(
        "scenario", help="write the scenario TOML of a SUMO configuration (.sumocfg) and an ego"
    )
    scen.add_argument("config", metavar="CFG.sumocfg", help="a SUMO configuration")
    scen.add_argument(
        "--ego-id", required=True, metavar="ID", help="the vehicle of its demand to be the ego"
    )
    scen.add_argument("--out", metavar="PATH.toml", help="write it there (default: stdout)")
    scen.set_defaults(func=cmd_scenario)

    view = sub.add_parser("view", help="open a rerun recording (or say how, without a display)")
    view.add_argument("recording", metavar="PATH.rrd", help="a recording written by run --record")
    view.add_argument(
        "--web",
        action="store_true",
        help="serve rerun's web viewer on 127.0.0.1 (for a browser, or an SSH tunnel)",
    )
    view.set_defaults(func=cmd_view)

    from sumoshield.sweep.command import add_parser as add_sweep_parser

    add_sweep_parser(sub)
