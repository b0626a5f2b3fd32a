//! Confidence bounds on the mean of independent per-episode terms X_1..X_n (the IS, PDIS or
//! DR terms of Section 2.2.3, whose mean is v(π_e) for the unbiased estimators): Student's t
//! (the normal approximation that Section 9.4 calls "semi-safe"), Hoeffding's inequality and
//! the empirical Bernstein bound of Maurer & Pontil (2009), the exact baselines of Thomas et
//! al. (2015a, 2015b) that Chapter 8's bootstrap bounds improve on.
//!
//! # Formula
//! x̄ = (1/n) Σ X_i, s² = Σ (X_i − x̄)² / (n − 1). One-sided lower bounds at level 1 − δ:
//! - Student's t: x̄ − t_{1−δ, n−1} s / √n.
//! - Hoeffding (X_i ∈ [a, b]): P(x̄ − E X ≥ ε) ≤ exp(−2nε²/(b − a)²), so
//!   x̄ − (b − a) √(ln(1/δ) / (2n)).
//! - Empirical Bernstein (Maurer & Pontil 2009, Theorem 4, for X_i ∈ [0, 1], applied to
//!   (b − X_i)/(b − a)): x̄ − √(2 s² ln(2/δ) / n) − 7 (b − a) ln(2/δ) / (3(n − 1)).
//!
//! Two-sided intervals split δ between the tails: each side at δ/2 (t_{1−δ/2}, ln(2/δ) for
//! Hoeffding, ln(4/δ) for Bernstein).

use serde::Serialize;

use super::dist::student_t_quantile;
use crate::error::{Error, Result};

/// A confidence bound: the lower end and, for a two-sided interval, the upper one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The lower bound.
    pub lower: f64,
    /// The upper bound, for a two-sided interval.
    pub upper: Option<f64>,
}

/// The range [a, b] that every per-episode term lies in, as Hoeffding and Bernstein need.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Range {
    /// a.
    pub low: f64,
    /// b.
    pub high: f64,
}

impl Range {
    /// [low, high].
    ///
    /// # Errors
    /// A usage error unless both are finite and low < high.
    pub fn new(low: f64, high: f64) -> Result<Self> {
        if !(low.is_finite() && high.is_finite() && low < high) {
            return Err(Error::usage(format!(
                "--range {low},{high}: need finite A < B"
            )));
        }
        Ok(Range { low, high })
    }

    /// b − a.
    pub fn width(&self) -> f64 {
        self.high - self.low
    }
}

/// n, x̄ and s² of `x` (two passes; s² with n − 1).
fn moments(x: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (n, mean, var)
}

/// Checks that there are at least two terms.
fn check_len(x: &[f64], method: &str) -> Result<()> {
    if x.len() < 2 {
        return Err(Error::usage(format!(
            "{method} needs at least 2 episodes, the log has {}",
            x.len()
        )));
    }
    Ok(())
}

/// The interval x̄ − w_lower, x̄ + w_upper from the half-widths of a one-sided bound at
/// level δ (`width(δ)`).
fn interval(mean: f64, delta: f64, two_sided: bool, width: impl Fn(f64) -> f64) -> Interval {
    if two_sided {
        let w = width(delta / 2.0);
        Interval {
            lower: mean - w,
            upper: Some(mean + w),
        }
    } else {
        Interval {
            lower: mean - width(delta),
            upper: None,
        }
    }
}

/// Student's t bound on E X.
///
/// # Errors
/// A usage error with fewer than 2 terms.
///
/// # Example
/// x = [1, 2, 3, 4, 5]: x̄ = 3, s² = 2.5, t_{0.95, 4} = 2.131847 → 3 − 2.131847·√(2.5/5).
/// ```
/// use ripe::bound::concentration::student_t;
/// let b = student_t(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.05, false).unwrap();
/// assert!((b.lower - (3.0 - 2.131_846_786 * 0.5f64.sqrt())).abs() < 1e-6);
/// ```
pub fn student_t(x: &[f64], delta: f64, two_sided: bool) -> Result<Interval> {
    check_len(x, "the t bound")?;
    let (n, mean, var) = moments(x);
    let se = (var / n).sqrt();
    Ok(interval(mean, delta, two_sided, |d| {
        student_t_quantile(1.0 - d, n - 1.0) * se
    }))
}

/// Checks that every term lies in `range`.
fn check_range(x: &[f64], range: Range) -> Result<()> {
    match x.iter().position(|v| !(range.low..=range.high).contains(v)) {
        None => Ok(()),
        Some(i) => Err(Error::usage(format!(
            "episode {i}'s term {} lies outside --range {},{}: the bound would not hold",
            x[i], range.low, range.high
        ))),
    }
}

