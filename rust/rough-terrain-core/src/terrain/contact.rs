//! Wheel-terrain contact: a disc of radius r and width w against any [`Surface`].
//!
//! The wheel is not a point. Its heading is the horizontal direction h = normalize(a x z_up)
//! for the unit spin axis a (axle +y, pointing left, gives heading +x). The probe cuts vertical
//! sections of the surface along h through `slices` points across the width, at
//! c + t·a for t equally spaced over [-w/2, w/2] (the ends and the middle always among them),
//! each over s in [-r, r] about the slice centre; in each section it finds the point of the
//! surface nearest to the slice centre ([`Surface::section_closest`]: exact for heightfields
//! and obstacles), so a step or a bump edge is touched before the axle is over it
//! (envelopment). A wheel of width 0 (a chassis point) is one slice through its centre.
//!
//! # The contact patch: N parallel springs
//!
//! The slices are N parallel springs across the tire's width, each of stiffness k/N for the
//! tire's vertical stiffness k (the vehicle multiplies the returned penetration by k). Slice j
//! reaches into the surface by p_j along its normal n_j at the point P_j (below). The patch
//! returns
//!
//! - penetration p = (1/N)·Σ_j max(p_j, 0), so that k·p = Σ_j (k/N)·max(p_j, 0): on level
//!   ground, and on any slope with the axle parallel to it, every slice has the same p_j and p
//!   is that depth; a feature under one edge only carries a third of the stiffness (N = 3), as
//!   a tire touching with part of its width does;
//! - point P = Σ p_j·P_j / Σ p_j (over the slices in contact): the centre of the springs'
//!   forces;
//! - normal n = normalize(Σ p_j·n_j): the direction of their resultant.
//!
//! All three are continuous as slices enter or leave contact (their weight p_j goes to zero
//! there) and as the contact moves across the width: a wheel rolled by a tiny angle on flat
//! ground moves its point by that angle times w²/(6p) (three slices), instead of jumping from
//! one edge to the other as a deepest-slice rule does.
//!
//! # One slice: normal, penetration and point
//!
//! In a slice, the nearest point Q and the in-section unit normal n₂ (from Q toward the slice
//! centre C; from C toward Q when C is under the surface) give the longitudinal geometry. The
//! lateral slope m_l = ∇z(Q)·ℓ, ℓ = z_up x h the horizontal lateral direction, completes it:
//! with the section tangent t₁ = n₂z·h - n₂s·z_up and the lateral tangent t₂ = ℓ + m_l·z_up,
//! the slice normal is n_j = normalize(t₁ x t₂). The slice's distance along that normal is
//! d = ±|C - Q|·(n₂·n_j) (negative when C is under the surface), its penetration is
//! p_j = r - d, and its point is P_j = C - d·n_j. On any constant slope, and with the axle
//! parallel to it (the vehicle's own posture), this gives exactly the plane normal, the
//! penetration r minus the perpendicular distance of the slice centre, and the foot of that
//! perpendicular. On a vertical wall or a corner with no lateral slope it is the in-section
//! distance itself.
//!
//! # Approximations
//!
//! - Each slice of the tire is treated as a circle of radius r in the plane of h and the
//!   surface normal: a cambered wheel's true slice (an ellipse in a vertical plane) is not
//!   modelled, nor the rounded shoulder of the tire between slices. The `slices` points sample
//!   the width; features narrower than the slice spacing can fall between them.
//! - The lateral slope comes from the gradient at Q, so a side wall of a finite obstacle (a
//!   vertical face along h) pushes up or along the heading, never sideways.
//! - The section covers s in [-r, r]; where the surface's slope along the heading exceeds about
//!   45° the foot of the perpendicular can leave it, and the distance is to the nearest end.
//!
//! # Within one integrator step: record and replay
//!
//! The exact search is most of the cost of a derivative evaluation, and a midpoint or RK4 step
//! makes two or four of them while a wheel moves a few millimetres (the default scheme's
//! Adams-Bashforth steps make one, and search).
//! [`WheelProbe::contact_recorded`] searches and keeps, per slice, the element it found
//! within r + margin: a face (the foot of a perpendicular on a piece) or an edge (a kink of
//! the section: an obstacle's corner, a convex crease between heightfield cells). [`WheelProbe::contact_replayed`] re-evaluates the slices
//! at a nearby pose against those elements: the face's tangent plane, the edge's ridge. At the
//! recorded pose it equals the search to rounding; on planes and at corners it stays exact;
//! on the fractal reference terrain a 3 mm displacement (the midpoint stage of a 2 ms step at
//! 3 m/s) moves the depth by
//! 4.9 µm on average and 43 µm at worst, against a static tire deflection of about 1 mm (test
//! `replay_error_on_fractal_terrain_is_small_and_shrinks_with_the_displacement`). The vehicle
//! replays only away from obstacles' sharp edges ([`Surface::sharp_features_within`]), where a
//! slice can switch to a new element within the step.
//!
//! [`WheelProbe::contact`] does not allocate (the probe's buffer serves only surfaces that use
//! the default [`Surface::section_closest`]).

use nalgebra::Vector3;

use super::Surface;
use crate::error::{Result, SimError};

