"""``rotor-sim analyze PATH``: fault verdicts for a recorded file (see rotor_sim.dsp)."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the DSP is imported when a command runs, not at start-up
    from rotor_sim.dsp.diagnose import Analysis
    from rotor_sim.dsp.findings import DiagnosisConfig, Finding, GearMesh
    from rotor_sim.dsp.io import Recording
    from rotor_sim.model.kinematics import BearingGeometry


BEARING_FORM = "rollers=N,roller_diameter=M,pitch_diameter=M,contact_angle=DEG"
GEAR_FORM = "teeth=Z1,Z2"


class UsageError(ValueError):
    """A command-line value that does not have its allowed form."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rotor-sim analyze``; values are checked in :func:`run` (one-line errors)."""
    parser.add_argument(
        "path", help="recording: bag directory or .mcap, .npz, .npy, one-column .csv or .wav"
    )
    parser.add_argument("--fs", metavar="HZ", help="sample rate, Hz (overrides the file's)")
    parser.add_argument(
        "--shaft-hz", metavar="HZ", help="speed of the shaft carrying the bearing, Hz"
    )
    parser.add_argument("--bearing", metavar=BEARING_FORM,
                        help="bearing geometry: diameters in m, contact angle in degrees "
                        "(default 0)")
    parser.add_argument(
        "--gear", metavar=GEAR_FORM, help="pinion and axle-gear teeth (the pinion drives)"
    )
    parser.add_argument(
        "--polygon-orders", metavar="N,N,...",
        help="wheel polygon orders to look for, or none (default: 1-3 and 18-24 when the "
        "recording gives an axle speed, as rotor-sim's do; none otherwise)")
    parser.add_argument(
        "--preprocessing", metavar="M,M,...",
        help="removals of the deterministic part before the envelope: cpw (cepstral "
        "pre-whitening, default), sync (the shaft harmonics notched: keeps a strictly "
        "periodic impact train, as a signal generator makes, which cpw takes for lines; on "
        "real recordings it names wrong components), raw (none); several are each tried")
    parser.add_argument(
        "--bearing-channel", metavar="NAME|N",
        help="channel the bearings are judged on, the one along their load: a name the file "
        "gives (az) or an index from 0 (default: the file's load_channel, else every channel)")
    parser.add_argument("--json", action="store_true",
                        help="print the findings as JSON (margins in dB: 10·log10 of a power "
                        "ratio over the local noise floor)")
    parser.add_argument("--plot", metavar="OUT.png", help="write spectrum and envelope spectrum")


