//! The numbers behind Chapter 5's figures: the MSE of an estimator over K trials with its
//! 95% confidence half-width, and `results.csv`; and the two tests that compare methods over
//! few trials (Chapter 7's): Welch's t on means, Fisher's exact on counts.

use std::fmt::Write as _;

use crate::bound::dist::{student_t_cdf, student_t_quantile};

/// The error of one estimator (one series) at one dataset size m, over K trials.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorStats {
    /// MSE = (1/K) Σ_k (v̂_k − v(π_e))².
    pub mse: f64,
    /// 95% half-width of the MSE: 1.96 · sd(squared errors) / √K (sd with K − 1).
    pub ci95: f64,
    /// (1/K) Σ_k v̂_k.
    pub mean: f64,
    /// K: the trials in which the estimator was defined.
    pub trials: usize,
}

/// The MSE of `estimates` against `truth` with its 95% half-width, over the finite estimates
/// (an estimator undefined in a trial, e.g. WIS with all weights 0, is left out and lowers K).
///
/// # Formula
/// e_k = (v̂_k − v)²; MSE = ē = (1/K) Σ e_k; half-width = 1.96 · s_e / √K with
/// s_e² = Σ (e_k − ē)² / (K − 1) (0 when K = 1). `None` when no estimate is finite.
///
/// # Example
/// ```
/// use ripe::experiments::table::error_stats;
/// // errors −1, 0, 1, 4 → squares 1, 0, 1, 16: MSE 4.5, mean estimate 3,
/// // s² = (3.5² + 4.5² + 3.5² + 11.5²) / 3 = 59, half-width 1.96 · √59 / 2.
/// let s = error_stats(&[1.0, 2.0, 3.0, 6.0], 2.0).unwrap();
/// assert_eq!((s.mse, s.mean, s.trials), (4.5, 3.0, 4));
/// assert!((s.ci95 - 0.98 * 59f64.sqrt()).abs() < 1e-12);
/// ```
pub fn error_stats(estimates: &[f64], truth: f64) -> Option<ErrorStats> {
    let finite: Vec<f64> = estimates
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if finite.is_empty() {
        return None;
    }
    let k = finite.len() as f64;
    let sq: Vec<f64> = finite.iter().map(|v| (v - truth).powi(2)).collect();
    let (mse, ci95) = mean_and_ci(&sq);
    Some(ErrorStats {
        mse,
        ci95,
        mean: finite.iter().sum::<f64>() / k,
        trials: finite.len(),
    })
}

/// The difference of two groups' means over independent trials, with Welch's t interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Difference {
    /// ā − b̄.
    pub mean: f64,
    /// The 95% half-width t_{0.975, ν} · se (0 when both groups are constant).
    pub half_width: f64,
    /// ν, the Welch–Satterthwaite degrees of freedom (∞ when both groups are constant).
    pub df: f64,
    /// The two-sided p-value of ā = b̄: 2 · P(T_ν ≥ |ā − b̄| / se).
    pub p_value: f64,
}

/// Welch's comparison of `a` against `b`; `None` when either has fewer than two values.
///
/// # Formula
/// With sample variances s² (n − 1 in the denominator), v_a = s_a²/n_a and v_b = s_b²/n_b:
/// se = √(v_a + v_b), ν = (v_a + v_b)² / (v_a²/(n_a − 1) + v_b²/(n_b − 1)), the interval
/// ā − b̄ ± t_{0.975, ν} · se and p = 2 · (1 − F_ν(|ā − b̄| / se)). Unlike [`mean_and_ci`]'s
/// normal 1.96, the t quantile keeps the interval honest for the 5 or 10 trials of an
/// experiment (t_{0.975, 4} = 2.776). Two constant groups give se = 0: half-width 0 and
/// p = 1 if their means agree, 0 if not.
///
/// # Example
/// ```
/// use ripe::experiments::table::welch;
/// // a = 1, 2, 3 and b = 2, 4, 6: means 2 and 4, v_a = 1/3, v_b = 4/3, se² = 5/3,
/// // ν = (5/3)² / ((1/3)²/2 + (4/3)²/2) = 50/17.
/// let d = welch(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap();
/// assert_eq!(d.mean, -2.0);
/// assert!((d.df - 50.0 / 17.0).abs() < 1e-12);
/// assert!(d.half_width > 2.0 && d.p_value > 0.05);
/// ```
pub fn welch(a: &[f64], b: &[f64]) -> Option<Difference> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let moments = |x: &[f64]| {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var / n, n)
    };
    let ((ma, va, na), (mb, vb, nb)) = (moments(a), moments(b));
    let mean = ma - mb;
    let se2 = va + vb;
    if se2 == 0.0 {
        let p_value = if mean == 0.0 { 1.0 } else { 0.0 };
        return Some(Difference {
            mean,
            half_width: 0.0,
            df: f64::INFINITY,
            p_value,
        });
    }
    let df = se2 * se2 / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    let se = se2.sqrt();
    Some(Difference {
        mean,
        half_width: student_t_quantile(0.975, df) * se,
        df,
        p_value: 2.0 * (1.0 - student_t_cdf((mean / se).abs(), df)),
    })
}

