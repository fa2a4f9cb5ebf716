//! Transient slip: relaxation lengths and the passage through zero speed.
//!
//! The steady-state slips κ = −Vsx/|Vcx| and tan α = Vcy/|Vcx| are singular at Vcx = 0, and a
//! steady-state tire chatters there (the force flips with the sign of a vanishing velocity).
//! This module gives each wheel two states, the transient slips κ′ and tan α′ ([`SlipState`]),
//! that the vehicle integrator carries and integrates with [`MagicFormula::slip_rate`]; the
//! forces are then [`MagicFormula::transient_forces`]. Everything is continuous in the
//! velocities, through zero speed included.
//!
//! # Model
//! The contact patch, whose slip-force law is the steady-state MF, sits on the carcass, a
//! spring of stiffness c = K/σ0 (K the slip stiffness, σ0 the MF 5.2 relaxation length from
//! PTX1-3 and PTY1-2; σκ0 = 0.144 m, σα0 = 0.105 m for the robot at its nominal load). With u
//! the carcass deflection, F = c u = F_MF(κ′) and the patch slipping at Vsx + du/dt, i.e.
//! κ′ = −(Vsx + du/dt)/|Vcx|. Eliminating u:
//!
//! σκ(κ′) dκ′/dt + V_r κ′ = −Vsx,   σκ(κ′) = σκ0 · (∂Fx0/∂κ at κ′) / Kx,
//!
//! and the same for tan α′ with +Vsy (ISO-W). In the linear range σκ = σκ0 and this is the
//! MF 5.2 first-order relaxation model (u = σκ0 κ′). Past the peak the local slope, hence σ,
//! vanishes: the patch slides and the carcass cannot store more deflection. This is what stops
//! a locked wheel from springing back by the fictitious deflection σκ0·|κ′| (up to 0.144 m for
//! the robot) when it comes to rest; with it the spring-back is bounded by the physical F/c
//! (4.5 mm for a locked robot wheel).
//! Three details keep the states bounded and the ODE well conditioned:
//! - σ is floored at V_r·τ_min, τ_min = [`TransientParams::min_relaxation_time`]: the states
//!   never respond faster than τ_min (the exact limit, σ → 0, is an instantaneous response on
//!   the sliding branch), which keeps the ODE resolvable at the default 2 ms step at any speed and load.
//! - The relaxation speed is V_r = max(|Vcx|, |Vsx|/[`KAPPA_CAP`]) for κ′ and max(|Vcx|,
//!   |Vsy|/[`TAN_ALPHA_CAP`]) for tan α′. It is |Vcx| (the exact MF steady state) for
//!   |κ| ≤ 1 and |α| ≤ 80°; beyond, the steady state saturates at |κ′| = 1 and |α′| = 80°.
//!   Without it a wheel spinning at standstill (κ = ∞) would wind its state up without bound.
//!   κ = ±1 is the MF's full-sliding point (a locked wheel): the MF's extrapolation beyond the
//!   fit range (KPUMAX 1.5) falls to 0.53 of the peak at κ = ∞, while sliding friction does
//!   not depend on which side slides, so the spinning tire gets the locked tire's force.
//! - While Fz ≤ 0 the states decay with time constant [`TAU_UNLOADED`] (an unloaded carcass
//!   springs back); forces are zero. A caller may instead reset the state to zero.
//!
//! # Low-speed damping
//! At standstill the carcass spring and the wheel's share of the vehicle mass form an undamped
//! oscillator (about 6 Hz for the robot). Damping is added below VXLOW, in slip units so that
//! the damped force still follows the MF curve and stays within friction: κ_eff = κ′ − w·c_d·Vsx/K′x, tan α_eff = tan α′ − w·c_d·Vsy/K′y,
//! with w = ½(1 + cos(π|Vcx|/VXLOW)) below VXLOW and 0 above, c_d = 2ζ√(c·Fz/g) the damping
//! that gives ratio ζ to the carcass spring carrying the mass Fz/g, and K′ the local slope
//! of the curve at the state (at least [`DAMPING_SLOPE_FLOOR`]·K), so that the damping force
//! is c_d·V whether the tire holds with little or with much of its grip. The damped slips are
//! limited to the states' own range (|κ| ≤ 1, |tan α| ≤ tan 80°), so damping never pushes a
//! sliding tire onto the MF's extrapolated branch. The same ramp, as the rolling factor
//! [`SlipInput::rolling`](super::SlipInput::rolling) = sgn(Vcx)·(1 − w), takes the curves'
//! shifts (ply steer, conicity), the pneumatic trail and the residual torque to zero at
//! standstill (MFeval's low-speed mode ramps the lateral shifts, trail and residual torque
//! likewise): a standing tire carries no force at zero deflection, and Mz is continuous where
//! the rolling direction flips.
//!
//! # Integration
//! The wheel-spin mode (wheel inertia I on the carcass spring through R) has angular frequency
//! R·√(c/I) ≈ 105 rad/s for the robot, lightly damped at speed: integrate it with a scheme that
//! is stable for oscillators (RK2/RK4 or semi-implicit Euler) at dt ≤ 2 ms. Explicit Euler is
//! fine for the translational modes (tested below at dt = 1 ms).

