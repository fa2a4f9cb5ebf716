//! Trace-comparison metrics of the sim-to-real diagnosis that are too slow in Python: the
//! dynamic-time-warping path of ISO/TS 18571's magnitude error, which the standard runs on a
//! 10 kHz grid (a 1.6 s record is 16,000 points and 2.6 million cells in its band).

use crate::error::{Result, SimError};

/// The two sums of ISO/TS 18571's magnitude error along the dynamic-time-warping path of two
/// equal-length records: (Σ |c_i - t_j|, Σ |t_j|) over the path's cells (i on `candidate`,
/// j on `reference`). The error is their ratio.
///
/// The path runs from (0, 0) to (n - 1, n - 1) with steps (1, 0), (0, 1) and (1, 1) of equal
/// weight and local cost (c_i - t_j)², inside the Sakoe-Chiba band |i - j| <= `band`. Ties
/// go as backtracking in the open implementations takes them: of the predecessors (i - 1, j),
/// (i, j - 1), (i - 1, j - 1), tried in that order, the first with the smallest accumulated
/// cost. Each cell carries the sums of its own best path, so nothing is backtracked and the
/// memory is two rows of the band.
///
/// Errors name the argument: records empty or of different lengths, or not finite.
pub fn dtw_path_sums(candidate: &[f64], reference: &[f64], band: usize) -> Result<[f64; 2]> {
    let n = candidate.len();
    if n == 0 || reference.len() != n {
        return Err(SimError::invalid(
            "reference",
            format!("{} samples against {n}", reference.len()),
            "needs as many samples as the candidate, at least one",
        ));
    }
    for (name, x) in [("candidate", candidate), ("reference", reference)] {
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(SimError::invalid(
                format!("{name}[{k}]"),
                x[k],
                "must be finite",
            ));
        }
    }
    let band = band.min(n - 1);
    let width = 2 * band + 1;
    // (accumulated cost, Σ |c - t|, Σ |t|) of row i at column j, stored at j + band - i.
    let unreached = [f64::INFINITY, 0.0, 0.0];
    let mut prev = vec![unreached; width];
    let mut cur = vec![unreached; width];
    for (i, &c) in candidate.iter().enumerate() {
        cur.fill(unreached);
        let (j_lo, j_hi) = (i.saturating_sub(band), (i + band).min(n - 1));
        for (j, &t) in reference.iter().enumerate().take(j_hi + 1).skip(j_lo) {
            let k = j + band - i;
            let best = if i == 0 && j == 0 {
                [0.0; 3]
            } else {
                let up = if i > 0 && k + 1 < width {
                    prev[k + 1]
                } else {
                    unreached
                };
                let left = if j > j_lo { cur[k - 1] } else { unreached };
                let diag = if i > 0 && j > 0 { prev[k] } else { unreached };
                let b = if left[0] < up[0] { left } else { up };
                if diag[0] < b[0] {
                    diag
                } else {
                    b
                }
            };
            let d = c - t;
            cur[k] = [best[0] + d * d, best[1] + d.abs(), best[2] + t.abs()];
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    let end = prev[band];
    Ok([end[1], end[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The full cost matrix, then the path backtracked with the documented tie order.
    fn brute_force(c: &[f64], t: &[f64], band: usize) -> [f64; 2] {
        let n = c.len();
        let mut acc = vec![vec![f64::INFINITY; n]; n];
        for i in 0..n {
            for j in 0..n {
                if i.abs_diff(j) > band {
                    continue;
                }
                let d = (c[i] - t[j]).powi(2);
                acc[i][j] = if i == 0 && j == 0 {
                    d
                } else {
                    let up = if i > 0 { acc[i - 1][j] } else { f64::INFINITY };
                    let left = if j > 0 { acc[i][j - 1] } else { f64::INFINITY };
                    let diag = if i > 0 && j > 0 {
                        acc[i - 1][j - 1]
                    } else {
                        f64::INFINITY
                    };
                    up.min(left).min(diag) + d
                };
            }
        }
        let (mut i, mut j) = (n - 1, n - 1);
        let mut sums = [(c[i] - t[j]).abs(), t[j].abs()];
        while (i, j) != (0, 0) {
            let mut options = Vec::new();
            if i > 0 {
                options.push((i - 1, j));
            }
            if j > 0 {
                options.push((i, j - 1));
            }
            if i > 0 && j > 0 {
                options.push((i - 1, j - 1));
            }
            let mut best = options[0];
            for &o in &options[1..] {
                if acc[o.0][o.1] < acc[best.0][best.1] {
                    best = o;
                }
            }
            (i, j) = best;
            sums[0] += (c[i] - t[j]).abs();
            sums[1] += t[j].abs();
        }
        sums
    }

    #[test]
    fn the_banded_path_is_the_backtracked_one() {
        let mut state = 7u64;
        let mut draw = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (n, band) in [(1, 0), (2, 0), (5, 1), (40, 3), (60, 59), (33, 100)] {
            let c: Vec<f64> = (0..n).map(|_| draw()).collect();
            // Rounded values make ties, where the order of the predecessors decides.
            let t: Vec<f64> = (0..n).map(|_| (draw() * 4.0).round() / 4.0).collect();
            let got = dtw_path_sums(&c, &t, band).unwrap();
            let want = brute_force(&c, &t, band.min(n - 1));
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "{n} {band}: {got:?} {want:?}"
                );
            }
        }
        // A record against itself: a zero error on the diagonal.
        let x = [1.0, -2.0, 3.0];
        assert_eq!(dtw_path_sums(&x, &x, 1).unwrap(), [0.0, 6.0]);
    }

    #[test]
    fn bad_records_name_the_argument() {
        let err = dtw_path_sums(&[1.0, 2.0], &[1.0], 1).unwrap_err();
        assert!(err.to_string().contains("reference"), "{err}");
        let err = dtw_path_sums(&[1.0, f64::NAN], &[1.0, 2.0], 1).unwrap_err();
        assert!(err.to_string().contains("candidate[1]"), "{err}");
        assert!(dtw_path_sums(&[], &[], 0).is_err());
    }
}
