//! The steady-state Magic Formula 5.2 (PAC2002): pure and combined slip, Fx, Fy, Mz.
//!
//! Equations: MF 5.2 as the PAC2002 documentation and Pacejka, *Tyre and Vehicle Dynamics*
//! (2006), ch. 4.3.2 write them, with the `.tir` coefficient names of [`Pac2002`]. Notation:
//! Fz0' = FNOMIN·LFZO, dfz = (Fz − Fz0')/Fz0', α* the lateral slip tan α, κ the slip ratio.
//!
//! Pure slip, for the longitudinal curve (the lateral one is alike, with its own coefficients):
//! F = D sin[C atan{B x − E (B x − atan(B x))}] + S_V, x = slip + S_H, B = K/(C D), with
//! D = μ Fz, K the slip stiffness (Kx = Fz (PKX1 + PKX2 dfz) e^{PKX3 dfz} LKX, Ky = PKY1 Fz0'
//! sin(2 atan(Fz/(PKY2 Fz0'))) (1 − PKY3 |γ|) LKY), E ≤ 1.
//! Combined slip: Fx = G_xα Fx0 and Fy = G_yκ Fy0 + S_Vyκ, the weights G = cos[C atan{B s −
//! E(B s − atan(B s))}] normalised to 1 at zero slip of the other kind.
//! Aligning moment: Mz = −t(α_t,eq) (Fy − S_Vyκ) + Mzr(α_r,eq) + s Fx, t the pneumatic trail and
//! Mzr the residual torque; at κ = 0 it is the pure-slip Mz0 = −t(α_t) Fy0 + Mzr(α_r).
//!
//! Decisions where the formulation leaves a choice (each for a stated reason):
//! - **Sign convention ISO-W** (TYDEX): κ = −Vsx/|Vcx| > 0 when driving; α* = Vcy/|Vcx|, so
//!   with PKY1 < 0, Fy < 0 for α > 0. Fy then opposes the lateral sliding velocity whatever the
//!   rolling direction, as it must (a tread element's lateral deflection grows as −Vcy·t
//!   whichever edge of the contact patch it enters at). The book's α* = tan α·sgn(Vcx) is
//!   meant with a flip of Fy for Vcx < 0 (MFeval does both), which cancels on the main term; we
//!   apply sgn(Vcx) only where it is physical: the pneumatic trail and the residual torque,
//!   whose lever arm changes side when the tire rolls backwards ([`SlipInput::rolling`]). The
//!   tire-fixed shifts are not mirrored for reverse rolling.
//! - **Lateral slip as tan α.** The input is α* = tan α (unbounded, exact for the transient
//!   model whose state is tan α′); cos α = 1/√(1 + α*²). The combined-slip equivalent slips
//!   are α_eq = √(α² + (Kx/Ky)² κ²)·sgn(α) (book eq. 4.E77-78), the form that is consistent
//!   with α* = tan α: the PAC2002 text's atan√(tan² α + ...) assumes an angle and would make the
//!   combined Mz at κ = 0 differ from the pure-slip Mz0 at large slip angles.
//! - **Divisions** use the MF documentation's guard: a force-sized denominator x (C·D, Ky)
//!   becomes x + ε·sgn(x), ε = [`EPSILON`] (sgn(0) = +1), so it never crosses or reaches zero;
//!   a dimensionless one (G0 of the combined-slip weights, LMUY) is replaced by ε·sgn(x) only
//!   when |x| < ε, so that it is not biased by ε.
//! - **No clamping of the slip or of the MF argument.** Large B·x saturate on their own; the
//!   product B·x is only kept finite (±f64::MAX) so that no ∞ − ∞ arises, which changes no
//! - **E ≤ 1** for every curvature factor, as the MF requires (E > 1 folds the curve back).
//! - **Combined-slip weights G_xα, G_yκ ≥ 0.** The book marks both weights "(> 0)" (Pacejka,
//!   *Tyre and Vehicle Dynamics*, eqs. 4.E51 and 4.E59, as MFeval and Chrono's `ChMFTire`
//!   annotate them), but with a shape factor RCX1 or RCY1 > 1 the cosine form crosses zero once
//!   C·atan(..) > π/2. For the sedan set (RCX1 = 1.2568) G_xα turns negative beyond α ≈ 24° at
//!   κ ≈ 0 and beyond α ≈ 81° at κ = −1: a locked wheel sliding sideways would then be pushed
//!   forwards. The weights are therefore limited to ≥ 0, the range the formula is stated for;
//!   inside it nothing changes.
//! - **Load range.** The load polynomials (PDX2, PEX3, PKX3 ...) are fitted up to FZMAX and
//!   diverge beyond (μx turns negative near 8 Fz0 for the sedan set). Above FZMAX the shape is
//!   held at FZMAX and Fx, Fy, Mz grow in proportion to Fz (constant friction coefficient).
//! - **Camber** is limited to [CAMMIN, CAMMAX], the fit range: its polynomials diverge too
//!   (PDY3 = −2.88 would give μy ×8 at 90°).
//! - **Fz ≤ 0** (or NaN) gives exactly zero forces and moment.
//! - Not modelled: Mx, My (the thesis neglects rolling resistance), turn slip, pressure terms.
//!
//! # Cost
//! Everything that depends on the coefficients only (products of coefficients and scaling
//! factors, 1/Fz0', flags for terms whose coefficients are zero) is computed once, in
//! [`MagicFormula::new`]; each evaluation computes the load terms once and shares them between
//! Fx, Fy, Mz, the combined-slip weights and the relaxation lengths. The six sine-form terms of
//! one evaluation (Fx0, Fy0, the numerators of G_xα and G_yκ, the pneumatic trail, S_Vyκ) are
//! evaluated as six lanes in lockstep with the branch-free arctangent, sine and cosine of
//! [`super::fastmath`] (a few ulp from libm), which the compiler vectorises; libm evaluates
//! such chains (atan → atan → sin) one call after the other. The weights' normalisations at
//! zero slip of the other kind have small bounded arguments and come from polynomials fitted
//! at construction (`EvenFit`, within 10⁻¹⁵). A `#[cfg(test)]` reference, the straightforward
//! libm evaluation (`reference.rs`), checks the whole evaluator on dense grids (within
//! 1.5·10⁻¹⁵ of max(|F|, Fz) for `evaluate`, 1.5·10⁻¹³ for `transient`); the independent
//! references of `tests/tire_reference.rs` and `tests/test_tire.py` check the equations.

use super::coefficients::Pac2002;
use super::transient::TransientParams;
use crate::error::Result;
use crate::numerics::fastmath;
use crate::params::RobotParams;

/// The ε of the guarded divisions (MF documentation value).
pub const EPSILON: f64 = 1e-6;

/// Forces and moment of the ground on the tire, in the ISO-W contact frame (x along the wheel
/// heading in the ground plane, z along the ground normal, up; y = z × x, to the left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TireForces {
    /// Longitudinal force, N.
    pub fx: f64,
    /// Lateral force, N.
    pub fy: f64,
    /// Aligning moment about z, N·m.
    pub mz: f64,
}

/// Operating point of one tire for [`MagicFormula::evaluate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipInput {
    /// Normal load, N (≤ 0: no contact).
    pub fz: f64,
    /// Longitudinal slip ratio κ = −Vsx/|Vcx| (ISO-W, > 0 driving).
    pub kappa: f64,
    /// Lateral slip tan α = Vcy/|Vcx| (ISO-W).
    pub tan_alpha: f64,
    /// Inclination (camber) angle to the ground normal, rad; limited to [CAMMIN, CAMMAX].
    pub gamma: f64,
    /// Signed rolling factor: +1 rolling forwards, −1 backwards, 0 standing. Its sign flips the
    /// pneumatic trail and the residual torque (their lever arm changes side with the rolling
    /// direction); its magnitude scales them and the curves' shifts S_H, S_V (ply steer,
    /// conicity: effects of rolling). The transient model ramps it through 0 at standstill, so
    /// that a standing tire carries no force at zero deflection and Mz is continuous across
    /// Vcx = 0. Steady-state use: ±1.
    pub rolling: f64,
}

