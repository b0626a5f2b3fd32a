//! `ripe bound`: the bootstrap engine against a direct resampling through `ripe estimate`,
//! independence of the thread count, coverage on generated grid worlds with known truth, and
//! the command line's output and usage errors.

use crate::common;

use std::path::Path;

use common::{Rows, Step, gridworld, ripe};
use rayon::prelude::*;
use ripe::bound::percentile::rank;
use ripe::bound::resample::resample;
use ripe::bound::{BoundOptions, BoundReport, Method, bound};
use ripe::estimate::{EstimateOptions, estimate};
use ripe::estimators::EstimatorKind;
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::PolicySpec;
use serde_json::Value;

/// Five episodes of lengths 1–3 with (state, action, reward, π_b, π_e) steps.
const EPISODES: [&[Step]; 5] = [
    &[(0, 0, 1.0, 0.5, 0.9), (1, 1, 2.0, 0.5, 0.2)],
    &[(0, 1, 4.0, 0.5, 0.1)],
    &[
        (0, 0, 0.0, 0.5, 0.9),
        (1, 0, 1.0, 0.5, 0.8),
        (2, 1, -2.0, 0.4, 0.3),
    ],
    &[(0, 1, 3.0, 0.5, 0.1), (2, 0, 1.0, 0.6, 0.7)],
    &[
        (0, 0, -1.0, 0.5, 0.9),
        (1, 1, 5.0, 0.5, 0.2),
        (2, 0, 1.0, 0.6, 0.7),
    ],
];

fn open(path: &Path) -> LogSet {
    LogSet::open(&[path], ColumnMap::new(), Needs::default()).unwrap()
}

fn methods(list: &str) -> Vec<Method> {
    Method::parse_list(list).unwrap()
}

#[test]
fn percentile_bootstrap_equals_direct_resampling() {
    // For each resample k the test writes the resampled episodes as a new log and runs
    // `ripe estimate` on it, so every estimator, PDWIS's per-step normalisers included, is
    // recomputed from scratch; Algorithm 6's bound is then the l-th smallest, l = ⌊δ b⌋.
    let (b, seed, delta) = (40usize, 11u64, 0.1);
    let dir = tempfile::tempdir().unwrap();
    let kinds = [
        EstimatorKind::Is,
        EstimatorKind::Wis,
        EstimatorKind::Pdis,
        EstimatorKind::Pdwis,
    ];
    let mut per_kind: Vec<Vec<f64>> = vec![Vec::new(); kinds.len()];
    for k in 0..b as u64 {
        let draws = resample(seed, k, EPISODES.len() as u32);
        let episodes: Vec<&[Step]> = draws.iter().map(|&j| EPISODES[j as usize]).collect();
        let path = dir.path().join(format!("r{k}.parquet"));
        Rows::from_episodes(&episodes).write(&path, 4);
        let options = EstimateOptions {
            estimators: kinds.to_vec(),
            ..EstimateOptions::default()
        };
        let report = estimate(&open(&path), &options).unwrap();
        for (v, kind) in per_kind.iter_mut().zip(kinds) {
            v.push(report.estimates[kind.name()]);
        }
    }
    let path = dir.path().join("log.parquet");
    Rows::from_episodes(&EPISODES).write(&path, 3);
    let mut options = BoundOptions::new(methods(
        "bootstrap:is,bootstrap:wis,bootstrap:pdis,bootstrap:pdwis",
    ));
    options.resamples = b;
    options.seed = seed;
    options.delta = delta;
    let report = bound(&open(&path), &options).unwrap();
    let full = estimate(
        &open(&path),
        &EstimateOptions {
            estimators: kinds.to_vec(),
            ..EstimateOptions::default()
        },
    )
    .unwrap();
    assert_eq!(rank(delta, b), 4);
    // PDWIS's resamples are multiplied in single precision (`ripe::bound::matrix`): within
    // (m + 2)·2⁻²⁴·2·L·max|r| of the f64 estimate, m = 5 episodes, L = 3 steps, |r| ≤ 5.
    let single = 7.0 * 2f64.powi(-24) * 2.0 * 3.0 * 5.0;
    for ((kind, mut direct), got) in kinds.iter().zip(per_kind).zip(&report.bounds) {
        direct.sort_by(f64::total_cmp);
        let want = direct[3];
        let slack = if *kind == EstimatorKind::Pdwis {
            single
        } else {
            0.0
        };
        let close = |x: f64, y: f64| (x - y).abs() <= slack + 1e-12 * y.abs().max(1.0);
        assert!(
            close(got.bound, want),
            "{kind}: engine {} vs direct {want}",
            got.bound
        );
        let est = full.estimates[kind.name()];
        assert!((got.estimate - est).abs() <= 1e-12 * est.abs().max(1.0));
        let d = got.distribution.unwrap();
        assert!(
            close(d.min, direct[0]) && close(d.max, direct[b - 1]),
            "{kind}: {d:?}"
        );
    }
    // The resamples differ, so the distribution has spread (the test has power).
    assert!(
        report
            .bounds
            .iter()
            .all(|r| r.distribution.unwrap().std > 0.0)
    );
}

