"""Reading recordings: formats, fields, and errors that name the file."""

import io
import math

import numpy as np
import pytest
from scipy.io import wavfile

from rotor_sim.dsp.errors import RecordingError
from rotor_sim.dsp.io import INCH, load_recording


def test_cwru_npz_gives_signal_rate_speed_and_bearing(cwru_dir):
    rec = load_recording(cwru_dir / "cwru_130_outer_12k_DE_0hp.npz")
    # shared/data/cwru/README.md: 12 kHz, 10.17 s, 1796 rpm; SKF 6205 (9 balls, 0.3126 in,
    # 1.537 in, 0 deg).
    assert rec.fs == 12000.0
    assert rec.signal.shape == (121991, 1)
    assert rec.shaft_hz == pytest.approx(1796 / 60)
    assert rec.bearing.rollers == 9
    assert rec.bearing.roller_diameter == pytest.approx(0.3126 * INCH)
    assert rec.bearing.pitch_diameter == pytest.approx(1.537 * INCH)
    assert rec.metadata["label"] == "outer"


def test_npz_as_rotor_sim_simulate_writes_it(tmp_path):
    # Field names of rotor_sim/commands/simulate.py: accel, fs_hz, axle_speed_hz (per sample),
    # the bearing in SI and the gear teeth.
    path = tmp_path / "sim.npz"
    speed = np.linspace(5.0, 7.0, 200)
    np.savez(
        path,
        accel=np.ones((200, 3), np.float32),
        fs_hz=25600.0,
        axle_speed_hz=speed,
        rollers=17,
        roller_diameter=0.034,
        pitch_diameter=0.225,
        contact_angle=0.1,
        pinion_teeth=14,
        gear_teeth=63,
        channels=np.array(["ax", "ay", "az"]),
        load_channel="az",
    )
    rec = load_recording(path)
    assert rec.signal.shape == (200, 3)
    assert rec.load_channel == 2
    assert rec.fs == 25600.0
    assert rec.shaft_hz == pytest.approx(6.0)
    np.testing.assert_array_equal(rec.shaft_speed_hz, speed)
    assert (rec.gear.pinion_teeth, rec.gear.gear_teeth) == (14, 63)
    assert rec.bearing.contact_angle == pytest.approx(0.1)


def test_npz_load_channel_must_be_one_of_its_channels(tmp_path):
    path = tmp_path / "sim.npz"
    np.savez(path, accel=np.ones((200, 3)), channels=np.array(["ax", "ay", "az"]),
             load_channel="z")
    with pytest.raises(RecordingError, match=r"sim\.npz: load_channel 'z' is not one of"):
        load_recording(path)


def test_npy_and_csv_with_header(tmp_path):
    np.save(tmp_path / "a.npy", np.arange(50.0))
    (tmp_path / "b.csv").write_text("accel_g\n" + "\n".join(str(v) for v in range(50)) + "\n")
    for name in ("a.npy", "b.csv"):
        rec = load_recording(tmp_path / name)
        assert rec.fs is None
        np.testing.assert_array_equal(rec.signal[:, 0], np.arange(50.0))


def test_npy_with_as_many_channels_as_allowed(tmp_path):
    np.save(tmp_path / "wide.npy", np.ones((100, 64)))
    assert load_recording(tmp_path / "wide.npy").signal.shape == (100, 64)


def test_wav_int16_is_scaled_and_keeps_its_rate(tmp_path):
    data = np.array([0, 16384, -32768, 32767] * 10, dtype=np.int16)
    wavfile.write(tmp_path / "c.wav", 8000, data)
    rec = load_recording(tmp_path / "c.wav")
    assert rec.fs == 8000.0
    assert rec.signal[:4, 0] == pytest.approx([0.0, 0.5, -1.0, 32767 / 32768])


