//! Fractal midpoint displacement (MPD), thesis section 2.3.2, eqs. 2.1-2.4.
//!
//! # The method as implemented
//!
//! A grid of prescribed heights is refined N times. Pass n (n = 1..N) halves the spacing:
//! 1. **square step** (eq. 2.1): every cell centre gets the mean of the cell's 4 corners plus
//!    X_n;
//! 2. **edge step** (eq. 2.2): every edge midpoint gets the mean of its available neighbours at
//!    the new half spacing (the edge's 2 endpoints and the centres of the 1 or 2 cells sharing
//!    it) plus X_n. On the first pass over a single square every edge is a boundary edge, so
//!    the mean is over 3 points exactly as eq. 2.2; interior edges (later passes, or any pass of
//!    [`densify`] over several coarse cells) use 4 and boundary edges always 3. An edge shared by
//!    two cells is computed once.
//!
//! X_n is uniform, zero-mean, with full width (range) u_n = σ / 2^((n-1)H) (eq. 2.3, where the
//! thesis writes the range without its scale: σ is the `amplitude` argument, the range of the
//! first pass), with H = 3 - D (eq. 2.4) and 0 < H < 1, i.e. 2 < D < 3. Both steps of a pass use
//! the same u_n, as the thesis has it.
//!
//! N passes give (K-1)·2^N + 1 by (L-1)·2^N + 1 points with spacing d/2^N from a K x L grid of
//! spacing d: (2^N+1)² points for one square. (The thesis's text says the spacing becomes
//! d/(N+1); that is a slip: each pass halves it, and its own figure 2.8, "289 grid points", is
//! 17² = (2^4+1)², i.e. N = 4 and spacing d/16.) The given heights sit on the fine grid at
//! stride 2^N and are never changed.
//!
//! # Random draws (bit-exact reproducibility)
//!
//! One `ChaCha8Rng::seed_from_u64(seed)`. Each X_n is u_n·(U - 1/2) with
//! U = (next_u64() >> 11)·2^-53 in [0, 1). Pass n draws first for all cell centres in
//! row-major order of the fine grid (row index j, along y, outer; column i inner), then for all
//! edge midpoints in row-major order. Same seed, same arguments: same bits on every platform.
//!
//! # Measured fractal dimension (bias of the method)
//!
//! The method's surfaces are not exactly fractional Brownian: the averaging of 3 or 4
//! neighbours and the equal noise of both steps bend the structure function. Measured with
//! [`super::estimate::estimate_fractal_dimension`] (variogram over lags 1-16 grid steps) on
//! 257 x 257 grids (N = 8), 20 seeds each (seed 0..20), corners zero:
//!
//! | requested D | estimated D (mean ± sd over 20 seeds) |
//! |---|---|
//! | 2.1 | 2.257 ± 0.015 |
//! | 2.3 | 2.415 ± 0.012 |
//! | 2.5 | 2.571 ± 0.008 |
//! | 2.7 | 2.701 ± 0.005 |
//! | 2.9 | 2.796 ± 0.004 |
//!
//! So the method roughly holds D near 2.7, overshoots smooth requests (by +0.16 at 2.1) and
//! undershoots very rough ones (by -0.10 at 2.9); its range of estimated D (2.26..2.80) is
//! narrower than the requested one. Amplitude and size do not change these numbers (D is a
//! log-log slope). Rerun (also prints the spectral method's column):
//! `cargo test --release -p rough-terrain-core mpd_bias_table -- --ignored --nocapture`.
//! Where the requested D must hold, use [`super::spectral::spectral_surface`].

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::heightfield::{GridStorage, Heightfield};
use crate::error::{check_non_negative, check_open_interval, check_positive, Result, SimError};
use crate::numerics::unit_from_word;

/// Largest number of passes accepted (a single square then has 4097² = 16.8 M points).
pub const MAX_ITERATIONS: u32 = 12;

