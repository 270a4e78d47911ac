"""``rotor-sim analyze``: verdicts as text and JSON, the plot, and one-line usage errors."""

import json

import numpy as np
import pytest

from rotor_sim.cli import main
from rotor_sim.commands.analyze import UsageError, parse_bearing

CWRU_OUTER = "cwru_130_outer_12k_DE_0hp.npz"
BEARING = "rollers=9,roller_diameter=0.00794,pitch_diameter=0.03904,contact_angle=0"


def test_json_verdict_on_a_cwru_outer_race_record(cwru_dir, capsys):
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == ["bearing_outer_race"]
    components = [f["component"] for f in out["findings"]]
    assert components == [
        "bearing_outer_race",
        "bearing_inner_race",
        "bearing_rolling_element",
        "bearing_cage",
    ]
    outer = out["findings"][0]
    assert outer["detected"] is True
    # BPFO 107.4 Hz at 1797 rpm (CWRU); this record ran at 1796 rpm.
    assert outer["frequency_hz"] == pytest.approx(107.3, abs=1.0)
    assert outer["margin_db"] > 10


def test_text_report_and_plot(cwru_dir, tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    figures = []
    save = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: (figures.append(fig),
                                                                 save(fig, *a, **k)))
    png = tmp_path / "out.png"
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "verdict: bearing_outer_race" in text
    # each margin beside the threshold it was judged against (a user review: the table had
    # "yes 8.9" where the JSON's threshold was 9.5)
    outer = next(line for line in text.splitlines() if line.startswith("bearing_outer_race"))
    assert outer.split()[5:8] == ["19.0", "6.0", "cpw"], outer
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--json"]) == 0
    findings = json.loads(capsys.readouterr().out)["findings"]
    # The envelope panel marks the three harmonics of each bearing frequency from geometry
    # and speed (BPFO 107.30 Hz at this record's 1796 rpm), not of the lines found near them.
    spectrum, envelope = figures[0].axes
    marked = sorted(line.get_xdata()[0] for line in envelope.lines[1:])
    expected = sorted(h * f["expected_hz"] for f in findings for h in (1, 2, 3))
    assert marked == pytest.approx(expected, abs=2e-3)  # JSON rounds to 1e-3 Hz
    assert envelope.get_ylabel() == "squared envelope / its mean"
    assert spectrum.get_ylabel() == "peak amplitude, the recording's unit"  # CWRU: no unit


