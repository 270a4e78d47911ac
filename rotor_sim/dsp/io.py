"""Reading a vibration recording from a file for offline analysis.

Formats, chosen by suffix:

- ``.npz``: the signal as ``signal`` or ``accel`` (samples,) or (samples, channels); the
  rate as ``fs`` or ``fs_hz`` (Hz); the speed as ``shaft_hz`` (Hz) or ``axle_speed_hz`` (Hz,
  one per sample); a bearing either in SI (``rollers``, ``roller_diameter`` m,
  ``pitch_diameter`` m, ``contact_angle`` rad) or as the CWRU files give it (``n_balls``,
  ``ball_diam_in``, ``pitch_diam_in``, ``contact_angle_deg``); a gear as ``pinion_teeth``,
  ``gear_teeth``; the channel names as ``channels`` and the one along the bearing load as
  ``load_channel``; the samples' unit as ``unit`` (a string). ``rotor-sim simulate`` writes
  the second set of names and ``unit`` m/s^2;
- ``.npy``: the signal array alone;
- ``.csv``: one numeric column (a non-numeric first line is taken as a header);
- ``.wav``: PCM or float; integer samples are scaled to [-1, 1), fs comes from the file;
- a bag directory (or one ``.mcap`` file) as ``rotor-sim record`` writes it (DESIGN.md §3-4):
  the accelerometer sample tables (``sensor_msgs/PointCloud2`` on ``<ns>/accel``, channels
  ``ax``, ``ay``, ``az``), fs and the bearing and gear from the latched ``<ns>/accel/info``
  (else fs from the tables' stamps), the axle speed from ``<ns>/joint_states`` (velocity of
  the ``axle`` joint, rad/s) or else from ``<ns>/once_per_rev`` pulses; the reader lives in
  :mod:`rotor_sim.bag.recording` (rclpy is needed for the messages), imported only then.

Rates and speeds a format does not carry come from the caller (``rotor-sim analyze --fs``).
A signal array has at most :data:`MAX_CHANNELS` columns: a wider one is refused (most likely
transposed: samples must be rows, channels columns).
:data:`LOADERS` maps a suffix (``"bag"`` for a directory) to its reader.
"""

import math
import warnings
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rotor_sim.dsp.errors import RecordingError, SignalError
from rotor_sim.dsp.findings import GearMesh
from rotor_sim.dsp.signals import as_channels
from rotor_sim.model.kinematics import BearingGeometry, GeometryError

INCH = 0.0254  # m
MAX_CHANNELS = 64  # columns of a signal array beyond which it is refused (a transposed array)


@dataclass(frozen=True)
class Recording:
    """A recording ready for :func:`rotor_sim.dsp.diagnose.analyse`.

    Attributes:
        path: the file it came from.
        signal: samples, shape (samples, channels), in the file's unit (e.g. g or m/s²).
        fs: sample rate, Hz, if the file gives it.
        shaft_hz: speed of the shaft carrying the bearing, Hz (the mean, when the file gives
            one value per sample).
        shaft_speed_hz: that speed at every sample, Hz, when the file gives it so.
        bearing: the bearing geometry, if the file gives it.
        gear: the gear pair, if the file gives it.
        channels: the channels' names, if the file gives them.
        load_channel: index of the channel along the bearing's radial load, if the file
            names it (``load_channel``; the bearing verdicts are judged there).
        wheelset: the shaft is a wheelset's axle (the file gives an axle speed:
            ``axle_speed_hz``, or a bag's axle joint), so wheel polygons apply.
        unit: the samples' unit, if the file gives it (a bag's tables are m/s^2).
        warnings: what the reader found wrong but could read past (a truncated WAV, the bag
            of a killed recorder).
        metadata: any other scalar fields of the file (label, load, ...).
    """

    path: Path
    signal: np.ndarray
    fs: float | None = None
    shaft_hz: float | None = None
    shaft_speed_hz: np.ndarray | None = None
    bearing: BearingGeometry | None = None
    gear: GearMesh | None = None
    channels: tuple[str, ...] | None = None
    load_channel: int | None = None
    wheelset: bool = False
    unit: str | None = None
    warnings: tuple[str, ...] = ()
    metadata: dict = field(default_factory=dict)


def checked_signal(path: Path, signal: np.ndarray) -> np.ndarray:
    """The signal as (samples, channels) float, or a RecordingError naming the file."""
    shape = np.shape(signal)
    if len(shape) == 2 and shape[1] > MAX_CHANNELS:
        hint = "; transposed? " if shape[0] < shape[1] else "; "
        raise RecordingError(f"{path}: a {shape[0]} x {shape[1]} array would be {shape[1]} "
                             f"channels, more than {MAX_CHANNELS}{hint}samples must be rows, "
                             "channels columns")
    try:
        return as_channels(signal).T
    except SignalError as err:
        raise RecordingError(f"{path}: {err}") from None