/// The next `out.len()` draws X = range·(U - 1/2) of the stream, U as `numerics::unit_uniform`
/// would give them one call at a time: a ChaCha generator's `next_u64` from a fresh seed
/// returns its words two at a time, little-endian, which is the stream's bytes read as u64
/// (`bytes` holds them: 8 per draw). In bulk, the loops that use them have no calls in them.
fn draws(rng: &mut ChaCha8Rng, range: f64, bytes: &mut [u8], out: &mut [f64]) {
    let bytes = &mut bytes[..8 * out.len()];
    rng.fill_bytes(bytes);
    for (x, b) in out.iter_mut().zip(bytes.chunks_exact(8)) {
        let word = u64::from_le_bytes(b.try_into().expect("chunks of 8"));
        *x = range * (unit_from_word(word) - 0.5);
    }
}

/// Fractal terrain over one square of side `size` (m) with its four corners at height 0
/// (the thesis's figure 2.8 setting): N = `iterations` passes give (2^N+1)² points, spacing
/// size/2^N, origin (0, 0). `amplitude` is σ, the full width of the first pass's noise (m).
///
/// Errors name the field and value: `fractal_dimension` outside (2, 3), `size` not > 0,
/// `amplitude` < 0, `iterations` over `MAX_ITERATIONS`.
pub fn midpoint_displacement(
    iterations: u32,
    fractal_dimension: f64,
    size: f64,
    amplitude: f64,
    seed: u64,
) -> Result<Heightfield> {
    midpoint_displacement_in(
        GridStorage::default(),
        iterations,
        fractal_dimension,
        size,
        amplitude,
        seed,
    )
}

/// [`midpoint_displacement`] built in the arrays of a heightfield no longer needed
/// ([`Heightfield::into_storage`]): the same bits, without fresh memory.
pub fn midpoint_displacement_in(
    storage: GridStorage,
    iterations: u32,
    fractal_dimension: f64,
    size: f64,
    amplitude: f64,
    seed: u64,
) -> Result<Heightfield> {
    check_positive("size", size)?;
    let corners = Heightfield::new(2, 2, size, [0.0, 0.0], vec![0.0; 4])?;
    densify_in(
        storage,
        &corners,
        iterations,
        fractal_dimension,
        amplitude,
        seed,
    )
}

/// Densifies a coarse grid of measured heights (any K x L >= 2 x 2, spacing d) by midpoint
/// displacement: N = `iterations` passes over the whole fine grid, spacing d/2^N, same origin.
/// Every coarse height is kept exactly, at fine index (2^N·i, 2^N·j). `amplitude` is σ, the full
/// width of the first pass's noise (m); `amplitude = 0` gives the deterministic MPD mean
/// (repeated neighbour averaging).
pub fn densify(
    coarse: &Heightfield,
    iterations: u32,
    fractal_dimension: f64,
    amplitude: f64,
    seed: u64,
) -> Result<Heightfield> {
    densify_in(
        GridStorage::default(),
        coarse,
        iterations,
        fractal_dimension,
        amplitude,
        seed,
    )
}

