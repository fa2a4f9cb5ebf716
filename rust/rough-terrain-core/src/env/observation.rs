//! The observation vector: its layout, names, units and bounds, and its assembly (optional
//! noise, clipping to the bounds, float32).
//!
//! | index | name | unit | bounds |
//! |---|---|---|---|
//! | 0-2 | `vel_x`, `vel_y`, `vel_z`: CG velocity, body axes | m/s | ±20 |
//! | 3 | `roll` | rad | ±π |
//! | 4 | `pitch` | rad | ±π/2 |
//! | 5-7 | `rate_x`, `rate_y`, `rate_z`: angular velocity, body axes | rad/s | ±50 |
//! | 8-10 | `accel_x`, `accel_y`, `accel_z`: accelerometer (Tables A.6-A.7 chain) | m/s² | ±range_g·g (±20 g without saturation) |
//! | 11-14 | `wheel_speed_fl` ... `_rr`: spin rates | rad/s | ±400 |
//! | 15-18 | `suspension_fl` ... `_rr`: compression from static | m | ±0.1 |
//! | 19 | `steer`: servo angle of the virtual centre wheel | rad | ±1.2 |
//! | 20 | `obstacle_range`: obstacle leading edge minus the robot's front, along x | m | [-5, 10] |
//! | 21 | `obstacle_left`: obstacle's left edge y minus the CG's y | m | ±10 |
//! | 22 | `obstacle_right`: obstacle's right edge y minus the CG's y | m | ±10 |
//! | 23-24 | `path_dx`, `path_dy`: next nominal path point, body axes (Turning); 0 and the offset to the start line elsewhere | m | ±10 |
//! | 25 | `heading_error`: nominal heading minus yaw, wrapped | rad | ±π |
//! | 26 | `time_fraction`: time since hand-over / time limit | 1 | [0, 1] |
//! | 27- | `scan_r_c`: terrain height ahead minus the height under the CG, row r (ahead), column c (left to right) | m | ±scan.clip |
//!
//! Obstacles that span the path (bump, ramp, ditch) report `obstacle_left` = +10 and
//! `obstacle_right` = -10, the bounds. Wheel order: front left, front right, rear left, rear
//! right.

use rand::Rng;

use super::config::EnvConfig;
use crate::numerics::standard_normal;
use crate::params::GRAVITY;

/// Entries before the task features.
pub const PROPRIO_DIM: usize = 20;
/// Task features.
pub const TASK_DIM: usize = 7;
/// Index of the first task feature.
pub const TASK_OFFSET: usize = PROPRIO_DIM;
/// Index of the first height-scan entry.
pub const SCAN_OFFSET: usize = PROPRIO_DIM + TASK_DIM;
/// Bound of the lateral obstacle features, m (reported for obstacles spanning the path).
pub const LATERAL_BOUND: f64 = 10.0;

const WHEEL_NAMES: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// Names, bounds and noise levels of every observation entry for one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationLayout {
    names: Vec<String>,
    low: Vec<f32>,
    high: Vec<f32>,
    noise_std: Vec<f64>,
    rows: usize,
    cols: usize,
}

