//! The validation obstacles of sections 3.2-3.5 (impulse bump, ramp, negative obstacle) and
//! the composite [`Terrain`]: a ground (plane or [`Heightfield`]) plus obstacles whose height
//! offsets add to the ground's.
//!
//! Obstacles lie across the x axis (the path runs along +x): each has a leading edge at
//! `x_start`, a profile along x, and a lateral extent that is either infinite or the closed
//! band y in [y_min, y_max]. Their edges are exact: a wall is a jump of the height, which
//! [`Surface::section`] returns as two points with the same s, never smeared by a grid.
//! On fractal ground an obstacle follows the ground (its top is ground + height): a board laid
//! on uneven ground.
//!
//! **At a wall** [`Surface::height`] returns the upper value (the solid's top edge): a bump or
//! ramp holds its closed x range and lateral band; a ditch is open, so its rim belongs to the
//! ground around it.

use std::sync::Arc;

use nalgebra::Vector3;

use super::heightfield::{GridStorage, Heightfield};
use super::nearest::{nearest_in, nearest_on_heightfield, nearest_on_line};
use super::section::{crossing, sweep, Piece, PieceSink, Profile};
use super::{SectionClosest, Surface};
use crate::error::{check_finite, check_positive, Result, SimError};
use crate::params::{BumpParams, DitchParams, RampParams};

/// Cross-section of an obstacle along the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObstacleShape {
    /// Rectangular block: the height rises by `height` over x in [x_start, x_start + length],
    /// with vertical walls at both ends.
    Bump {
        /// Length along x, m.
        length: f64,
        /// Height, m.
        height: f64,
    },
    /// Incline rising linearly from 0 at x_start to `height` at x_start + length, then a
    /// vertical drop-off back to the ground.
    Ramp {
        /// Length of the incline along x, m.
        length: f64,
        /// Height of the top edge, m.
        height: f64,
    },
    /// Rectangular trench: the height drops by `depth` over x in (x_start, x_start + width),
    /// with vertical walls at both ends.
    Ditch {
        /// Width along x, m.
        width: f64,
        /// Depth, m.
        depth: f64,
    },
}

/// One obstacle placed on the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    shape: ObstacleShape,
    x_start: f64,
    x_end: f64,
    lateral: Option<[f64; 2]>,
    /// Offset inside = base + rise·(x - x_start)/len.
    base: f64,
    rise: f64,
    len: f64,
    /// rise / len, the gradient inside.
    slope: f64,
    /// Whether the obstacle holds its boundary (positive obstacles) or not (the ditch).
    closed: bool,
}

impl Obstacle {
    fn build(shape: ObstacleShape, x_start: f64) -> Result<Self> {
        check_finite("x_start", x_start)?;
        let (len, base, rise, closed) = match shape {
            ObstacleShape::Bump { length, height } => {
                check_positive("bump.length", length)?;
                check_positive("bump.height", height)?;
                (length, height, 0.0, true)
            }
            ObstacleShape::Ramp { length, height } => {
                check_positive("ramp.length", length)?;
                check_positive("ramp.height", height)?;
                (length, 0.0, height, true)
            }
            ObstacleShape::Ditch { width, depth } => {
                check_positive("ditch.width", width)?;
                check_positive("ditch.depth", depth)?;
                (width, -depth, 0.0, false)
            }
        };
        let x_end = x_start + len;
        Ok(Self {
            shape,
            x_start,
            x_end,
            lateral: None,
            base,
            rise,
            len: x_end - x_start,
            slope: rise / len,
            closed,
        })
    }

    /// An impulse bump (rectangular block) with its leading edge at `x_start`.
    pub fn bump(x_start: f64, length: f64, height: f64) -> Result<Self> {
        Self::build(ObstacleShape::Bump { length, height }, x_start)
    }

    /// A ramp rising from `x_start` to `height` over `length`, then dropping off vertically.
    pub fn ramp(x_start: f64, length: f64, height: f64) -> Result<Self> {
        Self::build(ObstacleShape::Ramp { length, height }, x_start)
    }

    /// A ditch (negative obstacle) with its near wall at `x_start`.
    pub fn ditch(x_start: f64, width: f64, depth: f64) -> Result<Self> {
        Self::build(ObstacleShape::Ditch { width, depth }, x_start)
    }

