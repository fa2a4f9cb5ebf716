//! The exact nearest point of a section to a point in its plane: what one slice of the wheel
//! contact needs ([`super::Surface::section_closest`]).
//!
//! A section is a chain of quadratic pieces z(s) (a bilinear cell along a line, plus an
//! obstacle's linear offset) and vertical walls. For the point (0, z_c) the squared distance to
//! a piece, f(s) = s² + (z(s) - z_c)², is a quartic; its stationary points are the roots of
//! g(s) = f'(s)/2 = s + (z - z_c)·z'. On a piece written about its midpoint s_m as
//! z = z_m + k·t + c·t² (t = s - s_m),
//!
//! g'(t) = 1 + z'² + 2c·(z - z_c) = α + 6ck·t + 6c²·t², α = 1 + k² + 2c·(z_m - z_c),
//!
//! an upward parabola in t.
//!
//! - A straight piece (c = 0, every piece of a plane or an obstacle's top) has the foot of the
//!   perpendicular, clamped to its ends, in closed form.
//! - Where g' > 0, f is convex and has one minimum: one Chebyshev step (third order) from the
//!   piece's point nearest s = 0, then, if its error bound asks for it, chord steps with the
//!   same slope, and a bracketed regula-falsi / Chebyshev / bisection search as the fallback;
//!   the search ends when the position's error is under 3e-8 m, so the distance, stationary
//!   there, is exact to about 1e-13 m. A cheap bound (g' >= 1 + 2c·(z - z_c) over the piece's
//!   height range) decides this common case without solving for the roots below.
//! - g' can only be negative between the roots t = (-k ± √(k² - 2α/3)) / (2c), where the
//!   surface curves upward more tightly than the circle about (0, z_c) (a valley narrower than
//!   the wheel); there f is concave and its minimum lies at that stretch's ends, which the
//!   convex stretches on either side (or the piece's ends) supply.
//!
//! So every piece gives its exact nearest point: no chords, no tolerance (the section
//! tolerance only shapes the polyline of [`super::Surface::section`]).
//!
//! Pieces and walls whose bounding box is no nearer than the best so far are skipped before any
//! division: the chord bounds the quadratic within c·L²/4 (L the piece's length), a cell's
//! interpolant lies below its highest corner. The search starts from a bound (the wheel
//! radius), and on a heightfield from the point under the centre, which with a bound G on the
//! slope confines every nearer point to |s| < 2·h₀·G ([`nearest_on_heightfield`]): a wheel
//! resting on gentle ground looks at the one or two cells under it.

use super::heightfield::Heightfield;
use super::obstacles::Obstacle;
use super::section::{sweep_into, Piece, PieceSink, Profile, Sink};
use super::SectionClosest;

/// The search ends when the position's error is below this (m). The distance is stationary
/// there, so its error is of order g'·ε²/(2d): under 1e-13 m for d above 5 mm.
const STEP_EPS: f64 = 3e-8;

/// Most Newton-or-bisection iterations on one convex stretch (bisection alone halves a 0.1 m
/// bracket to under 1e-12 m in 37).
const MAX_ITER: usize = 60;

/// Most chord steps before the search turns to the robust bracketed method.
const CHORD_ITER: usize = 6;

/// A quadratic piece about its midpoint: z = zm + k·t + c·t², t = s - sm.
#[derive(Debug, Clone, Copy)]
struct Quad {
    sm: f64,
    zm: f64,
    k: f64,
    c: f64,
}

impl Quad {
    /// (g, g', z, z') at t for the point (0, zc).
    #[inline(always)]
    fn g(&self, t: f64, zc: f64) -> (f64, f64, f64, f64) {
        let z = self.zm + t * (self.k + self.c * t);
        let zp = self.k + 2.0 * self.c * t;
        let e = z - zc;
        (
            self.sm + t + e * zp,
            1.0 + zp * zp + 2.0 * self.c * e,
            z,
            zp,
        )
    }