def _positive(option: str, text: str, high: float, hint: str = "") -> float:
    """``text`` as a number in (0, high] Hz, else a UsageError naming ``option`` and the
    range (``hint`` ending it for a value above ``high``)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value <= high:
        raise UsageError(f"{option} {text!r}: expected a number above 0 and at most "
                         f"{high:g} Hz{hint if value > high else ''}")
    return value


def _within(option: str, text: str, allowed: tuple[float, float], unit: str = "") -> float:
    """``text`` as a number in the closed range ``allowed`` (in ``unit``), else a UsageError
    naming ``option`` and the range."""
    low, high = allowed
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not low <= value <= high:
        raise UsageError(f"{option}={text!r}: expected {low:g} to {high:g}{unit} (the range "
                         "the transmission config allows)")
    return value


def _pairs(option: str, text: str, keys: tuple[str, ...], form: str) -> dict[str, str]:
    """``key=value,...`` of ``option`` as a dict; an item without ``=``, a key not among
    ``keys`` or one given twice is refused, named."""
    pairs = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        problem = "no '='" if not sep else f"unknown key {key!r} (keys: {', '.join(keys)})" \
            if key not in keys else f"{key} given twice" if key in pairs else None
        if problem:
            raise UsageError(f"{option} {text!r}: {problem}; expected {form}")
        pairs[key] = value.strip()
    return pairs


def parse_bearing(text: str) -> BearingGeometry:
    """``rollers=N,roller_diameter=M,pitch_diameter=M[,contact_angle=DEG]`` → BearingGeometry."""
    from rotor_sim.model.config import RollerBearingSpec, allowed_range
    from rotor_sim.model.kinematics import BearingGeometry, GeometryError

    keys = ("rollers", "roller_diameter", "pitch_diameter", "contact_angle")
    pairs = _pairs("--bearing", text, keys, BEARING_FORM)
    missing = [k for k in keys[:3] if k not in pairs]
    if missing:
        raise UsageError(f"--bearing {text!r}: missing {', '.join(missing)}; form {BEARING_FORM}")
    rollers = pairs["rollers"]
    if not rollers.isdecimal():
        raise UsageError(f"--bearing rollers={rollers!r}: expected a whole number >= 3")
    roller, pitch = (_within(f"--bearing {key}", pairs[key], allowed_range(RollerBearingSpec, key),
                             " m") for key in ("roller_diameter", "pitch_diameter"))
    angle = pairs.get("contact_angle", "0")
    try:
        degrees = float(angle)
    except ValueError:
        degrees = math.nan
    if not 0.0 <= degrees < 90.0:
        raise UsageError(f"--bearing contact_angle={angle!r}: expected degrees in [0, 90)")
    try:
        return BearingGeometry(int(rollers), roller, pitch, math.radians(degrees))
    except GeometryError as err:
        raise UsageError(f"--bearing: {err}") from None


def parse_gear(text: str) -> GearMesh:
    """``teeth=Z1,Z2`` → GearMesh (Z1 on the pinion, Z2 on the axle gear)."""
    from rotor_sim.dsp.findings import GearMesh
    from rotor_sim.model.config import Gear, allowed_range

    key, sep, value = text.partition("=")
    teeth = value.split(",")
    if (
        key.strip() != "teeth"
        or not sep
        or len(teeth) != 2
        or not all(t.strip().isdecimal() and int(t) > 0 for t in teeth)
    ):
        raise UsageError(f"--gear {text!r}: expected {GEAR_FORM} (whole numbers > 0)")
    pinion, gear = (int(_within("--gear teeth", t, allowed_range(Gear, "teeth"))) for t in teeth)
    return GearMesh(pinion, gear)


def parse_channel(text: str, names: tuple[str, ...] | None, channels: int) -> int:
    """``--bearing-channel NAME|N`` -> channel index, checked against the recording's
    channel names and count."""
    if names and text in names:
        return names.index(text)
    try:
        index = int(text, 10)
    except ValueError:
        index = -1
    if not 0 <= index < channels:
        known = f"one of {', '.join(names)} or " if names else ""
        raise UsageError(f"--bearing-channel {text!r}: expected {known}an index 0 to "
                         f"{channels - 1} (the recording has {channels} channel(s))")
    return index


def parse_orders(text: str) -> tuple[int, ...]:
    """``N,N,...`` → polygon orders; ``none`` → none."""
    if text.strip().lower() == "none":
        return ()
    items = [t.strip() for t in text.split(",")]
    if not items or not all(t.isdecimal() and int(t) > 0 for t in items):
        raise UsageError(f"--polygon-orders {text!r}: expected N,N,... (whole numbers > 0) "
                         "or none")
    return tuple(int(t) for t in items)


def _finding_json(finding: Finding, channels: tuple[str, ...] | None) -> dict:
    """A finding as ``--json`` prints it: its channel's name beside its index, as the
    diagnostics node's KeyValues carry it, and neither for a component not judged."""
    out = finding.as_dict()
    judged = finding.judged
    out["channel_name"] = channels[finding.channel] if judged and channels else None
    if not judged:
        out["channel"] = None
    return out


PREPROCESSING = ("cpw", "sync", "raw")


def parse_preprocessing(text: str) -> tuple[str, ...]:
    """``M,M,...`` of :data:`PREPROCESSING` → the envelope bank's pre-processings."""
    items = tuple(t.strip().lower() for t in text.split(","))
    if not all(t in PREPROCESSING for t in items) or len(set(items)) != len(items):
        raise UsageError(f"--preprocessing {text!r}: expected one or more of "
                         f"{', '.join(PREPROCESSING)}, each once (e.g. cpw,sync)")
    return items


#: What each component's expected frequency is (the polygon's order N comes from its method).
LINE_NAMES = {"gear": "mesh", "bearing_outer_race": "BPFO", "bearing_inner_race": "BPFI",
              "bearing_rolling_element": "2xBSF", "bearing_cage": "FTF"}


def _line_name(f: Finding) -> str:
    order = re.search(r"order (\d+)", f.method)
    return LINE_NAMES.get(f.component) or (f"{order[1]} x axle" if order else "N x axle")


def _report(findings: list[Finding], path: Path, fs: float, shaft_hz: float) -> str:
    lines = [f"{path}: fs {fs:g} Hz, shaft {shaft_hz:.4f} Hz"]
    lines.append(f"{'component':<24} {'line':<10} {'detected':<8} {'f Hz':>9} {'expected':>9} "
                 f"{'margin dB':>9} {'needs dB':>8}  method")
    for f in findings:
        judged = f"{f.margin_db:9.1f} {f.threshold_db:8.1f}  {f.method}" if f.judged else \
            f"  {f.method}"
        lines.append(
            f"{f.component:<24} {_line_name(f):<10} {'yes' if f.detected else 'no':<8} "
            f"{f.frequency_hz:9.2f} {f.expected_hz:9.2f} {judged}"
        )
    detected = [f.component for f in findings if f.detected]
    unjudged = [f.component for f in findings if not f.judged]
    if len(unjudged) == len(findings):
        lines.append("verdict: none (no component could be judged)")
    else:
        lines.append("verdict: " + (", ".join(detected) if detected else
                                    "healthy (nothing detected)")
                     + (f"; not judged: {', '.join(unjudged)}" if unjudged else ""))
    return "\n".join(lines)


