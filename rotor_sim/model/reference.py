"""A dense, full-order reference integrator for checking the real-time engine.

Same model and the same contact laws as ``simulation`` (with the mesh stiffness tables
band-limited as the engine samples them, ``Simulation.sampled_mesh_tables``), but none of
its numerical shortcuts: no Craig-Bampton reduction, no modal truncation, no exponential
propagators. The full equations M q̈ + D q̇ + K_lin q = f + P·u(q) are stepped by
Newmark's average-acceleration rule (trapezoidal, unconditionally stable, period error
(ωh)²/12; Newmark 1959) at a step several times finer than the engine's, with the contact
inputs u iterated to convergence within each step (implicit). It is slow and meant for
short spans.
"""

import math

import numpy as np
from numba import njit

from rotor_sim.model.simulation import Simulation, _contact_inputs


def reference_housing_acceleration(
    sim: Simulation, duration: float, refinement: int = 4
) -> tuple[np.ndarray, float]:
    """Housing (v, w) acceleration of the sensor housing at constant speed, m/s².

    Args:
        sim: a freshly built simulation (its model, contacts and scenario are used; its
            state is not advanced).
        duration: simulated time, s.
        refinement: reference steps per engine step.

    Returns:
        (samples x 2 array at the reference rate, that rate in Hz).
    """
    h = sim.h / refinement
    n_steps = round(duration / h)
    speed = sim.scenario.operation.speed_at(0.0)
    reference_speed = speed / (sim.wheel_radius * sim.axle_ratio)
    model = sim.model
    K = sim._K_structure + sim._linear_contact_matrix(sim.tangents)
    D = model.damping(reference_speed) + reference_speed * model.G
    M = model.M
    beta, gamma = 0.25, 0.5
    effective = M / (beta * h * h) + gamma / (beta * h) * D + K
    inverse = np.linalg.inv(effective)
    t = h * np.arange(1, n_steps + 1)
    axle_rate = speed / sim.wheel_radius
    axle_angle = axle_rate * t
    pinion_angle = axle_angle / sim.axle_ratio
    cage = sim._cage.advance(t, np.full(n_steps, axle_rate), h)
    distance = speed * t
    c = sim.contacts
    acc = np.empty((n_steps, 2))
    sensor = np.array(model.housing_dofs[sim.scenario.sensor.housing])
    q0 = sim.q0.copy()
    _newmark(M, D, K, inverse, sim._P, sim._loads, q0, h, beta, gamma,
             sim._tangents_packed, sim.mesh_mean, *sim.sampled_mesh_tables(),
             sim.mesh.backlash, c.bearing_params, c.wheel_params,
             sim.wheel_offsets(np.zeros(1), np.zeros(1))[0],
             sim.wheel_offsets(axle_angle, distance), cage, axle_angle, pinion_angle,
             sensor, acc)
    return acc, 1.0 / h


@njit(cache=True)
def _newmark(M: np.ndarray, D: np.ndarray, K: np.ndarray, inverse: np.ndarray, P: np.ndarray,
             loads: np.ndarray, q: np.ndarray, h: float, beta: float, gamma: float,
             tangent: np.ndarray, k_mean: float, mesh_table: np.ndarray,
             mesh_error: np.ndarray, backlash: float, bearing_params: np.ndarray,
             wheel_params: np.ndarray, offset0: np.ndarray, offsets: np.ndarray,
             cage: np.ndarray, axle_angle: np.ndarray, pinion_angle: np.ndarray,
             sensor: np.ndarray, acc: np.ndarray) -> None:
    n = q.shape[0]
    v = np.zeros(n)
    u = np.empty(P.shape[1])
    scratch = np.empty(4)
    _contact_inputs(P.T @ q, tangent, k_mean, mesh_table, mesh_error, backlash,
                    bearing_params, wheel_params, offset0, np.zeros(bearing_params.shape[0]), 0.0,
                    0.0, u, scratch)
    a = np.linalg.solve(M, loads + P @ u - K @ q - D @ v)
    for k in range(cage.shape[0]):
        rhs_base = loads + M @ (q / (beta * h * h) + v / (beta * h) + (0.5 / beta - 1) * a) \
            + D @ (gamma / (beta * h) * q + (gamma / beta - 1) * v
                   + h * (gamma / (2 * beta) - 1) * a)
        q_new = q.copy()
        for _ in range(20):
            _contact_inputs(P.T @ q_new, tangent, k_mean, mesh_table, mesh_error, backlash,
                            bearing_params, wheel_params, offsets[k], cage[k], axle_angle[k],
                            pinion_angle[k], u, scratch)
            candidate = inverse @ (rhs_base + P @ u)
            change = np.max(np.abs(candidate - q_new))
            q_new = candidate
            if change < 1e-15:
                break
        a_new = (q_new - q) / (beta * h * h) - v / (beta * h) - (0.5 / beta - 1) * a
        v = v + h * ((1 - gamma) * a + gamma * a_new)
        q = q_new
        a = a_new
        acc[k, 0] = a[sensor[0]]
        acc[k, 1] = a[sensor[1]]
        if not (math.isfinite(acc[k, 0]) and math.isfinite(acc[k, 1])):
            return
