"""Reading a recorded bag as a :class:`rotor_sim.dsp.io.Recording` for offline analysis.

The accelerometer sample tables (``sensor_msgs/PointCloud2`` on ``<ns>/accel``, channels
``ax``, ``ay``, ``az``; DESIGN.md §3), fs and the bearing and gear from the latched
``<ns>/accel/info`` (else fs from the tables' stamps), and the axle speed from
``<ns>/joint_states`` (velocity of the ``axle`` joint, rad/s) or else from
``<ns>/once_per_rev`` pulses. A damaged bag (a recorder killed mid-run) is read as far as it
is readable, as ``rotor-sim play`` reads it; what was not is in the recording's warnings.
"""

import itertools
import math
from pathlib import Path

import numpy as np

from rotor_sim.dsp.errors import RecordingError, SignalError
from rotor_sim.dsp.findings import GearMesh
from rotor_sim.dsp.io import Recording, bearing_from, channel_index, checked_signal
from rotor_sim.model.kinematics import BearingGeometry

ACCEL_TYPE = "sensor_msgs/msg/PointCloud2"
AXLE_JOINT = "axle"
TACHO_FIELD = "tacho"


def _accel_topic(path: Path, topics: dict, problems: list[str]) -> str:
    """The accelerometer topic of a bag: the PointCloud2 topic named ``accel`` (first sorted);
    none names the topics there are and what the reader could not read (a data file
    missing, say)."""
    tables = sorted(name for name, t in topics.items() if t.type == ACCEL_TYPE)
    named = [name for name in tables if name.rsplit("/", 1)[-1] == "accel"]
    if not (named or tables):
        listed = ", ".join(f"{n} ({t.type})" for n, t in sorted(topics.items())) or "none"
        raise RecordingError(f"{path}: no accelerometer topic ({ACCEL_TYPE}); topics: {listed}"
                             + "".join(f"; {problem}" for problem in problems))
    return (named or tables)[0]


def _info_values(path: Path, info: dict) -> tuple[float | None, BearingGeometry | None, object]:
    """fs, bearing and gear announced on ``accel/info`` (KeyValues of DESIGN.md §3)."""
    try:
        fs = float(info["sample_rate_hz"]) if "sample_rate_hz" in info else None
        fields = {}
        if "bearing.rollers" in info:
            fields = {
                "rollers": int(info["bearing.rollers"]),
                "roller_diameter": float(info["bearing.roller_diameter"]),
                "pitch_diameter": float(info["bearing.pitch_diameter"]),
                "contact_angle": float(info.get("bearing.contact_angle", 0.0)),
            }
        gear = None
        if "gear.pinion_teeth" in info and "gear.gear_teeth" in info:
            gear = GearMesh(int(info["gear.pinion_teeth"]), int(info["gear.gear_teeth"]))
    except (KeyError, ValueError, SignalError) as err:
        raise RecordingError(f"{path}: accel/info: unusable value ({err})") from None
    if fs is not None and not (math.isfinite(fs) and fs > 0):
        raise RecordingError(f"{path}: accel/info: sample_rate_hz = {fs} must be positive")
    return fs, bearing_from(path, fields), gear


def _speed_per_sample(
    times_s: np.ndarray, joints: list[tuple[float, float]], pulses: list[float]
) -> np.ndarray | None:
    """Axle speed (Hz) at each sample time: joint states interpolated, else pulse intervals."""
    if joints:
        stamps, speeds = np.array(sorted(joints)).T
        return np.interp(times_s, stamps, speeds)
    pulses = np.unique(np.asarray(pulses, dtype=float))
    if pulses.size < 2:
        return None
    middles = 0.5 * (pulses[1:] + pulses[:-1])
    return np.interp(times_s, middles, 1.0 / np.diff(pulses))


#: A table that starts further from where the one before it ended than this fraction of
#: that table's length leaves a gap (tables lost, a damaged chunk skipped) or steps back.
GAP_TOLERANCE = 0.25


def _unrepeated(tables: list[tuple]) -> tuple[list[tuple], int]:
    """The (stamp s, samples, channels) tables without those whose stamp an earlier one
    had (a table recorded twice), and how many were dropped."""
    seen: set[float] = set()
    kept = []
    for table in tables:
        if table[0] not in seen:
            seen.add(table[0])
            kept.append(table)
    return kept, len(tables) - len(kept)


def _pair_rate(tables: list[tuple]) -> float | None:
    """Samples per second from successive tables' stamps, where no accel/info gives it: the
    median over the pairs within GAP_TOLERANCE of the shortest time a sample (a gap only
    lengthens a pair's); None with no pair that moves forward."""
    per_sample = [(b[0] - a[0]) / len(a[1]) for a, b in itertools.pairwise(tables)
                  if b[0] > a[0]]
    if not per_sample:
        return None
    shortest = min(per_sample)
    return 1.0 / float(np.median([p for p in per_sample
                                  if p <= shortest * (1.0 + GAP_TOLERANCE)]))