    /// The bump of [`BumpParams`] at `x_start`.
    pub fn from_bump_params(x_start: f64, p: &BumpParams) -> Result<Self> {
        Self::bump(x_start, p.length, p.height)
    }

    /// The ramp of [`RampParams`] at `x_start`.
    pub fn from_ramp_params(x_start: f64, p: &RampParams) -> Result<Self> {
        Self::ramp(x_start, p.length, p.height)
    }

    /// The ditch of [`DitchParams`] at `x_start`.
    pub fn from_ditch_params(x_start: f64, p: &DitchParams) -> Result<Self> {
        Self::ditch(x_start, p.width, p.depth)
    }

    /// The same obstacle limited laterally to y in [y_min, y_max] (vertical side walls).
    pub fn with_lateral_extent(mut self, y_min: f64, y_max: f64) -> Result<Self> {
        check_finite("y_min", y_min)?;
        check_finite("y_max", y_max)?;
        if y_max <= y_min {
            return Err(SimError::invalid(
                "y_max",
                y_max,
                format!("must exceed y_min = {y_min}"),
            ));
        }
        self.lateral = Some([y_min, y_max]);
        Ok(self)
    }

    /// Shape and sizes.
    pub fn shape(&self) -> ObstacleShape {
        self.shape
    }

    /// x of the leading edge, m.
    pub fn x_start(&self) -> f64 {
        self.x_start
    }

    /// x of the trailing edge, m.
    pub fn x_end(&self) -> f64 {
        self.x_end
    }

    /// Lateral band [y_min, y_max], or `None` when infinite.
    pub fn lateral_extent(&self) -> Option<[f64; 2]> {
        self.lateral
    }

    #[inline(always)]
    fn inside(&self, x: f64, y: f64) -> bool {
        let within = |v: f64, lo: f64, hi: f64| {
            if self.closed {
                v >= lo && v <= hi
            } else {
                v > lo && v < hi
            }
        };
        within(x, self.x_start, self.x_end) && self.lateral.is_none_or(|[lo, hi]| within(y, lo, hi))
    }

    #[inline(always)]
    fn formula(&self, x: f64) -> f64 {
        self.base + self.rise * ((x - self.x_start) / self.len)
    }

    /// Height added to the ground at (x, y), m (upper value on a wall, see the module docs).
    #[inline]
    pub fn offset(&self, x: f64, y: f64) -> f64 {
        if self.inside(x, y) {
            self.formula(x)
        } else {
            0.0
        }
    }

    /// Offset and its gradient at (x, y).
    #[inline]
    pub fn offset_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        if self.inside(x, y) {
            (self.formula(x), [self.slope, 0.0])
        } else {
            (0.0, [0.0, 0.0])
        }
    }

    /// The s at which the line origin + s·dir crosses each of the obstacle's edge lines
    /// (x_start, x_end, y_min, y_max), +inf where it does not (`inv` = 1/dir componentwise).
    #[inline]
    pub(crate) fn crossings(&self, origin: [f64; 2], inv: [f64; 2]) -> [f64; 4] {
        let mut c = [
            crossing(origin[0], inv[0], self.x_start),
            crossing(origin[0], inv[0], self.x_end),
            f64::INFINITY,
            f64::INFINITY,
        ];
        if let Some([lo, hi]) = self.lateral {
            c[2] = crossing(origin[1], inv[1], lo);
            c[3] = crossing(origin[1], inv[1], hi);
        }
        c
    }

    /// Whether the closed box [lo, hi] meets the obstacle's closed footprint (if not, the
    /// obstacle adds nothing anywhere in the box).
    #[inline]
    pub(crate) fn meets_box(&self, lo: [f64; 2], hi: [f64; 2]) -> bool {
        hi[0] >= self.x_start
            && lo[0] <= self.x_end
            && self
                .lateral
                .is_none_or(|[y0, y1]| hi[1] >= y0 && lo[1] <= y1)
    }

    /// Offsets at the two ends `pa`, `pb` of a section piece whose midpoint is `pm`, and the
    /// offset's slope along the section (direction `dir`): the formula of the region holding
    /// the midpoint, extended to the ends (the offset is linear on a piece between consecutive
    /// edges, so this gives the one-sided limits at walls).
    #[inline]
    pub(crate) fn piece_offsets(
        &self,
        pm: [f64; 2],
        pa: [f64; 2],
        pb: [f64; 2],
        dir: [f64; 2],
    ) -> (f64, f64, f64) {
        if self.inside(pm[0], pm[1]) {
            let at = |x: f64| self.base + self.slope * (x - self.x_start);
            (at(pa[0]), at(pb[0]), self.slope * dir[0])
        } else {
            (0.0, 0.0, 0.0)
        }
    }
}