/// [`densify`] built in `storage`'s arrays ([`midpoint_displacement_in`]).
pub fn densify_in(
    mut storage: GridStorage,
    coarse: &Heightfield,
    iterations: u32,
    fractal_dimension: f64,
    amplitude: f64,
    seed: u64,
) -> Result<Heightfield> {
    check_open_interval("fractal_dimension", fractal_dimension, 2.0, 3.0)?;
    check_non_negative("amplitude", amplitude)?;
    if iterations > MAX_ITERATIONS {
        return Err(SimError::invalid(
            "iterations",
            iterations,
            format!("must lie in 0..={MAX_ITERATIONS}"),
        ));
    }
    let hurst = 3.0 - fractal_dimension;
    let stride = 1usize << iterations;
    let (kx, ky) = (coarse.nx(), coarse.ny());
    let nx = (kx - 1) * stride + 1;
    let ny = (ky - 1) * stride + 1;
    let points = nx
        .checked_mul(ny)
        .filter(|&p| p <= 1 << 26)
        .ok_or_else(|| {
            SimError::invalid(
                "iterations",
                iterations,
                format!("a {kx} x {ky} grid refined {iterations} times exceeds 2^26 points"),
            )
        })?;
    // Every point is written below (the coarse ones here, the others by exactly one step of
    // one pass), so reused heights need no clearing.
    let mut z = std::mem::take(&mut storage.heights);
    z.truncate(points);
    z.resize(points, 0.0);
    for j in 0..ky {
        for i in 0..kx {
            z[j * stride * nx + i * stride] = coarse.at(i, j);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // One row's draws at a time.
    let mut noise = vec![0.0; nx];
    let mut bytes = vec![0u8; 8 * nx];
    for n in 1..=iterations {
        let step = stride >> (n - 1);
        let half = step / 2;
        let range = amplitude / 2f64.powf((n - 1) as f64 * hurst);
        // Square step (eq. 2.1): row j from the rows half a step above and below.
        for j in (half..ny).step_by(step) {
            let (above, rest) = z.split_at_mut(j * nx);
            let (row, below) = rest.split_at_mut(nx);
            let up = &above[(j - half) * nx..(j - half + 1) * nx];
            let down = &below[(half - 1) * nx..half * nx];
            let x = &mut noise[..(nx - half).div_ceil(step)];
            draws(&mut rng, range, &mut bytes, x);
            for (i, x) in (half..nx).step_by(step).zip(x.iter()) {
                let mean = 0.25 * (up[i - half] + up[i + half] + down[i - half] + down[i + half]);
                row[i] = mean + x;
            }
        }
        // Edge step (eq. 2.2): rows on the coarse lines hold x-edges at odd multiples of
        // `half`; rows through the centres hold y-edges at multiples of `step`. The mean is
        // over the neighbours that exist, summed left, right, above, below from 0.0: the sums
        // of the loop that tests each neighbour, bit for bit, without its tests.
        for j in (0..ny).step_by(half) {
            let (above, rest) = z.split_at_mut(j * nx);
            let (row, below) = rest.split_at_mut(nx);
            if j % step == 0 {
                // Both neighbours along the row exist; the grid's first and last rows have
                // no row above or below.
                let up = (j >= half).then(|| &above[(j - half) * nx..(j - half + 1) * nx]);
                let down = (j + half < ny).then(|| &below[(half - 1) * nx..half * nx]);
                let x = &mut noise[..(nx - half).div_ceil(step)];
                draws(&mut rng, range, &mut bytes, x);
                for (i, x) in (half..nx).step_by(step).zip(x.iter()) {
                    let mut sum = 0.0 + row[i - half] + row[i + half];
                    let mut count = 2.0;
                    for v in [up, down].into_iter().flatten() {
                        sum += v[i];
                        count += 1.0;
                    }
                    row[i] = sum / count + x;
                }
            } else {
                // Rows above and below exist; the first and last points miss one along it.
                let up = &above[(j - half) * nx..(j - half + 1) * nx];
                let down = &below[(half - 1) * nx..half * nx];
                let x = &mut noise[..nx.div_ceil(step)];
                draws(&mut rng, range, &mut bytes, x);
                let l = nx - 1;
                row[0] = (0.0 + row[half] + up[0] + down[0]) / 3.0 + x[0];
                for (i, x) in (step..l).step_by(step).zip(&x[1..]) {
                    let sum = 0.0 + row[i - half] + row[i + half] + up[i] + down[i];
                    row[i] = sum / 4.0 + x;
                }
                row[l] = (0.0 + row[l - half] + up[l] + down[l]) / 3.0 + x[x.len() - 1];
            }
        }
    }
    Heightfield::new_in(
        nx,
        ny,
        coarse.spacing() / stride as f64,
        coarse.origin(),
        z,
        storage,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::unit_uniform;

    #[test]
    fn shape_spacing_and_corners() {
        for n in 0..=5u32 {
            let hf = midpoint_displacement(n, 2.3, 3.2, 0.1, 7).unwrap();
            let side = (1usize << n) + 1;
            assert_eq!((hf.nx(), hf.ny()), (side, side));
            assert_eq!(hf.spacing(), 3.2 / (1u32 << n) as f64);
            assert_eq!(hf.far_corner(), [3.2, 3.2]);
            for (i, j) in [(0, 0), (side - 1, 0), (0, side - 1), (side - 1, side - 1)] {
                assert_eq!(hf.at(i, j), 0.0);
            }
        }
        // Figure 2.8's "289 grid points" is N = 4.
        let hf = midpoint_displacement(4, 2.1, 1.0, 1.0, 0).unwrap();
        assert_eq!(hf.heights().len(), 289);
    }

    #[test]
    fn built_in_reused_arrays_equals_built_fresh() {
        // Arrays from a larger grid, a smaller one and the same size: heights, cell maxima
        // and slope bounds all equal the fresh build's (stale values never show through).
        let mut storage = GridStorage::default();
        for (n, d, seed) in [(7u32, 2.8, 1u64), (4, 2.2, 2), (6, 2.5, 3), (6, 2.4, 4)] {
            let fresh = midpoint_displacement(n, d, 3.0, 0.1, seed).unwrap();
            let reused = midpoint_displacement_in(storage, n, d, 3.0, 0.1, seed).unwrap();
            assert_eq!(reused, fresh, "N = {n}");
            storage = reused.into_storage();
        }
        let coarse =
            Heightfield::new(3, 2, 0.5, [1.0, 2.0], vec![0.1, -0.2, 0.0, 0.3, 0.05, -0.1]).unwrap();
        let fresh = densify(&coarse, 3, 2.3, 0.02, 9).unwrap();
        assert_eq!(
            densify_in(storage, &coarse, 3, 2.3, 0.02, 9).unwrap(),
            fresh
        );
    }

    #[test]
    fn same_seed_same_bits_different_seed_differs() {
        let a = midpoint_displacement(6, 2.4, 2.0, 0.05, 42).unwrap();
        let b = midpoint_displacement(6, 2.4, 2.0, 0.05, 42).unwrap();
        let c = midpoint_displacement(6, 2.4, 2.0, 0.05, 43).unwrap();
        assert!(a
            .heights()
            .iter()
            .zip(b.heights())
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(
            a.heights()
                .iter()
                .zip(c.heights())
                .filter(|(x, y)| x != y)
                .count()
                > 4000
        );
    }

    /// An independent, literal transcription of eqs. 2.1-2.3 for one square and N = 1 and 2,
    /// with the draws taken in the documented order.
    #[test]
    fn first_two_passes_follow_eqs_2_1_to_2_3() {
        let (d, sigma, seed) = (2.7, 0.4, 11u64);
        let h = 3.0 - d;
        let hf = midpoint_displacement(2, d, 1.0, sigma, seed).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut x = |n: u32| sigma / 2f64.powf((n - 1) as f64 * h) * (unit_uniform(&mut rng) - 0.5);
        // Pass 1 on the 5 x 5 fine grid (stride 2): centre (2, 2), then edges in row-major order
        // (2, 0), (0, 2), (4, 2), (2, 4).
        let mut g = [[f64::NAN; 5]; 5]; // g[j][i]
        for (i, j) in [(0, 0), (4, 0), (0, 4), (4, 4)] {
            g[j][i] = 0.0;
        }
        g[2][2] = 0.25 * (g[0][0] + g[0][4] + g[4][0] + g[4][4]) + x(1); // eq. 2.1
        g[0][2] = (g[0][0] + g[0][4] + g[2][2]) / 3.0 + x(1); // eq. 2.2
        g[2][0] = (g[0][0] + g[4][0] + g[2][2]) / 3.0 + x(1);
        g[2][4] = (g[0][4] + g[4][4] + g[2][2]) / 3.0 + x(1);
        g[4][2] = (g[4][0] + g[4][4] + g[2][2]) / 3.0 + x(1);
        // Pass 2: centres (1,1), (3,1), (1,3), (3,3) in row-major order.
        for (i, j) in [(1, 1), (3, 1), (1, 3), (3, 3)] {
            g[j][i] = 0.25
                * (g[j - 1][i - 1] + g[j - 1][i + 1] + g[j + 1][i - 1] + g[j + 1][i + 1])
                + x(2);
        }
        // Edges in row-major order; neighbours at distance 1 that exist.
        for j in 0..5usize {
            for i in 0..5usize {
                if (i + j) % 2 == 1 {
                    let mut nb = Vec::new();
                    if i > 0 {
                        nb.push(g[j][i - 1]);
                    }
                    if i < 4 {
                        nb.push(g[j][i + 1]);
                    }
                    if j > 0 {
                        nb.push(g[j - 1][i]);
                    }
                    if j < 4 {
                        nb.push(g[j + 1][i]);
                    }
                    let interior = i > 0 && i < 4 && j > 0 && j < 4;
                    assert_eq!(nb.len(), if interior { 4 } else { 3 });
                    g[j][i] = nb.iter().sum::<f64>() / nb.len() as f64 + x(2);
                }
            }
        }
        for (j, row) in g.iter().enumerate() {
            for (i, want) in row.iter().enumerate() {
                assert!(
                    (hf.at(i, j) - want).abs() < 1e-15,
                    "({i}, {j}): {} vs {want}",
                    hf.at(i, j)
                );
            }
        }
    }

    #[test]
    fn noise_range_shrinks_as_eq_2_3() {
        // Pass-1 centre of a zero-corner square is pure X_1: over many seeds it is uniform on
        // [-σ/2, σ/2]. With N = 2 the pass-2 centre (1, 1) minus the mean of its corners is pure
        // X_2, uniform on [-u_2/2, u_2/2], u_2 = σ 2^-H.
        let (sigma, d) = (0.8, 2.2);
        let u2 = sigma / 2f64.powf(3.0 - d);
        let (mut lo1, mut hi1, mut lo2, mut hi2, mut m2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0);
        let seeds = 4000;
        for seed in 0..seeds {
            let hf = midpoint_displacement(2, d, 1.0, sigma, seed).unwrap();
            let x1 = hf.at(2, 2);
            let x2 = hf.at(1, 1) - 0.25 * (hf.at(0, 0) + hf.at(2, 0) + hf.at(0, 2) + hf.at(2, 2));
            lo1 = lo1.min(x1);
            hi1 = hi1.max(x1);
            lo2 = lo2.min(x2);
            hi2 = hi2.max(x2);
            m2 += x2 * x2 / seeds as f64;
        }
        assert!(hi1 <= sigma / 2.0 && lo1 >= -sigma / 2.0);
        assert!(hi1 > 0.49 * sigma && lo1 < -0.49 * sigma);
        assert!(hi2 <= u2 / 2.0 && lo2 >= -u2 / 2.0);
        assert!(hi2 > 0.49 * u2 && lo2 < -0.49 * u2);
        // Variance of a uniform of width u is u²/12 (4000 samples: 2.2 % standard error).
        assert!(
            (m2 / (u2 * u2 / 12.0) - 1.0).abs() < 0.08,
            "{}",
            m2 / (u2 * u2 / 12.0)
        );
    }

    #[test]
    fn densify_keeps_every_coarse_height_and_shares_edges() {
        let coarse_z = vec![
            0.0, 0.3, -0.2, 0.1, 0.5, 0.05, -0.4, 0.2, 0.0, 0.25, -0.1, 0.15,
        ];
        let coarse = Heightfield::new(4, 3, 0.5, [1.0, -2.0], coarse_z).unwrap();
        let fine = densify(&coarse, 4, 2.5, 0.2, 3).unwrap();
        assert_eq!((fine.nx(), fine.ny()), (3 * 16 + 1, 2 * 16 + 1));
        assert_eq!(fine.spacing(), 0.5 / 16.0);
        assert_eq!(fine.origin(), [1.0, -2.0]);
        assert_eq!(fine.far_corner(), coarse.far_corner());
        for j in 0..3 {
            for i in 0..4 {
                assert_eq!(fine.at(16 * i, 16 * j), coarse.at(i, j));
            }
        }
        // With zero amplitude the first pass's shared edge between the two lower-left cells,
        // fine point (16, 8), is the mean of its 4 neighbours: the two coarse endpoints and the
        // two cell centres (each the mean of its cell's corners). A per-cell method would have
        // used 3 points.
        let mean = densify(&coarse, 1, 2.5, 0.0, 0).unwrap();
        let c = |i, j| coarse.at(i, j);
        let centre_a = 0.25 * (c(0, 0) + c(1, 0) + c(0, 1) + c(1, 1));
        let centre_b = 0.25 * (c(1, 0) + c(2, 0) + c(1, 1) + c(2, 1));
        let want = 0.25 * (c(1, 0) + c(1, 1) + centre_a + centre_b);
        assert!((mean.at(2, 1) - want).abs() < 1e-15);
        // Means of equal heights: a constant stays constant without noise.
        let flat = Heightfield::flat(3, 3, 1.0, [0.0, 0.0], 0.7).unwrap();
        let out = densify(&flat, 3, 2.2, 0.0, 1).unwrap();
        assert!(out.heights().iter().all(|&z| (z - 0.7).abs() < 1e-15));
    }

    /// Averaged over seeds, the estimated D rises with the requested D over 2.1..2.9.
    #[test]
    fn estimated_dimension_rises_with_the_requested_one() {
        let mut last = 2.0;
        for &d in &[2.1, 2.3, 2.5, 2.7, 2.9] {
            let seeds = 4;
            let mut mean = 0.0;
            for seed in 0..seeds {
                let hf = midpoint_displacement(7, d, 1.0, 0.02, seed).unwrap();
                mean += crate::terrain::estimate::estimate_fractal_dimension(&hf)
                    .unwrap()
                    .fractal_dimension
                    / seeds as f64;
            }
            assert!(
                mean > last + 0.05,
                "requested {d}: estimated {mean}, previous {last}"
            );
            assert!(mean > 2.0 && mean < 3.0);
            last = mean;
        }
    }

    #[test]
    fn bad_arguments_name_the_field() {
        let e = midpoint_displacement(4, 3.5, 1.0, 0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fractal_dimension") && e.contains("3.5"), "{e}");
        let e = midpoint_displacement(4, 2.0, 1.0, 0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("fractal_dimension"), "{e}");
        let e = midpoint_displacement(4, 2.5, 0.0, 0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("size"), "{e}");
        let e = midpoint_displacement(4, 2.5, 1.0, -0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("amplitude"), "{e}");
        let e = midpoint_displacement(13, 2.5, 1.0, 0.1, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("iterations") && e.contains("13"), "{e}");
    }
}

/// The bias table of the module docs (run with `--ignored --nocapture`, in release).
#[cfg(test)]
mod bias_table {
    use super::*;
    use crate::terrain::estimate::estimate_fractal_dimension;
    use crate::terrain::spectral::spectral_surface;

    fn stats(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt();
        (m, sd)
    }

    #[test]
    #[ignore]
    fn mpd_bias_table() {
        println!("| requested D | MPD estimate (mean ± sd) | spectral estimate (mean ± sd) |");
        println!("|---|---|---|");
        for &d in &[2.1, 2.3, 2.5, 2.7, 2.9] {
            let mpd: Vec<f64> = (0..20)
                .map(|seed| {
                    estimate_fractal_dimension(
                        &midpoint_displacement(8, d, 1.0, 0.01, seed).unwrap(),
                    )
                    .unwrap()
                    .fractal_dimension
                })
                .collect();
            let spec: Vec<f64> = (0..20)
                .map(|seed| {
                    estimate_fractal_dimension(&spectral_surface(257, d, 1.0, 0.01, seed).unwrap())
                        .unwrap()
                        .fractal_dimension
                })
                .collect();
            let ((mm, ms), (sm, ss)) = (stats(&mpd), stats(&spec));
            println!("| {d} | {mm:.3} ± {ms:.3} | {sm:.3} ± {ss:.3} |");
        }
    }
}
