//! `ripe experiment`: Chapter 5's experiments at small scale — their claims that hold at any
//! scale, reproducibility across thread counts, and the files they write.

use crate::common;

use common::ripe;
use ripe::experiments::{self, Experiment, ExperimentConfig, ExperimentResult};
use ripe::grounding::gsl::RealData;
use ripe::grounding::regressor::ModelSpec;
use ripe::sim::world::World;

fn run(
    experiment: Experiment,
    trials: usize,
    sizes: &[u64],
    truth_episodes: u64,
) -> ExperimentResult {
    let config = ExperimentConfig {
        sizes: sizes.to_vec(),
        trials,
        seed: 11,
        truth_episodes,
        iterations: None,
        step_size: None,
        real: None,
        alpha: None,
        real_data: None,
        models: None,
        grounding_std: None,
    };
    experiments::run(experiment, &config, &mut |_| {}).expect("the experiment runs")
}

/// MSE of (estimator, weights) at size m.
fn mse(result: &ExperimentResult, setting: &str, estimator: &str, weights: &str, m: u64) -> f64 {
    result
        .rows
        .iter()
        .find(|r| {
            r.setting == setting && r.estimator == estimator && r.weights == weights && r.m == m
        })
        .unwrap_or_else(|| panic!("no row {setting} {estimator} {weights} {m}"))
        .stats
        .mse
}

#[test]
fn singlepath_ris_full_history_and_reg_become_exact() {
    // Appendix D.3: once D holds every trajectory, RIS(L − 1) and REG have no error left but
    // rounding (Fig. 5.5's MSE ≈ 1e-31); OIS still has sampling error. At m = 10 both are
    // far worse than OIS (few trajectories seen, Fig. 5.5's left end).
    let result = run(Experiment::RisSinglepath, 8, &[10, 20_000], 0);
    for weights in ["ris4", "reg"] {
        let big = mse(&result, "off-policy", "is", weights, 20_000);
        assert!(big < 1e-20, "{weights}: MSE {big:e} at m = 20000");
        let small = mse(&result, "off-policy", "is", weights, 10);
        assert!(
            small > 10.0 * mse(&result, "off-policy", "is", "ois", 10),
            "{weights}: {small}"
        );
    }
    assert!(mse(&result, "off-policy", "is", "ois", 20_000) > 1e-8);
}

#[test]
fn same_results_on_one_and_two_threads() {
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool")
            .install(|| run(Experiment::RisSinglepath, 6, &[20, 50], 0))
    };
    let (a, b) = (on(1), on(2));
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.settings, b.settings);
}

#[test]
fn gridworld_ris_lowers_the_mse_of_is_once_m_is_moderate() {
    // Fig. 5.4a/c's claim at m = 500, over 40 paired trials. (At m ≤ 50 ripe's grid world
    // shows the opposite; see the README's results.)
    let result = run(Experiment::RisGridworld, 40, &[500], 0);
    for setting in ["off-policy", "on-policy"] {
        for estimator in ["is", "pdis"] {
            let (ois, ris) = (
                mse(&result, setting, estimator, "ois", 500),
                mse(&result, setting, estimator, "ris0", 500),
            );
            assert!(ris < ois, "{setting} {estimator}: RIS {ris} vs OIS {ois}");
        }
    }
    // Every series of both settings has its row.
    assert_eq!(result.rows.len(), 2 * 12);
}

#[test]
fn nn_fits_every_architecture_and_follows_the_training() {
    let result = run(Experiment::RisNn, 2, &[30], 2000);
    let weights: Vec<&str> = result.rows.iter().map(|r| r.weights.as_str()).collect();
    for w in [
        "ois",
        "ris0-mlp:0",
        "ris0-mlp:1x32",
        "ris0-mlp:2x32",
        "ris0-mlp:3x32",
    ] {
        assert!(weights.contains(&w), "{w} missing from {weights:?}");
    }
    let (_, training) = result
        .files
        .iter()
        .find(|(name, _)| name == "training.csv")
        .expect("training.csv");
    let lines: Vec<&str> = training.lines().collect();
    assert_eq!(lines.len(), 1 + ripe::experiments::nn::CHECKPOINTS.len());
    // The training loss falls along the steps (column 5), from step 1 to step 100.
    let train_at = |step: &str| -> f64 {
        let line = lines
            .iter()
            .find(|l| l.starts_with(&format!("{step},")))
            .expect("a step");
        line.split(',')
            .nth(4)
            .expect("a column")
            .parse()
            .expect("a number")
    };
    assert!(train_at("100") < train_at("1") - 0.1, "{training}");
}

