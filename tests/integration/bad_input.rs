//! Every bad input ripe must refuse: the binary runs on a tiny Parquet file written at test
//! time and must exit 1 (data error) or 2 (usage error), print nothing on stdout, and name the
//! file, row, episode and column of the problem on stderr.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{Field, Schema};
use common::{Rows, ripe, write_batches};
use tempfile::TempDir;

/// Two episodes: rows 0..=2 are episode 0, rows 3..=4 are episode 1.
fn base() -> Rows {
    Rows::from_episodes(&[
        &[
            (0, 0, 1.0, 0.5, 0.5),
            (1, 1, 0.0, 0.5, 0.25),
            (2, 0, 1.0, 0.5, 0.5),
        ],
        &[(0, 1, 0.0, 0.5, 0.5), (3, 0, 1.0, 0.5, 1.0)],
    ])
}

/// A 4-state, 2-action uniform policy file.
fn policy(dir: &Path) -> PathBuf {
    let path = dir.join("policy.json");
    std::fs::write(
        &path,
        r#"{"kind":"tabular","num_states":4,"num_actions":2,"probs":[[0.5,0.5],[0.5,0.5],[0.5,0.5],[0.5,0.5]]}"#,
    )
    .unwrap();
    path
}

/// `batch` with column `name` replaced by `array` (field made nullable, type taken from the
/// array), or appended when absent.
fn replace(batch: &RecordBatch, name: &str, array: ArrayRef) -> RecordBatch {
    let schema = batch.schema();
    let mut fields: Vec<Field> = schema.fields().iter().map(|f| f.as_ref().clone()).collect();
    let mut columns: Vec<ArrayRef> = batch.columns().to_vec();
    let field = Field::new(name, array.data_type().clone(), true);
    match schema.index_of(name) {
        Ok(i) => {
            fields[i] = field;
            columns[i] = array;
        }
        Err(_) => {
            fields.push(field);
            columns.push(array);
        }
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).unwrap()
}

/// `batch` without column `name`.
fn drop_column(batch: &RecordBatch, name: &str) -> RecordBatch {
    let keep: Vec<usize> = (0..batch.num_columns())
        .filter(|&i| batch.schema().field(i).name() != name)
        .collect();
    batch.project(&keep).unwrap()
}

/// Writes `batch` to `dir/name` with row groups of `row_group_size` rows.
fn write(dir: &Path, name: &str, batch: &RecordBatch, row_group_size: usize) -> PathBuf {
    let path = dir.join(name);
    write_batches(&path, std::slice::from_ref(batch), row_group_size, &[]);
    path
}

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// Runs `args`, asserts exit `code`, empty stdout, an error line on stderr, and that stderr
/// contains every needle. Returns stderr.
fn fails(args: &[String], code: i32, needles: &[&str]) -> String {
    let out = ripe().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(code),
        "ripe {args:?}: wrong exit code; stderr: {stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "ripe {args:?}: stdout must be empty on error, got {:?}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(
        stderr.starts_with("ripe: error: "),
        "ripe {args:?}: stderr: {stderr}"
    );
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "ripe {args:?}: stderr lacks {needle:?}: {stderr}"
        );
    }
    stderr
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// `ripe estimate FILE`, exit 1, with the file's path among the needles.
fn estimate_fails(path: &Path, extra: &[&str], needles: &[&str]) -> String {
    let mut a = args(&["estimate"]);
    a.push(p(path));
    a.extend(args(extra));
    let file = p(path);
    let mut all = vec![file.as_str()];
    all.extend_from_slice(needles);
    fails(&a, 1, &all)
}

/// Runs `ripe weights FILE -o out.parquet`, asserts exit 1 with the needles, and that nothing
/// (no output, no temporary file) is left in the output folder.
fn weights_fails(path: &Path, extra: &[&str], needles: &[&str]) -> String {
    let out_dir = TempDir::new().unwrap();
    let out = out_dir.path().join("out.parquet");
    let mut a = args(&["weights"]);
    a.push(p(path));
    a.extend(args(extra));
    a.push("-o".into());
    a.push(p(&out));
    let file = p(path);
    let mut all = vec![file.as_str()];
    all.extend_from_slice(needles);
    let stderr = fails(&a, 1, &all);
    let left: Vec<_> = std::fs::read_dir(out_dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        left.is_empty(),
        "a failed `ripe weights` left {left:?} in the output folder"
    );
    stderr
}