    /// (t, z, z') of the minimum of the squared distance on [lo, hi], where it is convex,
    /// starting from `t_ref` (the piece's point nearest the slice centre).
    #[inline(always)]
    fn min_convex(&self, zc: f64, mut lo: f64, mut hi: f64, t_ref: f64) -> (f64, f64, f64) {
        let (g_lo, _, z_lo, zp_lo) = self.g(lo, zc);
        if g_lo >= 0.0 {
            return (lo, z_lo, zp_lo);
        }
        let (g_hi, _, z_hi, zp_hi) = self.g(hi, zc);
        if g_hi <= 0.0 {
            return (hi, z_hi, zp_hi);
        }
        // g increases from g_lo < 0 to g_hi > 0. A Chebyshev step from t_ref (third order;
        // exact when c = 0), then chord steps with the same slope if needed: g is a cubic,
        // nearly linear over a piece.
        let mut t = t_ref.clamp(lo, hi);
        let (mut g, gp, _, zp) = self.g(t, zc);
        if g < 0.0 {
            lo = t;
        } else if g > 0.0 {
            hi = t;
        } else {
            return self.at(t, zc);
        }
        let inv = 1.0 / gp;
        let newton = g * inv;
        // A = g''/2g' with g'' = 6c·z'; B = g'''/6g' with g''' = 12c². Chebyshev's error after
        // the step is about (2A² - B)·δ³; bounded here with a margin.
        let a = 3.0 * self.c * zp * inv;
        let delta = newton * (1.0 + newton * a);
        let next = t - delta;
        if !(next > lo && next < hi) {
            return self.min_bracketed(zc, lo, hi);
        }
        t = next;
        let k3 = 4.0 * (2.0 * a * a + 2.0 * self.c * self.c * inv);
        let ad = delta.abs();
        if k3 * ad * ad * ad <= STEP_EPS {
            return self.at(t, zc);
        }
        for _ in 0..CHORD_ITER {
            let (g_t, gp_t, z, zp) = self.g(t, zc);
            g = g_t;
            // The error of t is |g/g'(t)| <= |g|·inv / (1 - ρ), ρ = |1 - g'(t)·inv|.
            let rho = (1.0 - gp_t * inv).abs();
            if rho < 0.5 && (g * inv).abs() <= STEP_EPS * (1.0 - rho) {
                return (t, z, zp);
            }
            if g < 0.0 {
                lo = t;
            } else if g > 0.0 {
                hi = t;
            } else {
                return (t, z, zp);
            }
            let next = t - g * inv;
            if !(next > lo && next < hi) {
                break;
            }
            t = next;
        }
        self.min_bracketed(zc, lo, hi)
    }

    /// (t, z, z') at t.
    #[inline(always)]
    fn at(&self, t: f64, zc: f64) -> (f64, f64, f64) {
        let (_, _, z, zp) = self.g(t, zc);
        (t, z, zp)
    }

    /// The root of g in [lo, hi] (g(lo) < 0 < g(hi), g increasing) by regula falsi, then
    /// Chebyshev's third-order steps, falling back to bisection: the robust path.
    #[cold]
    fn min_bracketed(&self, zc: f64, mut lo: f64, mut hi: f64) -> (f64, f64, f64) {
        let (g_lo, _, _, _) = self.g(lo, zc);
        let (g_hi, _, _, _) = self.g(hi, zc);
        let mut t = if g_hi > g_lo {
            lo - g_lo * (hi - lo) / (g_hi - g_lo)
        } else {
            0.5 * (lo + hi)
        };
        for _ in 0..MAX_ITER {
            let (g, gp, _, zp) = self.g(t, zc);
            if g < 0.0 {
                lo = t;
            } else if g > 0.0 {
                hi = t;
            } else {
                break;
            }
            let mut next = f64::NAN;
            let mut done = false;
            if gp > 0.0 {
                let inv = 1.0 / gp;
                let newton = g * inv;
                // A = g''/2g' with g'' = 6c·z'; B = g'''/6g' with g''' = 12c².
                let a = 3.0 * self.c * zp * inv;
                let delta = newton * (1.0 + newton * a);
                next = t - delta;
                // The error after the step is about (2A² - B)·δ³; bounded with a margin.
                let k3 = 4.0 * (2.0 * a * a + 2.0 * self.c * self.c * inv);
                let ad = delta.abs();
                done = k3 * ad * ad * ad <= STEP_EPS;
            }
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
                done = hi - lo <= STEP_EPS;
            }
            t = next;
            if done {
                break;
            }
        }
        let t = t.clamp(lo, hi);
        let (_, _, z, zp) = self.g(t, zc);
        (t, z, zp)
    }
}

