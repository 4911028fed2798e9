"""The ``pmsmlab`` command: a thin layer over the Python API.

Exit status: 0 success, 2 user error (one line on stderr), 3 simulation diverged (partial
results written).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from pmsmlab import __version__
from pmsmlab.errors import PmsmlabError, SimulationDiverged


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_plant_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motor", metavar="FILE", help="motor parameters (TOML) [paper Table I]")
    p.add_argument("--inverter", metavar="FILE", help="inverter parameters (TOML)")
    p.add_argument("--modulation", choices=("switched", "average"), default="switched",
                   help="inverter model [switched]")
    p.add_argument("--v-dc", type=float, help="DC-link voltage, V [540]")
    p.add_argument("--delay", action="store_true", help="one period of computation delay")


def build_parser() -> argparse.ArgumentParser:
    from pmsmlab.control import registry

    parser = _Parser(prog="pmsmlab", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"pmsmlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("simulate", help="run a scenario with one controller")
    p.add_argument("--scenario", default="tracking", help="tracking | startup [tracking]")
    p.add_argument("--controller", default="open-loop",
                   help=f"{' | '.join(registry.names())} [open-loop]")
    p.add_argument("--out", default="out/simulate", help="output folder [out/simulate]")
    p.add_argument("--t-end", type=float, help="duration, s [scenario's]")
    p.add_argument("--v-d", type=float, help="open loop: constant v_d, V [0]")
    p.add_argument("--v-q", type=float, help="open loop: constant v_q, V [100]")
    p.add_argument("--replay", metavar="CSV", help="open loop: replay v_d_V,v_q_V per period")
    p.add_argument("--i-trip", type=float, help="current trip limit, A [200]")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG figure")
    _add_plant_options(p)
    p.set_defaults(func=cmd_simulate)
    return parser


def plant_from_args(args: argparse.Namespace):
    """Motor, inverter and simulation parameters from the common options."""
    import dataclasses

    from pmsmlab.params import InverterParams, MotorParams, SimulationParams, load_toml

    motor = load_toml(args.motor, MotorParams, "motor") if args.motor else MotorParams()
    inverter = (load_toml(args.inverter, InverterParams, "inverter") if args.inverter
                else InverterParams())
    changes: dict = {}
    if args.v_dc is not None:
        changes["V_dc"] = args.v_dc
    if args.delay:
        changes["delay"] = True
    if changes:
        inverter = dataclasses.replace(inverter, **changes)
    sim_changes = {"modulation": args.modulation}
    if getattr(args, "i_trip", None) is not None:
        sim_changes["i_trip"] = args.i_trip
    return motor, inverter, SimulationParams(**sim_changes)


def cmd_simulate(args: argparse.Namespace) -> int:
    from pmsmlab.api import run_simulation

    motor, inverter, sim = plant_from_args(args)
    options = {"v_d": args.v_d, "v_q": args.v_q, "replay": args.replay}
    try:
        paths = run_simulation(args.scenario, args.controller, args.out, motor=motor,
                               inverter=inverter, sim=sim, t_end=args.t_end,
                               plot=not args.no_plot, **options)
    except SimulationDiverged as exc:
        print(f"pmsmlab: {exc} (results up to then written to {args.out})", file=sys.stderr)
        return 3
    for path in paths:
        print(path)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except PmsmlabError as exc:
        print(f"pmsmlab: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pmsmlab: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
