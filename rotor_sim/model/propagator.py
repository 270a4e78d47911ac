"""Exact discrete-time propagation of a linear second-order system, mode by mode.

For M q̈ + D q̇ + K q = B u (D = C + Ω·G, non-symmetric with gyroscopics) the state
x = (q, q̇) obeys ẋ = A x + B̂ u. With A = V Λ V⁻¹ each modal coordinate z_j = (V⁻¹x)_j
evolves independently; for an input that varies linearly over a step h (first-order hold)
the exact update is

    z⁺ = e^{λh} z + φ₁(λh)·h·b̃·u + φ₂(λh)·h·b̃·(u⁺ − u),
    φ₁(s) = (eˢ − 1)/s,   φ₂(s) = (eˢ − 1 − s)/s²,

(the exponential integrators of Hochbruck & Ostermann, Acta Numerica 19 (2010), §2.1).
There is no stability limit and no frequency shift, however stiff a mode is. Complex
conjugate pairs are propagated once and their outputs doubled; real modes once. Modes above
``dynamic_cutoff_hz`` (far above the band of interest: contact and constraint modes) are
not propagated: their quasi-static response -c_j·b̃_j/λ_j·u joins the feedthrough (modal
truncation with static correction; Craig & Kurdila, Fundamentals of Structural Dynamics,
2nd ed., §14.3), which keeps the static deflections exact. So are modes that the inputs and
outputs hardly see: the dominance |c_rj·b̃_ji|/|Re λ_j| (the mode's resonant peak in the
transfer from input i to output r; Rommes & Martins, IEEE Trans. Power Syst. 21 (2006)) is
below ``dominance_floor`` of the most dominant mode's for every input-output pair.
"""

import math
from dataclasses import dataclass

import numpy as np

SMALL = 1e-6  # |λh| below which φ₁, φ₂ come from their Taylor series


@dataclass(frozen=True)
class Propagator:
    """Per-step coefficients of the modal recursion and the output map.

    Attributes:
        eigenvalues: λ_j of the kept modes, 1/s.
        decay: e^{λh}.
        hold0: (n_modes, n_in) coefficient of u at the start of the step (φ₁ - φ₂)·h·b̃.
        hold1: (n_modes, n_in) coefficient of u at the end of the step φ₂·h·b̃.
        output: (n_out, n_modes) complex output map (conjugate doubling included).
        feedthrough: (n_out, n_in) direct input-to-output map (accelerations).
        to_modal: (n_modes, 2n) rows of V⁻¹ for the kept modes (initial conditions).
        step: h, s.
    """

    eigenvalues: np.ndarray
    decay: np.ndarray
    hold0: np.ndarray
    hold1: np.ndarray
    output: np.ndarray
    feedthrough: np.ndarray
    to_modal: np.ndarray
    step: float

    def modal_state(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Modal coordinates of a physical state (q, q̇)."""
        return self.to_modal @ np.concatenate([q, qdot])

    def outputs(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Outputs y = Re(output·z) + feedthrough·u."""
        return (self.output @ z).real + self.feedthrough @ u


def _phi(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    small = np.abs(s) < SMALL
    safe = np.where(small, 1.0, s)
    phi1 = np.where(small, 1 + s / 2 + s**2 / 6, np.expm1(safe) / safe)
    phi2 = np.where(small, 0.5 + s / 6 + s**2 / 24, (np.expm1(safe) - safe) / safe**2)
    return phi1, phi2


def build_propagator(
    M: np.ndarray,
    D: np.ndarray,
    K: np.ndarray,
    inputs: np.ndarray,
    displacement_rows: np.ndarray,
    velocity_rows: np.ndarray,
    acceleration_rows: np.ndarray,
    step: float,
    dynamic_cutoff_hz: float = math.inf,
    dominance_floor: float = 0.0,
) -> Propagator:
    """Coefficients for ``M q̈ + D q̇ + K q = inputs·u`` sampled every ``step`` seconds.

    Args:
        M, D, K: (n, n) mass, damping (with gyroscopics) and stiffness.
        inputs: (n, n_in) force pattern of each input.
        displacement_rows, velocity_rows, acceleration_rows: (k, n) output selectors;
            outputs are stacked in this order.
        step: h, s.
        dynamic_cutoff_hz: modes with |λ| above 2π times this are treated quasi-statically.
        dominance_floor: so are modes less dominant than this fraction (see above).
    """
    n = M.shape[0]
    # numpy.linalg, not scipy.linalg: scipy's LAPACK wrappers hold the GIL, so a propagator
    # built ahead on a worker thread (Simulation.step) stalled the engine's thread the
    # whole time (7 -> 510 ms a block beside scipy's eig, 6.4 ms beside numpy's); its eig
    # is bit-identical here, its inv and solve agree to 4e-12.
    minv_k = np.linalg.solve(M, K)
    minv_d = np.linalg.solve(M, D)
    minv_b = np.linalg.solve(M, inputs)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_d]])
    eigenvalues, V = np.linalg.eig(A)
    is_real = np.abs(eigenvalues.imag) <= 1e-9 * np.maximum(np.abs(eigenvalues), 1.0)
    half = is_real | (eigenvalues.imag > 0)
    weight_all = np.where(is_real, 1.0, 2.0)
    v_inv_all = np.linalg.inv(V)
    b_all = v_inv_all[:, n:] @ minv_b
    C_out = np.block([
        [displacement_rows, np.zeros_like(displacement_rows)],
        [np.zeros_like(velocity_rows), velocity_rows],
        [-acceleration_rows @ minv_k, -acceleration_rows @ minv_d],
    ])
    C_all = C_out @ V
    dynamic = np.abs(eigenvalues) <= 2 * math.pi * dynamic_cutoff_hz
    dominance = (np.abs(C_all[:, :, None] * b_all[None, :, :])
                 / np.maximum(np.abs(eigenvalues.real), 1e-300)[None, :, None])
    best = dominance[:, half & dynamic].max(axis=1, initial=0.0)
    dominant = np.any(dominance >= dominance_floor * best[:, None, :], axis=(0, 2))
    # A rigid-body mode (λ = 0) has no quasi-static response to fold away: always propagate.
    rigid = np.abs(eigenvalues) < SMALL / step
    keep = half & ((dynamic & dominant) | rigid)
    static = half & ~keep
    weight = weight_all[keep]
    v_inv = v_inv_all[keep]
    lam = eigenvalues[keep]
    b_modal = b_all[keep]
    phi1, phi2 = _phi(lam * step)
    D_out = np.vstack([
        np.zeros((len(displacement_rows) + len(velocity_rows), inputs.shape[1])),
        acceleration_rows @ minv_b,
    ])
    quasi_static = C_all[:, static] * weight_all[static][None, :]
    D_out = D_out - (quasi_static @ (b_all[static] / eigenvalues[static][:, None])).real
    return Propagator(
        eigenvalues=lam,
        decay=np.exp(lam * step),
        hold0=((phi1 - phi2) * step)[:, None] * b_modal,
        hold1=(phi2 * step)[:, None] * b_modal,
        output=C_all[:, keep] * weight[None, :],
        feedthrough=D_out,
        to_modal=v_inv,
        step=step,
    )
