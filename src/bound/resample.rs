//! The bootstrap engine: b resamples of the m episodes with replacement (Algorithm 6, lines
//! 1–3), evaluated in parallel.
//!
//! Resample k draws its m episode indices from its own random stream ([`ResampleStream`]),
//! so each resample, and so the sorted distribution, is the same on any number of threads.
//! Above 4,096 episodes (a leaf) a resample is drawn leaf by leaf ([`draw`]): how many draws fall
//! in each leaf of episodes first, then where in it, so that the counts and the gathers of
//! the per-episode statistics stay in L1.

use rand_distr::{Binomial, Distribution};
use rayon::prelude::*;

use super::matrix::{self, StepMatrix};
use super::sample::Statistic;
use super::stream::{ResampleStream, split_product};
use crate::error::Result;
use crate::progress::Progress;

/// Words drawn from the stream at a time.
const WORDS: usize = 256;

/// Episodes in a leaf of [`draw`]'s split: a leaf's multiplicities (f32, 16 KB) or PDIS's
/// terms (f64, 32 KB) stay in L1 while its draws land on them.
const LEAF: u32 = 4096;

/// Fills `out` with the indices of a resample of `m` episodes: `m` draws uniform on 0..m
/// with replacement, grouped by leaf.
///
/// # Formula
/// The episodes are cut into leaves of 4,096 (the last one shorter). The number of draws
/// that fall in each leaf is multinomial, drawn leaf by leaf from the binomial of the draws
/// left: n_i ~ Binomial(m − Σ_{h<i} n_h, |leaf i| / (m − start of leaf i)) (Kachitvichyanukul
/// & Schmeiser's BTPE, `rand_distr`), and the last leaf takes the rest. Leaf i's n_i draws
/// are then uniform on it: Lemire's (2019) multiply-shift with rejection on 32-bit words,
/// for a uniform u and a leaf of s episodes p = u·s, j = ⌊p / 2³²⌋, redrawn while
/// p mod 2³² < (2³² − s) mod s. So the resample is a multiset of m independent uniform
/// draws, exactly, in the order of the leaves; its draws into one leaf land in L1 rather
/// than anywhere in m. With m ≤ 4,096 there is one leaf and no binomial draw; after a
/// binomial draw the rest of its stream step's words are dropped. BTPE's acceptance test
/// calls the platform's `ln`, so on another platform a leaf's count could differ where a
/// test falls within rounding of its bound; the thread count never matters. The words
/// are taken from the stream a block at a time and mapped together (a rejected word is
/// skipped, so the next word is its redraw): the same indices as drawing them one by one.
pub fn draw(rng: &mut ResampleStream, m: u32, out: &mut Vec<u32>) {
    out.clear();
    draw_leaves(rng, m, |block| out.extend_from_slice(block));
}

/// Draws a resample of `m` episodes, as [`draw`], and hands its indices to `take` in order,
/// up to [`WORDS`] at a time: a resample's estimate can be summed while its draws are in
/// L1, without writing them out.
fn draw_leaves(words: &mut ResampleStream, m: u32, mut take: impl FnMut(&[u32])) {
    let mut left = u64::from(m);
    let mut start = 0;
    while start < m {
        let rest = m - start;
        let size = LEAF.min(rest);
        let n = if size == rest {
            left
        } else {
            let p = f64::from(size) / f64::from(rest);
            let n = Binomial::new(left, p)
                .expect("a leaf's share is in (0, 1)")
                .sample(words);
            // The indices that follow start on a fresh step.
            words.skip_to_step();
            n
        };
        draw_blocks(words, start, size, n as usize, &mut take);
        left -= n;
        start += size;
    }
}