def test_csv_with_options_and_gear(tmp_path, capsys):
    rng = np.random.default_rng(1)
    path = tmp_path / "healthy.csv"
    np.savetxt(path, rng.standard_normal(24000), header="accel", comments="")
    args = ["analyze", str(path), "--fs", "12000", "--shaft-hz", "29.95", "--bearing", BEARING]
    assert main([*args, "--gear", "teeth=14,63", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == []
    assert {f["component"] for f in out["findings"]} >= {"gear", "bearing_cage"}


@pytest.mark.parametrize(
    ("extra", "option"),
    [
        (["--bearing", "rollers=9"], "--bearing"),
        (["--bearing", "balls=9,roller_diameter=0.01,pitch_diameter=0.04"], "--bearing"),
        (["--bearing", "rollers=9,roller_diameter=0.05,pitch_diameter=0.04"], "--bearing"),
        (["--gear", "teeth=14"], "--gear"),
        (["--gear", "14,63"], "--gear"),
        (["--fs", "fast"], "--fs"),
        (["--shaft-hz", "-3"], "--shaft-hz"),
        (["--shaft-hz", "1797"], "rpm / 60"),  # CWRU's rpm typed for its 29.95 Hz (a review)
        (["--fs", "1e308"], "--fs"),  # had been "window of 0.000 s is too short"
        (["--polygon-orders", "1,x"], "--polygon-orders"),
        (["--preprocessing", "cpw,whiten"], "--preprocessing"),
        (["--preprocessing", "cpw,cpw"], "--preprocessing"),
        # isdigit() but not int(): a traceback once the general ValueError catch went
        (["--bearing", "rollers=\u00b2,roller_diameter=0.01,pitch_diameter=0.04"], "--bearing"),
        (["--gear", "teeth=\u00b2,63"], "--gear"),
        (["--polygon-orders", "\u00b2"], "--polygon-orders"),
        (["--bearing", BEARING.replace("contact_angle=0", "contact_angle=abc")], "--bearing"),
        (["--bearing-channel", "z"], "--bearing-channel"),
        (["--bearing-channel", "\u00b2"], "--bearing-channel"),  # isdigit() but not int()
        (["--bearing-channel", "1"], "--bearing-channel"),  # the record has one channel
        (["--plot", "spectrum.txt"], "--plot"),  # refused before the analysis
    ],
)
def test_bad_options_give_one_line_and_exit_2(cwru_dir, capsys, extra, option):
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert option in err
    assert "Traceback" not in err


def test_a_speed_too_high_for_the_rate_says_where_rate_and_speed_came_from(cwru_dir, capsys):
    # 900 Hz is a speed, but 3 harmonics of its BPFI lie far above 6 kHz: the analysis
    # refuses it, and the error says which value came from an option, which from the file.
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--shaft-hz", "900"]) == 1
    err = capsys.readouterr().err
    assert "too low for envelope analysis" in err
    assert "(fs 12000 Hz from the recording, shaft 900 Hz from --shaft-hz)" in err


def test_a_recording_whose_speed_is_in_rpm_is_refused_naming_it(cwru_dir, tmp_path, capsys):
    # The file's own speed is checked as --shaft-hz is (a review: 1797 rpm in an .npz's
    # shaft_hz got "too low for envelope analysis up to 39168 Hz")
    fields = dict(np.load(cwru_dir / CWRU_OUTER))
    np.savez(tmp_path / "rpm.npz", **{**fields, "shaft_hz": np.array(1797.0)})
    assert main(["analyze", str(tmp_path / "rpm.npz")]) == 1
    err = capsys.readouterr().err
    assert "shaft_hz = 1797.0: must be at most 1000 Hz (a speed in Hz: rpm / 60)" in err
    assert "shaft 1797 Hz from the recording" in err


def test_a_strictly_periodic_impact_train_is_found_with_the_sync_preprocessing(tmp_path, capsys):
    # A signal generator's outer race (a review): impacts exactly at BPFO ringing 3 kHz
    # form a line spectrum, which the default CPW flattens (healthy, about 1 dB);
    # --preprocessing cpw,sync also tries notching only the shaft harmonics, which keeps it.
    from rotor_sim.model.kinematics import BearingGeometry, bearing_frequencies

    from .conftest import impacts

    rng = np.random.default_rng(3)
    fs, n = 12_000.0, 120_000
    bpfo = bearing_frequencies(BearingGeometry(9, 0.00794, 0.03904), 25.0).bpfo
    x = impacts(n, fs, bpfo, 3000.0, 1.0, rng, slip=0.0) + 0.3 * rng.standard_normal(n)
    np.save(tmp_path / "generator.npy", x)
    args = ["analyze", str(tmp_path / "generator.npy"), "--fs", "12000", "--shaft-hz", "25",
            "--bearing", BEARING, "--json"]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == []
    assert main([*args, "--preprocessing", "cpw,sync"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == ["bearing_outer_race"]
    # not for real recordings (CWRU: 9 of 13 wrong so, a user review), which it says
    assert any("meant for test signals" in w for w in out["warnings"])


def test_missing_rate_for_npy_names_the_option(tmp_path, capsys):
    np.save(tmp_path / "x.npy", np.zeros(1000))
    assert main(["analyze", str(tmp_path / "x.npy"), "--shaft-hz", "10", "--bearing", BEARING]) == 2
    assert "--fs" in capsys.readouterr().err


def test_unreadable_file_exits_1_with_the_file_named(tmp_path, capsys):
    path = tmp_path / "bad.npz"
    path.write_bytes(b"garbage")
    assert main(["analyze", str(path)]) == 1
    err = capsys.readouterr().err
    assert "bad.npz: not an .npz archive" in err  # not numpy's word "pickled"
    assert err.count("\n") == 1


def test_a_file_named_npy_that_is_none_says_so(tmp_path, capsys):
    path = tmp_path / "bad.npy"
    path.write_bytes(b"garbage")
    assert main(["analyze", str(path), "--fs", "1000", "--shaft-hz", "10"]) == 1
    err = capsys.readouterr().err
    assert f"error: {path}: not a .npy file (no NUMPY header)" in err
    assert "pickled" not in err and err.count("\n") == 1


def test_simulated_run_at_varying_speed_is_order_tracked(tmp_path, capsys):
    # An .npz as rotor-sim simulate writes it, the axle accelerating 24 -> 26 Hz (the BPFO
    # line would smear over 7 Hz): the outer race impacts follow the shaft angle, and order
    # tracking makes their line sharp again.
    from rotor_sim.model.kinematics import BearingGeometry, bearing_frequencies

    fs, seconds = 12800.0, 4
    n = int(fs * seconds)
    speed = np.linspace(24.0, 26.0, n)
    angle = np.concatenate(([0.0], np.cumsum((speed[1:] + speed[:-1]) / 2 / fs)))
    bpfo_order = bearing_frequencies(BearingGeometry(17, 0.034, 0.225), 1.0).bpfo
    rng = np.random.default_rng(3)
    # Impacts every 1/BPFO revolutions, with the 1 % random slip of real rollers.
    spacing = (1 + 0.01 * rng.standard_normal(int(angle[-1] * bpfo_order) + 8)) / bpfo_order
    impact_angles = np.cumsum(spacing)
    impact_angles = impact_angles[impact_angles < angle[-1]]
    strikes = np.zeros(n)
    strikes[np.interp(impact_angles, angle, np.arange(n)).astype(int)] = 2.0
    t = np.arange(80) / fs
    ring = np.exp(-1500 * t) * np.sin(2 * np.pi * 3500 * t)
    accel = rng.standard_normal(n) + np.convolve(strikes, ring)[:n]
    path = tmp_path / "run.npz"
    np.savez(
        path,
        accel=accel[:, None],
        fs_hz=fs,
        axle_speed_hz=speed,
        rollers=17,
        roller_diameter=0.034,
        pitch_diameter=0.225,
        contact_angle=0.0,
    )
    assert main(["analyze", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == ["bearing_outer_race"]
    assert out["shaft_hz"] == pytest.approx(25.0)


def test_a_flat_line_is_refused_not_diagnosed(tmp_path, capsys):
    # A constant signal (a dead or disconnected sensor) gave "gear" at an infinite margin.
    path = tmp_path / "flat.csv"
    path.write_text("3.0\n" * 51200)
    assert main(["analyze", str(path), "--fs", "25600", "--shaft-hz", "5.93",
                 "--gear", "teeth=14,63"]) == 1
    err = capsys.readouterr().err
    assert "flat.csv: channel 0 constant at 3: a flat line (sensor dead or disconnected?)" in err


def test_a_wheelsets_recording_is_checked_for_polygons_by_default(tmp_path, capsys):
    # An axle speed in the file (rotor-sim's recordings) means a wheelset: orders 1-3 are
    # looked for as the diagnostics node does; a plain shaft speed (CWRU) means no wheels.
    fs, axle_hz = 12800.0, 8.0
    t = np.arange(int(4 * fs)) / fs
    x = np.random.default_rng(2).standard_normal(t.size) + 0.2 * np.sin(2 * np.pi * 2 * axle_hz * t)
    path = tmp_path / "axle.npz"
    np.savez(path, accel=x[:, None], fs_hz=fs, axle_speed_hz=np.full(t.size, axle_hz),
             pinion_teeth=14, gear_teeth=63)
    assert main(["analyze", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == ["wheel_polygon"]
    assert main(["analyze", str(path), "--json", "--polygon-orders", "none"]) == 0
    assert json.loads(capsys.readouterr().out)["verdict"] == []
    shaft = tmp_path / "shaft.npz"
    np.savez(shaft, accel=x[:, None], fs_hz=fs, shaft_hz=axle_hz, pinion_teeth=14, gear_teeth=63)
    assert main(["analyze", str(shaft), "--json"]) == 0
    assert "wheel_polygon" not in {f["component"] for f in json.loads(capsys.readouterr().out)
                                   ["findings"]}


def test_a_record_too_short_to_judge_is_not_called_healthy(tmp_path, capsys):
    # 0.1 s at axle 8 Hz: under 4 pinion turns and too short for the bearing lines.
    path = tmp_path / "short.csv"
    np.savetxt(path, np.random.default_rng(4).standard_normal(1280))
    args = ["analyze", str(path), "--fs", "12800", "--shaft-hz", "8", "--bearing", BEARING,
            "--gear", "teeth=14,63"]
    assert main([*args, "--json"]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["verdict"] == []
    assert set(json.loads(captured.out)["not_judged"]) >= {"gear", "bearing_cage"}
    assert "no component could be judged" in captured.err
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "unresolved: needs 4 pinion turns" in out
    assert "verdict: none (no component could be judged)" in out and "healthy" not in out


def test_a_rate_that_overrides_the_files_is_warned_about(cwru_dir, capsys):
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--fs", "48000"]) == 0
    assert "warning: --fs 48000 Hz overrides the 12000 Hz" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("noise.wav", b"\x00\x01" * 500, "noise.wav: not a WAV file (no RIFF/WAVE header)"),
        ("cut.wav", b"RIFF\x10\x00\x00\x00WAVEfmt ", "cut.wav: not a readable WAV file ("),
    ],
)
def test_a_damaged_wav_says_what_is_wrong(tmp_path, capsys, name, content, message):
    (tmp_path / name).write_bytes(content)
    assert main(["analyze", str(tmp_path / name), "--shaft-hz", "10", "--bearing", BEARING]) == 1
    err = capsys.readouterr().err
    assert message in err and "UnboundLocalError" not in err and err.count("\n") == 1


def test_a_directory_that_is_no_bag_is_named_so(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("not a bag")
    assert main(["analyze", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert f"error: {tmp_path}: not a bag (no metadata.yaml, no .mcap file)" in err


def test_contact_angle_is_checked_in_the_degrees_it_is_given_in(cwru_dir, capsys):
    bearing = "rollers=9,roller_diameter=0.00794,pitch_diameter=0.03904,contact_angle=95"
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--bearing", bearing]) == 2
    assert "contact_angle='95': expected degrees in [0, 90)" in capsys.readouterr().err


def test_an_unknown_option_gets_the_subcommands_usage(cwru_dir, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["analyze", str(cwru_dir / CWRU_OUTER), "--jsn"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "usage: rotor-sim analyze" in err and "unrecognized arguments: --jsn" in err
    with pytest.raises(SystemExit) as stop:  # ROS arguments go to the node commands only
        main(["analyze", str(cwru_dir / CWRU_OUTER), "--ros-args", "-r", "a:=b"])
    assert stop.value.code == 2
    assert "--ros-args: only simulator, diagnostics, record, bridge take them" in \
        capsys.readouterr().err


def test_a_truncated_wav_is_analysed_with_a_warning(tmp_path, capsys):
    # Its data chunk promises twice the bytes the file holds: what is there is read (as
    # scipy does), and the user is told in one line, not by a raw WavFileWarning.
    import io

    from scipy.io import wavfile

    buffer = io.BytesIO()
    noise = np.random.default_rng(5).standard_normal(2 * 12000)
    wavfile.write(buffer, 12000, (1000 * noise).astype(np.int16))
    path = tmp_path / "cut.wav"
    path.write_bytes(buffer.getvalue()[: len(buffer.getvalue()) // 2])
    assert main(["analyze", str(path), "--shaft-hz", "29.95", "--bearing", BEARING]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and "cut.wav: Reached EOF prematurely" in err
    assert "WavFileWarning" not in err and "wavfile.read" not in err


@pytest.mark.parametrize(
    ("bearing", "message"),
    [
        # the diameters in mm: 34 and 225 look like a big roller bearing in m
        ("rollers=17,roller_diameter=34,pitch_diameter=225,contact_angle=0",
         "--bearing roller_diameter='34': expected 0.001 to 0.5 m"),
        ("rollers=17,roller_diameter=0.034,pitch_diameter=225,contact_angle=0",
         "--bearing pitch_diameter='225': expected 0.005 to 5 m"),
        ("rollers=17,roller_diameter=0.0002,pitch_diameter=0.225",
         "--bearing roller_diameter='0.0002': expected 0.001 to 0.5 m"),
    ],
)
def test_bearing_diameters_outside_the_configs_range_in_m_are_refused(cwru_dir, capsys,
                                                                        bearing, message):
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--bearing", bearing]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_the_help_gives_the_bearings_units(capsys):
    with pytest.raises(SystemExit):
        main(["analyze", "--help"])
    assert "diameters in m, contact angle in degrees" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize(("teeth", "refused"), [("1,1", "1"), ("14,501", "501")])
def test_tooth_counts_outside_the_configs_range_are_refused(cwru_dir, capsys, teeth, refused):
    # 1,1 was analysed and ended in "too short for every one"
    assert main(["analyze", str(cwru_dir / CWRU_OUTER), "--gear", f"teeth={teeth}"]) == 2
    err = capsys.readouterr().err
    assert f"--gear teeth='{refused}': expected 5 to 500 (the range" in err
    assert err.count("\n") == 1


def test_a_misspelt_or_repeated_bearing_key_is_named():
    # A review: both got only the generic "expected rollers=N,...".
    with pytest.raises(UsageError, match=r"unknown key 'roller_diam' \(keys: rollers, "
                       r"roller_diameter, pitch_diameter, contact_angle\); expected rollers="):
        parse_bearing("rollers=17,roller_diam=0.04,pitch_diameter=0.225")
    with pytest.raises(UsageError, match=r"rollers given twice; expected"):
        parse_bearing("rollers=17,rollers=18,roller_diameter=0.04,pitch_diameter=0.225")