#[test]
fn the_command_writes_csv_svg_and_summary() {
    let dir = tempfile::tempdir().expect("a folder");
    let out = dir.path().join("lds");
    ripe()
        .args(["experiment", "ris-lds", "--trials", "3", "--sizes", "10,20"])
        .args(["--truth-episodes", "2000", "--out"])
        .arg(&out)
        .assert()
        .success();
    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    assert!(csv.starts_with("setting,estimator,weights,m,mse"), "{csv}");
    assert_eq!(csv.lines().count(), 1 + 2 * 8);
    for svg in ["fig5_6a.svg", "fig5_6b.svg"] {
        let text = std::fs::read_to_string(out.join(svg)).expect("a figure");
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
        assert!(text.contains("<polyline"), "{svg} draws no line");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).expect("summary.md");
    assert!(summary.contains("## Headline comparisons"));
    let failed = ripe()
        .args(["experiment", "ris-nothing", "--out"])
        .arg(&out)
        .assert()
        .failure();
    assert_eq!(failed.get_output().status.code(), Some(2));
}

#[test]
fn bounds_mountain_car_writes_bounds_and_error_rates() {
    let result = run(Experiment::BoundsMountainCar, 4, &[20], 20_000);
    let (_, csv) = result
        .files
        .iter()
        .find(|(name, _)| name == "bounds.csv")
        .expect("bounds.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 10, "{csv}");
    // MB-BOOTSTRAP's bound lies below v(π_e) in every trial here (its model is pessimistic
    // about unseen pairs at m = 20): a valid bound, error rate 0.
    let mb = lines
        .iter()
        .find(|l| l.starts_with("mb-bootstrap,"))
        .expect("an MB row");
    let cols: Vec<&str> = mb.split(',').collect();
    assert_eq!(cols[3], "4", "{mb}");
    assert_eq!(cols[6], "0", "{mb}");
    let svg = &result
        .files
        .iter()
        .find(|(n, _)| n == "fig8_2a.svg")
        .expect("fig")
        .1;
    assert!(svg.contains("<polyline"));
}

/// The CSV row of `method` at size m in `bounds.csv`: (trials, valid, mean valid bound,
/// error rate).
fn bounds_row(result: &ExperimentResult, method: &str, m: u64) -> (usize, usize, f64, f64) {
    let (_, csv) = result
        .files
        .iter()
        .find(|(name, _)| name == "bounds.csv")
        .expect("bounds.csv");
    let line = csv
        .lines()
        .find(|l| l.starts_with(&format!("{method},{m},")))
        .unwrap_or_else(|| panic!("no row {method} {m} in {csv}"));
    let cols: Vec<&str> = line.split(',').collect();
    (
        cols[2].parse().unwrap(),
        cols[3].parse().unwrap(),
        cols[4].parse().unwrap(),
        cols[6].parse().unwrap(),
    )
}

#[test]
fn bounds_cliff_world_lr_is_tight_and_valid_while_pr_biases_mb() {
    let result = run(Experiment::BoundsCliffWorld, 3, &[50], 20_000);
    let (_, csv) = result
        .files
        .iter()
        .find(|(name, _)| name == "bounds.csv")
        .expect("bounds.csv");
    // 4 IS bootstraps, MB and WDR with lr and pr, 4 RIS(0) IS bootstraps; one size.
    assert_eq!(csv.lines().count(), 1 + 12, "{csv}");
    let truth = csv
        .lines()
        .nth(1)
        .and_then(|l| l.rsplit(',').next())
        .and_then(|t| t.parse::<f64>().ok())
        .expect("the truth column");
    // v(π_e) of π_e = N(π_d, 0.5²I) is about −265 (src/domains/cliff_world.rs).
    assert!((truth + 265.0).abs() < 5.0, "{truth}");
    // lr is the true model class: MB-BOOTSTRAP^LR and WDR-BOOTSTRAP^LR are valid here, and
    // MB-BOOTSTRAP^LR within 30 of v(π_e) (Fig. 8.2b: "converges to a tight lower bound");
    // WDR's importance weights make its bound looser and noisier at m = 50.
    for method in ["mb-bootstrap (LR)", "wdr-bootstrap (LR)"] {
        let (trials, valid, _, rate) = bounds_row(&result, method, 50);
        assert_eq!((trials, valid, rate), (3, 3, 0.0), "{method}");
    }
    let (_, _, mb_lr, _) = bounds_row(&result, "mb-bootstrap (LR)", 50);
    assert!(mb_lr > truth - 30.0 && mb_lr <= truth, "MB^LR {mb_lr}");
    // pr excludes the dynamics: MB-BOOTSTRAP^PR's bound is hundreds below v(π_e), the
    // negative asymptotic bias of Section 8.4.2.2.
    let (_, valid, mean, _) = bounds_row(&result, "mb-bootstrap (PR)", 50);
    assert_eq!(valid, 3);
    assert!(mean < truth - 200.0 && mean < mb_lr - 200.0, "MB^PR {mean}");
    let svg = &result
        .files
        .iter()
        .find(|(n, _)| n == "fig8_2b.svg")
        .expect("fig")
        .1;
    assert!(svg.contains("<polyline") && svg.contains("mb-bootstrap (PR)"));
    assert!(
        !svg.contains(">bootstrap:is<"),
        "IS is left out of Fig. 8.2b"
    );
}

/// The text of `result`'s file `name`.
fn named_file(result: &experiments::ExperimentResult, name: &str) -> String {
    result
        .files
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("{name}"))
        .1
        .clone()
}