fn gridworld_report(threads: usize, path: &Path, eval: &Path) -> BoundReport {
    let (_, policy) = PolicySpec::load(eval).unwrap();
    let mut options = BoundOptions::new(methods(
        "bootstrap:pdwis,bootstrap:wdr,bca:wis,bca:pdis,student-t:is",
    ));
    options.resamples = 300;
    options.seed = 5;
    options.two_sided = true;
    options.estimate.eval_policy = Some(policy);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| bound(&open(path), &options).unwrap())
}

#[test]
fn same_seed_same_bound_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (log, _, eval, _) = gridworld(dir.path(), "g", 300, 0.2, 9, 500);
    let one = gridworld_report(1, &log, &eval);
    let two = gridworld_report(2, &log, &eval);
    assert_eq!(one, two);
    for b in &one.bounds {
        let (lower, upper) = (b.lower.unwrap(), b.upper.unwrap());
        assert!(lower < b.estimate && b.estimate < upper, "{b:?}");
    }
}

#[test]
fn bootstrap_lower_bounds_cover_the_truth() {
    // K = 200 independent grid-world logs (seeds 3000..3200) of m = 100 episodes, δ = 0.1.
    // A method whose lower bound exceeds v(π_e) with probability δ exceeds it in
    // Binomial(200, 0.1) trials: mean 20, sd 4.24. The bootstrap only approximates δ
    // (Section 8.2), so the test allows 20 + 3 sd ≈ 32 errors, and at least 20 − 3 sd ≈ 8
    // for the percentile bootstrap of PDIS, which should be close to δ rather than far
    // below it. Hoeffding's bound, a true 1 − δ bound, may exceed the truth at most as
    // often. Seeds are fixed, so the test is deterministic.
    const K: u64 = 200;
    let delta = 0.1;
    let dir = tempfile::tempdir().unwrap();
    let trials: Vec<(BoundReport, f64)> = (0..K)
        .into_par_iter()
        .map(|k| {
            let (log, _, _, truth) =
                gridworld(dir.path(), &format!("c{k}"), 100, 0.2, 3000 + k, 1 << 20);
            let mut options = BoundOptions::new(methods(
                "bootstrap:pdis,bootstrap:wis,bca:pdis,student-t:pdis",
            ));
            options.resamples = 400;
            options.seed = k;
            options.delta = delta;
            (bound(&open(&log), &options).unwrap(), truth)
        })
        .collect();
    let truth = trials[0].1;
    assert!(trials.iter().all(|t| t.1 == truth));
    let max_errors = (K as f64 * delta + 3.0 * (K as f64 * delta * (1.0 - delta)).sqrt()) as usize;
    let min_errors = (K as f64 * delta - 3.0 * (K as f64 * delta * (1.0 - delta)).sqrt()) as usize;
    for (i, name) in [
        "bootstrap:pdis",
        "bootstrap:wis",
        "bca:pdis",
        "student-t:pdis",
    ]
    .iter()
    .enumerate()
    {
        let errors = trials
            .iter()
            .filter(|t| t.0.bounds[i].bound > truth)
            .count();
        eprintln!("{name}: {errors} of {K} lower bounds above v(π_e) = {truth}");
        assert_eq!(trials[0].0.bounds[i].method, *name);
        assert!(
            errors <= max_errors,
            "{name}: {errors} errors of {K}, more than {max_errors}"
        );
        if i == 0 {
            assert!(
                errors >= min_errors,
                "{name}: {errors} errors of {K}, fewer than {min_errors}"
            );
        }
    }
}

fn bound_json(args: &[&str]) -> Value {
    common::json_of("bound", args)
}

#[test]
fn cli_prints_one_object_or_a_list_and_is_thread_independent() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.parquet");
    Rows::from_episodes(&EPISODES).write(&path, 2);
    let log = path.to_str().unwrap();
    let one = bound_json(&[
        log,
        "--method",
        "bootstrap:pdwis",
        "--resamples",
        "100",
        "--seed",
        "3",
    ]);
    for key in ["method", "delta", "resamples", "estimate", "bound"] {
        assert!(one.get(key).is_some(), "{key} missing: {one}");
    }
    assert_eq!(one["method"], "bootstrap:pdwis");
    assert_eq!(one["resamples"], 100);
    let two_sided = |threads: &str| {
        bound_json(&[
            log,
            "--methods",
            "bootstrap:is,hoeffding:is",
            "--range",
            "-10,20",
            "--two-sided",
            "--threads",
            threads,
        ])
    };
    let two = two_sided("2");
    let bounds = two["bounds"].as_array().unwrap();
    assert_eq!(bounds.len(), 2);
    for b in bounds {
        assert!(
            b["lower"].as_f64().unwrap() <= b["upper"].as_f64().unwrap(),
            "{b}"
        );
        assert_eq!(b["lower"], b["bound"]);
    }
    assert_eq!(two_sided("1"), two);
}