def _gapless(tables: list[tuple], fs: float) -> tuple[list[tuple], str | None]:
    """The longest run of (stamp s, samples, channels) tables, in the order recorded, each
    starting where the one before ended (within GAP_TOLERANCE of a table at ``fs`` Hz),
    and, when that is not all of them, a warning naming the breaks and the stretch kept."""
    lengths = [len(t[1]) / fs for t in tables]
    jumps = [b[0] - a[0] - lengths[i] for i, (a, b) in enumerate(itertools.pairwise(tables))]
    breaks = [i + 1 for i, jump in enumerate(jumps) if abs(jump) > GAP_TOLERANCE * lengths[i]]
    if not breaks:
        return tables, None
    bounds = [0, *breaks, len(tables)]
    start, end = max(itertools.pairwise(bounds), key=lambda r: sum(lengths[r[0]:r[1]]))
    t0, first = tables[0][0], breaks[0]
    jump = jumps[first - 1]
    cause = "tables lost or a damaged chunk skipped" if jump > 0 else \
        "a step back in time: another run, or a clock set back"
    return tables[start:end], (
        f"{len(breaks)} break(s) in the accel tables' stamps (the first {jump:+.3f} s at "
        f"{tables[first][0] - t0:.3f} s into the recording: {cause}); analysed the longest "
        f"gapless stretch, {tables[start][0] - t0:.3f} to "
        f"{tables[end - 1][0] + lengths[end - 1] - t0:.3f} s ({sum(lengths[start:end]):.3f} "
        f"of {sum(lengths):.3f} s of samples)")


def _span_rate(tables: list[tuple]) -> float | None:
    """Samples per second of gapless tables (each stamped at its first sample): the samples
    before the last table over the time they span; None for one table."""
    span = tables[-1][0] - tables[0][0]
    return sum(len(t[1]) for t in tables[:-1]) / span if span > 0 else None


def load_bag(path: Path) -> Recording:
    """Read a recorded bag (directory or ``.mcap``): see the module docstring.

    Raises:
        RecordingError: no accelerometer topic, unusable tables or info, or no way to get fs;
            the message names the bag.
    """
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState, PointCloud2, TimeReference

    from rotor_sim.bag import BagError, BagReader
    from rotor_sim.nodes import sample_table

    try:
        with BagReader(path, strict=False) as reader:
            accel = _accel_topic(path, reader.topics, reader.problems)
            ns = accel[: -len("accel")]
            names = {
                accel: PointCloud2,
                f"{accel}/info": DiagnosticStatus,
                f"{ns}joint_states": JointState,
                f"{ns}once_per_rev": TimeReference,
            }
            tables, info, joints, pulses = [], {}, [], []
            for record in reader.messages(list(names)):
                msg = deserialize_message(record.data, names[record.topic])
                if record.topic == accel:
                    channels = tuple(f.name for f in msg.fields)
                    try:
                        values = sample_table.unpack(msg, channels)
                    except sample_table.SampleTableError as err:
                        raise RecordingError(f"{path}: {accel}: {err}") from None
                    keep = [i for i, name in enumerate(channels) if name != TACHO_FIELD]
                    stamp = sample_table.stamp_to_seconds(msg.header.stamp)
                    tables.append((stamp, values[:, keep], tuple(channels[i] for i in keep)))
                elif record.topic == f"{accel}/info":
                    info = {kv.key: kv.value for kv in msg.values}
                elif record.topic == f"{ns}joint_states":
                    if AXLE_JOINT in msg.name and len(msg.velocity) == len(msg.name):
                        rate = abs(msg.velocity[list(msg.name).index(AXLE_JOINT)])
                        if math.isfinite(rate) and rate > 0:
                            stamp = sample_table.stamp_to_seconds(msg.header.stamp)
                            joints.append((stamp, rate / (2 * math.pi)))
                else:
                    pulses.append(sample_table.stamp_to_seconds(msg.time_ref))
            problems = tuple(reader.problems)  # after reading: also the chunks skipped
    except BagError as err:  # named once: most name the file or directory at fault already
        message = str(err)
        raise RecordingError(message if str(path) in message else f"{path}: {message}") from None
    if not tables:  # what the reader could not read says why (a data file missing, say)
        raise RecordingError(f"{path}: no messages on {accel}"
                             + "".join(f"; {problem}" for problem in problems))
    if len({t[2] for t in tables}) != 1:
        raise RecordingError(f"{path}: {accel}: the tables' channels change during the bag")
    fs, bearing, gear = _info_values(path, info)
    tables, repeated = _unrepeated(tables)
    if repeated:
        problems += (f"{repeated} accel table(s) with the stamp of an earlier one dropped",)
    rate = fs or _pair_rate(tables)
    if rate is not None:
        tables, gaps = _gapless(tables, rate)
        problems += (gaps,) if gaps else ()
    if fs is None and rate is not None:
        fs = _span_rate(tables) or rate
    signal = checked_signal(path, np.concatenate([t[1] for t in tables]))
    speed = shaft_hz = None
    if fs is not None:
        times = tables[0][0] + np.arange(signal.shape[0]) / fs
        speed = _speed_per_sample(times, joints, pulses)
        shaft_hz = None if speed is None else float(speed.mean())
    metadata = {"topic": accel, "channels": ",".join(tables[0][2]), "t0_s": tables[0][0]}
    metadata.update({k: v for k, v in info.items() if not k.startswith(("bearing.", "gear."))})
    return Recording(
        path=path,
        signal=signal,
        fs=fs,
        shaft_hz=shaft_hz,
        shaft_speed_hz=speed,
        bearing=bearing,
        gear=gear,
        channels=tables[0][2],
        load_channel=channel_index(path, info.get("load_channel"), tables[0][2]),
        wheelset=True,
        unit="m/s^2",  # DESIGN.md §3, REP 103
        metadata=metadata,
        warnings=problems,
    )
