"""``cooppin <command>`` (also ``python -m cooppin <command>``): the one front door.

Each command is a thin layer over the package; ``cooppin <command> --help``
lists its options. ``scripts/*.py`` call the same commands.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from cooppin.cli import ArgumentParser, run
from cooppin.version import __version__

#: command -> (module, function adding its options, function running it, one-line help)
COMMANDS: dict[str, tuple[str, str, str, str]] = {
    "simulate": ("cooppin.cli.simulate", "add_simulate_arguments", "simulate_command",
                 "run one simulation (default: the paper's Case 2, nonlinear PID, Pinocchio plant, 6 s)"),
    "describe": ("cooppin.cli.simulate", "add_describe_arguments", "describe_command",
                 "what cooppin reads from a URDF, and D, C, G, J_e at a state"),
    "check-plants": ("cooppin.cli.check_plants", "add_check_plants_arguments", "check_plants_command",
                     "the three plants (pinocchio, full, reduced) side by side: at consistent states and over runs"),
    "check-gains": ("cooppin.cli.check_gains", "add_check_gains_arguments", "check_gains_command",
                    "the paper's stability conditions (Lemma 1, Theorems 1-2) for a scenario's gains"),
    "reproduce": ("cooppin.cli.paper", "add_reproduce_arguments", "reproduce_command",
                  "the paper's Section 5: both cases, three controllers, Tables 1-2 and Figs. 4-19"),
    "plot": ("cooppin.cli.records", "add_plot_arguments", "plot_command", "figures of run records"),
    "check-record": ("cooppin.cli.records", "add_check_record_arguments", "check_record_command",
                     "re-derive eqs. (1), (9), the closure, the force split and the metrics of a run record"),
    "compare": ("cooppin.cli.records", "add_compare_arguments", "compare_command",
                "run records side by side: metrics, controller, gains, plant, integrator, what differs"),
    "sweep": ("cooppin.cli.study", "add_sweep_arguments", "sweep_command",
              "a study: many runs over varied parameters, on local processes or a dask cluster"),
    "sweep-report": ("cooppin.cli.study", "add_sweep_report_arguments", "sweep_report_command",
                     "tables and figures of a study's results"),
    "study": ("cooppin.cli.study", "add_study_arguments", "study_command",
              "a named study on the sweep machinery: rate (the metrics against the control rate)"),
    "bench": ("cooppin.cli.bench", "add_bench_arguments", "bench_command",
              "speed: medians of interleaved runs, beside the Pinocchio floor"),
    "benchmark": ("cooppin.cli.benchmark", "add_benchmark_arguments", "benchmark_command",
                  "controllers ranked on a suite of scenarios and conditions: a leaderboard and figures"),
}


def _command(name: str) -> tuple[Callable[[ArgumentParser], None], Callable[[argparse.Namespace], int], str]:
    module, add, call, help_text = COMMANDS[name]
    mod = importlib.import_module(module)
    return getattr(mod, add), getattr(mod, call), help_text


def build_parser(selected: str | None = None) -> ArgumentParser:
    """The ``cooppin`` parser with every subcommand; only ``selected``'s options are loaded.

    Loading them imports one command's module, not every command's: start-up stays short.
    """
    parser = ArgumentParser(prog="cooppin", description="Cooperative manipulation on Pinocchio: several arms "
                                                        "rigidly carrying one payload.")
    parser.add_argument("--version", action="version", version=f"cooppin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=ArgumentParser)
    for name, (_, _, _, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text[0].upper() + help_text[1:] + ".")
        if name == selected:
            add, call, _ = _command(name)
            add(p)
            p.set_defaults(func=call)
    return parser


def command_parser(name: str, prog: str) -> ArgumentParser:
    """A stand-alone parser for one command (what ``scripts/<name>.py`` uses)."""
    add, call, help_text = _command(name)
    p = ArgumentParser(prog=prog, description=help_text[0].upper() + help_text[1:] + ".")
    add(p)
    p.set_defaults(func=call)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: ``cooppin <command> [options]``."""
    def dispatch(args: Sequence[str] | None) -> int:
        args = list(sys.argv[1:] if args is None else args)
        selected = next((a for a in args if not a.startswith("-")), None)
        return _dispatch(build_parser(selected if selected in COMMANDS else None), args)

    return run(dispatch, argv)


def script_main(name: str, prog: str, argv: Sequence[str] | None = None) -> int:
    """Entry point of ``scripts/<prog>``: the command ``name`` under the script's own name."""
    return run(lambda a: _dispatch(command_parser(name, prog), a), argv)


def _dispatch(parser: ArgumentParser, argv: Sequence[str] | None) -> int:
    args = parser.parse_args(argv)
    code: int = args.func(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
