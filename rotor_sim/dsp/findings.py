"""What a verdict says: the component names, levels, the diagnosis settings and one
:class:`Finding` per component.

The names are :data:`rotor_sim.model.kinematics.COMPONENTS`, the simulator's ground truth's
too, and the fault frequencies come from the model's kinematics
(:func:`characteristic_frequencies`), so a finding and the truth it is checked against agree.
"""

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.line_evidence import MIN_LINE_BINS
from rotor_sim.model.kinematics import (
    COMPONENTS,
    BearingGeometry,
    bearing_frequencies,
    mesh_frequency,
)

GEAR, OUTER, INNER, ROLLING, CAGE, POLYGON = COMPONENTS
BEARING_COMPONENTS = (OUTER, INNER, ROLLING, CAGE)
#: Wheel polygon orders looked for on a wheelset unless told otherwise (the diagnostics
#: node, the demo, ``rotor-sim analyze`` of a recording that gives an axle speed, the
#: synthetic matrix): out-of-round 1-3 (the seed's case) and the 20-24 high-speed wheels
#: develop (DESIGN.md §6), from 18.
WHEEL_POLYGON_ORDERS = (1, 2, 3, *range(18, 25))


class Level(IntEnum):
    """Alarm levels, numbered as ``diagnostic_msgs/DiagnosticStatus`` numbers them."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class GearMesh:
    """A gear pair: the pinion drives the gear on the axle (the bearing's shaft).

    Attributes:
        pinion_teeth: teeth on the pinion, z1.
        gear_teeth: teeth on the axle gear, z2.
    """

    pinion_teeth: int
    gear_teeth: int

    def __post_init__(self) -> None:
        if self.pinion_teeth < 1 or self.gear_teeth < 1:
            raise SignalError(
                f"gear teeth = {self.pinion_teeth}, {self.gear_teeth}: both must be >= 1"
            )

    def pinion_hz(self, axle_hz: float) -> float:
        """Pinion speed, Hz, for an axle speed in Hz."""
        return axle_hz * self.gear_teeth / self.pinion_teeth


#: The finest band-bank level taken (4096 bands).
MAX_LEVEL = 12


@dataclass(frozen=True)
class DiagnosisConfig:
    """What to look for and how sure to be.

    Attributes:
        bearing: geometry of the bearing on the shaft whose speed is given; None skips bearings.
        gear: the gear pair, or None.
        polygon_orders: wheel polygon orders N to look for at N x axle speed (empty: none).
        slip: fractional tolerance on bearing frequencies (rollers slip 1-2 %).
        harmonics: harmonics of each bearing frequency used as evidence.
        detect_db: margin over the noise floor that counts as detected, dB.
        search_excess_db: a bearing comb counts as detected only this far over the noise
            quantile of its averages (``false_alarm``), dB: the largest of the bins, bands
            and slip searched stands over a single bin's quantile. 0: the quantile itself.
        fundamental_db: least margin of the fault frequency's own line, dB.
        error_db: margin that raises ERROR rather than WARN for a component detected at
            ``detect_db``, dB; one detected at a threshold of its own (gear, polygon, few
            averages) rises to ERROR ``error_db - detect_db`` over that.
        segment_s: Welch segment length, s (resolution 1/segment_s Hz); None: at least 1 s
            and long enough for the lowest characteristic frequency (see
            :func:`~rotor_sim.dsp.diagnose.segment_length`).
        max_level: finest kurtogram level of the band bank (2**max_level bands), or deeper
            at rates above 25.6 kHz (``finest_band_hz``).
        finest_band_hz: the bank goes deeper than ``max_level`` where its finest bands
            would be wider than this, Hz (:func:`~rotor_sim.dsp.bearing_findings.bank_level`):
            at rates above 25.6 kHz, whose level 2 is 3.2 kHz wide, so a 48 kHz recording
            is offered bands 2-3 kHz wide (level 3), as 12 and 25.6 kHz ones are 1.5-3.2 kHz
            wide. None: ``max_level`` alone (``max_level=0``: the whole band only).
        sideband_orders: sidebands ±n·f_shaft, n = 1..sideband_orders, around each mesh
            harmonic: the family a localized tooth fault fills (the gear verdict's evidence).
        sideband_detect_db: least margin of the sideband family's TSA energy over its noise
            share that counts as a gear fault, dB (calibrated on healthy synthetic windows:
            see :func:`~rotor_sim.dsp.synchronous.gear_finding`).
        preprocessing: removals of the deterministic part the envelope bank uses
            (``cpw``, ``sync``, or ``raw`` for none).
        line_removal_db: before CPW, the discrete lines of the window's spectrum standing
            this far over their neighbourhood are cut to it
            (:func:`~rotor_sim.dsp.prewhiten.remove_discrete_lines`); None: not. Resolved
            finer than the Welch segments, a line fills a segment's bin, which CPW alone
            keeps coherent at the floor's level: a healthy bearing's roller passage
            modulating a strong wheel order or mesh load alarmed as a bearing fault
            (``benchmarks/detection.py``). ``sync`` and ``raw`` keep the lines.
        band_selection: ``evidence`` (the tree's band where the fault lines stand out most)
            or ``kurtogram`` (each channel's fast-kurtogram band, Antoni 2007).
        false_alarm: chance that one noise bin stands ``margin`` above its floor; with few
            averages (a single 1 s window) this, not ``detect_db``, sets the threshold
            (see :func:`~rotor_sim.dsp.bearing_findings.noise_margin_db`).
        bearing_channels: indices of the channels the bearing verdicts are judged on (None:
            all). Bearing monitoring reads the radial direction of the load zone (ISO
            13373-1 and the bearing makers' guides: the accelerometer "in the load zone"):
            there a race or roller defect's impacts are strongest, while a healthy bearing's
            varying compliance (rollers entering and leaving the load zone; Sunnersjö, JSV
            58 (1978)) modulates the stiffness across the load most. On the simulated axle
            box that is the vertical channel: with all three channels 47 of 100 healthy
            windows alarmed on the outer race (the longitudinal channel), with the vertical
            one none (``benchmarks/detection.py``).
    """

    bearing: BearingGeometry | None = None
    gear: GearMesh | None = None
    polygon_orders: tuple[int, ...] = ()
    slip: float = 0.015
    harmonics: int = 3
    detect_db: float = 6.0
    search_excess_db: float = 0.0
    fundamental_db: float = 6.0
    error_db: float = 12.0
    segment_s: float | None = None
    max_level: int = 2
    finest_band_hz: float | None = 3200.0
    sideband_orders: int = 10
    sideband_detect_db: float = 11.0
    preprocessing: tuple[str, ...] = ("cpw",)
    line_removal_db: float | None = 10.0
    band_selection: str = "evidence"
    false_alarm: float = 1e-4
    bearing_channels: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.band_selection not in ("evidence", "kurtogram"):
            raise SignalError(
                f"band_selection = {self.band_selection!r}: allowed are 'evidence', 'kurtogram'"
            )
        checks = {
            "slip": (self.slip, 0.0, 0.1),
            "false_alarm": (self.false_alarm, 0.0, 0.5),
            "harmonics": (self.harmonics, 0.5, 20),
            "max_level": (self.max_level, -0.5, MAX_LEVEL),
        }
        for name, (value, low, high) in checks.items():
            if not low < value <= high:
                raise SignalError(f"{name} = {value!r}: must lie in ({low}, {high}]")
        if not 0.0 <= self.search_excess_db <= 20.0:
            raise SignalError(f"search_excess_db = {self.search_excess_db!r}: must lie in "
                              "[0, 20] dB")
        if self.line_removal_db is not None and not 3.0 <= self.line_removal_db <= 40.0:
            raise SignalError(
                f"line_removal_db = {self.line_removal_db!r}: must lie in [3, 40] dB (or None)"
            )
        if self.finest_band_hz is not None and not 10.0 <= self.finest_band_hz <= 1e6:
            raise SignalError(f"finest_band_hz = {self.finest_band_hz!r}: must lie in "
                              "[10, 1e6] Hz (or None)")
        if self.segment_s is not None and not self.segment_s > 0:
            raise SignalError(f"segment_s = {self.segment_s!r}: must be positive (or None)")
        if any(int(n) != n or n < 1 for n in self.polygon_orders):
            raise SignalError(f"polygon_orders = {self.polygon_orders}: whole numbers >= 1")
        if self.bearing_channels is not None and (
            not self.bearing_channels or any(int(c) != c or c < 0 for c in self.bearing_channels)
        ):
            raise SignalError(
                f"bearing_channels = {self.bearing_channels}: channel indices >= 0 (or None)"
            )

    def components(self) -> tuple[str, ...]:
        """The components this configuration can give a verdict on, in COMPONENTS order."""
        wanted = set()
        if self.bearing is not None:
            wanted.update(BEARING_COMPONENTS)
        if self.gear is not None:
            wanted.add(GEAR)
        if self.polygon_orders:
            wanted.add(POLYGON)
        return tuple(c for c in COMPONENTS if c in wanted)


@dataclass(frozen=True)
class Finding:
    """The verdict on one component for one window or recording.

    Attributes:
        component: one of ``COMPONENTS``.
        detected: margin_db >= threshold_db (and, for a bearing, the fault line itself
            stands out by the fundamental threshold).
        frequency_hz: the characteristic frequency, Hz: the line found, within tolerance of
            ``expected_hz`` (the strongest candidate even when not detected; the tolerance
            is ``slip`` of the frequency: the bins a line within it can peak in); for the gear,
            the mesh frequency, whose sidebands hold the evidence.
        expected_hz: the characteristic frequency from geometry and speed, Hz: for the
            rolling element 2·BSF (a roller's defect strikes both races), for the wheel
            polygon N x axle speed of the strongest order N (named in ``method``).
        sideband_hz: spacing of the sidebands in ``sidebands_db``, Hz: the shaft speed
            (BPFI), FTF (2·BSF), the speed of the shaft whose synchronous average holds
            the evidence (gear: the pinion or the axle); None where there are none.
        margin_db: evidence over the local noise floor, dB (see
            :mod:`rotor_sim.dsp.bearing_findings`, :mod:`rotor_sim.dsp.synchronous`).
        level: OK / WARN / ERROR for this window alone (see
            :class:`~rotor_sim.dsp.diagnose.LevelTracker`).
        threshold_db: the margin that counts as detected for this window (``detect_db``, or
            more with few averages: :func:`~rotor_sim.dsp.bearing_findings.thresholds_db`).
        fundamental_threshold_db: what the fault frequency's own line (the first of
            ``harmonics_db``) must reach besides (bearings; NaN elsewhere).
        harmonics_db: margin of each harmonic used, dB (bearings); of each channel's sideband
            family or single order, whichever was reported (gear); of each polygon order's
            line (wheel); -inf where none found.
        sidebands_db: margins of the sidebands, dB: BPFI ± shaft, 2·BSF ± FTF (reported, not
            required), or the gear's mesh sidebands h·f_m ± n·f_shaft in the spectrum.
        band_hz: demodulation band used, Hz (None for spectrum-based components).
        method: ``cpw``, ``sync``, ``raw``, ``synchronous average`` (the gear's sideband
            family), ``synchronous average, order N`` (the gear's single sideband order N
            of ``sideband_hz``, or the polygon's strongest order N) or ``spectrum``.
        channel: the channel the evidence came from.
    """

    component: str
    detected: bool
    frequency_hz: float
    expected_hz: float
    margin_db: float
    level: Level = Level.OK
    threshold_db: float = float("nan")
    harmonics_db: tuple[float, ...] = ()
    sidebands_db: tuple[float, ...] = ()
    band_hz: tuple[float, float] | None = None
    method: str = ""
    channel: int = 0
    sideband_hz: float | None = None
    fundamental_threshold_db: float = float("nan")

    @property
    def fault_line_db(self) -> float:
        """Margin of the fault frequency's own line (the first of ``harmonics_db``), dB;
        NaN where there is none."""
        return self.harmonics_db[0] if self.harmonics_db else math.nan

    @property
    def judged(self) -> bool:
        """False for a component the window could not judge (:func:`unresolved`)."""
        return not self.method.startswith(UNRESOLVED)

    def as_dict(self) -> dict:
        """JSON-ready form (the keys of ``rotor-sim analyze --json``); no line found is None."""

        def number(value: float, digits: int) -> float | None:
            return round(float(value), digits) if np.isfinite(value) else None

        return {
            "component": self.component,
            "detected": bool(self.detected),
            "frequency_hz": number(self.frequency_hz, 3),
            "expected_hz": number(self.expected_hz, 3),
            "margin_db": number(self.margin_db, 2),
            "level": self.level.name,
            "threshold_db": number(self.threshold_db, 2),
            "harmonics_db": [number(m, 2) for m in self.harmonics_db],
            "sidebands_db": [number(m, 2) for m in self.sidebands_db],
            "band_hz": None if self.band_hz is None else [round(b, 1) for b in self.band_hz],
            "method": self.method,
            "judged": self.judged,
            "channel": int(self.channel),
            "sideband_hz": None if self.sideband_hz is None else number(self.sideband_hz, 3),
            "fundamental_threshold_db": number(self.fundamental_threshold_db, 2),
        }


def characteristic_frequencies(config: DiagnosisConfig, shaft_hz: float) -> dict[str, float]:
    """Fundamental fault frequency of each configured component, Hz.

    Uses :mod:`rotor_sim.model.kinematics`. The rolling element's is 2·BSF (a defect strikes
    both races); the gear's is the mesh frequency; the polygon's is the lowest order's line.
    """
    out: dict[str, float] = {}
    if config.bearing is not None:
        f = bearing_frequencies(config.bearing, shaft_hz)
        out.update({OUTER: f.bpfo, INNER: f.bpfi, ROLLING: 2.0 * f.bsf, CAGE: f.ftf})
    if config.gear is not None:
        out[GEAR] = mesh_frequency(config.gear.gear_teeth, shaft_hz)
    if config.polygon_orders:
        out[POLYGON] = min(config.polygon_orders) * shaft_hz
    return out


def error_threshold_db(threshold_db: float, config: DiagnosisConfig) -> float:
    """Margin that makes a component detected at ``threshold_db`` an ERROR, dB."""
    return threshold_db + config.error_db - config.detect_db


def level_for(margin_db: float, detected: bool, threshold_db: float,
              config: DiagnosisConfig) -> Level:
    """One window's level: OK, WARN when detected, ERROR well over the threshold."""
    if not detected:
        return Level.OK
    return Level.ERROR if margin_db >= error_threshold_db(threshold_db, config) else Level.WARN


#: How the ``method`` of a component the window cannot judge begins.
UNRESOLVED = "unresolved: needs "


def unresolved(component: str, expected_hz: float, needs: str) -> Finding:
    """A component the window cannot judge (``needs``: what it lacks, e.g. length)."""
    return Finding(
        component=component,
        detected=False,
        frequency_hz=expected_hz,
        expected_hz=expected_hz,
        margin_db=float("nan"),
        method=UNRESOLVED + needs,
    )


def too_short(component: str, expected_hz: float, df: float) -> Finding:
    """A component whose line is too close to 0 Hz at this resolution to be judged."""
    return unresolved(component, expected_hz, f"segments of {MIN_LINE_BINS / expected_hz:.2f} "
                                                f"s, has {1.0 / df:.2f} s")


def verdict(findings: list[Finding]) -> list[str]:
    """Names of the components detected, in COMPONENTS order (empty: healthy)."""
    return [f.component for f in findings if f.detected]
