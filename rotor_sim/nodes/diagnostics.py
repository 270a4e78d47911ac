"""Diagnostics node: windows the ``accel`` stream and publishes verdicts on ``/diagnostics``.

Subscribes (relative names, in the sensor's namespace): ``accel`` (sample tables),
``accel/info`` (latched: sample rate, bearing and gear geometry), ``joint_states`` (axle speed)
and ``once_per_rev`` (axle speed when there are no joint states). Every ``hop_s`` it runs
:class:`rotor_sim.dsp.diagnose.Diagnoser` on the last ``window_s`` of samples and publishes:

- ``/diagnostics`` (``DiagnosticArray``): one status per component (``kinematics.COMPONENTS``
  names, ``hardware_id`` = the sensor frame) with OK / WARN / ERROR after hysteresis and the
  numbers behind it as KeyValues; plus one status on the node's input (tables rejected by kind);
- ``envelope_spectrum`` (``std_msgs/Float32MultiArray``): the squared envelope spectrum the
  bearing verdicts were judged in, its lines over the squared envelope's mean as ``rotor-sim
  analyze --plot`` shows it (no unit; bin spacing, band and channel in the layout label);
- ``indicators/rms``, ``indicators/peak``, ``indicators/crest_factor``, ``indicators/kurtosis``
  (``geometry_msgs/Vector3Stamped``, x/y/z = channels ax/ay/az; the kurtosis is not the
  excess: 3 for Gaussian noise).

A table that cannot be used (wrong layout, empty, NaN, longer than a window, stamps off the
sample rate), a joint state without a finite axle speed up to ``MAX_SHAFT_HZ`` or, until one
has carried it, without the ``axle_joint`` (the joints it does carry named), or a window
without a shaft speed is counted, warned about (each message at most once per
``warn_period_s``, its numbers aside) and skipped; a gap restarts the window. The node
never stops on bad input. An ``accel/info`` with an unusable rate is refused (counted as
``rejected_info``); one with an unusable geometry too, and no verdicts come until a usable
one does. With no table for ``stale_after_s`` of wall time (3 x that
before the first) /diagnostics says so every second: the input status WARN before the
first table, STALE after, and the last verdicts repeated as STALE.
"""

from __future__ import annotations

import array
import functools
import math
import re
import time
from collections import deque
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import Float32MultiArray, MultiArrayDimension

from rotor_sim.dsp.diagnose import Diagnoser, LevelTracker
from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.findings import (
    WHEEL_POLYGON_ORDERS,
    DiagnosisConfig,
    Finding,
    GearMesh,
    error_threshold_db,
    level_for,
)
from rotor_sim.dsp.indicators import indicators
from rotor_sim.model.config import ConfigError, Gear, allowed_range
from rotor_sim.model.faults import check_range
from rotor_sim.model.kinematics import BearingGeometry, GeometryError
from rotor_sim.nodes import DIAGNOSTICS_NODE, sample_table
from rotor_sim.nodes.parameters import declared_value
from rotor_sim.nodes.qos import DATA_QOS, LATCHED_QOS

INDICATORS = ("rms", "peak", "crest_factor", "kurtosis")
SPEED_HISTORY = 200  # joint states kept for the speed over a window (8 s at 25 per s)
#: Counts of input problems besides rejected tables; any of them makes the input WARN.
PROBLEMS = ("rejected_info", "rejected_joint_states", "no_axle_joint", "no_rate", "no_config",
            "no_speed", "signal_error")
AT_REST_HZ = 0.1  # axle speed below which windows are not diagnosed (about 1 km/h), Hz
MAX_SHAFT_HZ = 1000.0  # highest axle speed believed, Hz (a 60 000 rpm shaft)
MIN_RATE_HZ = 1000.0  # lowest sample rate diagnosed (bearing bands lie in the kHz)
#: A speed source is stale once more than a window plus this much data arrived since its
#: last message (for pulses, plus two pulse periods), s of samples.
SPEED_TIMEOUT_S = 1.0
BEARING_KEYS = ("bearing.rollers", "bearing.roller_diameter", "bearing.pitch_diameter")
GEAR_KEYS = ("gear.pinion_teeth", "gear.gear_teeth")
#: Teeth of a gear, as the transmission config allows them (``config.Gear.teeth``).
MIN_TEETH, MAX_TEETH = allowed_range(Gear, "teeth")
#: How each rejected input is counted (the keys of the input status).
REJECTIONS = {
    sample_table.LayoutError: "rejected_layout",
    sample_table.EmptyTableError: "rejected_empty",
    sample_table.NonFiniteError: "rejected_non_finite",
    sample_table.RateError: "rejected_rate",
    sample_table.SizeError: "rejected_size",
}