def _wav_bytes() -> bytes:
    buffer = io.BytesIO()
    wavfile.write(buffer, 8000, np.zeros(100, np.int16))
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("name", "write", "match"),
    [
        ("missing.npz", None, "no such file"),
        ("x.mat", lambda p: p.write_bytes(b"MATLAB"), "unknown format"),
        ("empty.csv", lambda p: p.write_text(""), "no data rows"),
        ("two.csv", lambda p: p.write_text("1,2\n3,4\n"), "one column"),
        ("text.csv", lambda p: p.write_text("1\nabc\n2\n"), "not a number"),
        ("nan.npy", lambda p: np.save(p, np.array([1.0, math.nan] * 20)), "NaN"),
        ("cube.npy", lambda p: np.save(p, np.zeros((20, 2, 2))), "shape"),
        ("short.npy", lambda p: np.save(p, np.zeros(3)), "samples"),
        ("broken.npz", lambda p: p.write_bytes(b"PK\x03\x04 not a zip"), "not an .npz archive"),
        ("nosignal.npz", lambda p: np.savez(p, fs=1.0), "no 'signal'"),
        (
            "speed.npz",
            lambda p: np.savez(p, accel=np.ones(50), axle_speed_hz=np.ones(3)),
            "axle_speed_hz",
        ),
        ("badfs.npz", lambda p: np.savez(p, signal=np.ones(50), fs=-1.0), "fs"),
        # a review: named "fs", ignored as an array, a NaN speed called a wrong shape, 14.7
        # teeth cut to 14, a bearing in mm taken for metres
        ("badfshz.npz", lambda p: np.savez(p, signal=np.ones(50), fs_hz=-5.0),
         r"field fs_hz = -5\.0 must be a positive number"),
        ("twofs.npz", lambda p: np.savez(p, signal=np.ones(50), fs_hz=[1.0, 2.0]),
         r"field fs_hz must be one value, got shape \(2,\)"),
        ("nanspeed.npz",
         lambda p: np.savez(p, signal=np.ones(50), axle_speed_hz=[5.0] * 49 + [math.nan]),
         "axle_speed_hz holds 1 NaN, infinite or non-positive values"),
        ("teeth.npz", lambda p: np.savez(p, signal=np.ones(50), pinion_teeth=14.7,
                                         gear_teeth=63), "field pinion_teeth = 14.7 must be a "
         "whole number"),
        ("mm.npz", lambda p: np.savez(p, signal=np.ones(50), rollers=17, roller_diameter=34.0,
                                      pitch_diameter=225.0),
         r"bearing roller_diameter = 34 m: expected 0\.001 to 0\.5 m"),
        # numpy reads what has no NUMPY header as a pickle, and refuses it as one
        ("text.npy", lambda p: p.write_text("time,accel\n0,1\n"), r"not a \.npy file"),
        ("empty.npy", lambda p: p.write_bytes(b""), r"not a \.npy file"),
        # 40 samples x 3000 channels: it failed later as a window too short to judge
        ("transposed.npy", lambda p: np.save(p, np.ones((40, 3000))),
         r"a 40 x 3000 array would be 3000 channels, more than 64; transposed\? samples must "
         "be rows, channels columns"),
        ("transposed.npz", lambda p: np.savez(p, signal=np.ones((3, 3000)), fs=1000.0),
         r"3 x 3000 array .* transposed\?"),
        ("wide.npy", lambda p: np.save(p, np.ones((3000, 65))), r"65 channels, more than 64; s"),
        # scipy's reader raises struct.error / UnboundLocalError on these
        ("header.wav", lambda p: p.write_bytes(b"RIFF\0\0\0\0WAVEfmt "), "not a readable WAV"),
        ("cut.wav", lambda p: p.write_bytes(_wav_bytes()[:30]), "not a readable WAV"),
        (
            "badbearing.npz",
            lambda p: np.savez(
                p, signal=np.ones(50), rollers=2, roller_diameter=0.01, pitch_diameter=0.1
            ),
            "bearing",
        ),
    ],
)
def test_unusable_files_raise_recording_error_naming_the_file(tmp_path, name, write, match):
    path = tmp_path / name
    if write is not None:
        write(path)
    with pytest.raises(RecordingError, match=match) as info:
        load_recording(path)
    assert name in str(info.value)


def test_directory_without_a_bag_raises_recording_error_naming_it(tmp_path):
    with pytest.raises(RecordingError, match="metadata") as info:
        load_recording(tmp_path)
    assert str(tmp_path) in str(info.value)
