//! The bootstrap engine: b resamples of the m episodes with replacement (Algorithm 6, lines
//! 1–3), evaluated in parallel.
//!
//! Resample k draws its m episode indices from its own ChaCha8 stream, seeded with the seed
//! and `set_stream(k)`, so each resample, and the sorted distribution, is the same on any
//! number of threads.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::sample::Statistic;

/// The random stream of resample `k`.
pub fn resample_rng(seed: u64, k: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k);
    rng
}

/// Fills `out` with `m` indices uniform on 0..m.
///
/// # Formula
/// Lemire's (2019) multiply-shift with rejection on 32-bit words: for a uniform u, p = u·m,
/// j = ⌊p / 2³²⌋, redrawing while p mod 2³² < (2³² − m) mod m — exactly uniform, one 32-bit
/// word per index almost always.
pub fn draw(rng: &mut ChaCha8Rng, m: u32, out: &mut Vec<u32>) {
    out.clear();
    let threshold = m.wrapping_neg() % m.max(1);
    out.extend((0..m).map(|_| {
        loop {
            let p = u64::from(rng.next_u32()) * u64::from(m);
            if p as u32 >= threshold {
                break (p >> 32) as u32;
            }
        }
    }));
}

/// The indices of resample `k` of `m` episodes.
pub fn resample(seed: u64, k: u64, m: u32) -> Vec<u32> {
    let mut out = Vec::with_capacity(m as usize);
    draw(&mut resample_rng(seed, k), m, &mut out);
    out
}

/// Every statistic's estimate on resamples 0..b of `m` episodes: `out[s][k]` for statistic
/// s and resample k, `None` where the resample's estimate is undefined.
pub fn replicates(stats: &[&Statistic], m: u32, seed: u64, b: usize) -> Vec<Vec<Option<f64>>> {
    let per_resample: Vec<Vec<Option<f64>>> = (0..b as u64)
        .into_par_iter()
        .map_init(
            || Vec::with_capacity(m as usize),
            |draws, k| {
                draw(&mut resample_rng(seed, k), m, draws);
                stats.iter().map(|s| s.evaluate(draws)).collect()
            },
        )
        .collect();
    (0..stats.len())
        .map(|s| per_resample.iter().map(|r| r[s]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_in_range_and_reproducible() {
        let a = resample(7, 3, 10);
        assert_eq!(a.len(), 10);
        assert!(a.iter().all(|&j| j < 10));
        assert_eq!(a, resample(7, 3, 10));
        assert_ne!(a, resample(7, 4, 10));
        assert_ne!(a, resample(8, 3, 10));
    }

    #[test]
    fn draws_are_uniform() {
        // 100 000 draws over 4 indices: each count is Binomial(10⁵, 1/4), sd ≈ 137; 5 sd.
        let mut counts = [0u32; 4];
        for k in 0..1000 {
            for j in resample(1, k, 4).into_iter().chain(resample(2, k, 96)) {
                if j < 4 {
                    counts[j as usize] += 1;
                }
            }
        }
        let total: u32 = counts.iter().sum();
        for c in counts {
            let p = f64::from(c) / f64::from(total);
            assert!(
                (p - 0.25).abs() < 5.0 * (0.25f64 * 0.75 / f64::from(total)).sqrt(),
                "{counts:?}"
            );
        }
    }
}