impl Default for SlipInput {
    /// Zero load and slip, rolling forwards.
    fn default() -> Self {
        Self {
            fz: 0.0,
            kappa: 0.0,
            tan_alpha: 0.0,
            gamma: 0.0,
            rolling: 1.0,
        }
    }
}

/// A Magic Formula 5.2 tire: a validated [`Pac2002`] set plus the low-speed settings of the
/// transient model. Evaluation is pure and allocation-free.
#[derive(Debug, Clone, PartialEq)]
pub struct MagicFormula {
    coeffs: Pac2002,
    /// Coefficient products and flags derived from `coeffs`.
    pub(crate) d: Derived,
    pub(crate) transient: TransientParams,
}

/// What the evaluation needs from the coefficient set, combined once (see each field for the
/// product it holds; γ is the camber limited to its range, dfz the normalised load change).
/// Lists are coefficients of powers of dfz.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Derived {
    // Load.
    /// Fz0' = FNOMIN·LFZO and its inverse.
    pub fz0: f64,
    pub inv_fz0: f64,
    pub fzmax: f64,
    pub cammin: f64,
    pub cammax: f64,
    /// 1/VXLOW.
    pub inv_vxlow: f64,
    // Pure longitudinal curve.
    /// Cx = PCX1·LCX.
    pub cx: f64,
    /// μx = (PDX1 + PDX2 dfz)·LMUX·(1 − PDX3·LGAX²·γ²).
    pub mux: [f64; 2],
    pub mux_gg: f64,
    /// E0x = (PEX1 + PEX2 dfz + PEX3 dfz²)·LEX; Ex = E0x·(1 ∓ PEX4) for x ≥ 0 / x < 0.
    pub ex: [f64; 3],
    pub ex_pos: f64,
    pub ex_neg: f64,
    /// Kx = Fz (PKX1 + PKX2 dfz)·LKX·e^{PKX3 dfz}.
    pub kx: [f64; 2],
    pub pkx3: f64,
    /// SHx = (PHX1 + PHX2 dfz)·LHX; SVx = Fz (PVX1 + PVX2 dfz)·LVX·LMUX.
    pub hx: [f64; 2],
    pub vx: [f64; 2],
    // Pure lateral curve.
    /// Cy = PCY1·LCY.
    pub cy: f64,
    /// μy = (PDY1 + PDY2 dfz)·LMUY·(1 − PDY3·LGAY²·γ²).
    pub muy: [f64; 2],
    pub muy_gg: f64,
    /// E0y = (PEY1 + PEY2 dfz)·LEY; Ey = E0y·(1 ∓ (PEY3 + PEY4·LGAY·γ)).
    pub ey: [f64; 2],
    pub pey3: f64,
    pub pey4_g: f64,
    /// Ky = PKY1·Fz0'·LKY · sin(2 atan(Fz/(PKY2 Fz0'))) · (1 − PKY3·|LGAY|·|γ|).
    pub inv_pky2_fz0: f64,
    pub ky0: f64,
    pub ky_g: f64,
    /// SHy = (PHY1 + PHY2 dfz)·LHY + PHY3·LGAY·γ.
    pub hy: [f64; 2],
    pub hy_g: f64,
    /// SVy = Fz ((PVY1 + PVY2 dfz)·LVY·LMUY + (PVY3 + PVY4 dfz)·LGAY·LMUY·γ).
    pub vy: [f64; 2],
    pub vy_g: [f64; 2],
    // Relaxation lengths.
    /// σκ = Fz (PTX1 + PTX2 dfz)·LSGKP·R0/FNOMIN · e^{−PTX3 dfz}.
    pub sk: [f64; 2],
    pub ptx3: f64,
    /// σα = PTY1·R0·LFZO·LSGAL · sin(2 atan(Fz/(PTY2 Fz0'))) · (1 − PKY3·|LGAY|·|γ|).
    pub inv_pty2_fz0: f64,
    pub sa0: f64,
    // Combined slip, longitudinal: G_xα (exactly 1 when RCX1 = 0 or RBX1·LXAL = 0).
    pub gxa_on: bool,
    /// Bxα = RBX1·LXAL·cos(atan(RBX2 κ)); Exα = REX1 + REX2 dfz.
    pub bxa0: f64,
    pub rbx2: f64,
    pub rex: [f64; 2],
    pub rcx1: f64,
    pub rhx1: f64,
    // Combined slip, lateral: G_yκ (exactly 1 when RCY1 = 0 or RBY1·LYKA = 0).
    pub gyk_on: bool,
    /// Byκ = RBY1·LYKA·cos(atan(RBY2 (α* − RBY3))); Eyκ = REY1 + REY2 dfz; SHyκ = RHY1 + RHY2 dfz.
    pub byk0: f64,
    pub rby2: f64,
    pub rby3: f64,
    pub rey: [f64; 2],
    pub rhy: [f64; 2],
    pub rcy1: f64,
    /// S_Vyκ = μy Fz (RVY1 + RVY2 dfz + RVY3 γ)·LVYKA · cos(atan(RVY4 α*)) · sin(RVY5 atan(RVY6 κ))
    /// (exactly 0 when it vanishes identically).
    pub svyk_on: bool,
    pub rvy: [f64; 3],
    pub rvy4: f64,
    pub rvy5: f64,
    pub rvy6: f64,
    // Aligning moment.
    /// SHt = QHZ1 + QHZ2 dfz + (QHZ3 + QHZ4 dfz)·LGAZ·γ.
    pub ht: [f64; 2],
    pub ht_g: [f64; 2],
    /// Bt = (QBZ1 + QBZ2 dfz + QBZ3 dfz²)·LKY/LMUY · (1 + QBZ4·LGAZ·γ + QBZ5·|LGAZ|·|γ|).
    pub bt: [f64; 3],
    pub bt_g: f64,
    pub bt_ga: f64,
    /// Ct = QCZ1.
    pub ct: f64,
    /// Dt = Fz (QDZ1 + QDZ2 dfz)·R0·LTR/Fz0' · (1 + QDZ3·LGAZ·γ + QDZ4·LGAZ²·γ²) · rolling.
    pub dt: [f64; 2],
    pub dt_g: f64,
    pub dt_gg: f64,
    /// Et = (QEZ1 + QEZ2 dfz + QEZ3 dfz²)·(1 + (QEZ4 + QEZ5·LGAZ·γ)·(2/π)·atan(Bt Ct αt)).
    pub et: [f64; 3],
    pub et_c: [f64; 2],
    /// Br = QBZ9·LKY/LMUY + QBZ10·By·Cy.
    pub br0: f64,
    pub qbz10: f64,
    /// Dr = Fz ((QDZ6 + QDZ7 dfz)·LRES + (QDZ8 + QDZ9 dfz)·LGAZ·γ)·R0·LMUY · rolling.
    pub dr: [f64; 2],
    pub dr_g: [f64; 2],
    /// s = R0·LS·(SSZ1 + SSZ2 Fy/Fz0' + (SSZ3 + SSZ4 dfz) γ) (skipped when all SSZ are 0, as
    /// for the sedan set).
    pub s_on: bool,
    pub s0: f64,
    pub s_fy: f64,
    pub s_g: [f64; 2],
    // The evaluation batch.
    /// Shape factor C of each lane of [`MagicFormula::combined`]'s batch.
    pub lane_c: [f64; LANES],
    /// G_xα0 and G_yκ0 as fitted polynomials, where they apply.
    pub g0x: Option<EvenFit>,
    pub g0y: Option<EvenFit>,
    /// Every |C| ≤ 2, so that every angle C·atan(..) lies in [−π, π] and
    /// [`fastmath::sin_cos_pi`] applies.
    pub half_angle: bool,
}

