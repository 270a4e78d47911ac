"""Simulator node: steps the engine and publishes the axle box's sensors (DESIGN.md §3).

Topics (relative names, so the node's namespace names the sensor):

- ``accel`` (``sensor_msgs/PointCloud2``): sample tables of ``samples_per_msg`` samples
  (:mod:`rotor_sim.nodes.sample_table`); stamps are gapless: each table starts N/fs after the
  previous one. A block is published once its last sample's time has passed (as a DAQ would).
- ``accel/info`` (``diagnostic_msgs/DiagnosticStatus``, latched): rate, channels, units,
  batch size, sensor location, and the bearing and gear geometry a diagnostics node needs.
- ``joint_states`` (``sensor_msgs/JointState``): pinion and axle angle (rad), speed (rad/s)
  and nominal torque (N·m) at each table's first sample.
- ``once_per_rev`` (``sensor_msgs/TimeReference``): one per axle revolution.
- ``ground_truth/faults`` (``diagnostic_msgs/DiagnosticArray``, latched, re-sent on change):
  one status per component of ``kinematics.COMPONENTS``, ERROR where a fault is injected.
- ``/diagnostics``: the node's own health (achieved real-time factor, lag, late blocks).
- ``/clock`` (``rosgraph_msgs/Clock``) when not running in real time.

Pacing: ``real_time: true`` follows the node's clock (wall clock, or ``/clock`` with
``use_sim_time``); ``real_time: false`` runs ``max_speedup`` times faster than the wall clock
(0: as fast as possible) and publishes ``/clock``, stamps counting from 0. The node never
drops or skips a block: when the engine cannot keep up it publishes late, counts the late
blocks and reports the lag (WARN, ERROR beyond ``max_lag_s``).

Parameters changed while running (validated; a rejected change leaves the run as it was):
``speed_kmh``, ``speed_profile`` and the fault severities ``faults.<fault>.<size>``;
any other, ``use_sim_time`` included (the pace clock is chosen at start), is refused.
"""

from __future__ import annotations

import array
import dataclasses
import itertools
import json
import math
import time
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, PointCloud2, TimeReference

from rotor_sim.model.channels import LOAD_CHANNEL
from rotor_sim.model.config import (
    ConfigError,
    allowed_range,
    build,
    load_transmission,
)
from rotor_sim.model.faults import check_range
from rotor_sim.model.kinematics import COMPONENTS
from rotor_sim.model.scenario import (
    CrackFault,
    FlatFault,
    Operation,
    PolygonFault,
    RaceFault,
    RollerFault,
    Scenario,
    WearFault,
    load_scenario,
)
from rotor_sim.model.simulation import Block, Simulation
from rotor_sim.nodes import SIMULATOR_NODE, sample_table
from rotor_sim.nodes.parameters import declared_value
from rotor_sim.nodes.qos import CLOCK_QOS, DATA_QOS, LATCHED_QOS
from rotor_sim.paths import default_config, resolve_scenario

#: Fault severity parameters: name -> (scenario field, fault class, size attribute).
SEVERITIES: dict[str, tuple[str, type, str]] = {
    "faults.outer_race.width": ("outer_race", RaceFault, "width"),
    "faults.inner_race.width": ("inner_race", RaceFault, "width"),
    "faults.rolling_element.width": ("rolling_element", RollerFault, "width"),
    "faults.root_crack.length": ("root_crack", CrackFault, "length"),
    "faults.tooth_wear.length": ("tooth_wear", WearFault, "length"),
    "faults.wheel_polygon.amplitude": ("wheel_polygon", PolygonFault, "amplitudes"),
    "faults.wheel_flat.length": ("wheel_flat", FlatFault, "length"),
}
#: Settings a new fault takes when the scenario has none (the seed paper's sizes).
NEW_FAULT_DEFAULTS: dict[str, dict] = {
    "tooth_wear": {"width": 0.5e-3},
    "wheel_polygon": {"orders": [2]},
}
PROFILE_HOLD_S = 1e6  # s, the largest profile time a scenario allows
_MAX_BLOCKS_PER_TICK = 8  # catch-up burst; keeps parameter services answered meanwhile