/// `ripe inspect FILE`, exit 1.
fn inspect_fails(path: &Path, needles: &[&str]) -> String {
    let file = p(path);
    let mut all = vec![file.as_str()];
    all.extend_from_slice(needles);
    fails(&["inspect".to_string(), p(path)], 1, &all)
}

/// The row layouts a row-order check must survive (each row-order test runs on all of them, the
/// whole file in one row group first): one row group, row groups of 1 and 2 rows,
/// and decoded batches of 1 row.
fn layouts(dir: &Path, batch: &RecordBatch) -> Vec<(PathBuf, Vec<&'static str>)> {
    vec![
        (write(dir, "whole.parquet", batch, 1 << 20), vec![]),
        (write(dir, "rg1.parquet", batch, 1), vec![]),
        (write(dir, "rg2.parquet", batch, 2), vec![]),
        (
            write(dir, "rg2b1.parquet", batch, 2),
            vec!["--batch-size", "1"],
        ),
        (
            write(dir, "rg1b2.parquet", batch, 1),
            vec!["--batch-size", "2"],
        ),
    ]
}

/// Runs a row-order case through `estimate`, `inspect` and `weights` on every layout.
fn order_case(batch: &RecordBatch, needles: &[&str]) {
    let dir = TempDir::new().unwrap();
    for (path, extra) in layouts(dir.path(), batch) {
        estimate_fails(&path, &extra, needles);
        weights_fails(&path, &extra, needles);
        if extra.is_empty() {
            inspect_fails(&path, needles);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Schema.

#[test]
fn missing_required_column() {
    let dir = TempDir::new().unwrap();
    let path = write(
        dir.path(),
        "log.parquet",
        &drop_column(&base().batch(), "reward"),
        1 << 20,
    );
    let err = estimate_fails(&path, &[], &["column reward", "missing required column"]);
    // The message lists the columns the file does have.
    assert!(err.contains("behavior_prob"), "{err}");
    inspect_fails(&path, &["column reward", "missing"]);
}

#[test]
fn missing_episode_column() {
    let dir = TempDir::new().unwrap();
    let path = write(
        dir.path(),
        "log.parquet",
        &drop_column(&base().batch(), "episode"),
        1 << 20,
    );
    estimate_fails(&path, &[], &["column episode", "missing required column"]);
}

#[test]
fn missing_behavior_prob_in_weights() {
    let dir = TempDir::new().unwrap();
    let path = write(
        dir.path(),
        "log.parquet",
        &drop_column(&base().batch(), "behavior_prob"),
        1 << 20,
    );
    weights_fails(
        &path,
        &[],
        &["column behavior_prob", "missing required column"],
    );
}

#[test]
fn step_column_of_strings() {
    let dir = TempDir::new().unwrap();
    let steps: Vec<String> = base().step.iter().map(|s| s.to_string()).collect();
    let batch = replace(&base().batch(), "step", Arc::new(StringArray::from(steps)));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(&path, &[], &["column step", "Utf8", "int32 or int64"]);
    weights_fails(&path, &[], &["column step", "Utf8"]);
    inspect_fails(&path, &["column step", "Utf8"]);
}

#[test]
fn reward_column_of_integers() {
    let dir = TempDir::new().unwrap();
    let batch = replace(
        &base().batch(),
        "reward",
        Arc::new(Int64Array::from(vec![1, 0, 1, 0, 1])),
    );
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(&path, &[], &["column reward", "Int64", "float64"]);
}

#[test]
fn terminal_column_of_integers() {
    let dir = TempDir::new().unwrap();
    let batch = replace(
        &base().batch(),
        "terminal",
        Arc::new(Int64Array::from(vec![0, 0, 1, 0, 1])),
    );
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(&path, &[], &["column terminal", "Int64", "bool"]);
}

#[test]
fn renamed_column_missing_from_file() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    estimate_fails(
        &path,
        &["--column", "reward=payoff"],
        &["column reward (payoff)", "payoff"],
    );
}

// ---------------------------------------------------------------------------------------------
// Values.

#[test]
fn null_reward() {
    let dir = TempDir::new().unwrap();
    let reward = Float64Array::from(vec![Some(1.0), Some(0.0), Some(1.0), None, Some(1.0)]);
    let batch = replace(&base().batch(), "reward", Arc::new(reward));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    let needles = ["row 3", "episode 1", "column reward", "null"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn null_step() {
    let dir = TempDir::new().unwrap();
    let step = Int64Array::from(vec![Some(0), Some(1), None, Some(0), Some(1)]);
    let batch = replace(&base().batch(), "step", Arc::new(step));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(&path, &[], &["row 2", "episode 0", "column step", "null"]);
}

#[test]
fn null_episode() {
    let dir = TempDir::new().unwrap();
    let episode = Int64Array::from(vec![Some(0), Some(0), Some(0), Some(1), None]);
    let batch = replace(&base().batch(), "episode", Arc::new(episode));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(&path, &[], &["row 4", "column episode", "null"]);
}

#[test]
fn null_behavior_prob() {
    let dir = TempDir::new().unwrap();
    let bp = Float64Array::from(vec![Some(0.5), None, Some(0.5), Some(0.5), Some(0.5)]);
    let batch = replace(&base().batch(), "behavior_prob", Arc::new(bp));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 1", "episode 0", "column behavior_prob", "null"],
    );
}

#[test]
fn null_terminal() {
    let dir = TempDir::new().unwrap();
    let terminal = BooleanArray::from(vec![Some(false), Some(false), Some(true), None, Some(true)]);
    let batch = replace(&base().batch(), "terminal", Arc::new(terminal));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 3", "episode 1", "column terminal", "null"],
    );
}

#[test]
fn null_state_with_a_policy() {
    let dir = TempDir::new().unwrap();
    let state = Int64Array::from(vec![Some(0), Some(1), Some(2), Some(0), None]);
    let batch = replace(&base().batch(), "state", Arc::new(state));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    let pol = p(&policy(dir.path()));
    estimate_fails(
        &path,
        &["--eval-policy", &pol],
        &["row 4", "episode 1", "column state", "null"],
    );
}

#[test]
fn nan_reward() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.reward[4] = f64::NAN;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let needles = ["row 4", "episode 1", "column reward", "NaN"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn infinite_reward() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.reward[1] = f64::INFINITY;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 1", "episode 0", "column reward", "inf", "finite"],
    );
}

#[test]
fn negative_infinite_reward_in_a_later_row_group() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.reward[3] = f64::NEG_INFINITY;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 2);
    estimate_fails(&path, &[], &["row 3", "episode 1", "column reward", "-inf"]);
    inspect_fails(&path, &["row 3", "episode 1", "column reward"]);
}