impl Derived {
    fn new(c: &Pac2002) -> Self {
        let fz0 = c.fnomin * c.lfzo;
        let r0 = c.unloaded_radius;
        let lky_lmuy = c.lky / nonzero(c.lmuy);
        let two_pi = std::f64::consts::FRAC_2_PI;
        let r0_lmuy = r0 * c.lmuy;
        let rvy = [c.rvy1 * c.lvyka, c.rvy2 * c.lvyka, c.rvy3 * c.lvyka];
        let s_ls = r0 * c.ls;
        let mut lane_c = [0.0; LANES];
        lane_c[LX] = c.pcx1 * c.lcx;
        lane_c[LY] = c.pcy1 * c.lcy;
        lane_c[LGXA] = c.rcx1;
        lane_c[LGYK] = c.rcy1;
        lane_c[LTRAIL] = c.qcz1;
        lane_c[LEXTRA] = c.rvy5;
        let g0x = if c.rex2 == 0.0 {
            EvenFit::new(c.rcx1, c.rex1.min(1.0), c.rbx1 * c.lxal, c.rhx1)
        } else {
            None
        };
        let g0y = if c.rey2 == 0.0 && c.rhy2 == 0.0 {
            EvenFit::new(c.rcy1, c.rey1.min(1.0), c.rby1 * c.lyka, c.rhy1)
        } else {
            None
        };
        Self {
            fz0,
            inv_fz0: 1.0 / fz0,
            fzmax: c.fzmax,
            cammin: c.cammin,
            cammax: c.cammax,
            inv_vxlow: 1.0 / c.vxlow,
            cx: c.pcx1 * c.lcx,
            mux: [c.pdx1 * c.lmux, c.pdx2 * c.lmux],
            mux_gg: c.pdx3 * c.lgax * c.lgax,
            ex: [c.pex1 * c.lex, c.pex2 * c.lex, c.pex3 * c.lex],
            ex_pos: 1.0 - c.pex4,
            ex_neg: 1.0 + c.pex4,
            kx: [c.pkx1 * c.lkx, c.pkx2 * c.lkx],
            pkx3: c.pkx3,
            hx: [c.phx1 * c.lhx, c.phx2 * c.lhx],
            vx: [c.pvx1 * c.lvx * c.lmux, c.pvx2 * c.lvx * c.lmux],
            cy: c.pcy1 * c.lcy,
            muy: [c.pdy1 * c.lmuy, c.pdy2 * c.lmuy],
            muy_gg: c.pdy3 * c.lgay * c.lgay,
            ey: [c.pey1 * c.ley, c.pey2 * c.ley],
            pey3: c.pey3,
            pey4_g: c.pey4 * c.lgay,
            inv_pky2_fz0: 1.0 / (c.pky2 * fz0),
            ky0: c.pky1 * fz0 * c.lky,
            ky_g: c.pky3 * c.lgay.abs(),
            hy: [c.phy1 * c.lhy, c.phy2 * c.lhy],
            hy_g: c.phy3 * c.lgay,
            vy: [c.pvy1 * c.lvy * c.lmuy, c.pvy2 * c.lvy * c.lmuy],
            vy_g: [c.pvy3 * c.lgay * c.lmuy, c.pvy4 * c.lgay * c.lmuy],
            sk: [
                c.ptx1 * c.lsgkp * r0 / c.fnomin,
                c.ptx2 * c.lsgkp * r0 / c.fnomin,
            ],
            ptx3: c.ptx3,
            inv_pty2_fz0: 1.0 / (c.pty2 * fz0),
            sa0: c.pty1 * r0 * c.lfzo * c.lsgal,
            gxa_on: c.rcx1 != 0.0 && c.rbx1 * c.lxal != 0.0,
            bxa0: c.rbx1 * c.lxal,
            rbx2: c.rbx2,
            rex: [c.rex1, c.rex2],
            rcx1: c.rcx1,
            rhx1: c.rhx1,
            gyk_on: c.rcy1 != 0.0 && c.rby1 * c.lyka != 0.0,
            byk0: c.rby1 * c.lyka,
            rby2: c.rby2,
            rby3: c.rby3,
            rey: [c.rey1, c.rey2],
            rhy: [c.rhy1, c.rhy2],
            rcy1: c.rcy1,
            svyk_on: rvy.iter().any(|&v| v != 0.0) && c.rvy5 != 0.0 && c.rvy6 != 0.0,
            rvy,
            rvy4: c.rvy4,
            rvy5: c.rvy5,
            rvy6: c.rvy6,
            ht: [c.qhz1, c.qhz2],
            ht_g: [c.qhz3 * c.lgaz, c.qhz4 * c.lgaz],
            bt: [c.qbz1 * lky_lmuy, c.qbz2 * lky_lmuy, c.qbz3 * lky_lmuy],
            bt_g: c.qbz4 * c.lgaz,
            bt_ga: c.qbz5 * c.lgaz.abs(),
            ct: c.qcz1,
            dt: [c.qdz1 * r0 * c.ltr / fz0, c.qdz2 * r0 * c.ltr / fz0],
            dt_g: c.qdz3 * c.lgaz,
            dt_gg: c.qdz4 * c.lgaz * c.lgaz,
            et: [c.qez1, c.qez2, c.qez3],
            et_c: [c.qez4 * two_pi, c.qez5 * c.lgaz * two_pi],
            br0: c.qbz9 * lky_lmuy,
            qbz10: c.qbz10,
            dr: [c.qdz6 * c.lres * r0_lmuy, c.qdz7 * c.lres * r0_lmuy],
            dr_g: [c.qdz8 * c.lgaz * r0_lmuy, c.qdz9 * c.lgaz * r0_lmuy],
            s_on: s_ls != 0.0 && [c.ssz1, c.ssz2, c.ssz3, c.ssz4].iter().any(|&v| v != 0.0),
            s0: s_ls * c.ssz1,
            s_fy: s_ls * c.ssz2 / fz0,
            s_g: [s_ls * c.ssz3, s_ls * c.ssz4],
            lane_c,
            half_angle: lane_c.iter().all(|c| c.abs() <= 2.0),
            g0x,
            g0y,
        }
    }
}

/// Denominator guard x + ε·sgn(x).
#[inline]
pub(crate) fn guard(x: f64) -> f64 {
    if x >= 0.0 {
        x + EPSILON
    } else {
        x - EPSILON
    }
}

/// A dimensionless denominator kept away from zero: x itself unless |x| < ε, then ε·sgn(x).
/// (Adding ε to an O(1) ratio such as G_xα0 would bias it by ε; the MF form [`guard`] is used
/// for the force-sized denominators C·D and K, where ε is negligible.)
#[inline]
fn nonzero(x: f64) -> f64 {
    if x.abs() >= EPSILON {
        x
    } else if x >= 0.0 {
        EPSILON
    } else {
        -EPSILON
    }
}

/// Keeps a product finite so that later sums never meet ∞ − ∞.
#[inline]
pub(crate) fn finite(x: f64) -> f64 {
    x.clamp(-f64::MAX, f64::MAX)
}

/// cos(atan(x)) = 1/√(1 + x²) of each lane.
#[inline(always)]
fn cos_atan_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = 1.0 / (1.0 + x[i] * x[i]).sqrt();
    }
    out
}

/// sin(2 atan u) = 2u/(1 + u²); u = ±∞ (a zero PKY2 or PTY2) gives 0.
#[inline]
pub(crate) fn sin_2atan(u: f64) -> f64 {
    let u = finite(u);
    if u.abs() > 1e150 {
        0.0
    } else {
        2.0 * u / (1.0 + u * u)
    }
}

#[inline]
fn sign(x: f64) -> f64 {
    if x >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// The Magic Formula's sine form in lockstep: for each lane, the first arctangent a = atan u
/// (stage 1), then φ = (1 − E) u + E a, θ = C atan φ and (sin θ, cos θ). `phi` may rewrite φ
/// of some lanes from the first arctangents (lanes whose E depends on another lane's atan, or
/// whose φ is not of this form). Returns (sin θ, cos θ, φ).
#[inline(always)]
fn magic_lanes<const N: usize>(
    u: [f64; N],
    e: impl FnOnce(&[f64; N]) -> [f64; N],
    phi: impl FnOnce(&mut [f64; N], &[f64; N]),
    c: &[f64; N],
    half_angle: bool,
) -> ([f64; N], [f64; N], [f64; N]) {
    let a = fastmath::atan_lanes(u);
    let e = e(&a);
    let mut p = [0.0; N];
    for i in 0..N {
        p[i] = (1.0 - e[i]) * u[i] + e[i] * a[i];
    }
    phi(&mut p, &a);
    let b = fastmath::atan_lanes(p);
    let mut theta = [0.0; N];
    for i in 0..N {
        theta[i] = c[i] * b[i];
    }
    let (s, co) = if half_angle {
        fastmath::sin_cos_pi_lanes(theta)
    } else {
        fastmath::sin_cos_lanes(theta)
    };
    (s, co, p)
}

/// Load-dependent quantities shared by every term.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Load {
    /// Load used in the shape coefficients, min(Fz, FZMAX), N.
    pub fz: f64,
    /// Fz / min(Fz, FZMAX) ≥ 1: the factor applied to the outputs above FZMAX.
    pub scale: f64,
    /// Normalised load change.
    pub dfz: f64,
    /// Camber limited to the fit range, rad.
    pub gamma: f64,
}