impl ObservationLayout {
    /// The layout of `config` (see the module docs).
    pub fn new(config: &EnvConfig) -> Self {
        let mut l = Self {
            names: Vec::new(),
            low: Vec::new(),
            high: Vec::new(),
            noise_std: Vec::new(),
            rows: config.scan.rows,
            cols: config.scan.cols,
        };
        let n = &config.sensor.noise_std;
        let pi = std::f64::consts::PI;
        for axis in ["x", "y", "z"] {
            l.push(format!("vel_{axis}"), 20.0, n.velocity);
        }
        l.push("roll".into(), pi, n.angle);
        l.push("pitch".into(), 0.5 * pi, n.angle);
        for axis in ["x", "y", "z"] {
            l.push(format!("rate_{axis}"), 50.0, n.rate);
        }
        let accel_bound = if config.sensor.saturation {
            config.params.accelerometer.range_g * GRAVITY
        } else {
            20.0 * GRAVITY
        };
        for axis in ["x", "y", "z"] {
            // The accelerometer's noise is applied inside its own chain.
            l.push(format!("accel_{axis}"), accel_bound, 0.0);
        }
        for w in WHEEL_NAMES {
            l.push(format!("wheel_speed_{w}"), 400.0, n.wheel_speed);
        }
        for w in WHEEL_NAMES {
            l.push(format!("suspension_{w}"), 0.1, n.suspension);
        }
        l.push("steer".into(), 1.2, n.steer);
        l.push_range("obstacle_range".into(), -5.0, 10.0, 0.0);
        l.push("obstacle_left".into(), LATERAL_BOUND, 0.0);
        l.push("obstacle_right".into(), LATERAL_BOUND, 0.0);
        l.push("path_dx".into(), 10.0, 0.0);
        l.push("path_dy".into(), 10.0, 0.0);
        l.push("heading_error".into(), pi, 0.0);
        l.push_range("time_fraction".into(), 0.0, 1.0, 0.0);
        for r in 0..config.scan.rows {
            for c in 0..config.scan.cols {
                l.push(format!("scan_{r}_{c}"), config.scan.clip, n.scan);
            }
        }
        debug_assert_eq!(l.names.len(), SCAN_OFFSET + l.rows * l.cols);
        l
    }

    fn push(&mut self, name: String, bound: f64, noise: f64) {
        self.push_range(name, -bound, bound, noise);
    }

    fn push_range(&mut self, name: String, lo: f64, hi: f64, noise: f64) {
        self.names.push(name);
        self.low.push(lo as f32);
        self.high.push(hi as f32);
        self.noise_std.push(noise);
    }

    /// Length of the observation vector.
    pub fn dim(&self) -> usize {
        self.names.len()
    }

    /// Entry names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Lower bounds.
    pub fn low(&self) -> &[f32] {
        &self.low
    }

    /// Upper bounds.
    pub fn high(&self) -> &[f32] {
        &self.high
    }

    /// Height-scan rows and columns.
    pub fn scan_shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// Writes `raw` (SI values in layout order) into `out` as float32: with `noise`, each
    /// channel gets its Gaussian noise from `rng` (drawn in layout order, only for channels
    /// with a non-zero level); then every entry is clipped to its bounds.
    #[inline]
    pub fn write<R: Rng + ?Sized>(&self, raw: &[f64], noise: bool, rng: &mut R, out: &mut [f32]) {
        debug_assert_eq!(raw.len(), self.dim());
        debug_assert_eq!(out.len(), self.dim());
        for i in 0..raw.len() {
            let mut v = raw[i];
            let s = self.noise_std[i];
            if noise && s > 0.0 {
                v += s * standard_normal(rng);
            }
            let f = v as f32;
            out[i] = f.clamp(self.low[i], self.high[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::config::TaskKind;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn layout_has_named_bounded_entries() {
        let c = EnvConfig::for_task(TaskKind::Braking);
        let l = ObservationLayout::new(&c);
        assert_eq!(l.dim(), SCAN_OFFSET + 40);
        assert_eq!(l.names()[TASK_OFFSET], "obstacle_range");
        assert_eq!(l.names()[SCAN_OFFSET], "scan_0_0");
        assert_eq!(l.names()[8], "accel_x");
        // ±4 g of Table A.6.
        assert!((l.high()[8] - 4.0 * 9.81).abs() < 1e-4);
        assert!(l.low().iter().zip(l.high()).all(|(a, b)| a < b));
        let mut names = l.names().to_vec();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), l.dim());
    }

    #[test]
    fn write_clips_and_adds_noise_only_when_asked() {
        let c = EnvConfig::for_task(TaskKind::Bump);
        let l = ObservationLayout::new(&c);
        let mut raw = vec![0.0; l.dim()];
        raw[0] = 100.0; // beyond the ±20 m/s bound
        raw[3] = -1.0;
        let mut out = vec![0f32; l.dim()];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        l.write(&raw, false, &mut rng, &mut out);
        assert_eq!(out[0], 20.0);
        assert_eq!(out[3], -1.0);
        assert_eq!(out[1], 0.0);
        l.write(&raw, true, &mut rng, &mut out);
        assert_eq!(out[0], 20.0);
        assert_ne!(out[3], -1.0);
        // No noise on the task features.
        assert_eq!(out[TASK_OFFSET], 0.0);
    }
}