def with_severity(scenario: Scenario, sim: Simulation, parameter: str, value: float) -> Scenario:
    """``scenario`` with one fault's size set (0 removes the fault), validated like a file.

    A fault the scenario does not have is added on the sensor's bearing, the gear mesh or the
    first wheel, with the scenario file defaults for its other settings.

    Raises:
        ConfigError: unknown parameter or a size out of range (naming key and range).
    """
    if parameter not in SEVERITIES:
        raise ConfigError(f"{parameter}: not a fault severity (known: {', '.join(SEVERITIES)})")
    key, cls, attribute = SEVERITIES[parameter]
    if value == 0.0:
        return dataclasses.replace(scenario, faults=dataclasses.replace(scenario.faults,
                                                                        **{key: None}))
    current = getattr(scenario.faults, key)
    raw = dataclasses.asdict(current) if current is not None else {
        **_location(cls, sim), **NEW_FAULT_DEFAULTS.get(key, {})}
    if attribute == "amplitudes":
        orders = raw["orders"]
        old = raw.get("amplitudes") or [1.0] * len(orders)
        peak = max(abs(a) for a in old) or 1.0
        raw["amplitudes"] = [value * a / peak for a in old]
    else:
        raw[attribute] = value
    fault = build(cls, raw, f"faults.{key}")
    return dataclasses.replace(scenario, faults=dataclasses.replace(scenario.faults,
                                                                    **{key: fault}))


def _location(cls: type, sim: Simulation) -> dict:
    if cls in (RaceFault, RollerFault):
        return {"bearing": sim.sensor_bearing}
    if cls in (CrackFault, WearFault):
        return {"mesh": sim.mesh_name}
    return {"wheel": next(iter(sim.transmission.wheels))}


#: Train speeds a scenario may run at, km/h (``Operation.speed_kmh``'s range).
SPEED_RANGE_KMH = allowed_range(Operation, "speed_kmh")

#: Random seeds a scenario may have (``Scenario.seed``'s range).
SEED_RANGE = allowed_range(Scenario, "seed")


def checked_setting(name: str, value: object) -> float:
    """``speed_kmh`` (km/h) or a fault size parameter (m) as float: -1 for the scenario's, 0
    for no fault, else in the range a scenario file allows.

    Checked here, not by the scenario: its refusal would name its own key
    (``faults.wheel_polygon.amplitudes[0]`` for ``faults.wheel_polygon.amplitude``).

    Raises:
        ConfigError: not a finite number, or out of range, naming the whole range.
    """
    fault = name in SEVERITIES
    unit = "m" if fault else "km/h"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise ConfigError(f"{name} = {value!r}: expected a finite number in {unit} "
                          "(-1 = the scenario's)")
    if value == -1 or (fault and value == 0):
        return float(value)
    low, high = allowed_range(*SEVERITIES[name][1:]) if fault else SPEED_RANGE_KMH
    return check_range(name, value, low, high, unit, why=(
        "or 0 for no fault, -1 for the scenario's" if fault else "or -1 for the scenario's"))


def checked_profile(value: object) -> list[float] | None:
    """The ``speed_profile`` parameter as floats (None when not set or empty).

    Raises:
        ConfigError: not a list of finite numbers.
    """
    if value is None:
        return None
    if not isinstance(value, (list, tuple, array.array)) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
            for v in value):
        raise ConfigError(f"speed_profile = {value!r}: expected [t_s, speed_kmh, ...] of "
                          "finite numbers")
    return [float(v) for v in value] or None


