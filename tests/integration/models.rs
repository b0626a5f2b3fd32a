//! Regression models on a continuous log (Cliff World, Section 8.4.1): DR, WDR and MB with the
//! `lr` model land within a few standard errors of the true value; MB-BOOTSTRAP covers it at
//! the rate δ promises, Monte Carlo noise included; MB-BOOTSTRAP and WDR-BOOTSTRAP give the
//! same bits on 1 and 2 threads; the command line runs them.

use crate::common;

use std::path::Path;
use std::process::Command;

use rayon::prelude::*;
use ripe::bound::{BoundOptions, Method, bound};
use ripe::domains::catalog::{Domain, DomainOptions, PolicyOverrides, generate_domain};
use ripe::domains::generate::GenerateOptions;
use ripe::estimate::{EstimateOptions, estimate};
use ripe::estimators::EstimatorKind;
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::models::{Basis, ModelClass, ModelOptions};
use ripe::policy::PolicySpec;

const LOG: &str = "sample_data/cliff-world.parquet";
const EVAL: &str = "sample_data/cliff-world.eval_policy.json";

fn open() -> LogSet {
    LogSet::open(&[Path::new(LOG)], ColumnMap::new(), Needs::all()).unwrap()
}

fn model(basis: Basis) -> ModelOptions {
    ModelOptions {
        class: ModelClass::Regression(basis),
        eval_policy: Some(PolicySpec::read(Path::new(EVAL)).unwrap()),
        ..ModelOptions::default()
    }
}

fn bound_options(methods: &str, basis: Basis, resamples: usize) -> BoundOptions {
    let mut options = BoundOptions::new(Method::parse_list(methods).unwrap());
    options.resamples = resamples;
    options.seed = 7;
    options.estimate.model = model(basis);
    options
}

#[test]
fn dr_wdr_mb_with_the_linear_model_land_near_the_truth() {
    let log = open();
    let truth = log
        .metadata
        .true_value
        .expect("the generator wrote ripe.true_value");
    let options = EstimateOptions {
        estimators: vec![EstimatorKind::Dr, EstimatorKind::Wdr, EstimatorKind::Mb],
        model: model(Basis::Linear),
        ..EstimateOptions::default()
    };
    let report = estimate(&log, &options).unwrap();
    assert!(report.diagnostics.unavailable.is_empty(), "{report:?}");
    // DR is a mean of per-episode terms: its standard error is the report's.
    let dr = report.estimates["dr"];
    let se = report.diagnostics.std_errors["dr"];
    assert!(
        (dr - truth).abs() < 4.0 * se,
        "DR {dr} ± {se}, truth {truth}"
    );
    // WDR and MB have no closed-form standard error: the bootstrap's spread stands in for it
    // (b = 200 resamples estimate the standard deviation within about 10%).
    let bounds = bound(
        &log,
        &bound_options("wdr-bootstrap,mb-bootstrap", Basis::Linear, 200),
    )
    .unwrap();
    for (name, b) in ["wdr", "mb"].iter().zip(&bounds.bounds) {
        let sd = b.distribution.unwrap().std;
        let est = report.estimates[*name];
        assert!(
            (est - truth).abs() < 4.0 * sd,
            "{name} {est} ± {sd}, truth {truth}"
        );
        // The lower bound is below the estimate.
        assert!(b.bound < b.estimate, "{b:?}");
    }
}

