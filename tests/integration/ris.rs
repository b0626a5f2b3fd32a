//! Regression importance sampling end to end: `--weights ris:N`, `--behavior-policy` and
//! `ripe fit-behavior` against hand computations, exactness on a deterministic bandit
//! (Section 5.2.1), usage and data errors, and consistency on generated grid worlds.

use crate::common;

use std::path::Path;

use common::{Rows, Step, gridworld, ripe, write_batches};
use rayon::prelude::*;
use ripe::estimate::{Behavior, EstimateOptions, estimate};
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::PolicySpec;
use ripe::ris::{BehaviorClass, Window};
use serde_json::Value;

fn p(path: &Path) -> String {
    path.display().to_string()
}

fn estimate_json(args: &[String]) -> Value {
    common::json_of("estimate", args)
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// A one-step bandit log: arm a pays a + 1 deterministically; π_b uniform over 4 arms
/// (logged), π_e = (0.1, 0.2, 0.3, 0.4) (the eval_prob column). The arms were pulled
/// 5, 3, 8 and 4 times, far from π_b's expected 5 each.
fn bandit(path: &Path) -> f64 {
    let pe = [0.1, 0.2, 0.3, 0.4];
    let pulls = [5, 3, 8, 4];
    let mut episodes: Vec<Vec<Step>> = Vec::new();
    for (a, &n) in pulls.iter().enumerate() {
        for _ in 0..n {
            episodes.push(vec![(0, a as i64, a as f64 + 1.0, 0.25, pe[a])]);
        }
    }
    let refs: Vec<&[Step]> = episodes.iter().map(|e| e.as_slice()).collect();
    Rows::from_episodes(&refs).write(path, 7);
    (0..4).map(|a| pe[a] * (a as f64 + 1.0)).sum()
}

#[test]
fn ris_is_exact_on_a_deterministic_bandit_with_every_arm_observed() {
    // Section 5.2.1 (footnote 12): with deterministic rewards and every outcome observed,
    // RIS(L−1) = RIS(0) here (L = 1) returns v(π_e) exactly; OIS does not.
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("bandit.parquet");
    let truth = bandit(&log);
    let ris = estimate_json(&args(&[
        &p(&log),
        "--weights",
        "ris:0",
        "--estimators",
        "is,wis,pdis,pdwis",
    ]));
    for name in ["is", "wis", "pdis", "pdwis"] {
        let v = ris["estimates"][name].as_f64().unwrap();
        assert!((v - truth).abs() < 1e-12, "{name}: {v} vs {truth}");
    }
    let full = estimate_json(&args(&[
        &p(&log),
        "--weights",
        "ris:full",
        "--estimators",
        "is",
    ]));
    assert!((full["estimates"]["is"].as_f64().unwrap() - truth).abs() < 1e-12);
    let ois = estimate_json(&args(&[&p(&log), "--estimators", "is"]));
    let v = ois["estimates"]["is"].as_f64().unwrap();
    // OIS: (1/20) Σ 4 π_e(a) r(a) c(a) = (0.4·5 + 1.6·3 + 3.6·8 + 6.4·4) / 20 = 3.06.
    assert!((v - 3.06).abs() < 1e-12, "{v}");
    assert!((v - truth).abs() > 0.05);
    assert_eq!(ris["input"]["behavior_source"], "ris:0 fitted on this log");
    let fit = &ris["diagnostics"]["behavior_fit"];
    assert_eq!(fit["class"], "counts");
    assert_eq!(fit["contexts"], 1);
    assert_eq!(fit["pairs"], 4);
}

#[test]
fn ris_needs_no_behavior_prob_column() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("bandit.parquet");
    let truth = bandit(&full);
    // The same log without behavior_prob.
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
        std::fs::File::open(&full).unwrap(),
    )
    .unwrap()
    .build()
    .unwrap();
    let batches: Vec<_> = reader
        .map(|b| {
            let b = b.unwrap();
            let keep: Vec<usize> = (0..b.num_columns())
                .filter(|&i| b.schema().field(i).name() != "behavior_prob")
                .collect();
            b.project(&keep).unwrap()
        })
        .collect();
    let log = dir.path().join("no_pb.parquet");
    write_batches(&log, &batches, 1000, &[]);
    let r = estimate_json(&args(&[&p(&log), "--weights", "ris", "--estimators", "is"]));
    assert!((r["estimates"]["is"].as_f64().unwrap() - truth).abs() < 1e-12);
    // OIS on it is the data error it is, naming the file and the column.
    let out = ripe()
        .args(["estimate", &p(&log), "--estimators", "is"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("behavior_prob") && err.contains("no_pb.parquet"),
        "{err}"
    );
}