/// The ground under the obstacles.
#[derive(Debug, Clone, PartialEq)]
pub enum Ground {
    /// The plane z = z0 + gx·x + gy·y (flat when the gradient is zero).
    Plane {
        /// Height at the origin, m.
        z0: f64,
        /// Constant gradient (∂z/∂x, ∂z/∂y).
        gradient: [f64; 2],
    },
    /// A heightfield (for example fractal terrain), shared by the terrains built on it.
    Heightfield(Arc<Heightfield>),
}

impl Profile for Ground {
    #[inline]
    fn profile_height(&self, x: f64, y: f64) -> f64 {
        match self {
            Ground::Plane { z0, gradient } => z0 + gradient[0] * x + gradient[1] * y,
            Ground::Heightfield(h) => h.height_at(x, y),
        }
    }

    #[inline]
    fn pieces<K: PieceSink>(
        &self,
        origin: [f64; 2],
        dir: [f64; 2],
        s0: f64,
        s1: f64,
        sink: &mut K,
    ) {
        match self {
            Ground::Plane { gradient, .. } => {
                let g =
                    |s: f64| self.profile_height(origin[0] + s * dir[0], origin[1] + s * dir[1]);
                sink.piece(Piece {
                    sa: s0,
                    sb: s1,
                    ga: g(s0),
                    gb: g(s1),
                    c: 0.0,
                    k: gradient[0] * dir[0] + gradient[1] * dir[1],
                })
            }
            Ground::Heightfield(h) => h.pieces(origin, dir, s0, s1, sink),
        }
    }

    fn tolerance(&self) -> f64 {
        match self {
            Ground::Plane { .. } => f64::INFINITY,
            Ground::Heightfield(h) => h.section_tolerance(),
        }
    }
}

/// Ground plus obstacles: the terrain of the validation runs, or obstacles on fractal ground.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    ground: Ground,
    obstacles: Vec<Obstacle>,
}

impl Terrain {
    /// Flat ground at z = 0, no obstacles.
    pub fn flat() -> Self {
        Self {
            ground: Ground::Plane {
                z0: 0.0,
                gradient: [0.0, 0.0],
            },
            obstacles: Vec::new(),
        }
    }

    /// The plane z = z0 + gradient·(x, y), no obstacles.
    pub fn plane(z0: f64, gradient: [f64; 2]) -> Result<Self> {
        check_finite("z0", z0)?;
        check_finite("gradient[0]", gradient[0])?;
        check_finite("gradient[1]", gradient[1])?;
        Ok(Self {
            ground: Ground::Plane { z0, gradient },
            obstacles: Vec::new(),
        })
    }

    /// A heightfield as ground, no obstacles.
    pub fn on_heightfield(heightfield: Heightfield) -> Self {
        Self::on_shared_heightfield(Arc::new(heightfield))
    }

    /// Ground given by a heightfield that other terrains share (its obstacles are this
    /// terrain's own), no obstacles.
    pub fn on_shared_heightfield(heightfield: Arc<Heightfield>) -> Self {
        Self {
            ground: Ground::Heightfield(heightfield),
            obstacles: Vec::new(),
        }
    }

    /// Adds an obstacle (builder style).
    pub fn with_obstacle(mut self, obstacle: Obstacle) -> Self {
        self.obstacles.push(obstacle);
        self
    }

    /// Adds an obstacle.
    pub fn push_obstacle(&mut self, obstacle: Obstacle) {
        self.obstacles.push(obstacle);
    }

    /// The ground.
    pub fn ground(&self) -> &Ground {
        &self.ground
    }

    /// The obstacles, in the order added.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The arrays of its heightfield for another to be built in, if no other terrain shares
    /// it (else, or on a plane, empty ones).
    pub fn into_storage(self) -> GridStorage {
        match self.ground {
            Ground::Heightfield(hf) => Arc::try_unwrap(hf)
                .map(Heightfield::into_storage)
                .unwrap_or_default(),
            Ground::Plane { .. } => GridStorage::default(),
        }
    }
}