use super::magic_formula::{Load, MagicFormula, TireForces, EPSILON};
use crate::error::{check_non_negative, check_positive, Result};
use crate::numerics::fastmath;
use crate::params::GRAVITY;

/// Largest steady-state |κ′| (full sliding).
pub const KAPPA_CAP: f64 = 1.0;

/// Largest steady-state |tan α′|: tan 80°.
pub const TAN_ALPHA_CAP: f64 = 5.671_281_819_617_709;

/// Smallest local slope ratio (∂F/∂slip over K) used to turn the low-speed damping force into
/// slip. Near the peak a slip increment buys little force; below this ratio the damping is
/// allowed to weaken rather than push the slip far along the curve.
pub const DAMPING_SLOPE_FLOOR: f64 = 0.2;

/// Time constant of the slip states' decay while the wheel is off the ground, s.
///
/// **ASSUMPTION** 10 ms: an unloaded carcass springs back within a few of its natural periods
/// (well under 10 ms); 10 ms keeps the decay resolvable at the default 2 ms step. Forces are zero
/// meanwhile, so only the state at touchdown depends on it.
pub const TAU_UNLOADED: f64 = 0.01;

/// Settings of the transient and low-speed model (not part of the `.tir` format).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransientParams {
    /// Damping ratio ζ of the low-speed carcass damping. **ASSUMPTION** 1 (critical): a
    /// standing wheel settles without overshoot.
    pub damping_ratio: f64,
    /// Shortest response time of the slip states, s: the relaxation length is floored at
    /// V_r·τ_min. **ASSUMPTION** 2 ms: the default step, so the mode sits at |λ| dt = 1, inside
    /// the stability limits of explicit Euler (2), the midpoint rule (2) and RK4 (2.78), and
    /// short against the 0.1 s stops of a braking robot. The vehicle floors it further at its
    /// integrator's horizon ([`MagicFormula::transient_resolved`]): 4 ms under the default
    /// Adams-Bashforth 2 at 2 ms, whose limit is 1.
    pub min_relaxation_time: f64,
}

impl Default for TransientParams {
    fn default() -> Self {
        Self {
            damping_ratio: 1.0,
            min_relaxation_time: 0.002,
        }
    }
}

impl TransientParams {
    /// Checks ζ ≥ 0 and τ_min > 0.
    pub fn validate(&self) -> Result<()> {
        check_non_negative("transient.damping_ratio", self.damping_ratio)?;
        check_positive("transient.min_relaxation_time", self.min_relaxation_time)
    }
}

/// The transient slip states of one wheel (dimensionless), the integrator's per-wheel state.
/// Start at zero (wheel at rest) or at [`SlipState::steady`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlipState {
    /// Transient slip ratio κ′ (carcass deflection u = σκ0·κ′ in the linear range).
    pub kappa: f64,
    /// Transient lateral slip tan α′ (deflection v = σα0·tan α′ in the linear range).
    pub tan_alpha: f64,
}

/// Velocities of the contact point in the wheel's contact frame (ISO-W: x along the wheel
/// heading in the ground plane, y to the left), m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactVelocity {
    /// Longitudinal velocity of the wheel centre over the ground, Vcx.
    pub vx: f64,
    /// Longitudinal slip velocity Vsx = Vcx − Ω·Re (Ω wheel spin rate, Re effective rolling
    /// radius); negative when driving.
    pub vsx: f64,
    /// Lateral slip velocity Vsy = Vcy, the contact point's lateral velocity over the ground.
    pub vsy: f64,
}

