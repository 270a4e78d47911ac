"""Verdicts on the 13 measured CWRU recordings (shared/data/cwru, read in place).

"Right" (the issue's definition): the labelled component is detected and no other bearing
component is; a normal record raises nothing. Ball faults are required only where Smith &
Randall ("Rolling element bearing diagnostics using the CWRU data: a benchmark study",
MSSP 64-65 (2015); field ``sr2015_grade_third_party``) grade them diagnosable (Y1/Y2).
One method and one threshold set for every record (DiagnosisConfig()).
"""

import functools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rotor_sim.dsp.bearing_findings import envelope_bank, envelope_fmax
from rotor_sim.dsp.diagnose import diagnose, segment_length
from rotor_sim.dsp.findings import (
    INNER,
    OUTER,
    ROLLING,
    DiagnosisConfig,
    characteristic_frequencies,
    verdict,
)
from rotor_sim.dsp.io import load_recording
from rotor_sim.dsp.line_evidence import comb_evidence
from rotor_sim.dsp.signals import as_channels, segments

EXPECTED = {"normal": None, "inner": INNER, "outer": OUTER, "ball": ROLLING}
SHORT = {OUTER: "outer", INNER: "inner", ROLLING: "ball", "bearing_cage": "cage"}
# Record 197 (outer race, 0.014 in, centred @6, 0 hp): its BPFO comb (108/216/324 Hz) shows
# only without pre-whitening (raw or shaft lines notched), in the 1.5-3 kHz band, and there
# it is no stronger than the same comb on ball record 118 (graded N1: no outer race fault);
# cepstral pre-whitening leaves 197 less of it than 118. A line spectrum at 107.7 Hz is
# common to the 0 hp records (118, 185, 197, 222, 130), and removing the discrete lines
# before the envelope (DRS-like) removes 197's comb with them. So any rule that calls 197
# an outer race fault calls 118 one too (test below); it stays missed, and visible. The comb
# on 197 (3.611 x shaft) matches the one on inner record 169 (3.610 x, README).
KNOWN_MISSES = {"cwru_197_outer_12k_DE_0hp.npz"}


def _records(cwru_dir):
    for path in sorted(cwru_dir.glob("cwru_*.npz")):
        recording = load_recording(path)
        with np.load(path, allow_pickle=False) as raw:
            label = str(raw["label"])
            grade = str(raw["sr2015_grade_third_party"])
        yield path.name, label, grade, recording


def _required(label: str, grade: str) -> bool:
    return label != "ball" or grade.startswith("Y")


# The same verdict rule on simpler envelope analyses, for comparison (printed, and ours must
# beat the simplest clearly): the whole band without pre-processing (the "simple envelope"
# of DESIGN.md §7), and the fast kurtogram's band (Antoni 2007) without and with CPW, its
# lines not cut first (DiagnosisConfig.line_removal_db).
BASELINES = {
    "full-band envelope, raw": DiagnosisConfig(preprocessing=("raw",), max_level=0,
                                               finest_band_hz=None),
    "kurtogram band, raw": DiagnosisConfig(
        preprocessing=("raw",), band_selection="kurtogram", max_level=6
    ),
    "kurtogram band, CPW": DiagnosisConfig(
        band_selection="kurtogram", max_level=6, line_removal_db=None
    ),
}


def _rows(cwru_dir: Path, config: DiagnosisConfig) -> list[tuple]:
    rows = []
    for name, label, grade, rec in _records(cwru_dir):
        findings = diagnose(rec.signal, rec.fs, rec.shaft_hz, replace(config, bearing=rec.bearing))
        detected = set(verdict(findings))
        want = EXPECTED[label]
        right = detected == ({want} if want else set())
        rows.append((name, label, grade, findings, detected, right))
    return rows


