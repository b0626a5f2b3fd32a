//! polars DataFrames / LazyFrames in, DataFrames out (feature `polars`).
#![cfg(feature = "polars")]

use crate::common;

use arrow_array::Array;
use arrow_array::cast::AsArray;
use arrow_array::types::Float64Type;
use common::Rows;
use polars::prelude::*;
use ripe::estimate::EstimateOptions;
use ripe::estimators::EstimatorKind;
use ripe::io::{Column as LogColumn, ColumnMap, LogSet, Needs};
use ripe::policy::TabularPolicy;
use ripe::weights_stage::WeightsOptions;

const GAMMA: f64 = 0.9;

/// Three episodes of (state, action, reward, π_b, π_e):
/// 1: ratios 2, 1 → ρ = [2, 2]; g = 1 + .9·2 = 2.8.
/// 2: ratio .5 → ρ = [.5]; g = 4.
/// 3: ratios 1, 2, .5 → ρ = [1, 2, 1]; g = 0 + .9·1 − .81·2 = −.72.
fn rows() -> Rows {
    Rows::from_episodes(&[
        &[(0, 0, 1.0, 0.25, 0.5), (1, 1, 2.0, 0.5, 0.5)],
        &[(2, 0, 4.0, 0.5, 0.25)],
        &[
            (0, 1, 0.0, 0.5, 0.5),
            (1, 0, 1.0, 0.5, 1.0),
            (2, 1, -2.0, 0.4, 0.2),
        ],
    ])
}

/// The steps of `r` as a polars frame under the canonical names.
fn frame(r: &Rows) -> DataFrame {
    df!(
        "episode" => &r.episode,
        "step" => &r.step,
        "state" => &r.state,
        "action" => &r.action,
        "reward" => &r.reward,
        "behavior_prob" => &r.behavior_prob,
        "eval_prob" => r.eval_prob.as_ref().unwrap(),
        "terminal" => r.terminal.as_ref().unwrap(),
    )
    .unwrap()
}