#[test]
fn usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.parquet");
    Rows::from_episodes(&EPISODES).write(&path, 2);
    let log = path.to_str().unwrap();
    for (args, says) in [
        (vec!["--method", "hoeffding:is"], "--range"),
        (
            vec!["--method", "bernstein:pdis", "--range", "0,1"],
            "outside --range",
        ),
        (vec!["--method", "bootstrap:nope"], "unknown estimator"),
        (vec!["--method", "bca"], "name the estimator"),
        (vec!["--method", "bootstrap:dr"], "eval-policy"),
        (
            vec!["--method", "bootstrap:is", "--delta", "1.5"],
            "--delta",
        ),
        (vec![], "--method"),
    ] {
        let out = ripe().arg("bound").arg(log).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
}

#[test]
fn mb_bootstrap_rebuilds_the_model_on_every_resample() {
    // Algorithm 7: every resample's estimate is `ripe estimate`'s mb on the resampled log,
    // its model built from those episodes alone; the bound is the l-th smallest, l = ⌊δ b⌋.
    let (b, seed, delta) = (40usize, 5u64, 0.1);
    let dir = tempfile::tempdir().unwrap();
    let pi =
        ripe::policy::TabularPolicy::from_rows(&[vec![0.9, 0.1], vec![0.8, 0.2], vec![0.3, 0.7]])
            .unwrap();
    let options = EstimateOptions {
        estimators: vec![EstimatorKind::Mb],
        eval_policy: Some(pi),
        horizon: Some(3),
        ..EstimateOptions::default()
    };
    let mut direct: Vec<f64> = (0..b as u64)
        .map(|k| {
            let draws = resample(seed, k, EPISODES.len() as u32);
            let episodes: Vec<&[Step]> = draws.iter().map(|&j| EPISODES[j as usize]).collect();
            let path = dir.path().join(format!("m{k}.parquet"));
            Rows::from_episodes(&episodes).write(&path, 2);
            estimate(&open(&path), &options).unwrap().estimates["mb"]
        })
        .collect();
    direct.sort_by(f64::total_cmp);
    let path = dir.path().join("log.parquet");
    Rows::from_episodes(&EPISODES).write(&path, 3);
    let mut bound_options = BoundOptions::new(methods("mb-bootstrap"));
    bound_options.estimate = options.clone();
    bound_options.resamples = b;
    bound_options.seed = seed;
    bound_options.delta = delta;
    let report = bound(&open(&path), &bound_options).unwrap();
    let got = &report.bounds[0];
    assert_eq!(got.method, "bootstrap:mb");
    assert!(
        (got.bound - direct[rank(delta, b) - 1]).abs() < 1e-12,
        "{got:?} vs {direct:?}"
    );
    let full = estimate(&open(&path), &options).unwrap().estimates["mb"];
    assert!((got.estimate - full).abs() < 1e-12);
    assert!(got.distribution.unwrap().std > 0.0);
}

#[test]
fn mb_bootstrap_covers_the_truth_on_the_tabular_grid_world() {
    // As the coverage test above, for MB-BOOTSTRAP: 200 slippery grid-world logs of m = 100,
    // δ = 0.1, at most 20 + 3 sd ≈ 32 lower bounds above v(π_e).
    const K: u64 = 200;
    let delta = 0.1;
    let dir = tempfile::tempdir().unwrap();
    let errors = (0..K)
        .into_par_iter()
        .filter(|&k| {
            let (log, _, eval, truth) =
                gridworld(dir.path(), &format!("mb{k}"), 100, 0.2, 5000 + k, 1 << 20);
            let (_, pi) = PolicySpec::load(&eval).unwrap();
            let mut options = BoundOptions::new(methods("mb-bootstrap"));
            options.estimate.eval_policy = Some(pi);
            options.resamples = 400;
            options.seed = k;
            options.delta = delta;
            bound(&open(&log), &options).unwrap().bounds[0].bound > truth
        })
        .count();
    eprintln!("mb-bootstrap: {errors} of {K} lower bounds above v(π_e)");
    assert!(errors <= 32, "{errors} errors of {K}");
}

#[test]
fn ctrl_c_stops_the_bootstrap_cleanly() {
    // 10⁸ resamples of the 300-episode sample would run for minutes; SIGINT after a second
    // stops it between resamples: exit 130, "interrupted", nothing on stdout.
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_ripe"))
        .args([
            "bound",
            "sample_data/gridworld-slippery.parquet",
            "--method",
            "bootstrap:pdis",
            "--eval-policy",
            "sample_data/gridworld-slippery.eval_policy.json",
            "--resamples",
            "100000000",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert!(out.stdout.is_empty());
}
