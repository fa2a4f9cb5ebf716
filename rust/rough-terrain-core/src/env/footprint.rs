//! The robot's plan-view footprint and its collision test against the Braking and Turning
//! tasks' obstacle.

use serde::{Deserialize, Serialize};

use crate::params::RobotParams;

/// An axis-aligned rectangle in the ground plane, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Smallest x.
    pub x0: f64,
    /// Largest x.
    pub x1: f64,
    /// Smallest y.
    pub y0: f64,
    /// Largest y.
    pub y1: f64,
}

/// The robot's plan-view outline about its CG, body axes: from the rear wheels' trailing edge
/// to the front wheels' leading edge, and across the outer wheel faces. (The 0.30 m body of
/// Table 3.1 lies inside it.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Distance of the front edge ahead of the CG, m: L - b + r.
    pub front: f64,
    /// Distance of the rear edge behind the CG, m: b + r.
    pub rear: f64,
    /// Half width, m: T/2 + w/2.
    pub half_width: f64,
}

impl Footprint {
    /// The footprint of a parameter set (static geometry; the suspension is not followed).
    pub fn of(params: &RobotParams) -> Self {
        let l = params.geometry.wheelbase;
        let b = params.body.cg_b;
        let r = params.wheel.radius;
        Self {
            front: (l - b + r).max(params.chassis.half_length),
            rear: (b + r).max(params.chassis.half_length),
            half_width: (0.5 * params.geometry.track + 0.5 * params.wheel.width)
                .max(params.chassis.half_width),
        }
    }

    /// The four corners in the world for the CG at (x, y) with heading `yaw`, each edge moved
    /// out by `margin`: front left, front right, rear right, rear left.
    pub fn corners(&self, x: f64, y: f64, yaw: f64, margin: f64) -> [[f64; 2]; 4] {
        let (s, c) = yaw.sin_cos();
        let f = self.front + margin;
        let r = -(self.rear + margin);
        let w = self.half_width + margin;
        [[f, w], [f, -w], [r, -w], [r, w]]
            .map(|[bx, by]| [x + c * bx - s * by, y + s * bx + c * by])
    }

    /// Whether the footprint (enlarged by `margin`) overlaps `rect`: separating-axis test on
    /// the rectangle's two axes and the footprint's two axes.
    pub fn overlaps(&self, x: f64, y: f64, yaw: f64, margin: f64, rect: &Rect) -> bool {
        let corners = self.corners(x, y, yaw, margin);
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for [cx, cy] in corners {
            xmin = xmin.min(cx);
            xmax = xmax.max(cx);
            ymin = ymin.min(cy);
            ymax = ymax.max(cy);
        }
        if xmax < rect.x0 || xmin > rect.x1 || ymax < rect.y0 || ymin > rect.y1 {
            return false;
        }
        // The footprint's own axes: project the rectangle's corners.
        let (s, c) = yaw.sin_cos();
        let rc = [
            [rect.x0, rect.y0],
            [rect.x1, rect.y0],
            [rect.x1, rect.y1],
            [rect.x0, rect.y1],
        ];
        let bounds = [
            (c, s, -(self.rear + margin), self.front + margin),
            (-s, c, -(self.half_width + margin), self.half_width + margin),
        ];
        for (ax, ay, lo, hi) in bounds {
            let mut pmin = f64::MAX;
            let mut pmax = f64::MIN;
            for [px, py] in rc {
                let p = (px - x) * ax + (py - y) * ay;
                pmin = pmin.min(p);
                pmax = pmax.max(p);
            }
            if pmax < lo || pmin > hi {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Area of the footprint polygon clipped to the rectangle (Sutherland-Hodgman): an
    /// independent exact overlap test.
    fn clipped_area(poly: &[[f64; 2]], rect: &Rect) -> f64 {
        let mut pts: Vec<[f64; 2]> = poly.to_vec();
        // Half-planes as (axis, bound, keep-if-greater).
        for (axis, bound, greater) in [
            (0, rect.x0, true),
            (0, rect.x1, false),
            (1, rect.y0, true),
            (1, rect.y1, false),
        ] {
            let inside = |p: &[f64; 2]| {
                if greater {
                    p[axis] >= bound
                } else {
                    p[axis] <= bound
                }
            };
            let mut out = Vec::new();
            for i in 0..pts.len() {
                let a = pts[i];
                let b = pts[(i + 1) % pts.len()];
                let cut = |a: [f64; 2], b: [f64; 2]| {
                    let t = (bound - a[axis]) / (b[axis] - a[axis]);
                    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
                };
                match (inside(&a), inside(&b)) {
                    (true, true) => out.push(b),
                    (true, false) => out.push(cut(a, b)),
                    (false, true) => {
                        out.push(cut(a, b));
                        out.push(b);
                    }
                    (false, false) => {}
                }
            }
            pts = out;
            if pts.is_empty() {
                return 0.0;
            }
        }
        let mut area = 0.0;
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            area += a[0] * b[1] - b[0] * a[1];
        }
        0.5 * area.abs()
    }

    #[test]
    fn footprint_overlap_matches_polygon_clipping() {
        let fp = Footprint {
            front: 0.19,
            rear: 0.18,
            half_width: 0.15,
        };
        let rect = Rect {
            x0: 1.0,
            x1: 1.3,
            y0: -0.2,
            y1: 0.4,
        };
        let (mut hits, mut misses) = (0, 0);
        for i in 0..60 {
            for j in 0..50 {
                for k in 0..9 {
                    // Off-grid positions, so that exact edge contact (area 0) does not occur.
                    let x = 0.4013 + i as f64 * 0.0197;
                    let y = -0.9011 + j as f64 * 0.0331;
                    let yaw = 0.05 + k as f64 * 0.71;
                    let area = clipped_area(&fp.corners(x, y, yaw, 0.0), &rect);
                    let sat = fp.overlaps(x, y, yaw, 0.0, &rect);
                    assert_eq!(sat, area > 0.0, "at ({x}, {y}, {yaw}): area {area}");
                    if sat {
                        hits += 1
                    } else {
                        misses += 1
                    }
                }
            }
        }
        assert!(hits > 1000 && misses > 1000, "{hits} {misses}");
        // The margin grows the footprint on every side.
        assert!(!fp.overlaps(1.0 - 0.19 - 0.005, 0.0, 0.0, 0.0, &rect));
        assert!(fp.overlaps(1.0 - 0.19 - 0.005, 0.0, 0.0, 0.01, &rect));
    }
}
