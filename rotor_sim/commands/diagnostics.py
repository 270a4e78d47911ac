"""``rotor-sim diagnostics``: run the diagnostics node on a sensor's topics until stopped.

Parameters come from a ROS 2 params file (default ``config/diagnostics.yaml``).
"""

from __future__ import annotations

import argparse

from rotor_sim.commands.simulator import add_params_arguments, run_node
from rotor_sim.nodes import DIAGNOSTICS_NODE


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rotor-sim diagnostics``."""
    add_params_arguments(parser, "diagnostics.yaml")
    parser.add_argument("--shaft-hz", type=float, help="fixed axle speed, Hz")


def run(args: argparse.Namespace) -> int:
    """Run the diagnostics node; returns the exit code."""
    from rotor_sim.nodes.diagnostics import DiagnosticsNode

    return run_node(args, "diagnostics.yaml", DiagnosticsNode, DIAGNOSTICS_NODE,
                    {"shaft_hz": args.shaft_hz})