/// The wheel's contact with the surface: the patch of its slices (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelContact {
    /// Mean depth of the slices into the surface along their normals, (1/N)·Σ max(p_j, 0), m
    /// (> 0): the tire force is the tire stiffness times this.
    pub penetration: f64,
    /// Contact point (world), m: the slices' points weighted by their depths. On a plane with
    /// the axle parallel to it, the foot of the perpendicular from the wheel centre.
    pub point: Vector3<f64>,
    /// Unit contact normal (world): the slices' outward surface normals weighted by their
    /// depths, pointing out of the surface (toward the wheel centre when that is above the
    /// surface).
    pub normal: Vector3<f64>,
    /// Mean square depth (1/N)·Σ max(p_j, 0)², m²: the stored energy of the N parallel springs
    /// of stiffness k/N is k/2 times this (it equals `penetration²` when the slices agree).
    pub mean_square_penetration: f64,
}

/// Default number of slices across the width (both edges and the middle).
pub const DEFAULT_SLICES: usize = 3;

/// A wheel contact query with its own reusable section buffer.
#[derive(Debug, Clone)]
pub struct WheelProbe {
    slices: usize,
    section: Vec<[f64; 2]>,
}

impl Default for WheelProbe {
    fn default() -> Self {
        Self {
            slices: DEFAULT_SLICES,
            section: Vec::new(),
        }
    }
}

impl WheelProbe {
    /// A probe with `slices` sections across the width: odd, at least 3 (so that both edges and
    /// the middle are sampled), at most `MAX_SLICES` (what `PatchFeatures` holds).
    pub fn new(slices: usize) -> Result<Self> {
        if slices < 3 || slices % 2 == 0 || slices > MAX_SLICES {
            return Err(SimError::invalid(
                "slices",
                slices,
                format!("must be odd, at least 3 and at most {MAX_SLICES}"),
            ));
        }
        Ok(Self {
            slices,
            section: Vec::new(),
        })
    }

    /// Number of slices across the width (a wheel of width 0 uses one).
    pub fn slices(&self) -> usize {
        self.slices
    }

    /// Contact of the wheel with centre `centre` (world, m), unit spin axis `axle` (world),
    /// radius `radius` and width `width` (m) against `surface`: the patch of the module docs;
    /// `None` when no slice touches. Width 0 is one slice through the centre (a chassis
    /// point). An axle within 1e-9 rad of vertical has no heading; +x is used then.
    pub fn contact<S: Surface + ?Sized>(
        &mut self,
        surface: &S,
        centre: Vector3<f64>,
        axle: Vector3<f64>,
        radius: f64,
        width: f64,
    ) -> Option<WheelContact> {
        self.search(surface, centre, axle, radius, width, 0.0, None)
    }

    /// [`WheelProbe::contact`], also recording in `features` the element of the surface each
    /// slice found within `radius + margin` (m), for [`WheelProbe::contact_replayed`] while the
    /// wheel stays within `margin` of here.
    #[allow(clippy::too_many_arguments)]
    pub fn contact_recorded<S: Surface + ?Sized>(
        &mut self,
        surface: &S,
        centre: Vector3<f64>,
        axle: Vector3<f64>,
        radius: f64,
        width: f64,
        margin: f64,
        features: &mut PatchFeatures,
    ) -> Option<WheelContact> {
        self.search(surface, centre, axle, radius, width, margin, Some(features))
    }

    /// The patch from the elements recorded by [`WheelProbe::contact_recorded`], at a nearby
    /// pose: each slice against the tangent plane of its face, or the ridge of its edge (a
    /// kink of the section: an obstacle's corner, a convex crease of the heightfield). Exact
    /// at the recorded pose; for a displacement δ its error is the surface's curvature times
    /// δ²/2 on faces, and a slice's switch to another element (a valley narrower than the
    /// wheel) waits for the next recording. Slices with nothing within reach stay off.
    pub fn contact_replayed(
        &self,
        features: &PatchFeatures,
        centre: Vector3<f64>,
        axle: Vector3<f64>,
        radius: f64,
        width: f64,
    ) -> Option<WheelContact> {
        let (heading, _) = heading_of(axle);
        let n = self.slice_count(width);
        let mut patch = Patch::default();
        for (k, f) in features.slices.iter().take(n).enumerate() {
            let c = centre + axle * slice_offset(k, n, width);
            let (normal, d) = match f.kind {
                FeatureKind::Off => continue,
                FeatureKind::Face => (f.normal, (c - f.point).dot(&f.normal)),
                FeatureKind::Edge => {
                    let v = c - f.point;
                    let vs = v.dot(&heading);
                    let vz = v.z;
                    let (normal, inv) = slice_normal(vs, vz, f.lateral_slope, &heading, 1.0);
                    (normal, (vs * vs + vz * vz) * inv)
                }
            };
            patch.add(c, normal, d, radius);
        }
        patch.finish(n)
    }