fn options() -> EstimateOptions {
    EstimateOptions {
        gamma: Some(GAMMA),
        ..EstimateOptions::default()
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

/// (estimator, estimate, std_error) rows of an estimates frame.
fn estimate_rows(df: &DataFrame) -> Vec<(String, f64, Option<f64>)> {
    let names = df.column("estimator").unwrap().str().unwrap().clone();
    let values = df.column("estimate").unwrap().f64().unwrap().clone();
    let errors = df.column("std_error").unwrap().f64().unwrap().clone();
    names
        .iter()
        .zip(values.iter())
        .zip(errors.iter())
        .map(|((n, v), e)| (n.unwrap().to_string(), v.unwrap(), e))
        .collect()
}

fn value(df: &DataFrame, name: &str) -> f64 {
    estimate_rows(df)
        .into_iter()
        .find(|r| r.0 == name)
        .unwrap_or_else(|| panic!("no {name} in {df}"))
        .1
}

fn f64s(df: &DataFrame, name: &str) -> Vec<f64> {
    df.column(name)
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect()
}

#[test]
fn conversions_share_buffers() {
    let df = frame(&rows());
    let polars_ptr = df
        .column("reward")
        .unwrap()
        .f64()
        .unwrap()
        .downcast_iter()
        .next()
        .unwrap()
        .values()
        .as_ptr();
    let batches = ripe::polars::frame_to_batches(&df).unwrap();
    assert_eq!(batches.len(), 1);
    let b = &batches[0];
    assert_eq!(b.num_rows(), 6);
    let names: Vec<_> = b
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    assert_eq!(
        names,
        [
            "episode",
            "step",
            "state",
            "action",
            "reward",
            "behavior_prob",
            "eval_prob",
            "terminal"
        ]
    );
    let reward = b
        .column_by_name("reward")
        .unwrap()
        .as_primitive::<Float64Type>();
    assert_eq!(
        reward.values().as_ptr(),
        polars_ptr,
        "polars -> arrow copied the buffer"
    );
    assert_eq!(reward.values().as_ref(), rows().reward.as_slice());

    let back = ripe::polars::batches_to_frame(&batches).unwrap();
    assert_eq!(back, df);
    let back_ptr = back
        .column("reward")
        .unwrap()
        .f64()
        .unwrap()
        .downcast_iter()
        .next()
        .unwrap()
        .values()
        .as_ptr();
    assert_eq!(back_ptr, polars_ptr, "arrow -> polars copied the buffer");
}

#[test]
fn chunks_become_batches_and_misaligned_chunks_are_rechunked() {
    let df = frame(&rows());
    // Chunks of 2 and 4 rows, cutting episode 3: one batch per chunk, same estimates.
    let mut two = df.slice(0, 2);
    two.vstack_mut(&df.slice(2, 4)).unwrap();
    assert_eq!(two.first_col_n_chunks(), 2);
    let batches = ripe::polars::frame_to_batches(&two).unwrap();
    assert_eq!(
        batches.iter().map(|b| b.num_rows()).collect::<Vec<_>>(),
        [2, 4]
    );
    let one = ripe::polars::estimate(&df, &options(), ColumnMap::new()).unwrap();
    let split = ripe::polars::estimate(&two, &options(), ColumnMap::new()).unwrap();
    assert_eq!(one, split);

    // One column with other chunk boundaries: rechunked to one batch.
    let mut reward = Series::new("reward".into(), &[1.0, 2.0, 4.0]);
    reward
        .append(&Series::new("reward".into(), &[0.0, 1.0, -2.0]))
        .unwrap();
    let mut misaligned = df.clone();
    misaligned.with_column(reward.into_column()).unwrap();
    assert!(misaligned.should_rechunk());
    let batches = ripe::polars::frame_to_batches(&misaligned).unwrap();
    assert_eq!(batches.len(), 1);
    assert_eq!(batches[0].num_rows(), 6);
}

#[test]
fn estimates_match_hand_computation_and_parquet() {
    let df = frame(&rows());
    let out = ripe::polars::estimate(&df, &options(), ColumnMap::new()).unwrap();
    assert_eq!(
        out.get_column_names(),
        ["estimator", "estimate", "std_error"]
    );
    assert_eq!(out.column("estimator").unwrap().dtype(), &DataType::String);
    assert_eq!(out.column("estimate").unwrap().dtype(), &DataType::Float64);
    assert_eq!(out.column("std_error").unwrap().dtype(), &DataType::Float64);

    // IS = mean of ρ_T·g = (2·2.8 + .5·4 + 1·(−.72)) / 3.
    assert!(close(value(&out, "is"), (5.6 + 2.0 - 0.72) / 3.0), "{out}");
    // WIS = Σ ρ_T·g / Σ ρ_T.
    assert!(close(value(&out, "wis"), (5.6 + 2.0 - 0.72) / 3.5), "{out}");
    // PDIS = mean of Σ_t γ^t ρ_t r_t: (2 + .9·2·2), .5·4, (.9·2·1 − .81·1·2).
    assert!(
        close(value(&out, "pdis"), (5.6 + 2.0 + 0.18) / 3.0),
        "{out}"
    );
    // On-policy MC = mean g.
    assert!(
        close(value(&out, "on_policy_mc"), (2.8 + 4.0 - 0.72) / 3.0),
        "{out}"
    );
    // Without a policy the model-based estimators do not run; IS has a standard error, WIS not.
    let names: Vec<String> = estimate_rows(&out).into_iter().map(|r| r.0).collect();
    assert_eq!(names, ["is", "wis", "pdis", "pdwis", "on_policy_mc"]);
    let rows_ = estimate_rows(&out);
    assert!(rows_.iter().find(|r| r.0 == "is").unwrap().2.is_some());
    assert!(rows_.iter().find(|r| r.0 == "wis").unwrap().2.is_none());

    // The same steps as Parquet, estimated via LogSet::open.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("steps.parquet");
    rows().write(&path, 4);
    let log = LogSet::open(&[&path], ColumnMap::new(), Needs::default()).unwrap();
    let parquet = ripe::estimate::estimate(&log, &options()).unwrap();
    let report = ripe::polars::estimate_report(&df, &options(), ColumnMap::new()).unwrap();
    assert_eq!(report.estimates, parquet.estimates);
    assert_eq!(
        report.diagnostics.std_errors,
        parquet.diagnostics.std_errors
    );
    assert_eq!(
        report.diagnostics.unavailable,
        parquet.diagnostics.unavailable
    );
    assert_eq!(report.diagnostics.episodes, 3);
    assert_eq!(report.diagnostics.steps, 6);
    assert_eq!(report.diagnostics.gamma_source, "option");
    assert_eq!(ripe::polars::estimates_frame(&parquet).unwrap(), out);
}

#[test]
fn with_a_policy_every_estimator_matches_parquet() {
    let policy =
        TabularPolicy::from_rows(&[vec![0.5, 0.5], vec![0.25, 0.75], vec![0.6, 0.4]]).unwrap();
    let options = EstimateOptions {
        eval_policy: Some(policy),
        ..options()
    };
    let df = frame(&rows());
    let out = ripe::polars::estimate(&df, &options, ColumnMap::new()).unwrap();
    assert_eq!(out.height(), EstimatorKind::ALL.len(), "{out}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("steps.parquet");
    rows().write(&path, 3);
    let log = LogSet::open(&[&path], ColumnMap::new(), Needs::default()).unwrap();
    let parquet = ripe::estimate::estimate(&log, &options).unwrap();
    assert_eq!(ripe::polars::estimates_frame(&parquet).unwrap(), out);
}

#[test]
fn lazy_frames_are_collected() {
    let lazy = frame(&rows()).lazy().filter(col("episode").lt(lit(2i64)));
    let out = ripe::polars::estimate(lazy, &options(), ColumnMap::new()).unwrap();
    // Episodes 1 and 2 only: IS = (2·2.8 + .5·4) / 2.
    assert!(close(value(&out, "is"), (5.6 + 2.0) / 2.0), "{out}");

    let bad = frame(&rows()).lazy().select([col("no_such_column")]);
    let err = ripe::polars::estimate(bad, &options(), ColumnMap::new())
        .unwrap_err()
        .to_string();
    assert!(err.contains("cannot collect the LazyFrame"), "{err}");
}

#[test]
fn renamed_columns_go_through_the_column_map() {
    let mut df = frame(&rows());
    for (from, to) in [
        ("episode", "traj"),
        ("step", "t"),
        ("behavior_prob", "pscore"),
        ("eval_prob", "target_p"),
    ] {
        df.rename(from, to.into()).unwrap();
    }
    let err = ripe::polars::estimate(&df, &options(), ColumnMap::new())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("DataFrame") && err.contains("episode"),
        "{err}"
    );
    let map = ColumnMap::new()
        .with(LogColumn::Episode, "traj")
        .with(LogColumn::Step, "t")
        .with(LogColumn::BehaviorProb, "pscore")
        .with(LogColumn::EvalProb, "target_p");
    let renamed = ripe::polars::estimate(&df, &options(), map).unwrap();
    let canonical = ripe::polars::estimate(frame(&rows()), &options(), ColumnMap::new()).unwrap();
    assert_eq!(renamed, canonical);
}

#[test]
fn weights_add_ratio_rho_log_rho() {
    let mut df = frame(&rows());
    let note = Column::new("note".into(), ["a", "b", "c", "d", "e", "f"]);
    df.with_column(note).unwrap();
    let out = ripe::polars::weights(
        &df,
        &WeightsOptions {
            batch_size: 4,
            ..WeightsOptions::default()
        },
        ColumnMap::new(),
    )
    .unwrap();
    let names: Vec<&str> = out
        .get_column_names()
        .into_iter()
        .map(|n| n.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "episode",
            "step",
            "state",
            "action",
            "reward",
            "behavior_prob",
            "eval_prob",
            "terminal",
            "note",
            "ratio",
            "rho",
            "log_rho"
        ]
    );
    assert_eq!(out.height(), 6);
    // The input columns come through unchanged (a string column included).
    assert_eq!(out.select(df.get_column_names_owned()).unwrap(), df);
    assert_eq!(f64s(&out, "ratio"), [2.0, 1.0, 0.5, 1.0, 2.0, 0.5]);
    assert_eq!(f64s(&out, "rho"), [2.0, 2.0, 0.5, 1.0, 2.0, 1.0]);
    let log_rho = f64s(&out, "log_rho");
    for (l, r) in log_rho.iter().zip(f64s(&out, "rho")) {
        assert!(close(l.exp(), r));
    }

    // With a policy: eval_prob comes from it and replaces the input's.
    let policy =
        TabularPolicy::from_rows(&[vec![0.5, 0.5], vec![0.25, 0.75], vec![0.6, 0.4]]).unwrap();
    let options = WeightsOptions {
        eval_policy: Some(policy.into()),
        ..WeightsOptions::default()
    };
    let out = ripe::polars::weights(frame(&rows()), &options, ColumnMap::new()).unwrap();
    let names: Vec<&str> = out
        .get_column_names()
        .into_iter()
        .map(|n| n.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "episode",
            "step",
            "state",
            "action",
            "reward",
            "behavior_prob",
            "terminal",
            "eval_prob",
            "ratio",
            "rho",
            "log_rho"
        ]
    );
    // (s, a) = (0,0) (1,1) | (2,0) | (0,1) (1,0) (2,1).
    assert_eq!(f64s(&out, "eval_prob"), [0.5, 0.75, 0.6, 0.5, 0.25, 0.4]);
    let expected_ratio = [2.0, 1.5, 1.2, 1.0, 0.5, 1.0];
    for (a, b) in f64s(&out, "ratio").iter().zip(expected_ratio) {
        assert!(close(*a, b));
    }
    let expected_rho = [2.0, 3.0, 1.2, 1.0, 0.5, 0.5];
    for (a, b) in f64s(&out, "rho").iter().zip(expected_rho) {
        assert!(close(*a, b));
    }
}