/// The nearest point of a section to (0, zc), fed piece by piece by a sweep.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Nearest {
    zc: f64,
    /// Squared distance of the best point so far, or the initial bound.
    best: f64,
    found: bool,
    s: f64,
    z: f64,
    /// Slope dz/ds of the piece at the best point.
    slope: f64,
    /// 0, or the s component (±1) of the normal of the wall the best point lies on.
    wall: f64,
    /// Height at s = 0 (the upper value at a wall there), -inf until seen.
    z0: f64,
    /// Pieces beyond |s| = cut are not wanted (+inf: all are).
    cut: f64,
}

impl Nearest {
    /// A search for the nearest point to (0, zc) among points nearer than `bound` (m, may be
    /// +inf).
    #[inline]
    pub(crate) fn new(zc: f64, bound: f64) -> Self {
        Self {
            zc,
            best: bound * bound,
            found: false,
            s: 0.0,
            z: 0.0,
            slope: 0.0,
            wall: 0.0,
            z0: f64::NEG_INFINITY,
            cut: f64::INFINITY,
        }
    }

    /// Whether (0, zc) lay under the section at s = 0 (when the section covered s = 0).
    #[inline]
    pub(crate) fn below(&self) -> bool {
        self.zc < self.z0
    }

    /// The nearest point, if one nearer than the bound was seen.
    #[inline]
    pub(crate) fn result(&self) -> Option<SectionClosest> {
        if !self.found {
            return None;
        }
        let perp = if self.wall != 0.0 {
            [self.wall, 0.0]
        } else {
            [-self.slope, 1.0]
        };
        Some(SectionClosest {
            s: self.s,
            z: self.z,
            dist2: self.best,
            perp,
            below: self.below(),
            gradient: None,
        })
    }

    #[inline(always)]
    fn offer(&mut self, s: f64, z: f64, slope: f64) {
        let d2 = s * s + (z - self.zc) * (z - self.zc);
        if d2 < self.best {
            (self.best, self.found, self.s, self.z) = (d2, true, s, z);
            (self.slope, self.wall) = (slope, 0.0);
        }
    }
}

impl PieceSink for Nearest {
    #[inline(always)]
    fn skip(&self, sa: f64, sb: f64, zlo: f64, zhi: f64) -> bool {
        <Self as Sink>::skip(self, sa, sb, zlo, zhi)
    }

    #[inline(always)]
    fn piece(&mut self, p: Piece) {
        <Self as Sink>::piece(self, false, p);
    }

    #[inline(always)]
    fn done(&self, s: f64) -> bool {
        s.abs() >= self.cut
    }
}

impl Sink for Nearest {
    #[inline(always)]
    fn skip(&self, sa: f64, sb: f64, zlo: f64, zhi: f64) -> bool {
        let gap_s = sa.max(-sb).max(0.0);
        let gap_z = (zlo - self.zc).max(self.zc - zhi).max(0.0);
        gap_s >= self.cut || gap_s * gap_s + gap_z * gap_z >= self.best
    }

    #[inline(always)]
    fn piece(&mut self, _first: bool, p: Piece) {
        if p.sa <= 0.0 && p.sb >= 0.0 {
            // Height at s = 0.
            self.z0 = self.z0.max(p.ga - p.sa * (p.k - p.c * p.sb));
        }
        if let Some(b) = piece_nearest(&p, self.zc, self.best) {
            (self.best, self.found, self.s, self.z) = (b.d2, true, b.s, b.z);
            (self.slope, self.wall) = (b.slope, 0.0);
        }
    }

    #[inline]
    fn wall(&mut self, s: f64, z_left: f64, z_right: f64) {
        let (lo, hi) = if z_left < z_right {
            (z_left, z_right)
        } else {
            (z_right, z_left)
        };
        if s == 0.0 {
            self.z0 = self.z0.max(hi);
        }
        let z = self.zc.clamp(lo, hi);
        let d2 = s * s + (z - self.zc) * (z - self.zc);
        if d2 < self.best {
            (self.best, self.found, self.s, self.z) = (d2, true, s, z);
            // The face's normal on the side of the lower ground (a step up faces -s).
            self.wall = if z_right > z_left { -1.0 } else { 1.0 };
        }
    }

