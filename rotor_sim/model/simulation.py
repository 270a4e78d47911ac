"""The real-time time-domain engine: ``Simulation(transmission, scenario).step(n)``.

How it runs (DESIGN.md §5):

1. The FE model is assembled; the nonlinear contacts (roller bearings, gear mesh with its
   time-varying stiffness and backlash, wheel-rail Hertz contact) are found and their
   static equilibrium under the axle-box loads, gravity and the traction torque is solved.
2. Their tangent stiffnesses at that equilibrium go into the linear part, which is reduced
   by Craig-Bampton (contact, load and sensor DOFs as the boundary) and propagated exactly,
   mode by mode, with a first-order hold on the contact forces (``propagator``).
3. Each internal step predicts the contact forces by linear extrapolation, propagates,
   evaluates the nonlinear forces at the new state and corrects (PEC). Only the difference
   between the nonlinear force and its tangent is treated explicitly.
4. The housing acceleration goes through the accelerometer and DAQ model (mount resonance,
   noise, anti-alias FIR, decimation, ADC) to the output rate; the tachometer gives pulses.

Angles follow the nominal kinematics (speed profile); the model's DOFs are the vibration
about it. The propagator is rebuilt when the speed has changed by ``REBUILD_SPEED_CHANGE``.
"""

import dataclasses
import json
import math
from concurrent.futures import Future
from dataclasses import dataclass, fields

import numpy as np
from numba import njit
from scipy import signal

from rotor_sim.model import bearing as bearing_model
from rotor_sim.model import wheel_rail as wheel_model
from rotor_sim.model.assembly import RotorModel, assemble
from rotor_sim.model.config import ConfigError, Transmission, allowed_range
from rotor_sim.model.kinematics import BearingGeometry, bearing_frequencies
from rotor_sim.model.mesh_stiffness import (
    GearPair,
    ToothCrack,
    ToothSpall,
    band_limited,
    mesh_force,
    mesh_stiffness_table,
)
from rotor_sim.model.propagator import Propagator, build_propagator
from rotor_sim.model.reduction import craig_bampton, reduce_matrix, reduce_vector
from rotor_sim.model.scenario import TRACK_SPACING, Engine, Scenario
from rotor_sim.model.sensors import (
    Accelerometer,
    AccelerometerChannel,
    Daq,
    Tachometer,
    TachometerChannel,
    pulse_train,
)
from rotor_sim.model.shaft_element import DOFS_PER_NODE, THETA, V, W
from rotor_sim.worker import Worker

# Relative speed change that triggers a new propagator (about 0.1 s of eigen-decomposition):
# the speed enters only the gyroscopic and creep damping terms, which change little in 2 %;
# the angles always follow the exact speed.
REBUILD_SPEED_CHANGE = 0.02
#: How far ahead (simulated s) :meth:`Simulation.step` looks along the speed profile for the
#: next rebuild, to have the worker thread build that propagator meanwhile: built on the
#: caller's thread, each (0.12-0.2 s here) stalled a block, and a 61.7-100 km/h ramp over
#: 15 s made 85 late blocks live (a review; none now, benchmarks/speed_ramp.py).
REBUILD_LOOKAHEAD_S = 1.0
#: Builds the propagators ahead (LAPACK releases the GIL).
_PROPAGATORS = Worker("rotor_sim-propagators")
MAX_LOOP_GAIN = 0.25  # spectral radius of K_t·Y1 allowed for the explicit contact forces
MESH_POINTS_PER_TOOTH = 256
#: The kernel's mesh tables keep the orders below the DAQ's alias-free band edge (0.45 x the
#: output rate, ``sensors.Daq.passband``) whole and none above the output Nyquist
MESH_BAND = (0.45, 0.50)
TRACK_LENGTH = 2000.0  # m of rail profile (periodic)


class SimulationError(RuntimeError):
    """The run cannot go on (non-finite state); the message names the time and the state."""


@dataclass(frozen=True)
class Block:
    """One block of output samples.

    Attributes:
        t0: time of the first sample, s.
        fs_hz: sample rate, Hz.
        accel: (n, 3) housing acceleration in the sensor frame (x along the track, y along
            the axle, z up), m/s².
        tacho: (n,) tachometer signal, V (5 V pulses).
        pulse_times: axle once-per-rev pulse times in this block, s (with a tachometer of
            several pulses a revolution, ``tacho`` carries them all, this one of each).
        axle_speed_hz: (n,) axle rotation frequency, Hz.
        pinion_angle, axle_angle: (n,) nominal shaft angles, rad.
        truth: active faults with their characteristic frequencies (``ground_truth``).
    """

    t0: float
    fs_hz: float
    accel: np.ndarray
    tacho: np.ndarray
    pulse_times: np.ndarray
    axle_speed_hz: np.ndarray
    pinion_angle: np.ndarray
    axle_angle: np.ndarray
    truth: dict

    @property
    def samples(self) -> np.ndarray:
        """(n, 4) table ax, ay, az, tacho (the ``accel`` topic's fields)."""
        return np.column_stack([self.accel, self.tacho])


@dataclass
class _Contacts:
    """Index bookkeeping of the nonlinear contacts (input/output slots and DOFs)."""

    bearing_names: list[str]
    bearing_shaft: list[int]
    bearing_housing: list[int]
    bearing_params: np.ndarray
    mesh_h: np.ndarray
    mesh_dofs: list[int]
    wheel_names: list[str]
    wheel_dofs: list[int]
    wheel_params: np.ndarray
    wheel_polygons: np.ndarray  # ΔR over one revolution (wheels, points), polygon_tables
    wheel_tracks: np.ndarray

    @property
    def n_inputs(self) -> int:
        return 2 * len(self.bearing_names) + 1 + len(self.wheel_names)