#[test]
fn weights_without_eval_policy_is_a_usage_error() {
    let df = frame(&rows()).drop("eval_prob").unwrap();
    let err = ripe::polars::weights(&df, &WeightsOptions::default(), ColumnMap::new()).unwrap_err();
    assert!(err.is_usage(), "{err}");
}

#[test]
fn a_null_reward_is_a_clear_error() {
    let mut df = frame(&rows());
    let reward = Column::new(
        "reward".into(),
        [Some(1.0), Some(2.0), Some(4.0), Some(0.0), None, Some(-2.0)],
    );
    df.with_column(reward).unwrap();
    let err = ripe::polars::estimate(&df, &options(), ColumnMap::new()).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ripe::Error::Data { .. }), "{text}");
    assert!(text.contains("DataFrame"), "{text}");
    assert!(text.contains("reward"), "{text}");
    assert!(text.contains("null"), "{text}");
    assert!(
        text.contains("row 4") || text.contains("episode 2"),
        "{text}"
    );
}

#[test]
fn a_wrong_type_and_an_empty_frame_are_clear_errors() {
    let mut df = frame(&rows());
    df.with_column(Column::new(
        "reward".into(),
        ["1", "2", "4", "0", "1", "-2"],
    ))
    .unwrap();
    let err = ripe::polars::estimate(&df, &options(), ColumnMap::new())
        .unwrap_err()
        .to_string();
    assert!(err.contains("reward"), "{err}");

    let empty = frame(&rows()).slice(0, 0);
    let err = ripe::polars::estimate(&empty, &options(), ColumnMap::new())
        .unwrap_err()
        .to_string();
    assert!(err.contains("no rows"), "{err}");
}