    #[inline]
    fn point(&mut self, s: f64, z: f64) {
        if s == 0.0 {
            self.z0 = self.z0.max(z);
        }
        self.offer(s, z, 0.0);
    }
}

/// A point of a piece: position, height, slope there, squared distance from (0, zc).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PiecePoint {
    pub s: f64,
    pub z: f64,
    pub slope: f64,
    pub d2: f64,
}

/// The nearest of the points offered on one piece, if nearer than the bound it started from.
struct PieceBest {
    /// The piece's ends (sa, za, sb, zb).
    ends: [f64; 4],
    /// Its midpoint s and half length.
    sm: f64,
    half: f64,
    zc: f64,
    best: f64,
    out: Option<PiecePoint>,
}

impl PieceBest {
    /// Offers the point at t (about the midpoint, height z, slope zp) on the piece, its ends
    /// exactly.
    #[inline(always)]
    fn offer(&mut self, (t, z, zp): (f64, f64, f64)) {
        let [sa, za, sb, zb] = self.ends;
        let (s, z) = if t <= -self.half {
            (sa, za)
        } else if t >= self.half {
            (sb, zb)
        } else {
            (self.sm + t, z)
        };
        let d2 = s * s + (z - self.zc) * (z - self.zc);
        if d2 < self.best {
            self.best = d2;
            self.out = Some(PiecePoint {
                s,
                z,
                slope: zp,
                d2,
            });
        }
    }
}

/// The nearest point to (0, zc) of the piece `p`, if nearer than √best (module docs).
#[inline(always)]
pub(crate) fn piece_nearest(p: &Piece, zc: f64, best: f64) -> Option<PiecePoint> {
    let Piece {
        sa,
        sb,
        ga: za,
        gb: zb,
        c,
        k,
    } = *p;
    let len = sb - sa;
    // Bounding box of the piece: the quadratic departs from its chord by at most c·L²/4,
    // below it where c > 0.
    let dev = 0.25 * c * len * len;
    let (zlo, zhi) = if za < zb { (za, zb) } else { (zb, za) };
    let (zlo, zhi) = if c > 0.0 {
        (zlo - dev, zhi)
    } else {
        (zlo, zhi - dev)
    };
    let gap_s = sa.max(-sb).max(0.0);
    let gap_z = (zlo - zc).max(zc - zhi).max(0.0);
    if gap_s * gap_s + gap_z * gap_z >= best || len.is_nan() || len <= 0.0 {
        return None;
    }
    let half = 0.5 * len;
    let q = Quad {
        sm: sa + half,
        zm: 0.5 * (za + zb) - dev,
        k,
        c,
    };
    let mut pb = PieceBest {
        ends: [sa, za, sb, zb],
        sm: q.sm,
        half,
        zc,
        best,
        out: None,
    };
    if c == 0.0 {
        // A straight piece: the foot of the perpendicular, clamped to the piece (no division
        // when it is level, as on flat ground and on an obstacle's top).
        let t = if k == 0.0 {
            -q.sm
        } else {
            -(q.sm + k * (q.zm - zc)) / (1.0 + k * k)
        };
        let t = t.clamp(-half, half);
        pb.offer((t, q.zm + k * t, k));
        return pb.out;
    }
    // The piece's point nearest the slice centre (s = 0), about the midpoint.
    let t_ref = (-q.sm).clamp(-half, half);
    // g' >= 1 + 2c·(z - zc) > 0 over the box: convex on the whole piece.
    let worst = if c > 0.0 { zlo } else { zhi };
    if 1.0 + 2.0 * c * (worst - zc) > 0.0 {
        pb.offer(q.min_convex(zc, -half, half, t_ref));
        return pb.out;
    }
    split_nearest(&q, pb)
}