#[test]
fn nan_behavior_prob() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.behavior_prob[2] = f64::NAN;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let needles = ["row 2", "episode 0", "column behavior_prob", "NaN"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn zero_behavior_prob_for_a_discrete_action() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.behavior_prob[3] = 0.0;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let needles = [
        "row 3",
        "episode 1",
        "column behavior_prob",
        "value 0 ",
        "positive probability",
    ];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    // Also when only some estimators are asked for.
    estimate_fails(&path, &["--estimators", "is,on_policy_mc"], &needles);
}

#[test]
fn behavior_prob_above_one_for_a_discrete_action() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.behavior_prob[1] = 1.5;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let needles = [
        "row 1",
        "episode 0",
        "column behavior_prob",
        "1.5",
        "(0, 1]",
    ];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
}

#[test]
fn negative_behavior_prob() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.behavior_prob[0] = -0.5;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 0", "episode 0", "column behavior_prob", "-0.5"],
    );
}

#[test]
fn eval_prob_above_one() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.eval_prob.as_mut().unwrap()[4] = 1.25;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let needles = ["row 4", "episode 1", "column eval_prob", "1.25", "[0, 1]"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
}

#[test]
fn negative_eval_prob() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.eval_prob.as_mut().unwrap()[2] = -0.25;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 2", "episode 0", "column eval_prob", "-0.25"],
    );
}

#[test]
fn nan_eval_prob() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.eval_prob.as_mut().unwrap()[0] = f64::NAN;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 0", "episode 0", "column eval_prob", "NaN"],
    );
}

#[test]
fn negative_step() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.step[3] = -1;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    estimate_fails(&path, &[], &["row 3", "episode 1", "column step", "-1"]);
}

