//! PDWIS and WDR on many resamples at once, as one matrix product (the engine's matrix form).
//!
//! # Formula
//! A resample is a vector of multiplicities c (c_i: how often episode i was drawn,
//! Σ_i c_i = m). With the absorbing convention of
//! [`PerDecisionWeighted`](crate::estimators::accumulate::PerDecisionWeighted) — episode i,
//! of length T_i, keeps ρ̃_t^i = ρ_{min(t, T_i − 1)}^i in the normaliser of every later step and
//! adds x_t^i = 0 there — the per-step sums of a resample are
//!
//!   D_t = Σ_i c_i ρ̃_t^i,   N_t = Σ_i c_i ρ_t^i x_t^i,
//!
//! and its estimate is Σ_t N_t / D_t (terms with D_t = 0 are 0; undefined when D_0 = 0), plus
//! (1/m) Σ_i c_i v̂(S_0^i) for WDR. For R resamples at once, with C the R × m matrix of their
//! multiplicities and the m × (2T + 1) matrix P = [ρ̃ | ρ·x | v̂(S_0)], all the sums are the
//! product C·P — a dense matrix multiplication (faer's), far faster than adding the m·T
//! per-step terms of every resample one by one.
//!
//! Every column t of ρ̃ and ρ·x is divided by s_t = max_i ρ̃_t^i, which leaves each N_t / D_t
//! unchanged and keeps the products in range.
//!
//! # Precision
//! The product runs in single precision where that is safe: when no column's positive
//! weights span more than 10³⁰ (so the scaled weights stay far above f32's smallest normal,
//! 1.2·10⁻³⁸) and no term x_t^i or v̂(S_0^i) exceeds 10²⁵ in size (so no entry of P does).
//! C is exact in f32 (small integers).
//! Each block of [`CHUNK`] episodes is multiplied in f32 and the blocks' sums are added in
//! f64, so a sum over k ≤ CHUNK episodes is within (k + 1)·2⁻²⁴·Σ_i c_i |P_it| of its exact
//! value (P's rounding, then f32 accumulation), and a resample's estimate within
//! (k + 2)·2⁻²⁴·(2 Σ_t max_i |x_t^i| + max_i |v̂(S_0^i)|) of the double-precision one. That
//! worst case is under 10⁻³ of max|x| a step; on the bench's WDR statistics the error is
//! about 2·10⁻⁷ on estimates near 0.5, far below a bootstrap's Monte Carlo error, for twice
//! f64's arithmetic rate.
//! Wider spans multiply in f64; where a column's weights span more than 10³⁰⁰ (so the
//! smallest would vanish next to s_t even there) the matrix form is not used and the
//! resamples are evaluated step by step, in log space. Each block of resamples is multiplied
//! on one thread, so the results do not depend on the thread count.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use super::sample::PerDecisionTerms;

/// Resamples multiplied together for `m` episodes: as many as keep their multiplicities
/// within 16 M entries (64 MB of f32), from 8 to 256. It depends on m alone, not on the threads.
pub fn block(m: usize) -> usize {
    ((1usize << 24) / m.max(1)).clamp(8, 256)
}

/// The most entries of P the matrix form builds (2 GiB of f64); a larger log resamples step
/// by step.
const MAX_ENTRIES: usize = 1 << 28;

/// ln 10³⁰⁰: the widest span of positive weights in one column the scaling keeps exact.
const MAX_LOG_SPAN: f64 = 690.8;

/// ln 10³⁰: the widest span of positive weights in one column of a single-precision P.
const MAX_LOG_SPAN_SINGLE: f64 = 69.08;

/// The largest |entry| of a single-precision P: sums of m ≤ 10¹⁰ of them stay finite.
const MAX_SINGLE: f64 = 1e25;

/// Episodes whose products are summed in f32 before their sums are added in f64.
pub const CHUNK: usize = 4096;

