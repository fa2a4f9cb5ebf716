//! Fractional Brownian surfaces by spectral synthesis (Fourier filtering).
//!
//! A fractional Brownian surface with Hurst exponent H (fractal dimension D = 3 - H) has the
//! isotropic power spectrum P(k) ∝ |k|^-(2H+2) and the variogram
//! E[(z(p + h) - z(p))²] ∝ |h|^(2H). [`spectral_surface`] draws the Fourier coefficients c_j
//! of an M x M periodic grid (j the integer wavenumber, cycles per M steps) as complex Gaussians
//! with E|c_j|² = Q(j), Hermitian-symmetric (c_-j = conj(c_j); the self-conjugate modes real;
//! c_0 = 0), so that the inverse FFT is real; the n x n corner of the periodic field is returned,
//! with M = 2(n-1) rounded up to a 2^a·3^b FFT size, so the window never wraps around.
//!
//! Q is the power law, with two corrections that make the variogram of the grid values the
//! continuous surface's power law exactly, in expectation, at every lag small against M
//! (`expected_variogram_is_the_continuous_power_law` below checks it to 0.2 %):
//!
//! 1. **Aliasing.** Sampling the continuous surface on the grid folds all its wavenumbers into
//!    the grid's band: Q(j) = Σ_m |j + M m|^-(2H+2) over the images m ∈ Z², summed exactly for
//!    |m|∞ <= 2 and beyond that by the integral of |k|^-(2H+2) outside the square of half side
//!    2.5 M, taken as the same constant for every j. Without it the grid's high band lacks power
//!    and the small-lag variogram is too steep (D too low: 2.72 for 2.9).
//! 2. **Long waves.** A periodic grid holds no wave longer than M, and the lattice sum over its
//!    modes falls short of the continuous spectrum's integral near k = 0. For lags h << M the
//!    shortfall is exactly quadratic in h: -(2π h / M)² Z(2H) / 2, where
//!    Z(s) = 4 ζ(s/2) β(s/2) is the Epstein zeta function of the square lattice (analytically
//!    continued; negative for 0 < s < 2; ζ the Riemann zeta, β the Dirichlet beta function).
//!    A random tilt z += g_x·i + g_y·j (i, j grid indices) with g_x, g_y ~ N(0, -2π² Z(2H) / M²)
//!    supplies exactly that, its variogram being g² h². Without it the large-lag variogram is
//!    too flat (D too high: 2.16 for 2.1), most for H → 1.
//!
//! The result then has its mean removed and its rms scaled to the requested value (a scale
//! factor does not change D). Measured with [`super::estimate::estimate_fractal_dimension`] on
//! 257 x 257 grids, seeds 0..20 (mean ± sd): 2.1 -> 2.114 ± 0.044, 2.3 -> 2.303 ± 0.031,
//! 2.5 -> 2.501 ± 0.018, 2.7 -> 2.700 ± 0.010, 2.9 -> 2.900 ± 0.004 (rerun:
//! `cargo test --release -p rough-terrain-core mpd_bias_table -- --ignored --nocapture`). The
//! remaining spread at low D is that of single realisations: a strongly persistent surface
//! varies a lot from window to window.
//!
//! # Random draws
//!
//! One `ChaCha8Rng::seed_from_u64(seed)`. Modes in row-major order of the M x M coefficient
//! array (row = y wavenumber index, FFT order), skipping c_0 and every mode whose conjugate
//! partner came earlier: each takes one Box-Muller pair (a, b) from two uniforms
//! U = (next_u64() >> 11)·2^-53, c = sqrt(Q/2)·(a + i b), or c = sqrt(Q)·a for a self-conjugate
//! mode. Then g_x, g_y from one more pair. The FFT is rustfft's scalar (non-SIMD) algorithm,
//! chosen by size only, so the same seed and arguments give the same bits on every machine.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

use super::heightfield::Heightfield;
use crate::error::{check_open_interval, check_positive, Result, SimError};
use crate::numerics::standard_normal_pair;

/// Largest side accepted, points.
pub const MAX_SIDE: usize = 4097;

