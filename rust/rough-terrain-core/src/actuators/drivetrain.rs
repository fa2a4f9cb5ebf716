//! Rear-wheel drive (section 3.2.1): a DC motor behind an electronic speed control, an open
//! differential, the saturated proportional speed controller of eq. 3.2 and the wheel-locking
//! brake of the emergency-braking maneuver (section 4.2.1).
//!
//! Conventions: wheel speeds ω are spin rates about the wheel axle, rad/s, positive when rolling
//! forward; torques are about the same axis, N·m, positive driving forward. Every torque of
//! [`DriveParams`] is referred to the wheels (the motor's torque times the gear ratio): the
//! motor's `stall_torque` and `no_load_speed` are those of the differential output, i.e. of the
//! two rear wheels together, and the gearing is not modelled separately.
//!
//! All functions are pure and allocation-free.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::numerics::unresolved_slope;
use crate::params::DriveParams;

/// Index of the left wheel in `[left, right]` pairs.
pub const LEFT: usize = 0;
/// Index of the right wheel in `[left, right]` pairs.
pub const RIGHT: usize = 1;

/// Torque at the differential output of the motor behind the speed control, N·m (both rear
/// wheels together), for a throttle `throttle` ∈ [-1, 1] (clipped) at differential speed
/// `omega` (rad/s, the mean of the rear wheels' spin rates; see [`differential_speed`]).
///
/// Model: a brushed DC motor (armature resistance R, torque/back-EMF constant k, inductance
/// neglected: its electrical time constant is well under a millisecond) fed by an H-bridge
/// whose mean voltage is u·V_s. The current i = (u V_s - k ω)/R gives
///
/// τ = τ_stall (u - ω/ω₀), clipped to [-τ_stall, τ_stall],
///
/// with τ_stall = k V_s / R and ω₀ = V_s / k the no-load speed at full throttle. The linear
/// law holds in all four quadrants of an H-bridge that conducts both ways (locked-antiphase or
/// synchronous-rectified drive, as hobby ESCs with brake and reverse are): driving forward
/// (0 < ω < u ω₀, τ > 0), regenerative braking (ω > u ω₀ ≥ 0, τ < 0, including u = 0 which
/// brakes dynamically, unlike [`DriveCommand::Coast`]), reverse driving and plugging (u < 0
/// with ω > 0: the torque law would give up to -2 τ_stall at u = -1, ω = ω₀). The clip to
/// ±τ_stall is the ESC's current limit, at the stall current (**ASSUMPTION**: the thesis gives
/// no ESC data; the limit keeps plugging from exceeding the stall torque).
#[inline]
pub fn motor_torque(throttle: f64, omega: f64, params: &DriveParams) -> f64 {
    let u = throttle.clamp(-1.0, 1.0);
    (params.stall_torque * (u - omega / params.no_load_speed))
        .clamp(-params.stall_torque, params.stall_torque)
}

/// Range `[min, max]` of the torque the motor can deliver at differential speed `omega`
/// (rad/s): [`motor_torque`] at u = -1 and u = 1, N·m (both rear wheels together).
#[inline]
pub fn motor_torque_limits(omega: f64, params: &DriveParams) -> [f64; 2] {
    [
        motor_torque(-1.0, omega, params),
        motor_torque(1.0, omega, params),
    ]
}

/// Throttle u ∈ [-1, 1] that makes the motor deliver `torque` (N·m, both wheels) at
/// differential speed `omega` (rad/s): the inverse of [`motor_torque`],
/// u = τ/τ_stall + ω/ω₀, clipped to [-1, 1]. When the demand is out of reach the clipped
/// throttle gives the nearest torque the motor can deliver.
#[inline]
#[cfg(test)]
pub fn throttle_for_torque(torque: f64, omega: f64, params: &DriveParams) -> f64 {
    (torque / params.stall_torque + omega / params.no_load_speed).clamp(-1.0, 1.0)
}

/// Speed of an open differential's carrier (its input from the motor), rad/s: the mean of the
/// two output (wheel) speeds, ω_d = (ω_L + ω_R) / 2.
#[inline]
pub fn differential_speed(omega_left: f64, omega_right: f64) -> f64 {
    0.5 * (omega_left + omega_right)
}

/// Torques at the left and right outputs of an open differential for a carrier torque `total`
/// (N·m): an open (bevel-gear) differential without internal friction splits its input torque
/// equally, whatever the wheel speeds, `[total/2, total/2]`. Together with
/// [`differential_speed`] it conserves power: τ ω_d = (τ/2) ω_L + (τ/2) ω_R. The inertia of the
/// motor and gears is not modelled (see the module docs of [`crate::actuators`]).
#[inline]
pub fn differential_split(total: f64) -> [f64; 2] {
    let half = 0.5 * total;
    [half, half]
}