/// `experiment` at a small scale: 2 trials of one GSL iteration, `size` real trajectories per
/// grounding.
fn one_gsl_iteration(experiment: Experiment, size: u64) -> ExperimentResult {
    let config = small_gsl_config(size, None);
    experiments::run(experiment, &config, &mut |_| {}).expect("the experiment runs")
}

/// 2 trials of one GSL iteration, `size` real trajectories per grounding, in `real`.
fn small_gsl_config(size: u64, real: Option<World>) -> ExperimentConfig {
    ExperimentConfig {
        sizes: vec![size],
        trials: 2,
        seed: 0,
        truth_episodes: 0,
        iterations: Some(1),
        step_size: None,
        real,
        alpha: None,
        real_data: None,
        models: None,
        grounding_std: None,
    }
}

/// `--real`: a copy of `real` under another name plays the robot exactly as `real` does (its
/// falls score 0 because it is the real world, not because of its name), and the summary names
/// it; an experiment without a real world refuses the option.
#[test]
fn gat_experiments_take_the_real_world_they_are_given() {
    let mut robot = World::bundled("real").unwrap();
    robot.name = "my-robot".into();
    let config = small_gsl_config(10, Some(robot));
    let renamed = experiments::run(Experiment::GatWalkLinear, &config, &mut |_| {}).unwrap();
    let bundled = one_gsl_iteration(Experiment::GatWalkLinear, 10);
    for name in ["gat_walk_linear.csv", "generations.csv"] {
        assert_eq!(
            named_file(&renamed, name),
            named_file(&bundled, name),
            "{name}"
        );
    }
    assert!(
        renamed
            .notes
            .iter()
            .any(|n| n.contains("evaluated in world `my-robot`")),
        "{:?}",
        renamed.notes
    );
    let err = experiments::run(Experiment::RisGridworld, &config, &mut |_| {}).unwrap_err();
    assert!(
        err.to_string().contains("--real applies to gat-arm"),
        "{err}"
    );
}