def with_speed(scenario: Scenario, speed_kmh: float, profile: list[float] | None,
               now_s: float) -> Scenario:
    """``scenario`` at a constant speed, or following ``profile`` from ``now_s`` on.

    Args:
        speed_kmh: constant train speed, km/h (used without a profile).
        profile: flat pairs ``[t, v, t, v, ...]``: seconds from ``now_s`` and km/h; None or
            empty for a constant speed.
        now_s: simulation time the profile's 0 is at, s.

    Raises:
        ConfigError: out of range, odd length, or times not increasing.
    """
    raw = {k: v for k, v in dataclasses.asdict(scenario.operation).items()
           if k not in ("profile_times", "profile_speeds_kmh", "profile_speeds_rpm")}
    raw["speed_kmh"], raw["speed_rpm"] = speed_kmh, 0.0  # the speed given replaces an rpm one
    low, high = SPEED_RANGE_KMH
    if not profile:
        check_range("speed_kmh", speed_kmh, low, high, "km/h")
    else:
        for speed in profile[1::2]:
            check_range("speed_profile speeds", speed, low, high, "km/h")
        if len(profile) % 2 or len(profile) < 4:
            raise ConfigError(f"speed_profile has {len(profile)} values: expected pairs "
                              "[t_s, speed_kmh, ...], at least two")
        offsets = list(profile[::2])
        if offsets[0] < 0 or any(b <= a for a, b in itertools.pairwise(offsets)):
            raise ConfigError(f"speed_profile times {offsets} s: expected increasing, from 0 "
                              "s (the moment it is set) on")
        times, speeds = [now_s + t for t in offsets], list(profile[1::2])
        if times[-1] < PROFILE_HOLD_S:
            # Operation.speed_at fails past the last point (zip strict over n and n - 1
            # pairs) instead of holding the last speed: hold it explicitly.
            times, speeds = [*times, PROFILE_HOLD_S], [*speeds, speeds[-1]]
        raw["profile_times"] = times
        raw["profile_speeds_kmh"] = speeds
    return dataclasses.replace(scenario, operation=build(Operation, raw, "operation"))


def truth_statuses(truth: dict, hardware_id: str) -> list[DiagnosticStatus]:
    """Ground truth as one status per component: ERROR where a fault is injected."""
    f = truth["frequencies"]
    nominal = {"gear": f["mesh_hz"], "bearing_outer_race": f["bpfo_hz"],
               "bearing_inner_race": f["bpfi_hz"], "bearing_rolling_element": 2 * f["bsf_hz"],
               "bearing_cage": f["ftf_hz"], "wheel_polygon": f["axle_hz"]}
    statuses = []
    for component in COMPONENTS:
        faults = [x for x in truth["faults"] if x["component"] == component]
        values = [KeyValue(key="characteristic_hz", value=f"{nominal[component]:.4f}"),
                  KeyValue(key="axle_hz", value=f"{f['axle_hz']:.4f}")]
        for i, fault in enumerate(faults):
            prefix = f"fault{i}." if len(faults) > 1 else ""
            values += [KeyValue(key=prefix + k, value=_text(v)) for k, v in fault.items()
                       if k != "component"]
        statuses.append(DiagnosticStatus(
            level=DiagnosticStatus.ERROR if faults else DiagnosticStatus.OK,
            name=component, hardware_id=hardware_id,
            message=("injected: " + ", ".join(x.get("kind", component) for x in faults))
            if faults else "no fault injected",
            values=values))
    return statuses


