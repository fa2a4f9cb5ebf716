//! Uniform and normal draws from a caller-owned generator, shared by the terrain generators,
//! the domain randomisation and the observation noise. Each draw consumes a fixed number of
//! 64-bit words (one per uniform), so a stream's later draws do not depend on the values of
//! earlier ones.

use rand::Rng;

/// Uniform draw in [0, 1) from the top 53 bits of one 64-bit output.
#[inline]
pub fn unit_uniform<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    unit_from_word(rng.next_u64())
}

/// The uniform of [`unit_uniform`] from its 64-bit word (for draws made in bulk from bytes).
#[inline(always)]
pub fn unit_from_word(word: u64) -> f64 {
    (word >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform draw in [lo, hi] (lo + (hi - lo)·U, one word; `lo` itself when lo = hi).
#[inline]
pub fn uniform_in<R: Rng + ?Sized>(rng: &mut R, [lo, hi]: [f64; 2]) -> f64 {
    let u = unit_uniform(rng);
    lo + (hi - lo) * u
}

/// Two independent standard normals by the Box-Muller transform from two uniforms (two words):
/// r = √(-2 ln(1 - U₁)), φ = 2π U₂, (r cos φ, r sin φ).
#[inline]
pub fn standard_normal_pair<R: Rng + ?Sized>(rng: &mut R) -> (f64, f64) {
    let r = (-2.0 * (1.0 - unit_uniform(rng)).ln()).sqrt();
    let phase = std::f64::consts::TAU * unit_uniform(rng);
    (r * phase.cos(), r * phase.sin())
}

/// One standard normal: the cosine branch of [`standard_normal_pair`] (the same two words and
/// the same bits as its first value).
#[inline]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1 = 1.0 - unit_uniform(rng); // (0, 1]
    let u2 = unit_uniform(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_single_normal_is_the_pairs_first_value_bit_for_bit() {
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..10_000 {
            let z = standard_normal(&mut a);
            let (z0, _) = standard_normal_pair(&mut b);
            assert_eq!(z.to_bits(), z0.to_bits());
        }
        // Both consumed the same words.
        assert_eq!(a.next_u64(), b.next_u64());
    }

    #[test]
    fn uniforms_cover_the_unit_interval_and_ranges() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut lo, mut hi, mut sum) = (1.0f64, 0.0f64, 0.0);
        let n = 100_000;
        for _ in 0..n {
            let u = unit_uniform(&mut rng);
            assert!((0.0..1.0).contains(&u));
            lo = lo.min(u);
            hi = hi.max(u);
            sum += u;
        }
        assert!(lo < 1e-4 && hi > 1.0 - 1e-4, "{lo} {hi}");
        // Mean 1/2 within 5 standard errors (1/√(12 n)).
        assert!((sum / n as f64 - 0.5).abs() < 5.0 / (12.0 * n as f64).sqrt());
        for _ in 0..1000 {
            let x = uniform_in(&mut rng, [2.0, 6.0]);
            assert!((2.0..=6.0).contains(&x));
        }
        assert_eq!(uniform_in(&mut rng, [4.0, 4.0]), 4.0);
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n / 2 {
            let (a, b) = standard_normal_pair(&mut rng);
            s1 += a + b;
            s2 += a * a + b * b;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // Standard errors: 1/√n for the mean, √(2/n) for the variance.
        assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "{mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt(), "{var}");
    }
}
