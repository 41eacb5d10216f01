"""The `pipette` command. Entry points stay thin: parse, call one function, print or write."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import Any, Callable, Sequence

from icsi_pipette.errors import PipetteError

# method -> "module:function" for `trace` and `modes`; modules load only when used.
TRACE = {
    "analytic": "icsi_pipette.compare.analytic:trace",
    "numeric": "icsi_pipette.compare.numeric:trace",
    "mujoco": "icsi_pipette.sim.run:trace",
}
MODES = {
    "analytic": "icsi_pipette.compare.analytic:modes",
    "numeric": "icsi_pipette.compare.numeric:modes",
    "mujoco": "icsi_pipette.sim.run:modes",
}


def _load(target: str) -> Callable[..., Any]:
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def _case(spec: str):
    from icsi_pipette.models import case

    return case.load(spec)


def _station(text: str) -> float:
    x = float(text)
    if not 0.0 <= x <= 1.0:
        raise argparse.ArgumentTypeError(f"--station {text}: must be in [0, 1] (x* = x / L)")
    return x


def _positive_int(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text}: must be a whole number >= 1")
    return n


def cmd_cases(args: argparse.Namespace) -> int:
    from icsi_pipette.models import case

    for name in case.bundled_cases():
        print(name)
    return 0


def cmd_groups(args: argparse.Namespace) -> int:
    print(json.dumps(_case(args.case).groups.as_dict(), indent=2))
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    c = _case(args.case)
    modes = _load(MODES[args.method])(c, count=args.count)
    print(json.dumps({"case": c.name, "method": args.method, "modes": [m.as_dict() for m in modes]}, indent=2))
    return 0


def cmd_trace(args: argparse.Namespace) -> int:
    from icsi_pipette.trace import write_csv

    c = _case(args.case)
    tr = _load(TRACE[args.method])(c, station=args.station)
    meta = {"case": c.name, "method": tr.method, "station": tr.station, **tr.meta}
    write_csv(args.out, tr.columns(c), comments=meta)
    print(json.dumps(meta, indent=2, default=float))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pipette", description="Vibration of the piezo-ICSI micropipette tip.")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("cases", help="list the bundled cases")
    s.set_defaults(func=cmd_cases)

    s = sub.add_parser("groups", help="print the dimensionless groups of a case as JSON")
    s.add_argument("case", help="case file or bundled case name")
    s.set_defaults(func=cmd_groups)

    s = sub.add_parser("modes", help="print the first natural frequencies as JSON")
    s.add_argument("case")
    s.add_argument("--method", choices=sorted(MODES), default="analytic")
    s.add_argument("--count", type=_positive_int, default=10)
    s.set_defaults(func=cmd_modes)

    s = sub.add_parser("trace", help="write the lateral deflection at a station to CSV")
    s.add_argument("case")
    s.add_argument("--method", choices=sorted(TRACE), default="analytic")
    s.add_argument("--station", type=_station, default=1.0, help="x* = x / L in [0, 1] (default 1, the tip)")
    s.add_argument("--out", required=True, help="CSV file to write")
    s.set_defaults(func=cmd_trace)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PipetteError as e:
        print(f"pipette: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
