//! The bootstrap engine: b resamples of the m episodes with replacement (Algorithm 6, lines
//! 1–3), evaluated in parallel.
//!
//! Resample k draws its m episode indices from its own random stream ([`ResampleStream`]),
//! so each resample, and so the sorted distribution, is the same on any number of threads.

use rayon::prelude::*;

use super::matrix::{self, StepMatrix};
use super::sample::Statistic;
use super::stream::{ResampleStream, split_product};
use crate::error::Result;
use crate::progress::Progress;

/// Words drawn from the stream at a time.
const WORDS: usize = 256;

/// Fills `out` with `m` indices uniform on 0..m.
///
/// # Formula
/// Lemire's (2019) multiply-shift with rejection on 32-bit words: for a uniform u, p = u·m,
/// j = ⌊p / 2³²⌋, redrawing while p mod 2³² < (2³² − m) mod m — exactly uniform, one 32-bit
/// word per index almost always. The words are taken from the stream a block at a time and
/// mapped together (a rejected word is skipped, so the next word is its redraw): the same
/// indices as drawing them one by one.
pub fn draw(rng: &mut ResampleStream, m: u32, out: &mut Vec<u32>) {
    draw_indices(rng, m, m as usize, out);
}

/// Fills `out` with `count` indices uniform on 0..m, as [`draw`].
fn draw_indices(rng: &mut ResampleStream, m: u32, count: usize, out: &mut Vec<u32>) {
    out.clear();
    draw_blocks(rng, m, count, |block| out.extend_from_slice(block));
}

/// Draws `count` indices uniform on 0..m, as [`draw`], and hands them to `take` in order,
/// up to [`WORDS`] at a time: a resample's estimate can be summed while its draws are in
/// L1, without writing them out.
fn draw_blocks(words: &mut ResampleStream, m: u32, count: usize, mut take: impl FnMut(&[u32])) {
    let threshold = m.wrapping_neg() % m.max(1);
    // Each word's index and remainder (`split_product`).
    let mut index = [0u32; WORDS];
    let mut rest = [0u32; WORDS];
    let mut left = count;
    while left > 0 {
        let want = left.min(WORDS);
        // The smallest remainder: below the threshold, some word is rejected.
        let low = if want == WORDS && words.at_step() {
            words.products(m, &mut index, &mut rest)
        } else {
            let mut block = [0u32; WORDS];
            words.fill(&mut block[..want]);
            let mut low = u32::MAX;
            for ((j, r), &u) in index.iter_mut().zip(&mut rest).zip(&block[..want]) {
                (*j, *r) = split_product(u, m);
                low = low.min(*r);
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
    /// in place: a row (4m bytes) stays in L2 while its resample is drawn. They are exact: a
    /// multiplicity of 2²⁴ would take 16 M draws of one episode.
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
            draw_blocks(
                &mut ResampleStream::new(seed, k as u64),
                self.m,
                n,
                |block| {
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
                },
            );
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
            draw_indices(&mut ResampleStream::new(9, 2), m, count, &mut block);
            assert_eq!(block, want, "m = {m}");
        }
    }

    #[test]
    fn summed_draws_equal_the_estimate_on_the_drawn_list() {
        // Means and ratios are summed block by block in `replicates`; the estimate on the
        // resample's list of indices must be the same bits.
        let x: Vec<f64> = (0..1001).map(|i| f64::from(i).sin()).collect();
        let g: Vec<f64> = (0..1001).map(|i| f64::from(i).cos()).collect();
        let mean = Statistic::Mean(x.clone());
        let ratio = Statistic::Ratio {
            w: x.iter().map(|v| v.abs()).collect(),
            g,
        };
        let got = replicates(&[&mean, &ratio], 1001, 4, 6, None).unwrap();
        for (k, (&m, &r)) in got[0].iter().zip(&got[1]).enumerate() {
            let draws = resample(4, k as u64, 1001);
            assert_eq!(m, mean.evaluate(&draws));
            assert_eq!(r, ratio.evaluate(&draws));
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