def plot(analysis: Analysis, config: DiagnosisConfig, out_path: str,
         unit: str | None = None) -> None:
    """Spectrum and envelope spectrum with the fault frequencies from geometry and speed
    marked (``config.harmonics`` of each; solid where detected), written to ``out_path``.

    ``unit``: the samples' unit, if known. The spectrum is the peak amplitude of a sinusoid
    (Hann, Welch-averaged), the envelope spectrum the squared envelope's lines over its mean
    (:meth:`~rotor_sim.dsp.diagnose.Analysis.envelope_spectrum`, no unit).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rotor_sim.dsp.findings import BEARING_COMPONENTS

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7), constrained_layout=True)
    findings = {f.component: f for f in analysis.findings}
    channel = next((f.channel for f in analysis.findings if f.detected),
                   config.bearing_channels[0] if config.bearing_channels else 0)
    spectrum = np.sqrt(analysis.spectrum[channel])
    top.semilogy(np.arange(spectrum.size) * analysis.spectrum_df, spectrum, lw=0.6, color="0.2")
    shown = unit or "the recording's unit"
    top.set(xlabel="frequency, Hz", ylabel=f"peak amplitude, {shown}",
            title=f"spectrum, channel {channel}")
    colours = dict(zip(findings, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    marks = {}
    if config.gear is not None:
        marks["gear"] = [h * findings["gear"].expected_hz for h in range(1, config.harmonics + 1)]
    if config.polygon_orders:
        marks["wheel_polygon"] = [n * analysis.shaft_hz for n in config.polygon_orders]
    for name, lines in marks.items():
        for i, line in enumerate(lines):
            top.axvline(line, color=colours[name], ls="--", lw=0.8, label=None if i else name)
    envelope = analysis.envelope_spectrum()
    if envelope is not None:
        freqs, amplitude, chosen = envelope
        bottom.plot(freqs, amplitude, lw=0.7, color="0.2")
        for f in (findings[c] for c in BEARING_COMPONENTS if c in findings):
            if f.band_hz is None:
                continue  # unresolved at this resolution
            for h in range(1, config.harmonics + 1):
                bottom.axvline(
                    h * f.expected_hz,
                    color=colours[f.component],
                    ls="-" if f.detected else ":",
                    lw=0.9,
                    label=f"{f.component} ({f.margin_db:.1f} dB)" if h == 1 else None,
                )
        low, high = chosen.band_hz
        bottom.set(
            xlabel="frequency, Hz",
            ylabel="squared envelope / its mean",
            title=f"envelope spectrum, band {low:.0f}-{high:.0f} Hz ({chosen.method}), "
            f"channel {chosen.channel}",
        )
        bottom.legend(fontsize=8, loc="upper right")
    else:
        bottom.set_visible(False)
    if top.get_legend_handles_labels()[0]:
        top.legend(fontsize=8, loc="upper right")
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def recording_config(recording: Recording, bearing: BearingGeometry | None = None,
                     gear: GearMesh | None = None, orders: tuple[int, ...] | None = None,
                     channel: int | None = None,
                     preprocessing: tuple[str, ...] | None = None) -> DiagnosisConfig:
    """What ``rotor-sim analyze`` looks for in a recording, unless given: its own bearing
    and gear, the wheel polygon orders on a wheelset, the bearings on its load channel,
    after the default pre-processing."""
    from rotor_sim.dsp.findings import WHEEL_POLYGON_ORDERS, DiagnosisConfig

    if orders is None:
        orders = WHEEL_POLYGON_ORDERS if recording.wheelset else ()
    channel = recording.load_channel if channel is None else channel
    config = DiagnosisConfig(bearing=bearing or recording.bearing, gear=gear or recording.gear,
                             polygon_orders=orders,
                             bearing_channels=None if channel is None else (channel,))
    return config if preprocessing is None else replace(config, preprocessing=preprocessing)


def analyse_recording(recording: Recording) -> tuple[Analysis, DiagnosisConfig]:
    """``rotor-sim analyze``'s analysis of a recording that gives its rate, speed and
    geometry (a bag or a simulated ``.npz``), and the configuration it used."""
    from rotor_sim.dsp.diagnose import analyse_tracked

    config = recording_config(recording)
    speed = recording.shaft_speed_hz if recording.shaft_speed_hz is not None else \
        recording.shaft_hz
    return analyse_tracked(recording.signal, recording.fs, config, speed), config


def run(args: argparse.Namespace) -> int:
    """Analyse ``args.path``; 0 on success, 1 for an unreadable recording, 2 for bad options."""
    from rotor_sim.commands.common import IMAGE_SUFFIXES, check_output
    from rotor_sim.dsp.diagnose import analyse_tracked
    from rotor_sim.dsp.errors import SignalError
    from rotor_sim.dsp.findings import verdict
    from rotor_sim.dsp.io import load_recording
    from rotor_sim.dsp.signals import MAX_RATE_HZ, MAX_SHAFT_HZ, SHAFT_HINT

    def fail(code: int, message: str) -> int:
        print(f"rotor-sim analyze: error: {message}", file=sys.stderr)
        return code

    try:
        fs = None if args.fs is None else _positive("--fs", args.fs, MAX_RATE_HZ)
        shaft = None if args.shaft_hz is None else _positive("--shaft-hz", args.shaft_hz,
                                                             MAX_SHAFT_HZ, SHAFT_HINT)
        bearing = None if args.bearing is None else parse_bearing(args.bearing)
        gear = None if args.gear is None else parse_gear(args.gear)
        orders = None if args.polygon_orders is None else parse_orders(args.polygon_orders)
        preprocessing = None if args.preprocessing is None else \
            parse_preprocessing(args.preprocessing)
    except UsageError as err:
        return fail(2, str(err))
    if args.plot and (problem := check_output("--plot", Path(args.plot), IMAGE_SUFFIXES)):
        return fail(2, problem)
    try:
        recording = load_recording(args.path)
    except SignalError as err:
        return fail(1, str(err))
    warnings = list(recording.warnings)
    if preprocessing is not None and set(preprocessing) != {"cpw"}:
        warnings.append(f"--preprocessing {','.join(preprocessing)}: meant for test signals; "
                        "sync and raw keep a real machine's discrete lines (on 9 of the 13 "
                        "CWRU records cpw,sync names a wrong or an extra component)")
    for option, given, own, unit in (("--fs", fs, recording.fs, "Hz"),
                                      ("--shaft-hz", shaft, recording.shaft_hz, "Hz")):
        if given is not None and own is not None and abs(given - own) > 1e-3 * own:
            warnings.append(f"{option} {given:g} {unit} overrides the {own:g} {unit} "
                            f"{args.path} gives")
    for warning in warnings:
        print(f"rotor-sim analyze: warning: {warning}", file=sys.stderr)
    fs = fs or recording.fs
    speed = shaft if shaft is not None else recording.shaft_speed_hz
    shaft = shaft or recording.shaft_hz
    if speed is None:
        speed = shaft
    if fs is None:
        return fail(2, f"--fs HZ is needed: {args.path} does not give its sample rate")
    if shaft is None:
        return fail(2, f"--shaft-hz HZ is needed: {args.path} does not give the shaft speed")
    channel = None
    if args.bearing_channel is not None:
        try:
            channel = parse_channel(args.bearing_channel, recording.channels,
                                    recording.signal.shape[1])
        except UsageError as err:
            return fail(2, str(err))
    config = recording_config(recording, bearing, gear, orders, channel, preprocessing)
    if not config.components():
        return fail(2, f"--bearing {BEARING_FORM} (or --gear {GEAR_FORM}) is needed")
    try:
        analysis = analyse_tracked(recording.signal, fs, config, speed)
    except SignalError as err:
        fs_from = "--fs" if args.fs is not None else "the recording"
        shaft_from = "--shaft-hz" if args.shaft_hz is not None else "the recording"
        return fail(1, f"{args.path}: {err} (fs {fs:g} Hz from {fs_from}, shaft {shaft:g} Hz "
                    f"from {shaft_from})")
    if args.json:
        out = {
            "path": str(args.path),
            "fs_hz": fs,
            "shaft_hz": shaft,
            "seconds": recording.signal.shape[0] / fs,
            "warnings": warnings,
            "verdict": verdict(analysis.findings),
            "not_judged": [f.component for f in analysis.findings if not f.judged],
            "findings": [_finding_json(f, recording.channels) for f in analysis.findings],
        }
        print(json.dumps(out, indent=2))
    else:
        print(_report(analysis.findings, args.path, fs, shaft))
    if args.plot:
        try:
            plot(analysis, config, args.plot, recording.unit)
        except OSError as err:
            return fail(1, f"--plot {args.plot}: {err}")
        print(f"plot: {args.plot}", file=sys.stderr)
    if not any(f.judged for f in analysis.findings):
        return fail(1, f"{args.path}: no component could be judged (each finding's method "
                    "says why: too short a record, or too low a sample rate)")
    return 0