/// Relaxation lengths at a load, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxationLengths {
    /// Longitudinal, σκ.
    pub kappa: f64,
    /// Lateral, σα.
    pub alpha: f64,
}

impl SlipState {
    /// The state that [`MagicFormula::slip_rate`] relaxes to at constant velocities: κ =
    /// −Vsx/V_r, tan α = Vsy/V_r (the steady-state MF slips where |κ| ≤ 1 and |α| ≤ 80°);
    /// zero at standstill. Use it to start a run at speed.
    pub fn steady(vel: &ContactVelocity) -> Self {
        let vrx = vel.vx.abs().max(vel.vsx.abs() / KAPPA_CAP);
        let vry = vel.vx.abs().max(vel.vsy.abs() / TAN_ALPHA_CAP);
        Self {
            kappa: if vrx > 0.0 { -vel.vsx / vrx } else { 0.0 },
            tan_alpha: if vry > 0.0 { vel.vsy / vry } else { 0.0 },
        }
    }
}

impl MagicFormula {
    /// The transient settings.
    pub fn transient_params(&self) -> &TransientParams {
        &self.transient
    }

    /// The same tire with other transient settings (validated).
    pub fn with_transient_params(mut self, params: TransientParams) -> Result<Self> {
        params.validate()?;
        self.transient = params;
        Ok(self)
    }

    #[inline]
    fn relaxation_at(&self, l: &Load) -> RelaxationLengths {
        let d = &self.d;
        let mut sk = l.fz * (d.sk[0] + d.sk[1] * l.dfz);
        if d.ptx3 != 0.0 {
            sk *= (-d.ptx3 * l.dfz).exp();
        }
        let u = (l.fz * d.inv_pty2_fz0).clamp(-f64::MAX, f64::MAX);
        let sin2 = if u.abs() > 1e150 {
            0.0
        } else {
            2.0 * u / (1.0 + u * u)
        };
        let sa = d.sa0 * sin2 * (1.0 - d.ky_g * l.gamma.abs());
        RelaxationLengths {
            kappa: sk,
            alpha: sa,
        }
    }

    /// MF 5.2 relaxation lengths at a load and camber: σκ = Fz (PTX1 + PTX2 dfz) e^{−PTX3 dfz}
    /// R0/FNOMIN·LSGKP and σα = PTY1 sin(2 atan(Fz/(PTY2 Fz0'))) (1 − PKY3 |γ|) R0 LFZO LSGAL
    /// (held at their FZMAX values above FZMAX); zero for Fz ≤ 0.
    pub fn relaxation_lengths(&self, fz: f64, gamma: f64) -> RelaxationLengths {
        if fz.is_nan() || fz <= 0.0 {
            return RelaxationLengths {
                kappa: 0.0,
                alpha: 0.0,
            };
        }
        self.relaxation_at(&self.load(fz, gamma))
    }

    /// d/dt of the slip states (1/s) at load `fz` (N), camber `gamma` (rad) and contact
    /// velocities `vel`. Pure and allocation-free. [`MagicFormula::transient`] returns it
    /// together with the forces at less cost.
    pub fn slip_rate(
        &self,
        state: &SlipState,
        fz: f64,
        gamma: f64,
        vel: &ContactVelocity,
    ) -> SlipState {
        self.transient_parts(state, fz, gamma, vel, Parts::Rate, 0.0)
            .2
    }

    /// The slips the MF is evaluated at: the states plus the low-speed damping (module docs).
    pub fn effective_slip(
        &self,
        state: &SlipState,
        fz: f64,
        gamma: f64,
        vel: &ContactVelocity,
    ) -> SlipState {
        self.transient_parts(state, fz, gamma, vel, Parts::Slip, 0.0)
            .1
    }

    /// Forces and moment from the slip states at load `fz`, camber `gamma` and contact
    /// velocities `vel`: the MF at [`MagicFormula::effective_slip`] with rolling factor
    /// sgn(Vcx)·(1 − w). Continuous in all arguments.
    pub fn transient_forces(
        &self,
        state: &SlipState,
        fz: f64,
        gamma: f64,
        vel: &ContactVelocity,
    ) -> TireForces {
        self.transient_parts(state, fz, gamma, vel, Parts::Forces, 0.0)
            .0
    }