/// The saturated proportional speed controller of eq. 3.2, total torque for both rear wheels,
/// N·m: τ = K (V_des - V_act) with K = `speed_gain`, saturated at ±τ_max (`max_torque`).
///
/// `v_des` and `v_act` are the desired and actual vehicle speeds, m/s (the actual speed is the
/// body's forward velocity). Eq. 3.2 writes only the upper bound τ < τ_max; a speed above the
/// target then gives an unbounded negative torque. **Decision**: the lower bound is the mirror
/// image, -τ_max: the thesis bounds the torque by "the maximum output of the mobile robot's
/// electric motor", and the motor's torque is bounded both ways (its current limit, see
/// [`motor_torque`]). What the motor can actually deliver at the current speed is applied by
/// [`speed_control_torque`].
#[inline]
pub fn speed_controller_demand(v_des: f64, v_act: f64, params: &DriveParams) -> f64 {
    (params.speed_gain * (v_des - v_act)).clamp(-params.max_torque, params.max_torque)
}

/// Total drive torque under eq. 3.2 as the motor delivers it, N·m: the controller's demand
/// ([`speed_controller_demand`]) clipped to the motor's torque range at the differential speed
/// `omega_diff` ([`motor_torque_limits`]). It is the torque of the throttle an ideal ESC would
/// choose, [`motor_torque`]`(`[`throttle_for_torque`]`(demand))`.
#[inline]
pub fn speed_control_torque(v_des: f64, v_act: f64, omega_diff: f64, params: &DriveParams) -> f64 {
    let demand = speed_controller_demand(v_des, v_act, params);
    let [lo, hi] = motor_torque_limits(omega_diff, params);
    demand.clamp(lo, hi)
}

/// What the wheel-lock brake knows of the wheel it holds, so that it can act on the spin rate
/// at the end of the integrator step (see [`lock_brake_torque`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SpinLead {
    /// Torque on the wheel's spin besides the brake (tire, gyroscopic and bias terms), N·m.
    pub other_torque: f64,
    /// Spin inertia I_s, kg·m².
    pub inertia: f64,
    /// Horizon h, s: the integrator step; 0 gives the continuous-time law.
    pub horizon: f64,
}

/// Brake torque on one rear wheel that drives its spin rate `omega` (rad/s) to zero
/// (section 4.2.1), N·m: τ_b = -K_b ω, saturated at ±`max_brake_torque`, K_b = `brake_gain`.
///
/// The thesis implements the locked wheel "by using a proportional controller to set the
/// angular velocity of the rear wheels to zero throughout the maneuver". With the default gain
/// the unloaded wheel's time constant is I_s / K_b = 0.8 ms, a stiff mode: the explicit law
/// needs dt < 2 I_s / K_b = 1.6 ms in the midpoint rule. So the part K_x of the gain that the
/// step h of `lead` cannot resolve (`vehicle::integrator::unresolved_slope`: K_b - I_s / h, for
/// h > 0.8 ms) acts on the end-of-step rate ω⁺ = ω + h (T_o + τ_b) / I_s of the wheel alone (T_o
/// the other torques of `lead`; the body's reaction through the mass matrix is left out, it is
/// I_s / J ≈ 2 % of the wheel's). Solved for τ_b in the linear range,
///
/// τ_b = -(K_b ω + K_x h T_o / I_s) / (1 + h K_x / I_s),
///
/// clipped to ±`max_brake_torque` (the clipped linear solution is the solution of the
/// saturated law, which is monotone). The mode's rate is then 1 / h, the locked wheel's
/// equilibrium K_b ω = T_o is unchanged, and at steps up to I_s / K_b (and h = 0) this is the
/// continuous law τ_b = -K_b ω.
#[inline]
pub fn lock_brake_torque(omega: f64, lead: &SpinLead, params: &DriveParams) -> f64 {
    let k = params.brake_gain;
    let kx = unresolved_slope(k, lead.inertia, lead.horizon);
    let torque = if kx > 0.0 {
        let h_over_i = lead.horizon / lead.inertia;
        -(k * omega + kx * h_over_i * lead.other_torque) / (1.0 + h_over_i * kx)
    } else {
        -k * omega
    };
    torque.clamp(-params.max_brake_torque, params.max_brake_torque)
}

/// What the rear axle is asked to do, the vehicle's drive input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum DriveCommand {
    /// Normalised throttle u ∈ [-1, 1] to the ESC (the experiments' "set position of the
    /// control trigger", section 3.3), through the motor curve `motor_torque` and the open
    /// differential.
    Throttle(f64),
    /// The eq. 3.2 speed controller with target speed `v_des`, m/s, limited by the motor curve
    /// (`speed_control_torque`) and split by the differential. Used by the validation runs
    /// (section 3.4) and the turning maneuver (section 4.2.2).
    SpeedControl {
        /// Desired forward speed of the vehicle, m/s.
        v_des: f64,
    },
    /// Both rear wheels braked to a lock by `lock_brake_torque`, each on its own spin rate
    /// (the emergency-braking maneuver, section 4.2.1). The motor is idle.
    LockRear,
    /// A total torque demand at the differential, N·m (an ideal torque-controlled ESC),
    /// clipped to what the motor can deliver at the current speed and split equally.
    Torque(f64),
    /// Freewheeling: no torque at either rear wheel (motor disconnected, ESC neutral without
    /// drag brake).
    Coast,
    /// Independent torques at the rear wheels, N·m, applied as given, with no motor or
    /// differential: the general input (τ_r, τ_l) of the model of section 2.2.
    WheelTorques {
        /// Torque on the rear left wheel, N·m.
        left: f64,
        /// Torque on the rear right wheel, N·m.
        right: f64,
    },
}