/// One pure-slip curve F(slip) = D sin[C atan φ(B (slip + S_H))] + S_V.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Curve {
    pub b: f64,
    pub c: f64,
    pub d: f64,
    /// E for x ≥ 0 and for x < 0 (PEX4, PEY3, PEY4 make E depend on the sign).
    pub e_pos: f64,
    pub e_neg: f64,
    pub sh: f64,
    pub sv: f64,
    /// Slip stiffness B C D at the shifted origin.
    pub k: f64,
}

/// The first stage of a curve at one slip: B x and E at the shifted slip x.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CurveArg {
    pub bx: f64,
    pub e: f64,
}

impl Curve {
    /// B x and E at the shifted slip x = slip + S_H.
    #[inline]
    pub fn arg(&self, slip: f64) -> CurveArg {
        let x = finite(slip + self.sh);
        CurveArg {
            bx: finite(self.b * x),
            e: if x >= 0.0 { self.e_pos } else { self.e_neg },
        }
    }

    /// dF/dslip divided by its value at the shifted origin, B C D, from the curve's terms at a
    /// slip: cos(C atan φ)/(1 + φ²) · (1 − E + E/(1 + (B x)²)). 1 at x = 0, ≤ 0 past the peak.
    #[inline]
    pub fn slope_ratio_from(arg: &CurveArg, phi: f64, cos_theta: f64) -> f64 {
        let bx2 = 1.0 + arg.bx * arg.bx;
        cos_theta * ((1.0 - arg.e) * bx2 + arg.e) / ((1.0 + phi * phi) * bx2)
    }

    /// The curve's value at `slip` (scalar evaluation, for tests and one-off use).
    #[cfg(test)]
    pub fn value(&self, slip: f64) -> f64 {
        let a = self.arg(slip);
        let p = (1.0 - a.e) * a.bx + a.e * fastmath::atan(a.bx);
        self.d * fastmath::sin(self.c * fastmath::atan(p)) + self.sv
    }

    /// [`Curve::slope_ratio_from`] at `slip` (scalar evaluation).
    #[cfg(test)]
    pub fn slope_ratio(&self, slip: f64) -> f64 {
        let a = self.arg(slip);
        let p = (1.0 - a.e) * a.bx + a.e * fastmath::atan(a.bx);
        Self::slope_ratio_from(&a, p, fastmath::cos(self.c * fastmath::atan(p)))
    }
}

/// Lanes of the evaluation batch (see [`MagicFormula::combined`]).
const LANES: usize = 6;
const LX: usize = 0;
const LY: usize = 1;
const LGXA: usize = 2;
const LGYK: usize = 3;
const LTRAIL: usize = 4;
/// Stage 1: atan(Bt Ct αt,eq) for Et; then S_Vyκ's sin(RVY5 atan(RVY6 κ)).
const LEXTRA: usize = 5;

/// The normalisation of a combined-slip weight, G0 = cos(C atan φ(u, E)) at u = B·SH, as a
/// polynomial in w = u² (G0 is even in u). Its argument is small and bounded (|B| ≤ RBX1·LXAL
/// or RBY1·LYKA since cos(atan ..) ≤ 1, SH a small shift), so a short polynomial fitted once
/// replaces two arctangents and a cosine. Built only where E and SH do not depend on the load
/// (REX2 = 0; RHY2 = REY2 = 0, as for the sedan set) and where the fit is within 10⁻¹⁵.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EvenFit {
    /// 1/w_max: the polynomial's variable is s = w/w_max ∈ [0, 1].
    inv_wmax: f64,
    coef: [f64; 6],
}

impl EvenFit {
    /// Chebyshev interpolation of G0 on w ∈ [0, (b_max·sh)²] at 6 nodes, the exact function
    /// evaluated with libm; `None` when the fit misses it by more than 10⁻¹⁵ anywhere on a fine
    /// grid of its range (then the evaluation computes G0 directly).
    fn new(c: f64, e: f64, b_max: f64, sh: f64) -> Option<Self> {
        let exact = |u: f64| {
            let p = (1.0 - e) * u + e * u.atan();
            (c * p.atan()).cos()
        };
        let u_max = (b_max * sh).abs();
        if !u_max.is_finite() {
            return None;
        }
        if u_max == 0.0 {
            return Some(Self {
                inv_wmax: 0.0,
                coef: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            });
        }
        let wmax = u_max * u_max;
        const N: usize = 6;
        let pi = std::f64::consts::PI;
        // Chebyshev coefficients a_k of G0(w_max s) on s ∈ [0, 1] (x = 2s − 1).
        let mut a = [0.0; N];
        for (k, ak) in a.iter_mut().enumerate() {
            let mut sum = 0.0;
            for j in 0..N {
                let theta = pi * (j as f64 + 0.5) / N as f64;
                let s = 0.5 * (1.0 + theta.cos());
                sum += exact((wmax * s).sqrt()) * (k as f64 * theta).cos();
            }
            *ak = sum * 2.0 / N as f64;
        }
        a[0] *= 0.5;
        // Σ a_k T_k(2s − 1) in powers of s: T_{k+1} = 2(2s − 1) T_k − T_{k−1}.
        let mut coef = [0.0; N];
        let mut t_prev = [0.0; N];
        let mut t_cur = [0.0; N];
        t_prev[0] = 1.0;
        t_cur[0] = -1.0;
        t_cur[1] = 2.0;
        for (i, &v) in t_prev.iter().enumerate() {
            coef[i] += a[0] * v;
        }
        for (i, &v) in t_cur.iter().enumerate() {
            coef[i] += a[1] * v;
        }
        for ak in a.iter().skip(2) {
            let mut t_next = [0.0; N];
            for i in 0..N {
                let shifted = if i > 0 { t_cur[i - 1] } else { 0.0 };
                t_next[i] = 4.0 * shifted - 2.0 * t_cur[i] - t_prev[i];
            }
            for (i, &v) in t_next.iter().enumerate() {
                coef[i] += ak * v;
            }
            t_prev = t_cur;
            t_cur = t_next;
        }
        let fit = Self {
            inv_wmax: 1.0 / wmax,
            coef,
        };
        let worst = (0..=512)
            .map(|i| {
                let u = u_max * i as f64 / 512.0;
                (fit.eval(u * u) - exact(u)).abs()
            })
            .fold(0.0, f64::max);
        (worst <= 1e-15).then_some(fit)
    }

    /// G0 at w = u².
    #[inline]
    fn eval(&self, w: f64) -> f64 {
        let s = w * self.inv_wmax;
        let s2 = s * s;
        let c = &self.coef;
        (c[0] + c[1] * s) + (c[2] + c[3] * s) * s2 + (c[4] + c[5] * s) * (s2 * s2)
    }
}

/// cos(C atan φ(u, E)) evaluated directly (the normalisations when no [`EvenFit`] applies).
#[inline]
fn cos_weight(c: f64, u: f64, e: f64, half_angle: bool) -> f64 {
    let p = (1.0 - e) * u + e * fastmath::atan(u);
    let theta = c * fastmath::atan(p);
    if half_angle {
        fastmath::sin_cos_pi(theta).1
    } else {
        fastmath::cos(theta)
    }
}

/// The combined-slip weights' shape factors at one load and slip: Bxα and Exα of G_xα, Byκ,
/// Eyκ and SHyκ of G_yκ.
#[derive(Debug, Clone, Copy)]
struct WeightShape {
    bxa: f64,
    exa: f64,
    byk: f64,
    eyk: f64,
    shyk: f64,
}

