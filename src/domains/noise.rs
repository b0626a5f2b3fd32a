//! Standard normal draws for the continuous domains' Gaussian noise (the linear-Gaussian
//! dynamics of Appendix F.3.3 and F.4.2), by the Box–Muller transform.
//!
//! # Formula
//! With U₁ uniform on (0, 1] and U₂ uniform on [0, 1), R = √(−2 ln U₁) and Θ = 2π·U₂,
//! Z₁ = R cos Θ and Z₂ = R sin Θ are independent N(0, 1) (Box & Muller, 1958). Each pair
//! costs exactly two uniforms, so how much of a stream a step uses never depends on the values
//! drawn (no rejection loop, unlike Marsaglia's polar method).

use std::f64::consts::TAU;

use rand::RngExt;

/// Two independent N(0, 1) draws from two uniforms.
pub fn normal_pair<R: RngExt + ?Sized>(rng: &mut R) -> (f64, f64) {
    // random::<f64>() is uniform on [0, 1): 1 − U is on (0, 1], so ln never sees 0.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    box_muller(u1, u2)
}

/// (R cos Θ, R sin Θ) with R = √(−2 ln `u1`), Θ = 2π·`u2`: the transform itself, for `u1` in
/// (0, 1] and `u2` in [0, 1).
pub fn box_muller(u1: f64, u2: f64) -> (f64, f64) {
    let r = (-2.0 * u1.ln()).sqrt();
    let (sin, cos) = (TAU * u2).sin_cos();
    (r * cos, r * sin)
}

/// One N(0, 1) draw (the second of the pair is discarded).
pub fn standard_normal<R: RngExt + ?Sized>(rng: &mut R) -> f64 {
    normal_pair(rng).0
}

/// Fills `out` with independent N(0, `std`²) draws, one pair per two entries (an odd last
/// entry takes the first of a fresh pair).
pub fn fill_normal<R: RngExt + ?Sized>(rng: &mut R, std: f64, out: &mut [f64]) {
    let mut pairs = out.chunks_exact_mut(2);
    for pair in &mut pairs {
        let (a, b) = normal_pair(rng);
        pair[0] = std * a;
        pair[1] = std * b;
    }
    if let [last] = pairs.into_remainder() {
        *last = std * normal_pair(rng).0;
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::env::EnvRng;

    const DRAWS: usize = 200_000;

    /// Sample moments of `DRAWS` pairs: (mean, variance, correlation within a pair, share
    /// within ±1σ, share beyond ±2σ).
    fn moments(seed: u64) -> (f64, f64, f64, f64, f64) {
        let mut rng = EnvRng::seed_from_u64(seed);
        let (mut sum, mut sq, mut cross, mut in1, mut out2) = (0.0, 0.0, 0.0, 0usize, 0usize);
        for _ in 0..DRAWS {
            let (a, b) = normal_pair(&mut rng);
            sum += a + b;
            sq += a * a + b * b;
            cross += a * b;
            in1 += usize::from(a.abs() < 1.0) + usize::from(b.abs() < 1.0);
            out2 += usize::from(a.abs() > 2.0) + usize::from(b.abs() > 2.0);
        }
        let n = 2.0 * DRAWS as f64;
        let mean = sum / n;
        (
            mean,
            sq / n - mean * mean,
            cross / DRAWS as f64,
            in1 as f64 / n,
            out2 as f64 / n,
        )
    }

    #[test]
    fn normal_pairs_have_standard_normal_moments() {
        let (mean, var, corr, in1, out2) = moments(7);
        let n = 2.0 * DRAWS as f64;
        // Standard errors under N(0, 1): mean 1/√n, variance √(2/n) (the 4th moment is 3),
        // E[Z₁Z₂] 1/√DRAWS, a share p √(p(1−p)/n). Tolerance: 4 SE.
        assert!(mean.abs() < 4.0 / n.sqrt(), "mean {mean}");
        assert!((var - 1.0).abs() < 4.0 * (2.0 / n).sqrt(), "variance {var}");
        assert!(
            corr.abs() < 4.0 / (DRAWS as f64).sqrt(),
            "correlation {corr}"
        );
        // P(|Z| < 1) = 0.682689, P(|Z| > 2) = 0.045500 (standard normal tables).
        for (share, p) in [(in1, 0.682_689), (out2, 0.045_500)] {
            assert!(
                (share - p).abs() < 4.0 * (p * (1.0 - p) / n).sqrt(),
                "{share} vs {p}"
            );
        }
    }

    #[test]
    fn fill_scales_and_is_deterministic() {
        let mut a = [0.0; 5];
        let mut b = [0.0; 5];
        fill_normal(&mut EnvRng::seed_from_u64(3), 2.0, &mut a);
        fill_normal(&mut EnvRng::seed_from_u64(3), 2.0, &mut b);
        assert_eq!(a, b);
        // The first two entries are 2·(Z₁, Z₂) of the first pair of the same stream.
        let (z1, z2) = normal_pair(&mut EnvRng::seed_from_u64(3));
        assert_eq!([a[0], a[1]], [2.0 * z1, 2.0 * z2]);
        let mut zeros = [1.0; 3];
        fill_normal(&mut EnvRng::seed_from_u64(3), 0.0, &mut zeros);
        assert_eq!(zeros, [0.0; 3]);
    }

    #[test]
    fn transform_by_hand() {
        // u1 = e^(−1/2): R = √(−2·(−1/2)) = 1. u2 = 0 → Θ = 0 → (1, 0); u2 = 1/4 → Θ = π/2
        // → (0, 1); u2 = 1/2 → (−1, 0). u1 = 1 → R = 0 → (0, 0).
        let u1 = (-0.5f64).exp();
        let close =
            |(a, b): (f64, f64), (x, y): (f64, f64)| (a - x).abs() < 1e-15 && (b - y).abs() < 1e-15;
        assert!(close(box_muller(u1, 0.0), (1.0, 0.0)));
        assert!(close(box_muller(u1, 0.25), (0.0, 1.0)));
        assert!(close(box_muller(u1, 0.5), (-1.0, 0.0)));
        assert_eq!(box_muller(1.0, 0.3), (0.0, 0.0));
        // The smallest u1 the sampler can pass, 2⁻⁵³, gives R = √(106 ln 2) ≈ 8.57: finite.
        let (z, _) = box_muller(f64::EPSILON / 2.0, 0.0);
        assert!((z - (106.0 * std::f64::consts::LN_2).sqrt()).abs() < 1e-12);
    }
}