impl DriveCommand {
    /// Checks the command's numbers at an API boundary (the hot path does not): all finite,
    /// the throttle within [-1, 1]. The error names the field and the value.
    pub fn validate(&self) -> Result<()> {
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(SimError::invalid(field, v, "must be finite"))
            }
        };
        match *self {
            DriveCommand::Throttle(u) => {
                if (-1.0..=1.0).contains(&u) {
                    Ok(())
                } else {
                    Err(SimError::invalid(
                        "drive_command.throttle",
                        u,
                        "must lie in [-1, 1]",
                    ))
                }
            }
            DriveCommand::SpeedControl { v_des } => finite("drive_command.v_des", v_des),
            DriveCommand::Torque(t) => finite("drive_command.torque", t),
            DriveCommand::WheelTorques { left, right } => {
                finite("drive_command.left", left)?;
                finite("drive_command.right", right)
            }
            DriveCommand::LockRear | DriveCommand::Coast => Ok(()),
        }
    }
}

/// Torques `[left, right]` on the rear wheels, N·m, for a drive command.
///
/// `omega_rear` are the rear wheels' spin rates `[left, right]`, rad/s; `vehicle_speed` is the
/// body's forward velocity, m/s (used by [`DriveCommand::SpeedControl`] only); `lead` what the
/// brake knows of each wheel (used by [`DriveCommand::LockRear`] only). The motor sees
/// the differential speed, the mean of the two wheel speeds; its torque is split equally.
#[inline(always)]
pub fn rear_wheel_torques(
    command: DriveCommand,
    omega_rear: [f64; 2],
    vehicle_speed: f64,
    lead: &[SpinLead; 2],
    params: &DriveParams,
) -> [f64; 2] {
    let omega_diff = differential_speed(omega_rear[LEFT], omega_rear[RIGHT]);
    match command {
        DriveCommand::Throttle(u) => differential_split(motor_torque(u, omega_diff, params)),
        DriveCommand::SpeedControl { v_des } => differential_split(speed_control_torque(
            v_des,
            vehicle_speed,
            omega_diff,
            params,
        )),
        DriveCommand::LockRear => [
            lock_brake_torque(omega_rear[LEFT], &lead[LEFT], params),
            lock_brake_torque(omega_rear[RIGHT], &lead[RIGHT], params),
        ],
        DriveCommand::Torque(total) => {
            let [lo, hi] = motor_torque_limits(omega_diff, params);
            differential_split(total.clamp(lo, hi))
        }
        DriveCommand::Coast => [0.0, 0.0],
        DriveCommand::WheelTorques { left, right } => [left, right],
    }
}

/// The drive's unmodelled effects (`crate::unmodelled`), precomputed from a parameter set:
/// the constant-throttle blend, battery sag, and the flat-ground steady resistance that the
/// constant throttle is set against. All zero (the [`Default`]) is the nominal drive.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriveEffects {
    /// Blend m of the constant-throttle law (`unmodelled.constant_throttle.blend`).
    pub blend: f64,
    /// Battery sag ρ (`unmodelled.battery_sag.fraction`).
    pub sag: f64,
    /// Steady drive torque needed on flat ground at speed v, N·m (both wheels together):
    /// `resistance[0] + resistance[1] v + resistance[2] v |v|` (drivetrain drag and rolling
    /// resistance of the four wheels, aerodynamic drag).
    pub resistance: [f64; 3],
    /// Wheel spin rate per unit forward speed in steady rolling, 1/r_l (r_l the loaded radius
    /// at the mean static deflection, the rolling radius of this tire model), rad/m.
    pub spin_per_speed: f64,
}

impl DriveEffects {
    /// The drive's effects of `params` on a robot whose mean static tire deflection is
    /// `static_deflection` (m).
    pub fn new(params: &crate::params::RobotParams, static_deflection: f64) -> Self {
        let u = &params.unmodelled;
        let r = params.wheel.radius;
        let r_l = r - static_deflection;
        let weight = params.total_mass() * crate::params::GRAVITY;
        let drag = &u.drivetrain_drag;
        Self {
            blend: u.constant_throttle.blend,
            sag: u.battery_sag.fraction,
            resistance: [
                4.0 * drag.coulomb + u.rolling_resistance.coefficient * weight * r,
                4.0 * drag.viscous / r_l,
                r_l * 0.5 * crate::unmodelled::AIR_DENSITY * u.aero_drag.cda,
            ],
            spin_per_speed: 1.0 / r_l,
        }
    }

    /// Whether the motor law and the speed hold are the nominal ones.
    #[inline]
    pub fn is_nominal(&self) -> bool {
        self.blend == 0.0 && self.sag == 0.0
    }