/// [`piece_nearest`] where the squared distance may be concave somewhere on the piece (a
/// valley narrower than the circle): g' < 0 between the roots of α + 6ck·t + 6c²·t², so the
/// piece is split there; the concave stretch's minimum lies at its ends.
#[cold]
#[inline(never)]
fn split_nearest(q: &Quad, mut pb: PieceBest) -> Option<PiecePoint> {
    let (k, c) = (q.k, q.c);
    let (half, zc) = (pb.half, pb.zc);
    let t_ref = (-q.sm).clamp(-half, half);
    let alpha = 1.0 + k * k + 2.0 * c * (q.zm - zc);
    let disc = k * k - alpha * (2.0 / 3.0);
    if disc <= 0.0 {
        pb.offer(q.min_convex(zc, -half, half, t_ref));
        return pb.out;
    }
    let root = disc.sqrt();
    let (r1, r2) = {
        let (a, b) = ((-k - root) / (2.0 * c), (-k + root) / (2.0 * c));
        if a < b {
            (a, b)
        } else {
            (b, a)
        }
    };
    // The piece's ends are candidates (the concave stretch may reach them).
    for t in [-half, half] {
        let (_, _, z, zp) = q.g(t, zc);
        pb.offer((t, z, zp));
    }
    if r1 > -half {
        let (lo, hi) = (-half, r1.min(half));
        pb.offer(q.min_convex(zc, lo, hi, t_ref.clamp(lo, hi)));
    }
    if r2 < half {
        let (lo, hi) = (r2.max(-half), half);
        pb.offer(q.min_convex(zc, lo, hi, t_ref.clamp(lo, hi)));
    }
    pb.out
}

/// The exact nearest point to (0, zc) of the section of `ground` plus `obstacles` along
/// origin + s·dir, s in [-reach, reach] (see [`super::Surface::section_closest`]).
#[inline]
pub(crate) fn nearest_in<P: Profile + ?Sized>(
    ground: &P,
    obstacles: &[Obstacle],
    origin: [f64; 2],
    dir: [f64; 2],
    reach: f64,
    zc: f64,
    bound: f64,
) -> Option<SectionClosest> {
    let mut n = Nearest::new(zc, bound);
    sweep_into(ground, obstacles, origin, dir, -reach, reach, &mut n);
    if !n.found && n.below() && bound < f64::INFINITY {
        // Under the surface and farther than the bound from it: the unbounded search.
        n = Nearest::new(zc, f64::INFINITY);
        sweep_into(ground, obstacles, origin, dir, -reach, reach, &mut n);
    }
    n.result()
}

/// [`nearest_in`] for a heightfield alone, with its range cut by a slope bound.
///
/// With h₀ = zc - z(0) > 0 the height of (0, zc) above the section and G a bound on the slope
/// along it, z(s) <= z(0) + G·|s|, so a point at s is nearer than h₀ (the distance of the point
/// below, which the search keeps) only if √(h₀² - s²) > h₀ - G·|s|, that is
/// |s| < 2·h₀·G / (1 + G²). A wheel resting on gentle ground thus walks only the few cells
/// under it, not the whole [-reach, reach].
#[inline]
pub(crate) fn nearest_on_heightfield(
    hf: &Heightfield,
    origin: [f64; 2],
    dir: [f64; 2],
    reach: f64,
    zc: f64,
    bound: f64,
) -> Option<SectionClosest> {
    if let Some(r) = hf.nearest_lean(origin, dir, reach, zc, bound) {
        return r;
    }
    let h0 = zc - hf.height_at(origin[0], origin[1]);
    if h0.is_nan() || h0 <= 0.0 {
        return nearest_in(hf, &[], origin, dir, reach, zc, bound);
    }
    let (p0, p1) = (
        [origin[0] - reach * dir[0], origin[1] - reach * dir[1]],
        [origin[0] + reach * dir[0], origin[1] + reach * dir[1]],
    );
    let lo = [p0[0].min(p1[0]), p0[1].min(p1[1])];
    let hi = [p0[0].max(p1[0]), p0[1].max(p1[1])];
    // 2h₀G >= 2h₀G/(1 + G²); margins of 1e-9 (relative) against rounding.
    let h = h0 * (1.0 + 1e-9);
    let cut = (2.0 * h * hf.slope_bound(lo, hi) * (1.0 + 1e-9)).min(reach);
    let mut n = Nearest::new(zc, bound.min(h));
    n.cut = cut;
    sweep_into(hf, &[], origin, dir, -cut, cut, &mut n);
    n.result()
}

