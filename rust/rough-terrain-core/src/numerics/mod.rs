//! General numerics with no physics of their own, used across the crate (rapier's `utils`):
//!
//! - `fastmath`: branch-free arctangent, sine, cosine and arcsine in plain f64 arithmetic, for
//!   the tire's hot path, the steering linkage and the wheels' camber;
//! - `random`: uniform and normal draws from a caller-owned generator, for the terrain
//!   generators, the domain randomisation and the observation noise;
//! - [`unresolved_slope`]: the stiff part of a dissipative term, for the drivetrain's brake and
//!   the suspension damper;
//! - [`wrap_angle`]: angles into (-π, π], for headings.
//!
//! Nothing here depends on another module of the crate.

pub(crate) mod fastmath;
mod random;

pub(crate) use random::{
    standard_normal, standard_normal_pair, uniform_in, unit_from_word, unit_uniform,
};

/// The part of a dissipative slope c (N·s/m or N·m·s/rad, on a DOF of mass or inertia `mass`)
/// that an explicit step of `h` cannot resolve: c - mass / h where c exceeds mass / h, else 0
/// (and 0 for h = 0, the continuous-time law).
///
/// The stiff dissipative terms (the wheel-lock brake, the suspension damper at speed) take this
/// part at the end of the step, the linearly implicit Euler step of that part alone, with h
/// the scheme's horizon (`vehicle::Integrator::horizon`): the DOF's mass becomes mass + h·c_x
/// with the full force on the right-hand side. The mode's rate is then
/// (mass / h + c_x) / (mass + h c_x) = 1 / h, inside every scheme's stability limit (the
/// midpoint rule, h = dt: amplification 1/2 per step; Adams-Bashforth 2, h = 2 dt: roots 0.64
/// and -0.39), and below the threshold nothing changes.
#[inline]
pub(crate) fn unresolved_slope(slope: f64, mass: f64, h: f64) -> f64 {
    if h > 0.0 {
        (slope - mass / h).max(0.0)
    } else {
        0.0
    }
}

/// `a` wrapped into (-π, π].
#[inline]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - (a / t).round() * t;
    if w <= -std::f64::consts::PI {
        w + t
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_stays_in_range() {
        for k in -50..50 {
            let a = k as f64 * 0.37;
            let w = wrap_angle(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert!(
                ((a - w) / std::f64::consts::TAU - ((a - w) / std::f64::consts::TAU).round()).abs()
                    < 1e-12
            );
        }
        assert_eq!(wrap_angle(-std::f64::consts::PI), std::f64::consts::PI);
    }

    #[test]
    fn unresolved_slope_is_the_excess_over_mass_per_horizon() {
        assert_eq!(unresolved_slope(100.0, 1.0, 0.002), 0.0);
        assert_eq!(unresolved_slope(700.0, 1.0, 0.002), 200.0);
        assert_eq!(unresolved_slope(700.0, 1.0, 0.0), 0.0);
    }
}
