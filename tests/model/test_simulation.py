"""The time-domain engine: fault signatures, convergence, determinism and refusals.

Signatures are checked with a plain squared-envelope spectrum written here (scipy's Hilbert
transform), not with rotor_sim.dsp, so the physics is tested independently of the
diagnostics. Expected frequencies come from the kinematics (Randall & Antoni 2011) and the
seed paper's §5 (mesh sidebands at the pinion speed, N x axle speed for a polygon).
"""

import dataclasses
import json
import math
import threading

import numpy as np
import pytest
from scipy import signal

from rotor_sim.model import simulation
from rotor_sim.model.config import ConfigError, Transmission, load_transmission
from rotor_sim.model.kinematics import bearing_frequencies
from rotor_sim.model.scenario import load_scenario
from rotor_sim.model.simulation import CageKinematics, Simulation, SimulationError
from rotor_sim.paths import default_config, scenario_file
from rotor_sim.worker import NoWorker

FS = 25600.0
SETTLE = 0.25  # s dropped at the start of each run
# The largest of the ~5 bins inside a ±1.5 % slip window of pure noise (Rayleigh amplitudes)
# exceeds the median around it by 9.2 dB one time in a hundred: below that is no line.
NOT_A_LINE_DB = 10.0


def scenario(name: str, **engine_and_sensor):
    """A scenario file, with engine/sensor fields overridden by keyword."""
    s = load_scenario(scenario_file(name))
    engine = {k: v for k, v in engine_and_sensor.items() if hasattr(s.engine, k)}
    sensor = {k: v for k, v in engine_and_sensor.items() if hasattr(s.sensor, k)}
    return dataclasses.replace(s, engine=dataclasses.replace(s.engine, **engine),
                               sensor=dataclasses.replace(s.sensor, **sensor))


def simulate(chosen, seconds: float) -> tuple[Simulation, np.ndarray]:
    """Vertical housing acceleration after the settling time, m/s²."""
    sim = Simulation(load_transmission(default_config()), chosen)
    blocks = [sim.step(1024) for _ in range(round(seconds * FS / 1024))]
    accel = np.concatenate([b.accel[:, 2] for b in blocks])
    return sim, accel[round(SETTLE * FS):]


def envelope_spectrum(x: np.ndarray, band=(2000.0, 8000.0)) -> tuple[np.ndarray, np.ndarray]:
    """Squared envelope spectrum of a band (Randall & Antoni 2011, §3.3)."""
    sos = signal.butter(4, band, "bandpass", fs=FS, output="sos")
    env = np.abs(signal.hilbert(signal.sosfiltfilt(sos, x))) ** 2
    env -= env.mean()
    return np.fft.rfftfreq(x.size, 1 / FS), np.abs(np.fft.rfft(env * np.hanning(x.size)))