def channel_index(path: Path, name: object, channels: tuple[str, ...] | None) -> int | None:
    """Index of the channel ``name`` among ``channels`` (None when no name is given)."""
    if name is None:
        return None
    if channels is None or name not in channels:
        raise RecordingError(f"{path}: load_channel {name!r} is not one of the channels "
                             f"{list(channels or ())}")
    return channels.index(name)


def _scalar(value: np.ndarray) -> object:
    item = np.asarray(value)
    return item.item() if item.size == 1 else None


#: The fields of a recording that are one number or one string each.
SCALAR_FIELDS = ("fs", "fs_hz", "shaft_hz", "rollers", "roller_diameter", "pitch_diameter",
                 "contact_angle", "n_balls", "ball_diam_in", "pitch_diam_in",
                 "contact_angle_deg", "pinion_teeth", "gear_teeth", "load_channel", "unit")


def _whole(path: Path, fields: dict, key: str) -> int:
    """``fields[key]``, a whole number (a float one too, 14.0; 14.7 is refused, not cut)."""
    value = fields[key]
    whole = not isinstance(value, bool) and isinstance(value, (int, float)) \
        and math.isfinite(value) and value == int(value)
    if not whole:
        raise RecordingError(f"{path}: field {key} = {value!r} must be a whole number")
    return int(value)


def bearing_from(path: Path, fields: dict) -> BearingGeometry | None:
    """The bearing a recording's fields give (SI or CWRU's inches), its diameters within
    the transmission config's ranges (a diameter in mm is refused, as ``--bearing`` does)."""
    from rotor_sim.model.config import RollerBearingSpec, allowed_range

    try:
        if "rollers" in fields:
            count = _whole(path, fields, "rollers")
            roller, pitch = float(fields["roller_diameter"]), float(fields["pitch_diameter"])
            angle = float(fields.get("contact_angle", 0.0))
        elif "n_balls" in fields:
            count = _whole(path, fields, "n_balls")
            roller = float(fields["ball_diam_in"]) * INCH
            pitch = float(fields["pitch_diam_in"]) * INCH
            angle = math.radians(float(fields.get("contact_angle_deg", 0.0)))
        else:
            return None
        for key, value in (("roller_diameter", roller), ("pitch_diameter", pitch)):
            low, high = allowed_range(RollerBearingSpec, key)
            if not low <= value <= high:
                raise RecordingError(f"{path}: bearing {key} = {value:g} m: expected {low:g} "
                                     f"to {high:g} m")
        return BearingGeometry(count, roller, pitch, angle)
    except KeyError as err:
        raise RecordingError(f"{path}: bearing field {err} missing") from None
    except (GeometryError, TypeError, ValueError) as err:
        raise RecordingError(f"{path}: bearing geometry: {err}") from None


def _positive(path: Path, fields: dict, key: str) -> float | None:
    if key not in fields:
        return None
    value = fields[key]
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise RecordingError(f"{path}: field {key} = {value!r} must be a positive number")
    return float(value)


def _first(archive: np.lib.npyio.NpzFile, names: tuple[str, ...]) -> str | None:
    return next((name for name in names if name in archive.files), None)


def load_npz(path: Path) -> Recording:
    """Read an ``.npz`` recording (see the module docstring for its fields)."""
    with open(path, "rb") as handle:  # an unreadable file says so (is_zipfile says False)
        if not zipfile.is_zipfile(handle):  # else numpy takes it for a pickle and says so
            raise RecordingError(f"{path}: not an .npz archive (no zip structure)")
    with np.load(path, allow_pickle=False) as archive:
        key = _first(archive, ("signal", "accel"))
        if key is None:
            raise RecordingError(
                f"{path}: no 'signal' or 'accel' array "
                f"(fields: {', '.join(archive.files) or 'none'})"
            )
        signal = archive[key]
        wheelset = "axle_speed_hz" in archive.files
        speed = archive["axle_speed_hz"] if wheelset else None
        channels = tuple(str(c) for c in np.atleast_1d(archive["channels"])) \
            if "channels" in archive.files else None
        shapes = {k: archive[k].shape for k in SCALAR_FIELDS if k in archive.files}
        fields = {k: _scalar(archive[k]) for k in archive.files if k not in (key, "axle_speed_hz")}
    for name, shape in shapes.items():
        if math.prod(shape) != 1:
            raise RecordingError(f"{path}: field {name} must be one value, got shape {shape}")
    fields = {k: v for k, v in fields.items() if v is not None}
    rate_key = "fs" if "fs" in fields else "fs_hz"
    signal = checked_signal(path, signal)
    shaft_hz = _positive(path, fields, "shaft_hz")
    if speed is not None and "shaft_hz" not in fields:
        speed = np.asarray(speed, dtype=float).ravel()
        if speed.shape != (signal.shape[0],):
            raise RecordingError(
                f"{path}: axle_speed_hz must hold one speed per sample ({signal.shape[0]}), "
                f"got shape {speed.shape}")
        bad = int(np.count_nonzero(~(np.isfinite(speed) & (speed > 0))))
        if bad:
            raise RecordingError(f"{path}: axle_speed_hz holds {bad} NaN, infinite or "
                                 "non-positive values (a positive speed in Hz per sample)")
        shaft_hz = float(speed.mean())
    else:
        speed = None
    gear = None
    if "pinion_teeth" in fields and "gear_teeth" in fields:
        try:
            gear = GearMesh(_whole(path, fields, "pinion_teeth"),
                            _whole(path, fields, "gear_teeth"))
        except (SignalError, TypeError, ValueError) as err:
            raise RecordingError(f"{path}: gear: {err}") from None
    return Recording(
        path=path,
        signal=signal,
        fs=_positive(path, fields, rate_key),
        shaft_hz=shaft_hz,
        shaft_speed_hz=speed,
        bearing=bearing_from(path, fields),
        gear=gear,
        channels=channels,
        load_channel=channel_index(path, fields.get("load_channel"), channels),
        wheelset=wheelset,
        unit=str(fields["unit"]) if "unit" in fields else None,
        metadata=fields,
    )


