//! Test-only reference evaluation of the tire: the straightforward implementation that
//! [`MagicFormula`] had before its hot path was optimised (coefficients combined on every call,
//! every term evaluated, libm `atan`/`sin`/`cos`/`tan`). The optimised evaluator is checked
//! against it over dense grids (tests at the end of this file).
//!
//! It follows the same documented model decisions as [`super::magic_formula`] and
//! [`super::transient`] (guards, E ≤ 1, load and camber ranges, combined-slip weights ≥ 0,
//! relaxation and low-speed treatment); only the arithmetic is organised differently.

use super::coefficients::Pac2002;
use super::magic_formula::{SlipInput, TireForces, EPSILON};
use super::transient::{
    ContactVelocity, SlipState, TransientParams, DAMPING_SLOPE_FLOOR, KAPPA_CAP, TAN_ALPHA_CAP,
    TAU_UNLOADED,
};
use crate::params::GRAVITY;

fn guard(x: f64) -> f64 {
    if x >= 0.0 {
        x + EPSILON
    } else {
        x - EPSILON
    }
}

fn nonzero(x: f64) -> f64 {
    if x.abs() >= EPSILON {
        x
    } else if x >= 0.0 {
        EPSILON
    } else {
        -EPSILON
    }
}

fn finite(x: f64) -> f64 {
    x.clamp(-f64::MAX, f64::MAX)
}

fn phi(bx: f64, e: f64) -> f64 {
    (1.0 - e) * bx + e * bx.atan()
}

fn cos_atan(x: f64) -> f64 {
    1.0 / (1.0 + x * x).sqrt()
}