#[test]
fn renamed_column_is_named_in_value_errors() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.behavior_prob[4] = f64::NAN;
    let batch = rows.batch();
    let renamed = RecordBatch::try_new(
        Arc::new(Schema::new(
            batch
                .schema()
                .fields()
                .iter()
                .map(|f| {
                    let name = if f.name() == "behavior_prob" {
                        "pscore"
                    } else {
                        f.name().as_str()
                    };
                    f.as_ref().clone().with_name(name)
                })
                .collect::<Vec<_>>(),
        )),
        batch.columns().to_vec(),
    )
    .unwrap();
    let path = write(dir.path(), "log.parquet", &renamed, 1 << 20);
    estimate_fails(
        &path,
        &["--column", "behavior_prob=pscore"],
        &["row 4", "episode 1", "column behavior_prob (pscore)", "NaN"],
    );
}

// ---------------------------------------------------------------------------------------------
// Row order.

#[test]
fn steps_out_of_order() {
    // Episode 0 has steps 0, 2, 1: row 1 is the first row that cannot follow its predecessor.
    let mut rows = base();
    rows.step[..3].copy_from_slice(&[0, 2, 1]);
    order_case(
        &rows.batch(),
        &["row 1", "episode 0", "column step", "step 2"],
    );
}

#[test]
fn step_going_back() {
    // Episode 0 has steps 0, 1, 0 (the id is not advanced): a step that goes back.
    let mut rows = base();
    rows.step[2] = 0;
    order_case(
        &rows.batch(),
        &["row 2", "episode 0", "column step", "goes back"],
    );
}

#[test]
fn repeated_step() {
    let mut rows = base();
    rows.step[..3].copy_from_slice(&[0, 1, 1]);
    order_case(
        &rows.batch(),
        &["row 2", "episode 0", "column step", "step 1 repeats"],
    );
}

#[test]
fn repeated_step_zero_straddling_row_groups() {
    // Episode 1 is 0, 0: the repeated row is itself a step 0, which a row group starting there
    // would take for an episode start.
    let mut rows = base();
    rows.step[3..].copy_from_slice(&[0, 0]);
    order_case(
        &rows.batch(),
        &["row 4", "episode 1", "column step", "repeats"],
    );
}

#[test]
fn gap_in_steps() {
    let mut rows = base();
    rows.step[..3].copy_from_slice(&[0, 1, 3]);
    order_case(
        &rows.batch(),
        &["row 2", "episode 0", "column step", "missing"],
    );
}

#[test]
fn first_episode_not_starting_at_step_zero() {
    let mut rows = base();
    rows.step[..3].copy_from_slice(&[1, 2, 3]);
    order_case(
        &rows.batch(),
        &["row 0", "episode 0", "column step", "starts at step 1"],
    );
}

#[test]
fn later_episode_not_starting_at_step_zero() {
    let mut rows = base();
    rows.step[3..].copy_from_slice(&[1, 2]);
    order_case(
        &rows.batch(),
        &["row 3", "episode 1", "column step", "starts at step 1"],
    );
}

#[test]
fn episodes_not_sorted() {
    let mut rows = base();
    rows.episode = vec![3, 3, 3, 1, 1];
    order_case(
        &rows.batch(),
        &["row 3", "episode 1", "episode 1 follows episode 3"],
    );
}

#[test]
fn episode_rows_not_contiguous() {
    // Episode 0 comes back after episode 1 started: rows of one episode must be contiguous.
    let rows = Rows::from_episodes(&[
        &[(0, 0, 1.0, 0.5, 0.5)],
        &[(0, 0, 1.0, 0.5, 0.5)],
        &[(0, 0, 1.0, 0.5, 0.5)],
    ]);
    let mut rows = rows;
    rows.episode = vec![0, 1, 0];
    order_case(&rows.batch(), &["row 2", "episode 0", "follows episode 1"]);
}

#[test]
fn episode_longer_than_horizon_option() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    let needles = ["row 2", "episode 0", "column step", "horizon L = 2"];
    estimate_fails(&path, &["--horizon", "2"], &needles);
    weights_fails(&path, &["--horizon", "2"], &needles);
}

#[test]
fn episode_longer_than_horizon_option_straddling_row_groups() {
    let dir = TempDir::new().unwrap();
    let needles = ["row 2", "episode 0", "column step", "horizon L = 2"];
    for (path, mut extra) in layouts(dir.path(), &base().batch()) {
        extra.extend(["--horizon", "2"]);
        estimate_fails(&path, &extra, &needles);
        weights_fails(&path, &extra, &needles);
    }
}