#[test]
fn mb_bootstrap_with_few_rollouts_still_covers_the_truth() {
    // 200 Cliff World logs of m = 50, R = 32 model episodes per v̂ (a Monte Carlo standard
    // error of about 4, more than the models' spread), b = 200, δ = 0.05: at most
    // 2δ·K = 20 lower bounds above v(π_e). The binomial noise at δ (sd 3.1) leaves room for
    // the percentile bootstrap's own small-sample excess (16 here). Rolling every resample
    // out on the estimate's streams without drawing returns leaves the rollouts' error out of
    // the spread: 46 of these 200 were then above v(π_e).
    const K: u64 = 200;
    let dir = tempfile::tempdir().unwrap();
    let log = |k: u64, truth_episodes: u64| {
        let options = GenerateOptions {
            episodes: 50,
            seed: 9000 + k,
            ..GenerateOptions::default()
        };
        let out = dir.path().join(format!("cliff{k}.parquet"));
        let domain = DomainOptions::default();
        generate_domain(
            Domain::CliffWorld,
            &domain,
            PolicyOverrides::default(),
            truth_episodes,
            &options,
            &out,
        )
        .unwrap()
    };
    // 4·10⁵ rollouts: the truth within 0.04 (one standard error).
    let truth = log(0, 400_000).true_value;
    let errors = (0..K)
        .into_par_iter()
        .filter(|&k| {
            let summary = log(k, 2);
            let mut options = bound_options("mb-bootstrap", Basis::Linear, 200);
            options.seed = k;
            options.estimate.model.rollouts = 32;
            options.estimate.model.seed = k;
            options.estimate.model.eval_policy =
                Some(PolicySpec::read(&summary.eval_policy).unwrap());
            let set = LogSet::open(&[&summary.log], ColumnMap::new(), Needs::all()).unwrap();
            bound(&set, &options).unwrap().bounds[0].bound > truth
        })
        .count();
    eprintln!("mb-bootstrap (lr, R = 32): {errors} of {K} lower bounds above v(π_e) = {truth}");
    assert!(errors <= 20, "{errors} errors of {K}");
}

#[test]
fn the_polynomial_model_biases_mb() {
    // pr's model class excludes the linear dynamics: its MB is far off (Section 8.4.2.2).
    let log = open();
    let truth = log.metadata.true_value.unwrap();
    let options = EstimateOptions {
        estimators: vec![EstimatorKind::Wdr, EstimatorKind::Mb],
        model: model(Basis::Polynomial),
        ..EstimateOptions::default()
    };
    let report = estimate(&log, &options).unwrap();
    let (wdr, mb) = (report.estimates["wdr"], report.estimates["mb"]);
    assert!(mb.is_finite() && wdr.is_finite());
    assert!((mb - truth).abs() > 100.0, "MB^PR {mb}, truth {truth}");
}

#[test]
fn same_seed_same_bits_on_one_and_two_threads() {
    let log = open();
    let options = bound_options("mb-bootstrap,wdr-bootstrap", Basis::Linear, 20);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| bound(&log, &options).unwrap())
    };
    let (one, two) = (run(1), run(2));
    for (a, b) in one.bounds.iter().zip(&two.bounds) {
        assert_eq!(a.estimate.to_bits(), b.estimate.to_bits());
        assert_eq!(a.bound.to_bits(), b.bound.to_bits());
    }
}

#[test]
fn cli_estimate_and_bound_with_a_regression_model() {
    let ripe = env!("CARGO_BIN_EXE_ripe");
    let out = Command::new(ripe)
        .args([
            "estimate",
            LOG,
            "--eval-policy",
            EVAL,
            "--estimators",
            "dr,mb",
        ])
        .args(["--model", "lr", "--format", "json"])
        .output()
        .unwrap();
    common::assert_success(&out);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(json["estimates"]["mb"].is_f64(), "{json}");
    assert!(
        json["diagnostics"]["model"]
            .as_str()
            .unwrap()
            .starts_with("lr regression")
    );
    let out = Command::new(ripe)
        .args([
            "bound",
            LOG,
            "--eval-policy",
            EVAL,
            "--method",
            "mb-bootstrap",
        ])
        .args(["--model", "pr", "--resamples", "10", "--rollouts", "32"])
        .output()
        .unwrap();
    common::assert_success(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("bootstrap:mb"));
    // A model name that does not exist is a usage error (exit 2).
    let out = Command::new(ripe)
        .args(["estimate", LOG, "--eval-policy", EVAL, "--model", "nn"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
