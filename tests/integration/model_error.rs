//! `ripe model-error`: the importance-weighted cross-entropy of Theorem 8.1 on Cliff World logs
//! (the `lr` model is the true model class, `pr` is not, Section 8.4.1), and the command line.

use crate::common;

use common::{json_of, ripe};

/// Σ_j ½ ln(2πe σ²) over Cliff World's 4 state coordinates, σ = 0.05: the entropy of its
/// additive Gaussian transition noise (src/domains/cliff_world.rs, NOISE_STD).
fn cliff_world_entropy() -> f64 {
    4.0 * 0.5 * (std::f64::consts::TAU * std::f64::consts::E * 0.05f64.powi(2)).ln()
}

#[test]
fn the_linear_model_has_less_estimated_model_error_than_the_polynomial_one() {
    let dir = tempfile::tempdir().expect("a folder");
    let log = dir.path().join("cliff.parquet");
    ripe()
        .args([
            "generate",
            "cliff-world",
            "--episodes",
            "200",
            "--seed",
            "3",
            "-o",
        ])
        .arg(&log)
        .assert()
        .success();
    let h = cliff_world_entropy().to_string();
    let run = |model: &str| {
        json_of(
            "model-error",
            &[
                log.to_str().unwrap(),
                "--model",
                model,
                "--entropy",
                h.as_str(),
            ],
        )
    };
    let (lr, pr) = (run("lr"), run("pr"));
    let get = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    let (c_lr, se_lr) = (get(&lr, "cross_entropy"), get(&lr, "cross_entropy_se"));
    let (c_pr, se_pr) = (get(&pr, "cross_entropy"), get(&pr, "cross_entropy_se"));
    // Both are means over the same 200 episodes; the gap must exceed 4 of the larger
    // standard error of either to count (a conservative margin for correlated estimates).
    assert!(
        c_lr + 4.0 * se_lr.max(se_pr) < c_pr,
        "lr {c_lr} ± {se_lr}, pr {c_pr} ± {se_pr}"
    );
    assert!(get(&lr, "kl") < get(&pr, "kl"), "{lr} {pr}");
    assert!(get(&lr, "bound") < get(&pr, "bound"));
    // lr is the true model class: its KL̂ is only the estimation error of 13 × 4 weights
    // and 4 σ̂ over ≈ 8000 transitions (order 56/(2·8000) per transition, 0.1 per episode of
    // 40 steps in expectation), far below one nat per episode, while ρ-weighting adds noise
    // of order its standard error.
    assert!(get(&lr, "kl") < 1.0 + 4.0 * se_lr, "{lr}");
}

#[test]
fn the_command_prints_a_table_and_rejects_bad_input() {
    let out = ripe()
        .args([
            "model-error",
            "sample_data/cliff-world.parquet",
            "--model",
            "lr",
        ])
        .args(["--eval-policy", "sample_data/cliff-world.eval_policy.json"])
        .output()
        .expect("ripe runs");
    common::assert_success(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("rho_t-weighted cross-entropy"), "{text}");
    assert!(text.contains("not estimated"), "{text}");
    let failed = ripe()
        .args([
            "model-error",
            "sample_data/cliff-world.parquet",
            "--model",
            "nn",
        ])
        .assert()
        .failure();
    assert_eq!(failed.get_output().status.code(), Some(2));
    let failed = ripe()
        .args([
            "model-error",
            "sample_data/gridworld.parquet",
            "--model",
            "lr",
        ])
        .assert()
        .failure();
    assert_eq!(failed.get_output().status.code(), Some(2));
}