#[test]
fn last_episode_longer_than_horizon_option() {
    // Only the last episode (rows 3..=6) is too long: it is never followed by another start.
    let rows = Rows::from_episodes(&[
        &[(0, 0, 1.0, 0.5, 0.5), (1, 1, 0.0, 0.5, 0.5)],
        &[(0, 0, 1.0, 0.5, 0.5)],
        &[
            (0, 0, 1.0, 0.5, 0.5),
            (1, 1, 0.0, 0.5, 0.5),
            (2, 0, 1.0, 0.5, 0.5),
            (3, 1, 1.0, 0.5, 0.5),
        ],
    ]);
    let dir = TempDir::new().unwrap();
    let needles = ["row 6", "episode 2", "column step", "horizon L = 3"];
    for (path, mut extra) in layouts(dir.path(), &rows.batch()) {
        extra.extend(["--horizon", "3"]);
        estimate_fails(&path, &extra, &needles);
        weights_fails(&path, &extra, &needles);
    }
}

#[test]
fn episode_longer_than_horizon_metadata() {
    let dir = TempDir::new().unwrap();
    let needles = ["row 2", "episode 0", "column step", "horizon L = 2"];
    for size in [1 << 20, 1, 2] {
        let path = dir.path().join(format!("log{size}.parquet"));
        write_batches(&path, &[base().batch()], size, &[("ripe.horizon", "2")]);
        estimate_fails(&path, &[], &needles);
        weights_fails(&path, &[], &needles);
    }
}

#[test]
fn horizon_option_overrides_metadata() {
    // A log longer than its ripe.horizon passes when --horizon allows it.
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("log.parquet");
    write_batches(&path, &[base().batch()], 1 << 20, &[("ripe.horizon", "2")]);
    ripe()
        .args(["estimate", &p(&path), "--horizon", "3", "--format", "json"])
        .assert()
        .success();
}

#[test]
fn terminal_before_the_last_step() {
    let mut rows = base();
    rows.terminal = Some(vec![false, true, false, false, true]);
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let needles = [
        "row 1",
        "episode 0",
        "column terminal",
        "only the last step",
    ];
    estimate_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn terminal_before_the_last_step_straddling_row_groups() {
    let mut rows = base();
    rows.terminal = Some(vec![false, true, false, false, true]);
    order_case(
        &rows.batch(),
        &[
            "row 1",
            "episode 0",
            "column terminal",
            "only the last step",
        ],
    );
}

#[test]
fn terminal_on_the_first_step_of_the_last_episode_straddling_row_groups() {
    let mut rows = base();
    rows.terminal = Some(vec![false, false, true, true, true]);
    order_case(
        &rows.batch(),
        &[
            "row 3",
            "episode 1",
            "column terminal",
            "only the last step",
        ],
    );
}

// ---------------------------------------------------------------------------------------------
// Files.

#[test]
fn empty_input() {
    let dir = TempDir::new().unwrap();
    let batch = base().batch();
    let empty = RecordBatch::new_empty(batch.schema());
    let path = write(dir.path(), "empty.parquet", &empty, 1 << 20);
    let needles = ["no rows"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn zero_byte_file() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("zero.parquet");
    std::fs::write(&path, b"").unwrap();
    estimate_fails(&path, &[], &["not a readable Parquet file"]);
}

#[test]
fn random_bytes_are_not_parquet() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("noise.parquet");
    let bytes: Vec<u8> = (0u32..4096)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(&path, bytes).unwrap();
    let needles = ["not a readable Parquet file"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn csv_is_not_parquet() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("log.csv");
    std::fs::write(
        &path,
        "episode,step,state,action,reward,behavior_prob\n0,0,0,0,1.0,0.5\n0,1,1,1,0.0,0.5\n",
    )
    .unwrap();
    estimate_fails(&path, &[], &["not a readable Parquet file"]);
}

#[test]
fn truncated_parquet() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 2);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let needles = ["not a readable Parquet file"];
    estimate_fails(&path, &[], &needles);
    weights_fails(&path, &[], &needles);
    inspect_fails(&path, &needles);
}

#[test]
fn nonexistent_file() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("nowhere.parquet");
    estimate_fails(&path, &[], &["nowhere.parquet"]);
    weights_fails(&path, &[], &["nowhere.parquet"]);
    inspect_fails(&path, &["nowhere.parquet"]);
}

#[test]
fn glob_matching_nothing_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let pattern = format!("{}/*.parquet", dir.path().display());
    fails(&["estimate".into(), pattern], 2, &["no files match"]);
}