/// `--alpha`, `--models` and `--grounding-std`: α, the model classes and the grounding σ
/// reach GAT and the summary's note, and only GAT's rows change (the baselines neither ground
/// nor collect grounding data); an experiment without GAT, an α outside [0, 1] or a σ that is
/// not positive is refused.
#[test]
fn gat_experiments_take_grounding_settings_and_only_gat_uses_them() {
    let default = one_gsl_iteration(Experiment::GatWalkLinear, 10);
    let config = ExperimentConfig {
        alpha: Some(1.0),
        models: Some(vec![ModelSpec::PerJointLinear]),
        grounding_std: Some(0.02),
        ..small_gsl_config(10, None)
    };
    let full = experiments::run(Experiment::GatWalkLinear, &config, &mut |_| {}).unwrap();
    let rows = |result: &ExperimentResult, method: &str| -> Vec<String> {
        named_file(result, "gat_walk_linear.csv")
            .lines()
            .filter(|l| l.starts_with(&format!("{method},")))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(rows(&full, "gat").len(), 2);
    assert_ne!(rows(&full, "gat"), rows(&default, "gat"));
    for baseline in ["no-ground", "noise-envelope"] {
        assert_eq!(rows(&full, baseline).len(), 2);
        assert_eq!(
            rows(&full, baseline),
            rows(&default, baseline),
            "{baseline}"
        );
    }
    for said in ["α = 1,", "per-joint-linear models", "σ = 0.02 rad"] {
        let note = |result: &ExperimentResult| result.notes.iter().any(|n| n.contains(said));
        assert!(note(&full), "{said}: {:?}", full.notes);
        assert!(!note(&default), "{said}: {:?}", default.notes);
    }
    let err = experiments::run(Experiment::RisGridworld, &config, &mut |_| {}).unwrap_err();
    assert!(
        err.to_string().contains("--alpha applies to gat-arm"),
        "{err}"
    );
    for (option, only) in [
        (
            "--models",
            ExperimentConfig {
                models: Some(vec![ModelSpec::Linear]),
                ..small_gsl_config(10, None)
            },
        ),
        (
            "--grounding-std",
            ExperimentConfig {
                grounding_std: Some(0.02),
                ..small_gsl_config(10, None)
            },
        ),
    ] {
        let err = experiments::run(Experiment::RisGridworld, &only, &mut |_| {}).unwrap_err();
        let said = format!("{option} applies to gat-arm");
        assert!(err.is_usage() && err.to_string().contains(&said), "{err}");
    }
    let negative = ExperimentConfig {
        grounding_std: Some(-0.02),
        ..small_gsl_config(10, None)
    };
    let err = experiments::run(Experiment::GatWalkLinear, &negative, &mut |_| {}).unwrap_err();
    assert!(
        err.is_usage() && err.to_string().contains("positive and finite"),
        "{err}"
    );
    let pooled = ExperimentConfig {
        real_data: Some(RealData::All),
        ..small_gsl_config(10, None)
    };
    let err = experiments::run(Experiment::BpgGridworld, &pooled, &mut |_| {}).unwrap_err();
    assert!(
        err.is_usage() && err.to_string().contains("--real-data applies to gat-arm"),
        "{err}"
    );
    // A GAT experiment's m is n, the real trajectories per grounding: one of them.
    let two = ExperimentConfig {
        sizes: vec![10, 50],
        ..small_gsl_config(10, None)
    };
    let err = experiments::run(Experiment::GatWalkEngine, &two, &mut |_| {}).unwrap_err();
    assert!(err.is_usage() && err.to_string().contains("one m"), "{err}");
    // So do the learners' experiments and diagnose-arm, which would use only the first.
    for (experiment, meaning) in [
        (Experiment::Pps, "one m, the trajectories per iteration"),
        (
            Experiment::BpgGridworld,
            "one m, the trajectories per iteration",
        ),
        (Experiment::DiagnoseArm, "one m, the measured episodes"),
    ] {
        let err = experiments::run(experiment, &two, &mut |_| {}).unwrap_err();
        assert!(err.is_usage() && err.to_string().contains(meaning), "{err}");
    }
    let config = ExperimentConfig {
        alpha: Some(1.5),
        ..config
    };
    let err = experiments::run(Experiment::GatArm, &config, &mut |_| {}).unwrap_err();
    assert!(
        err.to_string().contains("--alpha must be in [0, 1]"),
        "{err}"
    );
}

/// `gat-arm` at a small scale (2 trials of one GSL iteration): one row per trial and method,
/// Fig. 7.5 and 7.6, and the constant targets' returns in real, `sim` and the grounded `sim`
/// with the best of each world in the summary.
#[test]
fn gat_arm_reports_fig_7_5_and_each_worlds_best_constant_target() {
    let result = one_gsl_iteration(Experiment::GatArm, 20);
    let file = |name: &str| named_file(&result, name);
    assert_eq!(file("gat_arm.csv").lines().count(), 1 + 2 * 3);
    assert!(file("fig7_5.svg").starts_with("<svg"));
    assert!(file("fig7_6.svg").starts_with("<svg"));
    let sweep = file("constant_commands.csv");
    let rows: Vec<Vec<f64>> = sweep
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 26, "{sweep}");
    let best = |column: usize| {
        rows.iter()
            .max_by(|a, b| a[column].total_cmp(&b[column]))
            .map(|r| r[0])
            .unwrap()
    };
    // `real-arm`'s shoulder pitches fall 10% short of a command: it takes a stronger one
    // (a smaller angle) than `sim` to hold the arm just short of 45°.
    assert!(best(1) < best(2) - 0.03, "{sweep}");
    let table = &result.sections[1];
    assert!(
        sweep.starts_with("target,real-arm,sim,grounded_sim\n"),
        "{sweep}"
    );
    assert!(
        table.contains(&format!("| real-arm | {:.2} |", best(1))),
        "{table}"
    );
    assert!(table.contains("| grounded sim |"), "{table}");
    assert_compares_gat_with_each_baseline(&result, "distance to target, rad; lower is better");
    assert_compares_gat_with_each_baseline(&result, "real return; higher is better");
}