#[test]
fn metadata_through_log_set_and_inspect() {
    let metadata = [("ripe.gamma".to_string(), "0.5".to_string())];
    let log = ripe::polars::log_set(
        frame(&rows()),
        &metadata,
        ColumnMap::new(),
        Needs::default(),
    )
    .unwrap();
    let report = ripe::estimate::estimate(&log, &EstimateOptions::default()).unwrap();
    assert_eq!(report.diagnostics.gamma, 0.5);
    assert_eq!(report.diagnostics.gamma_source, "metadata");

    let inspect = ripe::polars::inspect(frame(&rows()), ColumnMap::new()).unwrap();
    assert_eq!(inspect.episodes, 3);
    assert_eq!(inspect.steps, 6);
    assert_eq!(inspect.reward_range, Some((-2.0, 4.0)));
    assert_eq!(inspect.files[0].path, "DataFrame");

    // A vector state: polars list[f64] crosses as LargeList.
    let states = frame(&rows())
        .lazy()
        .with_column(
            concat_list([col("reward").cast(DataType::Float64), lit(1.0)])
                .unwrap()
                .alias("state"),
        )
        .collect()
        .unwrap();
    let inspect = ripe::polars::inspect(&states, ColumnMap::new()).unwrap();
    let state = inspect.schema.iter().find(|c| c.0 == "state").unwrap();
    assert!(state.2.starts_with("LargeList"), "{state:?}");
}

#[test]
fn batches_to_frame_keeps_chunks_and_rejects_mixed_schemas() {
    let df = frame(&rows());
    let batches = ripe::polars::frame_to_batches(&df).unwrap();
    let halves = [batches[0].slice(0, 3), batches[0].slice(3, 3)];
    let back = ripe::polars::batches_to_frame(&halves).unwrap();
    assert_eq!(back.first_col_n_chunks(), 2);
    assert_eq!(back, df);
    let narrower = batches[0].project(&[0, 1]).unwrap();
    assert!(ripe::polars::batches_to_frame(&[batches[0].clone(), narrower]).is_err());
    assert_eq!(ripe::polars::batches_to_frame(&[]).unwrap().height(), 0);
    // A null survives both ways.
    let with_null = df!("x" => [Some(1.0), None]).unwrap();
    let b = ripe::polars::frame_to_batches(&with_null).unwrap();
    assert_eq!(b[0].column(0).null_count(), 1);
    assert_eq!(ripe::polars::batches_to_frame(&b).unwrap(), with_null);
}