#[test]
fn folder_without_parquet_files_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "nothing here").unwrap();
    fails(
        &["estimate".into(), p(dir.path())],
        2,
        &["holds no .parquet files"],
    );
}

#[test]
fn files_with_conflicting_metadata() {
    let dir = TempDir::new().unwrap();
    let a = dir.path().join("a.parquet");
    let b = dir.path().join("b.parquet");
    write_batches(&a, &[base().batch()], 1 << 20, &[("ripe.gamma", "0.9")]);
    write_batches(&b, &[base().batch()], 1 << 20, &[("ripe.gamma", "0.5")]);
    fails(
        &["estimate".into(), p(&a), p(&b)],
        1,
        &[&p(&b), "ripe.gamma"],
    );
}

#[test]
fn bad_metadata_value() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("log.parquet");
    write_batches(&path, &[base().batch()], 1 << 20, &[("ripe.gamma", "lots")]);
    estimate_fails(&path, &[], &["ripe.gamma", "lots"]);
}

// ---------------------------------------------------------------------------------------------
// Requests.

#[test]
fn unknown_estimator_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    fails(
        &[
            "estimate".into(),
            p(&path),
            "--estimators".into(),
            "is,magic".into(),
        ],
        2,
        &["unknown estimator", "magic"],
    );
}

#[test]
fn empty_estimator_list_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    fails(
        &[
            "estimate".into(),
            p(&path),
            "--estimators".into(),
            ",".into(),
        ],
        2,
        &["--estimators"],
    );
}

#[test]
fn no_evaluation_policy_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.eval_prob = None;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    fails(
        &["estimate".into(), p(&path)],
        2,
        &["no evaluation policy", "--eval-policy"],
    );
    fails(
        &[
            "estimate".into(),
            p(&path),
            "--estimators".into(),
            "wis".into(),
        ],
        2,
        &["no evaluation policy"],
    );
    let out = TempDir::new().unwrap();
    fails(
        &[
            "weights".into(),
            p(&path),
            "-o".into(),
            p(&out.path().join("w.parquet")),
        ],
        2,
        &["no evaluation policy"],
    );
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
    // The one estimator that needs no π_e still runs.
    ripe()
        .args(["estimate", &p(&path), "--estimators", "on_policy_mc"])
        .assert()
        .success();
}

#[test]
fn unknown_canonical_column_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    fails(
        &[
            "estimate".into(),
            p(&path),
            "--column".into(),
            "propensity=behavior_prob".into(),
        ],
        2,
        &["unknown column name", "propensity"],
    );
    fails(
        &[
            "inspect".into(),
            p(&path),
            "--column".into(),
            "propensity=x".into(),
        ],
        2,
        &["propensity"],
    );
}

#[test]
fn column_pair_without_equals_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    fails(
        &[
            "estimate".into(),
            p(&path),
            "--column".into(),
            "behavior_prob".into(),
        ],
        2,
        &["NAME=SOURCE"],
    );
}

#[test]
fn column_given_twice_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    fails(
        &[
            "estimate".into(),
            p(&path),
            "--column".into(),
            "step=a".into(),
            "--column".into(),
            "step=b".into(),
        ],
        2,
        &["twice"],
    );
}

#[test]
fn gamma_out_of_range_is_a_usage_error() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    fails(
        &["estimate".into(), p(&path), "--gamma".into(), "1.5".into()],
        2,
        &["--gamma", "1.5"],
    );
}

#[test]
fn state_outside_the_policy() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.state[4] = 7;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let pol = p(&policy(dir.path()));
    let needles = ["row 4", "episode 1", "column state", "state 7", "0..4"];
    estimate_fails(&path, &["--eval-policy", &pol], &needles);
    // Without the model estimators the weights alone still need the state in range.
    estimate_fails(
        &path,
        &["--eval-policy", &pol, "--estimators", "is"],
        &needles,
    );
    weights_fails(&path, &["--eval-policy", &pol], &needles);
}

#[test]
fn state_outside_the_policy_in_a_later_row_group() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.state[4] = 7;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 2);
    let pol = p(&policy(dir.path()));
    let needles = ["row 4", "episode 1", "column state", "state 7"];
    estimate_fails(&path, &["--eval-policy", &pol], &needles);
    weights_fails(
        &path,
        &["--eval-policy", &pol, "--batch-size", "1"],
        &needles,
    );
}