/// Rows `k` of the row-major matrix `p` of `width` columns.
fn chunk_rows<'a, T>(p: &'a [T], k: &std::ops::Range<usize>, width: usize) -> MatRef<'a, T> {
    MatRef::from_row_major_slice(&p[k.start * width..k.end * width], k.len(), width)
}

/// The `episodes` rows of `width` entries that `fill` writes (into zeros, in f64), each
/// stored by `store`: P is built in the precision its product runs in, without an f64 copy.
fn rows<T>(
    episodes: usize,
    width: usize,
    fill: impl Fn(&mut [f64], usize),
    store: impl Fn(f64) -> T,
) -> Vec<T> {
    let mut row = vec![0.0; width];
    let mut p = Vec::with_capacity(episodes * width);
    for i in 0..episodes {
        row.fill(0.0);
        fill(&mut row, i);
        p.extend(row.iter().map(|&v| store(v)));
    }
    p
}

/// The entries of P, in the precision the product runs in.
#[derive(Debug, Clone, PartialEq)]
enum Entries {
    Single(Vec<f32>),
    Double(Vec<f64>),
}

/// P = [ρ̃ | ρ·x | v̂(S_0)] of one estimator, row-major, one row per episode.
#[derive(Debug, Clone, PartialEq)]
pub struct StepMatrix {
    episodes: usize,
    steps: usize,
    p: Entries,
}

impl StepMatrix {
    /// Columns of P.
    fn width(&self) -> usize {
        2 * self.steps + 1
    }

    /// Whether the product runs in single precision (see the module's doc).
    pub fn is_single(&self) -> bool {
        matches!(self.p, Entries::Single(_))
    }

    /// P for `terms`, or `None` when it would be too large.
    pub fn new(terms: &PerDecisionTerms) -> Option<StepMatrix> {
        let episodes = terms.offsets.len() - 1;
        let steps = terms.offsets.windows(2).map(|w| w[1] - w[0]).max()?;
        let width = 2 * steps + 1;
        if episodes.checked_mul(width)? > MAX_ENTRIES {
            return None;
        }
        // ρ̃_t^i / s_t, from ρ when every weight is in range, else from ln ρ.
        let frozen = |w: &[usize], t: usize| w[0] + t.min(w[1] - w[0] - 1);
        let ends: Vec<&[usize]> = terms.offsets.windows(2).filter(|w| w[1] > w[0]).collect();
        // Each column's largest and smallest positive weight, in log space or not.
        let (value, log_space): (&[f64], bool) = match &terms.log_rho {
            Some(l) => (l, true),
            None => (&terms.rho, false),
        };
        let positive = |v: f64| if log_space { v.is_finite() } else { v > 0.0 };
        let mut max = vec![f64::NEG_INFINITY; steps];
        let mut min = vec![f64::INFINITY; steps];
        for w in &ends {
            for t in 0..steps {
                let v = value[frozen(w, t)];
                if positive(v) {
                    max[t] = max[t].max(v);
                    min[t] = min[t].min(v);
                }
            }
        }
        let span = max
            .iter()
            .zip(&min)
            .map(|(&a, &b)| if log_space { a - b } else { (a / b).ln() })
            .fold(0.0, f64::max);
        if span > MAX_LOG_SPAN {
            return None;
        }
        let scaled = |j: usize, t: usize| {
            if !max[t].is_finite() {
                0.0
            } else if log_space {
                (value[j] - max[t]).exp()
            } else {
                value[j] / max[t]
            }
        };
        // |ρ̃/s_t| ≤ 1, so every entry is within max(|x|, |v̂(S_0)|) in size.
        let largest = terms
            .x
            .iter()
            .chain(terms.base.iter().flatten())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let fill = |row: &mut [f64], i: usize| {
            let w = &terms.offsets[i..i + 2];
            let len = w[1] - w[0];
            if len == 0 {
                return;
            }
            for t in 0..steps {
                let j = frozen(w, t);
                let weight = scaled(j, t);
                row[t] = weight;
                row[steps + t] = if t < len { weight * terms.x[j] } else { 0.0 };
            }
            row[2 * steps] = terms.base.as_ref().map_or(0.0, |base| base[i]);
        };
        let p = if span <= MAX_LOG_SPAN_SINGLE && largest <= MAX_SINGLE {
            Entries::Single(rows(episodes, width, fill, |v| v as f32))
        } else {
            Entries::Double(rows(episodes, width, fill, |v| v))
        };
        Some(StepMatrix { episodes, steps, p })
    }