impl WeightShape {
    /// From the normalised load change `dfz` and cos(atan(RBX2 κ)), cos(atan(RBY2 (tan α −
    /// RBY3))).
    #[inline(always)]
    fn new(d: &Derived, dfz: f64, cos_bx: f64, cos_by: f64) -> Self {
        Self {
            bxa: d.bxa0 * cos_bx,
            exa: (d.rex[0] + d.rex[1] * dfz).min(1.0),
            byk: d.byk0 * cos_by,
            eyk: (d.rey[0] + d.rey[1] * dfz).min(1.0),
            shyk: d.rhy[0] + d.rhy[1] * dfz,
        }
    }

    /// The weights' normalisations G0 at zero slip of the other kind, (G_xα0, G_yκ0).
    #[inline(always)]
    fn normalisations(&self, d: &Derived) -> (f64, f64) {
        let u0x = finite(self.bxa * d.rhx1);
        let g0x = match &d.g0x {
            Some(fit) => fit.eval(u0x * u0x),
            None => cos_weight(d.rcx1, u0x, self.exa, d.half_angle),
        };
        let u0y = finite(self.byk * self.shyk);
        let g0y = match &d.g0y {
            Some(fit) => fit.eval(u0y * u0y),
            None => cos_weight(d.rcy1, u0y, self.eyk, d.half_angle),
        };
        (g0x, g0y)
    }
}

/// The aligning moment's slip arguments: the trail's Bt·αt,eq and the two parts of its Et,
/// and the residual torque's αr,eq (combined slip: αeq = √(α² + (Kx/Ky)² κ²) sign α).
#[derive(Debug, Clone, Copy)]
struct TrailArgs {
    bs: f64,
    et0: f64,
    et_cam: f64,
    alpha_r_eq: f64,
}

impl TrailArgs {
    #[inline(always)]
    fn new(d: &Derived, l: &Load, x: &Curve, y: &Curve, kappa: f64, ta: f64) -> Self {
        let (dfz, g) = (l.dfz, l.gamma);
        let inv_ky = 1.0 / guard(y.k);
        let sht = d.ht[0] + d.ht[1] * dfz + (d.ht_g[0] + d.ht_g[1] * dfz) * g;
        let alpha_t = finite(ta + sht);
        let alpha_r = finite(ta + y.sh + y.sv * inv_ky);
        let kk = finite(x.k * inv_ky * kappa);
        let kk2 = kk * kk;
        let [eq_t, eq_r] = [
            (alpha_t * alpha_t + kk2).sqrt(),
            (alpha_r * alpha_r + kk2).sqrt(),
        ];
        let alpha_t_eq = finite(eq_t) * sign(alpha_t);
        let bt =
            (d.bt[0] + (d.bt[1] + d.bt[2] * dfz) * dfz) * (1.0 + d.bt_g * g + d.bt_ga * g.abs());
        Self {
            bs: finite(bt * alpha_t_eq),
            et0: d.et[0] + (d.et[1] + d.et[2] * dfz) * dfz,
            et_cam: d.et_c[0] + d.et_c[1] * g,
            alpha_r_eq: finite(eq_r) * sign(alpha_r),
        }
    }
}

/// Mz = −t (Fy − S_Vyκ) + Mzr + s Fx from the combined forces, the trail's cos(C atan φ)
/// (`cos_trail`) and cos α; the trail and the residual torque vanish at rolling `dir` = 0.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn aligning_moment(
    d: &Derived,
    l: &Load,
    y: &Curve,
    t: &TrailArgs,
    fx: f64,
    fy: f64,
    svyk: f64,
    cos_trail: f64,
    cos_alpha: f64,
    dir: f64,
) -> f64 {
    let (dfz, g) = (l.dfz, l.gamma);
    let s_fx = if d.s_on {
        (d.s0 + d.s_fy * fy + (d.s_g[0] + d.s_g[1] * dfz) * g) * fx
    } else {
        0.0
    };
    if dir == 0.0 {
        return s_fx;
    }
    let dt =
        l.fz * (d.dt[0] + d.dt[1] * dfz) * (1.0 + d.dt_g * g + d.dt_gg * g * g) * dir * cos_alpha;
    let br = d.br0 + d.qbz10 * y.b * y.c;
    let dr = l.fz * ((d.dr[0] + d.dr[1] * dfz) + (d.dr_g[0] + d.dr_g[1] * dfz) * g) * dir;
    let [cos_r] = cos_atan_lanes([finite(br * t.alpha_r_eq)]);
    let mzr = dr * cos_r * cos_alpha;
    -dt * cos_trail * (fy - svyk) + mzr + s_fx
}

/// A combined-slip evaluation and the pure-slip curves' slope ratios at the evaluated slips.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Evaluation {
    pub forces: TireForces,
    pub slope_x: f64,
    pub slope_y: f64,
}

impl MagicFormula {
    /// A tire from a coefficient set (validated here), with the default low-speed settings.
    pub fn new(coeffs: Pac2002) -> Result<Self> {
        coeffs.validate()?;
        let d = Derived::new(&coeffs);
        Ok(Self {
            coeffs,
            d,
            transient: TransientParams::default(),
        })
    }

    /// The default robot tire: [`Pac2002::sedan`] scaled by [`Pac2002::scaled_to_robot`] to the
    /// robot's static wheel load, wheel radius and friction `tire.friction`.
    pub fn for_robot(params: &RobotParams) -> Result<Self> {
        Self::new(Pac2002::sedan().scaled_to_robot(params)?)
    }

    /// The coefficient set.
    pub fn coefficients(&self) -> &Pac2002 {
        &self.coeffs
    }

    /// The effective nominal load Fz0' = FNOMIN·LFZO, N.
    pub fn nominal_load(&self) -> f64 {
        self.d.fz0
    }

    #[inline]
    pub(crate) fn load(&self, fz: f64, gamma: f64) -> Load {
        let d = &self.d;
        let (fz_c, scale) = if fz <= d.fzmax {
            (fz, 1.0)
        } else {
            (d.fzmax, fz / d.fzmax)
        };
        Load {
            fz: fz_c,
            scale,
            dfz: (fz_c - d.fz0) * d.inv_fz0,
            gamma: gamma.clamp(d.cammin, d.cammax),
        }
    }

    /// The pure longitudinal curve Fx0(κ) at a load, shifts scaled by `shift` (the rolling
    /// factor's magnitude).
    #[inline]
    pub(crate) fn curve_x(&self, l: &Load, shift: f64) -> Curve {
        let d = &self.d;
        let dfz = l.dfz;
        let dx = (d.mux[0] + d.mux[1] * dfz) * (1.0 - d.mux_gg * l.gamma * l.gamma) * l.fz;
        let e0 = d.ex[0] + (d.ex[1] + d.ex[2] * dfz) * dfz;
        let mut kx = l.fz * (d.kx[0] + d.kx[1] * dfz);
        if d.pkx3 != 0.0 {
            kx *= (d.pkx3 * dfz).exp();
        }
        Curve {
            b: kx / guard(d.cx * dx),
            c: d.cx,
            d: dx,
            e_pos: (e0 * d.ex_pos).min(1.0),
            e_neg: (e0 * d.ex_neg).min(1.0),
            sh: (d.hx[0] + d.hx[1] * dfz) * shift,
            sv: l.fz * (d.vx[0] + d.vx[1] * dfz) * shift,
            k: kx,
        }
    }

    /// The pure lateral curve Fy0(tan α) at a load, shifts scaled by `shift`; also returns μy.
    #[inline]
    pub(crate) fn curve_y(&self, l: &Load, shift: f64) -> (Curve, f64) {
        let d = &self.d;
        let dfz = l.dfz;
        let g = l.gamma;
        let muy = (d.muy[0] + d.muy[1] * dfz) * (1.0 - d.muy_gg * g * g);
        let dy = muy * l.fz;
        let e0 = d.ey[0] + d.ey[1] * dfz;
        let ecam = d.pey3 + d.pey4_g * g;
        let ky = d.ky0 * sin_2atan(l.fz * d.inv_pky2_fz0) * (1.0 - d.ky_g * g.abs());
        let curve = Curve {
            b: ky / guard(d.cy * dy),
            c: d.cy,
            d: dy,
            e_pos: (e0 * (1.0 - ecam)).min(1.0),
            e_neg: (e0 * (1.0 + ecam)).min(1.0),
            sh: ((d.hy[0] + d.hy[1] * dfz) + d.hy_g * g) * shift,
            sv: l.fz * ((d.vy[0] + d.vy[1] * dfz) + (d.vy_g[0] + d.vy_g[1] * dfz) * g) * shift,
            k: ky,
        };
        (curve, muy)
    }