#[test]
fn negative_state_outside_the_policy() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.state[1] = -1;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let pol = p(&policy(dir.path()));
    estimate_fails(
        &path,
        &["--eval-policy", &pol],
        &["row 1", "episode 0", "column state", "-1"],
    );
}

#[test]
fn action_outside_the_policy() {
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.action[2] = 2;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let pol = p(&policy(dir.path()));
    let needles = ["row 2", "episode 0", "column action", "action 2", "0..2"];
    estimate_fails(&path, &["--eval-policy", &pol], &needles);
    weights_fails(&path, &["--eval-policy", &pol], &needles);
}

#[test]
fn policy_file_that_is_not_json() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    let pol = dir.path().join("broken.json");
    std::fs::write(&pol, "{\"kind\": \"tabular\", \"num_states\": ").unwrap();
    let needles = [p(&pol), "not a valid policy file".to_string()];
    let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
    fails(
        &["estimate".into(), p(&path), "--eval-policy".into(), p(&pol)],
        1,
        &needles,
    );
    let out = TempDir::new().unwrap();
    fails(
        &[
            "weights".into(),
            p(&path),
            "--eval-policy".into(),
            p(&pol),
            "-o".into(),
            p(&out.path().join("w.parquet")),
        ],
        1,
        &needles,
    );
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
}

#[test]
fn policy_with_rows_that_do_not_sum_to_one() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    let pol = dir.path().join("bad.json");
    std::fs::write(
        &pol,
        r#"{"kind":"tabular","num_states":2,"num_actions":2,"probs":[[0.5,0.5],[0.7,0.7]]}"#,
    )
    .unwrap();
    fails(
        &["estimate".into(), p(&path), "--eval-policy".into(), p(&pol)],
        1,
        &[&p(&pol), "invalid policy", "state 1"],
    );
}

#[test]
fn policy_of_unknown_kind() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    let pol = dir.path().join("odd.json");
    std::fs::write(&pol, r#"{"kind":"neural","weights":[1,2,3]}"#).unwrap();
    fails(
        &["estimate".into(), p(&path), "--eval-policy".into(), p(&pol)],
        1,
        &[&p(&pol), "not a valid policy file"],
    );
}

#[test]
fn missing_policy_file() {
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &base().batch(), 1 << 20);
    let pol = dir.path().join("absent.json");
    fails(
        &["estimate".into(), p(&path), "--eval-policy".into(), p(&pol)],
        1,
        &[&p(&pol)],
    );
}

#[test]
fn weights_to_stdout_prints_nothing_when_the_first_row_is_bad() {
    // An error found before any row is written must not leave a schema-only Arrow stream on
    // stdout, which a reader would take for an empty table.
    let dir = TempDir::new().unwrap();
    let mut rows = base();
    rows.reward[0] = f64::NAN;
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    fails(
        &["weights".into(), p(&path), "-o".into(), "-".into()],
        1,
        &[&p(&path), "row 0", "column reward", "NaN"],
    );
}

#[test]
fn zero_behavior_density_for_vector_actions() {
    // With vector actions π_b is a density: above 1 is fine, 0 is still an error.
    let dir = TempDir::new().unwrap();
    let rows = base();
    let action: Vec<f64> = rows.action.iter().map(|&a| a as f64).collect();
    let batch = replace(
        &rows.batch(),
        "action",
        Arc::new(Float64Array::from(action)),
    );
    let bp: Vec<f64> = vec![2.5, 2.5, 2.5, 2.5, 0.0];
    let batch = replace(&batch, "behavior_prob", Arc::new(Float64Array::from(bp)));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(
        &path,
        &[],
        &["row 4", "episode 1", "column behavior_prob", "density"],
    );
    let ok = replace(
        &batch,
        "behavior_prob",
        Arc::new(Float64Array::from(vec![2.5; 5])),
    );
    let ok_path = write(dir.path(), "ok.parquet", &ok, 1 << 20);
    ripe()
        .args(["estimate", &p(&ok_path), "--estimators", "is,wis"])
        .assert()
        .success();
}

#[test]
fn string_state_column() {
    let dir = TempDir::new().unwrap();
    let states = StringArray::from(vec!["a", "b", "c", "a", "d"]);
    let batch = replace(&base().batch(), "state", Arc::new(states));
    let path = write(dir.path(), "log.parquet", &batch, 1 << 20);
    estimate_fails(&path, &[], &["column state", "Utf8"]);
}