    fn slice_count(&self, width: f64) -> usize {
        if width == 0.0 {
            1
        } else {
            self.slices
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn search<S: Surface + ?Sized>(
        &mut self,
        surface: &S,
        centre: Vector3<f64>,
        axle: Vector3<f64>,
        radius: f64,
        width: f64,
        margin: f64,
        mut features: Option<&mut PatchFeatures>,
    ) -> Option<WheelContact> {
        let (heading, lateral) = heading_of(axle);
        let dir = [heading.x, heading.y];
        let n = self.slice_count(width);
        // A slice's depth is along its 3-D normal, d = |C - Q|²/|n'| >= |C - Q|/√(1 + m_l²):
        // on a lateral slope m_l a slice touches while its in-section distance is up to
        // r·√(1 + m_l²). The search reaches that far for slopes up to 45° (m_l = 1), so that
        // depths grow from zero continuously as a slice nears the surface.
        let reach = (radius + margin) * std::f64::consts::SQRT_2;
        let mut patch = Patch::default();
        let tiny = (1e-12 * radius) * (1e-12 * radius);
        for k in 0..n {
            let c = centre + axle * slice_offset(k, n, width);
            let found =
                surface.section_closest([c.x, c.y], dir, reach, c.z, reach, &mut self.section);
            let Some(q) = found else {
                if let Some(f) = features.as_deref_mut() {
                    f.slices[k].kind = FeatureKind::Off;
                }
                continue;
            };
            let sign = if q.below { -1.0 } else { 1.0 };
            let qx = c.x + q.s * heading.x;
            let qy = c.y + q.s * heading.y;
            let g = q
                .gradient
                .unwrap_or_else(|| surface.height_gradient(qx, qy).1);
            let m_l = g[0] * lateral.x + g[1] * lateral.y;
            // n₂ = sign·(vs, vz)/|C - Q| with (vs, vz) = (-s, zc - z), the in-section offset of
            // C from Q; at C on the surface, the section's own normal.
            let [ps, pz] = q.perp;
            let (vs, vz, sn, len2) = if q.dist2 > tiny {
                (-q.s, c.z - q.z, sign, q.dist2)
            } else {
                (ps, pz, 1.0, ps * ps + pz * pz)
            };
            let (normal, inv) = slice_normal(vs, vz, m_l, &heading, sn);
            let d = q.dist2 * inv * (sign * sn);
            if let Some(f) = features.as_deref_mut() {
                // An edge when C - Q leaves the element's own normal (a kink's normal cone);
                // a face when they agree (the foot of a perpendicular), or C is on or under it.
                let cross = vs * pz - vz * ps;
                let edge = q.dist2 > tiny
                    && !q.below
                    && cross * cross > 1e-12 * len2 * (ps * ps + pz * pz);
                f.slices[k] = if edge {
                    SliceFeature {
                        kind: FeatureKind::Edge,
                        point: Vector3::new(qx, qy, q.z),
                        normal,
                        lateral_slope: m_l,
                    }
                } else {
                    SliceFeature {
                        kind: FeatureKind::Face,
                        point: c - normal * d,
                        normal,
                        lateral_slope: m_l,
                    }
                };
            }
            patch.add(c, normal, d, radius);
        }
        patch.finish(n)
    }
}

/// Horizontal heading h = normalize(a x z_up) of a wheel with axle `axle`, and the lateral
/// direction ℓ = z_up x h.
#[inline]
fn heading_of(axle: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    // a x z_up = (a_y, -a_x, 0).
    let norm = (axle.y * axle.y + axle.x * axle.x).sqrt();
    let heading = if norm > 1e-9 {
        let inv = 1.0 / norm;
        Vector3::new(axle.y * inv, -axle.x * inv, 0.0)
    } else {
        Vector3::x()
    };
    (heading, Vector3::new(-heading.y, heading.x, 0.0))
}

/// Offset along the axle of slice `k` of `n` across `width`.
#[inline]
fn slice_offset(k: usize, n: usize, width: f64) -> f64 {
    if n == 1 {
        0.0
    } else {
        width * (k as f64 / (n - 1) as f64 - 0.5)
    }
}

/// The slice normal n_j for the in-section offset (vs, vz) of C from Q and the lateral slope
/// m_l: t₁ x t₂ ∝ (vs·h + vz·m_l·(hy, -hx), vz) = n', |n'|² = |v|² + (vz·m_l)² (t₁, ℓ, n₂ are
/// orthonormal and right-handed), so d = |C - Q|·(n₂·n) = ±|C - Q|²/|n'|. Returns n_j (times
/// the sign `sn`) and sn/|n'|.
#[inline]
fn slice_normal(
    vs: f64,
    vz: f64,
    m_l: f64,
    heading: &Vector3<f64>,
    sn: f64,
) -> (Vector3<f64>, f64) {
    let w = vz * m_l;
    let inv = sn / (vs * vs + vz * vz + w * w).sqrt();
    (
        Vector3::new(
            (vs * heading.x + w * heading.y) * inv,
            (vs * heading.y - w * heading.x) * inv,
            vz * inv,
        ),
        inv,
    )
}

/// Running sums of the slices' springs.
#[derive(Default)]
struct Patch {
    sum_p: f64,
    sum_p2: f64,
    sum_point: Vector3<f64>,
    sum_normal: Vector3<f64>,
}

impl Patch {
    /// Slice with centre `c` at distance `d` along its normal `normal`.
    #[inline]
    fn add(&mut self, c: Vector3<f64>, normal: Vector3<f64>, d: f64, radius: f64) {
        let p = radius - d;
        if p > 0.0 {
            self.sum_p += p;
            self.sum_p2 += p * p;
            self.sum_point += (c - normal * d) * p;
            self.sum_normal += normal * p;
        }
    }

    #[inline]
    fn finish(self, n: usize) -> Option<WheelContact> {
        (self.sum_p > 0.0).then(|| WheelContact {
            penetration: self.sum_p / n as f64,
            point: self.sum_point / self.sum_p,
            normal: self.sum_normal.normalize(),
            mean_square_penetration: self.sum_p2 / n as f64,
        })
    }
}

/// Most slices of a probe (and so of the elements [`PatchFeatures`] holds).
pub const MAX_SLICES: usize = 7;

#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum FeatureKind {
    /// Nothing within reach.
    #[default]
    Off,
    /// The foot of a perpendicular on a piece: replayed as the tangent plane there.
    Face,
    /// A kink of the section: replayed as a ridge through the point.
    Edge,
}

/// The surface element one slice found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct SliceFeature {
    kind: FeatureKind,
    /// Face: the foot of the perpendicular; edge: the kink (world, m).
    point: Vector3<f64>,
    /// Face: its unit normal (world).
    normal: Vector3<f64>,
    /// Edge: the surface's slope along the lateral direction there.
    lateral_slope: f64,
}