fn sign(x: f64) -> f64 {
    if x >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

#[derive(Clone, Copy)]
struct Load {
    fz: f64,
    scale: f64,
    dfz: f64,
    gamma: f64,
}

#[derive(Clone, Copy)]
struct Curve {
    b: f64,
    c: f64,
    d: f64,
    e_pos: f64,
    e_neg: f64,
    sh: f64,
    sv: f64,
    k: f64,
}

impl Curve {
    fn e(&self, x: f64) -> f64 {
        if x >= 0.0 {
            self.e_pos
        } else {
            self.e_neg
        }
    }

    fn value(&self, slip: f64) -> f64 {
        let x = finite(slip + self.sh);
        self.d * (self.c * phi(finite(self.b * x), self.e(x)).atan()).sin() + self.sv
    }

    fn slope_ratio(&self, slip: f64) -> f64 {
        let x = finite(slip + self.sh);
        let bx = finite(self.b * x);
        let e = self.e(x);
        let p = phi(bx, e);
        (self.c * p.atan()).cos() / (1.0 + p * p) * (1.0 - e + e / (1.0 + bx * bx))
    }
}

fn load(c: &Pac2002, fz: f64, gamma: f64) -> Load {
    let fz0 = c.fnomin * c.lfzo;
    let fz_c = fz.min(c.fzmax);
    Load {
        fz: fz_c,
        scale: fz / fz_c,
        dfz: (fz_c - fz0) / fz0,
        gamma: gamma.clamp(c.cammin, c.cammax),
    }
}

fn curve_x(c: &Pac2002, l: &Load, shift: f64) -> Curve {
    let dfz = l.dfz;
    let gx = l.gamma * c.lgax;
    let cx = c.pcx1 * c.lcx;
    let mux = (c.pdx1 + c.pdx2 * dfz) * (1.0 - c.pdx3 * gx * gx) * c.lmux;
    let dx = mux * l.fz;
    let e0 = (c.pex1 + c.pex2 * dfz + c.pex3 * dfz * dfz) * c.lex;
    let kx = l.fz * (c.pkx1 + c.pkx2 * dfz) * (c.pkx3 * dfz).exp() * c.lkx;
    Curve {
        b: kx / guard(cx * dx),
        c: cx,
        d: dx,
        e_pos: (e0 * (1.0 - c.pex4)).min(1.0),
        e_neg: (e0 * (1.0 + c.pex4)).min(1.0),
        sh: (c.phx1 + c.phx2 * dfz) * c.lhx * shift,
        sv: l.fz * (c.pvx1 + c.pvx2 * dfz) * c.lvx * c.lmux * shift,
        k: kx,
    }
}

fn curve_y(c: &Pac2002, l: &Load, shift: f64) -> (Curve, f64) {
    let fz0 = c.fnomin * c.lfzo;
    let dfz = l.dfz;
    let gy = l.gamma * c.lgay;
    let cy = c.pcy1 * c.lcy;
    let muy = (c.pdy1 + c.pdy2 * dfz) * (1.0 - c.pdy3 * gy * gy) * c.lmuy;
    let dy = muy * l.fz;
    let e0 = (c.pey1 + c.pey2 * dfz) * c.ley;
    let ecam = c.pey3 + c.pey4 * gy;
    let ky = c.pky1
        * fz0
        * (2.0 * (l.fz / (c.pky2 * fz0)).atan()).sin()
        * (1.0 - c.pky3 * gy.abs())
        * c.lky;
    let curve = Curve {
        b: ky / guard(cy * dy),
        c: cy,
        d: dy,
        e_pos: (e0 * (1.0 - ecam)).min(1.0),
        e_neg: (e0 * (1.0 + ecam)).min(1.0),
        sh: ((c.phy1 + c.phy2 * dfz) * c.lhy + c.phy3 * gy) * shift,
        sv: l.fz
            * ((c.pvy1 + c.pvy2 * dfz) * c.lvy + (c.pvy3 + c.pvy4 * dfz) * gy)
            * c.lmuy
            * shift,
        k: ky,
    };
    (curve, muy)
}

#[allow(clippy::too_many_arguments)]
fn evaluate_with(
    c: &Pac2002,
    l: &Load,
    x: &Curve,
    y: &Curve,
    muy: f64,
    kappa: f64,
    ta: f64,
    dir: f64,
) -> TireForces {
    let fz0 = c.fnomin * c.lfzo;
    let dfz = l.dfz;
    let cos_alpha = cos_atan(ta);
    let fx0 = x.value(kappa);
    let fy0 = y.value(ta);

    let bxa = c.rbx1 * cos_atan(c.rbx2 * kappa) * c.lxal;
    let exa = (c.rex1 + c.rex2 * dfz).min(1.0);
    let wxa = |s: f64| (c.rcx1 * phi(finite(bxa * s), exa).atan()).cos();
    let gxa = (wxa(finite(ta + c.rhx1)) / nonzero(wxa(c.rhx1))).max(0.0);
    let fx = gxa * fx0;

    let byk = c.rby1 * cos_atan(c.rby2 * finite(ta - c.rby3)) * c.lyka;
    let eyk = (c.rey1 + c.rey2 * dfz).min(1.0);
    let shyk = c.rhy1 + c.rhy2 * dfz;
    let wyk = |s: f64| (c.rcy1 * phi(finite(byk * s), eyk).atan()).cos();
    let gyk = (wyk(finite(kappa + shyk)) / nonzero(wyk(shyk))).max(0.0);
    let dvyk = muy * l.fz * (c.rvy1 + c.rvy2 * dfz + c.rvy3 * l.gamma) * cos_atan(c.rvy4 * ta);
    let svyk = dvyk * (c.rvy5 * (c.rvy6 * kappa).atan()).sin() * c.lvyka;
    let fy = gyk * fy0 + svyk;

    let gz = l.gamma * c.lgaz;
    let r0 = c.unloaded_radius;
    let lky_lmuy = c.lky / nonzero(c.lmuy);
    let sht = c.qhz1 + c.qhz2 * dfz + (c.qhz3 + c.qhz4 * dfz) * gz;
    let alpha_t = finite(ta + sht);
    let bt = (c.qbz1 + c.qbz2 * dfz + c.qbz3 * dfz * dfz)
        * (1.0 + c.qbz4 * gz + c.qbz5 * gz.abs())
        * lky_lmuy;
    let ct = c.qcz1;
    let dt = l.fz
        * (c.qdz1 + c.qdz2 * dfz)
        * (1.0 + c.qdz3 * gz + c.qdz4 * gz * gz)
        * (r0 / fz0)
        * c.ltr
        * dir;
    let et0 = c.qez1 + c.qez2 * dfz + c.qez3 * dfz * dfz;
    let et_cam = (c.qez4 + c.qez5 * gz) * std::f64::consts::FRAC_2_PI;
    let trail = |s: f64| {
        let bs = finite(bt * s);
        let et = (et0 * (1.0 + et_cam * (bs * ct).atan())).min(1.0);
        dt * (ct * phi(bs, et).atan()).cos() * cos_alpha
    };
    let alpha_r = finite(ta + y.sh + y.sv / guard(y.k));
    let br = c.qbz9 * lky_lmuy + c.qbz10 * y.b * y.c;
    let dr = l.fz
        * ((c.qdz6 + c.qdz7 * dfz) * c.lres + (c.qdz8 + c.qdz9 * dfz) * gz)
        * r0
        * c.lmuy
        * dir;
    let kx_ky_kappa = finite(x.k / guard(y.k) * kappa);
    let alpha_t_eq = finite((alpha_t * alpha_t + kx_ky_kappa * kx_ky_kappa).sqrt()) * sign(alpha_t);
    let alpha_r_eq = finite((alpha_r * alpha_r + kx_ky_kappa * kx_ky_kappa).sqrt()) * sign(alpha_r);
    let mzr = dr * cos_atan(finite(br * alpha_r_eq)) * cos_alpha;
    let s = r0 * (c.ssz1 + c.ssz2 * fy / fz0 + (c.ssz3 + c.ssz4 * dfz) * l.gamma) * c.ls;
    let mz = -trail(alpha_t_eq) * (fy - svyk) + mzr + s * fx;

    TireForces {
        fx: fx * l.scale,
        fy: fy * l.scale,
        mz: mz * l.scale,
    }
}

/// The reference of [`super::MagicFormula::evaluate`].
pub(crate) fn evaluate(c: &Pac2002, input: &SlipInput) -> TireForces {
    if input.fz.is_nan() || input.fz <= 0.0 {
        return TireForces::default();
    }
    let l = load(c, input.fz, input.gamma);
    let dir = input.rolling.clamp(-1.0, 1.0);
    let x = curve_x(c, &l, dir.abs());
    let (y, muy) = curve_y(c, &l, dir.abs());
    evaluate_with(c, &l, &x, &y, muy, input.kappa, input.tan_alpha, dir)
}

/// The reference of [`super::MagicFormula::forces`].
pub(crate) fn forces(c: &Pac2002, fz: f64, kappa: f64, alpha: f64, gamma: f64) -> TireForces {
    evaluate(
        c,
        &SlipInput {
            fz,
            kappa,
            tan_alpha: alpha.tan(),
            gamma,
            rolling: 1.0,
        },
    )
}

/// Reference relaxation lengths (σκ, σα) at a load.
fn relaxation_at(c: &Pac2002, l: &Load) -> (f64, f64) {
    let fz0 = c.fnomin * c.lfzo;
    let sk =
        (c.ptx1 + c.ptx2 * l.dfz) * (-c.ptx3 * l.dfz).exp() * c.lsgkp * c.unloaded_radius * l.fz
            / c.fnomin;
    let sa = c.pty1
        * (2.0 * (l.fz / (c.pty2 * fz0)).atan()).sin()
        * (1.0 - c.pky3 * (l.gamma * c.lgay).abs())
        * c.unloaded_radius
        * c.lfzo
        * c.lsgal;
    (sk, sa)
}

/// The reference of the transient evaluation: (forces, effective slip, slip-state rate).
pub(crate) fn transient(
    c: &Pac2002,
    tp: &TransientParams,
    state: &SlipState,
    fz: f64,
    gamma: f64,
    vel: &ContactVelocity,
) -> (TireForces, SlipState, SlipState) {
    if fz.is_nan() || fz <= 0.0 {
        let rate = SlipState {
            kappa: -state.kappa / TAU_UNLOADED,
            tan_alpha: -state.tan_alpha / TAU_UNLOADED,
        };
        return (TireForces::default(), *state, rate);
    }
    let l = load(c, fz, gamma);
    let r = vel.vx.abs() / c.vxlow;
    let w = if r < 1.0 {
        0.5 * (1.0 + (std::f64::consts::PI * r).cos())
    } else {
        0.0
    };
    let shift = 1.0 - w;
    let x = curve_x(c, &l, shift);
    let (y, muy) = curve_y(c, &l, shift);
    let (sigma_k, sigma_a) = relaxation_at(c, &l);
    let rx = x.slope_ratio(state.kappa).min(1.0);
    let ry = y.slope_ratio(state.tan_alpha).min(1.0);

    let vrx = vel.vx.abs().max(vel.vsx.abs() / KAPPA_CAP);
    let vry = vel.vx.abs().max(vel.vsy.abs() / TAN_ALPHA_CAP);
    let tau = tp.min_relaxation_time;
    let sk = (sigma_k * rx).max(vrx * tau).max(EPSILON);
    let sa = (sigma_a * ry).max(vry * tau).max(EPSILON);
    let rate = SlipState {
        kappa: (-vel.vsx - vrx * state.kappa) / sk,
        tan_alpha: (vel.vsy - vry * state.tan_alpha) / sa,
    };

    let mut slip = *state;
    if w > 0.0 && tp.damping_ratio > 0.0 {
        let mass = l.fz / GRAVITY;
        let zeta2 = 2.0 * tp.damping_ratio;
        let dx = zeta2 * (mass / (x.k.abs() * sigma_k.max(EPSILON)).max(EPSILON)).sqrt()
            / rx.max(DAMPING_SLOPE_FLOOR)
            * x.k.signum();
        let dy = zeta2 * (mass / (y.k.abs() * sigma_a.max(EPSILON)).max(EPSILON)).sqrt()
            / ry.max(DAMPING_SLOPE_FLOOR)
            * y.k.signum();
        slip = SlipState {
            kappa: (state.kappa - w * dx * vel.vsx).clamp(-KAPPA_CAP, KAPPA_CAP),
            tan_alpha: (state.tan_alpha - w * dy * vel.vsy).clamp(-TAN_ALPHA_CAP, TAN_ALPHA_CAP),
        };
    }
    let rolling = vel.vx.signum() * shift;
    let forces = evaluate_with(c, &l, &x, &y, muy, slip.kappa, slip.tan_alpha, rolling);
    (forces, slip, rate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::tire::MagicFormula;

    /// The sets compared: the robot tire and the unscaled sedan (other load and length scales,
    /// LFZO ≠ 1).
    fn sets() -> Vec<MagicFormula> {
        vec![
            MagicFormula::for_robot(&RobotParams::default()).unwrap(),
            MagicFormula::new(Pac2002::sedan()).unwrap(),
        ]
    }

    /// Largest error of `a` against the reference `b`, relative to max(|b|, scale).
    fn err(a: f64, b: f64, scale: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        (a - b).abs() / b.abs().max(scale)
    }

    fn forces_err(a: &TireForces, b: &TireForces, fz: f64, r0: f64) -> f64 {
        err(a.fx, b.fx, fz)
            .max(err(a.fy, b.fy, fz))
            .max(err(a.mz, b.mz, fz * r0))
    }

    #[test]
    fn evaluate_matches_the_reference_on_a_dense_grid() {
        let kappas = [
            -1e3, -3.0, -1.0, -0.6, -0.2, -0.13, -0.07, -0.02, -1e-3, -1e-7, 0.0, 2e-6, 0.004,
            0.03, 0.09, 0.25, 0.7, 1.0, 4.0,
        ];
        let angles_deg = [
            -89.9, -80.0, -60.0, -35.0, -12.0, -4.0, -0.7, -1e-4, 0.0, 0.3, 2.0, 7.0, 20.0, 45.0,
            70.0, 85.0, 89.0,
        ];
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for mf in sets() {
            let c = mf.coefficients().clone();
            let fz0 = mf.nominal_load();
            for load in [1e-3, 0.2, 1.0, 1.6, 2.4, 4.0] {
                let fz = load * fz0;
                for gamma in [-0.3, 0.0, 0.02, 0.2] {
                    for rolling in [-1.0, -0.35, 0.0, 1.0] {
                        for &kappa in &kappas {
                            for &deg in &angles_deg {
                                let input = SlipInput {
                                    fz,
                                    kappa,
                                    tan_alpha: f64::tan(deg * std::f64::consts::PI / 180.0),
                                    gamma,
                                    rolling,
                                };
                                let a = mf.evaluate(&input);
                                let b = evaluate(&c, &input);
                                let e = forces_err(&a, &b, fz, c.unloaded_radius);
                                assert!(e < 1e-9, "{input:?}: {a:?} vs reference {b:?}");
                                worst = worst.max(e);
                                n += 1;
                            }
                        }
                    }
                }
            }
        }
        eprintln!("evaluate: {n} points, worst error {worst:e} (of max(|F|, Fz))");
    }

    #[test]
    fn forces_match_the_reference() {
        let mut worst: f64 = 0.0;
        for mf in sets() {
            let c = mf.coefficients().clone();
            let fz = mf.nominal_load() * 1.3;
            for i in -200..=200 {
                let alpha = 1.57 * i as f64 / 200.0;
                for kappa in [-1.0, -0.1, 0.0, 0.05, 0.5] {
                    let a = mf.forces(fz, kappa, alpha, 0.03);
                    let b = forces(&c, fz, kappa, alpha, 0.03);
                    let e = forces_err(&a, &b, fz, c.unloaded_radius);
                    assert!(e < 1e-9, "alpha {alpha} kappa {kappa}: {a:?} vs {b:?}");
                    worst = worst.max(e);
                }
            }
        }
        eprintln!("forces: worst error {worst:e}");
    }

    #[test]
    fn transient_matches_the_reference_on_state_and_velocity_grids() {
        // Speeds on both sides of zero and of VXLOW (0.42 m/s for the robot, 1 m/s for the
        // sedan), slip velocities up to spinning, states up to their caps.
        let vxs = [-3.0, -0.2, -1e-6, 0.0, 0.05, 0.3, 0.421, 0.9, 12.0];
        let vsxs = [-6.0, -0.02, 0.0, 0.3, 3.0];
        let vsys = [-2.0, -0.1, 0.0, 0.02];
        let kappas = [-1.0, -0.3, -0.05, 0.0, 0.02, 0.15, 1.0];
        let tans = [-5.67, -1.0, -0.01, 0.0, 0.03, 0.4, 2.0];
        let mut worst_f: f64 = 0.0;
        let mut worst_s: f64 = 0.0;
        let mut worst_r: f64 = 0.0;
        let mut n = 0;
        for mf in sets() {
            let c = mf.coefficients().clone();
            let tp = *mf.transient_params();
            let fz0 = mf.nominal_load();
            for load in [0.05, 1.0, 2.0, 3.5] {
                let fz = load * fz0;
                for gamma in [-0.15, 0.04] {
                    for &vx in &vxs {
                        for &vsx in &vsxs {
                            for &vsy in &vsys {
                                let vel = ContactVelocity { vx, vsx, vsy };
                                for &kappa in &kappas {
                                    for &tan_alpha in &tans {
                                        let st = SlipState { kappa, tan_alpha };
                                        let (f, r) = mf.transient(&st, fz, gamma, &vel);
                                        let s = mf.effective_slip(&st, fz, gamma, &vel);
                                        let (rf, rs, rr) = transient(&c, &tp, &st, fz, gamma, &vel);
                                        let ef = forces_err(&f, &rf, fz, c.unloaded_radius);
                                        let es = err(s.kappa, rs.kappa, 1.0).max(err(
                                            s.tan_alpha,
                                            rs.tan_alpha,
                                            1.0,
                                        ));
                                        let er = err(r.kappa, rr.kappa, 1.0).max(err(
                                            r.tan_alpha,
                                            rr.tan_alpha,
                                            1.0,
                                        ));
                                        assert!(
                                            ef < 1e-9 && es < 1e-9 && er < 1e-9,
                                            "{st:?} {vel:?} fz {fz} gamma {gamma}: \
                                             {f:?} {s:?} {r:?} vs {rf:?} {rs:?} {rr:?}"
                                        );
                                        worst_f = worst_f.max(ef);
                                        worst_s = worst_s.max(es);
                                        worst_r = worst_r.max(er);
                                        n += 1;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        eprintln!(
            "transient: {n} points, worst errors forces {worst_f:e}, slip {worst_s:e}, \
             rate {worst_r:e}"
        );
    }
}