    /// Forces and slip-state rate together (what the vehicle needs per wheel per substep):
    /// `(transient_forces(..), slip_rate(..))`, sharing the load terms and curves.
    pub fn transient(
        &self,
        state: &SlipState,
        fz: f64,
        gamma: f64,
        vel: &ContactVelocity,
    ) -> (TireForces, SlipState) {
        self.transient_resolved(state, fz, gamma, vel, 0.0)
    }

    /// [`MagicFormula::transient`] for an integrator whose stiff terms take effect over
    /// `horizon` (s, [`crate::vehicle::Integrator::horizon`]): the slip states respond no faster
    /// than that either, τ = max(τ_min, horizon), so that their mode stays inside the scheme's
    /// stability region whatever the step.
    pub fn transient_resolved(
        &self,
        state: &SlipState,
        fz: f64,
        gamma: f64,
        vel: &ContactVelocity,
        horizon: f64,
    ) -> (TireForces, SlipState) {
        let (f, _, r) = self.transient_parts(state, fz, gamma, vel, Parts::All, horizon);
        (f, r)
    }

    /// Weight of the low-speed treatment: ½(1 + cos(π|Vcx|/VXLOW)) below VXLOW, else 0.
    #[inline]
    fn low_speed_weight(&self, vx: f64) -> f64 {
        let r = vx.abs() * self.d.inv_vxlow;
        if r < 1.0 {
            0.5 * (1.0 + fastmath::sin_cos_pi(std::f64::consts::PI * r).1)
        } else {
            0.0
        }
    }

    /// Everything `parts` asks for, sharing the load terms and the curves. Above VXLOW (no
    /// damping) the effective slip is the state and one evaluation batch gives the forces and
    /// the slope ratios of the relaxation lengths; below, the slope ratios at the state come
    /// first (a two-lane batch), then the damped slips and their evaluation.
    #[inline]
    fn transient_parts(
        &self,
        state: &SlipState,
        fz: f64,
        gamma: f64,
        vel: &ContactVelocity,
        parts: Parts,
        horizon: f64,
    ) -> (TireForces, SlipState, SlipState) {
        if fz.is_nan() || fz <= 0.0 {
            let rate = SlipState {
                kappa: -state.kappa / TAU_UNLOADED,
                tan_alpha: -state.tan_alpha / TAU_UNLOADED,
            };
            return (TireForces::default(), *state, rate);
        }
        let none = SlipState::default();
        let l = self.load(fz, gamma);
        let w = self.low_speed_weight(vel.vx);
        let shift = 1.0 - w;
        let rolling = vel.vx.signum() * shift;
        let x = self.curve_x(&l, shift);
        let (y, muy) = self.curve_y(&l, shift);
        let damped = w > 0.0 && self.transient.damping_ratio > 0.0;
        if !damped && parts == Parts::Slip {
            return (TireForces::default(), *state, none);
        }
        let sigma = if parts != Parts::Forces || damped {
            self.relaxation_at(&l)
        } else {
            RelaxationLengths {
                kappa: 0.0,
                alpha: 0.0,
            }
        };
        let rate = |rx: f64, ry: f64| {
            let vrx = vel.vx.abs().max(vel.vsx.abs() / KAPPA_CAP);
            let vry = vel.vx.abs().max(vel.vsy.abs() / TAN_ALPHA_CAP);
            let tau = self.transient.min_relaxation_time.max(horizon);
            let sk = (sigma.kappa * rx).max(vrx * tau).max(EPSILON);
            let sa = (sigma.alpha * ry).max(vry * tau).max(EPSILON);
            SlipState {
                kappa: (-vel.vsx - vrx * state.kappa) / sk,
                tan_alpha: (vel.vsy - vry * state.tan_alpha) / sa,
            }
        };
        if !damped {
            if parts == Parts::Rate {
                let (rx, ry) = self.slope_ratios(&x, &y, state.kappa, state.tan_alpha);
                return (TireForces::default(), *state, rate(rx, ry));
            }
            if parts == Parts::Forces {
                let e =
                    self.combined::<false>(&l, &x, &y, muy, state.kappa, state.tan_alpha, rolling);
                return (e.forces, *state, none);
            }
            let e = self.combined::<true>(&l, &x, &y, muy, state.kappa, state.tan_alpha, rolling);
            return (e.forces, *state, rate(e.slope_x, e.slope_y));
        }

        let (rx, ry) = self.slope_ratios(&x, &y, state.kappa, state.tan_alpha);
        let r = if parts == Parts::Rate || parts == Parts::All {
            rate(rx, ry)
        } else {
            none
        };
        if parts == Parts::Rate {
            return (TireForces::default(), *state, r);
        }
        let mass = l.fz / GRAVITY;
        let zeta2 = 2.0 * self.transient.damping_ratio;
        // Slip per unit damping force is 1/K_local, K_local = K·r the local slope (floored):
        // c_d/K_local = 2ζ√((K/σ) m)/(K r) = 2ζ √(m/(K σ))/r. Both directions in lockstep.
        let (k, sg, r_loc) = ([x.k, y.k], [sigma.kappa, sigma.alpha], [rx, ry]);
        let mut gain = [0.0; 2];
        for i in 0..2 {
            gain[i] = zeta2 * (mass / (k[i].abs() * sg[i].max(EPSILON)).max(EPSILON)).sqrt()
                / r_loc[i].max(DAMPING_SLOPE_FLOOR)
                * k[i].signum();
        }
        let slip = SlipState {
            kappa: (state.kappa - w * gain[0] * vel.vsx).clamp(-KAPPA_CAP, KAPPA_CAP),
            tan_alpha: (state.tan_alpha - w * gain[1] * vel.vsy)
                .clamp(-TAN_ALPHA_CAP, TAN_ALPHA_CAP),
        };
        if parts == Parts::Slip {
            return (TireForces::default(), slip, r);
        }
        let e = self.combined::<false>(&l, &x, &y, muy, slip.kappa, slip.tan_alpha, rolling);
        (e.forces, slip, r)
    }
}