#[test]
fn fit_behavior_writes_the_policy_ris0_uses() {
    let dir = tempfile::tempdir().unwrap();
    let (log, _, eval, _) = gridworld(dir.path(), "g", 300, 0.1, 5, 100);
    let pi_d = dir.path().join("pi_d.json");
    let out = ripe()
        .args(["fit-behavior", &p(&log), "-o", &p(&pi_d)])
        .output()
        .unwrap();
    common::assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("log-likelihood"), "{text}");
    let (spec, table) = PolicySpec::load(&pi_d).unwrap();
    assert_eq!(spec.kind(), "tabular");
    assert_eq!(table.num_actions(), 4);
    // π_D as a file gives the same weights, so the same estimates, as ris:0 in place.
    let base = args(&[
        &p(&log),
        "--eval-policy",
        &p(&eval),
        "--estimators",
        "is,wis,pdis,pdwis,dr,wdr",
    ]);
    let mut a = base.clone();
    a.extend(args(&["--weights", "ris:0"]));
    let ris = estimate_json(&a);
    let mut b = base.clone();
    b.extend(args(&["--behavior-policy", &p(&pi_d)]));
    let file = estimate_json(&b);
    assert_eq!(ris["estimates"], file["estimates"]);
    // And they differ from OIS.
    let ois = estimate_json(&base);
    assert_ne!(ris["estimates"]["is"], ois["estimates"]["is"]);
    // Same bytes on 1 and 2 threads.
    let one = ripe()
        .args(["--threads", "1", "estimate"])
        .args(&a)
        .args(["--format", "json"])
        .output()
        .unwrap();
    let two = ripe()
        .args(["--threads", "2", "estimate"])
        .args(&a)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert_eq!(one.stdout, two.stdout);
}

