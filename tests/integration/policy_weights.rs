//! π_e given as a policy file of any kind (linear softmax, Gaussian, network) for the weights of
//! `ripe estimate`, `ripe bound` and `ripe weights`: evaluated at every logged (S_t, A_t), with
//! no `eval_prob` column needed.

use crate::common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use common::{assert_success, json_of, ripe};
use ripe::io::Values;
use ripe::io::write::{ParquetSink, WriteOptions, steps_to_batch, trajectory_schema};
use serde_json::Value;
use tempfile::TempDir;

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// The standard normal density.
fn phi(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (2.0 * PI).sqrt()
}

/// A Gaussian π_e with mean 1 + 2s and σ = 1 on one real state and action.
const GAUSSIAN: &str = r#"{ "kind": "gaussian_linear", "features": { "kind": "identity", "dim": 1 },
    "weights": [[1.0, 2.0]], "log_std": [0.0] }"#;

/// Two episodes with real states and actions: (s, a, r, π_b) = (0.5, 2, 1, 0.5),
/// (0, 0, 1, 0.25) | (1, 3, 2, 0.4).
fn tiny_log(dir: &Path) -> PathBuf {
    let steps = ripe::io::Steps {
        file: 0,
        first_row: 0,
        episode: vec![0, 0, 1],
        step: vec![0, 1, 0],
        reward: vec![1.0, 1.0, 2.0],
        state: Some(Values::Vector {
            dim: 1,
            data: vec![0.5, 0.0, 1.0],
        }),
        action: Some(Values::Vector {
            dim: 1,
            data: vec![2.0, 0.0, 3.0],
        }),
        behavior_prob: Some(vec![0.5, 0.25, 0.4]),
        eval_prob: None,
        terminal: Some(vec![false, true, true]),
    };
    let path = dir.join("tiny.parquet");
    let schema = Arc::new(trajectory_schema(&steps));
    let mut sink = ParquetSink::create(&path, schema, &WriteOptions::default()).unwrap();
    sink.write(&steps_to_batch(steps).unwrap()).unwrap();
    sink.finish().unwrap();
    path
}