    /// The sums C·P of the resamples whose multiplicities are the rows of `counts`
    /// (row-major, m columns), [`CHUNK`] episodes at a time, added up in f64.
    fn sums(&self, counts: &[f32]) -> Vec<f64> {
        let (m, width) = (self.episodes, self.width());
        let rows = counts.len() / m;
        let c = MatRef::from_row_major_slice(counts, rows, m);
        let mut sums = vec![0.0; rows * width];
        let chunks = (0..m).step_by(CHUNK).map(|k| k..m.min(k + CHUNK));
        match &self.p {
            Entries::Single(p) => {
                let mut part = vec![0.0f32; rows * width];
                for k in chunks {
                    matmul(
                        MatMut::from_row_major_slice_mut(&mut part, rows, width),
                        Accum::Replace,
                        c.subcols(k.start, k.len()),
                        chunk_rows(p, &k, width),
                        1.0,
                        Par::Seq,
                    );
                    for (s, &q) in sums.iter_mut().zip(&part) {
                        *s += f64::from(q);
                    }
                }
            }
            Entries::Double(p) => {
                let mut wide = Vec::with_capacity(rows * CHUNK.min(m));
                for k in chunks {
                    wide.clear();
                    for row in counts.chunks_exact(m) {
                        wide.extend(row[k.clone()].iter().map(|&n| f64::from(n)));
                    }
                    matmul(
                        MatMut::from_row_major_slice_mut(&mut sums, rows, width),
                        Accum::Add,
                        MatRef::from_row_major_slice(&wide, rows, k.len()),
                        chunk_rows(p, &k, width),
                        1.0,
                        Par::Seq,
                    );
                }
            }
        }
        sums
    }