    /// The slope ratios (∂F/∂slip over K, at most 1) of both pure-slip curves at the slips
    /// (κ, tan α): the two curves in lockstep.
    #[inline]
    pub(crate) fn slope_ratios(&self, x: &Curve, y: &Curve, kappa: f64, ta: f64) -> (f64, f64) {
        let (ax, ay) = (x.arg(kappa), y.arg(ta));
        let (_, cos, p) = magic_lanes(
            [ax.bx, ay.bx],
            |_| [ax.e, ay.e],
            |_, _| {},
            &[x.c, y.c],
            self.d.half_angle,
        );
        (
            Curve::slope_ratio_from(&ax, p[0], cos[0]).min(1.0),
            Curve::slope_ratio_from(&ay, p[1], cos[1]).min(1.0),
        )
    }

    /// Forces and moment at an operating point (combined slip, MF 5.2). Pure, allocation-free,
    /// finite for every finite input.
    pub fn evaluate(&self, input: &SlipInput) -> TireForces {
        if input.fz.is_nan() || input.fz <= 0.0 {
            return TireForces::default();
        }
        let l = self.load(input.fz, input.gamma);
        let dir = input.rolling.clamp(-1.0, 1.0);
        let x = self.curve_x(&l, dir.abs());
        let (y, muy) = self.curve_y(&l, dir.abs());
        self.combined::<false>(&l, &x, &y, muy, input.kappa, input.tan_alpha, dir)
            .forces
    }

    /// The combined-slip forces and moment at slips (κ, tan α) from the pure-slip curves `x`,
    /// `y` (shifts scaled by |dir|) at the load `l`, and (if `SLOPES`, else 0) the curves'
    /// slope ratios there. `fz > 0` is the caller's to check.
    ///
    /// Every sine-form term is one lane of a lockstep batch: the pure-slip curves, the
    /// combined-slip weights, the pneumatic trail (whose Et needs a first arctangent of its
    /// own) and the κ-induced side force. The weights' normalisations come from [`EvenFit`].
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn combined<const SLOPES: bool>(
        &self,
        l: &Load,
        x: &Curve,
        y: &Curve,
        muy: f64,
        kappa: f64,
        ta: f64,
        dir: f64,
    ) -> Evaluation {
        let d = &self.d;
        let ax = x.arg(kappa);
        let ay = y.arg(ta);
        let [cos_alpha, cos_bx, cos_by, cos_v] = cos_atan_lanes([
            ta,
            d.rbx2 * kappa,
            d.rby2 * finite(ta - d.rby3),
            d.rvy4 * ta,
        ]);
        let w = WeightShape::new(d, l.dfz, cos_bx, cos_by);
        let t = TrailArgs::new(d, l, x, y, kappa, ta);

        let mut u = [0.0; LANES];
        u[LX] = ax.bx;
        u[LY] = ay.bx;
        u[LGXA] = finite(w.bxa * finite(ta + d.rhx1));
        u[LGYK] = finite(w.byk * finite(kappa + w.shyk));
        u[LTRAIL] = t.bs;
        u[LEXTRA] = t.bs * d.ct;
        let (s, co, p) = magic_lanes(
            u,
            |a| {
                let mut e = [0.0; LANES];
                e[LX] = ax.e;
                e[LY] = ay.e;
                e[LGXA] = w.exa;
                e[LGYK] = w.eyk;
                e[LTRAIL] = (t.et0 * (1.0 + t.et_cam * a[LEXTRA])).min(1.0);
                e
            },
            |p, _| p[LEXTRA] = d.rvy6 * kappa,
            &d.lane_c,
            d.half_angle,
        );
        let (g0x, g0y) = w.normalisations(d);

        let fx0 = x.d * s[LX] + x.sv;
        let fy0 = y.d * s[LY] + y.sv;
        // G_xα, G_yκ ≥ 0 (module docs).
        let fx = if d.gxa_on {
            (co[LGXA] / nonzero(g0x)).max(0.0) * fx0
        } else {
            fx0
        };
        let gyk = if d.gyk_on {
            (co[LGYK] / nonzero(g0y)).max(0.0)
        } else {
            1.0
        };
        let svyk = if d.svyk_on {
            muy * l.fz * (d.rvy[0] + d.rvy[1] * l.dfz + d.rvy[2] * l.gamma) * cos_v * s[LEXTRA]
        } else {
            0.0
        };
        let fy = gyk * fy0 + svyk;
        let mz = aligning_moment(d, l, y, &t, fx, fy, svyk, co[LTRAIL], cos_alpha, dir);

        Evaluation {
            forces: TireForces {
                fx: fx * l.scale,
                fy: fy * l.scale,
                mz: mz * l.scale,
            },
            slope_x: if SLOPES {
                Curve::slope_ratio_from(&ax, p[LX], co[LX]).min(1.0)
            } else {
                0.0
            },
            slope_y: if SLOPES {
                Curve::slope_ratio_from(&ay, p[LY], co[LY]).min(1.0)
            } else {
                0.0
            },
        }
    }

    /// Forces for a forward-rolling tire at load `fz` (N), slip ratio `kappa`, slip angle
    /// `alpha` (rad, ISO-W: tan α = Vcy/|Vcx|) and camber `gamma` (rad).
    pub fn forces(&self, fz: f64, kappa: f64, alpha: f64, gamma: f64) -> TireForces {
        self.evaluate(&SlipInput {
            fz,
            kappa,
            tan_alpha: fastmath::tan(alpha),
            gamma,
            rolling: 1.0,
        })
    }

    /// Slip stiffnesses at a load and camber: (Kx = ∂Fx/∂κ, N per unit slip; Ky = ∂Fy/∂tan α,
    /// N/rad, negative in ISO-W), both at the curves' shifted origins; zero for Fz ≤ 0. Above
    /// FZMAX they grow in proportion to Fz like the forces.
    pub fn slip_stiffness(&self, fz: f64, gamma: f64) -> (f64, f64) {
        if fz.is_nan() || fz <= 0.0 {
            return (0.0, 0.0);
        }
        let l = self.load(fz, gamma);
        (
            self.curve_x(&l, 1.0).k * l.scale,
            self.curve_y(&l, 1.0).0.k * l.scale,
        )
    }