/// Which results `MagicFormula::transient_parts` must compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Parts {
    Rate,
    Slip,
    Forces,
    All,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::tire::SlipInput;

    fn robot() -> MagicFormula {
        MagicFormula::for_robot(&RobotParams::default()).unwrap()
    }

    #[test]
    fn relaxation_lengths_at_nominal_load() {
        let mf = robot();
        let c = mf.coefficients();
        let r = mf.relaxation_lengths(c.fnomin, 0.0);
        // dfz = 0: σκ = PTX1 R0; σα = PTY1 sin(2 atan(1/PTY2)) R0.
        assert!((r.kappa - 2.3657 * 0.061).abs() < 1e-12, "{}", r.kappa);
        let sa = 2.1439 * (2.0 * (1.0f64 / 1.9829).atan()).sin() * 0.061;
        assert!((r.alpha - sa).abs() < 1e-12, "{}", r.alpha);
        assert!((r.kappa - 0.1443).abs() < 1e-4 && (r.alpha - 0.1052).abs() < 1e-4);
        assert_eq!(
            mf.relaxation_lengths(0.0, 0.0),
            RelaxationLengths {
                kappa: 0.0,
                alpha: 0.0
            }
        );
    }

    /// Integrates the slip states with explicit Euler at fixed velocities.
    fn relax(mf: &MagicFormula, fz: f64, vel: ContactVelocity, t_end: f64, dt: f64) -> SlipState {
        let mut s = SlipState::default();
        let n = (t_end / dt).round() as usize;
        for _ in 0..n {
            let d = mf.slip_rate(&s, fz, 0.0, &vel);
            s.kappa += dt * d.kappa;
            s.tan_alpha += dt * d.tan_alpha;
        }
        s
    }

    #[test]
    fn states_relax_to_the_steady_state_slips() {
        let mf = robot();
        let fz = mf.coefficients().fnomin;
        // Braking with κ = -0.08 and α = 3° at 3 m/s, driving with κ = 0.4, locked wheel.
        for (vx, kappa, alpha) in [(3.0, -0.08, 0.0524), (2.0, 0.4, -0.1), (4.0, -1.0, 0.2)] {
            let vel = ContactVelocity {
                vx,
                vsx: -kappa * vx,
                vsy: f64::tan(alpha) * vx,
            };
            let s = relax(&mf, fz, vel, 3.0, 1e-4);
            assert!((s.kappa - kappa).abs() < 1e-9, "{} vs {kappa}", s.kappa);
            assert!((s.tan_alpha - alpha.tan()).abs() < 1e-9);
            assert_eq!(SlipState::steady(&vel).kappa, kappa);
            // Above VXLOW the transient forces are the steady-state MF at the relaxed slips.
            let f = mf.transient_forces(&s, fz, 0.0, &vel);
            let g = mf.forces(fz, s.kappa, s.tan_alpha.atan(), 0.0);
            assert!(
                (f.fx - g.fx).abs() < 1e-12
                    && (f.fy - g.fy).abs() < 1e-12
                    && (f.mz - g.mz).abs() < 1e-12
            );
        }
    }

    #[test]
    fn small_slip_builds_up_over_one_relaxation_length() {
        // Linear range: tan α′(s) = tan α (1 − e^{−s/σα}) over rolled distance s.
        let mf = robot();
        let fz = mf.coefficients().fnomin;
        let r = mf.relaxation_lengths(fz, 0.0);
        let (vx, ta) = (2.0, 1e-5);
        let vel = ContactVelocity {
            vx,
            vsx: 0.0,
            vsy: ta * vx,
        };
        let s = relax(&mf, fz, vel, r.alpha / vx, 1e-6);
        let expected = ta * (1.0 - (-1.0f64).exp());
        assert!(
            (s.tan_alpha / expected - 1.0).abs() < 2e-3,
            "{} vs {expected}",
            s.tan_alpha
        );
        let vel = ContactVelocity {
            vx,
            vsx: -ta * vx,
            vsy: 0.0,
        };
        let s = relax(&mf, fz, vel, r.kappa / vx, 1e-6);
        assert!(
            (s.kappa / expected - 1.0).abs() < 2e-3,
            "{} vs {expected}",
            s.kappa
        );
    }

    #[test]
    fn spinning_at_standstill_stays_bounded_at_the_sliding_force() {
        let mf = robot();
        let fz = mf.coefficients().fnomin;
        let vel = ContactVelocity {
            vx: 0.0,
            vsx: -6.0,
            vsy: 0.0,
        };
        let s = relax(&mf, fz, vel, 1.0, 1e-4);
        assert!((s.kappa - 1.0).abs() < 1e-9, "{}", s.kappa);
        let f = mf.transient_forces(&s, fz, 0.0, &vel);
        // At standstill the rolling factor is 0 (no shifts): the MF at κ = 1 without shifts.
        let slide = mf
            .evaluate(&SlipInput {
                fz,
                kappa: 1.0,
                rolling: 0.0,
                ..Default::default()
            })
            .fx;
        assert!((f.fx - slide).abs() < 1e-9, "{} vs {slide}", f.fx);
        assert!((slide / fz - 0.695).abs() < 0.01, "{}", slide / fz);
        // Sliding sideways at standstill saturates at 80°.
        let vel = ContactVelocity {
            vx: 0.0,
            vsx: 0.0,
            vsy: 2.0,
        };
        let s = relax(&mf, fz, vel, 1.0, 1e-4);
        assert!((s.tan_alpha - TAN_ALPHA_CAP).abs() < 1e-9);
    }

    #[test]
    fn forces_are_continuous_across_zero_speed() {
        let mf = robot();
        let fz = mf.coefficients().fnomin;
        let s = SlipState {
            kappa: -0.02,
            tan_alpha: 0.01,
        };
        for (vsx, vsy) in [(0.0, 0.0), (0.01, -0.02)] {
            let a = mf.transient_forces(&s, fz, 0.0, &ContactVelocity { vx: 1e-9, vsx, vsy });
            let b = mf.transient_forces(
                &s,
                fz,
                0.0,
                &ContactVelocity {
                    vx: -1e-9,
                    vsx,
                    vsy,
                },
            );
            assert!(
                (a.fx - b.fx).abs() < 1e-6 && (a.fy - b.fy).abs() < 1e-6,
                "{a:?} {b:?}"
            );
            assert!((a.mz - b.mz).abs() < 1e-9, "{a:?} {b:?}");
            let da = mf.slip_rate(&s, fz, 0.0, &ContactVelocity { vx: 1e-9, vsx, vsy });
            let db = mf.slip_rate(
                &s,
                fz,
                0.0,
                &ContactVelocity {
                    vx: -1e-9,
                    vsx,
                    vsy,
                },
            );
            assert!(
                (da.kappa - db.kappa).abs() < 1e-6 && (da.tan_alpha - db.tan_alpha).abs() < 1e-6
            );
        }
    }

    #[test]
    fn combined_call_equals_the_separate_calls() {
        let mf = robot();
        for (vx, vsx, vsy) in [
            (3.0, 0.2, -0.1),
            (0.1, -0.05, 0.02),
            (0.0, 0.0, 0.0),
            (-0.3, -0.1, 0.3),
        ] {
            let vel = ContactVelocity { vx, vsx, vsy };
            let s = SlipState {
                kappa: -0.04,
                tan_alpha: 0.02,
            };
            let (f, r) = mf.transient(&s, 6.0, 0.01, &vel);
            assert_eq!(f, mf.transient_forces(&s, 6.0, 0.01, &vel));
            assert_eq!(r, mf.slip_rate(&s, 6.0, 0.01, &vel));
        }
    }

    #[test]
    fn airborne_states_decay_and_forces_vanish() {
        let mf = robot();
        let s = SlipState {
            kappa: 0.3,
            tan_alpha: -0.2,
        };
        let vel = ContactVelocity {
            vx: 3.0,
            vsx: -1.0,
            vsy: 0.5,
        };
        let d = mf.slip_rate(&s, 0.0, 0.0, &vel);
        assert_eq!(d.kappa, -0.3 / TAU_UNLOADED);
        assert_eq!(d.tan_alpha, 0.2 / TAU_UNLOADED);
        assert_eq!(
            mf.transient_forces(&s, -1.0, 0.0, &vel),
            TireForces::default()
        );
    }

    /// A point mass carried by one tire, moving along one axis, explicit Euler.
    struct Run {
        v: Vec<f64>,
        f: Vec<f64>,
        x: Vec<f64>,
    }

    /// `lateral`: the mass moves along the wheel axis (wheel standing across the slope), else
    /// along the heading with the wheel locked. `drive` is the gravity component along the
    /// axis, m/s².
    fn point_mass(
        mf: &MagicFormula,
        mass: f64,
        fz: f64,
        drive: f64,
        v0: f64,
        lateral: bool,
        t_end: f64,
    ) -> Run {
        let dt = 1e-3;
        let n = (t_end / dt).round() as usize;
        let (mut v, mut x) = (v0, 0.0);
        // A wheel already sliding at v0 (locked) or standing (v0 = 0).
        let mut s = if lateral {
            SlipState::steady(&ContactVelocity {
                vx: 0.0,
                vsx: 0.0,
                vsy: v0,
            })
        } else {
            SlipState::steady(&ContactVelocity {
                vx: v0,
                vsx: v0,
                vsy: 0.0,
            })
        };
        let mut run = Run {
            v: Vec::with_capacity(n),
            f: Vec::with_capacity(n),
            x: Vec::with_capacity(n),
        };
        for _ in 0..n {
            let vel = if lateral {
                ContactVelocity {
                    vx: 0.0,
                    vsx: 0.0,
                    vsy: v,
                }
            } else {
                ContactVelocity {
                    vx: v,
                    vsx: v,
                    vsy: 0.0,
                }
            };
            let (f, d) = mf.transient(&s, fz, 0.0, &vel);
            let force = if lateral { f.fy } else { f.fx };
            run.v.push(v);
            run.f.push(force);
            run.x.push(x);
            x += dt * v;
            v += dt * (drive + force / mass);
            s.kappa += dt * d.kappa;
            s.tan_alpha += dt * d.tan_alpha;
        }
        run
    }

    fn sign_changes(values: &[f64], threshold: f64) -> usize {
        let mut last = 0.0;
        let mut changes = 0;
        for &v in values {
            if v.abs() <= threshold {
                continue;
            }
            if last != 0.0 && v.signum() != last {
                changes += 1;
            }
            last = v.signum();
        }
        changes
    }

    #[test]
    fn mass_on_a_slope_comes_to_rest_without_chatter() {
        let mf = robot();
        let p = RobotParams::default();
        let mass = p.total_mass() / 4.0;
        for (theta, lateral) in [(0.3f64, false), (0.3, true), (0.6, false), (0.1, true)] {
            let fz = mass * GRAVITY * theta.cos();
            let g_along = GRAVITY * theta.sin();
            let run = point_mass(&mf, mass, fz, g_along, 0.0, lateral, 5.0);
            let hold = mass * g_along;
            let n = run.v.len();
            let settled = n - 3000; // the last 3 s
            let v_end = run.v[n - 1];
            let f_end = run.f[n - 1];
            assert!(
                v_end.abs() < 1e-6,
                "theta {theta} lateral {lateral}: v {v_end}"
            );
            assert!(
                (f_end + hold).abs() < 1e-4 * hold,
                "force {f_end} vs {}",
                -hold
            );
            // After settling: no sign flips of force or velocity, velocity tiny.
            assert!(
                run.f[settled..].iter().all(|&f| f < 0.0),
                "force flips after settling"
            );
            assert!(
                run.v[settled..].iter().all(|v| v.abs() < 1e-4),
                "still moving after 2 s"
            );
            // Over the whole run the force never flips (it only ever holds the mass).
            assert_eq!(
                sign_changes(&run.f, 1e-9),
                0,
                "theta {theta} lateral {lateral}"
            );
            assert!(sign_changes(&run.v, 1e-6) <= 2, "velocity oscillates");
            // The creep before the tire holds is the carcass deflection, millimetres.
            let x_end = run.x[n - 1];
            assert!(x_end.abs() < 0.01, "crept {x_end} m");
        }
    }

    #[test]
    fn locked_wheel_dragged_to_rest_does_not_chatter() {
        let mf = robot();
        let p = RobotParams::default();
        let mass = p.total_mass() / 4.0;
        let fz = mass * GRAVITY;
        let run = point_mass(&mf, mass, fz, 0.0, 1.0, false, 3.0);
        let n = run.v.len();
        // Stops: velocity and force vanish.
        assert!(run.v[n - 1].abs() < 1e-6, "v {}", run.v[n - 1]);
        assert!(run.f[n - 1].abs() < 1e-4 * fz, "f {}", run.f[n - 1]);
        // Braking force while sliding is the locked-wheel MF force.
        let slide = mf.forces(fz, -1.0, 0.0, 0.0).fx;
        let i_mid = run.v.iter().position(|&v| v < 0.5).unwrap();
        assert!(
            (run.f[i_mid] / slide - 1.0).abs() < 0.02,
            "{} vs {slide}",
            run.f[i_mid]
        );
        // No chatter. When the sliding mass sticks it still has the velocity v0 of the last
        // step; the carcass spring with critical damping then gives F = −c x − c_d v with
        // x = v0 t e^{−ωt}: the force and the velocity each change sign once more, the second
        // excursion e^{−3}/2 = 2.5 % of the first. So: at most two sign changes of each, the
        // post-stop force a small fraction of the sliding force, none after settling.
        assert!(sign_changes(&run.f, 1e-6 * fz) <= 2, "force chatters");
        assert!(sign_changes(&run.v, 1e-6) <= 2, "velocity chatters");
        // The step on which v crosses zero still carries the sliding force; from the next one
        // the patch sticks.
        let i_stop = run.v.iter().position(|&v| v <= 0.0).unwrap() + 1;
        let after: Vec<f64> = run.f[i_stop..].to_vec();
        let peak_after = after.iter().fold(0.0f64, |m, f| m.max(f.abs()));
        assert!(
            peak_after < 0.2 * slide.abs(),
            "force after the stop {peak_after}"
        );
        let i_settled = i_stop + 500;
        assert_eq!(
            sign_changes(&run.f[i_settled..], 1e-6 * fz),
            0,
            "flips after settling"
        );
        assert!(run.f[i_settled..].iter().all(|f| f.abs() < 0.01 * fz));
        // Spring-back after the stop is of the order of the carcass deflection F/c (mm).
        let x_max = run.x.iter().cloned().fold(f64::MIN, f64::max);
        let springback = x_max - run.x[n - 1];
        let (kx, _) = mf.slip_stiffness(fz, 0.0);
        let carcass = slide.abs() / (kx / mf.relaxation_lengths(fz, 0.0).kappa);
        assert!(
            springback < 2.0 * carcass,
            "spring-back {springback} m vs carcass {carcass} m"
        );
        // Stopping distance close to v²/(2 a) with the sliding deceleration (relaxation lag).
        let a = slide.abs() / mass;
        let closed = 1.0 / (2.0 * a);
        assert!((x_max / closed - 1.0).abs() < 0.25, "{x_max} vs {closed}");
    }
}