/// Draws `count` indices uniform on `start..start + m` and hands them to `take` in order,
/// up to [`WORDS`] at a time.
fn draw_blocks(
    words: &mut ResampleStream,
    start: u32,
    m: u32,
    count: usize,
    mut take: impl FnMut(&[u32]),
) {
    let threshold = m.wrapping_neg() % m.max(1);
    // Each word's index and remainder (`split_product`).
    let mut index = [0u32; WORDS];
    let mut rest = [0u32; WORDS];
    let mut left = count;
    while left > 0 {
        let want = left.min(WORDS);
        // The smallest remainder: below the threshold, some word is rejected.
        let low = if want == WORDS && words.at_step() {
            words.products(start..start + m, &mut index, &mut rest)
        } else {
            let mut block = [0u32; WORDS];
            words.fill(&mut block[..want]);
            let mut low = u32::MAX;
            for ((j, r), &u) in index.iter_mut().zip(&mut rest).zip(&block[..want]) {
                let (q, p) = split_product(u, m);
                (*j, *r) = (start + q, p);
                low = low.min(p);
            }
            low
        };
        // A rejected word is dropped, and the next word is its redraw.
        let kept = if low >= threshold {
            want
        } else {
            let mut kept = 0;
            for i in 0..want {
                if rest[i] >= threshold {
                    index[kept] = index[i];
                    kept += 1;
                }
            }
            kept
        };
        take(&index[..kept]);
        left -= kept;
    }
}

/// The indices of resample `k` of `m` episodes.
pub fn resample(seed: u64, k: u64, m: u32) -> Vec<u32> {
    let mut out = Vec::with_capacity(m as usize);
    draw(&mut ResampleStream::new(seed, k), m, &mut out);
    out
}

/// Every statistic's estimate on resamples 0..b of `m` episodes: `out[s][k]` for statistic
/// s and resample k, `None` where the resample's estimate is undefined.
///
/// PDWIS and WDR are evaluated [`matrix::block`] resamples at a time in the matrix form of
/// [`super::matrix`]; the others resample by resample from the drawn indices. `progress`
/// advances as resamples finish.
///
/// # Errors
/// [`crate::Error::Interrupted`] when the run is interrupted ([`crate::progress::check`],
/// polled between resamples).
pub fn replicates(
    stats: &[&Statistic],
    m: u32,
    seed: u64,
    b: usize,
    progress: Option<&Progress>,
) -> Result<Vec<Vec<Option<f64>>>> {
    let matrices: Vec<Option<StepMatrix>> = stats.iter().map(|s| s.step_matrix()).collect();
    let any_matrix = matrices.iter().any(Option::is_some);
    let block = if any_matrix {
        matrix::block(m as usize)
    } else {
        1
    };
    // Each thread takes a contiguous run of blocks with buffers of its own, allocated once:
    // a fresh 64 MB block of multiplicities per block would cost more in page faults than
    // the counting itself. Every block is computed alone, so the results do not depend on
    // the split.
    let blocks = b.div_ceil(block);
    let groups = rayon::current_num_threads().clamp(1, blocks.max(1));
    let per_group: Vec<Vec<Vec<Vec<Option<f64>>>>> = (0..groups)
        .into_par_iter()
        .map(|g| {
            let mut buffers = Buffers::new(m, any_matrix.then_some(block));
            (g * blocks / groups..(g + 1) * blocks / groups)
                .map(|blk| {
                    crate::progress::check()?;
                    let resamples = blk * block..b.min((blk + 1) * block);
                    let size = resamples.len();
                    let done = buffers.evaluate(stats, &matrices, seed, resamples);
                    if let Some(p) = progress {
                        p.advance(size);
                    }
                    Ok(done)
                })
                .collect::<Result<Vec<_>>>()
        })
        .collect::<Result<_>>()?;
    let per_block: Vec<_> = per_group.into_iter().flatten().collect();
    Ok((0..stats.len())
        .map(|s| {
            per_block
                .iter()
                .flat_map(|blk| blk[s].iter().copied())
                .collect()
        })
        .collect())
}

/// One thread's work space for [`replicates`]: the drawn indices, and for the matrix form
/// the multiplicities of a block of resamples.
struct Buffers {
    m: u32,
    draws: Vec<u32>,
    /// The block's multiplicities as f32, row-major (empty without a matrix form), counted
    /// in place: a resample's draws come leaf by leaf, so its increments land in one 16 KB
    /// part of the row at a time. They are exact: a multiplicity of 2²⁴ would take 16 M
    /// draws of one episode.
    counts: Vec<f32>,
}