/// One of the summary's tables sets GAT against No Ground and NOISE-ENVELOPE by Welch's test
/// on `quantity`.
fn assert_compares_gat_with_each_baseline(result: &ExperimentResult, quantity: &str) {
    let versus = result
        .sections
        .iter()
        .find(|s| s.contains(&format!("| comparison ({quantity}")))
        .unwrap_or_else(|| panic!("no comparison of {quantity}: {:?}", result.sections));
    for baseline in ["no-ground", "noise-envelope"] {
        let row = versus
            .lines()
            .find(|l| l.starts_with(&format!("| GAT − {baseline} | ")))
            .unwrap_or_else(|| panic!("{versus}"));
        assert!(
            ["within noise |", "GAT ahead |", "GAT behind |"]
                .iter()
                .any(|v| row.ends_with(v)),
            "{row}"
        );
    }
}

/// `gat-walk-linear` at a small scale (2 trials of one GSL iteration): one row per trial and
/// method, π₀ standing still in real, every method's best policy walking forward.
#[test]
fn gat_walk_linear_reports_each_method_against_pi0() {
    let result = one_gsl_iteration(Experiment::GatWalkLinear, 10);
    let file = |name: &str| named_file(&result, name);
    let csv = file("gat_walk_linear.csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2 * 3, "{csv}");
    for row in &rows {
        let (distance, falls): (f64, f64) = (row[2].parse().unwrap(), row[3].parse().unwrap());
        assert!(distance > 0.02, "{row:?}: the best policy walks forward");
        assert!(
            (0.0..=20.0).contains(&falls) && falls.fract() == 0.0,
            "{row:?}"
        );
    }
    let table = &result.sections[0];
    assert!(table.contains("| π₀ | -0.59 | 0.0 |"), "{table}");
    assert!(file("walk_linear.svg").starts_with("<svg"));
    assert_compares_gat_with_each_baseline(&result, "forward distance in real, cm; higher");
    assert_compares_gat_with_each_baseline(&result, "falls of the final episodes; lower");
}

/// `gat-walk-engine` at a small scale (2 trials of one GSL iteration at the task's CMA-ES
/// budget): one row per trial and method with π₁ measured in real, Tables 7.3 and 7.2 beside
/// the dissertation's numbers.
#[test]
fn gat_walk_engine_reports_tables_7_2_and_7_3() {
    let result = one_gsl_iteration(Experiment::GatWalkEngine, 15);
    let file = |name: &str| named_file(&result, name);
    let csv = file("gat_walk_engine.csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2 * 3, "{csv}");
    for row in &rows {
        let (pi0, pi1): (f64, f64) = (row[2].parse().unwrap(), row[3].parse().unwrap());
        let falls: u64 = row[4].parse().unwrap();
        // π₀ walks about 0.22 m/s in real; a π₁ is π₀ itself or a policy the loop measured
        // faster in real, which on fresh episodes may still fall.
        assert!((0.18..0.26).contains(&pi0), "{row:?}");
        assert!(pi1 > 0.5 * pi0 && falls <= 20, "{row:?}");
        assert_eq!(row[9], "1", "{row:?}: one GSL iteration");
    }
    let (table_7_3, table_7_2) = (&result.sections[0], &result.sections[1]);
    assert!(table_7_3.contains("22.48, 1 of 10, 2.67"), "{table_7_3}");
    assert!(table_7_2.contains("| GAT π₂ |"), "{table_7_2}");
    assert!(file("walk_engine.svg").starts_with("<svg"));
    assert_compares_gat_with_each_baseline(&result, "π₁ velocity in real, cm/s");
    let failures = result.sections.last().unwrap();
    for baseline in ["no-ground", "noise-envelope"] {
        assert!(
            failures.contains(&format!("| GAT vs {baseline} | ")),
            "{failures}"
        );
    }
}

/// Chapter 3's experiments at a tiny scale: each writes its figures and lists them in the
/// summary, `--step-size` reaches BPG, and the continuous one reports each domain's own α.
#[test]
fn chapter_3_experiments_write_their_figures_and_take_the_step_size() {
    let config = |iterations, step_size| ExperimentConfig {
        sizes: vec![100],
        trials: 2,
        seed: 0,
        truth_episodes: 200,
        iterations: Some(iterations),
        step_size,
        real: None,
        alpha: None,
        real_data: None,
        models: None,
        grounding_std: None,
    };
    let cases = [
        (
            Experiment::BpgGridworld,
            3,
            &["fig3_1a.svg", "fig3_1b.svg", "fig3_2a.svg"][..],
        ),
        (Experiment::BpgStepSize, 3, &["fig3_3.svg"][..]),
        (Experiment::DrBpg, 12, &["fig3_5a.svg"][..]),
        (Experiment::RareEvent, 3, &["fig3_5b.svg"][..]),
        (
            Experiment::BpgContinuous,
            2,
            &["fig3_4a.svg", "fig3_4b.svg"][..],
        ),
    ];
    for (experiment, iterations, figures) in cases {
        let result = experiments::run(experiment, &config(iterations, None), &mut |_| {})
            .expect("the experiment runs");
        let summary = experiments::summary::render(&result);
        for f in figures {
            assert!(named_file(&result, f).starts_with("<svg"), "{f}");
            assert!(summary.contains(&format!("- `{f}`")), "{experiment:?}: {f}");
        }
        if experiment == Experiment::BpgContinuous {
            assert!(
                summary.contains("α = 3e-9 in cartpole-swingup, 1e-8 in acrobot"),
                "{summary}"
            );
        }
    }
    let summary = |experiment| {
        let result = experiments::run(experiment, &config(2, Some(2.5e-4)), &mut |_| {})
            .expect("the experiment runs");
        experiments::summary::render(&result)
    };
    assert!(summary(Experiment::BpgGridworld).contains("α = 2.5e-4"));
    assert!(summary(Experiment::RareEvent).contains("α = 2.5e-4"));
    assert!(
        summary(Experiment::BpgContinuous)
            .contains("α = 2.5e-4 in cartpole-swingup, 2.5e-4 in acrobot")
    );
}