    /// [`motor_torque`] with battery sag: τ_stall (u - ω/ω₀) / (1 + |u| ρ), clipped to the
    /// current limit ±τ_stall; at ρ = 0 exactly [`motor_torque`].
    #[inline]
    pub fn motor_torque(&self, throttle: f64, omega: f64, params: &DriveParams) -> f64 {
        if self.sag == 0.0 {
            return motor_torque(throttle, omega, params);
        }
        let u = throttle.clamp(-1.0, 1.0);
        (params.stall_torque * (u - omega / params.no_load_speed) / (1.0 + u.abs() * self.sag))
            .clamp(-params.stall_torque, params.stall_torque)
    }

    /// [`motor_torque_limits`] with battery sag.
    #[inline]
    pub fn motor_torque_limits(&self, omega: f64, params: &DriveParams) -> [f64; 2] {
        [
            self.motor_torque(-1.0, omega, params),
            self.motor_torque(1.0, omega, params),
        ]
    }

    /// The throttle that gives `torque` at `omega` under the sagging law, clipped to [-1, 1]
    /// (on each side of u = 0 the law is a ratio of linear functions of u, solved exactly).
    #[inline]
    pub fn throttle_for_torque(&self, torque: f64, omega: f64, params: &DriveParams) -> f64 {
        let ts = params.stall_torque;
        let num = torque + ts * omega / params.no_load_speed;
        let den = if num >= 0.0 {
            ts - torque * self.sag
        } else {
            ts + torque * self.sag
        };
        if den <= 0.0 {
            return num.signum();
        }
        (num / den).clamp(-1.0, 1.0)
    }

    /// The constant throttle for target speed `v_des`: the one that holds it in steady state
    /// on flat ground (motor torque = [`DriveEffects::resistance`] at ω = v / r_l).
    #[inline]
    pub fn steady_throttle(&self, v_des: f64, params: &DriveParams) -> f64 {
        let [a, b, c] = self.resistance;
        let tau =
            a * crate::unmodelled::smooth_sign(v_des, 1e-3).0 + b * v_des + c * v_des * v_des.abs();
        self.throttle_for_torque(tau, v_des * self.spin_per_speed, params)
    }

    /// Total torque of the speed hold for target `v_des` (both wheels): eq. 3.2 under the
    /// sagging motor's limits, blended with the motor at the steady throttle,
    /// (1 - m) τ_3.2 + m τ_motor(u_ff). At m = ρ = 0 exactly [`speed_control_torque`].
    #[inline]
    pub fn speed_hold_torque(
        &self,
        v_des: f64,
        v_act: f64,
        omega_diff: f64,
        params: &DriveParams,
    ) -> f64 {
        if self.is_nominal() {
            return speed_control_torque(v_des, v_act, omega_diff, params);
        }
        let held = if self.blend < 1.0 {
            let demand = speed_controller_demand(v_des, v_act, params);
            let [lo, hi] = self.motor_torque_limits(omega_diff, params);
            demand.clamp(lo, hi)
        } else {
            0.0
        };
        if self.blend == 0.0 {
            return held;
        }
        let fixed = self.motor_torque(self.steady_throttle(v_des, params), omega_diff, params);
        (1.0 - self.blend) * held + self.blend * fixed
    }

    /// [`rear_wheel_torques`] under these effects; the nominal function when
    /// [`DriveEffects::is_nominal`]. Out of line: the nominal model calls the nominal one.
    #[cold]
    #[inline(never)]
    pub fn rear_wheel_torques(
        &self,
        command: DriveCommand,
        omega_rear: [f64; 2],
        vehicle_speed: f64,
        lead: &[SpinLead; 2],
        params: &DriveParams,
    ) -> [f64; 2] {
        if self.is_nominal() {
            return rear_wheel_torques(command, omega_rear, vehicle_speed, lead, params);
        }
        let omega_diff = differential_speed(omega_rear[LEFT], omega_rear[RIGHT]);
        match command {
            DriveCommand::Throttle(u) => {
                differential_split(self.motor_torque(u, omega_diff, params))
            }
            DriveCommand::SpeedControl { v_des } => {
                differential_split(self.speed_hold_torque(v_des, vehicle_speed, omega_diff, params))
            }
            DriveCommand::Torque(total) => {
                let [lo, hi] = self.motor_torque_limits(omega_diff, params);
                differential_split(total.clamp(lo, hi))
            }
            other => rear_wheel_torques(other, omega_rear, vehicle_speed, lead, params),
        }
    }

    /// The command as the motor receives it after a delay line: a speed hold is resolved into
    /// the throttle its law gives now (the controller's output is what travels the link);
    /// every other command travels as it is.
    #[inline]
    pub fn as_sent(
        &self,
        command: DriveCommand,
        omega_rear: [f64; 2],
        vehicle_speed: f64,
        params: &DriveParams,
    ) -> DriveCommand {
        match command {
            DriveCommand::SpeedControl { v_des } => {
                let omega = differential_speed(omega_rear[LEFT], omega_rear[RIGHT]);
                let tau = self.speed_hold_torque(v_des, vehicle_speed, omega, params);
                DriveCommand::Throttle(self.throttle_for_torque(tau, omega, params))
            }
            other => other,
        }
    }
}