/// How far outside an obstacle's footprint a contact point still counts as on it, m: the
/// contact at a leading corner lies on the edge itself, to rounding.
const FOOTPRINT_TOLERANCE: f64 = 1e-6;

impl Obstacle {
    /// Whether (x, y) lies in the footprint, edges included (within
    /// [`FOOTPRINT_TOLERANCE`]).
    pub fn footprint_contains(&self, x: f64, y: f64) -> bool {
        let t = FOOTPRINT_TOLERANCE;
        x >= self.x_start - t
            && x <= self.x_end + t
            && self
                .lateral
                .is_none_or(|[lo, hi]| y >= lo - t && y <= hi + t)
    }
}

impl Surface for Terrain {
    #[inline]
    fn on_obstacle(&self, x: f64, y: f64) -> bool {
        self.obstacles.iter().any(|o| o.footprint_contains(x, y))
    }

    /// The ground (plane or heightfield) has none; an obstacle's x range widened by `reach`.
    #[inline]
    fn sharp_features_within(&self, x: f64, _y: f64, reach: f64) -> bool {
        self.obstacles
            .iter()
            .any(|o| x + reach >= o.x_start && x - reach <= o.x_end)
    }

    #[inline]
    fn height(&self, x: f64, y: f64) -> f64 {
        let mut z = self.ground.profile_height(x, y);
        for o in &self.obstacles {
            z += o.offset(x, y);
        }
        z
    }

