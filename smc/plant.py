r"""The simulated wheelchair: two PI-controlled DC drives, the chair's inertia, encoders.

Low level (paper §3): each wheel has a digital PI speed loop with cycle time Tc = 5 ms
driving a DC motor through a PWM power stage (voltage clipped to ±24 V, the two 12 V
batteries in series). The wheel speed the PI sees is measured from the encoder counts
over the last Tc. The plant is simulated at Tc for a batch of B chairs at once.

Drive model
-----------
Per wheel w ∈ {R, L}, with motor current i_w (A), wheel speed ω_w (rad/s), wheel angle
φ_w (rad), PWM voltage V_w and gear ratio N:

    La di_w/dt = V_w − Ra i_w − Ke N ω_w
    M [ω̇_R, ω̇_L]ᵀ = N Kt [i_R, i_L]ᵀ − b [ω_R, ω_L]ᵀ + [τ_R, τ_L]ᵀ
    φ̇_w = ω_w

The chair's mass m and yaw inertia J couple the wheels through the reflected inertia
matrix (kinetic energy ½mv² + ½Jω² + ½J_w(ω_R² + ω_L²) with v = R(ω_R + ω_L)/2,
ω = R(ω_R − ω_L)/L):

    M = J_w I + (m R²/4) [[1, 1], [1, 1]] + (J R²/L²) [[1, −1], [−1, 1]],
    J_w = N² J_m + J_wheel.

τ_w = −τ_rr tanh(ω_w/ε) is rolling resistance (c_rr m g R/2 per wheel), evaluated at
the start of each step. The linear part is discretised exactly for a zero-order-held
input (PWM average voltage and τ held over Tc) with ``scipy.signal.cont2discrete``, so
the only approximation is τ being held over 5 ms.

The chair's true motion follows the wheel angles: over each Tc step the ground travel of
wheel w is R_w·Δφ_w·(1 + ε_w) with the true radius R_w = R(1 + δ_w) and a random slip
ε_w ~ N(0, σ_slip²), and the pose moves along the arc of constant curvature with
ds = (d_R + d_L)/2, dθ = (d_R − d_L)/L_true (exact for constant wheel speeds over the
step; the wheel-angle increments themselves are exact). The reported body velocity and
longitudinal acceleration are the wheel-kinematic ones (without the slip noise).

Parameter values are for a typical 24 V wheelchair drive (≈ 250 W motor, 32:1 gearbox,
500-line quadrature encoder on the motor shaft) and a 120 kg chair with occupant; they
are not RobChair's measured values (the paper gives none besides L, R, 24 V, 7 km/h).
With them the no-load top speed at 24 V is ≈ 2.3 m/s (> 7 km/h), the electrical time
constant La/Ra = 2 ms and the mechanical one τm ≈ 0.16 s (straight-line motion). The PI
has Kp = 7.3 V·s/rad (≈ 25 rad/s loop crossover) and Ti = Kp/Ki = 81 ms ≈ τm/2: faster
rejection of the rolling resistance than cancelling the mechanical pole (Ti = τm, whose
disturbance response keeps the slow τm), at the price of ≈ 9 % overshoot to a set-point
step (tested).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import cont2discrete

from comfort_planner.io.inputs import finite_number
from comfort_planner.limits import ROBCHAIR, Wheelchair
from smc.odometry import arc_step
from smc.variation import TrialVariation, castor_forces

__all__ = [
    "RadiusStep",
    "MotorParameters",
    "BodyParameters",
    "WheelPI",
    "EncoderParameters",
    "OdometryErrors",
    "PlantParameters",
    "WheelchairPlant",
    "BlockRecord",
]

GRAVITY = 9.81


@dataclass(frozen=True)
class MotorParameters:
    """One DC drive (motor + gearbox); SI units.

    Parameters
    ----------
    supply_voltage : float
        PWM saturation ±V, V (two 12 V batteries in series).
    resistance : float
        Armature resistance Ra, Ω.
    inductance : float
        Armature inductance La, H.
    torque_constant : float
        Kt = Ke, N·m/A = V·s/rad (motor side).
    gear_ratio : float
        N, motor speed / wheel speed.
    rotor_inertia : float
        J_m, motor-side inertia of rotor and gearbox input, kg·m².
    wheel_inertia : float
        Inertia of the drive wheel and gearbox output, kg·m² (wheel side).
    viscous_friction : float
        b, wheel-side viscous friction, N·m·s/rad.
    current_limit : float
        Motor current limit of the power stage, A (default 60 A, the class of a 24 V
        wheelchair controller such as PG Drives' VR2/R-net at 50–80 A; the stall current
        at 24 V is 96 A). The stage clamps the PWM voltage to back-EMF ± Ra·I_max each
        Tc cycle (with La/Ra = 2 ms < Tc the current then stays within ≈ I_max); the
        PI's anti-windup sees the clamped voltage. ``math.inf`` disables it.
    """

    supply_voltage: float = 24.0
    resistance: float = 0.25
    inductance: float = 0.5e-3
    torque_constant: float = 0.056
    gear_ratio: float = 32.0
    rotor_inertia: float = 2.0e-4
    wheel_inertia: float = 0.05
    viscous_friction: float = 0.1
    current_limit: float = 60.0

    def __post_init__(self) -> None:
        if not self.current_limit > 0.0:
            raise ValueError(f"current_limit must be positive, got {self.current_limit!r}")


@dataclass(frozen=True)
class BodyParameters:
    """Rigid body of chair plus occupant.

    Parameters
    ----------
    mass : float
        m, kg.
    yaw_inertia : float
        J about the vertical axis through the axle centre, kg·m².
    rolling_resistance : float
        Rolling-resistance coefficient c_rr (dimensionless).
    friction_speed : float
        ε of the tanh regularisation of rolling resistance, rad/s (wheel speed).
    traction_accel : float
        Traction limit: the largest ground acceleration of each wheel, m/s² (default
        5.9 = 0.6 g, a rubber tyre on a dry indoor floor). When the drive turns a wheel
        faster than that, the tyre slips: the wheel (and its encoder) turns, the ground
        speed follows at the limit. The wheel's dynamics are not changed by the slip (a
        slipping wheel would spin up as its load drops; not modelled). ``math.inf``
        disables it.
    rolling_resistance_std : float
        Floor roughness: relative random variation of each wheel's rolling-resistance
        torque per Tc step, τ_w = −τ_rr (tanh(ω_w/ε) + n), n ~ N(0, σ²) from the
        simulation's seeded generator (default 0: a uniform floor). Unlike slip, it moves
        the wheels themselves, so the encoders — and the controller — see it and trials
        with different random draws differ in what the controller measures.
        :meth:`PlantParameters.realistic` uses 0.5.
    """

    mass: float = 120.0
    yaw_inertia: float = 8.0
    rolling_resistance: float = 0.015
    friction_speed: float = 0.05
    rolling_resistance_std: float = 0.0
    traction_accel: float = 0.6 * GRAVITY

    def __post_init__(self) -> None:
        if not self.traction_accel > 0.0:
            raise ValueError(f"traction_accel must be positive, got {self.traction_accel!r}")
        if not (np.isfinite(self.rolling_resistance_std) and self.rolling_resistance_std >= 0):
            raise ValueError(
                f"rolling_resistance_std must be >= 0, got {self.rolling_resistance_std!r}"
            )


@dataclass(frozen=True)
class WheelPI:
    """Digital PI wheel-speed loop, V = Kp e + I, with back-calculation anti-windup
    İ = Ki e + Kaw (V_sat − V).

    Parameters
    ----------
    kp : float
        Proportional gain, V·s/rad.
    ki : float
        Integral gain, V/rad.
    kaw : float
        Back-calculation gain, 1/s.
    """

    kp: float = 7.3
    ki: float = 90.0
    kaw: float = 12.0


@dataclass(frozen=True)
class EncoderParameters:
    """Incremental wheel encoders.

    Parameters
    ----------
    counts_per_wheel_rev : int
        Counts per wheel revolution (500 lines × 4 quadrature × 32 gear = 64000).
    """

    counts_per_wheel_rev: int = 64000


@dataclass(frozen=True)
class RadiusStep:
    """From ``t_s`` on the true radii are further multiplied by (1 + right), (1 + left):
    a tyre losing pressure, a load shifted onto one wheel.

    Parameters
    ----------
    t_s : float
        When, s from the start (≥ 0).
    right, left : float
        Relative radius changes, in [−0.5, 0.5].
    """

    t_s: float
    right: float = 0.0
    left: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", finite_number("t_s", self.t_s, low=0.0))
        for n in ("right", "left"):
            object.__setattr__(self, n, finite_number(n, getattr(self, n), low=-0.5, high=0.5))


@dataclass(frozen=True)
class OdometryErrors:
    """Differences between the real chair and the nominal model odometry uses.

    All default to 0 (an ideal chair): odometry then errs only by encoder quantisation
    (:class:`EncoderParameters`, 64000 counts per wheel revolution ≈ 17 µm of travel)
    and the constant-speed assumption over Ts. :meth:`typical` gives plausible values
    for a powered wheelchair; it is what :class:`smc.track.TrackOptions` and the CLIs
    use by default.

    Parameters
    ----------
    wheel_radius_right, wheel_radius_left : float
        Relative error of the true wheel radius: R_true = R (1 + δ). Constant over a
        run (tyre pressure, load, wear).
    track_width : float
        Relative error of the true track: L_true = L (1 + δ) (effective contact line of
        wide tyres).
    slip_std : float
        Standard deviation of the relative random slip of each wheel per Tc step: the
        ground travel of a wheel over one step is R_true·Δφ·(1 + ε), ε ~ N(0, σ²),
        independent per wheel and step, drawn from the simulation's seeded generator.

    slip_burst_rate : float
        Slip bursts per second per wheel (Poisson, decided once per controller period;
        default 0): during a burst the wheel turns (the encoder counts) but its ground
        travel is reduced by ``slip_burst`` — a wet tile, a threshold, loose gravel.
    slip_burst : float
        Relative loss of ground travel during a burst (0.05 = 5 %).
    slip_burst_duration : float
        Length of a burst, s.
    radius_steps : tuple of RadiusStep
        Radius changes during the run (a fault, :mod:`smc.faults`), in time order:
        from each step's ``t_s`` on the true radii are further multiplied by
        (1 + right), (1 + left).

    Raises
    ------
    ValueError
        If a value is not finite, a relative error is not above −1 or ``slip_std``
        is negative.
    """

    wheel_radius_right: float = 0.0
    wheel_radius_left: float = 0.0
    track_width: float = 0.0
    slip_std: float = 0.0
    slip_burst_rate: float = 0.0
    slip_burst: float = 0.05
    slip_burst_duration: float = 0.5
    radius_steps: tuple[RadiusStep, ...] = ()

    def __post_init__(self) -> None:
        rel = (self.wheel_radius_right, self.wheel_radius_left, self.track_width)
        if not all(np.isfinite(v) and v > -1.0 for v in rel):
            raise ValueError(f"relative geometry errors must be finite and > -1, got {rel}")
        if not (np.isfinite(self.slip_std) and self.slip_std >= 0.0):
            raise ValueError(f"slip_std must be finite and >= 0, got {self.slip_std!r}")
        if not (np.isfinite(self.slip_burst_rate) and self.slip_burst_rate >= 0.0):
            raise ValueError(f"slip_burst_rate must be >= 0, got {self.slip_burst_rate!r}")
        if not (np.isfinite(self.slip_burst) and 0.0 <= self.slip_burst < 1.0):
            raise ValueError(f"slip_burst must be in [0, 1), got {self.slip_burst!r}")
        if not (np.isfinite(self.slip_burst_duration) and self.slip_burst_duration > 0.0):
            raise ValueError(f"slip_burst_duration must be > 0, got {self.slip_burst_duration!r}")

    @classmethod
    def typical(cls) -> OdometryErrors:
        """Plausible errors of an uncalibrated powered wheelchair.

        Right wheel radius +0.3 %, left +0.1 % (tyre pressure, load, wear: the mean
        +0.2 % makes odometry under-count the distance by 2 mm per metre, the 0.2 %
        difference turns the estimated heading by 0.002/L ≈ 3.3 mrad per metre driven),
        track width +1 % (effective contact line of wide tyres: 1 % of every turn,
        ≈ 0.9° per 90° turn) and a random slip of σ = 2 % per 5 ms wheel step
        (≈ 0.14 % of the travel over one second). Dead reckoning on the 53 m A–L route
        then ends ≈ 2 m from the true position, a few per cent of the distance — the
        order of uncalibrated odometry of differential-drive vehicles (UMBmark-type
        systematic errors of 0.1–0.5 % in wheel diameter and 1–4 % in track).
        """
        return cls(
            wheel_radius_right=0.003, wheel_radius_left=0.001, track_width=0.01, slip_std=0.02
        )


@dataclass(frozen=True)
class PlantParameters:
    """Everything the simulated wheelchair is made of.

    Parameters
    ----------
    wheelchair : Wheelchair
        Nominal geometry (L, R, top speed): used by eq. 14, the wheel-speed limit and
        odometry.
    motor, body, pi, encoder, errors
        See the respective classes.
    tc : float
        Low-level cycle time Tc, s.
    variation : smc.variation.TrialVariation or None
        What differs from one trial to the next (start placement, tyres, command
        jitter, castors), drawn per chair of the batch; None (default): nothing.
    """

    wheelchair: Wheelchair = ROBCHAIR
    motor: MotorParameters = field(default_factory=MotorParameters)
    body: BodyParameters = field(default_factory=BodyParameters)
    pi: WheelPI = field(default_factory=WheelPI)
    encoder: EncoderParameters = field(default_factory=EncoderParameters)
    errors: OdometryErrors = field(default_factory=OdometryErrors)
    tc: float = 0.005
    variation: TrialVariation | None = None

    def __post_init__(self) -> None:
        if not self.tc > 0.0:
            raise ValueError(f"tc must be positive, got {self.tc!r}")
        if self.encoder.counts_per_wheel_rev < 1:
            raise ValueError("counts_per_wheel_rev must be at least 1")

    @classmethod
    def realistic(cls, errors: OdometryErrors | None = None) -> PlantParameters:
        """The chair ``track`` simulates by default: :meth:`OdometryErrors.typical`
        geometry errors and slip (or ``errors``) and a rough floor
        (``rolling_resistance_std`` = 0.5).

        Parameters
        ----------
        errors : OdometryErrors, optional
            The chair's geometry errors and slip; default :meth:`OdometryErrors.typical`.
        """
        return cls(
            errors=OdometryErrors.typical() if errors is None else errors,
            body=BodyParameters(rolling_resistance_std=0.5),
        )

    @property
    def true_geometry(self) -> tuple[float, float, float]:
        """True ``(R_right, R_left, L)``, m."""
        R, L, e = self.wheelchair.wheel_radius_m, self.wheelchair.track_m, self.errors
        return (
            R * (1 + e.wheel_radius_right),
            R * (1 + e.wheel_radius_left),
            L * (1 + e.track_width),
        )

    def mass_matrix(self) -> np.ndarray:
        """Reflected inertia matrix M (2×2), kg·m², on the wheel speeds (ω_R, ω_L)."""
        R, L = self.wheelchair.wheel_radius_m, self.wheelchair.track_m
        mo, bo = self.motor, self.body
        jw = mo.gear_ratio**2 * mo.rotor_inertia + mo.wheel_inertia
        one = np.ones((2, 2))
        diff = np.array([[1.0, -1.0], [-1.0, 1.0]])
        return jw * np.eye(2) + bo.mass * R**2 / 4.0 * one + bo.yaw_inertia * R**2 / L**2 * diff

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous ``(A, B)`` of state ``[i_R, i_L, ω_R, ω_L, φ_R, φ_L]`` and input
        ``[V_R, V_L, τ_R, τ_L]``."""
        mo = self.motor
        n, kt = mo.gear_ratio, mo.torque_constant
        minv = np.linalg.inv(self.mass_matrix())
        a = np.zeros((6, 6))
        b = np.zeros((6, 4))
        eye = np.eye(2)
        a[0:2, 0:2] = -mo.resistance / mo.inductance * eye
        a[0:2, 2:4] = -kt * n / mo.inductance * eye
        a[2:4, 0:2] = minv * (n * kt)
        a[2:4, 2:4] = -minv * mo.viscous_friction
        a[4:6, 2:4] = eye
        b[0:2, 0:2] = eye / mo.inductance
        b[2:4, 2:4] = minv
        return a, b