#[test]
fn independent_estimate_needs_smoothing() {
    // π_D fitted on one log, used on another (Section 5.5.2.1): without smoothing a pair
    // the other log never saw gets probability 0, a data error naming the step; with
    // Laplace smoothing every weight is finite.
    let dir = tempfile::tempdir().unwrap();
    let (train, _, eval, _) = gridworld(dir.path(), "train", 3, 0.0, 1, 100);
    let (test, _, _, _) = gridworld(dir.path(), "test", 200, 0.2, 2, 100);
    let raw = dir.path().join("raw.json");
    let smooth = dir.path().join("smooth.json");
    ripe()
        .args(["fit-behavior", &p(&train), "-o", &p(&raw)])
        .assert()
        .success();
    ripe()
        .args([
            "fit-behavior",
            &p(&train),
            "-o",
            &p(&smooth),
            "--smoothing",
            "1",
            "--num-actions",
            "4",
        ])
        .assert()
        .success();
    let out = ripe()
        .args([
            "estimate",
            &p(&test),
            "--eval-policy",
            &p(&eval),
            "--behavior-policy",
            &p(&raw),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("test.parquet") && err.contains("row") && err.contains("episode"),
        "{err}"
    );
    assert!(err.contains("probability 0"), "{err}");
    let r = estimate_json(&args(&[
        &p(&test),
        "--eval-policy",
        &p(&eval),
        "--behavior-policy",
        &p(&smooth),
    ]));
    assert!(r["estimates"]["is"].as_f64().unwrap().is_finite());
    // Extra-data: fit on both logs.
    let both = dir.path().join("both.json");
    ripe()
        .args([
            "fit-behavior",
            &p(&train),
            &p(&test),
            "-o",
            &p(&both),
            "--smoothing",
            "1",
        ])
        .assert()
        .success();
    let r = estimate_json(&args(&[
        &p(&test),
        "--eval-policy",
        &p(&eval),
        "--behavior-policy",
        &p(&both),
    ]));
    assert!(r["estimates"]["is"].as_f64().unwrap().is_finite());
}

#[test]
fn usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("bandit.parquet");
    bandit(&log);
    let pi = dir.path().join("pi.json");
    ripe()
        .args(["fit-behavior", &p(&log), "-o", &p(&pi)])
        .assert()
        .success();
    for (extra, needle) in [
        (vec!["--weights", "ris:x"], "unknown weights"),
        (vec!["--weights", "bogus"], "unknown weights"),
        (
            vec!["--weights", "ris", "--behavior-model", "tree"],
            "unknown behavior model",
        ),
        (
            vec!["--weights", "ris:1", "--behavior-model", "linear:2"],
            "linear",
        ),
        (
            vec!["--weights", "ris", "--behavior-policy", &p(&pi)],
            "give one",
        ),
    ] {
        let out = ripe()
            .args(["estimate", &p(&log)])
            .args(&extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            matches!(out.status.code(), Some(2)) && err.contains(needle),
            "{extra:?}: {:?} {err}",
            out.status.code()
        );
        assert!(out.stdout.is_empty());
    }
    // n > 0 is no policy over states.
    let out = ripe()
        .args([
            "fit-behavior",
            &p(&log),
            "-o",
            &p(&dir.path().join("x.json")),
            "--n",
            "2",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.path().join("x.json").exists());
}

#[test]
fn linear_gaussian_ris_on_real_actions() {
    // The bundled LDS log (real states and actions, eval_prob logged): RIS fits π_D by
    // least squares on degree-2 features; its σ̂ is near π_b's 0.6 and the estimates are
    // finite, and fit-behavior writes the same class.
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_data/lds.parquet");
    let r = estimate_json(&args(&[
        &p(&log),
        "--weights",
        "ris:0",
        "--estimators",
        "is,wis,pdis",
    ]));
    let fit = &r["diagnostics"]["behavior_fit"];
    assert_eq!(fit["class"], "linear");
    for s in fit["std"].as_array().unwrap() {
        let s = s.as_f64().unwrap();
        assert!((s - 0.6).abs() < 0.03, "σ̂ = {s}");
    }
    for name in ["is", "wis", "pdis"] {
        assert!(r["estimates"][name].as_f64().unwrap().is_finite());
    }
    let dir = tempfile::tempdir().unwrap();
    let pi = dir.path().join("lds_pi_d.json");
    ripe()
        .args(["fit-behavior", &p(&log), "-o", &p(&pi)])
        .assert()
        .success();
    let spec = PolicySpec::read(&pi).unwrap();
    assert_eq!(spec.kind(), "gaussian_linear");
    // π_D from the file reproduces the in-place RIS estimate.
    let f = estimate_json(&args(&[
        &p(&log),
        "--behavior-policy",
        &p(&pi),
        "--estimators",
        "is,wis,pdis",
    ]));
    for name in ["is", "wis", "pdis"] {
        let (a, b) = (
            r["estimates"][name].as_f64().unwrap(),
            f["estimates"][name].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1.0),
            "{name}: {a} vs {b}"
        );
    }
}