def check_parameters(p: dict) -> None:
    """Refuse windows, channels, rates, geometry, thresholds and counts that cannot work
    (ConfigError naming the key and its allowed range). A geometry is given whole or taken
    from ``accel/info``."""
    check_range("window_s", p["window_s"], 0.05, 60.0, "s")
    check_range("hop_s", p["hop_s"], 0.0, p["window_s"], "s", low_open=True,
                why="at most window_s, or samples between windows go unanalysed")
    channels = list(p["channels"])
    if not channels or len(set(channels)) < len(channels):
        raise ConfigError(f"channels = {channels}: distinct fields of the accel tables, at "
                          "least one (e.g. [ax, ay, az])")
    if p["bearing_channel"] and p["bearing_channel"] not in channels:
        raise ConfigError(f"bearing_channel = {p['bearing_channel']!r}: allowed '' (accel/info's "
                          f"load_channel) or one of the analysed channels {', '.join(channels)}")
    if p["sample_rate_hz"]:
        check_sample_rate("sample_rate_hz", p["sample_rate_hz"])
    check_range("bearing.rollers", p["bearing.rollers"], 0, 1000, why="0 = from accel/info")
    check_range("bearing.roller_diameter", p["bearing.roller_diameter"], 0.0, 1.0, "m")
    check_range("bearing.pitch_diameter", p["bearing.pitch_diameter"], 0.0, 10.0, "m")
    check_range("bearing.contact_angle", p["bearing.contact_angle"], 0.0, math.pi / 2, "rad",
                high_open=True)
    if given_whole("", {key: p[key] for key in BEARING_KEYS}):
        try:
            BearingGeometry(*(p[key] for key in BEARING_KEYS), p["bearing.contact_angle"])
        except GeometryError as error:
            raise ConfigError(f"bearing.*: {error}") from None
    for key in GEAR_KEYS:
        if p[key]:
            check_teeth(key, p[key], why="or 0 = from accel/info")
    given_whole("", {key: p[key] for key in GEAR_KEYS})
    if any(n < 1 for n in p["polygon_orders"]):
        raise ConfigError(f"polygon_orders = {list(p['polygon_orders'])}: whole numbers >= 1")
    check_range("detect_db", p["detect_db"], 0.0, 100.0, "dB", low_open=True)
    check_range("search_excess_db", p["search_excess_db"], 0.0, 20.0, "dB")
    check_range("error_db", p["error_db"], p["detect_db"], 100.0, "dB",
                why="ERROR at or above the detection margin detect_db")
    check_range("fundamental_db", p["fundamental_db"], 0.0, 100.0, "dB")
    check_range("hysteresis_db", p["hysteresis_db"], 0.0, 100.0, "dB")
    check_range("slip", p["slip"], 0.0, 0.1, low_open=True)  # DiagnosisConfig's range
    check_range("warn_period_s", p["warn_period_s"], 0.0, 3600.0, "s")
    check_range("stale_after_s", p["stale_after_s"], 0.1, 3600.0, "s")
    check_range("shaft_hz", p["shaft_hz"], 0.0, MAX_SHAFT_HZ, "Hz",
                why="0 = from the tachometer")
    for key in ("average_windows", "raise_after", "clear_after"):
        check_range(key, p[key], 1, 1000)


def given_whole(source: str, values: dict[str, object]) -> bool:
    """Whether all of a geometry's ``values`` are given (True) or none is (False; 0 and
    None are not given).

    Raises:
        ConfigError: some are given, naming the missing keys (after ``source``, e.g.
            ``"accel/info "``).
    """
    missing = [source + key for key, value in values.items() if not value]
    if not missing or len(missing) == len(values):
        return not missing
    given = [source + key for key, value in values.items() if value]
    raise ConfigError(f"{', '.join(missing)}: missing, while {', '.join(given)} "
                      f"{'is' if len(given) == 1 else 'are'} given (all of them or none"
                      + ("" if source else ", 0 = from accel/info") + ")")


def check_teeth(key: str, teeth: int, why: str = "") -> int:
    """A gear's number of teeth (at least MIN_TEETH, as the model's gears)."""
    return int(check_range(key, teeth, MIN_TEETH, MAX_TEETH, why=why))


def check_sample_rate(key: str, fs: float) -> float:
    """A sample rate the diagnostics can work at, Hz (bearing bands need kHz)."""
    return check_range(key, fs, MIN_RATE_HZ, 1e6, "Hz")


