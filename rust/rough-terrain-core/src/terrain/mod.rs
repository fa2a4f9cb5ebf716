//! Rigid terrain (thesis section 2.3): heightfields, fractal generators, primitive obstacles
//! and wheel-terrain contact.
//!
//! World frame: x, y horizontal, z up, metres.
//!
//! - `heightfield`: a regular grid with bilinear interpolation ([`Heightfield`]); outside the
//!   grid the edge heights extend outward.
//! - `midpoint`: the thesis's fractal midpoint displacement (eqs. 2.1-2.4) and its
//!   conditioning on sparse measured heights ([`densify`]), with the measured bias of its D.
//! - `spectral`: fractional Brownian surfaces by Fourier filtering, D exact by construction.
//! - `estimate`: the variogram estimator of D.
//! - `obstacles`: the validation obstacles (bump, ramp, ditch) on flat or fractal ground
//!   ([`Terrain`]), with exact vertical walls.
//! - `contact`: a wheel of radius r and width w against any [`Surface`] ([`WheelProbe`]):
//!   the contact patch of parallel slices, each a spring of a share of the tire stiffness.
//!
//! Vertical sections are what the contact works on. [`Surface::section`] cuts one into a
//! polyline: every kink of the surface (grid-line crossings, obstacle edges) is a point, and
//! walls are point pairs at the same s. [`Surface::section_closest`] finds the section's point
//! nearest to a wheel slice's centre; for heightfields and obstacles it is exact (the nearest
//! point of each bilinear piece and wall, no chords) and visits only the cells within reach.

/// The vector type of the contact API (re-exported so that users need not depend on nalgebra).
pub use nalgebra::Vector3;

mod contact;
mod estimate;
mod heightfield;
mod midpoint;
mod nearest;
mod obstacles;
mod section;
mod spectral;

pub use contact::{WheelContact, WheelProbe};
pub use estimate::{
    estimate_fractal_dimension, estimate_fractal_dimension_with_lags, FractalEstimate,
};
pub use heightfield::{GridStorage, Heightfield};
pub use midpoint::{densify, midpoint_displacement, midpoint_displacement_in};
pub use obstacles::{Ground, Obstacle, ObstacleShape, Terrain};
pub use spectral::spectral_surface;

pub(crate) use contact::PatchFeatures;

/// A rigid surface z = f(x, y) that wheels and the chassis touch.
///
/// Implementations are exact where the geometry is exact: a primitive obstacle's edge is a kink
/// in [`Surface::section`], never smeared over a grid cell.
pub trait Surface: Send + Sync {
    /// Height at (x, y), m.
    fn height(&self, x: f64, y: f64) -> f64;

    /// Height and its gradient (∂z/∂x, ∂z/∂y) at (x, y). Where the surface has a kink the
    /// gradient of either side may be returned.
    fn height_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]);

    /// Unit normal (pointing up, z > 0) at (x, y).
    fn normal(&self, x: f64, y: f64) -> Vector3<f64> {
        let (_, [gx, gy]) = self.height_gradient(x, y);
        Vector3::new(-gx, -gy, 1.0).normalize()
    }

    /// Vertical section of the surface along the horizontal line p(s) = origin + s·dir
    /// (`dir` a unit vector) for s in [s0, s1]: appends points (s, z) to `out`, in increasing
    /// s, such that the surface between consecutive points is the straight segment joining
    /// them to within the surface's own interpolation, and every kink is a point.
    fn section(&self, origin: [f64; 2], dir: [f64; 2], s0: f64, s1: f64, out: &mut Vec<[f64; 2]>);

    /// Whether a sharp-edged element (an obstacle's wall or corner) may lie within `reach` (m)
    /// horizontally of (x, y): where it may, a wheel contact is searched afresh at every
    /// derivative evaluation rather than replayed from its recorded elements
    /// ([`contact::WheelProbe::contact_replayed`]). Conservative default: always.
    fn sharp_features_within(&self, _x: f64, _y: f64, _reach: f64) -> bool {
        true
    }

    /// Whether the point (x, y) lies on an obstacle (its footprint, edges included), where the
    /// unmodelled obstacle compliance acts (`crate::unmodelled`). Default: nowhere.
    fn on_obstacle(&self, _x: f64, _y: f64) -> bool {
        false
    }

    /// The point of the section along origin + s·dir (`dir` a unit vector), s in
    /// [-reach, reach], nearest to (s, z) = (0, zc) in the section's plane: returned when it is
    /// nearer than `bound` (m; may be +inf) or when (0, zc) lies under the section at s = 0
    /// (then whatever its distance); `None` otherwise.
    ///
    /// The default cuts [`Surface::section`] into `scratch` and returns the polyline's nearest
    /// point. [`Heightfield`] and [`Terrain`] override it with the exact nearest point of the
    /// surface itself (no chords, no tolerance; they ignore `scratch`), and never refine pieces
    /// farther than `bound`: this is the wheel contact's hot path.
    fn section_closest(
        &self,
        origin: [f64; 2],
        dir: [f64; 2],
        reach: f64,
        zc: f64,
        bound: f64,
        scratch: &mut Vec<[f64; 2]>,
    ) -> Option<SectionClosest> {
        scratch.clear();
        self.section(origin, dir, -reach, reach, scratch);
        nearest::polyline_closest(scratch, zc, bound)
    }
}

/// The point of a vertical section nearest to a point (0, zc) in its plane
/// ([`Surface::section_closest`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionClosest {
    /// Position along the line, m.
    pub s: f64,
    /// Height of the surface there, m.
    pub z: f64,
    /// Squared distance from (0, zc) in the (s, z) plane, m².
    pub dist2: f64,
    /// Normal direction (s and z components, not normalised) of the section element the point
    /// lies on: on its upper side (z component > 0) for a sloped or level piece; horizontal,
    /// facing the lower ground, for a wall.
    pub perp: [f64; 2],
    /// Whether (0, zc) lies under the section at s = 0 (the upper value at a wall there).
    pub below: bool,
    /// The surface gradient (∂z/∂x, ∂z/∂y) at the point, when the search knows it (else
    /// [`Surface::height_gradient`] there gives it).
    pub gradient: Option<[f64; 2]>,
}

/// Helpers shared by the terrain tests.
#[cfg(test)]
pub(crate) mod testing {
    use super::Surface;

    /// The default [`Surface::section_closest`] (the polyline's nearest point), through a
    /// wrapper that does not override it.
    pub(crate) struct Polyline<'a, S: ?Sized>(pub &'a S);

    impl<S: Surface + ?Sized> Surface for Polyline<'_, S> {
        fn height(&self, x: f64, y: f64) -> f64 {
            self.0.height(x, y)
        }
        fn height_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
            self.0.height_gradient(x, y)
        }
        fn section(&self, o: [f64; 2], d: [f64; 2], s0: f64, s1: f64, out: &mut Vec<[f64; 2]>) {
            self.0.section(o, d, s0, s1, out)
        }
    }
}
