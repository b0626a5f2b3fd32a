//! Statistical checks against the exact v(π_e) of generated slippery grid worlds: the
//! unbiased estimators (IS, PDIS, DR) average to the truth over many independent datasets,
//! the consistent ones (WIS, PDWIS, WDR) approach it on one large dataset, and on-policy MC,
//! which estimates v(π_b), is rejected by the same tests (so they have power).
//!
//! Every tolerance is a multiple of a standard error estimated from the data.

use crate::common;

use std::path::Path;

use common::gridworld;
use rayon::prelude::*;
use ripe::estimate::{EstimateOptions, EstimateReport, estimate};
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::{PolicySpec, TabularPolicy};

/// Probability that a move slips sideways.
const SLIP: f64 = 0.2;

fn run(log: &Path, policy: &TabularPolicy) -> EstimateReport {
    let log = LogSet::open(&[log], ColumnMap::new(), Needs::all()).unwrap();
    let options = EstimateOptions {
        eval_policy: Some(policy.clone()),
        ..EstimateOptions::default()
    };
    estimate(&log, &options).unwrap()
}

/// Sample mean and its standard error s / sqrt(n), s the sample standard deviation.
fn mean_and_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[test]
fn is_pdis_and_dr_are_unbiased() {
    // K = 200 independent datasets (seeds 1000..1200) of m = 50 episodes each. For each
    // estimator the K estimates are i.i.d. with mean v(π_e) if it is unbiased, so their mean
    // is within 3 standard errors (SE = sample sd / sqrt(K)) of v(π_e) except with
    // probability ≈ 0.27% (normal approximation, K = 200). The seeds are fixed, so the test
    // is deterministic.
    const K: u64 = 200;
    const M: u64 = 50;
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<(EstimateReport, f64, f64)> = (0..K)
        .into_par_iter()
        .map(|k| {
            let (log, _, eval, truth) =
                gridworld(dir.path(), &format!("d{k}"), M, SLIP, 1000 + k, 1 << 20);
            let (_, policy) = PolicySpec::load(&eval).unwrap();
            let report = run(&log, &policy);
            let behavior_value: f64 = report.input.metadata["ripe.behavior_value"]
                .parse()
                .unwrap();
            (report, truth, behavior_value)
        })
        .collect();
    let truth = runs[0].1;
    let behavior_value = runs[0].2;
    assert!(runs.iter().all(|r| r.1 == truth && r.2 == behavior_value));
    let column = |name: &str| -> Vec<f64> { runs.iter().map(|r| r.0.estimates[name]).collect() };

    for name in ["is", "pdis", "dr"] {
        let (mean, se) = mean_and_se(&column(name));
        eprintln!(
            "{name}: mean {mean:.4} ± {se:.4} (SE), truth {truth:.4}, z = {:.2}",
            (mean - truth) / se
        );
        assert!(se > 0.0);
        assert!(
            (mean - truth).abs() <= 3.0 * se,
            "{name}: mean of {K} estimates {mean} is more than 3 SE ({se}) from v(π_e) = {truth}"
        );
    }

    // Power: on-policy MC averages returns under π_b, so it is unbiased for v(π_b), not
    // v(π_e). The same 3-SE test must accept v(π_b) and reject v(π_e).
    let (mean, se) = mean_and_se(&column("on_policy_mc"));
    eprintln!(
        "on_policy_mc: mean {mean:.4} ± {se:.4} (SE), v(π_b) {behavior_value:.4}, v(π_e) {truth:.4}"
    );
    assert!(
        (mean - behavior_value).abs() <= 3.0 * se,
        "on_policy_mc: mean {mean} is more than 3 SE ({se}) from v(π_b) = {behavior_value}"
    );
    assert!(
        (mean - truth).abs() > 3.0 * se,
        "on_policy_mc: mean {mean} is within 3 SE ({se}) of v(π_e) = {truth}: the test cannot tell v(π_b) from v(π_e)"
    );
}

#[test]
fn wis_pdwis_and_wdr_are_consistent() {
    // One dataset of m = 20,000 episodes. WIS, PDWIS and WDR are biased by O(1/m) and
    // consistent, so at this m their error is sampling noise of order 1/sqrt(m). They are not
    // means of independent terms and report no standard error, so the scale is the IS standard
    // error from diagnostics.std_errors (here ≈ 30 / sqrt(20,000) ≈ 0.2): normalising the
    // weights (bounded in [0, 1]) typically lowers WIS's variance below IS's (Section 2.2.3.1),
    // and WDR's control variate lowers it further, so 3 · SE_IS is a conservative 3-sigma
    // band for them. Tolerance: 3 · SE_IS ≈ 0.66, against |v(π_e)| ≈ 16 and
    // |v(π_e) − v(π_b)| ≈ 16.
    let dir = tempfile::tempdir().unwrap();
    let (log, _, eval, truth) = gridworld(dir.path(), "large", 20_000, SLIP, 77, 1 << 20);
    let (_, policy) = PolicySpec::load(&eval).unwrap();
    let report = run(&log, &policy);
    assert_eq!(report.diagnostics.true_value, Some(truth));
    let se = report.diagnostics.std_errors["is"];
    assert!(se > 0.0);
    let is = report.estimates["is"];
    eprintln!("is: {is:.4} ± {se:.4}, truth {truth:.4}");
    assert!(
        (is - truth).abs() <= 3.0 * se,
        "is = {is} is more than 3 SE ({se}) from v(π_e) = {truth}"
    );
    for name in ["wis", "pdwis", "wdr"] {
        let v = report.estimates[name];
        eprintln!(
            "{name}: {v:.4}, truth {truth:.4}, error / SE_IS = {:.2}",
            (v - truth) / se
        );
        assert!(
            (v - truth).abs() <= 3.0 * se,
            "{name} = {v} is more than 3 SE_IS ({se}) from v(π_e) = {truth}"
        );
    }
    // Power: the band 3 · SE_IS is narrow enough to reject v(π_b), which on-policy MC
    // estimates.
    let mc = report.estimates["on_policy_mc"];
    assert!(
        (mc - truth).abs() > 3.0 * se,
        "on_policy_mc = {mc} is within 3 SE_IS ({se}) of v(π_e) = {truth}"
    );
}