fn write_policy(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn estimates(report: &Value) -> &serde_json::Map<String, Value> {
    report["estimates"].as_object().unwrap()
}

#[test]
fn a_gaussian_policy_file_gives_the_hand_computed_weights() {
    let dir = TempDir::new().unwrap();
    let log = tiny_log(dir.path());
    let policy = write_policy(dir.path(), "pi_e.json", GAUSSIAN);
    // π_e(a|s) = φ(a − 1 − 2s): φ(0), φ(−1) | φ(0).
    let ratio = [phi(0.0) / 0.5, phi(-1.0) / 0.25, phi(0.0) / 0.4];
    let rho = [ratio[0], ratio[0] * ratio[1], ratio[2]];
    let is = (rho[1] * 2.0 + rho[2] * 2.0) / 2.0;
    let pdis = (rho[0] + rho[1] + 2.0 * rho[2]) / 2.0;
    let wis = (rho[1] * 2.0 + rho[2] * 2.0) / (rho[1] + rho[2]);
    let report = json_of(
        "estimate",
        &[
            p(&log),
            "--eval-policy".into(),
            p(&policy),
            "--estimators".into(),
            "is,wis,pdis".into(),
        ],
    );
    let got = estimates(&report);
    for (name, want) in [("is", is), ("wis", wis), ("pdis", pdis)] {
        let v = got[name].as_f64().unwrap();
        assert!((v - want).abs() < 1e-12, "{name}: {v} vs {want}");
    }
    assert_eq!(
        report["input"]["eval_source"],
        "policy file (gaussian_linear)"
    );

    // `ripe weights` writes the same π_e and ρ.
    let out = dir.path().join("w.parquet");
    let run = ripe()
        .args([
            "weights",
            &p(&log),
            "--eval-policy",
            &p(&policy),
            "-o",
            &p(&out),
        ])
        .output()
        .unwrap();
    assert_success(&run);
    let col = |name: &str| float_column(&out, name);
    assert_eq!(col("eval_prob").len(), 3);
    for (got, want) in col("eval_prob").iter().zip([phi(0.0), phi(-1.0), phi(0.0)]) {
        assert!((got - want).abs() < 1e-15, "{got} vs {want}");
    }
    for (got, want) in col("rho").iter().zip(rho) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
}

/// The float64 column `name` of the Parquet file at `path`.
fn float_column(path: &Path, name: &str) -> Vec<f64> {
    let file = std::fs::File::open(path).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    reader
        .flat_map(|b| {
            let b = b.unwrap();
            b.column_by_name(name)
                .unwrap()
                .as_any()
                .downcast_ref::<arrow_array::Float64Array>()
                .unwrap()
                .values()
                .to_vec()
        })
        .collect()
}

/// `ripe generate DOMAIN` into `dir/NAME.parquet`, with or without eval_prob.
fn generate(dir: &Path, domain: &str, name: &str, eval_prob: bool) -> PathBuf {
    let log = dir.join(format!("{name}.parquet"));
    let mut cmd = ripe();
    cmd.args(["generate", domain, "--episodes", "300", "--seed", "5"])
        .args(["--truth-episodes", "2000", "-o", &p(&log)]);
    if !eval_prob {
        cmd.arg("--no-eval-prob");
    }
    assert_success(&cmd.output().unwrap());
    log
}

/// On logs `ripe generate` wrote with and without `eval_prob`, the policy file gives the
/// IS family's estimates of the logged column — for a linear softmax over discrete actions,
/// a Gaussian with polynomial features and a Gaussian network.
#[test]
fn the_policy_file_gives_the_estimates_of_the_logged_eval_prob() {
    let dir = TempDir::new().unwrap();
    for domain in ["cartpole", "lds", "acrobot"] {
        let with = generate(dir.path(), domain, &format!("{domain}-with"), true);
        let without = generate(dir.path(), domain, &format!("{domain}-without"), false);
        let policy = dir
            .path()
            .join(format!("{domain}-without.eval_policy.json"));
        let list = "is,wis,pdis,pdwis";
        let column = json_of("estimate", &[p(&with), "--estimators".into(), list.into()]);
        let file = json_of(
            "estimate",
            &[
                p(&without),
                "--eval-policy".into(),
                p(&policy),
                "--estimators".into(),
                list.into(),
            ],
        );
        assert_eq!(column["input"]["eval_source"], "eval_prob column");
        for name in list.split(',') {
            let (a, b) = (
                estimates(&column)[name].as_f64().unwrap(),
                estimates(&file)[name].as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                "{domain} {name}: column {a}, policy file {b}"
            );
        }
        // And the bound on the same log from the file.
        let bound = json_of(
            "bound",
            &[
                p(&without),
                "--eval-policy".into(),
                p(&policy),
                "--method".into(),
                "bootstrap:pdis".into(),
                "--resamples".into(),
                "200".into(),
            ],
        );
        let bound_column = json_of(
            "bound",
            &[
                p(&with),
                "--method".into(),
                "bootstrap:pdis".into(),
                "--resamples".into(),
                "200".into(),
            ],
        );
        let (a, b) = (
            bound["bound"].as_f64().unwrap(),
            bound_column["bound"].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
            "{domain}: {a} vs {b}"
        );
    }
}

/// With the weights from the policy file, PDIS on an LDS log is within 4 standard errors of
/// v(π_e) (the log's Monte Carlo truth, with its own standard error).
#[test]
fn pdis_from_a_gaussian_policy_file_finds_the_truth() {
    let dir = TempDir::new().unwrap();
    let log = dir.path().join("lds.parquet");
    let out = ripe()
        .args(["generate", "lds", "--episodes", "3000", "--seed", "11"])
        .args([
            "--truth-episodes",
            "20000",
            "--no-eval-prob",
            "-o",
            &p(&log),
        ])
        .output()
        .unwrap();
    assert_success(&out);
    let policy = dir.path().join("lds.eval_policy.json");
    let report = json_of(
        "estimate",
        &[
            p(&log),
            "--eval-policy".into(),
            p(&policy),
            "--estimators".into(),
            "pdis,wis".into(),
        ],
    );
    let truth = report["diagnostics"]["true_value"].as_f64().unwrap();
    let truth_se: f64 = report["input"]["metadata"]["ripe.true_value_se"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap();
    let est = estimates(&report)["pdis"].as_f64().unwrap();
    let se = report["diagnostics"]["std_errors"]["pdis"]
        .as_f64()
        .unwrap();
    let z = (est - truth) / (se * se + truth_se * truth_se).sqrt();
    assert!(
        z.abs() < 4.0,
        "pdis {est} ± {se}, truth {truth} ± {truth_se}: z = {z}"
    );
}

/// A policy that cannot read the log's states gives π_e = NaN: a data error naming the file,
/// row, episode and column, and what to check.
#[test]
fn a_policy_of_the_wrong_shape_is_a_data_error() {
    let dir = TempDir::new().unwrap();
    let log = tiny_log(dir.path());
    let policy = write_policy(
        dir.path(),
        "wide.json",
        r#"{ "kind": "gaussian_linear", "features": { "kind": "identity", "dim": 3 },
            "weights": [[1.0, 2.0, 0.0, 0.0]], "log_std": [0.0] }"#,
    );
    let out = ripe()
        .args(["estimate", &p(&log), "--eval-policy", &p(&policy)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    for needle in [
        &p(&log),
        "row 0",
        "episode 0",
        "action",
        "NaN",
        "vectors of 1",
    ] {
        assert!(err.contains(needle), "{needle:?} missing from: {err}");
    }
    // An invalid tabular policy is still an error before any row is read.
    let bad = write_policy(
        dir.path(),
        "bad.json",
        r#"{"kind":"tabular","num_states":1,"num_actions":2,"probs":[[0.5,0.7]]}"#,
    );
    let out = ripe()
        .args(["estimate", &p(&log), "--eval-policy", &p(&bad)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("invalid policy"), "{err}");
}