/// The drive command's transport delay (`unmodelled.drive_latency`): a delay line of whole
/// integrator steps, allocated once at construction. What leaves it is the command sent
/// `len` steps earlier. A line marked fresh (after a placement or a restore without its
/// contents) fills with the first command it is given, as if that command had been held for
/// the whole delay.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CommandDelay {
    line: Vec<DriveCommand>,
    head: usize,
    fresh: bool,
}

impl CommandDelay {
    /// A line of `round(delay / dt)` steps (0: no delay).
    pub fn new(delay: f64, dt: f64) -> Self {
        let n = if delay > 0.0 {
            (delay / dt).round() as usize
        } else {
            0
        };
        Self {
            line: vec![DriveCommand::Coast; n],
            head: 0,
            fresh: true,
        }
    }

    /// Length of the line in steps.
    pub fn len(&self) -> usize {
        self.line.len()
    }

    /// No delay.
    pub fn is_empty(&self) -> bool {
        self.line.is_empty()
    }

    /// Marks the line fresh: the next command given fills it.
    pub fn refill(&mut self) {
        self.fresh = true;
    }

    /// The command that reaches the motor in this step if `sent` is sent in it (what
    /// [`CommandDelay::push`] would return), without changing the line.
    #[inline]
    pub fn front(&self, sent: DriveCommand) -> DriveCommand {
        if self.line.is_empty() || self.fresh {
            sent
        } else {
            self.line[self.head]
        }
    }

    /// Feeds the command sent in this step; returns the one that reaches the motor (sent
    /// `len` steps ago). No allocation.
    #[inline]
    pub fn push(&mut self, sent: DriveCommand) -> DriveCommand {
        if self.line.is_empty() {
            return sent;
        }
        if self.fresh {
            self.line.iter_mut().for_each(|c| *c = sent);
            self.head = 0;
            self.fresh = false;
        }
        let out = std::mem::replace(&mut self.line[self.head], sent);
        self.head = (self.head + 1) % self.line.len();
        out
    }

    /// The line's contents, oldest first (None while fresh: nothing sent yet).
    pub fn contents(&self) -> Option<Vec<DriveCommand>> {
        if self.fresh || self.line.is_empty() {
            return None;
        }
        let n = self.len();
        Some((0..n).map(|k| self.line[(self.head + k) % n]).collect())
    }

