"""``rotor-sim up``: the simulator and diagnostics nodes (and a recorder, a Foxglove bridge)
live until Ctrl-C, under :class:`rotor_sim.supervisor.Supervisor` (a launch file's stand-in).

The recorder and the bridge start first and the simulator last; the simulator publishes its
first table only once the diagnostics node (and the recorder) subscribe to its data topics,
so both see the run from its first sample.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rotor_sim.supervisor import Child


#: Topics outside the sensor namespace that a recording of the demo set keeps.
GLOBAL_TOPICS = ("/diagnostics", "/clock")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rotor-sim up``."""
    parser.add_argument("--scenario", default=None,
                        help="scenario name in config/scenarios/ or a YAML path "
                             "(default: the params file's, healthy)")
    parser.add_argument("--record", metavar="DIR", default=None,
                        help="also record the run into this bag directory")
    parser.add_argument("--bridge", action="store_true",
                        help="also start the Foxglove WebSocket bridge (ws://127.0.0.1:8765)")
    parser.add_argument("--stop-timeout", type=float, default=10.0, metavar="S",
                        help="grace after SIGINT before SIGTERM, and again before SIGKILL, s "
                        "(default 10)")


def record_regex(namespace: str) -> str:
    """Regular expression of the topics to record: the sensor namespace and the global ones."""
    inside = f"/{namespace.strip('/')}/.*" if namespace.strip("/") else "/.*"
    return "|".join((inside, *GLOBAL_TOPICS))


def sensor_namespace() -> str:
    """The namespace ``config/simulator.yaml`` gives the sensor's topics."""
    from rotor_sim.model.config import node_params
    from rotor_sim.nodes import SIMULATOR_NODE
    from rotor_sim.paths import config_dir

    return node_params(config_dir() / "simulator.yaml", SIMULATOR_NODE)[0]


def children(scenario: str | None, record: str | None, bridge: bool) -> list[Child]:
    """The :class:`~rotor_sim.supervisor.Child` list of ``rotor-sim up``."""
    from rotor_sim.supervisor import Child

    started = [Child("diagnostics", ["diagnostics"])]
    if record is not None:
        started.append(Child("recorder", ["record", "-o", record, "-e",
                                          record_regex(sensor_namespace())],
                             ready=r"^Recording to "))
    if bridge:
        started.append(Child("bridge", ["bridge"]))
    subscribers = 1 + (record is not None)  # diagnostics, recorder
    started.append(Child("simulator", ["simulator", "--wait-for-subscribers", str(subscribers)]
                         + (["--scenario", scenario] if scenario else [])))
    return started


def run(args: argparse.Namespace) -> int:
    """Run until Ctrl-C / SIGTERM; 1 if a node died on its own or could not start, 2 for a
    scenario the simulator would refuse (checked before any node starts)."""
    from rotor_sim.commands.common import check_scenario
    from rotor_sim.supervisor import Supervisor, SupervisorError

    if args.scenario is not None:
        try:
            check_scenario(args.scenario)
        except Exception as error:  # ConfigError, SimulationError: one line, no traceback
            print(f"rotor-sim up: --scenario {args.scenario}: {error}", file=sys.stderr)
            return 2

    try:
        with Supervisor(children(args.scenario, args.record, args.bridge),
                        stop_timeout_s=args.stop_timeout) as supervisor:
            print("rotor-sim up: " + ", ".join(supervisor.processes)
                  + " running; Ctrl-C stops them", flush=True)
            failed = supervisor.wait()
            codes = supervisor.stop()
    except SupervisorError as error:
        print(f"rotor-sim up: {error}", file=sys.stderr)
        return 1
    for name, code in failed.items():
        print(f"rotor-sim up: {name} exited on its own with code {code}; stopped the others",
              file=sys.stderr)
    print("rotor-sim up: stopped (" + ", ".join(f"{n} {c}" for n, c in codes.items()) + ")")
    return 1 if failed else 0