class DiagnosticsNode(Node):
    """See the module docstring.

    Args:
        node_name: the node's name.
        namespace: the sensor's namespace.
        **kwargs: passed to ``rclpy.node.Node`` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, node_name: str = DIAGNOSTICS_NODE, namespace: str = "",
                 **kwargs: Any) -> None:
        super().__init__(node_name, namespace=namespace, **kwargs)
        self.params = self._declare_parameters()
        check_parameters(self.params)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.channels = tuple(self.params["channels"])
        self.counts = {key: 0 for key in (*REJECTIONS.values(), *PROBLEMS,
                                          "at_rest", "windows", "tables")}
        self.last_problem = ""
        self._warned: dict[str, float] = {}
        self.fs_hz = self.params["sample_rate_hz"] or None
        self.info: dict[str, str] = {}
        self.continuity: sample_table.Continuity | None = None
        self._buffer = np.zeros((0, len(self.channels)), np.float32)
        self._buffer_t0_s = 0.0
        self._joint_speeds: deque[tuple[float, float]] = deque(maxlen=SPEED_HISTORY)
        self.process_s = 0.0  # Diagnoser time of the last window
        self._last_pulse_s: float | None = None
        self._pulse_speed_hz: float | None = None
        # samples received since each speed source's last message (None: never heard)
        self._since_joint: int | None = None
        self._since_pulse: int | None = None
        self._rejection_reported_s = -math.inf  # monotonic time of the last such report
        self._problems_at_verdict = 0  # problem count when the last verdict went out
        self._last_table_s = time.monotonic()  # wall time of the last table (or the start)
        self._last_verdicts: list[DiagnosticStatus] = []  # the components' last statuses
        self._frame_id = ""
        self._last_table_stamp: Time | None = None  # the last table's header stamp
        self._joints_rejected_since_used = 0  # joint states refused since one was used
        self._axle_joint_seen = False  # a joint state has carried axle_joint
        self._joint_mismatch = ""  # until then: which joints the last one carried instead
        self._info_refused = ""  # why the last accel/info's geometry was refused
        self.diagnoser = self._make_diagnoser({})
        # accel/info first: when it and a table are ready in the same wait, the executor takes
        # them in creation order, and a table before the rate would be dropped.
        self.create_subscription(DiagnosticStatus, "accel/info", self._on_info, LATCHED_QOS)
        self.create_subscription(PointCloud2, "accel", self._on_table, DATA_QOS)
        self.create_subscription(JointState, "joint_states", self._on_joints, DATA_QOS)
        self.create_subscription(TimeReference, "once_per_rev", self._on_pulse, DATA_QOS)
        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", DATA_QOS)
        self._spectrum = self.create_publisher(Float32MultiArray, "envelope_spectrum", DATA_QOS)
        self._indicators = {name: self.create_publisher(Vector3Stamped, f"indicators/{name}",
                                                        DATA_QOS) for name in INDICATORS}
        # Wall time: a stopped /clock (use_sim_time) must not stop the watchdog too.
        self.create_timer(min(1.0, self.params["stale_after_s"] / 3), self._watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._announced = False  # the start-up line, once spinning (a refused file: none)

    # -- set-up ---------------------------------------------------------------------------

    def _on_parameters(self, parameters: list) -> SetParametersResult:
        """Refuse changes while running: windows, channels and thresholds are read at start
        (a change that seemed accepted but did nothing would mislead a test pipeline)."""
        changed = [p.name for p in parameters if p.name != "use_sim_time"]
        if not changed:
            return SetParametersResult(successful=True)
        return SetParametersResult(successful=False, reason=(
            f"{', '.join(changed)}: read at start only; restart the node with the new value"))

    def _declare_parameters(self) -> dict:
        specs = {
            "window_s": (1.0, "window analysed, s"),
            "hop_s": (0.5, "time between verdicts, s"),
            "channels": (["ax", "ay", "az"], "sample table fields analysed"),
            "bearing_channel": ("", "field the bearings are judged on, along their load "
                                    "('' = accel/info's load_channel, else every field)"),
            "sample_rate_hz": (0.0, "sample rate, Hz (0 = from accel/info)"),
            "shaft_hz": (0.0, "fixed axle speed, Hz (0 = from joint_states / once_per_rev)"),
            "axle_joint": ("axle", "joint_states name of the axle"),
            "bearing.rollers": (0, "rollers N (0 = from accel/info)"),
            "bearing.roller_diameter": (0.0, "roller diameter d, m"),
            "bearing.pitch_diameter": (0.0, "pitch diameter D, m"),
            "bearing.contact_angle": (0.0, "contact angle α, rad"),
            "gear.pinion_teeth": (0, "pinion teeth z1 (0 = from accel/info)"),
            "gear.gear_teeth": (0, "axle gear teeth z2"),
            "polygon_orders": (list(WHEEL_POLYGON_ORDERS),
                               "wheel polygon orders N looked for at N x axle speed"),
            "detect_db": (6.0, "least margin over the noise floor that counts as detected, "
                               "dB"),
            "search_excess_db": (2.5, "margin over the noise quantile of the averages a "
                                      "bearing comb needs besides, dB"),
            "error_db": (13.0, "margin that raises ERROR rather than WARN, dB (for a component "
                                "with its own threshold: error_db - detect_db over it)"),
            "fundamental_db": (6.0, "least margin of the fault frequency's own line, dB"),
            "slip": (0.015, "fractional tolerance on bearing frequencies"),
            "average_windows": (4, "windows in the running mean of spectra (then an "
                                   "exponential mean weighting each new one 1/N)"),
            "raise_after": (2, "consecutive windows before a level rises"),
            "clear_after": (3, "consecutive windows before a level falls"),
            "hysteresis_db": (2.0, "margin below a threshold before a level falls, dB"),
            "warn_period_s": (5.0, "least time between two warnings of one kind, s"),
            "stale_after_s": (3.0, "wall time without an accel table after which the input "
                                   "and the last verdicts are reported stale, s"),
        }
        for name, (default, doc) in specs.items():
            # A float takes an integer too (``-p detect_db:=15``), checked by declared_value,
            # which names the key; rclpy's type error would not.
            self.declare_parameter(name, default, ParameterDescriptor(
                description=doc, dynamic_typing=isinstance(default, float)))
        return {name: declared_value(self, name, default) for name, (default, _) in specs.items()}

    def _make_diagnoser(self, info: dict[str, str]) -> Diagnoser | None:
        """A Diagnoser for the parameters completed by ``info`` (accel/info's values), or
        None when there is nothing to diagnose.

        Raises:
            ConfigError: a geometry that does not parse, is given in part or cannot exist,
                naming its key (``accel/info ...`` once an info is given).
        """
        p = self.params
        source = "accel/info " if info else ""

        def pick(key: str, kind: type) -> Any:
            if p[key] or key not in info:
                return p[key] or None
            try:
                return kind(info[key])
            except ValueError:
                raise ConfigError(f"accel/info {key} = {info[key]!r}: not a "
                                  + ("whole number" if kind is int else "number")) from None

        geometry = {k: pick(k, int if k == "bearing.rollers" else float) for k in BEARING_KEYS}
        bearing = None
        if given_whole(source, geometry):
            try:
                bearing = BearingGeometry(*geometry.values(),
                                          pick("bearing.contact_angle", float) or 0.0)
            except GeometryError as error:
                raise ConfigError(f"{source}bearing.*: {error}") from None
        teeth = {key: pick(key, int) for key in GEAR_KEYS}
        for key, z in teeth.items():
            if z:
                check_teeth(source + key, z)
        gear = GearMesh(*teeth.values()) if given_whole(source, teeth) else None
        load = p["bearing_channel"]
        if not load and info.get("load_channel") in p["channels"]:
            load = info["load_channel"]  # else: every analysed channel
        config = DiagnosisConfig(
            bearing=bearing, gear=gear,
            polygon_orders=tuple(int(n) for n in p["polygon_orders"]), slip=p["slip"],
            detect_db=p["detect_db"], search_excess_db=p["search_excess_db"],
            fundamental_db=p["fundamental_db"], error_db=p["error_db"],
            bearing_channels=(list(p["channels"]).index(load),) if load else None)
        if not config.components():
            return None
        tracker = LevelTracker(config, p["hysteresis_db"], p["raise_after"], p["clear_after"])
        return Diagnoser(config, p["average_windows"], tracker)

    # -- inputs ---------------------------------------------------------------------------

    def _on_info(self, msg: DiagnosticStatus) -> None:
        info = {kv.key: kv.value for kv in msg.values}
        if info == self.info and not self._info_refused:
            return  # the same announcement again: keep the levels and the running mean
        if not self.params["sample_rate_hz"]:
            try:
                fs = check_sample_rate("accel/info sample_rate_hz",
                                       float(info["sample_rate_hz"]))
            except (KeyError, ValueError) as error:  # FaultError is a ValueError
                self.counts["rejected_info"] += 1
                problem = "no sample_rate_hz" if isinstance(error, KeyError) else str(error)
                self._warn("info", f"accel/info refused ({problem}): {info}")
                return
        try:
            diagnoser = self._make_diagnoser(info)
        except ConfigError as error:
            # The sensor's geometry is not the one the last verdicts were judged with: none
            # until a usable accel/info comes.
            self.counts["rejected_info"] += 1
            self.diagnoser = None
            self._info_refused = f"accel/info refused: {error}"
            self._warn("info", self._info_refused)
            return
        self.info, self.diagnoser, self._info_refused = info, diagnoser, ""
        if not self.params["sample_rate_hz"] and fs != self.fs_hz:
            self.fs_hz, self.continuity = fs, None
            self._restart_window()
        if diagnoser is not None:  # waiting for accel/info is not an input problem now
            self._problems_at_verdict = self._problem_count()

    def _on_joints(self, msg: JointState) -> None:
        joint = self.params["axle_joint"]
        if joint not in msg.name:
            # Another machine's joints, once the axle's have come; before, as likely a
            # misnamed axle_joint.
            if not self._axle_joint_seen and not self.params["shaft_hz"]:
                self.counts["no_axle_joint"] += 1
                self._joint_mismatch = (f"joint_states carry no {joint!r} joint (axle_joint; "
                                        f"they carry {', '.join(msg.name) or 'none'})")
                self._warn("axle_joint", f"{self._joint_mismatch}: no axle speed from them")
            return
        self._axle_joint_seen, self._joint_mismatch = True, ""
        # counted when unusable: else "no joint_states" would mislead
        if len(msg.velocity) != len(msg.name):
            self._reject_joints(f"{len(msg.velocity)} velocities for {len(msg.name)} joints")
            return
        velocity = msg.velocity[msg.name.index(joint)]
        speed = abs(velocity) / (2 * math.pi)
        if not speed <= MAX_SHAFT_HZ:  # NaN too
            self._reject_joints(f"the {joint!r} velocity is {velocity:.4g} rad/s: allowed "
                                f"finite, up to {MAX_SHAFT_HZ:g} Hz (MAX_SHAFT_HZ) = "
                                f"{2 * math.pi * MAX_SHAFT_HZ:.5g} rad/s")
            return
        self._joint_speeds.append((sample_table.stamp_to_seconds(msg.header.stamp), speed))
        self._since_joint = 0
        self._joints_rejected_since_used = 0

    def _reject_joints(self, why: str) -> None:
        self.counts["rejected_joint_states"] += 1
        self._joints_rejected_since_used += 1
        self._warn("joint_states", f"joint_states ignored: {why}")

    def _on_pulse(self, msg: TimeReference) -> None:
        t = sample_table.stamp_to_seconds(msg.time_ref)
        if self._last_pulse_s is not None and t > self._last_pulse_s:
            speed = 1.0 / (t - self._last_pulse_s)
            if speed > MAX_SHAFT_HZ:  # a double pulse, not a speed
                self._warn("pulse", f"once_per_rev pulses {t - self._last_pulse_s:.3g} s "
                           f"apart ({speed:.3g} Hz, above {MAX_SHAFT_HZ:g} Hz): ignored")
                return
            self._pulse_speed_hz = speed
            self._since_pulse = 0
        self._last_pulse_s = t

    def shaft_hz(self, start_s: float | None = None,
                 n_samples: int = 0) -> float | np.ndarray | None:
        """The axle speed to judge with, Hz: fixed, else from fresh joint states, else from
        fresh pulses (a source is fresh until more than a window plus SPEED_TIMEOUT_S of data
        arrived after its last message; counted in samples, so the stamps' clock does not
        matter).

        With ``start_s`` and ``n_samples``, the joint states' speed at each sample of that
        window (interpolated between their stamps) when it varies, so that the Diagnoser
        order-tracks; otherwise one value. None when no source is fresh.
        """
        if self.params["shaft_hz"]:
            return self.params["shaft_hz"]
        if self._fresh(self._since_joint):
            if start_s is None or len(self._joint_speeds) < 2:
                return self._joint_speeds[-1][1]
            stamps, speeds = np.array(sorted(self._joint_speeds)).T
            track = np.interp(start_s + np.arange(n_samples) / self.fs_hz, stamps, speeds)
            return track if np.ptp(track) > 0 else float(track[0])
        if self._pulse_speed_hz and self._fresh(self._since_pulse, 2 / self._pulse_speed_hz):
            return self._pulse_speed_hz
        return None

    def _fresh(self, since: int | None, extra_s: float = 0.0) -> bool:
        limit_s = self.params["window_s"] + SPEED_TIMEOUT_S + extra_s
        return since is not None and (self.fs_hz is None or since / self.fs_hz <= limit_s)

    def _on_table(self, msg: PointCloud2) -> None:
        gap_s = time.monotonic() - self._last_table_s
        if self._last_table_stamp is not None and gap_s >= self.params["stale_after_s"] \
                and not self._continues(msg):
            self._resume_after_gap(gap_s)
        self._last_table_s = time.monotonic()
        self._last_table_stamp = msg.header.stamp
        self._frame_id = msg.header.frame_id
        try:
            self.counts["tables"] += 1
            if self.fs_hz is None:
                self.counts["no_rate"] += 1
                self._warn("no_rate", "no sample rate yet (waiting for accel/info)")
                self._report_rejection(msg)
                return
            if self.continuity is None:
                self.continuity = sample_table.Continuity(self.fs_hz)
            # A table longer than a window would make many verdicts at once, every one
            # judged with the speed sent before it: refused.
            table = sample_table.unpack(msg, self._fields(),
                                        math.ceil(self.params["window_s"] * self.fs_hz))
            t0 = sample_table.stamp_to_seconds(msg.header.stamp)
            self.continuity.check(t0, msg.width)
            self._append(table, t0, msg.header.frame_id)
        except sample_table.SampleTableError as error:
            kind = REJECTIONS.get(type(error), "rejected_layout")
            self.counts[kind] += 1
            # The stream has a hole (or another rate): start a new window after it. A rate
            # error has already made this table the reference; other errors leave none.
            self._restart_window()
            if not isinstance(error, sample_table.RateError) and self.continuity is not None:
                self.continuity.reset()
            self._warn(kind, f"accel table rejected: {error}")
            self._report_rejection(msg)
        except Exception as error:  # the node must outlive any input; say what happened
            self.counts["signal_error"] += 1
            self._warn("unexpected", f"accel table skipped: {type(error).__name__}: {error}")
            self._report_rejection(msg)

    def _fields(self) -> tuple[str, ...]:
        """The announced channels (accel/info), else the standard four."""
        announced = self.info.get("channels")
        return tuple(announced.split(",")) if announced else sample_table.CHANNELS

    def _append(self, table: np.ndarray, t0: float, frame_id: str) -> None:
        fields = self._fields()
        try:
            columns = [fields.index(c) for c in self.channels]
        except ValueError:
            raise sample_table.LayoutError(
                f"channels {self.channels} not all in the table's fields {fields}") from None
        if not len(self._buffer):
            self._buffer_t0_s = t0
        self._buffer = np.concatenate((self._buffer, table[:, columns]))
        if self._since_joint is not None:
            self._since_joint += len(table)
        if self._since_pulse is not None:
            self._since_pulse += len(table)
        window = round(self.params["window_s"] * self.fs_hz)
        hop = max(round(self.params["hop_s"] * self.fs_hz), 1)
        while len(self._buffer) >= window:
            self._diagnose(self._buffer[:window], self._buffer_t0_s + window / self.fs_hz,
                           frame_id)
            self._buffer = self._buffer[hop:]
            self._buffer_t0_s += hop / self.fs_hz

    def _restart_window(self) -> None:
        self._buffer = np.zeros((0, len(self.channels)), np.float32)

    def _continues(self, msg: PointCloud2) -> bool:
        """Whether ``msg`` starts where the last accepted table ended (a paused replay)."""
        expected = self.continuity.next_t0_s if self.continuity is not None else None
        return expected is not None and abs(sample_table.stamp_to_seconds(msg.header.stamp)
                                            - expected) <= self.continuity.tolerance_s

    def _resume_after_gap(self, gap_s: float) -> None:
        """Tables again after ``stale_after_s`` without any, not where the last ones ended: a
        new stream (a restarted simulator, say), so no continuity, speed or levels carried
        from the old one (a review saw an old ERROR carried onto a healthy stream, and the
        first table called 'samples lost'). A paused replay that continues its stamps is
        the same stream and keeps them."""
        self._restart_window()
        if self.continuity is not None:
            self.continuity.reset()
        self._joint_speeds.clear()
        self._since_joint = self._since_pulse = None
        self._last_pulse_s = self._pulse_speed_hz = None
        if self.diagnoser is not None:
            self.diagnoser.restart()
        self.get_logger().info(f"accel tables again after {gap_s:.1f} s: a new stream, its "
                               "levels start from OK")

    # -- verdicts -------------------------------------------------------------------------

    def _diagnose(self, window: np.ndarray, end_s: float, frame_id: str) -> None:
        stamp = sample_table.seconds_to_stamp(end_s)
        self._publish_indicators(window, stamp, frame_id)
        skip = functools.partial(self._skip, frame_id=frame_id, stamp=stamp)
        if self.diagnoser is None:
            skip("no_config", "config", f"{self._info_refused}; window not diagnosed until "
                 "a usable one comes" if self._info_refused else "no bearing, gear or polygon "
                 "to diagnose (waiting for accel/info or set bearing.* / gear.* parameters)")
            return
        speed = self.shaft_hz(end_s - len(window) / self.fs_hz, len(window))
        if speed is None and self._since_joint is None and self._since_pulse is None:
            joints = self._joint_mismatch or "no joint_states"
            skip("no_speed", "no_speed", f"no shaft speed: {joints}, no "
                 "once_per_rev (missing tachometer?) and shaft_hz = 0; window skipped")
            return
        if speed is None:
            rejected = self._joints_rejected_since_used
            skip("no_speed", "stale_speed", "shaft speed stale: no "
                 + ("usable " if rejected else "") + "joint_states or "
                 f"once_per_rev for more than the window + {SPEED_TIMEOUT_S:g} s of data "
                 + (f"({rejected} joint_states rejected since the last usable one: see "
                    "their warning)" if rejected else "(tachometer lost?)") + "; window skipped")
            return
        mean_hz = float(np.mean(speed))
        if mean_hz < AT_REST_HZ:
            self.counts["at_rest"] += 1
            self._report_input(frame_id, stamp,
                               f"axle at rest ({mean_hz:.2f} Hz): window not diagnosed")
            return
        try:
            start = time.perf_counter()
            findings = self.diagnoser.update(window, self.fs_hz, speed)
            self.process_s = time.perf_counter() - start
        except SignalError as error:
            skip("signal_error", "signal_error", f"window not diagnosed: {error}")
            return
        self.counts["windows"] += 1
        statuses = [self._status(f, frame_id, mean_hz, end_s) for f in findings]
        self._last_verdicts = list(statuses)
        statuses.append(self.input_status(frame_id))
        self._problems_at_verdict = self._problem_count()
        msg = DiagnosticArray(status=statuses)
        msg.header.stamp = stamp
        self._diagnostics.publish(msg)
        self._publish_spectrum()

    def _watchdog(self) -> None:
        """With no table for ``stale_after_s`` (before the first: 3 x that, as the simulator
        imports, builds and settles its model meanwhile), say so on /diagnostics each tick:
        the input status WARN (nothing came yet) or STALE, and the last verdicts again as
        STALE, stamped as the last table was (the data's time base)."""
        if not self._announced:
            self._announced = True
            self.get_logger().info(
                f"diagnosing {self.resolve_topic_name('accel')} ({', '.join(self.channels)}): "
                f"{self.params['window_s']:g} s windows every {self.params['hop_s']:g} s, "
                "verdicts on /diagnostics")
        quiet_s = time.monotonic() - self._last_table_s
        topic = self.resolve_topic_name("accel")
        if self._last_table_stamp is None:
            if quiet_s < 3 * self.params["stale_after_s"]:
                return
            text = (f"waiting for the first accel table on {topic} ({quiet_s:.1f} s; is the "
                    "simulator running, in this namespace?)")
        elif quiet_s < self.params["stale_after_s"]:
            return
        else:
            text = f"no accel tables on {topic} for {quiet_s:.1f} s"
        self._warn("stale", text, problem=False)
        stale = [DiagnosticStatus(level=DiagnosticStatus.STALE, name=v.name,
                                  hardware_id=v.hardware_id, values=v.values,
                                  message=f"STALE: {text}; last: {v.message}")
                 for v in self._last_verdicts]
        own = self.input_status(self._frame_id)
        own.level = DiagnosticStatus.STALE if stale else DiagnosticStatus.WARN
        own.message = text
        msg = DiagnosticArray(status=[*stale, own])
        msg.header.stamp = self._last_table_stamp or self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)

    def _skip(self, count: str, warning: str, text: str, frame_id: str, stamp: Time) -> None:
        """A window not diagnosed: count it, warn, and say why on /diagnostics."""
        self.counts[count] += 1
        self._warn(warning, text)
        self._report_input(frame_id, stamp)

    def _report_rejection(self, msg: PointCloud2) -> None:
        """:meth:`_report_input` for a table that makes no window, at most once a hop of
        wall time (tables come tens of times a second)."""
        now = time.monotonic()
        if now - self._rejection_reported_s >= self.params["hop_s"]:
            self._rejection_reported_s = now
            self._report_input(msg.header.frame_id, msg.header.stamp)

    def _report_input(self, frame_id: str, stamp: Time, note: str = "") -> None:
        """Publish the node's input status alone (WARN: why no verdict came), so that
        /diagnostics never goes silent; once per window not diagnosed."""
        msg = DiagnosticArray(status=[self.input_status(frame_id, note)])
        msg.header.stamp = stamp
        self._diagnostics.publish(msg)

    def _status(self, finding: Finding, frame_id: str, shaft_hz: float,
                end_s: float) -> DiagnosticStatus:
        d = finding.as_dict()
        margin = "no line" if d["margin_db"] is None else f"{d['margin_db']:.1f} dB"
        error_db = error_threshold_db(finding.threshold_db, self.diagnoser.config)
        window = level_for(finding.margin_db, finding.detected, finding.threshold_db,
                           self.diagnoser.config)
        held = " (held)" if finding.level > window else ""  # by the hysteresis, not this window
        message = (f"{finding.level.name}{held}: {margin} at {d['frequency_hz']} Hz "
                   f"(expected {d['expected_hz']} Hz, detect at {d['threshold_db']} dB")
        if finding.fault_line_db < finding.fundamental_threshold_db:  # False with a NaN
            line = f"{finding.fault_line_db:.1f} dB" if math.isfinite(finding.fault_line_db) \
                else "no peak"
            message += (f"; its own line {line}, needs "
                        f"{finding.fundamental_threshold_db:.1f}")
        message += ")"
        if not finding.judged:
            # level OK: the live 1 s windows never resolve the cage at low speed, and a WARN
            # in every window would be an alarm nobody can clear; the message says so
            message = f"not judged ({finding.method})"
        values = {k: _text(v) for k, v in d.items() if k not in ("component", "level")}
        values.update(channel_name=self.channels[finding.channel],
                      error_threshold_db=f"{error_db:.2f}", shaft_hz=f"{shaft_hz:.4f}",
                      window_end_s=f"{end_s:.4f}")
        if not finding.judged:  # looked at on no channel
            values.update(channel="", channel_name="")
        return DiagnosticStatus(level=bytes([int(finding.level)]), name=finding.component,
                                message=message, hardware_id=frame_id,
                                values=[KeyValue(key=k, value=v) for k, v in values.items()])

    def input_status(self, frame_id: str, note: str = "") -> DiagnosticStatus:
        """The node's own status: tables and windows taken and rejected, by kind (counts
        since start); WARN, with the last problem, while problems occur since the previous
        verdict (or since the configuration completed); else OK with ``note``."""
        recent = self._problem_count() > self._problems_at_verdict
        return DiagnosticStatus(
            level=DiagnosticStatus.WARN if recent else DiagnosticStatus.OK,
            name=self.get_fully_qualified_name(), hardware_id=frame_id,
            message=self.last_problem if recent else note or "input ok",
            values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()]
            + [KeyValue(key="process_ms", value=f"{self.process_s * 1e3:.2f}")])

    def _problem_count(self) -> int:
        return sum(self.counts[k] for k in (*REJECTIONS.values(), *PROBLEMS))

    def _publish_indicators(self, window: np.ndarray, stamp: Time, frame_id: str) -> None:
        try:
            values = indicators(window)
        except SignalError as error:
            self._warn("signal_error", f"no indicators: {error}")
            return
        for name, publisher in self._indicators.items():
            xyz = [float(v) for v in getattr(values, name)][:3] + [0.0] * 3
            msg = Vector3Stamped()
            msg.header.stamp = stamp
            msg.header.frame_id = frame_id
            msg.vector.x, msg.vector.y, msg.vector.z = xyz[:3]
            publisher.publish(msg)

    def _publish_spectrum(self) -> None:
        analysis = self.diagnoser.last
        chosen = analysis.envelope_spectrum() if analysis is not None else None
        if chosen is None:
            return
        freqs, amplitude, f = chosen
        msg = Float32MultiArray()
        msg.layout.dim = [MultiArrayDimension(
            label=(f"frequency_hz = i * {freqs[1] - freqs[0]:.6g}; squared envelope / its mean; "
                   f"band {f.band_hz[0]:.0f}-{f.band_hz[1]:.0f} Hz, {f.method}, "
                   f"channel {self.channels[f.channel]}"),
            size=amplitude.size, stride=amplitude.size)]
        msg.data = array.array("f", np.asarray(amplitude, np.float32).tobytes())
        self._spectrum.publish(msg)

    def _warn(self, kind: str, text: str, problem: bool = True) -> None:
        """Log ``text`` unless the same warning (its numbers aside) went out less than
        warn_period_s ago: a layout error of another kind is told at once (a review saw
        one hidden for 5 s behind another). A ``problem`` is also kept as the last one
        (the input status names it)."""
        if problem:
            self.last_problem = text
        key = kind + ":" + re.sub(r"[-+]?\d[\d.e+-]*", "#", text)
        now = time.monotonic()
        if now - self._warned.get(key, -math.inf) >= self.params["warn_period_s"]:
            self._warned[key] = now
            self.get_logger().warning(text)


def _text(value: object) -> str:
    """A finding's value as KeyValue text: every missing number is ``nan``, alone or in a
    list, so a float parser reads each (a review saw '' beside 'nan')."""
    if isinstance(value, list):
        return ",".join(_text(v) for v in value)
    return "nan" if value is None else str(value)