def amplitude_spectrum(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.fft.rfftfreq(x.size, 1 / FS), np.abs(np.fft.rfft(x * np.hanning(x.size)))


def line_db(freqs, spectrum, f: float, tolerance: float = 0.015) -> float:
    """Peak within ±tolerance of f over the median of ±8 Hz around it (slip allowed)."""
    near = np.abs(freqs - f) <= max(tolerance * f, freqs[1])
    around = (np.abs(freqs - f) <= 8.0) & ~near
    return 20 * math.log10(spectrum[near].max() / np.median(spectrum[around]))


def frequencies(sim: Simulation):
    return sim.characteristic_frequencies(sim.scenario.operation.speed_kmh / 3.6
                                          / sim.wheel_radius / (2 * math.pi))


def test_outer_race_spall_gives_bpfo_and_harmonics():
    sim, x = simulate(scenario("outer_race"), 3.0)
    f = frequencies(sim)
    freqs, ses = envelope_spectrum(x)
    # BPFO from geometry: 42.79 Hz at 61.7 km/h on 920 mm wheels (test_kinematics).
    assert f["bpfo_hz"] == pytest.approx(42.79, abs=0.05)
    for k in (1, 2, 3):
        assert line_db(freqs, ses, k * f["bpfo_hz"]) > 15
    assert line_db(freqs, ses, f["bpfi_hz"]) < NOT_A_LINE_DB
    # Impulses in time: the envelope's autocorrelation peaks at the outer race period.
    sos = signal.butter(4, (2000.0, 8000.0), "bandpass", fs=FS, output="sos")
    env = np.abs(signal.hilbert(signal.sosfiltfilt(sos, x))) ** 2
    env -= env.mean()
    lag = np.correlate(env[:20000], env[:40000], "valid")[::-1]
    period = 1 / f["bpfo_hz"] * FS
    window = slice(round(0.8 * period), round(1.2 * period))
    found = (window.start + np.argmax(lag[window])) / FS
    assert found == pytest.approx(1 / f["bpfo_hz"], rel=0.02)


def test_inner_race_spall_gives_bpfi_with_axle_sidebands():
    sim, x = simulate(scenario("inner_race"), 3.0)
    f = frequencies(sim)
    freqs, ses = envelope_spectrum(x)
    assert line_db(freqs, ses, f["bpfi_hz"]) > 10
    # The spall turns with the axle through the load zone: sidebands at ±f_axle.
    assert line_db(freqs, ses, f["bpfi_hz"] - f["axle_hz"]) > 8
    assert line_db(freqs, ses, f["bpfi_hz"] + f["axle_hz"]) > 8
    assert line_db(freqs, ses, f["axle_hz"]) > 8


def test_rolling_element_defect_gives_twice_bsf_with_cage_sidebands():
    sim, x = simulate(scenario("rolling_element"), 4.0)
    f = frequencies(sim)
    freqs, ses = envelope_spectrum(x)
    assert line_db(freqs, ses, 2 * f["bsf_hz"]) > 10
    assert max(line_db(freqs, ses, 2 * f["bsf_hz"] - f["ftf_hz"], 0.01),
               line_db(freqs, ses, 2 * f["bsf_hz"] + f["ftf_hz"], 0.01)) > 6
    assert line_db(freqs, ses, f["ftf_hz"], 0.05) > 6


def test_healthy_run_shows_mesh_harmonics_and_no_bearing_lines():
    sim, x = simulate(scenario("healthy"), 3.0)
    f = frequencies(sim)
    freqs, spectrum = amplitude_spectrum(x)
    # Mesh frequency f_m = z1·f1 = 373.6 Hz and its harmonics (seed §5.1, Fig. 13).
    assert line_db(freqs, spectrum, f["mesh_hz"], 0.002) > 20
    assert line_db(freqs, spectrum, 3 * f["mesh_hz"], 0.002) > 10
    freqs, ses = envelope_spectrum(x)
    for key, k in (("bpfi_hz", 1), ("bsf_hz", 2)):
        assert line_db(freqs, ses, k * f[key]) < NOT_A_LINE_DB
    # Rollers passing through the load zone modulate any healthy bearing's stiffness at BPFO
    # ("varying compliance", Sunnersjö, JSV 58 (1978) 363): a weak line, well below a spall's
    # (> 15 dB with harmonics, test above); 10.3 dB measured with the 5 µm clearance.
    assert line_db(freqs, ses, f["bpfo_hz"]) < NOT_A_LINE_DB + 3


@pytest.fixture(scope="module")
def quiet_healthy():
    """Healthy run without sensor noise or track irregularity (the gear faults' baseline)."""
    return simulate(scenario("healthy", noise_density=0.0, track_irregularity=False), 3.0)


@pytest.mark.parametrize("name", ["root_crack", "tooth_wear"])
def test_gear_faults_give_sidebands_at_the_pinion_speed(quiet_healthy, name):
    # Same seed, no sensor noise, no track: faulty minus healthy is the fault's own response.
    # A fault on one pinion tooth modulates the mesh once per pinion revolution, so its lines
    # stand at f_m ± k·f_pinion (seed §5.2-5.3, Figs. 14-15). Wear at the seed's Table 3 size
    # changes the mesh stiffness by only 0.4 % (test_mesh_stiffness): visible here, not above
    # real noise (see README).
    sim, x = simulate(dataclasses.replace(
        scenario(name, noise_density=0.0, track_irregularity=False), seed=1), 3.0)
    f = frequencies(sim)
    freqs, spectrum = amplitude_spectrum(x - quiet_healthy[1])
    for k in (-2, -1, 1, 2):
        assert line_db(freqs, spectrum, f["mesh_hz"] + k * f["pinion_hz"], 0.002) > 10
    if name == "root_crack":  # the crack's period T_s itself (Fig. 14a): pinion harmonics
        assert line_db(freqs, spectrum, 3 * f["pinion_hz"], 0.005) > 10


@pytest.mark.parametrize(("name", "order", "seconds"),
                         [("wheel_polygon", 2, 3.0), ("high_order_polygon", 20, 1.5)])
def test_polygon_gives_order_times_axle_speed(name, order, seconds):
    sim, x = simulate(scenario(name), seconds)
    freqs, spectrum = amplitude_spectrum(x)
    f = frequencies(sim)
    # Seed §5.6: N·f2; order 20 at 300 km/h on 920 mm wheels passes at 20 x 28.8 = 577 Hz.
    assert line_db(freqs, spectrum, order * f["axle_hz"], 0.005) > 15
    if order == 20:
        assert order * f["axle_hz"] == pytest.approx(576.7, abs=0.5)


def test_same_seed_same_bytes_and_blocks_do_not_matter():
    chosen = scenario("combined")
    transmission = load_transmission(default_config())
    a = Simulation(transmission, chosen)
    b = Simulation(transmission, chosen)
    one = a.step(2048)
    two = [b.step(1024), b.step(1024)]
    assert one.accel.tobytes() == np.concatenate([t.accel for t in two]).tobytes()
    assert one.tacho.tobytes() == np.concatenate([t.tacho for t in two]).tobytes()
    other = Simulation(transmission, dataclasses.replace(chosen, seed=chosen.seed + 1))
    assert other.step(2048).accel.tobytes() != one.accel.tobytes()


def test_cage_slip_is_block_independent_and_keeps_a_bounded_history():
    # The slip process is one function of time whatever the blocks, and a long (live) run
    # keeps only the samples still ahead of it (drawn 1024 at a time): 600 s in 20 ms blocks
    # hold under 0.6 s of them, not the 1.2 million samples of the whole run.
    specs = [s.roller_bearing for s in load_transmission(default_config()).supports.values()
             if s.roller_bearing is not None]
    h, rate = 1 / 51200, np.full(1024, 37.0)
    one, other = CageKinematics(specs, 7), CageKinematics(specs, 7)
    t = h * np.arange(1, 600 * 50 * 1024 + 1).reshape(-1, 1024)
    for k, block in enumerate(t):
        angles = one.advance(block, rate, h)
        if k % 1000 == 999:
            assert one._samples.shape[0] < 0.6 * CageKinematics.RATE_HZ
    last = np.concatenate([other.advance(t[i * 50: (i + 1) * 50].ravel(), np.full(51200, 37.0), h)
                           for i in range(600)])
    assert np.array_equal(one.slip(t[-1]), other.slip(t[-1]))
    with pytest.raises(ValueError, match="no longer kept"):
        one.slip(t[0])  # the start of the run is gone
    # the angles are sums over the blocks: equal to rounding (9400 rad after 600 s)
    assert np.max(np.abs(last[-1024:] - angles)) < 1e-9


@pytest.mark.parametrize(("name", "speed_kmh"), [("outer_race", 61.7), ("healthy", 246.46)])
def test_halving_the_internal_step_changes_the_spectrum_by_under_two_percent(name, speed_kmh):
    # At 246.46 km/h mesh harmonic 34, sampled at 51.2 kHz, fell on 462 Hz (1.2 m/s²)
    # before the kernel's mesh tables were band limited (the spectrum then changed by 4.3 %
    # from 2x to 4x oversampling); the dense reference has no such line.
    spectra = []
    for oversampling in (2, 4):
        chosen = scenario(name, oversampling=oversampling, noise_density=0.0)
        chosen = dataclasses.replace(
            chosen, operation=dataclasses.replace(chosen.operation, speed_kmh=speed_kmh))
        _, x = simulate(chosen, 2.0)
        freqs, psd = signal.welch(x, FS, nperseg=4096)
        spectra.append(np.sqrt(psd[freqs <= 10000]))
    change = np.sqrt(np.mean((spectra[0] - spectra[1]) ** 2) / np.mean(spectra[1] ** 2))
    assert change < 0.02


def test_truth_names_the_faults_and_their_frequencies():
    sim = Simulation(load_transmission(default_config()), scenario("combined"))
    block = sim.step(512)
    components = {f["component"] for f in block.truth["faults"]}
    assert components == {"bearing_outer_race", "gear", "wheel_polygon"}
    axle_hz = float(block.axle_speed_hz.mean())
    expected = bearing_frequencies(sim.bearing_geometry, axle_hz).bpfo
    outer = next(f for f in block.truth["faults"] if f["component"] == "bearing_outer_race")
    assert outer["frequency_hz"] == pytest.approx(expected)
    assert outer["order"] == pytest.approx(expected / axle_hz)  # holds when speed varies
    assert json.loads(sim.truth_json())["faults"]


def with_right_bearing(**spec) -> Transmission:
    t = load_transmission(default_config())
    right = t.supports["axle_box_bearing_right"]
    changed = dataclasses.replace(right, **spec)
    return dataclasses.replace(t, supports={**t.supports, "axle_box_bearing_right": changed})


def test_truth_takes_each_fault_from_its_own_bearing():
    # A spall on the right axle box's bearing, here with 19 rollers of 30 mm on 225 mm:
    # BPFO = N/2·f·(1 - d/D) = 9.5 · 5.77 Hz · (1 - 0.1333) at 60 km/h (Randall & Antoni
    # 2011, eq. 1), not the left (sensor's) bearing's 17-roller value.
    left = load_transmission(default_config()).supports["axle_box_bearing_left"]
    t = with_right_bearing(roller_bearing=dataclasses.replace(
        left.roller_bearing, rollers=19, roller_diameter=0.030))
    chosen = scenario("outer_race")
    chosen = dataclasses.replace(chosen, faults=dataclasses.replace(
        chosen.faults, outer_race=dataclasses.replace(chosen.faults.outer_race,
                                                      bearing="axle_box_bearing_right")))
    sim = Simulation(t, chosen)
    axle_hz = 5.0
    outer = sim.ground_truth(axle_hz)["faults"][0]
    assert outer["frequency_hz"] == pytest.approx(9.5 * axle_hz * (1 - 0.030 / 0.225))
    assert sim.sensor_bearing == "axle_box_bearing_left"
    assert sim.ground_truth(axle_hz)["frequencies"]["bpfo_hz"] == pytest.approx(
        8.5 * axle_hz * (1 - 0.034 / 0.225))


def test_a_roller_bearing_off_the_axle_is_refused():
    # The cage (and so every roller and defect) follows the axle's speed: a roller bearing
    # on the pinion shaft would turn at the wrong rate, so the engine refuses it.
    t = with_right_bearing(shaft="pinion_shaft", position=0.1)
    with pytest.raises(ConfigError, match="axle_box_bearing_right is on 'pinion_shaft'"):
        Simulation(t, scenario("healthy"))


def test_speed_ramp_and_mid_run_fault_injection():
    chosen = dataclasses.replace(scenario("healthy"), operation=dataclasses.replace(
        scenario("healthy").operation, profile_times=[0.0, 1.0],
        profile_speeds_kmh=[60.0, 90.0]))
    sim = Simulation(load_transmission(default_config()), chosen)
    blocks = [sim.step(1280) for _ in range(20)]
    speed = np.concatenate([b.axle_speed_hz for b in blocks])
    # v/(πD): 60 km/h -> 5.77 Hz, 90 km/h -> 8.65 Hz on a 0.92 m wheel.
    assert speed[0] == pytest.approx(60 / 3.6 / (math.pi * 0.92), rel=1e-3)
    assert speed[-1] == pytest.approx(90 / 3.6 / (math.pi * 0.92), rel=1e-3)
    pulses = np.concatenate([b.pulse_times for b in blocks])
    # Each revolution takes 1/f at its midpoint (exact for a linear ramp: ∫f dt over the
    # period = f(mid)·T = 1), 155 ms at the start down to 119 ms; measured within 1.4e-5.
    period, mid = np.diff(pulses), (pulses[1:] + pulses[:-1]) / 2
    mid_hz = (60.0 + 30.0 * np.clip(mid, 0.0, 1.0)) / 3.6 / (math.pi * 0.92)
    assert len(period) >= 5
    np.testing.assert_allclose(mid_hz * period, 1.0, atol=1e-4)
    faulty = dataclasses.replace(chosen, faults=load_scenario(scenario_file("outer_race")).faults)
    sim.reconfigure(faulty)
    after = np.concatenate([sim.step(1024).accel[:, 2] for _ in range(75)])
    freqs, ses = envelope_spectrum(after[2560:])
    bpfo = bearing_frequencies(sim.bearing_geometry, 90 / 3.6 / (math.pi * 0.92)).bpfo
    assert line_db(freqs, ses, bpfo) > 10
    assert all(np.isfinite(after))


def test_propagators_of_a_ramp_are_built_ahead_on_the_worker_and_change_nothing(monkeypatch):
    # Built on the caller's thread, each rebuild (0.1 s) stalled the live simulator's block,
    # and a 61.7-100 km/h ramp over 15 s made 85 late blocks (a review); ahead on the
    # worker the samples must be the same bytes.
    chosen = dataclasses.replace(scenario("healthy"), operation=dataclasses.replace(
        scenario("healthy").operation, profile_times=[0.0, 1.0],
        profile_speeds_kmh=[60.0, 72.0]))  # 20 % in 1 s: 8 rebuilds, each just over 2 %
    transmission = load_transmission(default_config())
    runs = {}
    for ahead in (True, False):
        if not ahead:
            monkeypatch.setattr(simulation, "_PROPAGATORS", NoWorker())
        sim = Simulation(transmission, chosen)
        built = []

        def build(speed, made=sim._build_propagator, built=built):
            built.append(threading.current_thread().name)
            return made(speed)

        sim._build_propagator = build
        runs[ahead] = np.concatenate([sim.step(1024).accel for _ in range(30)])
        assert len(built) == 8 and set(built) == ({"rotor_sim-propagators_0"} if ahead else
                                                  {threading.current_thread().name})
    np.testing.assert_array_equal(runs[True], runs[False])


def test_a_phonic_wheel_gives_every_tooth_on_the_tacho_and_one_pulse_a_revolution():
    # A review: with 4 pulses a revolution, once_per_rev carried all 4, which the
    # diagnostics read as 4 x the axle speed (a gear ERROR at 4 x the mesh frequency).
    sim = Simulation(load_transmission(default_config()),
                     scenario("healthy", tacho_pulses_per_rev=4))
    blocks = [sim.step(1024) for _ in range(50)]  # 2 s
    axle_hz = float(np.mean(np.concatenate([b.axle_speed_hz for b in blocks])))
    pulses = np.concatenate([b.pulse_times for b in blocks])
    np.testing.assert_allclose(np.diff(pulses), 1.0 / axle_hz, rtol=1e-3)
    tacho = np.concatenate([b.tacho for b in blocks])
    rising = np.count_nonzero((tacho[1:] > 2.5) & (tacho[:-1] <= 2.5))
    assert abs(rising - 4 * len(pulses)) <= 4  # every tooth, up to a revolution's at the ends


def test_a_profile_set_from_the_running_speed_keeps_the_propagator():
    # Setting a profile live rebuilt the propagator even where it started at the running
    # speed: 0.1 s of building that made the live simulator late by 3-6 blocks.
    sim = Simulation(load_transmission(default_config()), scenario("healthy"))
    sim.step(1024)
    kept = sim._propagator
    speed = sim.scenario.operation.speed_kmh
    sim.reconfigure(dataclasses.replace(sim.scenario, operation=dataclasses.replace(
        sim.scenario.operation, profile_times=[sim.time, sim.time + 10.0],
        profile_speeds_kmh=[speed, 1.5 * speed])))
    assert sim._propagator is kept
    sim.reconfigure(dataclasses.replace(sim.scenario, operation=dataclasses.replace(
        sim.scenario.operation, profile_times=None, profile_speeds_kmh=None,
        speed_kmh=1.1 * speed)))  # 10 % away: a new one
    assert sim._propagator is not kept


def test_impossible_faults_are_refused_before_the_run():
    transmission = load_transmission(default_config())
    base = scenario("outer_race")
    wide = dataclasses.replace(base, faults=dataclasses.replace(
        base.faults, outer_race=dataclasses.replace(base.faults.outer_race, width=0.04)))
    with pytest.raises(ConfigError, match=r"outer_spall\.width = 0\.04 m must lie in"):
        Simulation(transmission, wide)
    crack = load_scenario(scenario_file("root_crack"))
    deep = dataclasses.replace(crack, faults=dataclasses.replace(
        crack.faults, root_crack=dataclasses.replace(crack.faults.root_crack, length=0.02)))
    with pytest.raises(ConfigError, match="crack"):
        Simulation(transmission, deep)
    nowhere = dataclasses.replace(base, faults=dataclasses.replace(
        base.faults, outer_race=dataclasses.replace(base.faults.outer_race, bearing="nope")))
    with pytest.raises(ConfigError, match=r"faults\.outer_race\.bearing = 'nope'"):
        Simulation(transmission, nowhere)


def test_numerically_unstable_setting_is_refused():
    slow = scenario("healthy", output_rate_hz=2000.0, oversampling=1, dynamic_cutoff_hz=1000.0,
                    mount_resonance_hz=500.0)
    with pytest.raises(ConfigError, match=r"internal rate 2000 Hz .* too slow"):
        Simulation(load_transmission(default_config()), slow)


def test_a_dynamic_cutoff_too_low_for_stability_is_named_with_one_that_works():
    # Modes above the cutoff respond within the step: at 1000 Hz their compliance alone
    # exceeds the loop gain allowed, and the message blamed the rate only (which cannot help).
    transmission = load_transmission(default_config())
    with pytest.raises(ConfigError) as caught:
        Simulation(transmission, scenario("healthy", dynamic_cutoff_hz=1000.0))
    message = str(caught.value)
    assert "with engine.dynamic_cutoff_hz = 1000 Hz: explicit loop gain 0.90" in message
    assert "raise engine.dynamic_cutoff_hz to 8000 Hz; a higher rate alone cannot help" in message
    Simulation(transmission, scenario("healthy", dynamic_cutoff_hz=8000.0))  # as proposed


def test_non_finite_state_stops_with_time_and_no_samples():
    sim = Simulation(load_transmission(default_config()), scenario("healthy"))
    sim.step(256)
    time_before = sim.time
    sim._wr[:] = np.nan  # a state gone wrong
    with pytest.raises(SimulationError, match=r"state not finite at t = 0\.0100\d+ s"):
        sim.step(256)
    assert sim.time == time_before


def test_speed_in_rpm_and_51k_output():
    # The seed's n1 = 1600 rpm on the motor (pinion) is 1600/60 · 14/63 · π · 0.92 m
    # = 17.13 m/s = 61.66 km/h of train speed.
    base = scenario("healthy", output_rate_hz=51200.0)
    chosen = dataclasses.replace(base, operation=dataclasses.replace(base.operation,
                                                                     speed_rpm=1600.0))
    sim = Simulation(load_transmission(default_config()), chosen)
    assert sim.scenario.operation.speed_kmh == pytest.approx(61.66, abs=0.01)
    block = sim.step(2048)
    assert block.fs_hz == 51200.0 and block.accel.shape == (2048, 3)
    assert np.all(np.isfinite(block.accel))
    assert block.axle_speed_hz.mean() == pytest.approx(1600 / 60 * 14 / 63, rel=1e-6)


def write_scenario(path, *lines: str):
    """A scenario params file named ``x`` with ``lines`` under its ``scenario`` key."""
    path.write_text("/**:\n  ros__parameters:\n    scenario:\n      name: x\n"
                    + "".join(f"      {line}\n" for line in lines))
    return path


def test_a_speed_in_kmh_and_in_rpm_together_are_refused(tmp_path):
    # speed_rpm silently won over speed_kmh; 0 rpm (its default) means unused.
    path = write_scenario(tmp_path / "both.yaml", "operation: {speed_kmh: 61.7, speed_rpm: 3000.0}")
    with pytest.raises(ConfigError, match=r"both\.yaml: scenario\.operation\.speed_kmh and "
                                          r"scenario\.operation\.speed_rpm: give one of them$"):
        load_scenario(path)
    path.write_text(path.read_text().replace("3000.0", "0.0"))
    assert load_scenario(path).operation.speed_kmh == 61.7
    path.write_text(path.read_text().replace("speed_kmh: 61.7, speed_rpm: 0.0", "speed_rpm: 3e3"))
    assert load_scenario(path).operation.speed_rpm == 3000.0


def test_scenario_file_mistakes_name_file_and_key(tmp_path):
    path = write_scenario(tmp_path / "bad.yaml", "operation: {speed_kmh: 61.7, torque: 3}")
    with pytest.raises(ConfigError, match=r"bad\.yaml: scenario\.operation\.torque: unknown key"):
        load_scenario(path)
    write_scenario(path, "operation: {speed_kmh: 6170}")
    with pytest.raises(ConfigError, match=r"speed_kmh = 6170 km/h: out of range \(allowed 0 to "
                                          r"500 km/h\)"):
        load_scenario(path)
    write_scenario(path, "faults:",
                   "  wheel_polygon: {wheel: wheel_left, orders: [2.5], amplitudes: [1.0e-5]}")
    with pytest.raises(ConfigError, match=r"wheel_polygon\.orders\[0\]: expected a whole number"):
        load_scenario(path)
    # A dimensionless whole number: no unit "1", the bound written out.
    write_scenario(path, "seed: -2")
    with pytest.raises(ConfigError, match=r"bad\.yaml: scenario\.seed = -2: out of range "
                                          r"\(allowed 0 to 2147483647\)$"):
        load_scenario(path)


@pytest.mark.parametrize(("engine_and_sensor", "expected"), [
    # The engine's checks named their own arguments (wavelengths[0], resonance_hz).
    ("engine: {track_wavelength_min: 5.0}",
     r"scenario\.engine: track_wavelength_min = 5 m: must be below track_wavelength_max = 3 m$"),
    ("engine: {track_wavelength_min: 0.05}",  # four samples of the 0.025 m track
     r"scenario\.engine\.track_wavelength_min = 0\.05 m: out of range \(allowed 0\.1 to 100 m\)$"),
    ("sensor: {mount_resonance_hz: 50000}",
     r"scenario: sensor\.mount_resonance_hz = 50000 Hz: allowed up to 23040 Hz, 0\.45 x the "
     r"internal rate engine\.output_rate_hz x engine\.oversampling = 51200 Hz"),
])
def test_engine_limits_are_refused_at_load_by_their_scenario_keys(tmp_path, engine_and_sensor,
                                                                   expected):
    path = write_scenario(tmp_path / "bad.yaml", engine_and_sensor)
    with pytest.raises(ConfigError, match=expected):
        load_scenario(path)


def test_a_fault_on_a_missing_component_names_the_scenario_file(tmp_path):
    path = write_scenario(tmp_path / "bad.yaml", "faults:",
                          "  outer_race: {bearing: no_such_bearing, width: 1.0e-3}")
    with pytest.raises(ConfigError, match=r"bad\.yaml: faults\.outer_race\.bearing = "
                                          r"'no_such_bearing': not a roller bearing"):
        load_scenario(path, load_transmission(default_config()))