class CageKinematics:
    """Cage angles of the roller bearings with random slip, continuous across blocks.

    Rollers slip: the cage turns at FTF/f_shaft·(1 + ε(t)) of the shaft speed, with ε an
    Ornstein-Uhlenbeck process of standard deviation ``cage_slip`` and correlation time
    ``slip_correlation_time`` (1-2 % slip: Randall & Antoni, MSSP 25 (2011) §2.1), which makes
    bearing impacts cyclostationary instead of strictly periodic. ε is drawn at a fixed
    rate and interpolated, so it is the same function of time whatever the step or block.
    """

    RATE_HZ = 2000.0

    def __init__(self, specs: list, seed: int) -> None:
        self._ratio = np.array([
            bearing_frequencies(BearingGeometry(s.rollers, s.roller_diameter, s.pitch_diameter,
                                                s.contact_angle), 1.0).ftf for s in specs])
        self._slip = np.array([s.cage_slip for s in specs])
        self._decay = np.exp(-1.0 / (self.RATE_HZ * np.array([s.slip_correlation_time
                                                               for s in specs])))
        # one generator per bearing, so the draws do not depend on the block size
        self._rngs = [np.random.default_rng([seed, 0xCA6E, b]) for b in range(len(specs))]
        self._angle = np.zeros(len(specs))
        self._samples = np.zeros((1, len(specs)))  # ε at (first + i) / RATE_HZ
        self._first = 0  # grid index of self._samples[0]; older samples are dropped

    def slip(self, t: np.ndarray) -> np.ndarray:
        """(len(t), bearings) relative slip ε at times t (s, increasing, never earlier than
        the previous call's first time)."""
        needed = int(t[-1] * self.RATE_HZ) + 2 - self._first
        while self._samples.shape[0] < needed:
            grow = max(needed - self._samples.shape[0], 1024)
            columns = []
            for b, rng in enumerate(self._rngs):
                a = self._decay[b]
                drive = self._slip[b] * math.sqrt(1 - a * a) * rng.standard_normal(grow)
                eps, _ = signal.lfilter([1.0], [1.0, -a], drive, zi=[a * self._samples[-1, b]])
                columns.append(eps)
            self._samples = np.vstack([self._samples, np.column_stack(columns)])
        done = int(t[0] * self.RATE_HZ) - self._first  # samples before this block's start
        if done < 0:
            raise ValueError(f"slip at t = {t[0]:.6f} s: the history before "
                             f"{self._first / self.RATE_HZ:.6f} s is no longer kept")
        if done > 0:  # a live run goes on for hours: keep what is still to come only
            self._samples = self._samples[done:]
            self._first += done
        grid = (self._first + np.arange(self._samples.shape[0])) / self.RATE_HZ
        return np.column_stack([np.interp(t, grid, self._samples[:, b])
                                for b in range(len(self._rngs))])

    def advance(self, t: np.ndarray, shaft_rate: np.ndarray, h: float) -> np.ndarray:
        """(steps, bearings) cage angles at the step end times t (s) for shaft speeds (rad/s)
        over steps of h (s)."""
        eps = self.slip(t)
        out = self._angle + np.cumsum(shaft_rate[:, None] * self._ratio * (1 + eps), axis=0) * h
        self._angle = out[-1].copy()
        return out