impl Buffers {
    fn new(m: u32, block: Option<usize>) -> Self {
        let n = m as usize;
        Buffers {
            m,
            draws: Vec::with_capacity(n),
            counts: block.map_or_else(Vec::new, |rows| vec![0.0; rows * n]),
        }
    }

    /// Every statistic's estimates on `resamples`.
    fn evaluate(
        &mut self,
        stats: &[&Statistic],
        matrices: &[Option<StepMatrix>],
        seed: u64,
        resamples: std::ops::Range<usize>,
    ) -> Vec<Vec<Option<f64>>> {
        let n = self.m as usize;
        let rows = resamples.len();
        let mut direct: Vec<Vec<Option<f64>>> = vec![Vec::new(); stats.len()];
        // Means and ratios are summed as the draws come; the list of draws is kept only
        // for a statistic that needs it whole.
        let keep = stats
            .iter()
            .zip(matrices)
            .any(|(s, matrix)| matrix.is_none() && s.sums().is_none());
        let counting = !self.counts.is_empty();
        for (r, k) in resamples.enumerate() {
            let mut sums: Vec<_> = stats
                .iter()
                .zip(matrices)
                .map(|(s, matrix)| matrix.is_none().then(|| s.sums()).flatten())
                .collect();
            let draws = &mut self.draws;
            draws.clear();
            let row: &mut [f32] = if counting {
                let row = &mut self.counts[r * n..(r + 1) * n];
                row.fill(0.0);
                row
            } else {
                &mut []
            };
            draw_leaves(&mut ResampleStream::new(seed, k as u64), self.m, |block| {
                if counting {
                    for &j in block {
                        row[j as usize] += 1.0;
                    }
                }
                for s in sums.iter_mut().flatten() {
                    s.add(block);
                }
                if keep {
                    draws.extend_from_slice(block);
                }
            });
            for (((s, matrix), sum), out) in stats.iter().zip(matrices).zip(&sums).zip(&mut direct)
            {
                match (matrix, sum) {
                    (Some(_), _) => {}
                    (None, Some(sum)) => out.push(sum.finish()),
                    (None, None) => out.push(s.replicate(&self.draws, k as u64)),
                }
            }
        }
        matrices
            .iter()
            .zip(direct)
            .map(|(matrix, direct)| match matrix {
                Some(matrix) => matrix.evaluate(&self.counts[..rows * n]),
                None => direct,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bound::sample::PerDecisionTerms;

    #[test]
    fn draws_are_in_range_and_reproducible() {
        let a = resample(7, 3, 10);
        assert_eq!(a.len(), 10);
        assert!(a.iter().all(|&j| j < 10));
        assert_eq!(a, resample(7, 3, 10));
        assert_ne!(a, resample(7, 4, 10));
        assert_ne!(a, resample(8, 3, 10));
    }

    /// `count` indices one word at a time, as Lemire's method is written.
    fn draw_one_by_one(words: &mut ResampleStream, m: u32, count: usize) -> Vec<u32> {
        let threshold = m.wrapping_neg() % m.max(1);
        let mut next = || {
            let mut w = [0];
            words.fill(&mut w);
            w[0]
        };
        (0..count)
            .map(|_| {
                loop {
                    let p = u64::from(next()) * u64::from(m);
                    if p as u32 >= threshold {
                        break (p >> 32) as u32;
                    }
                }
            })
            .collect()
    }

    #[test]
    fn block_draws_equal_one_by_one_draws() {
        // m = 3·2³⁰ rejects a word with probability 1/4, so blocks often hold rejections.
        for (m, count) in [
            (1, 1),
            (7, 7),
            (256, 256),
            (257, 257),
            (1000, 1000),
            (3 << 30, 3001),
        ] {
            let want = draw_one_by_one(&mut ResampleStream::new(9, 2), m, count);
            let mut block = Vec::new();
            draw_blocks(&mut ResampleStream::new(9, 2), 0, m, count, |b| {
                block.extend_from_slice(b)
            });
            assert_eq!(block, want, "m = {m}");
            // Within one leaf a resample is those draws: no binomial split.
            if m <= LEAF {
                assert_eq!(resample(9, 2, m), want, "m = {m}");
            }
        }
        let m = LEAF;
        assert_eq!(
            resample(9, 2, m),
            draw_one_by_one(&mut ResampleStream::new(9, 2), m, m as usize)
        );
    }

    #[test]
    fn leaves_hold_multinomial_shares_of_the_draws() {
        // Three full leaves and one of 100 episodes: over K resamples each leaf's count
        // should have Binomial(m, size/m)'s mean (to 5 standard errors) and variance (to
        // 5 standard errors of a variance, √(2/K) relative).
        let m = 3 * LEAF + 100;
        let sizes = [LEAF, LEAF, LEAF, 100];
        let trials = 400;
        let (mut sum, mut squares) = ([0.0f64; 4], [0.0f64; 4]);
        for k in 0..trials {
            let draws = resample(5, k, m);
            assert_eq!(draws.len(), m as usize);
            assert!(draws.iter().all(|&j| j < m));
            assert!(
                draws.windows(2).all(|w| w[0] / LEAF <= w[1] / LEAF),
                "by leaf"
            );
            let mut count = [0.0f64; 4];
            for &j in &draws {
                count[(j / LEAF) as usize] += 1.0;
            }
            for i in 0..4 {
                sum[i] += count[i];
                squares[i] += count[i] * count[i];
            }
        }
        let k = trials as f64;
        for (i, &size) in sizes.iter().enumerate() {
            let p = f64::from(size) / f64::from(m);
            let (mean, var) = (f64::from(m) * p, f64::from(m) * p * (1.0 - p));
            let got_mean = sum[i] / k;
            let got_var = (squares[i] - k * got_mean * got_mean) / (k - 1.0);
            assert!(
                (got_mean - mean).abs() < 5.0 * (var / k).sqrt(),
                "leaf {i}: mean {got_mean} against {mean}"
            );
            assert!(
                (got_var / var - 1.0).abs() < 5.0 * (2.0 / k).sqrt(),
                "leaf {i}: variance {got_var} against {var}"
            );
        }
    }

    #[test]
    fn summed_draws_equal_the_estimate_on_the_drawn_list() {
        // Means and ratios are summed block by block in `replicates`; the estimate on the
        // resample's list of indices must be the same bits.
        // The matrix form's multiplicities, counted as the draws come, must be those of
        // the list. 1001 episodes are one leaf; 2·LEAF + 77 are three.
        for m in [1001, 2 * LEAF + 77] {
            let x: Vec<f64> = (0..m).map(|i| f64::from(i).sin()).collect();
            let g: Vec<f64> = (0..m).map(|i| f64::from(i).cos()).collect();
            let mean = Statistic::Mean(x.clone());
            let ratio = Statistic::Ratio {
                w: x.iter().map(|v| v.abs()).collect(),
                g,
            };
            let steps = Statistic::PerDecision(PerDecisionTerms {
                offsets: (0..=m as usize).map(|i| 2 * i).collect(),
                rho: x.iter().flat_map(|v| [1.0 + v.abs(), 0.5]).collect(),
                x: x.iter().flat_map(|&v| [v, -v]).collect(),
                ..PerDecisionTerms::default()
            });
            let matrix = steps.step_matrix().unwrap();
            let got = replicates(&[&mean, &ratio, &steps], m, 4, 6, None).unwrap();
            let n = m as usize;
            let mut counts = vec![0.0; 6 * n];
            for k in 0..6 {
                let draws = resample(4, k as u64, m);
                assert_eq!(got[0][k], mean.evaluate(&draws));
                assert_eq!(got[1][k], ratio.evaluate(&draws));
                for &j in &draws {
                    counts[k * n + j as usize] += 1.0;
                }
            }
            assert_eq!(got[2], matrix.evaluate(&counts), "m = {m}");
        }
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