/// An n x n fractional Brownian surface of fractal dimension `fractal_dimension` (2 < D < 3)
/// over a square of side `size` (m, spacing size/(n-1), origin (0, 0)), zero mean, rms height
/// `rms` (m). Errors name the field and value.
pub fn spectral_surface(
    n: usize,
    fractal_dimension: f64,
    size: f64,
    rms: f64,
    seed: u64,
) -> Result<Heightfield> {
    check_open_interval("fractal_dimension", fractal_dimension, 2.0, 3.0)?;
    check_positive("size", size)?;
    check_positive("rms", rms)?;
    if !(3..=MAX_SIDE).contains(&n) {
        return Err(SimError::invalid(
            "n",
            n,
            format!("must lie in 3..={MAX_SIDE}"),
        ));
    }
    let hurst = 3.0 - fractal_dimension;
    let m = fft_size(2 * (n - 1));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let gain = gain_table(2.0 * hurst + 2.0, m);
    let half = m / 2 + 1;
    // |frequency| of FFT index i: i for i <= M/2, M - i above.
    let fold = |i: usize| if i <= m / 2 { i } else { m - i };
    let mut field = vec![Complex::new(0.0, 0.0); m * m];
    for j in 0..m {
        for i in 0..m {
            let k = j * m + i;
            let partner = ((m - j) % m) * m + (m - i) % m;
            if k == 0 || k > partner {
                continue;
            }
            let g = gain[fold(j) * half + fold(i)];
            let (a, b) = standard_normal_pair(&mut rng);
            if k == partner {
                field[k] = Complex::new(g * a, 0.0);
            } else {
                let c = Complex::new(a, b) * (g * std::f64::consts::FRAC_1_SQRT_2);
                field[k] = c;
                field[partner] = c.conj();
            }
        }
    }
    let (gx, gy) = standard_normal_pair(&mut rng);
    let mut planner = FftPlanner::<f64>::new();
    fft_2d(&mut field, m, planner.plan_fft_inverse(m).as_ref());
    let mf = m as f64;
    let tilt = (-2.0 * std::f64::consts::PI.powi(2) * epstein_zeta_square(2.0 * hurst)).sqrt() / mf;
    let mut z: Vec<f64> = Vec::with_capacity(n * n);
    for j in 0..n {
        z.extend(
            field[j * m..j * m + n]
                .iter()
                .enumerate()
                .map(|(i, c)| c.re + tilt * (gx * i as f64 + gy * j as f64)),
        );
    }
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let var = z.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / z.len() as f64;
    let scale = rms / var.sqrt();
    for v in &mut z {
        *v = (*v - mean) * scale;
    }
    Heightfield::new(n, n, size / (n - 1) as f64, [0.0, 0.0], z)
}

/// Images summed exactly on each side (|m|∞ <= IMAGES).
const IMAGES: i32 = 2;

/// sqrt(Q(a, b)) for a, b in 0..=M/2 (row-major, M/2+1 per row), Q the alias-summed spectrum
/// of the module docs; Q depends on |kx|, |ky| only and is symmetric in them. Q(0, 0) = 0.
fn gain_table(beta: f64, m: usize) -> Vec<f64> {
    let half = m / 2 + 1;
    let tail = image_tail(beta, m);
    let mf = m as f64;
    let mut table = vec![0.0; half * half];
    for b in 0..half {
        for a in b..half {
            if a == 0 {
                continue;
            }
            let mut q = tail;
            for my in -IMAGES..=IMAGES {
                let y = b as f64 + my as f64 * mf;
                for mx in -IMAGES..=IMAGES {
                    let x = a as f64 + mx as f64 * mf;
                    q += (x * x + y * y).powf(-0.5 * beta);
                }
            }
            let g = q.sqrt();
            table[b * half + a] = g;
            table[a * half + b] = g;
        }
    }
    table
}

/// The images beyond |m|∞ <= IMAGES, as a constant: (1/M²)∫ |k|^-β over the outside of the
/// square of half side L = (IMAGES + 1/2)·M (one image per M² of k-plane). In polar
/// coordinates the square's edge is at r = L / max(|cos θ|, |sin θ|), so the integral is
/// L^(2-β) / (β-2) · 8 ∫_0^{π/4} cos(θ)^(β-2) dθ (Simpson's rule, smooth integrand).
fn image_tail(beta: f64, m: usize) -> f64 {
    let l = (IMAGES as f64 + 0.5) * m as f64;
    let steps = 64;
    let h = std::f64::consts::FRAC_PI_4 / steps as f64;
    let f = |t: f64| t.cos().powf(beta - 2.0);
    let mut sum = f(0.0) + f(std::f64::consts::FRAC_PI_4);
    for k in 1..steps {
        sum += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
    }
    let angular = 8.0 * sum * h / 3.0;
    l.powf(2.0 - beta) / (beta - 2.0) * angular / (m as f64 * m as f64)
}

/// Σ_k (-1)^k a(k) for a completely monotone a, by the Cohen-Villegas-Zagier acceleration
/// (algorithm 1 of their 2000 paper): error about 5.8^-n relative.
fn alternating_sum(a: impl Fn(f64) -> f64, n: usize) -> f64 {
    let mut d = (3.0 + 8f64.sqrt()).powi(n as i32);
    d = 0.5 * (d + 1.0 / d);
    let (mut b, mut c, mut s) = (-1.0, -d, 0.0);
    for k in 0..n {
        let kf = k as f64;
        c = b - c;
        s += c * a(kf);
        b *= (kf + n as f64) * (kf - n as f64) / ((kf + 0.5) * (kf + 1.0));
    }
    s / d
}