/// Squared errors of RIS(n) IS and PDIS over `k` grid-world datasets of `m` episodes.
fn squared_errors(dir: &Path, n: usize, m: u64, k: u64) -> (Vec<f64>, Vec<f64>) {
    let runs: Vec<(f64, f64)> = (0..k)
        .into_par_iter()
        .map(|i| {
            let (log, _, eval, truth) =
                gridworld(dir, &format!("n{n}m{m}k{i}"), m, 0.2, 7000 + i, 1 << 20);
            let (_, policy) = PolicySpec::load(&eval).unwrap();
            let log = LogSet::open(&[log], ColumnMap::new(), Needs::all()).unwrap();
            let options = EstimateOptions {
                eval_policy: Some(policy),
                estimators: vec![
                    ripe::estimators::EstimatorKind::Is,
                    ripe::estimators::EstimatorKind::Pdis,
                ],
                behavior: Behavior::Ris {
                    window: Window::Steps(n),
                    class: BehaviorClass::Counts,
                },
                ..EstimateOptions::default()
            };
            let r = estimate(&log, &options).unwrap();
            (
                (r.estimates["is"] - truth).powi(2),
                (r.estimates["pdis"] - truth).powi(2),
            )
        })
        .collect();
    runs.into_iter().unzip()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

#[test]
fn ris_is_consistent_its_error_shrinks_with_data() {
    // Proposition 5.1: RIS(n) with a consistent π_D is consistent. On the slippery grid
    // world the MSE of a consistent estimator with O(1/m) variance falls ~16× from m = 100
    // to m = 1600; we require more than 4× for RIS(0) and RIS(1), over 40 datasets each.
    let dir = tempfile::tempdir().unwrap();
    for n in [0, 1] {
        let (small_is, small_pdis) = squared_errors(dir.path(), n, 100, 40);
        let (big_is, big_pdis) = squared_errors(dir.path(), n, 1600, 40);
        for (name, small, big) in [("is", &small_is, &big_is), ("pdis", &small_pdis, &big_pdis)] {
            let (s, b) = (mean(small), mean(big));
            eprintln!("RIS({n}) {name}: MSE {s:.4} at m = 100, {b:.4} at m = 1600");
            assert!(
                b < s / 4.0,
                "RIS({n}) {name}: MSE {s} at m = 100, {b} at m = 1600"
            );
        }
    }
}

/// Collects π_D of every step, in row order.
struct ProbsOf<'a>(&'a dyn ripe::weights::BehaviorModel, &'a LogSet);

impl ripe::io::Visitor for ProbsOf<'_> {
    type State = Vec<((usize, u64), Vec<f64>)>;

    fn init(&self) -> Self::State {
        Vec::new()
    }

    fn visit(
        &self,
        state: &mut Self::State,
        episodes: &ripe::io::Episodes<'_>,
    ) -> ripe::Result<()> {
        let mut out = Vec::new();
        self.0.probs(episodes, self.1, &mut out)?;
        state.push(((episodes.steps.file, episodes.steps.first_row), out));
        Ok(())
    }

    fn merge(&self, into: &mut Self::State, mut other: Self::State) {
        into.append(&mut other);
    }
}

#[test]
fn counting_windows_by_hash_maps_or_by_sorting_gives_the_same_pi_d() {
    use ripe::ris::fit::{FitOptions, FittedBehavior, fit};
    let dir = tempfile::tempdir().unwrap();
    let (a, ..) = gridworld(dir.path(), "a", 300, 0.2, 5, 500);
    let (b, ..) = gridworld(dir.path(), "b", 200, 0.2, 6, 700);
    let log = LogSet::open(&[a, b], ColumnMap::new(), Needs::all()).unwrap();
    let scan_options = ripe::io::ScanOptions {
        needs: ripe::ris::fit::fit_needs(),
        batch_size: 300,
        horizon: None,
    };
    let fitted = |n: usize, hashed_windows: usize, sort_memory: u64| {
        let options = FitOptions {
            window: Window::Steps(n),
            batch_size: 300,
            hashed_windows,
            sort_memory,
            ..FitOptions::default()
        };
        let (behavior, _) = fit(&log, &options).unwrap();
        let (mut probs, _) =
            ripe::io::scan(&log, &scan_options, &ProbsOf(behavior.model(), &log)).unwrap();
        probs.sort_by_key(|(at, _)| *at);
        let probs: Vec<f64> = probs.into_iter().flat_map(|(_, p)| p).collect();
        (behavior, probs)
    };
    for n in [1, 3, 8] {
        let (hashed, want) = fitted(n, usize::MAX, u64::MAX);
        assert!(matches!(hashed, FittedBehavior::Counts(_)));
        // Sorting from the start, after outgrowing 10 windows, and not at all within a
        // memory budget too small for the log.
        for (windows, memory, sorts) in [(0, u64::MAX, true), (10, u64::MAX, true), (0, 1, false)] {
            let (behavior, got) = fitted(n, windows, memory);
            assert_eq!(
                matches!(behavior, FittedBehavior::Sorted(_)),
                sorts,
                "n = {n}"
            );
            assert_eq!(got, want, "n = {n}");
            let (s, w) = (behavior.summary(), hashed.summary());
            assert_eq!(s.steps(), w.steps());
            assert!(
                (s.log_likelihood() - w.log_likelihood()).abs() < 1e-6 * w.log_likelihood().abs()
            );
        }
    }
    // A π_D fitted step by step refuses another log.
    let (sorted, _) = fitted(3, 0, u64::MAX);
    let other = LogSet::open(
        &[dir.path().join("a.parquet")],
        ColumnMap::new(),
        Needs::all(),
    )
    .unwrap();
    let err = ripe::io::scan(&other, &scan_options, &ProbsOf(sorted.model(), &other));
    assert!(err.is_err());
}