@dataclass(frozen=True)
class BlockRecord:
    """What the plant did over one controller period, at every Tc step end.

    Arrays have shape ``(steps, B)``: body speed v (m/s), yaw rate ω (rad/s),
    longitudinal acceleration dv/dt (m/s²), wheel speeds (rad/s), PWM voltages (V),
    motor currents (A) and whether the current or traction limit clamped the drive.

    Attributes
    ----------
    v, omega : numpy.ndarray
        Body speed (m/s) and yaw rate (rad/s), (steps, B).
    a_long : numpy.ndarray
        Longitudinal acceleration dv/dt, m/s², (steps, B).
    wheel_right, wheel_left : numpy.ndarray
        Wheel speeds, rad/s, (steps, B).
    volt_right, volt_left : numpy.ndarray
        PWM voltages, V, (steps, B).
    current_right, current_left : numpy.ndarray or None
        Motor currents, A, (steps, B).
    current_limited, traction_limited : numpy.ndarray or None
        True where the current limit clamped the voltage, or the traction limit the
        ground acceleration, on either wheel, (steps, B).
    """

    v: np.ndarray
    omega: np.ndarray
    a_long: np.ndarray
    wheel_right: np.ndarray
    wheel_left: np.ndarray
    volt_right: np.ndarray
    volt_left: np.ndarray
    current_right: np.ndarray | None = None
    current_left: np.ndarray | None = None
    current_limited: np.ndarray | None = None
    traction_limited: np.ndarray | None = None


