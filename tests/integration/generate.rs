//! `ripe generate` over every domain: on-policy logs agree with the truth, the shipped policy
//! files are what their recipes make, logs are the same bytes on 1 and 2 threads, and every
//! log goes straight into `ripe estimate`.

use crate::common;

use std::path::Path;

use common::ripe;
use ripe::domains::catalog::{self, Domain, DomainOptions, PolicyOverrides, write_policy_library};
use ripe::domains::generate::GenerateOptions;
use ripe::estimate::{EstimateOptions, estimate};
use ripe::estimators::EstimatorKind;
use ripe::io::{ColumnMap, LogSet, Needs};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// An on-policy log of `episodes` episodes (π_b = π_e = the domain's default π_e).
fn on_policy(
    domain: Domain,
    dir: &Path,
    episodes: u64,
) -> (ripe::domains::generate::GenerateSummary, f64, f64) {
    let (_, eval, _) = catalog::default_policies(domain, &DomainOptions::default()).unwrap();
    let overrides = PolicyOverrides {
        behavior: Some(eval.to_policy().unwrap()),
        eval: Some(eval.to_policy().unwrap()),
    };
    let options = GenerateOptions {
        episodes,
        seed: 11,
        ..GenerateOptions::default()
    };
    let out = dir.join(format!("{}.parquet", domain.name()));
    let summary = catalog::generate_domain(
        domain,
        &DomainOptions::default(),
        overrides,
        20_000,
        &options,
        &out,
    )
    .unwrap();
    let log = LogSet::open(&[&out], ColumnMap::new(), Needs::default()).unwrap();
    let report = estimate(
        &log,
        &EstimateOptions {
            estimators: vec![EstimatorKind::OnPolicyMc],
            ..Default::default()
        },
    )
    .unwrap();
    let mc = report.estimates["on_policy_mc"];
    let se = report
        .diagnostics
        .std_errors
        .get("on_policy_mc")
        .copied()
        .unwrap_or(0.0);
    (summary, mc, se)
}

#[test]
fn on_policy_monte_carlo_agrees_with_the_truth_in_every_domain() {
    // |MC − v| ≤ 4 sqrt(se_MC² + se_truth²): a 4-standard-error band of the difference of two
    // independent estimates (the truth's rollouts use another seed than the log's).
    let dir = tempfile::tempdir().unwrap();
    for domain in Domain::ALL {
        let (summary, mc, se) = on_policy(domain, dir.path(), 300);
        let se_truth = summary.true_value_se.unwrap_or(0.0);
        let band = 4.0 * (se * se + se_truth * se_truth).sqrt() + 1e-9;
        assert!(
            (mc - summary.true_value).abs() <= band,
            "{}: on-policy MC {mc} ± {se}, truth {} ± {se_truth}",
            domain.name(),
            summary.true_value
        );
        assert_eq!(
            summary.true_value_se.is_none(),
            domain.is_tabular(),
            "{}",
            domain.name()
        );
    }
}

#[test]
fn every_default_log_goes_into_estimate() {
    let dir = tempfile::tempdir().unwrap();
    for domain in Domain::ALL {
        let out = dir.path().join(format!("{}.parquet", domain.name()));
        let options = GenerateOptions {
            episodes: 40,
            seed: 3,
            ..GenerateOptions::default()
        };
        catalog::generate_domain(
            domain,
            &DomainOptions::default(),
            PolicyOverrides::default(),
            200,
            &options,
            &out,
        )
        .unwrap();
        let log = LogSet::open(&[&out], ColumnMap::new(), Needs::default()).unwrap();
        let report = estimate(&log, &EstimateOptions::default()).unwrap();
        for k in ["is", "wis", "pdis", "pdwis", "on_policy_mc"] {
            assert!(
                report.estimates.get(k).is_some_and(|v| v.is_finite()),
                "{}: {k} in {:?}",
                domain.name(),
                report.estimates
            );
        }
        assert_eq!(report.input.domain.as_deref(), Some(domain.name()));
        assert!(report.diagnostics.true_value.is_some());
    }
}

#[test]
fn shipped_policies_are_what_their_recipes_make() {
    let dir = tempfile::tempdir().unwrap();
    let written = write_policy_library(dir.path(), &DomainOptions::default()).unwrap();
    assert_eq!(written.len(), 2 * Domain::ALL.len() + 3);
    for path in written {
        let name = path.file_name().unwrap();
        let shipped =
            std::fs::read(root().join("sample_data/policies").join(name)).unwrap_or_else(|_| {
                panic!("sample_data/policies/{} is missing", name.to_string_lossy())
            });
        assert_eq!(
            shipped,
            std::fs::read(&path).unwrap(),
            "{} differs from its recipe",
            name.to_string_lossy()
        );
    }
}

#[test]
fn continuous_logs_are_the_same_bytes_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    // The same file name in two folders: the name is part of the metadata (ripe.eval_policy).
    let run = |threads: &str| {
        let folder = dir.path().join(threads);
        std::fs::create_dir_all(&folder).unwrap();
        let out = folder.join("lds.parquet");
        ripe()
            .args([
                "--threads",
                threads,
                "generate",
                "lds",
                "--episodes",
                "9000",
                "--seed",
                "4",
                "--truth-episodes",
                "2000",
                "-o",
            ])
            .arg(&out)
            .assert()
            .success();
        std::fs::read(out).unwrap()
    };
    assert!(
        run("1") == run("2"),
        "lds logs differ between 1 and 2 threads"
    );
}

#[test]
fn list_names_every_domain() {
    let out = ripe()
        .args(["generate", "--list"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    for domain in Domain::ALL {
        assert!(
            text.lines().any(|l| l.starts_with(domain.name())),
            "{} missing:\n{text}",
            domain.name()
        );
    }
}

#[test]
fn truth_command_is_exact_for_tabular_domains_and_monte_carlo_otherwise() {
    let policies = root().join("sample_data/policies");
    // Singlepath: v(π_e) = 5 · π_e(a0) = 2 exactly (Appendix F.3.1).
    let out = ripe()
        .args(["truth", "singlepath", "--json", "--policy"])
        .arg(policies.join("singlepath.eval_policy.json"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert!((v["value"].as_f64().unwrap() - 2.0).abs() < 1e-12, "{v}");
    assert!(v["std_error"].is_null());
    let out = ripe()
        .args(["truth", "lds", "--json", "--episodes", "5000", "--policy"])
        .arg(policies.join("lds.eval_policy.json"))
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert!(v["std_error"].as_f64().unwrap() > 0.0, "{v}");
    // A policy of the wrong kind for the domain is a usage error.
    ripe()
        .args(["truth", "lds", "--policy"])
        .arg(policies.join("singlepath.eval_policy.json"))
        .assert()
        .code(2);
}