/// The two-sided p-value of Fisher's exact test that `a` events of `n_a` trials and `b` of
/// `n_b` come from the same rate.
///
/// # Formula
/// Given the margins (K = a + b events in N = n_a + n_b trials), the count of the first group
/// is hypergeometric: P(x) = C(n_a, x)·C(n_b, K − x) / C(N, K). The p-value sums P(x) over
/// every x no more likely than the observed a (with a relative tolerance of 10⁻⁷ for ties,
/// as R's `fisher.test` does).
///
/// # Example
/// ```
/// use ripe::experiments::table::fisher_exact;
/// // 0 of 5 against 5 of 5: only the two extreme tables are as unlikely, 2 / C(10, 5).
/// assert!((fisher_exact(0, 5, 5, 5) - 2.0 / 252.0).abs() < 1e-12);
/// // The same rate: every table is at most as likely as the most likely one, p = 1.
/// assert!((fisher_exact(3, 10, 3, 10) - 1.0).abs() < 1e-12);
/// ```
pub fn fisher_exact(a: usize, n_a: usize, b: usize, n_b: usize) -> f64 {
    assert!(a <= n_a && b <= n_b, "events cannot exceed trials");
    let ln_choose =
        |n: usize, k: usize| -> f64 { (1..=k).map(|i| ((n - k + i) as f64 / i as f64).ln()).sum() };
    let k = a + b;
    let ln_total = ln_choose(n_a + n_b, k);
    let p = |x: usize| (ln_choose(n_a, x) + ln_choose(n_b, k - x) - ln_total).exp();
    let observed = p(a);
    let sum: f64 = (k.saturating_sub(n_b)..=k.min(n_a))
        .map(p)
        .filter(|&q| q <= observed * (1.0 + 1e-7))
        .sum();
    sum.min(1.0)
}

/// The mean of `x` and its 95% half-width 1.96 · s / √n (0 for n = 1).
pub fn mean_and_ci(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, 0.0);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, 1.96 * var.sqrt() / n.sqrt())
}

/// One row of `results.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// `off-policy` or `on-policy` (π_e := π_b).
    pub setting: String,
    /// The estimator's `ripe estimate` name (`is`, `wis`, …).
    pub estimator: String,
    /// The weights: `ois`, `risN`, `independent` or `extra-data`.
    pub weights: String,
    /// Episodes per dataset.
    pub m: u64,
    /// The error over the trials.
    pub stats: ErrorStats,
    /// v(π_e) the errors are measured against.
    pub truth: f64,
}

/// The header of `results.csv`.
pub const CSV_HEADER: &str = "setting,estimator,weights,m,mse,mse_ci95,mean_estimate,trials,truth";