class Simulation:
    """A running simulation of one transmission under one scenario.

    Args:
        transmission: the validated description (``config.load_transmission``).
        scenario: the validated scenario (``scenario.load_scenario``).

    Raises:
        ConfigError: faults or settings that cannot be simulated, before anything runs.
    """

    def __init__(self, transmission: Transmission, scenario: Scenario) -> None:
        scenario.check_against(transmission)
        self.transmission = transmission
        self.model: RotorModel = assemble(transmission)
        self.scenario = scenario = self._in_kmh(scenario)
        engine = scenario.engine
        self.fs_out = engine.output_rate_hz
        self.fs_in = engine.output_rate_hz * engine.oversampling
        self.h = 1.0 / self.fs_in
        self._check_pinion_and_axle()
        self._build_contacts()
        self._solve_statics()
        self._reduce()
        self.time = 0.0  # s, start of the next internal step
        self._angles = np.zeros(2)  # pinion, axle (nominal), rad
        self._distance = 0.0
        self._speed = scenario.operation.speed_at(0.0)
        self._next_build: tuple[float, Future] | None = None  # (speed m/s, its propagator)
        self._looked_until = -math.inf  # s, how far ahead no rebuild was found
        self._tangents_packed = self._tangent_matrix()
        self._u = self._static_inputs.copy()
        self._u_prev = self._u.copy()
        self._set_propagator(self._build_propagator(self._speed),
                             self._q0_reduced, np.zeros(self._n_reduced))
        self._check_stability()
        self._sensors = self._build_sensors()
        self._cage = CageKinematics(
            [self.transmission.supports[n].roller_bearing for n in self.contacts.bearing_names],
            scenario.seed)
        self._samples_out = 0

    # -- set-up ---------------------------------------------------------------------------

    def _in_kmh(self, scenario: Scenario) -> Scenario:
        """The scenario with motor speeds (rpm of the reference shaft) as train speeds."""
        wheel = next(iter(self.transmission.wheels.values()), None)
        if wheel is None:
            return scenario
        ratio = abs(self.model.speed_ratio[wheel.shaft])
        kmh_per_rpm = 2 * math.pi / 60 * ratio * wheel.radius * 3.6
        return dataclasses.replace(scenario, operation=scenario.operation.in_kmh(kmh_per_rpm))

    def _check_pinion_and_axle(self) -> None:
        t = self.transmission
        if len(t.gear_meshes) != 1:
            raise ConfigError(f"the engine needs exactly one gear mesh, found {len(t.gear_meshes)}")
        if not t.wheels:
            raise ConfigError("the engine needs wheels on the rail (transmission.wheels)")
        self.mesh_name, self.mesh = next(iter(t.gear_meshes.items()))
        self.axle = self.mesh.gear.shaft
        self.axle_ratio = abs(self.model.speed_ratio[self.axle])
        self.wheel_radius = next(iter(t.wheels.values())).radius

    def _build_contacts(self) -> None:
        t, model = self.transmission, self.model
        names = [n for n, s in t.supports.items() if s.roller_bearing is not None]
        if not names:
            raise ConfigError("the engine needs a roller bearing on the wheelset axle "
                              "(transmission.supports.<name>.roller_bearing): the sensor's "
                              "bearing and its fault frequencies come from it")
        wheelset = next(iter(t.wheels.values())).shaft  # the cage follows its speed
        for name in names:
            if t.supports[name].shaft != wheelset:
                raise ConfigError(
                    f"supports.{name}.roller_bearing: the engine turns roller bearings with "
                    f"the wheelset axle ({wheelset!r}, whose speed the cage follows); "
                    f"{name} is on {t.supports[name].shaft!r} (give it stiffness_y/z instead)")
            if t.supports[name].housing in model.housing_tilts:
                raise ConfigError(
                    f"supports.{name}.roller_bearing: its housing "
                    f"{t.supports[name].housing!r} tilts (it holds bearings at more than one "
                    "axial position); the engine's roller contacts need an axle box of their "
                    "own (give this one stiffness_y/z instead)")
        specs = {name: t.supports[name].roller_bearing for name in names}
        self._geometries = {name: BearingGeometry(s.rollers, s.roller_diameter,
                                                  s.pitch_diameter, s.contact_angle)
                            for name, s in specs.items()}
        params = []
        for name in names:
            params.append(self._roller_bearing(name).pack())
        mesh_element = model.meshes[self.mesh_name]
        wheel_names = list(t.wheels)
        wheel_params, polygons, tracks = [], [], []
        rng = np.random.default_rng(self.scenario.seed)
        for name in wheel_names:
            contact = self._wheel_contact(name, int(rng.integers(2**31)))
            p, poly, track = contact.pack()
            wheel_params.append(p)
            polygons.append(poly)
            tracks.append(track)
        track_len = max(len(tr) for tr in tracks)
        track_array = np.zeros((len(wheel_names), track_len))
        for i, tr in enumerate(tracks):
            track_array[i, : len(tr)] = tr
        self.contacts = _Contacts(
            bearing_names=names,
            bearing_shaft=[model.stations[n] * DOFS_PER_NODE for n in names],
            bearing_housing=[model.housing_dofs[t.supports[n].housing][0]
                             if t.supports[n].housing else -1 for n in names],
            bearing_params=np.array(params).reshape(len(names), -1),
            mesh_h=mesh_element.compression_vector(),
            mesh_dofs=mesh_element.dofs(),
            wheel_names=wheel_names,
            wheel_dofs=[model.dof(n, "w") for n in wheel_names],
            wheel_params=np.array(wheel_params),
            wheel_polygons=wheel_model.polygon_tables(polygons),
            wheel_tracks=track_array,
        )
        self.mesh_table = self._mesh_table()

    def _roller_bearing(self, name: str) -> bearing_model.RollerBearing:
        spec = self.transmission.supports[name].roller_bearing
        faults = self.scenario.faults
        outer = faults.outer_race if faults.outer_race and faults.outer_race.bearing == name \
            else None
        inner = faults.inner_race if faults.inner_race and faults.inner_race.bearing == name \
            else None
        roller = faults.rolling_element if faults.rolling_element and \
            faults.rolling_element.bearing == name else None
        try:
            return bearing_model.RollerBearing(
                geometry=BearingGeometry(spec.rollers, spec.roller_diameter, spec.pitch_diameter,
                                         spec.contact_angle),
                roller_length=spec.roller_length,
                clearance=spec.clearance,
                outer_spall=None if outer is None else bearing_model.RaceSpall(
                    angle=outer.angle, width=outer.width, depth=outer.depth),
                inner_spall=None if inner is None else bearing_model.RaceSpall(
                    angle=inner.angle, width=inner.width, depth=inner.depth),
                roller_defect=None if roller is None else bearing_model.RollerDefect(
                    roller=roller.roller, width=roller.width, depth=roller.depth,
                    phase=roller.phase),
            )
        except ValueError as error:
            raise ConfigError(f"bearing {name!r}: {error}") from None

    def _wheel_contact(self, name: str, seed: int) -> wheel_model.WheelRailContact:
        wheel = self.transmission.wheels[name]
        faults = self.scenario.faults
        polygon = faults.wheel_polygon if faults.wheel_polygon and \
            faults.wheel_polygon.wheel == name else None
        flat = faults.wheel_flat if faults.wheel_flat and faults.wheel_flat.wheel == name else None
        track = None
        if self.scenario.engine.track_irregularity:
            engine = self.scenario.engine
            track = wheel_model.track_irregularity(
                TRACK_LENGTH, TRACK_SPACING, seed,
                wavelengths=(engine.track_wavelength_min, engine.track_wavelength_max))
        try:
            return wheel_model.WheelRailContact(
                wheel_radius=wheel.radius,
                rail_crown_radius=wheel.rail_crown_radius,
                polygon=None if polygon is None else wheel_model.Polygon(
                    orders=tuple(int(o) for o in polygon.orders),
                    amplitudes=tuple(polygon.amplitudes),
                    phases=tuple(polygon.phases or [0.0] * len(polygon.orders))),
                flat=None if flat is None else wheel_model.WheelFlat(
                    length=flat.length, depth=flat.depth or None),
                track=track,
                track_spacing=TRACK_SPACING,
            )
        except ValueError as error:
            raise ConfigError(f"wheel {name!r}: {error}") from None

    def _mesh_table(self) -> np.ndarray:
        mesh, faults = self.mesh, self.scenario.faults
        crack = faults.root_crack
        wear = faults.tooth_wear
        axle = self.transmission.shafts[mesh.gear.shaft]
        ends = np.cumsum(axle.section_lengths)
        seat = axle.outer_diameters[min(int(np.searchsorted(ends, mesh.gear.position)),
                                        len(ends) - 1)]
        try:
            pair = GearPair(
                pinion_teeth=mesh.pinion.teeth,
                gear_teeth=mesh.gear.teeth,
                module=mesh.module,
                pressure_angle=mesh.pressure_angle,
                face_width=mesh.face_width,
                pinion_shift=mesh.pinion.profile_shift,
                gear_shift=mesh.gear.profile_shift,
                young_modulus=axle.material.young_modulus,
                poisson_ratio=mesh.poisson_ratio,
                # the pinion is cut integral with its solid shaft, which has no bore: the
                # fillet foundation keeps GearPair's r_int = 25 mm for it [assumed]
                gear_bore_radius=seat / 2,
            )
            table = mesh_stiffness_table(
                pair,
                crack=None if crack is None else ToothCrack(tooth=crack.tooth,
                                                            length=crack.length,
                                                            angle=crack.angle),
                spall=None if wear is None else ToothSpall(tooth=wear.tooth, width=wear.width,
                                                           length=wear.length,
                                                           depth=wear.depth),
                # a whole number of points per tooth, or the table itself has pinion orders
                points_per_rev=MESH_POINTS_PER_TOOTH * mesh.pinion.teeth,
            )
        except ValueError as error:
            raise ConfigError(f"gear mesh {self.mesh_name!r}: {error}") from None
        self.mesh_pair = pair
        self.mesh_error = np.ascontiguousarray(table.error)
        self.mesh_mean = table.mean  # N/m, the linear part's mesh stiffness
        return np.ascontiguousarray(table.stiffness)

    def sampled_mesh_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """Mesh stiffness (N/m) and error (m) tables as the kernel samples them at the
        current speed: the pinion orders inside the output band whole, none above its
        Nyquist (``MESH_BAND``).

        Sampled at the internal rate, the mesh harmonics above its Nyquist (the stiffness
        steps between single and double contact have many) alias into the band as lines at
        |m·f_mesh − j·f_in|: at 246 km/h, harmonic 34 came out at 462 Hz with 1.2 m/s²
        where the dense reference has 3e-4 m/s². Above the output band they could reach
        the output only so. The cut rings at the contact steps (the least stiffness at
        61.7 km/h is 6 % lower than the table's).
        """
        pinion_hz = self._speed / self.wheel_radius / self.axle_ratio / (2 * math.pi)
        orders = [band * self.fs_out / max(pinion_hz, 1e-9) for band in MESH_BAND]
        return (band_limited(self.mesh_table, *orders), band_limited(self.mesh_error, *orders))

    def _linear_contact_matrix(self, stiffness: np.ndarray) -> np.ndarray:
        """Σ Pᵀ K P of the contacts for per-contact tangent stiffnesses (bearings 2x2 each,
        then the mesh, then the wheels)."""
        c = self.contacts
        n = self.model.n_dofs
        K = np.zeros((n, n))
        P = self._input_patterns()
        for b in range(len(c.bearing_names)):
            cols = P[:, 2 * b: 2 * b + 2]
            K += cols @ stiffness[b] @ cols.T
        offset = 2 * len(c.bearing_names)
        for i in range(1 + len(c.wheel_names)):
            col = P[:, offset + i: offset + i + 1]
            K += stiffness[len(c.bearing_names) + i] * (col @ col.T)
        return K

    def _input_patterns(self) -> np.ndarray:
        """(n_dofs, n_inputs) generalised force of a unit value of each contact input."""
        c = self.contacts
        P = np.zeros((self.model.n_dofs, c.n_inputs))
        for b, (shaft, housing) in enumerate(zip(c.bearing_shaft, c.bearing_housing,
                                                 strict=True)):
            for axis, dof in enumerate((V, W)):
                P[shaft + dof, 2 * b + axis] = 1.0
                if housing >= 0:
                    P[housing + axis, 2 * b + axis] = -1.0
        m = 2 * len(c.bearing_names)
        P[c.mesh_dofs, m] = c.mesh_h
        for i, dof in enumerate(c.wheel_dofs):
            P[dof, m + 1 + i] = 1.0
        return P

    def _structure_without_contacts(self) -> np.ndarray:
        """K of the model less the linear springs that the nonlinear contacts replace."""
        t, model = self.transmission, self.model
        K = model.K.copy()
        scratch = np.zeros_like(K)
        for name in self.contacts.bearing_names:
            s = t.supports[name]
            removed = np.zeros_like(K)
            model.support_spring(name, (s.stiffness_y, s.stiffness_z),
                                 (0.0, 0.0)).add_to(removed, scratch)
            K -= removed
        model.meshes[self.mesh_name].add_to(K, -self.mesh.mesh_stiffness)
        for name, dof in zip(self.contacts.wheel_names, self.contacts.wheel_dofs, strict=True):
            K[dof, dof] -= t.wheels[name].contact_stiffness_z
        return K

    def _external_loads(self) -> np.ndarray:
        """Static loads: gravity, axle-box loads (down), traction torque and wheel reaction.

        The box load goes on each axle box (:meth:`axle_boxes`); the gearbox, hung on the
        axle, carries only its own weight (a review: the box load on it too had put 209 kN
        on the rails where 2 x 65 kN and the weights make 144 kN)."""
        model, op = self.model, self.scenario.operation
        f = np.zeros(model.n_dofs)
        vertical = np.zeros(model.n_dofs)
        vertical[W:len(model.nodes) * DOFS_PER_NODE:DOFS_PER_NODE] = 1.0
        for _, (_, w) in model.housing_dofs.items():
            vertical[w] = 1.0
        f -= op.gravity * (model.M @ vertical)
        for name in self.axle_boxes():
            f[model.housing_dofs[name][1]] -= op.axle_box_load
        motor = self._motor_dof()
        f[motor] += op.traction_torque
        ratio = self.model.speed_ratio[self.axle]
        wheels = [model.dof(n, "theta") for n in self.contacts.wheel_names]
        for dof in wheels:
            f[dof] -= op.traction_torque / (len(wheels) * ratio)
        return f

    def axle_boxes(self) -> list[str]:
        """The housings the box load acts on: those holding bearings of the wheelset axle and
        of no other shaft (a gearbox holds the pinion shaft's as well).

        Raises:
            ConfigError: a box load is given and no housing is an axle box.
        """
        t = self.transmission
        held: dict[str, set[str]] = {}
        for support in t.supports.values():
            if support.housing:
                held.setdefault(support.housing, set()).add(support.shaft)
        boxes = sorted(name for name, shafts in held.items() if shafts == {self.axle})
        if not boxes and self.scenario.operation.axle_box_load > 0.0:
            raise ConfigError(
                f"operation.axle_box_load = {self.scenario.operation.axle_box_load:g} N: no "
                f"axle box to put it on (a housing holding bearings of {self.axle!r} alone)")
        return boxes

    def _motor_dof(self) -> int:
        """θ DOF where the traction torque acts: the heaviest polar inertia on the pinion
        shaft (the motor rotor), else the pinion."""
        t = self.transmission
        discs = [(d.polar_inertia, n) for n, d in t.discs.items()
                 if d.shaft == self.mesh.pinion.shaft]
        name = max(discs)[1] if discs else f"{self.mesh_name}.pinion"
        return self.model.dof(name, "theta")

    def _solve_statics(self) -> None:
        """Newton iteration on K_s q + contact restoring forces = loads."""
        model, c = self.model, self.contacts
        self._K_structure = self._structure_without_contacts()
        loads = self._external_loads()
        P = self._input_patterns()
        n_b = len(c.bearing_names)
        rigid = _rigid_rotation(model)
        regular = 1e-8 * np.abs(self._K_structure).max() * np.outer(rigid, rigid)
        q = np.zeros(model.n_dofs)
        tangent = [np.eye(2) * 1e9 for _ in range(n_b)] + [self.mesh_mean]
        tangent += [1e9] * len(c.wheel_names)
        for _ in range(60):
            restoring, tangent = self._contact_state(q, P, tangent)
            residual = loads - self._K_structure @ q - P @ restoring
            J = self._K_structure + self._linear_contact_matrix(tangent) + regular
            dq = np.linalg.solve(J, residual)
            q += dq
            if np.abs(dq).max() < 1e-13:
                break
        else:
            raise SimulationError("static equilibrium did not converge (check loads/clearance)")
        _, tangent = self._contact_state(q, P, tangent)
        self.q0 = q
        self.tangents = tangent
        self._P = P
        self._loads = loads

    def static_loads(self) -> dict[str, float]:
        """Vertical load on each roller bearing and wheel at static equilibrium, N: what the
        housing presses down on the bearing's rollers, and the wheel on the rail."""
        c = self.contacts
        restoring, _ = self._contact_state(self.q0, self._P, self.tangents)
        n_b = len(c.bearing_names)
        loads = {name: float(restoring[2 * b + 1]) for b, name in enumerate(c.bearing_names)}
        loads.update({name: -float(restoring[2 * n_b + 1 + i])
                      for i, name in enumerate(c.wheel_names)})
        return loads

    def _tangent_times(self, tangent: list, d: np.ndarray) -> np.ndarray:
        n_b = len(self.contacts.bearing_names)
        out = np.empty_like(d)
        for b in range(n_b):
            out[2 * b: 2 * b + 2] = tangent[b] @ d[2 * b: 2 * b + 2]
        out[2 * n_b:] = np.array(tangent[n_b:]) * d[2 * n_b:]
        return out

    def _contact_state(self, q: np.ndarray, P: np.ndarray,
                       tangent: list) -> tuple[np.ndarray, list]:
        """Restoring contact forces R (per input, resisting the deflection) and tangents."""
        c = self.contacts
        d = P.T @ q
        n_b = len(c.bearing_names)
        R = np.zeros(c.n_inputs)
        new = list(tangent)
        out = np.empty(6)
        for b in range(n_b):
            bearing_model.roller_forces(d[2 * b], d[2 * b + 1], 0.0, 0.0, 0.0, 0.0,
                                        c.bearing_params[b], out)  # cage and shaft at 0
            R[2 * b: 2 * b + 2] = -out[:2]
            new[b] = np.array([[out[2], out[3]], [out[4], out[5]]]) + np.eye(2) * 1e3
        k_mesh = self.mesh_mean
        R[2 * n_b] = k_mesh * d[2 * n_b]
        new[n_b] = k_mesh
        wout = np.empty(2)
        offsets = self.wheel_offsets(np.zeros(1), np.zeros(1))[0]
        for i in range(len(c.wheel_names)):
            w = d[2 * n_b + 1 + i]
            wheel_model.wheel_rail_force(offsets[i] - w, 0.0, c.wheel_params[i], wout)
            R[2 * n_b + 1 + i] = -wout[0]
            new[n_b + 1 + i] = max(wout[1], 1e6)
        return R, new

    def _boundary_dofs(self) -> list[int]:
        c, model = self.contacts, self.model
        dofs = []
        for shaft, housing in zip(c.bearing_shaft, c.bearing_housing, strict=True):
            dofs += [shaft + V, shaft + W]
            if housing >= 0:
                dofs += [housing, housing + 1]
        dofs += c.mesh_dofs + c.wheel_dofs
        dofs += list(model.housing_dofs[self.scenario.sensor.housing])
        dofs += [self._motor_dof()] + [model.dof(n, "theta") for n in c.wheel_names]
        return sorted(set(dofs))

    def _reduce(self) -> None:
        K_lin = self._K_structure + self._linear_contact_matrix(self.tangents)
        self._reduction = craig_bampton(self.model.M, K_lin, self._boundary_dofs(),
                                        self.scenario.engine.interior_cutoff_hz)
        r = self._reduction
        self._n_reduced = r.size
        self._M_r = reduce_matrix(r, self.model.M)
        self._K_r = reduce_matrix(r, K_lin)
        self._C_r = reduce_matrix(r, self.model.C)
        self._G_r = reduce_matrix(r, self.model.G)
        self._creep_r = reduce_matrix(r, self.model.creep)
        self._P_r = reduce_vector(r, self._P)
        self._loads_r = reduce_vector(r, self._loads)
        self._q0_reduced, self._static_inputs = self._reduced_statics()
        sensor = self.model.housing_dofs[self.scenario.sensor.housing]
        n_in = self.contacts.n_inputs
        d_rows = self._P_r.T  # contact deflections
        a_rows = np.zeros((2, r.size))
        for i, dof in enumerate(sensor):
            a_rows[i] = r.T[dof]
        self._rows = (d_rows, np.zeros((0, r.size)), a_rows)
        self._n_inputs = n_in

    def _check_stability(self) -> None:
        """Refuse an internal step too long for the explicit contact forces.

        Only the difference between each contact force and its tangent is explicit; in the
        worst case (a contact lost entirely) that is the whole tangent stiffness K_t, fed
        back within the step through Y1 (deflection per unit input, ``_Kernel``). The PEC
        scheme stays well clear of instability while the loop gain ρ(K_t·Y1) is small.
        Modes above ``engine.dynamic_cutoff_hz`` respond quasi-statically, within the step,
        so a low cutoff raises the gain as a short step does not.

        Raises:
            ConfigError: naming the rate needed and a cutoff that would do.
        """
        p = self._propagator
        gain = self._loop_gain(self._kernel_arrays[[f.name for f in fields(_Kernel)].index("y1")])
        if gain <= MAX_LOOP_GAIN:
            return
        cutoff = self.scenario.engine.dynamic_cutoff_hz
        if self._loop_gain(p.feedthrough) <= MAX_LOOP_GAIN:
            needed = self.fs_in * math.sqrt(gain / MAX_LOOP_GAIN)
            rate = f"raise engine.oversampling or engine.output_rate_hz to reach about " \
                   f"{needed:.0f} Hz"
        else:  # the quasi-static modes' compliance alone is too much, at any step
            rate = "a higher rate alone cannot help (the modes above the cutoff respond within " \
                   "any step)"
        stable = self._stable_cutoff_hz()
        remedy = f"raise engine.dynamic_cutoff_hz to {stable:g} Hz" if stable else \
            "no engine.dynamic_cutoff_hz in its range alone helps"
        raise ConfigError(
            f"engine: internal rate {self.fs_in:g} Hz (output_rate_hz x oversampling) is "
            f"too slow for the contact stiffness with engine.dynamic_cutoff_hz = {cutoff:g} "
            f"Hz: explicit loop gain {gain:.2f}, allowed {MAX_LOOP_GAIN}; {remedy}; {rate}"
        )

    def _loop_gain(self, compliance: np.ndarray) -> float:
        """Spectral radius of K_t·Y for Y, the contact deflections within a step per unit
        contact input (m/N; its first n_inputs rows and columns are used)."""
        n_in = self.contacts.n_inputs
        k_t = np.zeros((n_in, n_in))
        t = self._tangents_packed
        n_b = len(self.contacts.bearing_names)
        for b in range(n_b):
            k_t[2 * b: 2 * b + 2, 2 * b: 2 * b + 2] = t[b]
        for i in range(n_in - 2 * n_b):
            k_t[2 * n_b + i, 2 * n_b + i] = t[n_b + i, 0, 0]
        return float(np.max(np.abs(np.linalg.eigvals(k_t @ compliance[:n_in, :n_in]))))

    def _stable_cutoff_hz(self) -> float | None:
        """The first of 2, 4, 8, ... times ``engine.dynamic_cutoff_hz`` within its allowed
        range at which the loop gain is allowed, Hz; None if there is none."""
        high = allowed_range(Engine, "dynamic_cutoff_hz")[1]
        cutoff = 2 * self.scenario.engine.dynamic_cutoff_hz
        while cutoff <= high:
            kernel = _Kernel.from_propagator(self._build_propagator(self._speed, cutoff))
            if self._loop_gain(kernel.y1) <= MAX_LOOP_GAIN:
                return cutoff
            cutoff *= 2
        return None

    def _reduced_statics(self) -> tuple[np.ndarray, np.ndarray]:
        """Static state of the reduced model (Newton from the full model's solution), and
        the contact inputs u = K_t·d - R(d) there."""
        r = self._reduction
        q = np.linalg.lstsq(r.T, self.q0, rcond=None)[0]
        K_lin = self._K_r
        rigid = reduce_vector(r, _rigid_rotation(self.model))
        regular = 1e-8 * np.abs(K_lin).max() * np.outer(rigid, rigid) / (rigid @ rigid)
        for _ in range(30):
            full = r.T @ q
            restoring, _ = self._contact_state(full, self._P, self.tangents)
            u = self._tangent_times(self.tangents, self._P.T @ full) - restoring
            residual = self._loads_r + self._P_r @ u - K_lin @ q
            dq = np.linalg.solve(K_lin + regular, residual)
            q += dq
            if np.abs(dq).max() < 1e-14:
                break
        return q, u

    def _build_propagator(self, speed_mps: float,
                          dynamic_cutoff_hz: float | None = None) -> Propagator:
        """The propagator at a train speed (m/s) and a dynamic cutoff (Hz; default the
        engine's)."""
        reference = speed_mps / (self.wheel_radius * self.axle_ratio)  # pinion rad/s
        creep_speed = max(speed_mps, 1.0)
        D = self._C_r + self._creep_r / creep_speed + reference * self._G_r
        inputs = np.column_stack([self._P_r, self._loads_r])
        d_rows, v_rows, a_rows = self._rows
        engine = self.scenario.engine
        cutoff = engine.dynamic_cutoff_hz if dynamic_cutoff_hz is None else dynamic_cutoff_hz
        return build_propagator(self._M_r, D, self._K_r, inputs, d_rows, v_rows, a_rows, self.h,
                                cutoff, engine.dominance_floor)

    def _build_sensors(self) -> tuple[list[AccelerometerChannel], TachometerChannel]:
        s, seed = self.scenario.sensor, self.scenario.seed
        accelerometer = Accelerometer(sensitivity=s.sensitivity, noise_density=s.noise_density,
                                      range_ms2=s.range, resonance_hz=s.mount_resonance_hz,
                                      resonance_q=s.mount_resonance_q)
        daq = Daq(output_rate_hz=self.fs_out, adc_bits=s.adc_bits,
                  full_scale_v=max(5.0, 1.01 * s.range * s.sensitivity))
        try:
            channels = [AccelerometerChannel(accelerometer, daq, self.fs_in, seed * 7 + i)
                        for i in range(3)]
        except ValueError as error:
            raise ConfigError(f"sensor: {error}") from None
        tacho = TachometerChannel(Tachometer(pulses_per_rev=s.tacho_pulses_per_rev,
                                             jitter_s=s.tacho_jitter), seed * 7 + 3)
        return channels, tacho

    # -- running --------------------------------------------------------------------------

    @property
    def delay_s(self) -> float:
        """Anti-alias filter delay of the accelerometer channels, s."""
        return self._sensors[0][0].delay_s

    def characteristic_frequencies(self, axle_hz: float, bearing: str | None = None) -> dict:
        """Fault frequencies at an axle speed (Hz): mesh, and those of roller bearing
        ``bearing`` (default: the sensor's, :attr:`sensor_bearing`)."""
        pinion_hz = axle_hz / self.axle_ratio
        f = bearing_frequencies(self.geometry_of(bearing or self.sensor_bearing), axle_hz)
        return {"axle_hz": axle_hz, "pinion_hz": pinion_hz,
                "mesh_hz": self.mesh.pinion.teeth * pinion_hz,
                "ftf_hz": f.ftf, "bpfo_hz": f.bpfo, "bpfi_hz": f.bpfi, "bsf_hz": f.bsf}

    def ground_truth(self, axle_hz: float) -> dict:
        """The injected faults with their characteristic frequencies at axle speed
        ``axle_hz`` (component names as ``kinematics.COMPONENTS``); ``order`` is each
        frequency in multiples of the axle speed, which holds when the speed varies."""
        f = self.characteristic_frequencies(axle_hz)
        faults = self.scenario.faults
        active = []
        for component, fault in (("bearing_outer_race", faults.outer_race),
                                 ("bearing_inner_race", faults.inner_race),
                                 ("bearing_rolling_element", faults.rolling_element)):
            if fault:
                own = bearing_frequencies(self.geometry_of(fault.bearing), axle_hz)
                line, sideband = {"bearing_outer_race": (own.bpfo, None),
                                  "bearing_inner_race": (own.bpfi, axle_hz),
                                  "bearing_rolling_element": (2 * own.bsf, own.ftf)}[component]
                entry = {"component": component, "location": fault.bearing,
                         "severity_m": fault.width, "frequency_hz": line}
                if sideband is not None:
                    entry["sideband_hz"] = sideband
                active.append(entry)
        for key in ("root_crack", "tooth_wear"):
            fault = getattr(faults, key)
            if fault:
                active.append({"component": "gear", "kind": key, "location": fault.mesh,
                               "severity_m": fault.length, "frequency_hz": f["mesh_hz"],
                               "sideband_hz": f["pinion_hz"]})
        if faults.wheel_polygon:
            p = faults.wheel_polygon
            active.append({"component": "wheel_polygon", "location": p.wheel,
                           "severity_m": max(p.amplitudes),
                           "orders": [int(o) for o in p.orders],
                           "frequency_hz": int(p.orders[0]) * axle_hz})
        if faults.wheel_flat:
            active.append({"component": "wheel_polygon", "kind": "wheel_flat",
                           "location": faults.wheel_flat.wheel,
                           "severity_m": faults.wheel_flat.length, "frequency_hz": axle_hz})
        for entry in active:
            entry["order"] = entry["frequency_hz"] / axle_hz if axle_hz > 0 else None
        return {"faults": active, "frequencies": f}

    def step(self, n_samples: int) -> Block:
        """Advance by ``n_samples`` output samples and return them.

        Raises:
            SimulationError: the state went non-finite (nothing of this block is returned).
        """
        if n_samples < 1:
            raise ValueError(f"n_samples = {n_samples}: need at least 1")
        ratio = self.scenario.engine.oversampling
        n = n_samples * ratio
        t = self.time + self.h * np.arange(1, n + 1)
        speed = self._speeds(t)
        if self._needs_rebuild(speed[-1]):
            self._rebuild(float(speed[-1]))
        axle_rate = speed / self.wheel_radius  # rad/s
        axle_angle = self._angles[1] + np.cumsum(axle_rate) * self.h
        pinion_angle = axle_angle / self.axle_ratio
        cage = self._cage.advance(t, axle_rate, self.h)
        distance = self._distance + np.cumsum(speed) * self.h
        acc = np.empty((n, 2))
        ok = _advance(
            self._wr, self._wi, self._u, self._u_prev, self._kernel_arrays,
            self._tangents_packed, self.mesh_mean,
            *self._sampled_mesh, self.mesh.backlash,
            self.contacts.bearing_params, self.contacts.wheel_params,
            self.wheel_offsets(axle_angle, distance), cage, axle_angle, pinion_angle, acc,
        )
        if ok < n:
            raise SimulationError(
                f"state not finite at t = {self.time + (ok + 1) * self.h:.6f} s "
                f"(step {ok} of this block, speed {speed[min(ok, n - 1)] * 3.6:.1f} km/h; "
                f"contact inputs {np.array2string(self._u, precision=3)} N, housing "
                f"acceleration {acc[ok]} m/s²); the run is stopped and no samples of this "
                "block are written"
            )
        self.last_housing_acceleration = acc  # (n, 2) v̈, ẅ at the internal rate, m/s²
        self.time = float(t[-1])
        self._look_ahead(n)
        self._angles[:] = (pinion_angle[-1], axle_angle[-1])
        self._distance = float(distance[-1])
        channels, tacho_channel = self._sensors
        t0 = self._samples_out / self.fs_out
        # Sensor frame: x along the track = housing v, z up = housing w; the y (axle)
        # direction has no DOF in the 5-DOF model, so it records sensor noise only.
        recorded = [channels[0].process(acc[:, 0]), channels[1].process(np.zeros(n)),
                    channels[2].process(acc[:, 1])]
        pulses, turn = tacho_channel.process(self.time - (n - 1) * self.h, self.fs_in,
                                             axle_angle)
        tacho = pulse_train(pulses, t0, self.fs_out, n_samples)  # every tooth's pulse
        self._samples_out += n_samples
        axle_hz = axle_rate[ratio - 1::ratio] / (2 * math.pi)
        return Block(
            t0=t0,
            fs_hz=self.fs_out,
            accel=np.column_stack(recorded),
            tacho=tacho,
            pulse_times=pulses[turn],
            axle_speed_hz=axle_hz,
            pinion_angle=pinion_angle[ratio - 1::ratio],
            axle_angle=axle_angle[ratio - 1::ratio],
            truth=self.ground_truth(float(axle_hz.mean())),
        )

    @property
    def sensor_bearing(self) -> str:
        """The roller bearing in the housing the accelerometer is on (else the first one)."""
        supports = self.transmission.supports
        names = self.contacts.bearing_names
        near = [n for n in names if supports[n].housing == self.scenario.sensor.housing]
        return (near or names)[0]

    @property
    def bearing_geometry(self) -> BearingGeometry:
        """Geometry of the sensor's roller bearing: the one the diagnostics look at."""
        return self.geometry_of(self.sensor_bearing)

    def geometry_of(self, bearing: str) -> BearingGeometry:
        """Geometry of roller bearing ``bearing`` (a support name)."""
        return self._geometries[bearing]

    def wheel_offsets(self, wheel_angle: np.ndarray, distance: np.ndarray) -> np.ndarray:
        """(steps, wheels) geometric contact compression (track, polygon, flat), m."""
        c = self.contacts
        out = np.empty((len(wheel_angle), len(c.wheel_names)))
        wheel_model.contact_offsets(wheel_angle, distance, c.wheel_params, c.wheel_polygons,
                                    c.wheel_tracks, out)
        return out

    def _tangent_matrix(self) -> np.ndarray:
        n_b = len(self.contacts.bearing_names)
        out = np.zeros((n_b + 1 + len(self.contacts.wheel_names), 2, 2))
        for b in range(n_b):
            out[b] = self.tangents[b]
        for i, k in enumerate(self.tangents[n_b:]):
            out[n_b + i, 0, 0] = k
        return out

    def _set_propagator(self, propagator: Propagator, q: np.ndarray, qdot: np.ndarray) -> None:
        """Use ``propagator`` from the physical state (q, q̇) with the current inputs."""
        self._propagator = propagator
        kernel = _Kernel.from_propagator(propagator)
        self._kernel_arrays = tuple(getattr(kernel, f.name) for f in fields(_Kernel))
        z = propagator.modal_state(q, qdot)
        inputs = np.append(self._u, 1.0)
        w = propagator.decay * z + propagator.hold0 @ inputs + propagator.hold1[:, -1]
        self._wr = np.ascontiguousarray(w.real)
        self._wi = np.ascontiguousarray(w.imag)
        self._sampled_mesh = self.sampled_mesh_tables()

    def _modal_state(self) -> np.ndarray:
        """z_k of the current step from the kernel state w_{k-1} and u_k."""
        p = self._propagator
        return self._wr + 1j * self._wi + p.hold1 @ np.append(self._u, 1.0) - p.hold1[:, -1]

    def reconfigure(self, scenario: Scenario) -> None:
        """Apply changed faults and operating conditions from the current time on.

        The physical state carries over (a fault or a load step starts a transient, as it
        would on the machine). Engine and sensor settings cannot change while running.

        Raises:
            ConfigError: an impossible change; the running simulation is left as it was.
        """
        if scenario.engine != self.scenario.engine or scenario.sensor != self.scenario.sensor:
            raise ConfigError("engine and sensor settings cannot change while running")
        scenario.check_against(self.transmission)
        scenario = self._in_kmh(scenario)
        previous = self.scenario
        self.scenario = scenario
        try:
            self._build_contacts()
        except ConfigError:
            self.scenario = previous
            self._build_contacts()
            raise
        self._next_build, self._looked_until = None, -math.inf  # a new profile or load
        loads = self._external_loads()
        loads_r = reduce_vector(self._reduction, loads)
        speed = scenario.operation.speed_at(self.time)
        # A new propagator only for a new load or a speed as far off as a rebuild's: a
        # profile set from the speed it starts at goes on without the 0.1 s of building
        # that made the live simulator late by 3-6 blocks each time (a review).
        if not np.array_equal(loads_r, self._loads_r) or self._needs_rebuild(speed):
            q_qdot = _physical_state(self._propagator, self._modal_state())
            self._loads, self._loads_r, self._speed = loads, loads_r, speed
            n = self._n_reduced
            self._set_propagator(self._build_propagator(self._speed), q_qdot[:n], q_qdot[n:])
        else:
            self._sampled_mesh = self.sampled_mesh_tables()

    def _speeds(self, t: np.ndarray) -> np.ndarray:
        """Train speed (m/s) at the internal step times ``t`` (s) of a block: the profile
        at about 64 of them, interpolated."""
        op = self.scenario.operation
        coarse = t[::max(1, len(t) // 64)]
        return np.interp(t, coarse, np.array([op.speed_at(x) for x in coarse]))

    def _needs_rebuild(self, speed_mps: float) -> bool:
        return abs(speed_mps - self._speed) > REBUILD_SPEED_CHANGE * max(self._speed, 1.0)

    def _look_ahead(self, n: int) -> None:
        """Find the speed of the next rebuild if blocks of ``n`` internal steps go on along
        the profile (the same arithmetic as :meth:`step`), up to REBUILD_LOOKAHEAD_S ahead,
        and have the worker build its propagator."""
        if self._next_build is not None or self.time < self._looked_until:
            return
        end = self.time
        while end < self.time + REBUILD_LOOKAHEAD_S:
            t = end + self.h * np.arange(1, n + 1)
            speed = float(self._speeds(t)[-1])
            if self._needs_rebuild(speed):
                built = _PROPAGATORS.submit(self._build_propagator, speed)
                self._next_build = None if built is None else (speed, built)
                return
            end = float(t[-1])
        self._looked_until = end

    def _rebuild(self, speed_mps: float) -> None:
        """New propagator at a new speed (the worker's, when it built this one ahead); the
        physical state carries over."""
        ahead, self._next_build = self._next_build, None
        q_qdot = _physical_state(self._propagator, self._modal_state())
        self._speed = speed_mps
        n = self._n_reduced
        propagator = ahead[1].result() if ahead is not None and ahead[0] == speed_mps \
            else self._build_propagator(speed_mps)
        self._set_propagator(propagator, q_qdot[:n], q_qdot[n:])

    def truth_json(self) -> str:
        """Ground truth at the current speed as a JSON string."""
        axle_hz = self._speed / self.wheel_radius / (2 * math.pi)
        return json.dumps(self.ground_truth(axle_hz))


def _physical_state(p: Propagator, z: np.ndarray) -> np.ndarray:
    """(q, q̇) from modal coordinates, via the pseudo-inverse of the kept rows of V⁻¹."""
    return np.linalg.lstsq(p.to_modal, z, rcond=None)[0].real


def _rigid_rotation(model: RotorModel) -> np.ndarray:
    """Unit vector of the drive line's rigid rotation (θ = speed ratio on every shaft)."""
    r = np.zeros(model.n_dofs)
    for i, node in enumerate(model.nodes):
        r[i * DOFS_PER_NODE + THETA] = model.speed_ratio[node.shaft]
    return r / np.linalg.norm(r)


@dataclass(frozen=True)
class _Kernel:
    """Propagator coefficients as contiguous real arrays, inputs major (SIMD-friendly).

    The state is w_k = e^{λh}∘z_k + H0·u_k + l (so z_{k+1} = w_k + H1·u_{k+1}), which needs
    one pass over the modes per step:

        y_{k+1} = Re(C·w_k) + y_l + Y1·u_{k+1},   w_{k+1} = e^{λh}∘w_k + l + H·u_{k+1}

    with H = e^{λh}∘H1 + H0, Y1 = Re(C·H1) + D and l, y_l the static load's share.
    """

    er: np.ndarray
    ei: np.ndarray
    hr: np.ndarray
    hi: np.ndarray
    load_r: np.ndarray
    load_i: np.ndarray
    cr: np.ndarray
    ci: np.ndarray
    y1: np.ndarray
    y_load: np.ndarray

    @classmethod
    def from_propagator(cls, p: Propagator) -> "_Kernel":
        n_in = p.hold0.shape[1] - 1  # the last input column is the constant static load
        load = p.hold0[:, n_in] + p.hold1[:, n_in]
        h = (p.decay[:, None] * p.hold1[:, :n_in] + p.hold0[:, :n_in]).T
        c = np.ascontiguousarray
        return cls(
            er=c(p.decay.real), ei=c(p.decay.imag), hr=c(h.real), hi=c(h.imag),
            load_r=c(load.real), load_i=c(load.imag),
            cr=c(p.output.real), ci=c(p.output.imag),
            y1=c((p.output @ p.hold1[:, :n_in]).real + p.feedthrough[:, :n_in]),
            y_load=c(p.feedthrough[:, n_in]),
        )


@njit(cache=True, error_model="numpy")
def _contact_inputs(d: np.ndarray, tangent: np.ndarray, k_mean: float, mesh_table: np.ndarray,
                    mesh_error: np.ndarray, backlash: float, bearing_params: np.ndarray,
                    wheel_params: np.ndarray, wheel_offset: np.ndarray, cage: np.ndarray,
                    axle_angle: float, pinion_angle: float, u: np.ndarray,
                    scratch: np.ndarray) -> None:
    """Contact inputs u = K_t·d - R(d) for deflections d (bearings with their cage angles,
    mesh, wheels with their geometric compression offsets); ``scratch`` is float64[4]."""
    n_b = bearing_params.shape[0]
    bout = scratch[:2]  # forces only: the kernel needs no tangent
    wout = scratch[2:]
    for b in range(n_b):
        dx = d[2 * b]
        dy = d[2 * b + 1]
        bearing_forces(dx, dy, 0.0, 0.0, cage[b], axle_angle, bearing_params[b], bout)
        u[2 * b] = tangent[b, 0, 0] * dx + tangent[b, 0, 1] * dy + bout[0]
        u[2 * b + 1] = tangent[b, 1, 0] * dx + tangent[b, 1, 1] * dy + bout[1]
    m = 2 * n_b
    force, _ = mesh_forces(d[m], 0.0, pinion_angle, mesh_table, mesh_error, backlash,
                           0.0)  # mesh damping stays in the linear part
    u[m] = k_mean * d[m] - force
    for i in range(wheel_params.shape[0]):
        w = d[m + 1 + i]
        wheel_forces(wheel_offset[i] - w, 0.0, wheel_params[i], wout)
        u[m + 1 + i] = tangent[n_b + 1 + i, 0, 0] * w + wout[0]


# Fast math without the no-NaN/no-Inf assumptions: the kernel must see a non-finite state.
@njit(cache=True, error_model="numpy", fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def _advance(wr: np.ndarray, wi: np.ndarray, u: np.ndarray, u_prev: np.ndarray,
             k: tuple[np.ndarray, ...], tangent: np.ndarray, k_mean: float,
             mesh_table: np.ndarray, mesh_error: np.ndarray, backlash: float,
             bearing_params: np.ndarray, wheel_params: np.ndarray, wheel_offsets: np.ndarray,
             cage: np.ndarray, axle_angle: np.ndarray, pinion_angle: np.ndarray,
             acc: np.ndarray) -> int:
    """Run len(cage) internal steps in place (PEC on the contact forces, see ``_Kernel``).

    Outputs are the contact deflections (one per input) then the two sensor accelerations.
    Returns the number of steps whose results are finite.
    """
    er, ei, hr, hi, load_r, load_i, cr, ci, y1, y_load = k
    n_modes = wr.shape[0]
    n_in = u.shape[0]
    n_out = cr.shape[0]
    y = np.empty(n_out)
    d = np.empty(n_in)
    u_new = np.empty(n_in)
    scratch = np.empty(4)
    for step in range(cage.shape[0]):
        for r in range(n_out):
            s = y_load[r]
            for j in range(n_modes):
                s += cr[r, j] * wr[j] - ci[r, j] * wi[j]
            y[r] = s
        # contact deflections at the predicted inputs (linear extrapolation), then the
        # contact inputs there (a second evaluation at the corrected state, P-E-C-E, was
        # measured to change nothing: the error is the hold, not the predictor)
        for r in range(n_in):
            s = y[r]
            for i in range(n_in):
                s += y1[r, i] * (2.0 * u[i] - u_prev[i])
            d[r] = s
        _contact_inputs(d, tangent, k_mean, mesh_table, mesh_error, backlash,
                        bearing_params, wheel_params, wheel_offsets[step], cage[step],
                        axle_angle[step], pinion_angle[step], u_new, scratch)
        for r in range(n_in, n_out):
            s = y[r]
            for i in range(n_in):
                s += y1[r, i] * u_new[i]
            acc[step, r - n_in] = s
        if not (math.isfinite(acc[step, 0]) and math.isfinite(acc[step, 1])):
            return step
        for j in range(n_modes):
            a = er[j] * wr[j] - ei[j] * wi[j] + load_r[j]
            wi[j] = er[j] * wi[j] + ei[j] * wr[j] + load_i[j]
            wr[j] = a
        for i in range(n_in):
            ui = u_new[i]
            for j in range(n_modes):
                wr[j] += hr[i, j] * ui
                wi[j] += hi[i, j] * ui
        for i in range(n_in):
            u_prev[i] = u[i]
            u[i] = u_new[i]
    return cage.shape[0]


bearing_forces = bearing_model.roller_forces
wheel_forces = wheel_model.wheel_rail_force
mesh_forces = mesh_force
