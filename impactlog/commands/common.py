"""Options shared by the sub-commands (declared without importing the library: ``--help`` stays fast)."""

from __future__ import annotations

import argparse


def add_input_options(p: argparse.ArgumentParser) -> None:
    """``--robot`` and ``--lenient``, shared by every command that reads logs."""
    p.add_argument(
        "--robot",
        metavar="MODEL",
        default=None,
        help="robot model (URDF, VRML or a shipped name) naming the joints; default: the shipped humanoid",
    )
    p.add_argument(
        "--lenient", action="store_true", help="skip damaged rows or records (counted and reported) instead of failing"
    )
    add_robot_options(p)


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """``--robot-mapping --strict --allow-outside-paths``: how every robot model of the command is loaded
    (``cli.main`` runs the command inside ``impactlog.robot.robot_options`` with them)."""
    p.add_argument(
        "--robot-mapping",
        metavar="FILE",
        default=None,
        help="robot mapping TOML (sensors, soles, tools, joint names; default: <model>.toml beside the URDF)",
    )
    if "--strict" not in p._option_string_actions:  # catalog build's --strict (exit 1 on a failed source) covers it
        p.add_argument(
            "--strict", action="store_true", help="a robot visual that cannot be resolved or read is an error"
        )
    p.add_argument(
        "--allow-outside-paths",
        action="store_true",
        help="let the robot model's meshes, VRML Inlines and EXTERNPROTOs lie outside its folder and package "
        "roots (refused by default)",
    )


def add_clock_option(p: argparse.ArgumentParser) -> None:
    """``--clock auto|header|log``: the clock of an MCAP input (``impactlog.parsers._mcap_clock``)."""
    p.add_argument(
        "--clock",
        choices=("auto", "header", "log"),
        default=None,
        help="MCAP: the time of every channel: header stamps or the recorder's log time (default auto: "
        "header stamps when every channel has them on one clock, else log time; the choice is a note)",
    )


def add_rerun_args(p: argparse.ArgumentParser) -> None:
    """Rerun's standard flags (``--headless --connect --serve --url --save --stdout``) without importing Rerun.

    The same options as ``rerun.script_add_args`` (tests/test_cli.py compares them), so that
    ``rr.script_setup`` and ``commands.view.open_sink`` read the parsed arguments; declared here because
    importing Rerun takes ~0.7 s and ``impactlog <command> --help`` should not wait for it.
    """
    p.add_argument("--headless", action="store_true", help="Don't show GUI")
    p.add_argument("--connect", dest="connect", action="store_true", help="Connect to an external viewer")
    p.add_argument(
        "--serve",
        dest="serve",
        action="store_true",
        help="Host a GRPC & web server and open a web viewer connecting to it.",
    )
    p.add_argument("--url", type=str, default=None, help="Connect to this Rerun URL")
    p.add_argument("--save", type=str, default=None, help="Save data to a .rrd file at this path")
    p.add_argument(
        "--stdout",
        dest="stdout",
        action="store_true",
        help="Log data to standard output, to be piped into a Rerun Viewer",
    )


def add_viewer_address_args(p: argparse.ArgumentParser) -> None:
    """``--bind --grpc-port --web-port``: where a spawned or served viewer listens (``impactlog.viewer``)."""
    from impactlog import viewer  # the standard library only

    p.add_argument(
        "--bind",
        metavar="ADDR",
        default=viewer.BIND,
        help=f"address the spawned viewer and --serve listen on (default {viewer.BIND}: this machine only; "
        "0.0.0.0 or :: for every interface)",
    )
    for flag, port, what in (
        ("--grpc-port", viewer.GRPC_PORT, "gRPC port of the spawned viewer or of --serve"),
        ("--web-port", viewer.WEB_PORT, "--serve: port of the web viewer"),
    ):
        p.add_argument(flag, type=int, default=port, metavar="PORT", help=f"{what} (default {port})")