    /// Loads contents taken by [`CommandDelay::contents`] (oldest first). A line of another
    /// length keeps the newest commands and pads the oldest slots with the oldest one given;
    /// `None` marks the line fresh.
    pub fn load(&mut self, contents: Option<&[DriveCommand]>) -> Result<()> {
        let Some(c) = contents else {
            self.refill();
            return Ok(());
        };
        for cmd in c {
            cmd.validate()?;
        }
        let n = self.line.len();
        if n == 0 {
            return Ok(());
        }
        let Some(&oldest) = c.first() else {
            self.refill();
            return Ok(());
        };
        let skip = c.len().saturating_sub(n);
        let pad = n.saturating_sub(c.len());
        for (k, slot) in self.line.iter_mut().enumerate() {
            *slot = if k < pad { oldest } else { c[skip + k - pad] };
        }
        self.head = 0;
        self.fresh = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The continuous-time brake law.
    const NO_LEAD: [SpinLead; 2] = [SpinLead {
        other_torque: 0.0,
        inertia: 0.0,
        horizon: 0.0,
    }; 2];

    /// Fixed numbers (not the tunable defaults) so that the hand-derived values below hold.
    fn p() -> DriveParams {
        DriveParams {
            stall_torque: 1.2,
            max_torque: 1.2,
            no_load_speed: 150.0,
            speed_gain: 2.0,
            ..DriveParams::default()
        }
    }

    #[test]
    fn motor_curve_end_points_and_quadrants() {
        let p = p();
        let (ts, w0) = (p.stall_torque, p.no_load_speed);
        assert_eq!(motor_torque(1.0, 0.0, &p), ts);
        assert_eq!(motor_torque(1.0, w0, &p), 0.0);
        assert_eq!(motor_torque(-1.0, 0.0, &p), -ts);
        assert_eq!(motor_torque(-1.0, -w0, &p), 0.0);
        // Half throttle: half the stall torque at rest, no-load at half speed.
        assert!((motor_torque(0.5, 0.0, &p) - 0.5 * ts).abs() < 1e-15);
        assert!(motor_torque(0.5, 0.5 * w0, &p).abs() < 1e-15);
        // Linear in speed between: at u = 1 and w = w0 / 4 the torque is 3/4 stall.
        assert!((motor_torque(1.0, 0.25 * w0, &p) - 0.75 * ts).abs() < 1e-15);
        // Regeneration above no-load speed, and dynamic braking at zero throttle.
        assert!((motor_torque(0.5, w0, &p) + 0.5 * ts).abs() < 1e-15);
        assert!((motor_torque(0.0, 0.3 * w0, &p) + 0.3 * ts).abs() < 1e-15);
        // Plugging is current-limited to the stall torque, not -2 stall.
        assert_eq!(motor_torque(-1.0, w0, &p), -ts);
        // Throttle clipped.
        assert_eq!(motor_torque(3.0, 0.0, &p), ts);
        // Odd symmetry.
        for &(u, w) in &[(0.3, 20.0), (-0.7, 100.0), (1.0, -40.0)] {
            assert_eq!(motor_torque(-u, -w, &p), -motor_torque(u, w, &p));
        }
    }

    #[test]
    fn throttle_inverts_the_motor_curve() {
        let p = p();
        for &(tau, w) in &[(0.3, 40.0), (-0.5, 80.0), (1.0, 0.0), (0.0, 150.0)] {
            let u = throttle_for_torque(tau, w, &p);
            assert!((motor_torque(u, w, &p) - tau).abs() < 1e-12, "{tau} {w}");
        }
        // Out of reach: clipped to full throttle, giving the top of the range.
        let w = 100.0;
        let u = throttle_for_torque(1.0, w, &p);
        assert_eq!(u, 1.0);
        assert_eq!(motor_torque(u, w, &p), motor_torque_limits(w, &p)[1]);
    }

    #[test]
    fn open_differential_splits_equally_and_conserves_power() {
        let p = p();
        let (wl, wr) = (50.0, 70.0);
        assert_eq!(differential_speed(wl, wr), 60.0);
        let t = rear_wheel_torques(DriveCommand::Throttle(0.8), [wl, wr], 3.0, &NO_LEAD, &p);
        let total = motor_torque(0.8, 60.0, &p);
        assert_eq!(t[LEFT], t[RIGHT]);
        assert!((t[LEFT] + t[RIGHT] - total).abs() < 1e-15);
        // Power in at the carrier equals power out at the wheels.
        assert!((total * 60.0 - (t[LEFT] * wl + t[RIGHT] * wr)).abs() < 1e-12);
    }

    #[test]
    fn speed_controller_is_proportional_then_saturates_both_ways() {
        let p = p();
        // Small error: K e exactly (well inside the motor's range at rest).
        let tau = speed_controller_demand(1.1, 1.0, &p);
        assert!((tau - p.speed_gain * 0.1).abs() < 1e-12);
        assert_eq!(speed_control_torque(1.1, 1.0, 0.0, &p), tau);
        // Large errors saturate at +-tau_max.
        assert_eq!(speed_controller_demand(10.0, 0.0, &p), p.max_torque);
        assert_eq!(speed_controller_demand(0.0, 10.0, &p), -p.max_torque);
        // A tau_max below the motor's reach: eq. 3.2's saturation is what limits.
        let q = DriveParams {
            max_torque: 0.5,
            ..p.clone()
        };
        assert_eq!(speed_control_torque(10.0, 0.0, 0.0, &q), 0.5);
        assert_eq!(speed_control_torque(0.0, 10.0, 0.0, &q), -0.5);
        // At speed the motor curve limits: at w = 100 rad/s full throttle gives
        // 1.2 (1 - 100/150) = 0.4 N m.
        let t = speed_control_torque(10.0, 6.0, 100.0, &p);
        assert!((t - 0.4).abs() < 1e-12, "{t}");
        let wheels = rear_wheel_torques(
            DriveCommand::SpeedControl { v_des: 10.0 },
            [90.0, 110.0],
            6.0,
            &NO_LEAD,
            &p,
        );
        assert!((wheels[LEFT] - 0.2).abs() < 1e-12 && wheels[LEFT] == wheels[RIGHT]);
    }

    #[test]
    fn lock_brake_opposes_spin_saturates_and_stops_the_wheel() {
        let p = p();
        assert_eq!(lock_brake_torque(0.0, &NO_LEAD[0], &p), 0.0);
        assert!((lock_brake_torque(2.0, &NO_LEAD[0], &p) + p.brake_gain * 2.0).abs() < 1e-15);
        assert_eq!(
            lock_brake_torque(100.0, &NO_LEAD[0], &p),
            -p.max_brake_torque
        );
        assert_eq!(
            lock_brake_torque(-100.0, &NO_LEAD[0], &p),
            p.max_brake_torque
        );
        let t = rear_wheel_torques(DriveCommand::LockRear, [60.0, 1.0], 4.0, &NO_LEAD, &p);
        assert_eq!(t, [-p.max_brake_torque, -p.brake_gain]);
        // A free wheel of spin inertia I spun at 65 rad/s (4 m/s): the torque saturates until
        // w = max / K = 4 rad/s, i.e. for (65 - 4) I / max = 12.2 ms, then decays with
        // I / K = 0.8 ms. RK4 at 0.1 ms; after 30 ms the wheel is stopped.
        let inertia = 0.0004;
        let f = |w: f64| lock_brake_torque(w, &NO_LEAD[0], &p) / inertia;
        let (mut w, dt) = (65.0, 1e-4);
        for n in 1..=300 {
            let k1 = f(w);
            let k2 = f(w + 0.5 * dt * k1);
            let k3 = f(w + 0.5 * dt * k2);
            let k4 = f(w + dt * k3);
            w += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            if n == 100 {
                // Still saturated at 10 ms: 65 - 5000 * 0.01 = 15 rad/s.
                assert!((w - 15.0).abs() < 1e-9, "{w}");
            }
        }
        assert!(w.abs() < 1e-6 && w >= 0.0, "{w}");
    }

    #[test]
    fn brake_on_the_end_of_step_rate_is_stable_at_the_step_and_keeps_the_lock() {
        let p = p();
        let inertia = 0.0004;
        let lead = |other_torque, horizon| SpinLead {
            other_torque,
            inertia,
            horizon,
        };
        // The locked wheel's equilibrium K w = T_o holds at any horizon.
        for h in [0.0, 1e-3, 2e-3, 5e-3] {
            let w = 0.3 / p.brake_gain;
            let t = lock_brake_torque(w, &lead(0.3, h), &p);
            assert!((t + 0.3).abs() < 1e-12, "{h}: {t}");
        }
        // Far from the lock it saturates as the continuous law does.
        assert_eq!(
            lock_brake_torque(60.0, &lead(0.3, 2e-3), &p),
            -p.max_brake_torque
        );
        // The midpoint rule at 2 ms on a free wheel: the continuous law's rate K / I = 1250 1/s
        // is past the limit 2 / dt (amplification 1.625 per step); with the unresolved part
        // of the gain at the end of the step the rate is 1 / dt (amplification 1/2).
        let dt = 2e-3;
        let run = |h: f64| {
            let f = |w: f64| lock_brake_torque(w, &lead(0.0, h), &p) / inertia;
            let mut w = 1.0_f64;
            let mut late: f64 = 0.0;
            for n in 0..50 {
                w += dt * f(w + 0.5 * dt * f(w));
                if n >= 40 {
                    late = late.max(w.abs());
                }
            }
            late
        };
        assert!(run(0.0) > 1.0, "{}", run(0.0));
        assert!(run(dt) < 1e-9, "{}", run(dt));
        // At steps the explicit law resolves (up to I / K = 0.8 ms) nothing changes.
        for w in [0.5, 2.0, 50.0] {
            assert_eq!(
                lock_brake_torque(w, &lead(0.3, 5e-4), &p),
                lock_brake_torque(w, &NO_LEAD[0], &p)
            );
        }
    }

    #[test]
    fn other_commands_and_validation() {
        let p = p();
        assert_eq!(
            rear_wheel_torques(DriveCommand::Coast, [10.0, 20.0], 1.0, &NO_LEAD, &p),
            [0.0, 0.0]
        );
        let wt = DriveCommand::WheelTorques {
            left: 0.1,
            right: -0.2,
        };
        assert_eq!(
            rear_wheel_torques(wt, [10.0, 20.0], 1.0, &NO_LEAD, &p),
            [0.1, -0.2]
        );
        // Torque demand clipped to the motor at w = 75: [-1.2, 0.6].
        let t = rear_wheel_torques(DriveCommand::Torque(5.0), [75.0, 75.0], 1.0, &NO_LEAD, &p);
        assert!((t[LEFT] - 0.3).abs() < 1e-12 && t[LEFT] == t[RIGHT]);
        assert!(DriveCommand::Throttle(0.5).validate().is_ok());
        let err = DriveCommand::Throttle(1.5).validate().unwrap_err();
        assert!(
            err.to_string().contains("throttle") && err.to_string().contains("1.5"),
            "{err}"
        );
        let err = DriveCommand::SpeedControl { v_des: f64::NAN }
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("v_des"), "{err}");
        assert!(DriveCommand::WheelTorques {
            left: 0.0,
            right: f64::INFINITY
        }
        .validate()
        .is_err());
    }