def load_npy(path: Path) -> Recording:
    """Read a ``.npy`` array (samples,) or (samples, channels)."""
    with open(path, "rb") as handle:  # else numpy takes it for a pickle and says so
        if handle.read(len(np.lib.format.MAGIC_PREFIX)) != np.lib.format.MAGIC_PREFIX:
            raise RecordingError(f"{path}: not a .npy file (no NUMPY header)")
    return Recording(path=path, signal=checked_signal(path, np.load(path, allow_pickle=False)))


def load_csv(path: Path) -> Recording:
    """Read a one-column ``.csv`` (optionally with a header line)."""
    with path.open(encoding="utf-8", errors="replace") as handle:
        lines = [line.strip() for line in handle if line.strip()]
    if lines:
        try:
            float(lines[0].split(",")[0])
        except ValueError:
            lines = lines[1:]  # a header
    if not lines:
        raise RecordingError(f"{path}: no data rows")
    columns = {len(line.split(",")) for line in lines}
    if columns != {1}:
        raise RecordingError(
            f"{path}: expected one column, found rows with {sorted(columns)} columns"
        )
    try:
        values = np.array([float(line) for line in lines])
    except ValueError as err:
        raise RecordingError(f"{path}: not a number: {err}") from None
    return Recording(path=path, signal=checked_signal(path, values))


def load_wav(path: Path) -> Recording:
    """Read a ``.wav`` file; integer PCM is scaled to [-1, 1)."""
    from scipy.io import wavfile

    with open(path, "rb") as handle:
        head = handle.read(12)
    if head[:4] not in (b"RIFF", b"RIFX", b"RF64") or head[8:12] != b"WAVE":
        raise RecordingError(f"{path}: not a WAV file (no RIFF/WAVE header)")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", wavfile.WavFileWarning)
            fs, data = wavfile.read(path)
    except (ValueError, EOFError) as err:
        raise RecordingError(f"{path}: not a readable WAV file ({err})") from None
    except Exception:  # scipy's parser fails on damaged chunks in other ways too
        raise RecordingError(f"{path}: not a readable WAV file (its fmt or data chunk "
                             "does not parse)") from None
    if data.dtype.kind in "iu":
        info = np.iinfo(data.dtype)
        data = (data.astype(np.float64) - (info.max + 1 + info.min) / 2) / (
            (info.max + 1 - info.min) / 2
        )
    return Recording(path=path, signal=checked_signal(path, data), fs=float(fs),
                     warnings=tuple(f"{path}: {w.message}" for w in caught
                                    if issubclass(w.category, wavfile.WavFileWarning)))


def _load_bag(path: Path) -> "Recording":
    """A bag directory or ``.mcap``: read by :mod:`rotor_sim.bag.recording` (which needs
    rclpy for the messages, so it is imported only here)."""
    from rotor_sim.bag.recording import load_bag

    return load_bag(path)


#: Reader for each file suffix; ``"bag"`` reads a bag directory.
LOADERS: dict[str, Callable[[Path], Recording]] = {
    ".npz": load_npz,
    ".npy": load_npy,
    ".csv": load_csv,
    ".wav": load_wav,
    ".mcap": _load_bag,
    "bag": _load_bag,
}


def load_recording(path: str | Path) -> Recording:
    """Read a recording, choosing the reader by suffix.

    Raises:
        RecordingError: missing or unreadable file, unknown format, or a signal that is
            empty, not finite or wrongly shaped; the message names the file.
    """
    path = Path(path)
    if not (path.is_file() or path.is_dir()):
        raise RecordingError(f"{path}: no such file or bag directory")
    loader = LOADERS["bag"] if path.is_dir() else LOADERS.get(path.suffix.lower())
    if loader is None:
        raise RecordingError(
            f"{path}: unknown format '{path.suffix}' (readable: {', '.join(LOADERS)})"
        )
    try:
        return loader(path)
    except RecordingError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise RecordingError(f"{path}: cannot read as {path.suffix}: {err}") from None