    /// Peak friction coefficients (μx, μy) = (Dx/Fz, Dy/Fz) of the pure-slip curves at a load and
    /// camber (the peaks of Fx0 and Fy0 are D + |S_V| when C > 1).
    pub fn peak_friction(&self, fz: f64, gamma: f64) -> (f64, f64) {
        let l = self.load(fz.max(f64::MIN_POSITIVE), gamma);
        let x = self.curve_x(&l, 1.0);
        let (_, muy) = self.curve_y(&l, 1.0);
        (x.d / l.fz, muy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> MagicFormula {
        MagicFormula::for_robot(&RobotParams::default()).unwrap()
    }

    /// A set without shifts, asymmetry or camber terms: the curves are odd in their slip.
    fn symmetric() -> MagicFormula {
        let mut c = Pac2002::sedan()
            .scaled_to_robot(&RobotParams::default())
            .unwrap();
        for key in [
            "PHX1", "PHX2", "PVX1", "PVX2", "PEX4", "PHY1", "PHY2", "PHY3", "PVY1", "PVY2", "PVY3",
            "PVY4", "PEY3", "PEY4", "RHX1", "RHY1", "RHY2", "RVY1", "RVY2", "RVY3", "RBY3", "QHZ1",
            "QHZ2", "QHZ3", "QHZ4", "QDZ6", "QDZ7", "QDZ8", "QDZ9", "QEZ4", "QEZ5",
        ] {
            c.set(key, 0.0).unwrap();
        }
        MagicFormula::new(c).unwrap()
    }

    fn max_abs(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
        // Grid search then golden-section refinement of |f| on [lo, hi].
        let n = 20_000;
        let mut best = (lo, f(lo).abs());
        for i in 0..=n {
            let s = lo + (hi - lo) * i as f64 / n as f64;
            let v = f(s).abs();
            if v > best.1 {
                best = (s, v);
            }
        }
        let h = (hi - lo) / n as f64;
        let (mut a, mut b) = (best.0 - h, best.0 + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..200 {
            let c1 = b - g * (b - a);
            let c2 = a + g * (b - a);
            if f(c1).abs() > f(c2).abs() {
                b = c2;
            } else {
                a = c1;
            }
        }
        let s = 0.5 * (a + b);
        (s, f(s).abs())
    }

    #[test]
    fn zero_or_negative_load_gives_exactly_zero() {
        let mf = robot();
        for fz in [0.0, -1.0, -1e9, f64::NAN] {
            let f = mf.forces(fz, 0.3, 0.2, 0.05);
            assert_eq!(f, TireForces::default());
        }
        assert_eq!(mf.slip_stiffness(0.0, 0.0), (0.0, 0.0));
    }

    #[test]
    fn peak_equals_d_at_nominal_load() {
        // Without shifts the peak of Fx0 is exactly D = PDX1·LMUX·Fz at dfz = 0 (C > 1, so the
        // sine reaches 1), and likewise for Fy.
        let mf = symmetric();
        let c = mf.coefficients();
        let fz = c.fnomin;
        let (_, px) = max_abs(|k| mf.forces(fz, k, 0.0, 0.0).fx, 0.0, 1.0);
        let (_, py) = max_abs(|a| mf.forces(fz, 0.0, a, 0.0).fy, 0.0, 1.0);
        assert!((px - c.pdx1 * c.lmux * fz).abs() < 1e-9 * fz, "{px}");
        assert!((py - c.pdy1 * c.lmuy * fz).abs() < 1e-9 * fz, "{py}");
    }

    #[test]
    fn robot_peak_is_mu_fz_in_both_directions() {
        for mu in [1.0, 0.6] {
            let mut p = RobotParams::default();
            p.tire.friction = mu;
            let mf = MagicFormula::for_robot(&p).unwrap();
            let fz = p.mean_static_wheel_load();
            let (_, fx_max) = max_abs(|k| mf.forces(fz, k, 0.0, 0.0).fx, -1.0, 1.0);
            let (_, fy_max) = max_abs(|a| mf.forces(fz, 0.0, a, 0.0).fy, -1.2, 1.2);
            assert!((fx_max / fz - mu).abs() < 1e-9, "mu {mu}: {}", fx_max / fz);
            assert!((fy_max / fz - mu).abs() < 1e-9, "mu {mu}: {}", fy_max / fz);
        }
    }

    #[test]
    fn slope_at_zero_is_bcd() {
        // Central difference of Fx0 at the shifted origin vs Kx = PKX1·Fz (dfz = 0) and of Fy0
        // vs Ky = PKY1·Fz0·sin(2 atan(1/PKY2)).
        let mf = symmetric();
        let c = mf.coefficients().clone();
        let fz = c.fnomin;
        let h = 1e-6;
        let dfx = (mf.forces(fz, h, 0.0, 0.0).fx - mf.forces(fz, -h, 0.0, 0.0).fx) / (2.0 * h);
        let kx = c.pkx1 * fz;
        assert!((dfx / kx - 1.0).abs() < 1e-6, "{dfx} vs {kx}");
        let dfy = (mf.forces(fz, 0.0, h, 0.0).fy - mf.forces(fz, 0.0, -h, 0.0).fy) / (2.0 * h);
        let ky = c.pky1 * fz * (2.0 * (1.0 / c.pky2).atan()).sin();
        assert!((dfy / ky - 1.0).abs() < 1e-6, "{dfy} vs {ky}");
        let (kx2, ky2) = mf.slip_stiffness(fz, 0.0);
        assert!((kx2 / kx - 1.0).abs() < 1e-12 && (ky2 / ky - 1.0).abs() < 1e-12);
    }

    #[test]
    fn curves_are_odd_without_shifts() {
        let mf = symmetric();
        let fz = mf.coefficients().fnomin * 1.3;
        for s in [1e-4, 0.01, 0.05, 0.2, 0.7, 1.0, 3.0] {
            let a = mf.forces(fz, s, 0.0, 0.0);
            let b = mf.forces(fz, -s, 0.0, 0.0);
            assert!((a.fx + b.fx).abs() < 1e-12 * fz, "kappa {s}");
            let a = mf.forces(fz, 0.0, s.min(1.5), 0.0);
            let b = mf.forces(fz, 0.0, -s.min(1.5), 0.0);
            assert!((a.fy + b.fy).abs() < 1e-12 * fz, "alpha {s}");
            assert!((a.mz + b.mz).abs() < 1e-12 * fz, "alpha {s}");
        }
    }

    #[test]
    fn iso_w_signs() {
        let mf = robot();
        let fz = mf.coefficients().fnomin;
        assert!(
            mf.forces(fz, 0.05, 0.0, 0.0).fx > 0.0,
            "driving pushes forward"
        );
        assert!(
            mf.forces(fz, -0.05, 0.0, 0.0).fx < 0.0,
            "braking pushes back"
        );
        let f = mf.forces(fz, 0.0, 0.05, 0.0);
        assert!(f.fy < 0.0, "alpha > 0 (sliding left) pushes right");
        assert!(
            f.mz > 0.0,
            "aligning: Mz turns the wheel towards its velocity"
        );
        // Reverse rolling keeps the side force opposing the sliding and flips the trail.
        let fr = mf.evaluate(&SlipInput {
            fz,
            tan_alpha: 0.05f64.tan(),
            rolling: -1.0,
            ..Default::default()
        });
        assert_eq!(fr.fy, f.fy);
        assert!(fr.mz < 0.0);
    }

    #[test]
    fn combined_weights_are_one_at_zero_other_slip_and_below_one_otherwise() {
        let mf = robot();
        let fz = mf.coefficients().fnomin;
        for k in [-1.0, -0.3, -0.05, 0.02, 0.1, 0.5] {
            // G_xα = Fx/Fx0: Fx0 is Fx at α = 0.
            let fx0 = mf.forces(fz, k, 0.0, 0.0).fx;
            for a in [0.02, 0.1, 0.3, -0.2] {
                let fx = mf.forces(fz, k, a, 0.0).fx;
                assert!(fx.abs() < fx0.abs(), "kappa {k} alpha {a}: {fx} vs {fx0}");
            }
        }
        // G_yκ = (Fy − S_Vyκ)/Fy0: without the κ-induced side force, |Fy| drops under κ.
        let mut c = mf.coefficients().clone();
        c.set("RVY1", 0.0).unwrap();
        c.set("RVY3", 0.0).unwrap();
        let mf2 = MagicFormula::new(c).unwrap();
        for a in [-0.3, -0.05, 0.02, 0.1, 0.5] {
            let fy0 = mf2.forces(fz, 0.0, a, 0.0).fy;
            assert_eq!(
                fy0,
                mf.forces(fz, 0.0, a, 0.0).fy,
                "S_Vyκ vanishes at κ = 0"
            );
            for k in [0.02, 0.1, -0.3, -1.0] {
                let fy = mf2.forces(fz, k, a, 0.0).fy;
                assert!(fy.abs() < fy0.abs(), "alpha {a} kappa {k}");
            }
        }
    }

    /// The textbook combined-slip weight cos(C atan(B s − E (B s − atan B s))) normalised at
    /// s = SH, evaluated with libm, without the limit at 0.
    fn textbook_weight(c: f64, b: f64, e: f64, s: f64, sh: f64) -> f64 {
        let w = |s: f64| {
            let bs = b * s;
            (c * (bs - e * (bs - bs.atan())).atan()).cos()
        };
        w(s) / w(sh)
    }

    #[test]
    fn locked_wheel_sliding_sideways_is_never_pushed_forwards() {
        // κ = −1 (locked), α from 0 to 89.9°: G_xα of the sedan set (RCX1 = 1.2568 > 1) turns
        // negative near 81°. Fx must then be 0, not propulsive; elsewhere it is G_xα·Fx0.
        let mf = robot();
        let c = mf.coefficients().clone();
        let fz = 7.6;
        let fx0 = mf.forces(fz, -1.0, 0.0, 0.0).fx;
        assert!(fx0 < -0.69 * fz, "{fx0}");
        let b = c.rbx1 * c.lxal / (1.0 + c.rbx2 * c.rbx2).sqrt();
        let mut crossed = None;
        for i in 0..=999 {
            let alpha = 89.9f64.to_radians() * i as f64 / 999.0;
            let g = textbook_weight(c.rcx1, b, c.rex1, alpha.tan() + c.rhx1, c.rhx1);
            let fx = mf.forces(fz, -1.0, alpha, 0.0).fx;
            assert!(
                fx <= 0.0,
                "alpha {alpha}: Fx {fx} pushes a locked wheel forwards"
            );
            if g > 0.0 {
                assert!(
                    (fx - g * fx0).abs() < 1e-9 * fz,
                    "alpha {alpha}: {fx} vs {}",
                    g * fx0
                );
            } else {
                crossed.get_or_insert(alpha.to_degrees());
                assert_eq!(fx, 0.0, "alpha {alpha}: G = {g}");
            }
        }
        let crossed = crossed.expect("G_xα crosses zero for this set");
        assert!((80.0..82.0).contains(&crossed), "{crossed}");
    }

    #[test]
    fn side_force_weight_is_limited_at_zero_too() {
        // G_yκ (RCY1 = 1.0719 > 1) turns negative beyond κ ≈ 1.1 at small α. Without the
        // κ-induced side force, Fy then vanishes instead of pointing along the sliding.
        let mut c = robot().coefficients().clone();
        c.set("RVY1", 0.0).unwrap();
        c.set("RVY3", 0.0).unwrap();
        let mf = MagicFormula::new(c.clone()).unwrap();
        let fz = c.fnomin;
        let alpha: f64 = 0.05;
        let fy0 = mf.forces(fz, 0.0, alpha, 0.0).fy;
        let b = c.rby1 * c.lyka / (1.0 + (c.rby2 * (alpha.tan() - c.rby3)).powi(2)).sqrt();
        let mut negative = 0;
        for i in 0..=400 {
            let kappa = -4.0 + 8.0 * i as f64 / 400.0;
            let g = textbook_weight(c.rcy1, b, c.rey1, kappa + c.rhy1, c.rhy1);
            let fy = mf.forces(fz, kappa, alpha, 0.0).fy;
            assert!(fy * fy0 >= 0.0, "kappa {kappa}: Fy {fy} against Fy0 {fy0}");
            if g > 0.0 {
                assert!((fy - g * fy0).abs() < 1e-9 * fz, "kappa {kappa}");
            } else {
                negative += 1;
                assert_eq!(fy, 0.0, "kappa {kappa}");
            }
        }
        assert!(negative > 100, "{negative}");
    }

    #[test]
    fn combined_mz_at_zero_kappa_is_pure_mz0() {
        // Mz0 = −t(α_t) Fy0 + Mzr(α_r), assembled here from the curve pieces.
        let mf = robot();
        let c = mf.coefficients().clone();
        let fz = c.fnomin * 0.8;
        for a in [0.01, 0.1, 0.6, 1.4, -0.3] {
            let ta = f64::tan(a);
            let l = mf.load(fz, 0.0);
            let (y, _) = mf.curve_y(&l, 1.0);
            let fy0 = y.value(ta);
            let at = ta + c.qhz1 + c.qhz2 * l.dfz;
            let bt = (c.qbz1 + c.qbz2 * l.dfz + c.qbz3 * l.dfz * l.dfz) * c.lky / c.lmuy;
            let et = ((c.qez1 + c.qez2 * l.dfz)
                * (1.0 + c.qez4 * (2.0 / std::f64::consts::PI) * (bt * c.qcz1 * at).atan()))
            .min(1.0);
            let dt = fz * (c.qdz1 + c.qdz2 * l.dfz) * c.unloaded_radius / c.fnomin;
            let t = dt
                * (c.qcz1 * (bt * at - et * (bt * at - (bt * at).atan())).atan()).cos()
                * a.cos();
            let ar = ta + y.sh + y.sv / y.k;
            let br = c.qbz9 * c.lky / c.lmuy;
            let dr = fz * (c.qdz6 + c.qdz7 * l.dfz) * c.unloaded_radius * c.lmuy;
            let mzr = dr * (br * ar).atan().cos() * a.cos();
            let mz0 = -t * fy0 + mzr;
            let mz = mf.forces(fz, 0.0, a, 0.0).mz;
            assert!(
                (mz - mz0).abs() < 1e-9 * fz * c.unloaded_radius,
                "alpha {a}: {mz} vs {mz0}"
            );
        }
    }

    #[test]
    fn friction_circle_is_not_exceeded_badly() {
        let mf = robot();
        let fz0 = mf.coefficients().fnomin;
        let mut worst: f64 = 0.0;
        for fz in [0.2 * fz0, fz0, 2.0 * fz0] {
            let (mux, muy) = mf.peak_friction(fz, 0.0);
            let mu = mux.max(muy);
            for i in -40..=40 {
                for j in -30..=30 {
                    let k = i as f64 / 40.0;
                    let a = j as f64 / 30.0 * 1.2;
                    let f = mf.forces(fz, k, a, 0.0);
                    worst = worst.max(f.fx.hypot(f.fy) / (mu * fz));
                }
            }
        }
        assert!(worst < 1.1, "combined force reaches {worst} of the peak");
    }

    #[test]
    fn load_above_fzmax_scales_linearly() {
        let mf = robot();
        let fzmax = mf.coefficients().fzmax;
        let a = mf.forces(fzmax, -0.2, 0.1, 0.02);
        let b = mf.forces(3.0 * fzmax, -0.2, 0.1, 0.02);
        assert!(
            (b.fx - 3.0 * a.fx).abs() < 1e-12 * fzmax && (b.fy - 3.0 * a.fy).abs() < 1e-12 * fzmax
        );
        assert!((b.mz - 3.0 * a.mz).abs() < 1e-12 * fzmax);
    }

    #[test]
    fn no_nan_for_extreme_finite_inputs() {
        let mf = robot();
        let loads = [1e-300, 1e-9, 1.0, 7.59, 1e3, 1e12, 1e300];
        let slips = [
            0.0,
            1e-300,
            -1e-12,
            0.5,
            -1.0,
            10.0,
            -1e3,
            1e150,
            -1e300,
            f64::MAX,
            -f64::MAX,
        ];
        let angles = [
            0.0,
            1e-12,
            0.3,
            -1.0,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            1e6,
        ];
        let cambers = [0.0, 0.2, -0.5, 3.0, -1e300, 1e300];
        for &fz in &loads {
            for &k in &slips {
                for &a in &angles {
                    for &g in &cambers {
                        let f = mf.forces(fz, k, a, g);
                        assert!(
                            f.fx.is_finite() && f.fy.is_finite() && f.mz.is_finite(),
                            "{fz} {k} {a} {g}: {f:?}"
                        );
                        let f = mf.evaluate(&SlipInput {
                            fz,
                            kappa: k,
                            tan_alpha: k,
                            gamma: g,
                            rolling: -1.0,
                        });
                        assert!(
                            f.fx.is_finite() && f.fy.is_finite() && f.mz.is_finite(),
                            "{fz} {k} {g}: {f:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn slope_ratio_matches_finite_difference() {
        let mf = robot();
        let l = mf.load(9.0, 0.01);
        let x = mf.curve_x(&l, 1.0);
        let (y, _) = mf.curve_y(&l, 1.0);
        for s in [-0.8, -0.1, -0.01, 0.0, 0.004, 0.07, 0.5] {
            let h = 1e-7;
            let fd = (x.value(s + h) - x.value(s - h)) / (2.0 * h) / x.k;
            assert!(
                (fd - x.slope_ratio(s)).abs() < 1e-6,
                "x {s}: {fd} vs {}",
                x.slope_ratio(s)
            );
            let fd = (y.value(s + h) - y.value(s - h)) / (2.0 * h) / y.k;
            assert!(
                (fd - y.slope_ratio(s)).abs() < 1e-6,
                "y {s}: {fd} vs {}",
                y.slope_ratio(s)
            );
        }
    }
}