# Columns of the per-cycle state row S (one row per chair). The physical state is
# scaled so that each cycle needs as few numpy calls as possible: wheel speeds in units
# of the friction speed ε (so tanh needs no scaling), wheel angles in encoder counts
# plus a per-wheel phase offset (so the encoder reading is floor()), the PI error in
# counts per cycle, and the PI integrator inside the linear update.
_I, _W, _PHI, _INT, _V, _TANH, _ERR = (slice(2 * k, 2 * k + 2) for k in range(7))
_NCOL = 14


class WheelchairPlant:
    """A batch of B simulated wheelchairs stepped at Tc.

    Parameters
    ----------
    params : PlantParameters
        The chair.
    batch : int
        Number B of chairs simulated together.
    rng : numpy.random.Generator
        Source of encoder phase offsets and wheel slip.
    """

    def __init__(self, params: PlantParameters, batch: int, rng: np.random.Generator) -> None:
        self.params = params
        self.batch = int(batch)
        self._rng = rng
        mo, bo, pi, tc = params.motor, params.body, params.pi, params.tc
        a, b = params.state_space()
        ad, bd, *_ = cont2discrete((a, b, np.eye(6), np.zeros((6, 4))), tc, method="zoh")
        cpr = params.encoder.counts_per_wheel_rev
        self._counts_per_rad = cpr / (2.0 * np.pi)
        self._rad_per_count = 2.0 * np.pi / cpr
        self._eps = bo.friction_speed
        self._tau_rr = bo.rolling_resistance * bo.mass * GRAVITY * params.wheelchair.wheel_radius_m
        self._tau_rr /= 2.0
        # physical x = [i, ω, φ] -> scaled [i, ω/ε, φ·c (+ offset)]
        scale = np.array([1.0, 1.0, 1 / self._eps, 1 / self._eps] + [self._counts_per_rad] * 2)
        ad_s = scale[:, None] * ad / scale[None, :]
        bd_s = scale[:, None] * bd
        bd_s[:, 2:4] *= -self._tau_rr  # input column holds tanh(ω/ε); τ = −τ_rr tanh
        # PI in counts: e = (ω_ref − ω_meas)·Tc·c, V_free = Kp' e + I with Kp' = Kp/(Tc c)
        self._kp = pi.kp / (tc * self._counts_per_rad)
        ki = pi.ki * tc / (tc * self._counts_per_rad)
        kaw = pi.kaw * tc
        m = np.zeros((_NCOL, _NCOL))  # column form: S_next = m @ S
        rows = np.r_[0:6]
        cols_x, cols_u = np.r_[0:6], np.r_[_V, _TANH]
        m[np.ix_(rows, cols_x)] = ad_s
        m[np.ix_(rows, cols_u)] = bd_s
        # back-calculation anti-windup, linear in [I, V_sat, e]:
        # I+ = I + Ki e + Kaw (V_sat − (Kp e + I)) = (1 − Kaw) I + (Ki − Kaw Kp) e + Kaw V_sat
        eye = np.eye(2)
        m[_INT, _INT] = (1.0 - kaw) * eye
        m[_INT, _ERR] = (ki - kaw * self._kp) * eye
        m[_INT, _V] = kaw * eye
        self._G = np.ascontiguousarray(m.T)
        # wheel accelerations ω̇ = M⁻¹ (N Kt i − b ω + τ) from a scaled row
        acc = np.zeros((_NCOL, 2))
        acc[_I] = a[2:4, 0:2].T
        acc[_W] = a[2:4, 2:4].T * self._eps
        acc[_TANH] = b[2:4, 2:4].T * -self._tau_rr
        self._acc = acc
        self._vmax = mo.supply_voltage
        # current limit: |V − Ke N ω| ≤ Ra I_max, ω = ε·(scaled speed)
        self._emf = mo.torque_constant * mo.gear_ratio * self._eps
        self._ri = mo.resistance * mo.current_limit
        self._rR, self._rL, self._L = params.true_geometry
        var = params.variation
        self._var = var if var is not None and var.active else None
        self._vrng = rng.spawn(1)[0] if self._var is not None else None
        self.reset(np.zeros((self.batch, 3)))

    # ------------------------------------------------------------------ state
    def reset(self, pose0: np.ndarray) -> None:
        """Put the chairs at rest at ``pose0`` (B, 3), PI integrators empty.

        Parameters
        ----------
        pose0 : numpy.ndarray
            Initial poses (B, 3): x, y (m), θ (rad).
        """
        pose0 = np.asarray(pose0, dtype=float)
        if pose0.shape != (self.batch, 3):
            raise ValueError(f"pose0 must have shape ({self.batch}, 3), got {pose0.shape}")
        self._S = np.zeros((self.batch, _NCOL))
        # a random encoder phase per wheel: where within a count each wheel starts
        self._S[:, _PHI] = self._rng.random((self.batch, 2))
        self._S[:, _TANH] = 0.0
        self._cnt = np.floor(self._S[:, _PHI])
        self._pi_prev = self._cnt.copy()
        self._pose = pose0.copy()
        self._burst = np.zeros((self.batch, 2))  # remaining slip-burst time per wheel, s
        self._vg = np.zeros((self.batch, 2))  # ground speed of each wheel, m/s
        self._trac_slip = np.zeros((self.batch, 2), dtype=bool)
        self._time = 0.0  # since reset, s (for the radius steps)
        self._rR, self._rL, self._L = self.params.true_geometry
        self._trial_scale = np.ones((self.batch, 2))
        self._psi = None
        self._ref_prev = np.zeros((self.batch, 2))
        var = self._var
        if var is not None:
            r = self._vrng
            b = self.batch
            if var.start_position_std or var.start_heading_std:
                # the chair is not exactly on the start mark (the estimator does not know)
                d = r.standard_normal((b, 3)) * np.array(
                    [var.start_position_std, var.start_position_std, var.start_heading_std]
                )
                c, s_ = np.cos(self._pose[:, 2]), np.sin(self._pose[:, 2])
                self._pose[:, 0] += c * d[:, 0] - s_ * d[:, 1]
                self._pose[:, 1] += s_ * d[:, 0] + c * d[:, 1]
                self._pose[:, 2] += d[:, 2]
            if var.radius_std:
                self._trial_scale = 1.0 + var.radius_std * r.standard_normal((b, 2))
            if var.castor is not None:
                self._psi = r.uniform(-np.pi, np.pi, (b, 2))
        self._rR = self._rR * self._trial_scale[:, 0]
        self._rL = self._rL * self._trial_scale[:, 1]

    def _apply_radius_steps(self) -> None:
        R = self.params.wheelchair.wheel_radius_m
        e = self.params.errors
        fr, fl = 1.0 + e.wheel_radius_right, 1.0 + e.wheel_radius_left
        for st in e.radius_steps:
            if self._time >= st.t_s - 1e-12:
                fr, fl = fr * (1.0 + st.right), fl * (1.0 + st.left)
        self._rR, self._rL = R * fr * self._trial_scale[:, 0], R * fl * self._trial_scale[:, 1]

    @property
    def pose(self) -> np.ndarray:
        """True poses (B, 3), m, m, rad (a copy)."""
        return self._pose.copy()

    @property
    def counts(self) -> np.ndarray:
        """Encoder counts (B, 2) for (right, left), as floats holding integers."""
        return self._cnt.copy()

    @property
    def rad_per_count(self) -> float:
        """Wheel angle of one encoder count, rad."""
        return self._rad_per_count

    def wheel_speeds(self) -> np.ndarray:
        """True wheel speeds (B, 2) for (right, left) now, rad/s."""
        return self._S[:, _W] * self._eps

    def body_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """True ``(v, ω)`` now, m/s and rad/s, each (B,)."""
        w = self.wheel_speeds()
        wr, wl = w[:, 0], w[:, 1]
        return 0.5 * (self._rR * wr + self._rL * wl), (self._rR * wr - self._rL * wl) / self._L

    # ------------------------------------------------------------------ stepping
    def _buffers(self, steps: int):
        cached = getattr(self, "_buf", None)
        if cached is not None and cached[0].shape[0] == steps + 1:
            return cached
        full = np.zeros((steps + 1, self.batch, _NCOL))
        views = [
            (
                full[j],
                full[j][:, _PHI],
                full[j][:, _ERR],
                full[j][:, _INT],
                full[j][:, _V],
                full[j][:, _W],
                full[j][:, _TANH],
                full[j + 1],
            )
            for j in range(steps)
        ]
        self._buf = (full, views)
        self._cnt_buf = np.empty((self.batch, 2))
        self._uf_buf = np.empty((self.batch, 2))
        return self._buf

    def advance(self, wheel_ref: np.ndarray, steps: int) -> BlockRecord:
        """Run ``steps`` Tc cycles of both PI loops with wheel-speed set-points
        ``wheel_ref``, rad/s — (B, 2) held constant, or (steps, B, 2) with one set-point
        per cycle (a drive that runs the reference table at its own rate,
        :class:`smc.simulation.CommandShaping`) —; move the true pose.

        Each cycle: read the encoders, PI on the speed measured from the count
        increment over the last cycle, clip the PWM voltage to ±V, evaluate rolling
        resistance, then advance the exact ZOH discretisation of the drives.

        Parameters
        ----------
        wheel_ref : numpy.ndarray
            Wheel-speed set-points, rad/s: (B, 2) for the whole block, or (steps, B, 2)
            for cycle ``j`` in row ``j``.
        steps : int
            Number of Tc cycles.

        Returns
        -------
        BlockRecord
            The body and drive signals at the end of each cycle.

        Raises
        ------
        ValueError
            If a per-cycle ``wheel_ref`` does not have ``steps`` rows.
        """
        p = self.params
        if p.errors.radius_steps:
            self._apply_radius_steps()
        self._time += steps * p.tc
        kp, vmax, G = self._kp, self._vmax, self._G
        wheel_ref = np.asarray(wheel_ref, dtype=float)
        ref_counts = wheel_ref * (p.tc * self._counts_per_rad)
        per_cycle = ref_counts.ndim == 3  # (steps, B, 2): one set-point per Tc cycle
        if per_cycle and ref_counts.shape[0] != steps:
            raise ValueError(f"wheel_ref has {ref_counts.shape[0]} cycles, expected {steps}")
        var = self._var
        if var is not None and var.command_jitter > 0.0:
            # the set-points arrive late by a uniform delay (quantised to Tc): until then
            # the loops follow the previous ones (a per-cycle feed's rows keep their
            # cycles: the late block starts at its row ``delay``)
            k = int(round(var.command_jitter / p.tc))
            delay = self._vrng.integers(0, k + 1, self.batch)
            prev_c = self._ref_prev * (p.tc * self._counts_per_rad)
            cyc = np.arange(steps)[:, None, None]
            new = ref_counts if per_cycle else ref_counts[None]
            ref_counts = np.where(cyc < delay[None, :, None], prev_c[None], new)
            per_cycle = True
        # the last set-point sent (the held one, or a per-cycle block's last row)
        self._ref_prev = (wheel_ref[-1] if wheel_ref.ndim == 3 else wheel_ref).copy()
        extra = None
        if var is not None and var.castor is not None:
            v0, w0 = self.body_velocity()
            self._psi, q = castor_forces(
                var.castor, self._psi, v0, w0, steps * p.tc, p.body.mass,
                p.wheelchair.wheel_radius_m, p.wheelchair.track_m,
            )  # fmt: skip
            extra = -q / self._tau_rr  # in the units of the friction input (τ = −τ_rr (tanh + n))
        full, views = self._buffers(steps)
        full[0] = self._S
        cnt, prev = self._cnt_buf, self._pi_prev.copy()
        uf = self._uf_buf
        neg = -vmax
        limited = np.isfinite(self._ri)
        emf, ri = self._emf, self._ri
        lo, hi = np.empty((self.batch, 2)), np.empty((self.batch, 2))
        rough = p.body.rolling_resistance_std
        noise = rough * self._rng.standard_normal((steps, self.batch, 2)) if rough > 0.0 else None
        # Hand-written loop: the encoder quantisation, PWM clipping and friction are
        # non-linear, so the cycles cannot be lifted into one linear map. Each cycle is
        # nine numpy calls on pre-made views of the whole batch (row j holds the state
        # at the start of cycle j and receives that cycle's inputs).
        for j, (S, phi, err, integ, volt, w, th, nxt) in enumerate(views):
            np.floor(phi, out=cnt)
            np.subtract(cnt, prev, out=prev)  # count increment over the last cycle
            np.subtract(ref_counts[j] if per_cycle else ref_counts, prev, out=err)
            np.multiply(err, kp, out=uf)
            np.add(uf, integ, out=uf)
            np.minimum(uf, vmax, out=uf)
            np.maximum(uf, neg, out=volt)
            if limited:  # the stage's current limit: V within back-EMF ± Ra·I_max
                np.multiply(w, emf, out=lo)
                np.add(lo, ri, out=hi)
                np.subtract(lo, ri, out=lo)
                np.minimum(volt, hi, out=volt)
                np.maximum(volt, lo, out=volt)
            np.tanh(w, out=th)
            if noise is not None:  # floor roughness: τ = −τ_rr (tanh + n)
                np.add(th, noise[j], out=th)
            if extra is not None:  # castor forces on the wheels
                np.add(th, extra, out=th)
            np.matmul(S, G, out=nxt)
            cnt, prev = prev, cnt
        self._cnt_buf = cnt
        self._pi_prev = prev.copy()  # the reading at the start of the last cycle
        full = full.copy()  # the buffer is reused by the next block
        last = full[steps]
        self._cnt = np.floor(last[:, _PHI])
        self._S = last.copy()
        # true pose along the wheel-angle increments
        dphi = np.diff(full[:, :, _PHI], axis=0) * self._rad_per_count
        trac = p.body.traction_accel
        limited_trac = np.zeros((steps, self.batch), dtype=bool)
        if np.isfinite(trac):
            # traction: the ground speed of each wheel changes by at most a_trac·Tc per
            # cycle; beyond it the tyre slips (the wheel turns, the chair does not follow)
            radii = np.stack(np.broadcast_arrays(self._rR, self._rL), axis=-1)
            v_wheel = full[1:, :, 2:4] * (self._eps * radii)  # ground speed if no slip
            step_lim = trac * p.tc
            vg = self._vg
            change = np.abs(np.concatenate([(v_wheel[0] - vg)[None], np.diff(v_wheel, axis=0)]))
            if not (self._trac_slip.any() or (change > step_lim).any()):
                # No tyre slips in this block (the usual case, checked for the whole
                # block at once): the ground speed follows the wheels cycle by cycle and
                # the travel is r·Δφ, what the loop below gives; the loop cost +30-50 %
                # of a simulation when it ran every block.
                self._vg = v_wheel[-1].copy()
            else:
                travel = np.empty_like(v_wheel)
                for j in range(steps):
                    dv = v_wheel[j] - vg
                    clipped = np.abs(dv) > step_lim
                    vg_new = vg + np.clip(dv, -step_lim, step_lim)
                    travel[j] = np.where(
                        clipped | self._trac_slip, 0.5 * (vg + vg_new) * p.tc, radii * dphi[j]
                    )
                    limited_trac[j] = clipped[:, 0] | clipped[:, 1]
                    self._trac_slip = clipped
                    vg = vg_new
                self._vg = vg
                dphi = travel / radii  # ground travel expressed as wheel angle
        if p.errors.slip_std > 0.0:
            dphi = dphi * (1.0 + p.errors.slip_std * self._rng.standard_normal(dphi.shape))
        e = p.errors
        if e.slip_burst_rate > 0.0:  # bursts decided once per block
            span = steps * p.tc
            start = (self._burst <= 0.0) & (
                self._rng.random(self._burst.shape) < e.slip_burst_rate * span
            )
            self._burst = np.where(start, e.slip_burst_duration, self._burst - span)
            dphi = dphi * np.where(self._burst > 0.0, 1.0 - e.slip_burst, 1.0)
        d_r = self._rR * dphi[:, :, 0]
        d_l = self._rL * dphi[:, :, 1]
        ds = 0.5 * (d_r + d_l)
        dth = (d_r - d_l) / self._L
        # arc_step chained over the cycles, vectorised: headings by cumulative sum
        th_end = self._pose[:, 2] + np.cumsum(dth, axis=0)
        chord_x, chord_y, _ = arc_step(0.0, 0.0, th_end - dth, ds, dth)
        self._pose = np.stack(
            [
                self._pose[:, 0] + chord_x.sum(axis=0),
                self._pose[:, 1] + chord_y.sum(axis=0),
                th_end[-1],
            ],
            axis=1,
        )
        ends = full[1:]
        # friction input of the next cycle = tanh at the record instant
        np.tanh(ends[:, :, _W], out=ends[:, :, _TANH])
        w = ends[:, :, _W] * self._eps
        acc = ends @ self._acc
        wr, wl = w[:, :, 0], w[:, :, 1]
        if limited:
            back = full[:-1, :, 2:4] * emf
            clamp = np.abs(full[:-1, :, 8:10] - back) >= ri * (1.0 - 1e-9)
            clamp = clamp[:, :, 0] | clamp[:, :, 1]
        else:
            clamp = np.zeros(wr.shape, dtype=bool)
        return BlockRecord(
            v=0.5 * (self._rR * wr + self._rL * wl),
            omega=(self._rR * wr - self._rL * wl) / self._L,
            a_long=0.5 * (self._rR * acc[:, :, 0] + self._rL * acc[:, :, 1]),
            wheel_right=wr,
            wheel_left=wl,
            volt_right=full[:-1, :, 8],
            volt_left=full[:-1, :, 9],
            current_right=ends[:, :, 0],
            current_left=ends[:, :, 1],
            current_limited=clamp,
            traction_limited=limited_trac,
        )