    #[inline]
    fn height_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (mut z, mut g) = match &self.ground {
            Ground::Plane { z0, gradient } => (z0 + gradient[0] * x + gradient[1] * y, *gradient),
            Ground::Heightfield(h) => h.height_gradient_at(x, y),
        };
        for o in &self.obstacles {
            let (dz, dg) = o.offset_gradient(x, y);
            z += dz;
            g[0] += dg[0];
            g[1] += dg[1];
        }
        (z, g)
    }

    #[inline]
    fn normal(&self, x: f64, y: f64) -> Vector3<f64> {
        let (_, [gx, gy]) = self.height_gradient(x, y);
        Vector3::new(-gx, -gy, 1.0).normalize()
    }

    /// Merges the ground's kinks with every obstacle edge; a wall is two points with the same
    /// s (the height before and after it), an incline's foot is a kink point.
    fn section(&self, origin: [f64; 2], dir: [f64; 2], s0: f64, s1: f64, out: &mut Vec<[f64; 2]>) {
        sweep(&self.ground, &self.obstacles, origin, dir, s0, s1, out);
    }

    /// Exact: the nearest point of each quadratic piece and each wall (see
    /// [`Surface::section_closest`]).
    #[inline]
    fn section_closest(
        &self,
        origin: [f64; 2],
        dir: [f64; 2],
        reach: f64,
        zc: f64,
        bound: f64,
        _scratch: &mut Vec<[f64; 2]>,
    ) -> Option<SectionClosest> {
        let (p0, p1) = (
            [origin[0] - reach * dir[0], origin[1] - reach * dir[1]],
            [origin[0] + reach * dir[0], origin[1] + reach * dir[1]],
        );
        let lo = [p0[0].min(p1[0]), p0[1].min(p1[1])];
        let hi = [p0[0].max(p1[0]), p0[1].max(p1[1])];
        if self.obstacles.iter().any(|o| o.meets_box(lo, hi)) {
            return nearest_in(&self.ground, &self.obstacles, origin, dir, reach, zc, bound);
        }
        // No obstacle within reach: the ground alone.
        match &self.ground {
            Ground::Plane { gradient, .. } => {
                let z = self.ground.profile_height(origin[0], origin[1]);
                let k = gradient[0] * dir[0] + gradient[1] * dir[1];
                nearest_on_line(z, k, reach, zc, bound).map(|q| SectionClosest {
                    gradient: Some(*gradient),
                    ..q
                })
            }
            Ground::Heightfield(h) => nearest_on_heightfield(h, origin, dir, reach, zc, bound),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ObstacleParams;

    #[test]
    fn on_obstacle_is_the_footprint_with_its_edges() {
        let t = Terrain::flat()
            .with_obstacle(Obstacle::bump(1.0, 0.089, 0.025).unwrap())
            .with_obstacle(
                Obstacle::ditch(3.0, 0.3, 0.035)
                    .unwrap()
                    .with_lateral_extent(-0.5, 0.5)
                    .unwrap(),
            );
        for (x, y, on) in [
            (0.99, 0.0, false),
            (1.0, 0.0, true),
            (1.0 - 5e-7, 0.0, true),
            (1.089, 7.0, true),
            (1.09, 0.0, false),
            (3.15, 0.4, true),
            (3.15, 0.6, false),
            (3.3, -0.5, true),
        ] {
            assert_eq!(t.on_obstacle(x, y), on, "{x} {y}");
        }
        assert!(!Terrain::flat().on_obstacle(1.0, 0.0));
    }

    #[test]
    fn obstacle_params_defaults_are_valid_and_named_errors() {
        let p = ObstacleParams::default();
        p.validate().unwrap();
        // The 1-inch board: 1 in x 3.5 in.
        assert!((p.bump.height - 0.0254).abs() < 0.001);
        assert!((p.bump.length - 3.5 * 0.0254).abs() < 0.001);
        // The ditch must be climbable at low speed (depth below the wheel radius) and wider
        // than the wheelbase (the arguments of its doc comment).
        let robot = crate::params::RobotParams::default();
        assert!(p.ditch.depth < robot.wheel.radius);
        assert!(p.ditch.width > robot.geometry.wheelbase);
        for (field, set) in [
            (
                "bump.height",
                (|q: &mut ObstacleParams| q.bump.height = -0.01) as fn(&mut ObstacleParams),
            ),
            ("bump.length", |q| q.bump.length = 0.0),
            ("ramp.length", |q| q.ramp.length = f64::NAN),
            ("ramp.height", |q| q.ramp.height = -1.0),
            ("ditch.width", |q| q.ditch.width = 0.0),
            ("ditch.depth", |q| q.ditch.depth = f64::INFINITY),
        ] {
            let mut q = ObstacleParams::default();
            set(&mut q);
            let err = q.validate().unwrap_err().to_string();
            assert!(err.contains(field), "{err}");
        }
        // JSON round trip; unknown keys rejected.
        let text = serde_json::to_string(&p).unwrap();
        let back: ObstacleParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
        let bad = text.replace("\"depth\"", "\"deep\"");
        assert!(serde_json::from_str::<ObstacleParams>(&bad).is_err());
        // Obstacles built from the parameters have the parameters' sizes.
        let b = Obstacle::from_bump_params(1.0, &p.bump).unwrap();
        assert_eq!(b.x_end(), 1.0 + p.bump.length);
        let r = Obstacle::from_ramp_params(1.0, &p.ramp).unwrap();
        assert_eq!(r.offset(1.0 + p.ramp.length, 0.0), p.ramp.height);
        let d = Obstacle::from_ditch_params(1.0, &p.ditch).unwrap();
        assert_eq!(d.offset(1.0 + 0.5 * p.ditch.width, 0.0), -p.ditch.depth);
    }

    #[test]
    fn bad_obstacles_name_the_field() {
        let e = Obstacle::bump(0.0, 0.1, -0.02).unwrap_err().to_string();
        assert!(e.contains("bump.height") && e.contains("-0.02"), "{e}");
        let e = Obstacle::ditch(f64::NAN, 0.1, 0.02)
            .unwrap_err()
            .to_string();
        assert!(e.contains("x_start"), "{e}");
        let e = Obstacle::ramp(0.0, 0.5, 0.1)
            .unwrap()
            .with_lateral_extent(1.0, 0.5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("y_max"), "{e}");
        let e = Terrain::plane(0.0, [f64::NAN, 0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("gradient[0]"), "{e}");
    }

    #[test]
    fn heights_and_gradients_are_exact_with_the_upper_value_on_walls() {
        let t = Terrain::flat()
            .with_obstacle(Obstacle::bump(1.0, 0.089, 0.038).unwrap())
            .with_obstacle(Obstacle::ramp(2.0, 0.61, 0.10).unwrap())
            .with_obstacle(Obstacle::ditch(4.0, 0.2, 0.05).unwrap());
        let cases = [
            (0.99, 0.0, [0.0, 0.0]),
            (1.0, 0.038, [0.0, 0.0]),
            (1.05, 0.038, [0.0, 0.0]),
            (1.089, 0.038, [0.0, 0.0]),
            (1.0891, 0.0, [0.0, 0.0]),
            (2.0, 0.0, [0.10 / 0.61, 0.0]),
            (2.305, 0.05, [0.10 / 0.61, 0.0]),
            (2.61, 0.10, [0.10 / 0.61, 0.0]),
            (2.6101, 0.0, [0.0, 0.0]),
            (4.0, 0.0, [0.0, 0.0]),
            (4.1, -0.05, [0.0, 0.0]),
            (4.2, 0.0, [0.0, 0.0]),
        ];
        for (x, z, g) in cases {
            let (zz, gg) = t.height_gradient(x, 0.7);
            assert!((zz - z).abs() < 1e-12, "x {x}: {zz} vs {z}");
            assert!((t.height(x, -3.0) - z).abs() < 1e-12);
            assert!((gg[0] - g[0]).abs() < 1e-12 && gg[1] == g[1], "x {x}");
        }
        let n = t.normal(2.3, 0.0);
        let want = Vector3::new(-0.10 / 0.61, 0.0, 1.0).normalize();
        assert!((n - want).norm() < 1e-12);
    }

    #[test]
    fn obstacles_follow_the_ground_and_a_lateral_band_limits_them() {
        let hf = Heightfield::new(
            3,
            3,
            1.0,
            [0.0, 0.0],
            vec![0.0, 0.1, 0.2, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5],
        )
        .unwrap();
        let bump = Obstacle::bump(0.5, 0.5, 0.04)
            .unwrap()
            .with_lateral_extent(0.2, 0.6)
            .unwrap();
        let t = Terrain::on_heightfield(hf.clone()).with_obstacle(bump);
        for &(x, y) in &[(0.7, 0.3), (0.5, 0.2), (1.0, 0.6)] {
            assert!((t.height(x, y) - (hf.height(x, y) + 0.04)).abs() < 1e-12);
        }
        for &(x, y) in &[(0.7, 0.1), (0.7, 0.61), (1.2, 0.3)] {
            assert!((t.height(x, y) - hf.height(x, y)).abs() < 1e-12);
        }
        let (_, g) = t.height_gradient(0.7, 0.3);
        assert_eq!(g, hf.height_gradient(0.7, 0.3).1);
    }

    use crate::terrain::testing::Polyline;

    #[test]
    fn nearest_points_among_walls_match_the_polyline() {
        // Obstacles (some laterally limited) on flat and on fractal ground: the exact search
        // against the nearest point of the section polyline, which holds every wall and edge
        // exactly and the ground within its tolerance (exactly, on flat ground).
        let hf = crate::terrain::midpoint_displacement(6, 2.3, 2.0, 0.03, 3).unwrap();
        let tol = hf.section_tolerance();
        let add = |t: Terrain| {
            t.with_obstacle(Obstacle::bump(0.5, 0.089, 0.038).unwrap())
                .with_obstacle(Obstacle::ramp(0.9, 0.3, 0.05).unwrap())
                .with_obstacle(
                    Obstacle::ditch(1.4, 0.15, 0.04)
                        .unwrap()
                        .with_lateral_extent(0.6, 1.2)
                        .unwrap(),
                )
        };
        let mut state = 5u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut buf = Vec::new();
        for (t, tol) in [
            (add(Terrain::flat()), 1e-12),
            (add(Terrain::on_heightfield(hf)), tol),
        ] {
            let poly = Polyline(&t);
            let mut touched = 0;
            for _ in 0..3000 {
                let o = [0.3 + 1.4 * next(), 0.3 + 1.4 * next()];
                let psi = if next() < 0.5 {
                    0.3 * (next() - 0.5)
                } else {
                    std::f64::consts::TAU * next()
                };
                let d = [psi.cos(), psi.sin()];
                let zc = t.height(o[0], o[1]) - 0.01 + 0.08 * next();
                let (r, bound) = (0.061, 0.061);
                let got = t.section_closest(o, d, r, zc, bound, &mut buf);
                let want = poly.section_closest(o, d, r, zc, bound, &mut buf);
                match (got, want) {
                    (Some(g), Some(w)) => {
                        touched += 1;
                        assert_eq!(g.below, w.below, "{o:?} {d:?} {zc}");
                        let (dg, dw) = (g.dist2.sqrt(), w.dist2.sqrt());
                        assert!((dg - dw).abs() <= tol * 1.001 + 1e-12, "{o:?} {d:?} {zc}");
                    }
                    (None, None) => {}
                    // At the bound the two may differ by the tolerance.
                    (g, w) => {
                        let d = g.or(w).unwrap().dist2.sqrt();
                        assert!((d - bound).abs() <= tol * 1.001 + 1e-12, "{o:?} {d:?}");
                    }
                }
            }
            assert!(touched > 1500, "{touched}");
        }
    }

    /// Points of the section at s (there may be two: a wall).
    fn at_s(pts: &[[f64; 2]], s: f64) -> Vec<f64> {
        pts.iter()
            .filter(|p| (p[0] - s).abs() < 1e-12)
            .map(|p| p[1])
            .collect()
    }

    #[test]
    fn walls_are_exact_point_pairs_in_sections() {
        let t = Terrain::flat()
            .with_obstacle(Obstacle::bump(1.0, 0.089, 0.038).unwrap())
            .with_obstacle(Obstacle::ramp(2.0, 0.61, 0.10).unwrap())
            .with_obstacle(Obstacle::ditch(4.0, 0.2, 0.05).unwrap());
        let mut pts = Vec::new();
        t.section([0.0, 0.3], [1.0, 0.0], 0.5, 5.0, &mut pts);
        let want: &[(f64, &[f64])] = &[
            (0.5, &[0.0]),
            (1.0, &[0.0, 0.038]),
            (1.089, &[0.038, 0.0]),
            (2.0, &[0.0]),
            (2.61, &[0.10, 0.0]),
            (4.0, &[0.0, -0.05]),
            (4.2, &[-0.05, 0.0]),
            (5.0, &[0.0]),
        ];
        assert_eq!(pts.len(), 13, "{pts:?}");
        for (s, zs) in want {
            let got = at_s(&pts, *s);
            assert_eq!(got.len(), zs.len(), "s {s}: {got:?}");
            for (g, w) in got.iter().zip(zs.iter()) {
                assert!((g - w).abs() < 1e-12, "s {s}: {got:?}");
            }
        }
        assert!(pts.windows(2).all(|w| w[1][0] >= w[0][0]));

        // Backwards and oblique: a line at 30° to the path through the bump meets its walls at
        // s = (x_edge - x_origin) / cos 30°.
        let c = 30f64.to_radians().cos();
        let dir = [-c, -0.5];
        let mut pts = Vec::new();
        t.section([1.5, 0.0], dir, 0.0, 1.0, &mut pts);
        let s_trail = (1.089 - 1.5) / -c;
        let s_lead = (1.0 - 1.5) / -c;
        assert_eq!(at_s(&pts, s_trail), vec![0.0, 0.038]);
        assert_eq!(at_s(&pts, s_lead), vec![0.038, 0.0]);
    }

    #[test]
    fn side_walls_of_a_finite_obstacle_and_fractal_ground_under_it() {
        let z: Vec<f64> = (0..25).map(|k| ((k * 13) % 7) as f64 * 0.004).collect();
        let hf = Heightfield::new(5, 5, 0.5, [0.0, 0.0], z).unwrap();
        let bump = Obstacle::bump(0.8, 0.6, 0.05)
            .unwrap()
            .with_lateral_extent(0.9, 1.3)
            .unwrap();
        let t = Terrain::on_heightfield(hf.clone()).with_obstacle(bump);
        // A line along +y through the bump crosses its side walls at y = 0.9 and 1.3.
        let mut pts = Vec::new();
        t.section([1.0, 0.0], [0.0, 1.0], 0.0, 2.0, &mut pts);
        for (s, up) in [(0.9, true), (1.3, false)] {
            let zs = at_s(&pts, s);
            assert_eq!(zs.len(), 2, "{zs:?}");
            let g = hf.height(1.0, s);
            let (lo, hi) = if up { (zs[0], zs[1]) } else { (zs[1], zs[0]) };
            assert!((lo - g).abs() < 1e-12 && (hi - g - 0.05).abs() < 1e-12);
        }
        // Grid lines still appear (y = 0.5, 1.0, 1.5 at s = 0.5, 1.0, 1.5).
        for s in [0.5, 1.0, 1.5] {
            assert!(!at_s(&pts, s).is_empty());
        }
        // Every point lies on ground + offset on the correct side.
        for p in &pts {
            let g = hf.height(1.0, p[0]);
            assert!((p[1] - g).abs() < 1e-12 || (p[1] - g - 0.05).abs() < 1e-12);
        }
    }
}