/// The nearest point to (0, zc) of the line z = z0 + k·s, s in [-reach, reach] (a plane's
/// section), when nearer than `bound` or when (0, zc) lies under it: the foot of the
/// perpendicular, or the nearer end.
#[inline]
pub(crate) fn nearest_on_line(
    z0: f64,
    k: f64,
    reach: f64,
    zc: f64,
    bound: f64,
) -> Option<SectionClosest> {
    let h0 = zc - z0;
    let inv = 1.0 / (1.0 + k * k);
    let s = (k * h0 * inv).clamp(-reach, reach);
    let z = z0 + k * s;
    let dist2 = s * s + (z - zc) * (z - zc);
    let below = h0 < 0.0;
    (below || dist2 < bound * bound).then_some(SectionClosest {
        s,
        z,
        dist2,
        perp: [-k, 1.0],
        below,
        gradient: None,
    })
}

/// The nearest point to (0, zc) of a polyline (the default [`super::Surface::section_closest`]),
/// when nearer than `bound` or when (0, zc) lies under it.
pub(crate) fn polyline_closest(pts: &[[f64; 2]], zc: f64, bound: f64) -> Option<SectionClosest> {
    let first = pts.first()?;
    let (mut bs, mut bz) = (first[0], first[1]);
    let mut best = bs * bs + (bz - zc) * (bz - zc);
    let mut seg = [0.0, 0.0];
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        // The segment's bounding box is no nearer than the best so far: skip it.
        let gap_s = a[0].max(-b[0]).max(0.0);
        let gap_z = (a[1].min(b[1]) - zc).max(zc - a[1].max(b[1])).max(0.0);
        if gap_s * gap_s + gap_z * gap_z >= best {
            continue;
        }
        let (ds, dz) = (b[0] - a[0], b[1] - a[1]);
        let len2 = ds * ds + dz * dz;
        // Projection parameter u = num / len2 clamped to [0, 1]; divide only inside.
        let num = -a[0] * ds + (zc - a[1]) * dz;
        let u = if num <= 0.0 || len2 <= 0.0 {
            0.0
        } else if num >= len2 {
            1.0
        } else {
            num / len2
        };
        let (s, z) = (a[0] + u * ds, a[1] + u * dz);
        let d2 = s * s + (z - zc) * (z - zc);
        if d2 < best {
            (bs, bz, best, seg) = (s, z, d2, [ds, dz]);
        }
    }
    let below = zc < polyline_height_at_zero(pts);
    if !(below || best < bound * bound) {
        return None;
    }
    let perp = if seg[0] != 0.0 || seg[1] != 0.0 {
        [-seg[1], seg[0]]
    } else {
        [0.0, 1.0]
    };
    Some(SectionClosest {
        s: bs,
        z: bz,
        dist2: best,
        perp,
        below,
        gradient: None,
    })
}