@functools.cache
def _baselines(cwru_dir: Path) -> dict[str, int]:
    """Records right (of 13) for each baseline; prints each baseline's verdict per record."""
    rows = {label: _rows(cwru_dir, config) for label, config in BASELINES.items()}
    lines = ["| file | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
    for i, (name, *_) in enumerate(next(iter(rows.values()))):
        cells = []
        for baseline in rows.values():
            detected, right = baseline[i][4], baseline[i][5]
            shown = ", ".join(SHORT[c] for c in sorted(detected)) or "none"
            cells.append(f"{shown} ({'yes' if right else 'no'})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    print("\nbaselines, verdict (right):\n" + "\n".join(lines))
    return {label: sum(row[5] for row in baseline) for label, baseline in rows.items()}


@functools.cache
def _table(cwru_dir: Path) -> tuple:
    """(file, label, grade, findings, detected, right) per record; printed as a table."""
    rows = _rows(cwru_dir, DiagnosisConfig())
    lines = [
        "| file | label | S&R 2015 | verdict | right | margin dB outer / inner / ball / cage |",
        "|---|---|---|---|---|---|",
    ]
    for name, label, grade, findings, detected, right in rows:
        margins = " / ".join(
            "-" if math.isnan(f.margin_db) else f"{f.margin_db:.1f}" for f in findings
        )
        shown = ", ".join(SHORT[c] for c in sorted(detected)) or "none"
        lines.append(
            f"| {name} | {label} | {grade} | {shown} | {'yes' if right else 'no'} | {margins} |"
        )
    lines.append(f"right: {sum(row[5] for row in rows)} of {len(rows)}")
    print("\n" + "\n".join(lines))
    return tuple(rows)


@pytest.fixture
def table(cwru_dir):
    return _table(cwru_dir)


def test_all_thirteen_records_are_read(table):
    assert len(table) == 13


def test_normal_record_raises_no_alarm(table):
    for name, label, _, _, detected, _ in table:
        if label == "normal":
            assert detected == set(), name


def test_inner_and_outer_race_records_are_right(table):
    for name, label, _, _, detected, right in table:
        if label in ("inner", "outer") and name not in KNOWN_MISSES:
            assert right, f"{name}: {label}, detected {sorted(detected)}"


def test_known_miss_is_still_missed_and_raises_nothing_wrong(table):
    # Keeps the known miss honest: if it starts passing, take it out of KNOWN_MISSES.
    for name, _, _, _, detected, right in table:
        if name in KNOWN_MISSES:
            assert not right
            assert detected == set(), f"{name}: wrong component {sorted(detected)}"


def _best_outer_evidence(recording, preprocessing: str) -> float:
    """Largest BPFO comb margin (dB, weakest of three harmonics, as the verdict judges it)
    over the band tree (levels to 3) with one pre-processing."""
    config = DiagnosisConfig(bearing=recording.bearing, preprocessing=(preprocessing,))
    chans = as_channels(recording.signal)
    n = segment_length(config, recording.fs, chans.shape[1], recording.shaft_hz)
    segs = segments(chans.astype(np.float32), n)
    spectrum = np.fft.rfft(segs - segs.mean(axis=-1, keepdims=True), axis=-1)
    fmax = envelope_fmax(config, recording.shaft_hz)
    bank = envelope_bank(
        spectrum, n, recording.fs, fmax, (recording.shaft_hz,), 3, (preprocessing,)
    )
    bpfo = characteristic_frequencies(config, recording.shaft_hz)[OUTER]
    return float(comb_evidence(bank.power, bank.df, bpfo, config.slip, 3,
                               every_harmonic=True)[1].max())


@pytest.mark.parametrize("preprocessing", ["raw", "sync", "cpw"])
def test_197s_outer_race_evidence_is_no_stronger_than_on_ball_record_118(cwru_dir, preprocessing):
    outer_197 = load_recording(cwru_dir / "cwru_197_outer_12k_DE_0hp.npz")
    ball_118 = load_recording(cwru_dir / "cwru_118_ball_12k_DE_0hp.npz")
    evidence = [_best_outer_evidence(r, preprocessing) for r in (outer_197, ball_118)]
    print(
        f"\nbest BPFO comb margin, {preprocessing}: 197 {evidence[0]:.1f} dB, "
        f"118 {evidence[1]:.1f} dB"
    )
    assert evidence[0] <= evidence[1]


def test_ball_faults_found_where_the_benchmark_grades_them_diagnosable(table):
    for name, label, grade, _, detected, right in table:
        if label == "ball" and _required(label, grade):
            assert right, f"{name} ({grade}): detected {sorted(detected)}"
        elif label == "ball":
            # Not diagnosable by envelope analysis (N) or partly (P): at least no wrong alarm.
            assert detected <= {ROLLING}, f"{name} ({grade}): detected {sorted(detected)}"


def test_beats_the_simple_envelope_baseline_clearly(table):
    # DESIGN.md §7: a simple envelope analysis gets about 13 of 18 comparable records
    # right (72 %). Comparable here: every record the benchmark expects to be diagnosable.
    comparable = [row for row in table if _required(row[1], row[2])]
    right = sum(row[5] for row in comparable)
    assert len(comparable) == 11
    assert right / len(comparable) >= 0.9


def test_beats_the_full_band_envelope_and_matches_the_other_baselines(table, cwru_dir):
    # Same verdict rule on simpler pipelines (README): full-band envelope 4 of 13, kurtogram
    # band without pre-whitening 5, with it 10 — the last ties ours (10): band selection by
    # fault evidence adds no record over the kurtogram band here, pre-whitening does.
    ours = sum(row[5] for row in table)
    baselines = _baselines(cwru_dir)
    print("\nright of 13: ours", ours, "|", " | ".join(f"{k}: {v}" for k, v in baselines.items()))
    assert ours >= max(baselines.values())
    assert ours >= baselines["full-band envelope, raw"] + 4
