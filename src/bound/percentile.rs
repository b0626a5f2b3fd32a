//! The percentile bootstrap bound of Algorithm 6 (Section 8.2): sort the b resample estimates
//! and return the ⌊δb⌋-th smallest.
//!
//! # Formula
//! With v̂_(1) ≤ … ≤ v̂_(b) the sorted estimates and l = max(1, ⌊δ b⌋) (Algorithm 6, lines
//! 5–7; l ≥ 1 so that δ b < 1 returns the smallest): the 1 − δ lower bound is v̂_(l). A
//! two-sided 1 − δ interval uses l = max(1, ⌊δ b / 2⌋) and is [v̂_(l), v̂_(b+1−l)].
//!
//! # Example
//! b = 20 sorted estimates 1..=20, δ = 0.1: l = 2, the lower bound is 2; two-sided, l = 1 and
//! the interval is [1, 20].
//! ```
//! use ripe::bound::percentile::percentile;
//! let v: Vec<f64> = (1..=20).map(f64::from).collect();
//! assert_eq!(percentile(&v, 0.1, false).lower, 2.0);
//! let two = percentile(&v, 0.1, true);
//! assert_eq!((two.lower, two.upper), (1.0, Some(20.0)));
//! ```

use super::concentration::Interval;

/// The 1-based rank l = max(1, ⌊p b⌋) of the p-quantile of b sorted values.
pub fn rank(p: f64, b: usize) -> usize {
    ((p * b as f64).floor() as usize).clamp(1, b)
}

/// Algorithm 6's bound from the ascending estimates `sorted` (not empty).
pub fn percentile(sorted: &[f64], delta: f64, two_sided: bool) -> Interval {
    let b = sorted.len();
    if two_sided {
        let l = rank(delta / 2.0, b);
        Interval {
            lower: sorted[l - 1],
            upper: Some(sorted[b - l]),
        }
    } else {
        Interval {
            lower: sorted[rank(delta, b) - 1],
            upper: None,
        }
    }
}