    /// The estimates of the resamples whose multiplicities are the rows of `counts`
    /// (row-major, `m` columns).
    pub fn evaluate(&self, counts: &[f32]) -> Vec<Option<f64>> {
        let m = self.episodes;
        self.sums(counts)
            .chunks_exact(self.width())
            .map(|s| {
                let (den, rest) = s.split_at(self.steps);
                let (num, base) = rest.split_at(self.steps);
                (den[0] > 0.0).then(|| {
                    let total: f64 = num
                        .iter()
                        .zip(den)
                        .map(|(&n, &d)| if d > 0.0 { n / d } else { 0.0 })
                        .sum();
                    total + base[0] / m as f64
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::bound::resample::resample;
    use crate::bound::sample::Statistic;

    /// Episodes of the given lengths with weights from `rho`, terms from `x`.
    fn terms(lengths: &[usize], rho: &[f64], x: &[f64], wdr: bool, logs: bool) -> PerDecisionTerms {
        let mut t = PerDecisionTerms {
            offsets: vec![0],
            base: wdr.then(Vec::new),
            ..PerDecisionTerms::default()
        };
        let mut j = 0;
        for (i, &len) in lengths.iter().enumerate() {
            // Running products of the per-step ratios, as the weights are.
            let mut w = 1.0;
            for _ in 0..len {
                w *= rho[j % rho.len()];
                t.rho.push(w);
                t.x.push(x[j % x.len()]);
                j += 1;
            }
            t.offsets.push(j);
            if let Some(b) = &mut t.base {
                b.push(i as f64 - 1.5);
            }
        }
        if logs {
            t.log_rho = Some(t.rho.iter().map(|r| r.ln()).collect());
        }
        t
    }

    /// A resample's estimate by the matrix form, and step by step.
    type Pair = (Option<f64>, Option<f64>);

    /// Each resample's estimates, and how far apart the two may be.
    fn both(t: &PerDecisionTerms, resamples: u64) -> (Vec<Pair>, f64) {
        let m = t.offsets.len() - 1;
        let direct = Statistic::PerDecision(t.clone());
        let matrix = direct.step_matrix().unwrap();
        let draws: Vec<Vec<u32>> = (0..resamples).map(|k| resample(3, k, m as u32)).collect();
        let mut counts = vec![0.0; draws.len() * m];
        for (r, d) in draws.iter().enumerate() {
            for &j in d {
                counts[r * m + j as usize] += 1.0;
            }
        }
        let fast = matrix.evaluate(&counts);
        let pairs = draws
            .iter()
            .zip(fast)
            .map(|(d, f)| (f, direct.evaluate(d)))
            .collect();
        (pairs, tolerance(t, &matrix))
    }

    /// The module doc's bound on the single-precision product's error: each sum of k ≤ CHUNK
    /// products is within (k + 1)·2⁻²⁴ of Σ|terms| (P's rounding, then f32 accumulation), so
    /// a resample's estimate is within (k + 1)·2⁻²⁴·(2 Σ_t max|x_t| + max|v̂|). Zero in f64.
    fn tolerance(t: &PerDecisionTerms, matrix: &StepMatrix) -> f64 {
        if !matrix.is_single() {
            return 0.0;
        }
        let k = (t.offsets.len() - 1).min(CHUNK) as f64;
        let steps = t.offsets.windows(2).map(|w| w[1] - w[0]).max().unwrap() as f64;
        let largest = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let base = t.base.as_deref().map_or(0.0, largest);
        (k + 2.0) * 2f64.powi(-24) * (2.0 * steps * largest(&t.x) + base)
    }

    fn close(a: Option<f64>, b: Option<f64>, tolerance: f64) -> bool {
        match (a, b) {
            (Some(a), Some(b)) => (a - b).abs() <= tolerance + 1e-9 * (1.0 + b.abs()),
            (a, b) => a == b,
        }
    }

    #[test]
    fn by_hand() {
        // Two episodes, lengths 2 and 1, PDWIS: ρ = (2, 1) then (0.5); x = (1, 3) then (4).
        // Resample {0, 1}: D_0 = 2 + 0.5, N_0 = 2·1 + 0.5·4 = 4; D_1 = 1 + 0.5 (episode 1
        // frozen at 0.5), N_1 = 1·3 = 3. Estimate 4/2.5 + 3/1.5 = 3.6.
        let t = PerDecisionTerms {
            offsets: vec![0, 2, 3],
            rho: vec![2.0, 1.0, 0.5],
            log_rho: None,
            x: vec![1.0, 3.0, 4.0],
            base: None,
        };
        let m = StepMatrix::new(&t).unwrap();
        let got = m.evaluate(&[1.0, 1.0, 2.0, 0.0, 0.0, 2.0]);
        assert!((got[0].unwrap() - 3.6).abs() < 1e-12);
        // {0, 0}: 2·2/(2·2) + 2·3/(2·1) = 1 + 3 = 4. {1, 1}: 4 (step 1 has no weight).
        assert!((got[1].unwrap() - 4.0).abs() < 1e-12);
        assert!((got[2].unwrap() - 4.0).abs() < 1e-12);
        assert_eq!(got.len(), 3);
    }

    #[test]
    fn all_zero_weights_are_undefined() {
        let t = terms(&[2, 3], &[0.0], &[1.0], false, false);
        let (both, _) = both(&t, 4);
        assert!(both.iter().all(|&(f, d)| f.is_none() && d.is_none()));
    }

    proptest! {
        /// The matrix form equals the resample-by-resample estimate, for PDWIS and WDR, with
        /// weights in range or in log space.
        #[test]
        fn matrix_form_equals_direct_resampling(
            lengths in proptest::collection::vec(1usize..7, 1..20),
            rho in proptest::collection::vec(prop_oneof![Just(0.0), 0.1f64..3.0], 1..9),
            x in proptest::collection::vec(-5.0f64..5.0, 1..9),
            wdr in any::<bool>(),
            logs in any::<bool>(),
        ) {
            let t = terms(&lengths, &rho, &x, wdr, logs);
            let (pairs, tolerance) = both(&t, 20);
            for (fast, direct) in pairs {
                prop_assert!(close(fast, direct, tolerance), "{fast:?} vs {direct:?}");
            }
        }
    }

    #[test]
    fn extreme_weights_in_log_space() {
        // Weights of 10^±130 around 10^400 (beyond f64) agree in log space.
        let mut t = terms(&[3, 2, 4], &[1.0], &[1.0, -2.0], true, true);
        let set = |t: &mut PerDecisionTerms, spread: f64| {
            for (j, l) in t.log_rho.as_mut().unwrap().iter_mut().enumerate() {
                *l = 921.0 + if j % 2 == 0 { spread } else { -spread } + j as f64;
            }
        };
        set(&mut t, 300.0);
        let (pairs, tolerance) = both(&t, 10);
        assert_eq!(tolerance, 0.0, "spans of 10^260 multiply in f64");
        for (fast, direct) in pairs {
            assert!(close(fast, direct, 0.0), "{fast:?} vs {direct:?}");
        }
        // Spread over 10^±400 within a column, the smallest weights would vanish: no matrix
        // form (the engine then resamples step by step).
        set(&mut t, 921.0);
        assert!(StepMatrix::new(&t).is_none());
        assert!(Statistic::PerDecision(t).step_matrix().is_none());
    }

    #[test]
    fn chunked_products_in_both_precisions() {
        // More than two chunks of episodes, so the f32 sums of several chunks add up in f64.
        let lengths: Vec<usize> = (0..2 * CHUNK + 37).map(|i| 1 + i % 5).collect();
        let mut t = terms(
            &lengths,
            &[0.4, 1.7, 1.1, 0.0, 2.5],
            &[1.5, -3.0, 0.25],
            true,
            false,
        );
        let (pairs, tolerance) = both(&t, 6);
        assert!(tolerance > 0.0, "spans of 2.5⁵ multiply in f32");
        for (fast, direct) in pairs {
            assert!(close(fast, direct, tolerance), "{fast:?} vs {direct:?}");
        }
        // One weight 10⁴⁰ times the others: P is double, and agrees to f64's rounding.
        t.rho[0] *= 1e40;
        let (pairs, tolerance) = both(&t, 6);
        assert_eq!(tolerance, 0.0);
        for (fast, direct) in pairs {
            assert!(close(fast, direct, 0.0), "{fast:?} vs {direct:?}");
        }
    }

    #[test]
    fn terms_or_baselines_beyond_single_range_multiply_in_double() {
        let small = terms(&[3, 2], &[0.5, 2.0], &[1e24, -2.0], true, false);
        assert!(StepMatrix::new(&small).unwrap().is_single());
        // A term of 10²⁶, even under a small weight, and a baseline of 10²⁶.
        let mut big = small.clone();
        big.x[4] = -1e26;
        assert!(!StepMatrix::new(&big).unwrap().is_single());
        let mut base = small.clone();
        base.base.as_mut().unwrap()[1] = 1e26;
        assert!(!StepMatrix::new(&base).unwrap().is_single());
        let (pairs, tolerance) = both(&big, 4);
        assert_eq!(tolerance, 0.0);
        for (fast, direct) in pairs {
            assert!(close(fast, direct, 0.0), "{fast:?} vs {direct:?}");
        }
    }
}