    fn effects(blend: f64, sag: f64) -> DriveEffects {
        DriveEffects {
            blend,
            sag,
            resistance: [0.02, 0.001, 0.0005],
            spin_per_speed: 1.0 / 0.0597,
        }
    }

    #[test]
    fn nominal_drive_effects_are_the_nominal_functions_bit_for_bit() {
        let p = p();
        let fx = DriveEffects {
            blend: 0.0,
            sag: 0.0,
            ..effects(0.0, 0.0)
        };
        for cmd in [
            DriveCommand::Throttle(0.37),
            DriveCommand::SpeedControl { v_des: 2.9 },
            DriveCommand::Torque(0.3),
            DriveCommand::LockRear,
            DriveCommand::Coast,
        ] {
            for (w, v) in [(10.0, 0.4), (47.0, 2.8), (140.0, 9.0)] {
                let a = rear_wheel_torques(cmd, [w, w + 1.0], v, &NO_LEAD, &p);
                let b = fx.rear_wheel_torques(cmd, [w, w + 1.0], v, &NO_LEAD, &p);
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{cmd:?}");
            }
        }
        assert_eq!(fx.motor_torque(0.3, 20.0, &p), motor_torque(0.3, 20.0, &p));
    }

    #[test]
    fn battery_sag_lowers_the_torque_by_its_law_and_inverts() {
        let p = p();
        let fx = effects(0.0, 0.15);
        // tau = tau_s (u - w / w0) / (1 + |u| rho): at stall and full throttle 1.2 / 1.15.
        assert!((fx.motor_torque(1.0, 0.0, &p) - 1.2 / 1.15).abs() < 1e-15);
        assert!((fx.motor_torque(0.5, 30.0, &p) - 1.2 * (0.5 - 0.2) / 1.075).abs() < 1e-15);
        assert!((fx.motor_torque(-0.5, 0.0, &p) + 0.6 / 1.075).abs() < 1e-15);
        for &(tau, w) in &[(0.3, 40.0), (-0.5, 80.0), (0.0, 150.0), (-0.2, -30.0)] {
            let u = fx.throttle_for_torque(tau, w, &p);
            assert!(
                (fx.motor_torque(u, w, &p) - tau).abs() < 1e-12,
                "{tau} {w}: {u}"
            );
        }
        // The speed hold saturates at the sagging motor's limit.
        let t = fx.speed_hold_torque(10.0, 0.0, 0.0, &p);
        assert!((t - 1.2 / 1.15).abs() < 1e-15, "{t}");
    }

