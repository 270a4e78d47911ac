"""Argument and rclpy helpers shared by the subcommands."""

import argparse
import math
import re
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from rotor_sim.model.assembly import RotorModel, assemble
from rotor_sim.model.config import ConfigError, load_transmission
from rotor_sim.paths import default_config

if TYPE_CHECKING:  # rclpy is imported only by the commands that run nodes
    from rclpy.executors import Executor


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """``--config F``: the transmission description (default: config/transmission.yaml)."""
    parser.add_argument("--config", type=Path, default=None,
                        help="transmission params YAML (default: the seed paper's system)")


def load_model(args: argparse.Namespace) -> RotorModel:
    """Assemble the model named by ``--config``; a bad file ends the command with exit 2."""
    try:
        return assemble(load_transmission(args.config or default_config()))
    except ConfigError as error:
        fail(str(error))


def fail(message: str, code: int = 2) -> NoReturn:
    """Print ``rotor-sim: error: message`` to stderr and exit (no traceback)."""
    print(f"rotor-sim: error: {message}", file=sys.stderr)
    raise SystemExit(code)


#: Image files the plotting commands write (matplotlib's raster and vector formats).
IMAGE_SUFFIXES = (".png", ".pdf", ".svg")


def check_output(option: str, path: Path, suffixes: tuple[str, ...]) -> str | None:
    """Why ``path`` cannot be written as the output of ``option`` (its folder is missing or
    its suffix is not one of ``suffixes``), or None; checked before any work is done."""
    if path.suffix.lower() not in suffixes:
        return f"{option} {path}: the file must end in {' or '.join(suffixes)}"
    folder = path.resolve().parent
    if not folder.is_dir():
        return f"{option} {path}: no folder {folder}"
    return None


def number(low: float, high: float = math.inf, kind: type = float, unit: str = "",
           low_open: bool = False, meaning: str = "") -> Callable[[str], float]:
    """An argparse ``type``: a finite ``kind`` (float or int) in [low, high] ((low, high]
    with ``low_open``); argparse names the option in the error, this the range, the unit
    and what a special value means (``meaning``, e.g. "0 = no limit")."""
    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            value = None
        inside = value is not None and math.isfinite(value) and (
            low < value if low_open else low <= value) and value <= high
        if not inside:
            bound = f"{'more than' if low_open else 'at least'} {low:g}"
            within = bound if math.isinf(high) else \
                f"{'(' if low_open else '['}{low:g}, {high:g}]"
            kind_name = "a whole number" if kind is int else "a number"
            raise argparse.ArgumentTypeError(
                f"{text!r}: expected {kind_name} {within}{' ' + unit if unit else ''}"
                + (f" ({meaning})" if meaning else ""))
        return value
    return parse


def pattern(text: str) -> str:
    """An argparse ``type``: a regular expression, checked to compile."""
    try:
        re.compile(text)
    except re.error as error:
        raise argparse.ArgumentTypeError(f"{text!r} is not a regular expression: {error}") \
            from None
    return text


def rpm_to_rad(speed_rpm: float) -> float:
    """rev/min to rad/s."""
    return speed_rpm * 2 * math.pi / 60


@contextmanager
def ros_session(ros_args: list[str]) -> Iterator[tuple[object, list]]:
    """rclpy initialised with ``ros_args`` and SIGINT/SIGTERM caught; yields (executor, stop).

    ``stop`` becomes non-empty on a signal, so a command's spin loop ends and its node is
    destroyed cleanly; executor and rclpy are shut down on exit. rclpy is imported here,
    only by the commands that run nodes.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    stop: list = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    try:
        rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as error:  # rcl's parse errors: RCLError, UnknownROSArgsError (a list)
        unknown = "unknown " if type(error).__name__ == "UnknownROSArgsError" else ""
        fail(f"ROS arguments {' '.join(ros_args)}: {unknown}{' '.join(str(error).split())}")
    executor = SingleThreadedExecutor()
    try:
        yield executor, stop
    finally:
        executor.shutdown()
        rclpy.try_shutdown()


def spin_until_stopped(executor: "Executor", stop: list,
                       done: Callable[[], bool] = lambda: False) -> None:
    """Spin ``executor`` in 0.1 s slices until a signal filled ``stop`` (see
    :func:`ros_session`) or ``done()`` is true."""
    while not stop and not done():
        executor.spin_once(timeout_sec=0.1)


def check_scenario(fault: str) -> None:
    """Build the simulation the simulator node will build (its transmission, the scenario
    checked against it), so that a scenario it would refuse is refused before it starts.

    Raises:
        ConfigError: a missing or invalid scenario, or one the engine cannot run; one line.
        SimulationError: no static equilibrium under the scenario's loads.
    """
    from rotor_sim.model.config import load_transmission, read_params
    from rotor_sim.model.scenario import load_scenario
    from rotor_sim.model.simulation import Simulation
    from rotor_sim.paths import config_dir, default_config, resolve_scenario

    config = read_params(config_dir() / "simulator.yaml", "config") or default_config()
    transmission = load_transmission(config)
    Simulation(transmission, load_scenario(resolve_scenario(fault), transmission))
