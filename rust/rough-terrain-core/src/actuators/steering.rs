//! Front steering (section 3.2.1): the servo, the Ackermann linkage it drives, and the
//! open-loop step-steer command of the turning maneuver (section 4.2.2, figure 4.3).
//!
//! Angles follow the vehicle frame (ISO 8855: x forward, y left, z up): a positive steer angle
//! turns the robot to the left. The *steer angle* δ is that of the virtual centre wheel in the
//! middle of the front axle (the bicycle-model angle, the thesis's θ_steer); the linkage sets
//! the two road wheels from it.
//!
//! All functions are pure and allocation-free, meant to be called inside the vehicle's
//! integrator. The servo is written as a continuous-time rate [`servo_rate`], so the steer angle
//! is one state of the vehicle (its 15th degree of freedom) and goes through the same integrator
//! as the rest.

use crate::params::{GeometryParams, SteeringParams};

/// Road-wheel steer angles of the two front wheels, rad, positive to the left.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg(test)]
pub struct FrontWheelAngles {
    /// Steer angle of the front left wheel, rad.
    pub left: f64,
    /// Steer angle of the front right wheel, rad.
    pub right: f64,
}

/// Exact Ackermann angles of the front wheels for a centre-wheel steer angle `delta` (rad).
///
/// Geometry: the rear axle lies on x = 0, the front axle on x = L (wheelbase), the front wheels
/// at y = ±T/2 (track). Ideal Ackermann steering puts every wheel's axle line through one turn
/// centre on the rear-axle line, at y = R = L / tan δ. The left wheel then has
/// tan δ_L = L / (R - T/2) and the right wheel tan δ_R = L / (R + T/2). Multiplying numerator and
/// denominator by sin δ (a positive scale for |δ| < π/2 once the sign sits in the numerator):
///
/// δ_L = atan2(L sin δ, L cos δ - (T/2) sin δ),  δ_R = atan2(L sin δ, L cos δ + (T/2) sin δ),
///
/// which has no division, gives 0 at δ = 0, is odd in δ with the wheels swapped
/// (δ_L(-δ) = -δ_R(δ)), and stays continuous when the inner wheel passes 90° (tan δ = 2L/T,
/// about 64° at the default geometry). Domain: |δ| < π/2.
///
/// For a left turn (δ > 0) the left wheel is the inner one and steers more.
#[inline]
#[cfg(test)]
pub fn ackermann_angles(delta: f64, geometry: &GeometryParams) -> FrontWheelAngles {
    let l = geometry.wheelbase;
    let half_track = 0.5 * geometry.track;
    let (s, c) = crate::numerics::fastmath::sin_cos(delta);
    let y = l * s;
    FrontWheelAngles {
        left: y.atan2(l * c - half_track * s),
        right: y.atan2(l * c + half_track * s),
    }
}

/// The Ackermann linkage in the form the integrator needs: for each front wheel its steer
/// angle's (sin, cos) and the derivative of the angle with respect to `delta`, without any
/// inverse trigonometric call.
///
/// From [`ackermann_angles`], δ_L = atan2(y, x_L) with y = L sin δ and x_L = L cos δ - (T/2) sin δ
/// (x_R with +T/2): so sin δ_L = y/ρ_L, cos δ_L = x_L/ρ_L (ρ_L = √(x_L² + y²)) and, since
/// x y' - y x' = L², dδ_L/dδ = L²/ρ_L². Returns ([sin, cos, dδ/dδ] left, [..] right).
#[inline]
pub fn ackermann_direction_cosines(delta: f64, geometry: &GeometryParams) -> ([f64; 3], [f64; 3]) {
    let l = geometry.wheelbase;
    let half_track = 0.5 * geometry.track;
    let (s, c) = crate::numerics::fastmath::sin_cos(delta);
    let y = l * s;
    let wheel = |x: f64| {
        let rho2 = x * x + y * y;
        let inv = 1.0 / rho2.sqrt();
        [y * inv, x * inv, l * l / rho2]
    };
    (wheel(l * c - half_track * s), wheel(l * c + half_track * s))
}