/// The elements the slices of one wheel found ([`WheelProbe::contact_recorded`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PatchFeatures {
    slices: [SliceFeature; MAX_SLICES],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{Heightfield, Obstacle, Terrain};

    const R: f64 = 0.061;
    const W: f64 = 0.066;

    fn near(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn near_v(a: Vector3<f64>, b: Vector3<f64>, tol: f64) -> bool {
        (a - b).norm() <= tol
    }

    #[test]
    fn flat_ground_and_airborne() {
        let t = Terrain::flat();
        let mut p = WheelProbe::default();
        let c = p
            .contact(&t, Vector3::new(0.3, -0.2, 0.059), Vector3::y(), R, W)
            .unwrap();
        assert!(near(c.penetration, R - 0.059, 1e-15));
        assert!(near_v(c.normal, Vector3::z(), 1e-15));
        assert!(near_v(c.point, Vector3::new(0.3, -0.2, 0.0), 1e-12));
        assert!(p
            .contact(&t, Vector3::new(0.3, -0.2, R + 1e-6), Vector3::y(), R, W)
            .is_none());
        // Centre under the surface: still pushed up, penetration r + depth.
        let c = p
            .contact(&t, Vector3::new(0.0, 0.0, -0.01), Vector3::y(), R, W)
            .unwrap();
        assert!(near(c.penetration, R + 0.01, 1e-15));
        assert!(near_v(c.normal, Vector3::z(), 1e-15));
    }

    #[test]
    fn heading_is_axle_cross_up() {
        // A step ahead along +x is felt by a wheel with axle +y only if its heading is ±x; a
        // step along y is not seen by that wheel's sections. Axle -x gives heading +y.
        let t = Terrain::flat().with_obstacle(Obstacle::bump(0.05, 1.0, 0.04).unwrap());
        let mut p = WheelProbe::default();
        let centre = Vector3::new(0.0, 0.0, R + 0.001);
        assert!(p.contact(&t, centre, Vector3::y(), R, W).is_some());
        assert!(p.contact(&t, centre, -Vector3::x(), R, W).is_none());
        let t = Terrain::flat().with_obstacle(
            Obstacle::bump(-10.0, 20.0, 0.04)
                .unwrap()
                .with_lateral_extent(0.05, 1.0)
                .unwrap(),
        );
        assert!(p.contact(&t, centre, -Vector3::x(), R, W).is_some());
    }

    #[test]
    fn vertical_step_corner_touches_before_the_axle_is_over_it() {
        let (h, xe) = (0.03, 1.0);
        let t = Terrain::flat().with_obstacle(Obstacle::bump(xe, 5.0, h).unwrap());
        let zc = R + 0.001; // just off the ground
        let reach = (R * R - (zc - h) * (zc - h)).sqrt();
        let mut p = WheelProbe::default();
        let at = |dx: f64| Vector3::new(xe - dx, 0.4, zc);
        assert!(p
            .contact(&t, at(reach + 1e-6), Vector3::y(), R, W)
            .is_none());
        let c = p.contact(&t, at(reach - 1e-6), Vector3::y(), R, W).unwrap();
        assert!(c.penetration > 0.0 && c.penetration < 1e-5);
        assert!(reach > 0.05, "contact starts {reach} m before the edge");
        for dx in [0.045, 0.03, 0.01, 0.001] {
            let c = p.contact(&t, at(dx), Vector3::y(), R, W).unwrap();
            let dist = (dx * dx + (zc - h) * (zc - h)).sqrt();
            assert!(
                near(c.penetration, R - dist, 1e-12),
                "dx {dx}: {} vs {}",
                c.penetration,
                R - dist
            );
            let want = Vector3::new(-dx, 0.0, zc - h) / dist;
            assert!(near_v(c.normal, want, 1e-12), "dx {dx}: {:?}", c.normal);
            assert!(
                near_v(c.point, Vector3::new(xe, at(dx).y, h), 1e-12),
                "{:?}",
                c.point
            );
        }
        // Past the edge the top face below the centre is closest.
        let c = p.contact(&t, at(-0.005), Vector3::y(), R, W).unwrap();
        assert!(near(c.penetration, R - (zc - h), 1e-12) && near_v(c.normal, Vector3::z(), 1e-12));
        // Resting on the ground in front of it: the deeper of ground and corner.
        let zc = R - 0.002;
        for dx in [0.06, 0.05, 0.04] {
            let c = p
                .contact(&t, Vector3::new(xe - dx, 0.0, zc), Vector3::y(), R, W)
                .unwrap();
            let corner = R - (dx * dx + (zc - h) * (zc - h)).sqrt();
            assert!(near(c.penetration, corner.max(0.002), 1e-12), "dx {dx}");
        }
    }

    #[test]
    fn wall_face_above_the_wheel() {
        // A 0.1 m wall (taller than the wheel): the face at the centre's height is closest.
        let t = Terrain::flat().with_obstacle(Obstacle::bump(1.0, 1.0, 0.1).unwrap());
        let mut p = WheelProbe::default();
        let c = p
            .contact(
                &t,
                Vector3::new(1.0 - 0.05, 0.0, R + 0.002),
                Vector3::y(),
                R,
                W,
            )
            .unwrap();
        assert!(near(c.penetration, R - 0.05, 1e-12));
        assert!(near_v(c.normal, -Vector3::x(), 1e-12));
        assert!(near_v(c.point, Vector3::new(1.0, 0.0, R + 0.002), 1e-12));
    }

    #[test]
    fn trailing_edge_of_a_bump() {
        // The 2x4 (38 mm x 89 mm): centre beyond the trailing edge, above the ground.
        let (x0, len, h) = (0.5, 0.089, 0.038);
        let t = Terrain::flat().with_obstacle(Obstacle::bump(x0, len, h).unwrap());
        let xb = x0 + len;
        let mut p = WheelProbe::default();
        for (dx, zc) in [(0.02, h + R - 0.01), (0.04, h + 0.03)] {
            let c = p
                .contact(&t, Vector3::new(xb + dx, 0.0, zc), Vector3::y(), R, W)
                .unwrap();
            let dist = (dx * dx + (zc - h) * (zc - h)).sqrt();
            let ground = R - zc;
            assert!(
                near(c.penetration, (R - dist).max(ground), 1e-12),
                "dx {dx}"
            );
            if R - dist > ground {
                assert!(near_v(
                    c.normal,
                    Vector3::new(dx, 0.0, zc - h) / dist,
                    1e-12
                ));
            }
        }
        // On the top: flat contact with the top face.
        let c = p
            .contact(
                &t,
                Vector3::new(x0 + 0.5 * len, 0.0, h + R - 0.003),
                Vector3::y(),
                R,
                W,
            )
            .unwrap();
        assert!(near(c.penetration, 0.003, 1e-12) && near_v(c.normal, Vector3::z(), 1e-12));
    }

    #[test]
    fn constant_slope_in_any_direction_gives_the_plane_normal() {
        let (gx, gy) = (0.21, -0.13);
        let t = Terrain::plane(0.02, [gx, gy]).unwrap();
        let plane = |x: f64, y: f64| 0.02 + gx * x + gy * y;
        let n_plane = Vector3::new(-gx, -gy, 1.0).normalize();
        let mut p = WheelProbe::new(5).unwrap();
        for psi in [0.0f64, 0.7, 2.0, -2.6, 4.0] {
            let h = Vector3::new(psi.cos(), psi.sin(), 0.0);
            let lat = Vector3::new(-h.y, h.x, 0.0);
            let m_l = gx * lat.x + gy * lat.y;
            // Axle parallel to the plane, perpendicular to the heading (the vehicle's posture).
            let axle = (lat + Vector3::z() * m_l).normalize();
            let (xc, yc) = (0.3, -0.4);
            let perp = 0.05; // perpendicular distance of the centre from the plane
            let centre =
                Vector3::new(xc, yc, 0.0) + Vector3::new(0.0, 0.0, plane(xc, yc)) + n_plane * perp;
            let c = p.contact(&t, centre, axle, R, W).unwrap();
            assert!(
                near(c.penetration, R - perp, 1e-12),
                "psi {psi}: {}",
                c.penetration
            );
            assert!(
                near_v(c.normal, n_plane, 1e-12),
                "psi {psi}: {:?}",
                c.normal
            );
            // Every slice has the same depth, so the point is the mean of their feet: the foot
            // of the perpendicular from the wheel centre.
            assert!(
                near_v(c.point, centre - n_plane * perp, 1e-12),
                "psi {psi}: {:?}",
                c.point
            );
        }
    }

    /// The patch of `slices` slices of a wheel with a horizontal axle on the plane
    /// z = z0 + g·(x, y), from each slice's own closed form: slice j at c + t_j·ℓ sits e_j above
    /// the plane vertically, so its perpendicular distance is d_j = e_j·n_z, its depth
    /// p_j = r - d_j, its foot P_j = c_j - d_j·n (n the plane normal).
    fn tilted_plane_patch(
        plane: impl Fn(f64, f64) -> f64,
        n: Vector3<f64>,
        centre: Vector3<f64>,
        lat: Vector3<f64>,
        slices: usize,
    ) -> Option<(f64, Vector3<f64>)> {
        let (mut sum_p, mut sum_pp) = (0.0, Vector3::zeros());
        for k in 0..slices {
            let t = W * (k as f64 / (slices - 1) as f64 - 0.5);
            let cj = centre + lat * t;
            let d = (cj.z - plane(cj.x, cj.y)) * n.z;
            let pj = R - d;
            if pj > 0.0 {
                sum_p += pj;
                sum_pp += (cj - n * d) * pj;
            }
        }
        (sum_p > 0.0).then(|| (sum_p / slices as f64, sum_pp / sum_p))
    }

    #[test]
    fn patch_on_a_laterally_tilted_plane_has_the_closed_form() {
        let (gx, gy) = (0.21, -0.13);
        let t = Terrain::plane(0.02, [gx, gy]).unwrap();
        let plane = |x: f64, y: f64| 0.02 + gx * x + gy * y;
        let n_plane = Vector3::new(-gx, -gy, 1.0).normalize();
        let mut partial = 0;
        for slices in [3, 5] {
            let mut p = WheelProbe::new(slices).unwrap();
            for psi in [0.0f64, 0.7, 2.0, -2.6, 4.0] {
                let h = Vector3::new(psi.cos(), psi.sin(), 0.0);
                let lat = Vector3::new(-h.y, h.x, 0.0);
                let m_l = gx * lat.x + gy * lat.y;
                // Deep (every slice touches) and shallow (the downhill edge is off the ground).
                for perp in [0.05, R - 0.003] {
                    let centre = Vector3::new(0.3, -0.4, plane(0.3, -0.4)) + n_plane * perp;
                    let c = p.contact(&t, centre, lat, R, W).unwrap();
                    let (pen, point) = tilted_plane_patch(plane, n_plane, centre, lat, slices)
                        .expect("in contact");
                    assert!(near(c.penetration, pen, 1e-12), "psi {psi} perp {perp}");
                    assert!(near_v(c.point, point, 1e-12), "psi {psi}: {:?}", c.point);
                    assert!(near_v(c.normal, n_plane, 1e-12));
                    // All slices in contact: the mean depth is the centre slice's, and the
                    // feet foot + t_j·(ℓ + μ·n) (μ = m_l·n_z, the slices' distances falling by
                    // t_j·μ) weighted by p_j = p + t_j·μ average to
                    // foot + (ℓ + μ·n)·μ·Σt²/(N·p).
                    let e = (centre.z - plane(centre.x, centre.y)) * n_plane.z;
                    let mu = m_l * n_plane.z;
                    let edge_depth = R - e - (W / 2.0) * mu.abs();
                    if edge_depth > 0.0 {
                        assert!(near(c.penetration, R - e, 1e-12));
                        let sum_t2: f64 = (0..slices)
                            .map(|k| (W * (k as f64 / (slices - 1) as f64 - 0.5)).powi(2))
                            .sum();
                        let shift = mu * sum_t2 / (slices as f64 * (R - e));
                        let foot = centre - n_plane * e;
                        let want = foot + (lat + n_plane * mu) * shift;
                        assert!(near_v(c.point, want, 1e-12), "psi {psi}");
                    } else {
                        partial += 1;
                        // The lifted edge's negative depth no longer offsets the uphill one.
                        assert!(c.penetration > R - e);
                    }
                }
            }
        }
        assert!(partial >= 5, "{partial}");
    }

    #[test]
    fn patch_is_continuous_as_the_axle_tilts_through_level() {
        // Flat ground, centre 2 mm low, axle rolled by θ about the heading (+x). With all three
        // slices down the depth is R - zc for every θ and the point sits
        // -sin θ·cos θ·W²/(6(R - zc)) to the side; from sin θ = 0.002/(W/2) an edge lifts off.
        // A deepest-slice rule jumps W/2 to either side as θ crosses 0.
        let t = Terrain::flat();
        let mut p = WheelProbe::default();
        let zc = R - 0.002;
        let centre = Vector3::new(0.4, 0.2, zc);
        let at = |p: &mut WheelProbe, th: f64| {
            p.contact(&t, centre, Vector3::new(0.0, th.cos(), th.sin()), R, W)
                .unwrap()
        };
        let step = 1e-4;
        let mut prev = at(&mut p, -0.1);
        let mut lifted = 0;
        for k in 1..=2000 {
            let th = -0.1 + k as f64 * step;
            let c = at(&mut p, th);
            assert!(near_v(c.normal, Vector3::z(), 1e-15), "θ {th}");
            assert!(near(c.point.z, 0.0, 1e-15) && near(c.point.x, centre.x, 1e-15));
            // No jumps: changes of O(Δθ).
            assert!(
                (c.penetration - prev.penetration).abs() <= 0.02 * step,
                "θ {th}"
            );
            assert!((c.point - prev.point).norm() <= 1.0 * step, "θ {th}");
            if (W / 2.0) * th.sin().abs() < 0.002 {
                assert!(near(c.penetration, R - zc, 1e-15), "θ {th}");
                let side = -th.sin() * th.cos() * W * W / (6.0 * (R - zc));
                assert!(near(c.point.y - centre.y, side, 1e-12), "θ {th}");
            } else {
                // The lower edge is off: (1/3)·(p_mid + p_high).
                lifted += 1;
                let pen = (2.0 * (R - zc) + (W / 2.0) * th.sin().abs()) / 3.0;
                assert!(near(c.penetration, pen, 1e-15), "θ {th}");
            }
            prev = c;
        }
        assert!(lifted > 500, "{lifted}");
        // Through level itself: the point stays under the centre.
        for th in [-1e-9, 0.0, 1e-9] {
            let c = at(&mut p, th);
            assert!((c.point.y - centre.y).abs() < 1e-9, "θ {th}: {:?}", c.point);
        }
    }

    #[test]
    fn chassis_point_of_width_zero_is_one_slice() {
        // A 5 mm sphere (width 0): one section through its centre, whatever the probe's slice
        // count, with the single-slice closed forms.
        const RP: f64 = 0.005;
        let (h, xe) = (0.03, 1.0);
        let step = Terrain::flat().with_obstacle(Obstacle::bump(xe, 5.0, h).unwrap());
        let (dx, zc) = (0.003, h + 0.002);
        let centre = Vector3::new(xe - dx, 0.1, zc);
        let dist = (dx * dx + (zc - h) * (zc - h)).sqrt();
        for slices in [3, 7] {
            let mut p = WheelProbe::new(slices).unwrap();
            // Against the step's corner.
            let c = p.contact(&step, centre, Vector3::y(), RP, 0.0).unwrap();
            assert!(near(c.penetration, RP - dist, 1e-12), "{}", c.penetration);
            assert!(near_v(c.point, Vector3::new(xe, 0.1, h), 1e-12));
            let want = Vector3::new(-dx, 0.0, zc - h) / dist;
            assert!(near_v(c.normal, want, 1e-12));
            // On a slope with the axle horizontal: the perpendicular distance of the centre
            // (no width, so no lateral averaging).
            let (gx, gy) = (0.1, 0.25);
            let plane = Terrain::plane(0.0, [gx, gy]).unwrap();
            let n = Vector3::new(-gx, -gy, 1.0).normalize();
            let centre = Vector3::new(0.2, 0.3, 0.0) + n * 0.004;
            let foot_z = gx * 0.2 + gy * 0.3;
            let centre = centre + Vector3::z() * foot_z;
            let c = p.contact(&plane, centre, Vector3::y(), RP, 0.0).unwrap();
            assert!(near(c.penetration, RP - 0.004, 1e-12));
            assert!(near_v(c.normal, n, 1e-12));
            assert!(near_v(c.point, centre - n * 0.004, 1e-12));
            // Out of reach.
            assert!(p
                .contact(&plane, centre + n * 0.0011, Vector3::y(), RP, 0.0)
                .is_none());
        }
    }

    #[test]
    fn fractal_ridges_match_a_brute_force_minimum_distance() {
        // Heights vary along x only, so the lateral slope is zero and every slice's answer is
        // the 2-D minimum distance from its centre to the true (bilinear) profile, found here by
        // dense sampling.
        let n = 65;
        let hf1d = crate::terrain::midpoint_displacement(6, 2.5, 1.0, 0.08, 5).unwrap();
        let row: Vec<f64> = (0..n).map(|i| hf1d.at(i, 20)).collect();
        let z: Vec<f64> = (0..n * 3).map(|k| row[k % n]).collect();
        let hf = Heightfield::new(n, 3, 1.0 / 64.0, [0.0, -0.02], z).unwrap();
        let t = Terrain::on_heightfield(hf.clone());
        let mut p = WheelProbe::default();
        let mut touched = 0;
        for k in 0..40 {
            let xc = 0.1 + 0.02 * k as f64;
            let zc = hf.height(xc, 0.0) + R - 0.004 + 0.006 * ((k * 7 % 5) as f64 / 4.0 - 0.5);
            let mut best = f64::INFINITY;
            for i in 0..=40_000 {
                let s = -R + 2.0 * R * i as f64 / 40_000.0;
                let zs = hf.height(xc + s, 0.0);
                best = best.min((s * s + (zs - zc) * (zs - zc)).sqrt());
            }
            let got = p.contact(&t, Vector3::new(xc, 0.0, zc), Vector3::y(), R, W);
            if R - best > 1e-4 {
                let c = got.expect("in contact");
                touched += 1;
                // The exact nearest point; the tolerance covers the sampling's error.
                assert!(
                    near(c.penetration, R - best, 2e-5),
                    "x {xc}: {} vs {}",
                    c.penetration,
                    R - best
                );
                assert!(c.normal.y.abs() < 1e-12 && near(c.normal.norm(), 1.0, 1e-12));
                let centre_dir = (Vector3::new(xc, 0.0, zc) - c.point).normalize();
                assert!(near_v(centre_dir, c.normal, 1e-9));
            } else if R - best < -1e-4 {
                assert!(got.is_none());
            }
        }
        assert!(touched > 20);
    }

    fn same_contact(a: Option<WheelContact>, b: Option<WheelContact>, tol: f64) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some(a), Some(b)) => {
                near(a.penetration, b.penetration, tol)
                    && near(
                        a.mean_square_penetration,
                        b.mean_square_penetration,
                        tol * R,
                    )
                    && near_v(a.point, b.point, tol * 10.0)
                    && near_v(a.normal, b.normal, tol * 100.0)
            }
            _ => false,
        }
    }

    /// Asserts that replaying `f` at (c, a) gives the search's contact there, to rounding.
    fn assert_replay_exact(
        p: &mut WheelProbe,
        f: &PatchFeatures,
        t: &Terrain,
        c: Vector3<f64>,
        a: Vector3<f64>,
    ) -> Option<WheelContact> {
        let exact = p.contact(t, c, a, R, W);
        let replayed = p.contact_replayed(f, c, a, R, W);
        assert!(
            same_contact(replayed, exact, 1e-15),
            "at {c:?}: {replayed:?} vs {exact:?}"
        );
        exact
    }

    /// Wheel centre and axle.
    type Pose = (Vector3<f64>, Vector3<f64>);

    /// Poses over a fractal terrain: centres near rest height, yawed and rolled axles.
    fn fractal_poses() -> (Terrain, Vec<Pose>) {
        let hf = crate::terrain::midpoint_displacement(8, 2.3, 8.0, 0.05, 3).unwrap();
        let poses = (0..400)
            .map(|k| {
                let f = k as f64;
                let (x, y) = (1.0 + 0.0137 * f, 2.0 + 0.0071 * f);
                let z = hf.height(x, y) + R - 0.004 + 0.004 * (f * 0.37).sin();
                let (yaw, roll) = (0.9 * (f * 0.11).sin(), 0.1 * (f * 0.23).cos());
                let axle =
                    Vector3::new(-yaw.sin() * roll.cos(), yaw.cos() * roll.cos(), roll.sin());
                (Vector3::new(x, y, z), axle)
            })
            .collect();
        (Terrain::on_heightfield(hf), poses)
    }

    #[test]
    fn replay_at_the_recorded_pose_is_the_search() {
        let (t, poses) = fractal_poses();
        let bump = Terrain::flat().with_obstacle(Obstacle::bump(1.0, 0.089, 0.025).unwrap());
        let mut p = WheelProbe::default();
        let mut f = PatchFeatures::default();
        let mut touching = 0;
        for &(c, a) in &poses {
            let rec = p.contact_recorded(&t, c, a, R, W, 0.006, &mut f);
            let exact = assert_replay_exact(&mut p, &f, &t, c, a);
            assert!(
                same_contact(exact, rec, 1e-15),
                "recording changed the search: {exact:?} vs {rec:?}"
            );
            touching += usize::from(exact.is_some());
        }
        assert!(touching > 300, "{touching}");
        // Faces, corners and walls of a bump.
        for k in 0..200 {
            let c = Vector3::new(0.9 + 0.001 * k as f64, 0.0, R + 0.02 - 0.0002 * k as f64);
            p.contact_recorded(&bump, c, Vector3::y(), R, W, 0.006, &mut f);
            assert_replay_exact(&mut p, &f, &bump, c, Vector3::y());
        }
    }

    #[test]
    fn replay_is_exact_on_a_plane_and_on_a_corner() {
        let mut p = WheelProbe::default();
        let mut f = PatchFeatures::default();
        let (gx, gy) = (0.12, -0.2);
        let plane = Terrain::plane(0.01, [gx, gy]).unwrap();
        let n = Vector3::new(-gx, -gy, 1.0).normalize();
        let a = Vector3::new(-0.3_f64.sin(), 0.3_f64.cos(), 0.05).normalize();
        let c = Vector3::new(0.2, 0.3, 0.01 + gx * 0.2 + gy * 0.3) + n * (R - 0.002);
        p.contact_recorded(&plane, c, a, R, W, 0.006, &mut f);
        // A step's worth of travel, and a slight yaw and roll of the axle.
        let c2 = c + Vector3::new(0.004, -0.001, -0.0007);
        let a2 = (a + Vector3::new(0.01, 0.0, -0.01)).normalize();
        assert!(assert_replay_exact(&mut p, &f, &plane, c2, a2).is_some());
        // Ahead of a bump's leading corner, touching it only: the corner stays the nearest
        // element as the wheel moves closer.
        let (xe, h) = (1.0, 0.025);
        let bump = Terrain::flat().with_obstacle(Obstacle::bump(xe, 0.089, h).unwrap());
        let c = Vector3::new(xe - 0.03, 0.0, h + 0.052);
        let first = p.contact_recorded(&bump, c, Vector3::y(), R, W, 0.006, &mut f);
        assert!(near_v(
            first.unwrap().point,
            Vector3::new(xe, 0.0, h),
            1e-12
        ));
        let c2 = c + Vector3::new(0.003, 0.0, -0.0008);
        let exact = assert_replay_exact(&mut p, &f, &bump, c2, Vector3::y());
        assert!(exact.unwrap().penetration > first.unwrap().penetration);
    }

    #[test]
    fn replay_error_on_fractal_terrain_is_small_and_shrinks_with_the_displacement() {
        // A face's tangent plane departs from the surface by curvature·δ²/2; past a crease of
        // the heightfield (a cell edge) it departs linearly, until the next recording.
        let (t, poses) = fractal_poses();
        let mut p = WheelProbe::default();
        let mut f = PatchFeatures::default();
        let dir = Vector3::new(0.8, 0.6, -0.1).normalize();
        let err = |p: &mut WheelProbe, f: &mut PatchFeatures, delta: f64| -> (f64, f64) {
            let (mut sum, mut worst) = (0.0, 0.0_f64);
            for &(c, a) in &poses {
                p.contact_recorded(&t, c, a, R, W, 2.0 * delta, f);
                let c2 = c + dir * delta;
                let e = match (
                    p.contact(&t, c2, a, R, W),
                    p.contact_replayed(f, c2, a, R, W),
                ) {
                    (Some(x), Some(y)) => (x.penetration - y.penetration).abs(),
                    (None, None) => 0.0,
                    (Some(x), None) | (None, Some(x)) => x.penetration,
                };
                sum += e;
                worst = worst.max(e);
            }
            (sum / poses.len() as f64, worst)
        };
        let (mean_3, worst_3) = err(&mut p, &mut f, 0.003);
        let (mean_15, _) = err(&mut p, &mut f, 0.0015);
        // 3 mm is the midpoint stage of a 2 ms step at 3 m/s; the static tire deflection is
        // about 1 mm.
        eprintln!("replay error at 3 mm: mean {mean_3:e} worst {worst_3:e}; at 1.5 mm {mean_15:e}");
        assert!(
            mean_3 < 1e-5 && worst_3 < 2e-4,
            "mean {mean_3:e} worst {worst_3:e}"
        );
        assert!(mean_3 > 2.0 * mean_15, "{mean_3:e} vs {mean_15:e}");
    }

    #[test]
    fn slices_must_be_odd_and_at_least_three() {
        assert!(WheelProbe::new(1).is_err());
        assert!(WheelProbe::new(MAX_SLICES + 2).is_err());
        let e = WheelProbe::new(4).unwrap_err().to_string();
        assert!(e.contains("slices") && e.contains('4'), "{e}");
        assert_eq!(WheelProbe::new(7).unwrap().slices(), 7);
    }
}