/// Height of the polyline at s = 0 (the upper value at a wall there).
fn polyline_height_at_zero(pts: &[[f64; 2]]) -> f64 {
    let mut z = f64::NEG_INFINITY;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if a[0] <= 0.0 && b[0] >= 0.0 {
            let zz = if b[0] > a[0] {
                a[1] + (b[1] - a[1]) * (-a[0] / (b[0] - a[0]))
            } else {
                a[1].max(b[1])
            };
            z = z.max(zz);
        }
    }
    if z == f64::NEG_INFINITY {
        pts.first().map_or(f64::NEG_INFINITY, |p| p[1])
    } else {
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: dense sampling, then a golden-section polish around every local minimum
    /// of the samples.
    fn brute(sa: f64, za: f64, sb: f64, zb: f64, c: f64, zc: f64) -> f64 {
        let z = |s: f64| za + (s - sa) / (sb - sa) * (zb - za) + c * (s - sa) * (s - sb);
        let f = |s: f64| s * s + (z(s) - zc) * (z(s) - zc);
        let n = 20_000;
        let h = (sb - sa) / n as f64;
        let fs: Vec<f64> = (0..=n).map(|k| f(sa + k as f64 * h)).collect();
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let mut best = f64::INFINITY;
        for k in 0..=n {
            let left = if k > 0 { fs[k - 1] } else { f64::INFINITY };
            let right = if k < n { fs[k + 1] } else { f64::INFINITY };
            if fs[k] > left || fs[k] > right {
                continue;
            }
            let (mut a, mut b) = (
                (sa + (k as f64 - 1.0) * h).max(sa),
                (sa + (k as f64 + 1.0) * h).min(sb),
            );
            for _ in 0..200 {
                let (x1, x2) = (b - phi * (b - a), a + phi * (b - a));
                if f(x1) < f(x2) {
                    b = x2;
                } else {
                    a = x1;
                }
            }
            best = best.min(f(0.5 * (a + b))).min(fs[k]);
        }
        best
    }

    fn piece(sa: f64, ga: f64, sb: f64, gb: f64, c: f64) -> Piece {
        let k = (gb - ga) / (sb - sa);
        Piece {
            sa,
            sb,
            ga,
            gb,
            c,
            k,
        }
    }

    fn one_piece(sa: f64, za: f64, sb: f64, zb: f64, c: f64, zc: f64) -> SectionClosest {
        let mut n = Nearest::new(zc, f64::INFINITY);
        Sink::piece(&mut n, true, piece(sa, za, sb, zb, c));
        n.result().unwrap()
    }

    #[test]
    fn nearest_point_of_a_quadratic_matches_brute_force_convex_or_not() {
        // Pieces from gentle to curvatures far tighter than the circle (c up to 60 /m: a valley
        // of radius 8 mm under a centre 60 mm above it), stationary points inside and outside.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut nonconvex = 0;
        for _ in 0..2000 {
            let sa = -0.07 + 0.1 * next();
            let sb = sa + 0.005 + 0.06 * next();
            let za = 0.04 * (next() - 0.5);
            let zb = 0.04 * (next() - 0.5);
            let c = 120.0 * (next() - 0.5) * next() * next();
            let zc = 0.07 * next() - 0.005;
            let got = one_piece(sa, za, sb, zb, c, zc);
            let d2 = brute(sa, za, sb, zb, c, zc);
            assert!(
                (got.dist2.sqrt() - d2.sqrt()).abs() < 1e-12,
                "{sa} {za} {sb} {zb} {c} {zc}: {} vs {}",
                got.dist2.sqrt(),
                d2.sqrt()
            );
            // The point lies on the piece and has the reported distance.
            let z = za + (got.s - sa) / (sb - sa) * (zb - za) + c * (got.s - sa) * (got.s - sb);
            assert!(got.s >= sa && got.s <= sb && (got.z - z).abs() < 1e-14);
            assert!((got.s * got.s + (got.z - zc).powi(2) - got.dist2).abs() < 1e-15);
            let len = sb - sa;
            let zlo = za.min(zb) - (0.25 * c * len * len).max(0.0);
            if 1.0 + 2.0 * c * (zlo - zc) <= 0.0 {
                nonconvex += 1;
            }
        }
        assert!(nonconvex > 50, "only {nonconvex} non-convex pieces");
    }

    #[test]
    fn bound_walls_and_the_height_at_zero() {
        // Nothing nearer than the bound: no result, but the height at 0 is still known.
        let mut n = Nearest::new(0.1, 0.05);
        Sink::piece(&mut n, true, piece(-0.06, 0.0, 0.06, 0.0, 0.0));
        assert!(n.result().is_none());
        assert!(!n.below());
        // A wall at s = 0.02 from 0 up to 0.05: nearest at its top corner's height level.
        let mut n = Nearest::new(0.03, f64::INFINITY);
        Sink::piece(&mut n, true, piece(-0.06, 0.0, 0.02, 0.0, 0.0));
        n.wall(0.02, 0.0, 0.05);
        Sink::piece(&mut n, false, piece(0.02, 0.05, 0.06, 0.05, 0.0));
        let r = n.result().unwrap();
        assert_eq!((r.s, r.z, r.perp), (0.02, 0.03, [-1.0, 0.0]));
        assert!((r.dist2 - 0.02f64.powi(2)).abs() < 1e-18);
        // A wall at s = 0: the upper value decides "below".
        let mut n = Nearest::new(0.01, f64::INFINITY);
        Sink::piece(&mut n, true, piece(-0.06, 0.0, 0.0, 0.0, 0.0));
        n.wall(0.0, 0.0, 0.02);
        Sink::piece(&mut n, false, piece(0.0, 0.02, 0.06, 0.02, 0.0));
        assert!(n.below());
        assert_eq!(n.result().unwrap().dist2, 0.0);
    }
}