/// Riemann ζ(s) for 0 < s < 1 through the Dirichlet eta function: ζ = η / (1 - 2^(1-s)).
fn zeta(s: f64) -> f64 {
    let eta = alternating_sum(|k| (k + 1.0).powf(-s), 40);
    eta / (1.0 - 2f64.powf(1.0 - s))
}

/// Dirichlet β(s) = Σ (-1)^k (2k+1)^-s.
fn dirichlet_beta(s: f64) -> f64 {
    alternating_sum(|k| (2.0 * k + 1.0).powf(-s), 40)
}

/// Epstein zeta function of the square lattice, Z(s) = Σ' (a² + b²)^(-s/2) = 4 ζ(s/2) β(s/2),
/// analytically continued to 0 < s < 2.
fn epstein_zeta_square(s: f64) -> f64 {
    4.0 * zeta(0.5 * s) * dirichlet_beta(0.5 * s)
}

/// Smallest 2^a·3^b >= `n` (sizes rustfft handles with its fastest scalar algorithms).
fn fft_size(n: usize) -> usize {
    let mut best = n.next_power_of_two();
    let mut p3 = 1;
    while p3 < best {
        let mut s = p3;
        while s < n {
            s *= 2;
        }
        best = best.min(s);
        p3 *= 3;
    }
    best
}

/// In-place 2-D FFT of a row-major m x m array: rows, transpose, rows, transpose.
fn fft_2d(data: &mut [Complex<f64>], m: usize, fft: &dyn rustfft::Fft<f64>) {
    fft.process(data);
    transpose(data, m);
    fft.process(data);
    transpose(data, m);
}