/// Hoeffding's bound on E X for terms in `range`.
///
/// # Errors
/// A usage error for no terms or a term outside `range`.
///
/// # Example
/// x = [0, 1, 1, 0] in [0, 1], δ = 0.05: 0.5 − √(ln 20 / 8).
/// ```
/// use ripe::bound::concentration::{Range, hoeffding};
/// let r = Range::new(0.0, 1.0).unwrap();
/// let b = hoeffding(&[0.0, 1.0, 1.0, 0.0], r, 0.05, false).unwrap();
/// assert!((b.lower - (0.5 - (20f64.ln() / 8.0).sqrt())).abs() < 1e-12);
/// ```
pub fn hoeffding(x: &[f64], range: Range, delta: f64, two_sided: bool) -> Result<Interval> {
    if x.is_empty() {
        return Err(Error::usage("Hoeffding's bound needs at least 1 episode"));
    }
    check_range(x, range)?;
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    Ok(interval(mean, delta, two_sided, |d| {
        range.width() * ((1.0 / d).ln() / (2.0 * n)).sqrt()
    }))
}

/// The empirical Bernstein bound of Maurer & Pontil (2009, Theorem 4) on E X for terms in
/// `range`.
///
/// # Errors
/// A usage error with fewer than 2 terms or a term outside `range`.
pub fn bernstein(x: &[f64], range: Range, delta: f64, two_sided: bool) -> Result<Interval> {
    check_len(x, "the empirical Bernstein bound")?;
    check_range(x, range)?;
    let (n, mean, var) = moments(x);
    Ok(interval(mean, delta, two_sided, |d| {
        let l = (2.0 / d).ln();
        (2.0 * var * l / n).sqrt() + 7.0 * range.width() * l / (3.0 * (n - 1.0))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    const X: [f64; 5] = [0.0, 0.5, 1.0, 0.25, 0.75];

    #[test]
    fn student_t_by_hand() {
        // x̄ = 0.5, s² = (0.25 + 0 + 0.25 + 0.0625 + 0.0625)/4 = 0.15625, se = √(0.15625/5)
        // = 0.1767767; t_{0.95,4} = 2.1318468 → 0.5 − 0.3768618 = 0.1231382.
        // Two-sided at δ = 0.05: t_{0.975,4} = 2.7764451 → 0.5 ± 0.4908108.
        let one = student_t(&X, 0.05, false).unwrap();
        assert!((one.lower - 0.123_138_2).abs() < 1e-6, "{one:?}");
        assert_eq!(one.upper, None);
        let two = student_t(&X, 0.05, true).unwrap();
        assert!((two.lower - 0.009_189_2).abs() < 1e-6, "{two:?}");
        assert!((two.upper.unwrap() - 0.990_810_8).abs() < 1e-6, "{two:?}");
    }

    #[test]
    fn hoeffding_by_hand() {
        // [a, b] = [−1, 3], width 4, n = 5, δ = 0.1: ε = 4 √(ln 10 / 10) = 4·0.4798525
        // = 1.9194104 → 0.5 − 1.9194104 = −1.4194104. Not ε = √(ln(1/δ)/(2n)) · b (the
        // maximum instead of the range), nor with n in the numerator.
        let r = Range::new(-1.0, 3.0).unwrap();
        let one = hoeffding(&X, r, 0.1, false).unwrap();
        assert!((one.lower + 1.419_410_4).abs() < 1e-6, "{one:?}");
        // Two-sided: ε = 4 √(ln 20 / 10) = 4·0.5473328 = 2.1893313.
        let two = hoeffding(&X, r, 0.1, true).unwrap();
        assert!((two.lower + 1.689_331_3).abs() < 1e-6, "{two:?}");
        assert!((two.upper.unwrap() - 2.689_331_3).abs() < 1e-6, "{two:?}");
    }

    #[test]
    fn bernstein_by_hand() {
        // [0, 1], n = 5, s² = 0.15625, δ = 0.05, ln(2/δ) = ln 40 = 3.6888795:
        // √(2·0.15625·3.6888795/5) = √0.2305550 = 0.4801614; 7·3.6888795/12 = 2.1518464.
        // Lower = 0.5 − 0.4801614 − 2.1518464 = −2.1320078.
        let r = Range::new(0.0, 1.0).unwrap();
        let one = bernstein(&X, r, 0.05, false).unwrap();
        assert!((one.lower + 2.132_007_8).abs() < 1e-6, "{one:?}");
        // The range scales the second term only: [0, 2] adds another 2.1518464.
        let wide = bernstein(&X, Range::new(0.0, 2.0).unwrap(), 0.05, false).unwrap();
        assert!((one.lower - wide.lower - 2.151_846_4).abs() < 1e-6);
    }

    #[test]
    fn terms_outside_the_range_are_refused() {
        let r = Range::new(0.0, 0.9).unwrap();
        assert!(hoeffding(&X, r, 0.05, false).unwrap_err().is_usage());
        assert!(bernstein(&X, r, 0.05, false).unwrap_err().is_usage());
        assert!(Range::new(1.0, 1.0).is_err());
    }

    #[test]
    fn one_term_is_too_few_for_a_variance() {
        assert!(student_t(&[1.0], 0.05, false).unwrap_err().is_usage());
        assert!(bernstein(&[1.0], Range::new(0.0, 1.0).unwrap(), 0.05, false).is_err());
    }

    /// Draws one term.
    type Sampler = Box<dyn Fn(&mut rand_chacha::ChaCha8Rng) -> f64>;

    /// Trials where each bound's lower end exceeds the mean, out of `k`, for `n` draws of
    /// `sample` (mean `mean`) per trial; and checks every two-sided interval is ordered.
    fn errors(
        sample: impl Fn(&mut rand_chacha::ChaCha8Rng) -> f64,
        mean: f64,
        n: usize,
        k: u64,
        delta: f64,
    ) -> [usize; 3] {
        use rand::SeedableRng;
        let r = Range::new(0.0, 1.0).unwrap();
        let mut out = [0; 3];
        for trial in 0..k {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(trial);
            let x: Vec<f64> = (0..n).map(|_| sample(&mut rng)).collect();
            let bounds = [
                hoeffding(&x, r, delta, false).unwrap(),
                bernstein(&x, r, delta, false).unwrap(),
                student_t(&x, delta, false).unwrap(),
            ];
            for (e, b) in out.iter_mut().zip(bounds) {
                *e += usize::from(b.lower > mean);
            }
            for two in [
                hoeffding(&x, r, delta, true).unwrap(),
                bernstein(&x, r, delta, true).unwrap(),
                student_t(&x, delta, true).unwrap(),
            ] {
                assert!(two.lower <= two.upper.unwrap(), "{two:?}");
            }
        }
        out
    }

    #[test]
    fn exact_bounds_cover_at_least_one_minus_delta() {
        // K = 2000 simulated samples from skewed distributions on [0, 1] with known means,
        // δ = 0.1. Hoeffding and Bernstein are exact 1 − δ bounds: their lower ends may
        // exceed the mean in at most Binomial(2000, 0.1) trials, 200 ± 13.4, so more than
        // 200 + 3·13.4 = 240 fails (they are conservative, and should make far fewer).
        // Student's t is only approximate; it is reported, not held to δ.
        use rand::Rng;
        let (k, delta) = (2000, 0.1);
        let uniform =
            |rng: &mut rand_chacha::ChaCha8Rng| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let max = (k as f64 * delta + 3.0 * (k as f64 * delta * (1.0 - delta)).sqrt()) as usize;
        let cases: [(&str, Sampler, f64); 2] = [
            // U⁴: mean 1/5, a long right tail.
            ("U^4", Box::new(move |r| uniform(r).powi(4)), 0.2),
            // Bernoulli(0.05): rare ones.
            (
                "Bernoulli(0.05)",
                Box::new(move |r| f64::from(u8::from(uniform(r) < 0.05))),
                0.05,
            ),
        ];
        for (name, sample, mean) in &cases {
            for n in [20, 200] {
                let [h, b, t] = errors(sample, *mean, n, k, delta);
                eprintln!("{name}, n = {n}: Hoeffding {h}, Bernstein {b}, Student-t {t} of {k}");
                assert!(h <= max && b <= max, "{name}, n = {n}: {h}, {b} > {max}");
            }
        }
    }

    #[test]
    fn bernstein_is_tighter_than_hoeffding_at_low_variance() {
        // Bernoulli(0.05), n = 2000, δ = 0.1: Hoeffding's ε = √(ln 10 / 4000) = 0.0240;
        // Bernstein's ≈ √(2·0.0475·ln 20/2000) + 7 ln 20/(3·1999) = 0.0120 + 0.0035.
        let x: Vec<f64> = (0..2000)
            .map(|i| f64::from(u8::from(i % 20 == 0)))
            .collect();
        let r = Range::new(0.0, 1.0).unwrap();
        let h = 0.05 - hoeffding(&x, r, 0.1, false).unwrap().lower;
        let b = 0.05 - bernstein(&x, r, 0.1, false).unwrap().lower;
        assert!((h - (10f64.ln() / 4000.0).sqrt()).abs() < 1e-12);
        assert!(b < h && b > 0.0, "Bernstein {b}, Hoeffding {h}");
    }
}