#[test]
fn gap_after_many_row_groups_with_one_thread() {
    // 60 episodes of 2 steps in row groups of 1 row, read by one thread: the scan works through
    // many waves of row groups, and the gap (episode 50 is 0, 2) is in a late one.
    let good = Rows::from_episodes(&vec![
        &[(0, 0, 1.0, 0.5, 0.5), (1, 1, 0.0, 0.5, 0.5)][..];
        60
    ]);
    let mut rows = good.clone();
    rows.step[101] = 2;
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1);
    let needles = ["row 101", "episode 50", "column step", "missing"];
    let mut a = args(&["--threads", "1", "estimate"]);
    a.push(p(&path));
    fails(
        &a,
        1,
        &[&p(&path), needles[0], needles[1], needles[2], needles[3]],
    );
    inspect_fails(&path, &needles);
    weights_fails(&path, &["--batch-size", "3"], &needles);
    // The same log without the gap is fine.
    let good_path = write(dir.path(), "good.parquet", &good.batch(), 1);
    ripe()
        .args([
            "--threads",
            "1",
            "estimate",
            &p(&good_path),
            "--format",
            "json",
        ])
        .assert()
        .success();
}

#[test]
fn second_file_not_starting_at_step_zero() {
    // Each file must start an episode: an episode cannot continue from one file into the next.
    let dir = TempDir::new().unwrap();
    let rows = base();
    let batch = rows.batch();
    let a = write(dir.path(), "a.parquet", &batch.slice(0, 2), 1 << 20);
    let b = write(dir.path(), "b.parquet", &batch.slice(2, 3), 1 << 20);
    let needles = [
        p(&b),
        "row 0".into(),
        "episode 0".into(),
        "column step".into(),
        "starts at step 2".into(),
    ];
    let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
    fails(&["estimate".into(), p(&a), p(&b)], 1, &needles);
    fails(&["inspect".into(), p(&a), p(&b)], 1, &needles);
    let out = TempDir::new().unwrap();
    fails(
        &[
            "weights".into(),
            p(&a),
            p(&b),
            "-o".into(),
            p(&out.path().join("w.parquet")),
        ],
        1,
        &needles,
    );
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
}

#[test]
fn weights_of_files_with_different_columns() {
    let dir = TempDir::new().unwrap();
    let a = write(dir.path(), "a.parquet", &base().batch(), 1 << 20);
    let b = write(
        dir.path(),
        "b.parquet",
        &drop_column(&base().batch(), "terminal"),
        1 << 20,
    );
    let out = TempDir::new().unwrap();
    fails(
        &[
            "weights".into(),
            p(&a),
            p(&b),
            "-o".into(),
            p(&out.path().join("w.parquet")),
        ],
        1,
        &[&p(&b), "columns differ"],
    );
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
}

#[test]
fn files_with_different_action_kinds() {
    let dir = TempDir::new().unwrap();
    let a = write(dir.path(), "a.parquet", &base().batch(), 1 << 20);
    let action: Vec<f64> = base().action.iter().map(|&x| x as f64).collect();
    let vector = replace(
        &base().batch(),
        "action",
        Arc::new(Float64Array::from(action)),
    );
    let b = write(dir.path(), "b.parquet", &vector, 1 << 20);
    fails(&["estimate".into(), p(&a), p(&b)], 1, &[&p(&b), "differ"]);
}

/// Regression: a row-order error reported ahead of a bad value in a later row of the same
/// batch (the value checks used to run over the whole batch first).
#[test]
fn first_error_in_row_order_wins() {
    let mut rows = base();
    rows.step[..3].copy_from_slice(&[0, 1, 3]);
    let last = rows.reward.len() - 1;
    rows.reward[last] = f64::NAN;
    let dir = TempDir::new().unwrap();
    let path = write(dir.path(), "log.parquet", &rows.batch(), 1 << 20);
    let err = estimate_fails(&path, &[], &["row 2", "column step", "missing"]);
    assert!(!err.contains("NaN"), "{err}");
    weights_fails(&path, &[], &["row 2", "column step"]);
}

/// A file that is not there is named once, with the operating system's reason once.
#[test]
fn a_missing_file_is_named_with_its_reason_once() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("absent.parquet");
    let err = estimate_fails(&path, &[], &[]);
    assert_eq!(err.matches("(os error 2)").count(), 1, "{err}");
    assert_eq!(err.matches(&p(&path)).count(), 1, "{err}");
}