fn transpose(data: &mut [Complex<f64>], m: usize) {
    for j in 0..m {
        for i in j + 1..m {
            data.swap(j * m + i, i * m + j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::estimate::estimate_fractal_dimension;

    #[test]
    fn zeta_functions_match_reference_values() {
        // Reference values from mpmath 1.3 (zeta, dirichlet with chi = [0, 1, 0, -1]).
        for (s, z, b) in [
            (0.1, -0.603_037_519_856_241_7, 0.538_000_602_317_200_6),
            (0.5, -1.460_354_508_809_586_8, 0.667_691_457_189_609_2),
            (0.9, -9.430_114_019_402_254, 0.765_321_456_755_872_6),
        ] {
            assert!(
                (zeta(s) - z).abs() < 1e-12 * z.abs(),
                "zeta({s}) = {}",
                zeta(s)
            );
            assert!(
                (dirichlet_beta(s) - b).abs() < 1e-12,
                "beta({s}) = {}",
                dirichlet_beta(s)
            );
        }
        // Where the defining series converges (s > 2), Z(s) is the lattice sum itself.
        let s = 5.0;
        let mut direct = 0.0;
        for a in -400i64..=400 {
            for b in -400i64..=400 {
                if a != 0 || b != 0 {
                    direct += ((a * a + b * b) as f64).powf(-0.5 * s);
                }
            }
        }
        let zeta_25 = 1.341_487_257_250_917; // ζ(2.5), mpmath
        let beta_25 = 0.948_622_174_037_054_7; // β(2.5), mpmath
        assert!((4.0 * zeta_25 * beta_25 - direct).abs() < 1e-6, "{direct}");
    }

    /// The expected variogram of the synthesised grid, computed from its spectrum Q(j) and tilt
    /// exactly (no sampling; Q recomputed here independently of `gain_table`), equals the
    /// continuous fBm's closed form S(h) = K_H (2π h / M)^(2H), K_H = 4π 2^(-2H) Γ(1-H) /
    /// (2H Γ(1+H)) (the integral of |k|^-(2H+2) 2 (1 - cos k·h) over the plane), lag by lag.
    #[test]
    fn expected_variogram_is_the_continuous_power_law() {
        let m = 64usize;
        // K_H = 4π 2^(-2H) Γ(1-H) / (2H Γ(1+H)) from mpmath (checked there against the
        // quadrature 4π ∫ r^(-1-2H) (1 - J0(r)) dr).
        for &(h_exp, k_h) in &[
            (0.15, 40.566_971_362_057_97),
            (0.5, 12.566_370_614_359_172),
            (0.85, 14.966_036_165_854_698),
        ] {
            let beta = 2.0 * h_exp + 2.0;
            let tail = image_tail(beta, m);
            let freq = |i: usize| {
                if i <= m / 2 {
                    i as f64
                } else {
                    i as f64 - m as f64
                }
            };
            let tilt2 = -2.0 * std::f64::consts::PI.powi(2) * epstein_zeta_square(2.0 * h_exp)
                / (m * m) as f64;
            for lag in [1.0, 2.0, 5.0] {
                let mut s = 0.0;
                for j in 0..m {
                    for i in 0..m {
                        if i == 0 && j == 0 {
                            continue;
                        }
                        let (kx, ky) = (freq(i), freq(j));
                        let mut q = tail;
                        for my in -IMAGES..=IMAGES {
                            for mx in -IMAGES..=IMAGES {
                                let x = kx + (mx * m as i32) as f64;
                                let y = ky + (my * m as i32) as f64;
                                q += (x * x + y * y).powf(-0.5 * beta);
                            }
                        }
                        s += q * 2.0 * (1.0 - (std::f64::consts::TAU * kx * lag / m as f64).cos());
                    }
                }
                // Unnormalised inverse FFT of coefficients with E|c|² = Q: covariance Σ Q e^(...).
                let s = s + tilt2 * lag * lag;
                let want = k_h * (std::f64::consts::TAU * lag / m as f64).powf(2.0 * h_exp);
                assert!(
                    (s / want - 1.0).abs() < 2e-3,
                    "H {h_exp} lag {lag}: ratio {}",
                    s / want
                );
            }
        }
    }

    #[test]
    fn fft_sizes() {
        assert_eq!(fft_size(256), 256);
        assert_eq!(fft_size(257), 288);
        assert_eq!(fft_size(100), 108);
        assert_eq!(fft_size(2), 2);
    }

    #[test]
    fn shape_rms_mean_and_determinism() {
        let a = spectral_surface(65, 2.4, 3.0, 0.02, 9).unwrap();
        assert_eq!((a.nx(), a.ny()), (65, 65));
        assert_eq!(a.spacing(), 3.0 / 64.0);
        let z = a.heights();
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
        assert!(mean.abs() < 1e-15 && (rms - 0.02).abs() < 1e-12);
        let b = spectral_surface(65, 2.4, 3.0, 0.02, 9).unwrap();
        assert!(z
            .iter()
            .zip(b.heights())
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        let c = spectral_surface(65, 2.4, 3.0, 0.02, 10).unwrap();
        assert!(z.iter().zip(c.heights()).all(|(x, y)| x != y));
    }

    #[test]
    fn bad_arguments_name_the_field() {
        let e = spectral_surface(65, 3.0, 1.0, 0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fractal_dimension"), "{e}");
        let e = spectral_surface(2, 2.5, 1.0, 0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`n`"), "{e}");
        let e = spectral_surface(9, 2.5, 1.0, 0.0, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("rms"), "{e}");
    }

    /// The estimator recovers the requested D on 257 x 257 grids, seeds 0..20, with the mean
    /// and spread the module docs state (`mean`, `sd`, to their printed digits: the draws are
    /// deterministic), and the bias of the mean within three of its standard errors.
    fn check_dimension(d: f64, mean: f64, sd: f64) {
        let seeds = 20;
        let estimates: Vec<f64> = (0..seeds)
            .map(|seed| {
                let hf = spectral_surface(257, d, 1.0, 0.01, seed).unwrap();
                estimate_fractal_dimension(&hf).unwrap().fractal_dimension
            })
            .collect();
        let n = seeds as f64;
        let m = estimates.iter().sum::<f64>() / n;
        let s = (estimates.iter().map(|e| (e - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        eprintln!("spectral D {d}: estimated {m:.4} ± {s:.4}");
        assert!(
            (m - mean).abs() <= 0.0005 && (s - sd).abs() <= 0.0005,
            "requested {d}: {m} ± {s}, the docs say {mean} ± {sd}"
        );
        let standard_error = s / n.sqrt();
        assert!(
            (m - d).abs() < 3.0 * standard_error,
            "requested {d}: bias {} is over 3 standard errors ({standard_error})",
            m - d
        );
    }

    #[test]
    fn estimated_dimension_matches_2_1() {
        check_dimension(2.1, 2.114, 0.044);
    }

    #[test]
    fn estimated_dimension_matches_2_3() {
        check_dimension(2.3, 2.303, 0.031);
    }

    #[test]
    fn estimated_dimension_matches_2_5() {
        check_dimension(2.5, 2.501, 0.018);
    }

    #[test]
    fn estimated_dimension_matches_2_7() {
        check_dimension(2.7, 2.700, 0.010);
    }

    #[test]
    fn estimated_dimension_matches_2_9() {
        check_dimension(2.9, 2.900, 0.004);
    }
}
