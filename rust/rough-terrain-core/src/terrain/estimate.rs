//! Fractal dimension of a heightfield from its variogram (structure function).
//!
//! For a fractional Brownian surface of Hurst exponent H the mean squared height difference
//! at horizontal lag h is S(h) = E[(z(p + h) - z(p))²] ∝ |h|^(2H), and its fractal dimension is
//! D = 3 - H (eq. 2.4). The estimator takes S at lags of 1, 2, 4, ... grid steps along x and along
//! y (all pairs of both directions pooled with equal weight per pair), fits a straight line to
//! ln S against ln h by least squares, and returns H = slope / 2.
//!
//! **Lag range** ([`default_lags`]): powers of two from 1 up to 16 grid steps, and never beyond
//! an eighth of the shorter side (at least lags 1 and 2). The small lags hold the roughness that
//! D describes; lags past about a tenth of the grid are dominated by the few longest waves the
//! grid holds and, for periodic synthesis, by the periodicity.

use super::heightfield::Heightfield;
use crate::error::{Result, SimError};

/// The fit and the data it was fitted to.
#[derive(Debug, Clone, PartialEq)]
pub struct FractalEstimate {
    /// D = 3 - H.
    pub fractal_dimension: f64,
    /// H, half the log-log slope of the structure function.
    pub hurst: f64,
    /// Lags used, grid steps.
    pub lags: Vec<usize>,
    /// S(lag), m², one per lag.
    pub structure: Vec<f64>,
}

/// The default lags for an nx x ny grid (module docs).
pub fn default_lags(nx: usize, ny: usize) -> Vec<usize> {
    let limit = ((nx.min(ny) - 1) / 8).clamp(2, 16);
    let mut lags = vec![1];
    while lags.last().unwrap() * 2 <= limit {
        lags.push(lags.last().unwrap() * 2);
    }
    lags
}

/// S(lag): mean of (z(i + lag, j) - z(i, j))² and (z(i, j + lag) - z(i, j))² over every pair
/// in the grid, m². `lag` in grid steps, at least 1 and less than the longer side.
pub fn structure_function(hf: &Heightfield, lag: usize) -> f64 {
    let (nx, ny) = (hf.nx(), hf.ny());
    let z = hf.heights();
    let mut sum = 0.0;
    let mut count = 0usize;
    if lag < nx {
        for row in z.chunks_exact(nx) {
            for (a, b) in row.iter().zip(&row[lag..]) {
                sum += (b - a) * (b - a);
            }
        }
        count += (nx - lag) * ny;
    }
    if lag < ny {
        for (a, b) in z.iter().zip(&z[lag * nx..]) {
            sum += (b - a) * (b - a);
        }
        count += nx * (ny - lag);
    }
    sum / count as f64
}

/// Estimates D over `default_lags`.
pub fn estimate_fractal_dimension(hf: &Heightfield) -> Result<FractalEstimate> {
    estimate_fractal_dimension_with_lags(hf, &default_lags(hf.nx(), hf.ny()))
}

/// Estimates D over the given lags (grid steps; at least two distinct, each < the longer side).
pub fn estimate_fractal_dimension_with_lags(
    hf: &Heightfield,
    lags: &[usize],
) -> Result<FractalEstimate> {
    let longest = hf.nx().max(hf.ny());
    if let Some(&bad) = lags.iter().find(|&&l| l == 0 || l >= longest) {
        return Err(SimError::invalid(
            "lags",
            bad,
            format!("each lag must lie in 1..{longest}"),
        ));
    }
    let mut distinct = lags.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(SimError::invalid(
            "lags",
            format!("{lags:?}"),
            "needs at least two distinct lags",
        ));
    }
    let structure: Vec<f64> = lags.iter().map(|&l| structure_function(hf, l)).collect();
    if let Some(k) = structure.iter().position(|&s| s.is_nan() || s <= 0.0) {
        return Err(SimError::invalid(
            "heights",
            format!("structure function {} at lag {}", structure[k], lags[k]),
            "the surface must not be flat along the lags",
        ));
    }
    let xs: Vec<f64> = lags.iter().map(|&l| (l as f64).ln()).collect();
    let ys: Vec<f64> = structure.iter().map(|s| s.ln()).collect();
    let slope = least_squares_slope(&xs, &ys);
    let hurst = 0.5 * slope;
    Ok(FractalEstimate {
        fractal_dimension: 3.0 - hurst,
        hurst,
        lags: lags.to_vec(),
        structure,
    })
}

/// Slope of the least-squares line through (x, y).
fn least_squares_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_ranges() {
        assert_eq!(default_lags(257, 257), vec![1, 2, 4, 8, 16]);
        assert_eq!(default_lags(129, 257), vec![1, 2, 4, 8, 16]);
        assert_eq!(default_lags(65, 65), vec![1, 2, 4, 8]);
        assert_eq!(default_lags(5, 9), vec![1, 2]);
    }

    #[test]
    fn structure_function_of_closed_forms() {
        // z = a x + b y on the grid: S(h) = ((a h d)² + (b h d)²) / 2 pooled over both axes
        // (equal pair counts on a square grid), so the log-log slope is exactly 2: H = 1.
        let (n, d, a, b) = (33, 0.1, 0.3, -0.2);
        let z: Vec<f64> = (0..n * n)
            .map(|k| a * (k % n) as f64 * d + b * (k / n) as f64 * d)
            .collect();
        let hf = Heightfield::new(n, n, d, [0.0, 0.0], z).unwrap();
        for h in [1usize, 3, 7] {
            let want = 0.5 * ((a * h as f64 * d).powi(2) + (b * h as f64 * d).powi(2));
            assert!((structure_function(&hf, h) / want - 1.0).abs() < 1e-12);
        }
        let est = estimate_fractal_dimension(&hf).unwrap();
        assert!((est.hurst - 1.0).abs() < 1e-12 && (est.fractal_dimension - 2.0).abs() < 1e-12);
        // Uncorrelated heights (splitmix64 signs): S = 2 Var at every lag, so H = 0.
        let splitmix = |k: u64| {
            let mut x = k.wrapping_add(0x9E37_79B9_7F4A_7C15);
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        let z: Vec<f64> = (0..(n * n) as u64)
            .map(|k| if splitmix(k) >> 63 == 1 { 1.0 } else { -1.0 })
            .collect();
        let hf = Heightfield::new(n, n, d, [0.0, 0.0], z).unwrap();
        let est = estimate_fractal_dimension_with_lags(&hf, &[1, 2, 4]).unwrap();
        assert!(est.hurst.abs() < 0.1, "{est:?}");
    }

    #[test]
    fn bad_inputs_are_named() {
        let hf = Heightfield::flat(9, 9, 0.1, [0.0, 0.0], 0.2).unwrap();
        let e = estimate_fractal_dimension(&hf).unwrap_err().to_string();
        assert!(e.contains("heights") && e.contains("flat"), "{e}");
        let e = estimate_fractal_dimension_with_lags(&hf, &[1, 9])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lags") && e.contains('9'), "{e}");
        let e = estimate_fractal_dimension_with_lags(&hf, &[2, 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lags"), "{e}");
    }
}