/// Kinematic (zero-slip) path curvature of the rear-axle midpoint, 1/m: κ = tan δ / L.
/// Positive for a left turn; 0 for δ = 0. Domain: |δ| < π/2.
#[inline]
#[cfg(test)]
pub fn kinematic_curvature(delta: f64, geometry: &GeometryParams) -> f64 {
    delta.tan() / geometry.wheelbase
}

/// Kinematic (zero-slip) turn radius of the rear-axle midpoint, m: R = L / tan δ, signed
/// (positive: turn centre on the left). Returns `f64::INFINITY` (with the sign of `delta`) for
/// δ = ±0, so a straight path has no division by zero. Any other body point at a distance x
/// ahead of the rear axle turns on the radius sqrt(R² + x²) about the same centre.
#[inline]
pub fn kinematic_turn_radius(delta: f64, geometry: &GeometryParams) -> f64 {
    if delta == 0.0 {
        return f64::INFINITY.copysign(delta);
    }
    geometry.wheelbase / delta.tan()
}

/// The servo command clipped to the mechanical range [-max_angle, max_angle], rad.
#[inline]
pub fn clip_steer_command(command: f64, params: &SteeringParams) -> f64 {
    command.clamp(-params.max_angle, params.max_angle)
}

/// Maps a normalised transmitter command u ∈ [-1, 1] (clipped) to a servo angle command,
/// rad: u · max_angle.
#[inline]
pub fn steer_command_from_normalized(u: f64, params: &SteeringParams) -> f64 {
    u.clamp(-1.0, 1.0) * params.max_angle
}

/// Servo angular rate dθ/dt, rad/s, for the actual centre-wheel angle `angle` (rad) and the
/// commanded angle `command` (rad, clipped to ±max_angle).
///
/// Model: a position servo as a first-order lag with time constant τ = `servo_time_constant`
/// whose speed is limited to ±`servo_rate_limit` (the servo motor's top speed):
///
/// dθ/dt = clamp((clip(command) - θ) / τ, -rate_limit, rate_limit).
///
/// Far from the target the servo slews at the rate limit; within τ·rate_limit of it the
/// response is exponential. The right-hand side is Lipschitz (constant 1/τ), so explicit
/// integrators handle it; the stiffness 1/τ is 25 1/s at the defaults. The thesis states only
/// that "the servo attains that position" (section 3.2.1); the lag and the rate limit are the
/// documented ASSUMPTIONs of [`SteeringParams`].
#[inline]
pub fn servo_rate(angle: f64, command: f64, params: &SteeringParams) -> f64 {
    let target = clip_steer_command(command, params);
    ((target - angle) / params.servo_time_constant)
        .clamp(-params.servo_rate_limit, params.servo_rate_limit)
}

/// Exact solution of [`servo_rate`] over a time `dt` (s) under a constant `command`: the angle
/// after `dt` starting from `angle`, rad.
///
/// With error e = clip(command) - θ, τ the time constant and r the rate limit: while
/// |e| > τ r the servo slews at r, reaching |e| = τ r after t₁ = (|e₀| - τ r) / r; after that
/// e(t) = sign(e₀) τ r exp(-(t - t₁)/τ). If |e₀| ≤ τ r from the start, e(t) = e₀ exp(-t/τ).
/// Useful when the servo is stepped apart from the vehicle's integrator (e.g. at a coarse
/// control rate) and as the reference for tests.
#[cfg(test)]
pub fn servo_step_exact(angle: f64, command: f64, dt: f64, params: &SteeringParams) -> f64 {
    let target = clip_steer_command(command, params);
    let tau = params.servo_time_constant;
    let r = params.servo_rate_limit;
    let e0 = target - angle;
    let knee = tau * r;
    let (e_knee, t_left) = if e0.abs() > knee {
        let t1 = (e0.abs() - knee) / r;
        if dt <= t1 {
            return angle + e0.signum() * r * dt;
        }
        (e0.signum() * knee, dt - t1)
    } else {
        (e0, dt)
    };
    target - e_knee * (-t_left / tau).exp()
}

