"""The ``flutter-track`` argument parser: subcommands, their options and help."""

from __future__ import annotations

import argparse

from ..errors import InputError
from . import commands
from .texts import COMMANDS, DESCRIPTION, MODEL_HELP, PROG, SET_HELP, START_HELP, STATE_HELP


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one-line :class:`InputError`\\ s."""

    def error(self, message: str):  # type: ignore[override]
        raise InputError(f"{message} (see '{self.prog} --help')")


def _formatter(prog: str) -> argparse.HelpFormatter:
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32, width=100)


def build_parser() -> argparse.ArgumentParser:
    """The ``flutter-track`` argument parser with its subcommands."""
    from ..studies.schema import schema_help

    parser = _Parser(prog=PROG, description=DESCRIPTION, formatter_class=_formatter)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser, required=True)
    cmd = {}
    for name, (help, description, epilog) in COMMANDS.items():
        cmd[name] = sub.add_parser(
            name,
            help=help,
            description=description,
            epilog=epilog or schema_help(),
            formatter_class=_formatter,
        )
    for name in ("linear", "map", "continue"):
        cmd[name].add_argument("model", metavar="MODEL", help=MODEL_HELP)
        cmd[name].add_argument("--set", action="append", metavar="NAME=VALUE", help=SET_HELP)

    p = cmd["models"]
    p.add_argument("names", nargs="*", metavar="MODEL", help=MODEL_HELP)
    p.set_defaults(func=commands.cmd_models)

    p = cmd["linear"]
    p.add_argument("--state", metavar="Y1,Y2,...", help=STATE_HELP)
    p.set_defaults(func=commands.cmd_linear)

    p = cmd["map"]
    p.add_argument(
        "--x", nargs=3, required=True, metavar=("P", "LO", "HI"), help="horizontal parameter, range"
    )
    p.add_argument("--y", nargs=3, required=True, metavar=("Q", "LO", "HI"), help="vertical parameter, range")
    p.add_argument(
        "--n", nargs=2, type=int, default=(41, 41), metavar=("NX", "NY"), help="grid (default 41 41)"
    )
    p.add_argument("--state", metavar="Y1,Y2,...", help=STATE_HELP)
    p.add_argument("-o", "--output", metavar="DIR", help="write summary.json, map.npz and map.png into DIR")
    p.set_defaults(func=commands.cmd_map)

    p = cmd["continue"]
    p.add_argument("--param", required=True, metavar="P", help="the continuation parameter")
    p.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"), help="range of P")
    p.add_argument("--start", action="append", metavar="Y1,Y2,...", help=START_HELP)
    p.add_argument(
        "--mark", action="append", metavar="P=VALUE",
        help="label a user point UZ where P = VALUE (P the continued parameter; with --periodic also period)",
    )  # fmt: skip
    p.add_argument("--periodic", action="store_true", help="also follow the periodic orbits from every HB")
    p.add_argument(
        "--ntst",
        type=int,
        default=40,
        metavar="N",
        help="periodic: collocation mesh intervals to start with (default 40; adapted to --mesh-tol)",
    )
    p.add_argument(
        "--mesh-tol",
        type=float,
        default=1e-6,
        metavar="TOL",
        help="periodic: estimated orbit error, relative to each state's range, the meshes are adapted to "
        "(default 1e-6; 0 keeps --ntst fixed)",
    )
    p.add_argument(
        "--ncol", type=int, default=4, metavar="M", help="periodic: Gauss points per interval (default 4)"
    )
    p.add_argument("--second", metavar="Q", help="continue every HB and LP found in (P, Q) (two-parameter)")
    p.add_argument("--second-range", nargs=2, type=float, metavar=("LO", "HI"), help="range of Q")
    p.add_argument(
        "--state-bound",
        type=float,
        default=None,
        metavar="B",
        help="a branch ends where a state reaches +-B (default: no bound; branches end at the range, "
        "a closed loop, divergence or max steps)",
    )
    p.add_argument(
        "--scale",
        choices=("linear", "log"),
        default="linear",
        help="continue P on this scale (default linear)",
    )
    p.add_argument(
        "--orbit-bound",
        action="append",
        metavar="NAME=B",
        help="periodic: a family ends on the orbit whose max |NAME| is B, located (repeatable)",
    )
    p.add_argument(
        "--switch-cycles",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="periodic: also the families crossing them at branch points of cycles (BPC; default on)",
    )
    p.add_argument(
        "--period-doubling",
        action="store_true",
        help="periodic: also the period-doubled families born at their PD points (and at theirs)",
    )
    p.add_argument("--show", metavar="NAMES", help="comma-separated states to print (default: first four)")
    p.add_argument(
        "-o", "--output", metavar="DIR", help="write summary.json, branch NPZ and a diagram into DIR"
    )
    p.set_defaults(func=commands.cmd_continue)

    p = cmd["run"]
    p.add_argument("problem", metavar="PROBLEM.toml", help="the problem file")
    p.add_argument("-o", "--output", metavar="DIR", help="results directory (default results/NAME/)")
    p.set_defaults(func=commands.cmd_run)

    p = cmd["plot"]
    p.add_argument("problem", metavar="PROBLEM.toml", help="the problem file")
    p.add_argument("-o", "--output", metavar="DIR", help="its results directory (default results/NAME/)")
    p.set_defaults(func=commands.cmd_plot)

    p = cmd["study"]
    p.add_argument("problem", metavar="PROBLEM.toml", help="the problem file")
    p.add_argument(
        "--over",
        action="append",
        required=True,
        metavar="NAME=V1,V2,...",
        help="values of a parameter (or NAME=LO:HI:N); repeat for a grid in several",
    )
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at tcp://HOST:PORT")
    p.add_argument(
        "--executor", choices=("process", "dask", "serial"), help="default process (dask with --scheduler)"
    )
    p.add_argument(
        "--analysis",
        action="append",
        metavar="ID",
        help="run only this analysis of the file (repeatable; a curve needs its source too)",
    )
    p.add_argument("--retry-failed", action="store_true", help="run failed jobs again too")
    p.add_argument("-o", "--output", metavar="DIR", help="results directory (default results/NAME-study/)")
    p.set_defaults(func=commands.cmd_study)

    p = cmd["codegen"]
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("-o", "--output", metavar="DIR", required=True, help="directory to write the library into")
    p.set_defaults(func=commands.cmd_codegen)
    return parser