def _text(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return ",".join(_text(v) for v in value)
    return str(value)


class SimulatorNode(Node):
    """Runs one :class:`Simulation` and publishes its sensors; see the module docstring.

    Args:
        node_name: the node's name.
        namespace: the sensor's namespace (topics are relative to it).
        **kwargs: passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).

    Raises:
        ConfigError: a bad transmission, scenario or parameter at start.
    """

    def __init__(self, node_name: str = SIMULATOR_NODE, namespace: str = "",
                 **kwargs: Any) -> None:
        # Undeclared names reach _on_parameters, which names them and the changeable ones
        # (rclpy's own refusal lists nothing).
        super().__init__(node_name, namespace=namespace,
                         **{"allow_undeclared_parameters": True, **kwargs})
        self._start_only: set[str] = set()  # read when the node starts: refused after
        p = self._declare_parameters()
        transmission = load_transmission(p["config"] or default_config())
        scenario = load_scenario(resolve_scenario(p["scenario"]), transmission)
        if p["seed"] != -1:
            low, high = SEED_RANGE
            if not low <= p["seed"] <= high:
                raise ConfigError(f"seed = {p['seed']}: allowed {low} to {high}, or -1 for the "
                                  "scenario's")
            scenario = dataclasses.replace(scenario, seed=p["seed"])
        self.file_scenario = scenario  # what -1 (the scenario's) restores
        self.sim = Simulation(transmission, scenario)
        changed = self._start_scenario(p)
        if changed != scenario:
            self.sim.reconfigure(changed)
        self.fs_hz = self.sim.fs_out
        self.samples_per_msg = int(p["samples_per_msg"])
        if not 1 <= self.samples_per_msg <= 1_000_000:
            raise ConfigError(f"samples_per_msg = {self.samples_per_msg}: allowed 1 to 1000000")
        self.block_s = self.samples_per_msg / self.fs_hz
        self.real_time = bool(p["real_time"])
        self.speedup = 1.0 if self.real_time else float(p["max_speedup"])
        if not (math.isfinite(self.speedup) and self.speedup >= 0):
            raise ConfigError(f"max_speedup = {self.speedup}: allowed 0 (unlimited) or more")
        self.duration_s = float(p["duration_s"])
        if not (math.isfinite(self.duration_s) and self.duration_s >= 0):
            raise ConfigError(f"duration_s = {self.duration_s} s: allowed 0 (run until "
                              f"stopped) or more")
        self.max_lag_s = check_range("max_lag_s", p["max_lag_s"], 0.0, 3600.0, "s",
                                     low_open=True)
        check_range("status_period_s", p["status_period_s"], 0.01, 3600.0, "s")
        self.wait_for_subscribers = int(p["wait_for_subscribers"])
        self.wait_timeout_s = float(p["wait_timeout_s"])
        if not (0 <= self.wait_for_subscribers <= 100 and 0 <= self.wait_timeout_s <= 3600):
            raise ConfigError(f"wait_for_subscribers = {self.wait_for_subscribers}, wait_timeout_s"
                              f" = {self.wait_timeout_s}: allowed 0 to 100 and 0 to 3600 s")
        self.frame_id = p["frame_id"] or self.sim.scenario.sensor.frame_id

        self._accel = self.create_publisher(PointCloud2, "accel", DATA_QOS)
        self._info = self.create_publisher(DiagnosticStatus, "accel/info", LATCHED_QOS)
        self._joints = self.create_publisher(JointState, "joint_states", DATA_QOS)
        self._pulses = self.create_publisher(TimeReference, "once_per_rev", DATA_QOS)
        self._truth = self.create_publisher(DiagnosticArray, "ground_truth/faults", LATCHED_QOS)
        self._health = self.create_publisher(DiagnosticArray, "/diagnostics", DATA_QOS)
        self._clock_pub = None if self.real_time else self.create_publisher(ClockMsg, "/clock",
                                                                       CLOCK_QOS)
        self._published_clock: Time | None = None  # the last /clock sent
        self._settle(float(p["settle_s"]))
        self.first_t0_s = self._next_t0_s
        self.blocks = 0
        self.late_blocks = 0
        #: Blocks missing between consecutive published tables (a gap in the engine's
        #: sample times; 0 expected, the node publishes every block).
        self.dropped_blocks = 0
        self.lag_s = 0.0
        self.error: str | None = None
        self._engine_s = 0.0
        self._last_truth_key: str | None = None
        self._info.publish(self.info_status())
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._pace_clock = self.get_clock() if self.real_time else steady
        self._start_pace_s: float | None = None  # set by the first tick, when spinning starts
        self._waiting_since = time.monotonic()
        self._stamp_origin_s = 0.0
        self._window = (time.monotonic(), 0)  # wall time and blocks at the last status
        period = self.block_s / 2 if self.real_time else (
            self.block_s / self.speedup / 2 if self.speedup > 0 else 0.0)
        self._timer = self.create_timer(period, self._tick,
                                        clock=None if self.real_time else steady)
        self.create_timer(float(p["status_period_s"]), self.publish_health, clock=steady)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(
            f"{self.sim.scenario.name}: {self.fs_hz:g} Hz, {self.samples_per_msg} samples/msg, "
            + (("paced to /clock (use_sim_time)" if self.get_parameter("use_sim_time").value
                else "real time") if self.real_time else
               f"{'unlimited' if self.speedup == 0 else f'{self.speedup:g}x'} with /clock"))

    # -- parameters -----------------------------------------------------------------------

    def _declare_parameters(self) -> dict:
        def declare(name: str, default: Any, doc: str, changeable: bool = False) -> Any:
            # A number takes an integer too (``ros2 param set ... 120``, ``-p settle_s:=2``),
            # checked by _on_parameters or, for a float read at start, by declared_value, which
            # name the key; rclpy's type error would refuse it.
            self.declare_parameter(name, default, ParameterDescriptor(
                description=doc, dynamic_typing=changeable or isinstance(default, float)))
            if changeable:
                return self.get_parameter(name).value
            self._start_only.add(name)
            return declared_value(self, name, default)

        values = {
            "config": declare("config", "", "transmission params YAML ('' = the seed's)"),
            "scenario": declare("scenario", "healthy", "scenario name or YAML path"),
            "seed": declare("seed", -1, "random seed (-1 = the scenario's)"),
            "speed_kmh": declare("speed_kmh", -1.0, "train speed, km/h (-1 = scenario's)",
                                 changeable=True),
            "samples_per_msg": declare("samples_per_msg", 1024, "samples per accel message"),
            "real_time": declare("real_time", True, "pace to the node's clock"),
            "max_speedup": declare("max_speedup", 0.0,
                                   "without real_time: x wall clock (0 = unlimited)"),
            "settle_s": declare("settle_s", 1.0, "start-up transient simulated unpublished, s"),
            "duration_s": declare("duration_s", 0.0,
                                  "stop after this simulated time (0 = never), s"),
            "frame_id": declare("frame_id", "", "sensor frame ('' = scenario's)"),
            "status_period_s": declare("status_period_s", 1.0, "health report period, s"),
            "max_lag_s": declare("max_lag_s", 0.5, "lag behind the clock reported as ERROR, s"),
            "wait_for_subscribers": declare(
                "wait_for_subscribers", 0,
                "start publishing once accel, joint_states and once_per_rev each have this "
                "many subscribers (e.g. a recorder and the diagnostics: 2)"),
            "wait_timeout_s": declare("wait_timeout_s", 30.0,
                                      "start anyway after this long without them, s"),
        }
        values["speed_profile"] = checked_profile(declare(
            "speed_profile", None, "[t_s, speed_kmh, ...] from the moment it is set; "
            "overrides speed_kmh (whichever of the two was set last is followed; the other "
            "reads back as it was set)", changeable=True))
        for name in SEVERITIES:
            values[name] = declare(name, -1.0, "fault size, m (0 = none, -1 = scenario's)",
                                   changeable=True)
        return values

    def _start_scenario(self, p: dict) -> Scenario:
        """The scenario with the start-up overrides of speed, profile and fault sizes."""
        scenario = self.sim.scenario
        speed = checked_setting("speed_kmh", p["speed_kmh"])
        if speed >= 0 or p["speed_profile"]:
            speed = speed if speed >= 0 else scenario.operation.speed_kmh
            scenario = with_speed(scenario, speed, p["speed_profile"], 0.0)
        for name in SEVERITIES:
            if checked_setting(name, p[name]) >= 0:
                scenario = with_severity(scenario, self.sim, name, float(p[name]))
        return scenario

    def _on_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        scenario = self.sim.scenario
        try:
            for parameter in parameters:
                name, value = parameter.name, parameter.value
                if not self.has_parameter(name):
                    raise ConfigError(f"{name}: no such parameter (changeable while running: "
                                      f"speed_kmh, speed_profile, {', '.join(SEVERITIES)})")
                if name == "use_sim_time":  # the pace clock is chosen when the node starts
                    raise ConfigError("use_sim_time: set at start only (restart the node with "
                                      "-p use_sim_time:=true to follow an external /clock, or "
                                      "--fast to run on a /clock of its own)")
                if name in self._start_only:
                    raise ConfigError(f"{name}: set at start only (restart the node)")
                if parameter.type_ == Parameter.Type.NOT_SET:  # ros2 param delete
                    raise ConfigError(f"{name}: cannot be deleted (" + (
                        "speed_kmh -1 for the scenario's speed" if name == "speed_profile"
                        else "-1 for the scenario's") + ")")
                if name in SEVERITIES:
                    if checked_setting(name, value) >= 0:
                        scenario = with_severity(scenario, self.sim, name, float(value))
                    else:  # -1: the scenario file's fault again (or none)
                        key = SEVERITIES[name][0]
                        scenario = dataclasses.replace(scenario, faults=dataclasses.replace(
                            scenario.faults, **{key: getattr(self.file_scenario.faults, key)}))
                elif name == "speed_kmh":
                    if checked_setting(name, value) >= 0:
                        scenario = with_speed(scenario, float(value), None, self.sim.time)
                    else:  # -1: the scenario file's speed (or profile, on the run's clock)
                        scenario = dataclasses.replace(
                            scenario, operation=self.file_scenario.operation)
                elif name == "speed_profile":
                    speed = self.get_parameter("speed_kmh").value
                    scenario = with_speed(scenario, speed if speed >= 0 else
                                          scenario.operation.speed_kmh, checked_profile(value),
                                          self.sim.time)
            if scenario != self.sim.scenario:
                self.sim.reconfigure(scenario)
        except ConfigError as error:
            self.get_logger().warning(f"parameter change rejected: {error}")
            return SetParametersResult(successful=False, reason=str(error))
        self.get_logger().info("applied: " + ", ".join(f"{p.name} = {p.value}"
                                                      for p in parameters))
        return SetParametersResult(successful=True)

    # -- running --------------------------------------------------------------------------

    def _settle(self, settle_s: float) -> None:
        """Simulate the start-up transient (statics to dynamic equilibrium) unpublished."""
        if not (math.isfinite(settle_s) and 0 <= settle_s <= 60):
            raise ConfigError(f"settle_s = {settle_s}: allowed 0 to 60 s")
        done = 0
        total = round(settle_s * self.fs_hz)
        while done < total:
            n = min(self.samples_per_msg, total - done)
            self.sim.step(n)
            done += n
        self._next_t0_s = done / self.fs_hz

    def _pace_now(self) -> float:
        return self._pace_clock.now().nanoseconds * 1e-9

    def _subscribers_ready(self) -> bool:
        """True once every data topic has ``wait_for_subscribers`` subscribers, or the wait
        timed out (then with a warning): nothing published is missed by them."""
        if self.wait_for_subscribers == 0:
            return True
        counts = {p.topic_name: p.get_subscription_count()
                  for p in (self._accel, self._joints, self._pulses)}
        if min(counts.values()) >= self.wait_for_subscribers:
            self.wait_for_subscribers = 0
            return True
        if time.monotonic() - self._waiting_since > self.wait_timeout_s:
            self.get_logger().warning(f"starting without {self.wait_for_subscribers} "
                                      f"subscribers after {self.wait_timeout_s:g} s: {counts}")
            self.wait_for_subscribers = 0
            return True
        return False

    def _tick(self) -> None:
        if self.error is not None or self.finished or not self._subscribers_ready():
            return
        if self._start_pace_s is None:
            self._start_pace_s = self._pace_now()
            if self.real_time:
                self._stamp_origin_s = self._start_pace_s - self.first_t0_s
        for _ in range(_MAX_BLOCKS_PER_TICK):
            if self.finished:
                return
            published_s = self.blocks * self.block_s
            elapsed = self._pace_now() - self._start_pace_s
            if self.speedup > 0:
                due_s = (published_s + self.block_s) / self.speedup
                if elapsed < due_s:
                    return
                self.lag_s = elapsed - due_s
                if self.lag_s > self.block_s / self.speedup:
                    self.late_blocks += 1
            self._publish_block()
            if self.speedup == 0:
                return  # one block per tick: the executor still serves parameters

    def flush(self, timeout_s: float = 5.0) -> list[str]:
        """Wait until every matched reliable subscriber has acknowledged what was published
        (a run that ends by itself must not take its last tables with it), ``timeout_s``
        (s) in all; returns the topics still unacknowledged then."""
        deadline = time.monotonic() + timeout_s
        publishers = [self._accel, self._info, self._joints, self._pulses, self._truth,
                      self._health, *([self._clock_pub] if self._clock_pub else [])]
        pending = []
        for p in publishers:
            left = max(deadline - time.monotonic(), 0.0)
            if not p.wait_for_all_acked(Duration(seconds=left)):
                pending.append(p.topic_name)
        return pending

    @property
    def finished(self) -> bool:
        """True once ``duration_s`` of simulated time has been published."""
        return 0 < self.duration_s <= self.blocks * self.block_s + 1e-12

    def _publish_block(self) -> None:
        start = time.perf_counter()
        try:
            block = self.sim.step(self.samples_per_msg)
        except Exception as error:  # SimulationError, or a bug: stop and say so, do not die
            self.error = f"{type(error).__name__}: {error}"
            self.get_logger().error(f"simulation stopped: {self.error}")
            self.publish_health()
            return
        self._engine_s += time.perf_counter() - start
        expected_t0 = self.first_t0_s + (self.blocks + self.dropped_blocks) * self.block_s
        self.dropped_blocks += max(round((block.t0 - expected_t0) / self.block_s), 0)
        origin = self._stamp_origin_s
        stamp = sample_table.seconds_to_stamp(origin + block.t0)
        if self._clock_pub is not None:  # first: a block is out once its last sample's
            # time has passed, as from a DAQ (after it, a recorder on /clock logged the
            # tables at their first sample's time and the pulses up to 40 ms early)
            end = block.t0 + self.samples_per_msg / self.fs_hz
            self._published_clock = sample_table.seconds_to_stamp(origin + end)
            self._clock_pub.publish(ClockMsg(clock=self._published_clock))
        self._accel.publish(sample_table.pack(block.samples, origin + block.t0, self.frame_id))
        self._joints.publish(self.joint_state(block, stamp))
        for pulse in block.pulse_times:
            pulse_stamp = sample_table.seconds_to_stamp(origin + float(pulse))
            msg = TimeReference(time_ref=pulse_stamp, source="axle")
            msg.header.stamp = pulse_stamp
            msg.header.frame_id = self.frame_id
            self._pulses.publish(msg)
        self._publish_truth(block.truth, stamp)
        self.blocks += 1

    def joint_state(self, block: Block, stamp: Time) -> JointState:
        """Pinion and axle at the block's first sample: angle (rad), speed, nominal torque."""
        axle_rate = 2 * math.pi * float(block.axle_speed_hz[0])
        torque = self.sim.scenario.operation.traction_torque
        msg = JointState(name=["pinion", "axle"],
                         position=[float(np.mod(block.pinion_angle[0], 2 * math.pi)),
                                   float(np.mod(block.axle_angle[0], 2 * math.pi))],
                         velocity=[axle_rate / self.sim.axle_ratio, axle_rate],
                         effort=[torque, torque / self.sim.axle_ratio])
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame_id
        return msg

    def _publish_truth(self, truth: dict, stamp: Time) -> None:
        key = _truth_key(truth)
        if key == self._last_truth_key:
            return
        self._last_truth_key = key
        msg = DiagnosticArray(status=truth_statuses(truth, self.frame_id))
        msg.header.stamp = stamp
        self._truth.publish(msg)

    def info_status(self) -> DiagnosticStatus:
        """The latched ``accel/info``: what a consumer needs to read the tables."""
        sim = self.sim
        sensor = sim.scenario.sensor
        geometry = sim.bearing_geometry
        values = {
            "sample_rate_hz": f"{self.fs_hz:g}",
            "channels": ",".join(sample_table.CHANNELS),
            "units": ",".join(sample_table.UNITS),
            "samples_per_msg": str(self.samples_per_msg),
            "frame_id": self.frame_id,
            "sensor_housing": sensor.housing,
            "axes": "x along the track, y along the axle, z up",
            "load_channel": LOAD_CHANNEL,
            "filter_delay_s": f"{sim.delay_s:.6g}",
            "bearing": sim.sensor_bearing,
            "bearing.rollers": str(geometry.rollers),
            "bearing.roller_diameter": f"{geometry.roller_diameter:.6g}",
            "bearing.pitch_diameter": f"{geometry.pitch_diameter:.6g}",
            "bearing.contact_angle": f"{geometry.contact_angle:.6g}",
            "gear.pinion_teeth": str(sim.mesh.pinion.teeth),
            "gear.gear_teeth": str(sim.mesh.gear.teeth),
            "wheel_radius": f"{sim.wheel_radius:.6g}",
        }
        return DiagnosticStatus(level=DiagnosticStatus.OK, name="accel",
                                message="axle-box accelerometer and tachometer",
                                hardware_id=self.frame_id,
                                values=[KeyValue(key=k, value=v) for k, v in values.items()])

    def publish_health(self) -> None:
        """One status on ``/diagnostics``: achieved real-time factor, lag, late blocks."""
        now = time.monotonic()
        then, blocks_then = self._window
        self._window = (now, self.blocks)
        rtf = (self.blocks - blocks_then) * self.block_s / max(now - then, 1e-9)
        engine = self.blocks * self.block_s / self._engine_s if self._engine_s > 0 else 0.0
        level, message = DiagnosticStatus.OK, "running"
        if self.wait_for_subscribers and self._start_pace_s is None:
            message = f"waiting for {self.wait_for_subscribers} subscribers per data topic"
        if self.error is not None:
            level, message = DiagnosticStatus.ERROR, self.error
        elif self.finished:
            message = "finished"
        elif self.speedup > 0 and self.lag_s > self.max_lag_s:
            level, message = DiagnosticStatus.ERROR, f"{self.lag_s:.2f} s behind the clock"
        elif self.speedup > 0 and self.lag_s > self.block_s / self.speedup:
            level, message = DiagnosticStatus.WARN, f"{self.lag_s:.3f} s behind the clock"
        if level != DiagnosticStatus.OK:
            self.get_logger().warning(message, throttle_duration_sec=5.0)
        values = {
            "real_time_factor": f"{rtf:.3f}",
            "target_speedup": "unlimited" if self.speedup == 0 else f"{self.speedup:g}",
            "engine_real_time_factor": f"{engine:.2f}",
            "lag_s": f"{self.lag_s:.4f}",
            "late_blocks": str(self.late_blocks),
            "dropped_blocks": str(self.dropped_blocks),
            "blocks": str(self.blocks),
            "sim_time_s": f"{self._next_t0_s + self.blocks * self.block_s:.3f}",
            "scenario": self.sim.scenario.name,
        }
        msg = DiagnosticArray(status=[DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=message,
            hardware_id=self.frame_id,
            values=[KeyValue(key=k, value=v) for k, v in values.items()])])
        # On the /clock it publishes, if it does: /diagnostics keeps one time base.
        msg.header.stamp = self._published_clock or self.get_clock().now().to_msg()
        self._health.publish(msg)


def _truth_key(truth: dict) -> str:
    """Ground truth rounded so that float noise in the mean speed does not count as a change."""
    def rounded(value: object) -> object:
        if isinstance(value, float):
            return round(value, 2)
        if isinstance(value, dict):
            return {k: rounded(v) for k, v in value.items()}
        if isinstance(value, list):
            return [rounded(v) for v in value]
        return value

    return json.dumps(rounded(truth), sort_keys=True)