    #[test]
    fn constant_throttle_holds_the_steady_throttle_and_blends_linearly() {
        let p = p();
        let full = effects(1.0, 0.15);
        let v = 2.9;
        let u = full.steady_throttle(v, &p);
        // At the steady spin rate the motor gives exactly the flat-ground resistance.
        let w = v * full.spin_per_speed;
        let need = 0.02 + 0.001 * v + 0.0005 * v * v;
        assert!((full.motor_torque(u, w, &p) - need).abs() < 1e-9);
        // Whatever the actual speed: the trigger does not move (the torque follows the motor
        // curve only).
        let slow = full.speed_hold_torque(v, 1.0, 20.0, &p);
        assert_eq!(slow, full.motor_torque(u, 20.0, &p));
        let half = effects(0.5, 0.15);
        let sc = effects(0.0, 0.15).speed_hold_torque(v, 1.0, 20.0, &p);
        let blended = half.speed_hold_torque(v, 1.0, 20.0, &p);
        assert!((blended - 0.5 * (sc + slow)).abs() < 1e-15);
        // Through the delay line a speed hold travels as the throttle of its law.
        let sent = half.as_sent(
            DriveCommand::SpeedControl { v_des: v },
            [20.0, 20.0],
            1.0,
            &p,
        );
        let DriveCommand::Throttle(us) = sent else {
            panic!("{sent:?}")
        };
        assert!((half.motor_torque(us, 20.0, &p) - blended).abs() < 1e-12);
    }

    #[test]
    fn command_delay_returns_the_command_sent_len_steps_ago() {
        let mut d = CommandDelay::new(0.02, 2.5e-4);
        assert_eq!(d.len(), 80);
        assert!(d.contents().is_none());
        // Fresh: filled with the first command.
        assert_eq!(
            d.push(DriveCommand::Throttle(0.2)),
            DriveCommand::Throttle(0.2)
        );
        for k in 1..80 {
            assert_eq!(
                d.push(DriveCommand::Throttle(k as f64 / 100.0)),
                DriveCommand::Throttle(0.2)
            );
        }
        assert_eq!(d.push(DriveCommand::Coast), DriveCommand::Throttle(0.2));
        assert_eq!(d.push(DriveCommand::Coast), DriveCommand::Throttle(0.01));
        // Contents survive a round trip into a line of the same length.
        let c = d.contents().unwrap();
        assert_eq!(c.len(), 80);
        assert_eq!(c[0], DriveCommand::Throttle(0.02));
        assert_eq!(c[79], DriveCommand::Coast);
        let mut e = CommandDelay::new(0.02, 2.5e-4);
        e.load(Some(&c)).unwrap();
        for _ in 0..100 {
            assert_eq!(
                d.push(DriveCommand::LockRear),
                e.push(DriveCommand::LockRear)
            );
        }
        // Into a shorter line: the newest commands.
        let mut short = CommandDelay::new(0.001, 2.5e-4);
        short.load(Some(&c)).unwrap();
        assert_eq!(short.contents().unwrap(), c[76..].to_vec());
        let mut long = CommandDelay::new(0.03, 2.5e-4);
        long.load(Some(&c)).unwrap();
        assert_eq!(long.contents().unwrap()[..41], vec![c[0]; 41][..]);
        assert!(long.load(Some(&[DriveCommand::Throttle(3.0)])).is_err());
        // No delay: the command passes.
        let mut none = CommandDelay::new(0.0, 2.5e-4);
        assert!(none.is_empty());
        assert_eq!(none.push(DriveCommand::LockRear), DriveCommand::LockRear);
    }
}