/// Smooth unit step: 0 before `t0`, 3s² - 2s³ with s = (t - t0)/rise over the rise, 1 after.
/// A zero (or negative) rise time gives a sharp step, 1 from `t0` on.
#[inline]
fn smooth_unit_step(t: f64, t0: f64, rise: f64) -> f64 {
    if rise <= 0.0 {
        return if t >= t0 { 1.0 } else { 0.0 };
    }
    let s = ((t - t0) / rise).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Derivative of [`smooth_unit_step`] with respect to t, 1/s (0 for a sharp step).
#[inline]
#[cfg(test)]
fn smooth_unit_step_rate(t: f64, t0: f64, rise: f64) -> f64 {
    if rise <= 0.0 {
        return 0.0;
    }
    let s = (t - t0) / rise;
    if !(0.0..=1.0).contains(&s) {
        return 0.0;
    }
    6.0 * s * (1.0 - s) / rise
}

/// The open-loop steering command of the constant-speed turn (section 4.2.2, figure 4.3), rad.
///
/// The thesis steps the front wheels' angle "to the max angle θ_max for fixed time" with "a
/// cubic approximation to a step function". That is ADAMS's `STEP` function (the DCF files
/// of Appendix C drive ADAMS/Car), the cubic 3s² - 2s³ of s ∈ [0, 1], which joins the constant
/// levels with zero slope. Figure 4.3 itself is not reproduced in the text, so its timing is
/// parametrised here:
///
/// - 0 for t ≤ `t_start`;
/// - rise θ_max (3s² - 2s³), s = (t - t_start) / `rise_time`, for `rise_time` seconds;
/// - hold θ_max for `hold_time` seconds;
/// - return to 0 with the mirrored cubic over another `rise_time` (the "fixed time" of the
///   turn ends); pass `hold_time = f64::INFINITY` to hold θ_max for ever (no return).
///
/// The command is continuous with a continuous first derivative (zero slope at every joint;
/// peak slope 1.5 θ_max / rise_time mid-rise); its derivative is [`step_steer_command_rate`].
/// A negative `hold_time` counts as 0; `rise_time ≤ 0` gives sharp steps. `theta_max` may be
/// negative (a right turn); clip it with [`clip_steer_command`] if it may exceed the servo range.
#[inline]
pub fn step_steer_command(
    t: f64,
    theta_max: f64,
    t_start: f64,
    rise_time: f64,
    hold_time: f64,
) -> f64 {
    let t_fall = t_start + rise_time.max(0.0) + hold_time.max(0.0);
    theta_max * (smooth_unit_step(t, t_start, rise_time) - smooth_unit_step(t, t_fall, rise_time))
}

/// Time derivative of [`step_steer_command`], rad/s (same arguments).
#[inline]
#[cfg(test)]
pub fn step_steer_command_rate(
    t: f64,
    theta_max: f64,
    t_start: f64,
    rise_time: f64,
    hold_time: f64,
) -> f64 {
    let t_fall = t_start + rise_time.max(0.0) + hold_time.max(0.0);
    theta_max
        * (smooth_unit_step_rate(t, t_start, rise_time)
            - smooth_unit_step_rate(t, t_fall, rise_time))
}

#[cfg(test)]
mod tests {

    #[test]
    fn direction_cosines_match_the_angles_and_their_derivative() {
        let g = GeometryParams::default();
        for &d in &[-0.6, -0.2, -1e-3, 0.0, 1e-3, 0.3, 0.7] {
            let a = ackermann_angles(d, &g);
            let (l, r) = ackermann_direction_cosines(d, &g);
            let h = 1e-6;
            let (ap, am) = (ackermann_angles(d + h, &g), ackermann_angles(d - h, &g));
            for (w, angle, rate) in [
                (l, a.left, (ap.left - am.left) / (2.0 * h)),
                (r, a.right, (ap.right - am.right) / (2.0 * h)),
            ] {
                assert!((w[0] - angle.sin()).abs() < 1e-14 && (w[1] - angle.cos()).abs() < 1e-14);
                assert!((w[2] - rate).abs() < 1e-8, "{} vs {rate}", w[2]);
            }
        }
    }
    use super::*;

    fn geometry() -> GeometryParams {
        GeometryParams::default()
    }

    /// Intersection of the two front wheels' axle lines, found by solving the 2x2 system of the
    /// two lines (independent of the closed form in `ackermann_angles`).
    fn axle_lines_intersection(a: FrontWheelAngles, g: &GeometryParams) -> (f64, f64) {
        // Wheel i at p_i = (L, y_i) heading (cos d_i, sin d_i); its axle line is
        // p_i + s_i (-sin d_i, cos d_i). Solve p_l + s_l n_l = p_r + s_r n_r.
        let (l, h) = (g.wheelbase, 0.5 * g.track);
        let nl = (-a.left.sin(), a.left.cos());
        let nr = (-a.right.sin(), a.right.cos());
        // s_l nl - s_r nr = p_r - p_l = (0, -T)
        let (bx, by) = (0.0, -2.0 * h);
        let det = nl.0 * (-nr.1) - (-nr.0) * nl.1;
        let sl = (bx * (-nr.1) - (-nr.0) * by) / det;
        (l + sl * nl.0, h + sl * nl.1)
    }

    #[test]
    fn axle_lines_meet_on_the_rear_axle_at_the_kinematic_radius() {
        let g = geometry();
        for &delta in &[0.02, 0.1, 0.3, 0.45, 0.9, -0.05, -0.3, -0.45] {
            let a = ackermann_angles(delta, &g);
            let (x, y) = axle_lines_intersection(a, &g);
            assert!(x.abs() < 1e-12, "delta {delta}: intersection x = {x}");
            let r = kinematic_turn_radius(delta, &g);
            assert!(
                (y - r).abs() < 1e-12 * r.abs().max(1.0),
                "delta {delta}: y {y} vs R {r}"
            );
            // The virtual centre wheel's axle line passes through the same point.
            assert!((g.wheelbase / delta.tan() - y).abs() < 1e-12 * y.abs().max(1.0));
        }
    }

    #[test]
    fn inner_wheel_steers_more_and_signs_are_iso() {
        let g = geometry();
        let a = ackermann_angles(0.3, &g);
        assert!(a.left > 0.3 && 0.3 > a.right && a.right > 0.0, "{a:?}");
        let b = ackermann_angles(-0.3, &g);
        assert_eq!(b.left, -a.right);
        assert_eq!(b.right, -a.left);
        assert!(kinematic_curvature(0.3, &g) > 0.0 && kinematic_turn_radius(-0.3, &g) < 0.0);
    }

    #[test]
    fn zero_steer_and_small_angle_limit() {
        let g = geometry();
        let a = ackermann_angles(0.0, &g);
        assert_eq!((a.left, a.right), (0.0, 0.0));
        assert_eq!(kinematic_curvature(0.0, &g), 0.0);
        assert_eq!(kinematic_turn_radius(0.0, &g), f64::INFINITY);
        assert_eq!(kinematic_turn_radius(-0.0, &g), f64::NEG_INFINITY);
        // Series: tan d_L = d (1 + T d / 2L + ...), so d_L - d_R = T d^2 / L + O(d^3),
        // and (d_L + d_R)/2 = d + O(d^3).
        let d = 1e-3;
        let a = ackermann_angles(d, &g);
        let expected = g.track * d * d / g.wheelbase;
        assert!(((a.left - a.right) / expected - 1.0).abs() < 1e-3, "{a:?}");
        assert!((0.5 * (a.left + a.right) - d).abs() < 1e-8);
    }

    #[test]
    fn inner_wheel_passes_ninety_degrees_continuously() {
        let g = geometry();
        let crit = (2.0 * g.wheelbase / g.track).atan();
        let below = ackermann_angles(crit - 1e-9, &g).left;
        let at = ackermann_angles(crit, &g).left;
        let above = ackermann_angles(crit + 1e-9, &g).left;
        assert!((at - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!(below < at && at < above && above - below < 1e-8);
    }

    fn rk4(angle: f64, command: f64, dt: f64, p: &SteeringParams) -> f64 {
        let k1 = servo_rate(angle, command, p);
        let k2 = servo_rate(angle + 0.5 * dt * k1, command, p);
        let k3 = servo_rate(angle + 0.5 * dt * k2, command, p);
        let k4 = servo_rate(angle + dt * k3, command, p);
        angle + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    }

    #[test]
    fn servo_respects_rate_limit_and_settles_to_the_command() {
        let p = SteeringParams::default();
        let dt = 1e-3;
        let cmd = 0.4;
        let mut theta = 0.0;
        let mut max_rate: f64 = 0.0;
        for n in 1..=1000 {
            let next = rk4(theta, cmd, dt, &p);
            max_rate = max_rate.max((next - theta).abs() / dt);
            theta = next;
            // Hand-derived: slewing at r until the error is tau r = 0.26 rad, i.e. for
            // (0.4 - 0.26) / 6.5 = 21.54 ms.
            if n == 20 {
                assert!((theta - 6.5 * 0.020).abs() < 1e-12, "{theta}");
            }
            // RK4 is only low-order accurate across the kink where the rate limit lets go
            // (about 5e-6 rad at 1 ms); the error then decays with the servo's lag.
            let exact = servo_step_exact(0.0, cmd, n as f64 * dt, &p);
            let tol = if n < 200 { 1e-5 } else { 1e-7 };
            assert!(
                (theta - exact).abs() < tol,
                "step {n}: rk4 {theta} vs exact {exact}"
            );
        }
        assert!(max_rate <= p.servo_rate_limit * (1.0 + 1e-12), "{max_rate}");
        assert!(max_rate > 0.99 * p.servo_rate_limit);
        assert!((theta - cmd).abs() < 1e-9, "{theta}");
        // One time constant after the knee the error is tau r / e.
        let t = (cmd - 0.26) / 6.5 + p.servo_time_constant;
        let e = cmd - servo_step_exact(0.0, cmd, t, &p);
        assert!((e - 0.26 / std::f64::consts::E).abs() < 1e-12, "{e}");
    }

    #[test]
    fn servo_command_is_clipped_to_the_range() {
        let p = SteeringParams::default();
        let mut theta = 0.0;
        for _ in 0..2000 {
            theta = rk4(theta, -3.0, 1e-3, &p);
        }
        assert!((theta + p.max_angle).abs() < 1e-9, "{theta}");
        assert_eq!(steer_command_from_normalized(2.0, &p), p.max_angle);
        assert_eq!(steer_command_from_normalized(-0.5, &p), -0.5 * p.max_angle);
        // Small error: linear first-order response, no rate limit.
        assert!((servo_rate(0.0, 0.1, &p) - 0.1 / p.servo_time_constant).abs() < 1e-12);
    }

    #[test]
    fn step_steer_values_and_smoothness() {
        let (th, t0, rise, hold) = (0.45, 0.5, 0.2, 1.0);
        let f = |t: f64| step_steer_command(t, th, t0, rise, hold);
        let df = |t: f64| step_steer_command_rate(t, th, t0, rise, hold);
        assert_eq!(f(0.0), 0.0);
        assert_eq!(f(t0), 0.0);
        assert!((f(t0 + 0.5 * rise) - 0.5 * th).abs() < 1e-15);
        assert!((f(t0 + rise) - th).abs() < 1e-15);
        assert_eq!(f(t0 + rise + 0.5 * hold), th);
        assert!((f(t0 + rise + hold + 0.5 * rise) - 0.5 * th).abs() < 1e-12);
        assert_eq!(f(t0 + 2.0 * rise + hold + 1e-9), 0.0);
        // Peak slope of 3s^2 - 2s^3 is 1.5 at s = 1/2.
        assert!((df(t0 + 0.5 * rise) - 1.5 * th / rise).abs() < 1e-12);
        // Derivative continuous at every joint: one-sided difference quotients both ~ 0,
        // and the analytic rate matches central differences everywhere.
        let h = 1e-6;
        for &tj in &[t0, t0 + rise, t0 + rise + hold, t0 + 2.0 * rise + hold] {
            let left = (f(tj) - f(tj - h)) / h;
            let right = (f(tj + h) - f(tj)) / h;
            assert!(
                left.abs() < 1e-4 && right.abs() < 1e-4,
                "joint {tj}: {left} {right}"
            );
        }
        let mut t = 0.0;
        while t < 2.5 {
            let central = (f(t + h) - f(t - h)) / (2.0 * h);
            assert!(
                (central - df(t)).abs() < 1e-5,
                "t {t}: {central} vs {}",
                df(t)
            );
            t += 0.0123;
        }
        // Infinite hold: no return.
        assert_eq!(step_steer_command(100.0, th, t0, rise, f64::INFINITY), th);
        // Zero rise time: a sharp step.
        assert_eq!(step_steer_command(t0, th, t0, 0.0, 1.0), th);
        assert_eq!(step_steer_command(t0 - 1e-12, th, t0, 0.0, 1.0), 0.0);
    }
}
