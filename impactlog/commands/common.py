"""Helpers shared by the sub-commands: opening any input as a Trial."""

from __future__ import annotations

import argparse
from pathlib import Path

from impactlog.store import Trial, is_trial_dir


def open_input(path: str | Path, *, robot: str | None = None, lenient: bool = False) -> Trial:
    """A saved trial directory, or any log the parsers read (``impactlog.parsers.read``)."""
    if is_trial_dir(path):
        return Trial.load(path)
    import impactlog.parsers as parsers  # parsers know formats; the store does not

    return parsers.read(path, robot=robot, lenient=lenient)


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
