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
    // Row i holds column j at j + band - i + 1, with a slot on each side that stays
    // unreached, so every predecessor is a plain read: (i - 1, j) at k + 1 of the previous
    // row, (i - 1, j - 1) at k, (i, j - 1) at k - 1 of this one. Costs and the two sums are
    // kept apart; a sum is read only where its cost is finite.
    let width = 2 * band + 3;
    let mut prev = Row::new(width);
    let mut cur = Row::new(width);
    // Row 0: from (0, 0) along j only.
    let (mut cost, mut s1, mut s2) = (0.0, 0.0, 0.0);
    for (j, &t) in reference.iter().enumerate().take(band + 1) {
        let d = candidate[0] - t;
        (cost, s1, s2) = (cost + d * d, s1 + d.abs(), s2 + t.abs());
        let k = j + band + 1;
        (prev.cost[k], prev.abs_diff[k], prev.abs_ref[k]) = (cost, s1, s2);
    }
    for (i, &c) in candidate.iter().enumerate().skip(1) {
        cur.cost.fill(f64::INFINITY);
        let (j_lo, j_hi) = (i.saturating_sub(band), (i + band).min(n - 1));
        for (j, &t) in reference.iter().enumerate().take(j_hi + 1).skip(j_lo) {
            let k = j + band + 1 - i;
            let (up, left, diag) = (prev.cost[k + 1], cur.cost[k - 1], prev.cost[k]);
            let (mut best, mut b1, mut b2) = if left < up {
                (left, cur.abs_diff[k - 1], cur.abs_ref[k - 1])
            } else {
                (up, prev.abs_diff[k + 1], prev.abs_ref[k + 1])
            };
            if diag < best {
                (best, b1, b2) = (diag, prev.abs_diff[k], prev.abs_ref[k]);
            }
            let d = c - t;
            cur.cost[k] = best + d * d;
            cur.abs_diff[k] = b1 + d.abs();
            cur.abs_ref[k] = b2 + t.abs();
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    let end = band + 1;
    Ok([prev.abs_diff[end], prev.abs_ref[end]])
}

/// One row of the band: accumulated cost and the two sums of each cell's best path.
struct Row {
    cost: Vec<f64>,
    abs_diff: Vec<f64>,
    abs_ref: Vec<f64>,
}

impl Row {
    fn new(width: usize) -> Self {
        Self {
            cost: vec![f64::INFINITY; width],
            abs_diff: vec![0.0; width],
            abs_ref: vec![0.0; width],
        }
    }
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