/// `rows` as CSV, numbers in Rust's shortest round-trip form (so equal results give equal
/// bytes).
pub fn to_csv(rows: &[Row]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{:?},{:?},{:?},{},{:?}",
            r.setting,
            r.estimator,
            r.weights,
            r.m,
            r.stats.mse,
            r.stats.ci95,
            r.stats.mean,
            r.stats.trials,
            r.truth
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mse_and_ci_by_hand() {
        // estimates 1, 2, 3, 6 against 2: see the doc example.
        let s = error_stats(&[1.0, 2.0, 3.0, 6.0, f64::NAN], 2.0).unwrap();
        assert_eq!(s.mse, 4.5);
        assert_eq!(s.trials, 4);
        assert!((s.ci95 - 1.96 * 59f64.sqrt() / 2.0).abs() < 1e-12);
        // One trial: no spread to estimate.
        let one = error_stats(&[5.0], 2.0).unwrap();
        assert_eq!((one.mse, one.ci95), (9.0, 0.0));
        assert!(error_stats(&[f64::NAN], 0.0).is_none());
    }

    #[test]
    fn welch_by_hand() {
        // a = 1..5, b = 3..7: means 3 and 5, s² = 2.5 each, v = 0.5 each, se = 1,
        // ν = 1 / (0.25/4 + 0.25/4) = 8, t = −2. Tables: t_{0.975, 8} = 2.306004,
        // two-sided p(|T_8| ≥ 2) = 0.080516.
        let d = welch(&[1.0, 2.0, 3.0, 4.0, 5.0], &[3.0, 4.0, 5.0, 6.0, 7.0]).unwrap();
        assert_eq!(d.mean, -2.0);
        assert!((d.df - 8.0).abs() < 1e-12, "{}", d.df);
        assert!((d.half_width - 2.306_004).abs() < 1e-5, "{}", d.half_width);
        assert!((d.p_value - 0.080_516).abs() < 1e-5, "{}", d.p_value);
        // Symmetric in the sign of the difference.
        let r = welch(&[3.0, 4.0, 5.0, 6.0, 7.0], &[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!(
            (r.mean, r.half_width, r.p_value),
            (2.0, d.half_width, d.p_value)
        );
        // Unequal spreads: ν falls toward the noisier group's n − 1.
        let u = welch(&[0.0, 10.0, 20.0, 30.0], &[1.0, 1.1, 0.9, 1.0, 1.05]).unwrap();
        assert!(u.df > 3.0 && u.df < 3.01, "{}", u.df);
        // Constant groups, too few values.
        let c = welch(&[1.0, 1.0], &[1.0, 1.0, 1.0]).unwrap();
        assert_eq!((c.half_width, c.p_value), (0.0, 1.0));
        assert_eq!(welch(&[1.0, 1.0], &[2.0, 2.0]).unwrap().p_value, 0.0);
        assert!(welch(&[1.0], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn fisher_exact_by_hand() {
        // 4 of 10 against 6 of 10: K = 10 of N = 20, P(x) = C(10, x)·C(10, 10 − x) / C(20, 10)
        // with C(20, 10) = 184756; P(4) = P(6) = 210² / 184756 = 0.238693, and every x but 5
        // (P(5) = 252² / 184756 = 0.343718) is no more likely: p = 1 − 0.343718.
        let p = fisher_exact(4, 10, 6, 10);
        assert!((p - (1.0 - 252.0 * 252.0 / 184_756.0)).abs() < 1e-12, "{p}");
        assert_eq!(p, fisher_exact(6, 10, 4, 10));
        // Unequal groups: 1 of 8 against 4 of 5. K = 5, C(13, 5) = 1287, and the tables
        // x = 0..5 weigh C(8, x)·C(5, 5 − x) = 1, 40, 280, 560, 350, 56: p = (1 + 40) / 1287.
        let q = fisher_exact(1, 8, 4, 5);
        assert!((q - 41.0 / 1287.0).abs() < 1e-12, "{q}");
        // No events at all, or all events: nothing to tell apart.
        assert_eq!(fisher_exact(0, 7, 0, 3), 1.0);
        assert_eq!(fisher_exact(7, 7, 3, 3), 1.0);
    }

    #[test]
    fn fishers_test_never_rejects_more_often_than_its_level() {
        // Its size, computed exactly: with both groups' 10 trials failing at the same rate r,
        // P(p < 0.05) = Σ_{a, b} Bin(a; 10, r)·Bin(b; 10, r)·[fisher_exact(a, 10, b, 10) < 0.05],
        // at most 0.05 for every r (the test is exact, so conservative), and above 0 for
        // rates that give both groups room to differ.
        let binomial = |k: usize, r: f64| {
            let choose: f64 = (1..=k).map(|i| (10 - k + i) as f64 / i as f64).product();
            choose * r.powi(k as i32) * (1.0 - r).powi(10 - k as i32)
        };
        for r in [0.1, 0.3, 0.5, 0.7, 0.9] {
            let size: f64 = (0..=10)
                .flat_map(|a| (0..=10).map(move |b| (a, b)))
                .filter(|&(a, b)| fisher_exact(a, 10, b, 10) < 0.05)
                .map(|(a, b)| binomial(a, r) * binomial(b, r))
                .sum();
            assert!(size <= 0.05 && size > 0.0, "r = {r}: size {size}");
        }
    }

    #[test]
    fn welchs_interval_covers_the_true_difference_95_percent_of_the_time_with_5_trials() {
        // 4000 experiments of 5 trials per method, N(0, 1) against N(0.5, 3²): the interval
        // covers −0.5 at 95% (binomial sd 0.34%), and rejects at 5% when the means agree.
        // The normal 1.96 half-width of `mean_and_ci` undercovers at 5 trials.
        use crate::domains::noise::standard_normal;
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut covered, mut rejected, mut normal_covered) = (0, 0, 0);
        let runs = 4000;
        for _ in 0..runs {
            let a: Vec<f64> = (0..5).map(|_| standard_normal(&mut rng)).collect();
            let b: Vec<f64> = (0..5)
                .map(|_| 0.5 + 3.0 * standard_normal(&mut rng))
                .collect();
            let d = welch(&a, &b).unwrap();
            covered += usize::from((d.mean + 0.5).abs() <= d.half_width);
            let se = (d.half_width / student_t_quantile(0.975, d.df)).abs();
            normal_covered += usize::from((d.mean + 0.5).abs() <= 1.96 * se);
            let shifted: Vec<f64> = b.iter().map(|v| v - 0.5).collect();
            rejected += usize::from(welch(&a, &shifted).unwrap().p_value < 0.05);
        }
        let rate = |k: usize| k as f64 / runs as f64;
        assert!((rate(covered) - 0.95).abs() < 0.015, "{}", rate(covered));
        assert!((rate(rejected) - 0.05).abs() < 0.015, "{}", rate(rejected));
        assert!(rate(normal_covered) < 0.92, "{}", rate(normal_covered));
    }

    #[test]
    fn csv_round_trips_numbers() {
        let row = Row {
            setting: "off-policy".into(),
            estimator: "is".into(),
            weights: "ois".into(),
            m: 10,
            stats: ErrorStats {
                mse: 0.1,
                ci95: 0.02,
                mean: -1.5,
                trials: 4,
            },
            truth: -1.25,
        };
        let csv = to_csv(&[row]);
        assert_eq!(
            csv,
            format!("{CSV_HEADER}\noff-policy,is,ois,10,0.1,0.02,-1.5,4,-1.25\n")
        );
    }
}
