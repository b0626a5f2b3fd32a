//! The numbers behind Chapter 5's figures: the MSE of an estimator over K trials with its
//! 95% confidence half-width, and `results.csv`.

use std::fmt::Write as _;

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
