//! Helpers shared by the integration tests: tiny Parquet logs written at test time, and the
//! `ripe` binary.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use ripe::domains::generate::{GridworldOptions, generate_gridworld};
use ripe::io::write::WriteOptions;

/// The `ripe` binary under test.
pub fn ripe() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("ripe").expect("the ripe binary is built")
}

/// A fresh folder `ripe_NAME_…` under the system's temporary folder, removed with the guard.
pub fn temp_dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("ripe_{name}_"))
        .tempdir()
        .expect("a temporary folder")
}

/// Panics, with the command's stderr, unless it exited 0.
pub fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `ripe COMMAND ARGS --format json` → the parsed output; panics, with stderr, on failure.
pub fn json_of<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(
    command: &str,
    args: &[S],
) -> serde_json::Value {
    let out = ripe()
        .arg(command)
        .args(args)
        .args(["--format", "json"])
        .output()
        .expect("ripe runs");
    assert!(
        out.status.success(),
        "ripe {command} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON output")
}

/// Writes `batches` to `path` as Parquet with row groups of `row_group_size` rows and the
/// given key-value metadata.
pub fn write_batches(
    path: &Path,
    batches: &[RecordBatch],
    row_group_size: usize,
    metadata: &[(&str, &str)],
) {
    let kv: Vec<KeyValue> = metadata
        .iter()
        .map(|(k, v)| KeyValue::new(k.to_string(), v.to_string()))
        .collect();
    let props = WriterProperties::builder()
        .set_max_row_group_row_count(Some(row_group_size))
        .set_key_value_metadata((!kv.is_empty()).then_some(kv))
        .build();
    let file = std::fs::File::create(path).unwrap();
    let mut w = ArrowWriter::try_new(file, batches[0].schema(), Some(props)).unwrap();
    for b in batches {
        w.write(b).unwrap();
    }
    w.close().unwrap();
}

/// A discrete log in plain columns, to build a canonical batch from.
#[derive(Debug, Clone, Default)]
pub struct Rows {
    pub episode: Vec<i64>,
    pub step: Vec<i64>,
    pub state: Vec<i64>,
    pub action: Vec<i64>,
    pub reward: Vec<f64>,
    pub behavior_prob: Vec<f64>,
    pub eval_prob: Option<Vec<f64>>,
    pub terminal: Option<Vec<bool>>,
}

/// One step as (state, action, reward, behavior_prob, eval_prob).
pub type Step = (i64, i64, f64, f64, f64);

impl Rows {
    /// Rows from episodes of (state, action, reward, behavior_prob, eval_prob) steps; the last
    /// step of each episode is flagged terminal.
    pub fn from_episodes(episodes: &[&[Step]]) -> Rows {
        let mut r = Rows {
            eval_prob: Some(vec![]),
            terminal: Some(vec![]),
            ..Rows::default()
        };
        for (e, ep) in episodes.iter().enumerate() {
            for (t, &(s, a, rew, pb, pe)) in ep.iter().enumerate() {
                r.episode.push(e as i64);
                r.step.push(t as i64);
                r.state.push(s);
                r.action.push(a);
                r.reward.push(rew);
                r.behavior_prob.push(pb);
                r.eval_prob.as_mut().unwrap().push(pe);
                r.terminal.as_mut().unwrap().push(t + 1 == ep.len());
            }
        }
        r
    }

    /// The canonical record batch.
    pub fn batch(&self) -> RecordBatch {
        let mut fields = vec![
            Field::new("episode", DataType::Int64, false),
            Field::new("step", DataType::Int64, false),
            Field::new("state", DataType::Int64, false),
            Field::new("action", DataType::Int64, false),
            Field::new("reward", DataType::Float64, false),
            Field::new("behavior_prob", DataType::Float64, false),
        ];
        let mut cols: Vec<ArrayRef> = vec![
            Arc::new(Int64Array::from(self.episode.clone())),
            Arc::new(Int64Array::from(self.step.clone())),
            Arc::new(Int64Array::from(self.state.clone())),
            Arc::new(Int64Array::from(self.action.clone())),
            Arc::new(Float64Array::from(self.reward.clone())),
            Arc::new(Float64Array::from(self.behavior_prob.clone())),
        ];
        if let Some(e) = &self.eval_prob {
            fields.push(Field::new("eval_prob", DataType::Float64, false));
            cols.push(Arc::new(Float64Array::from(e.clone())));
        }
        if let Some(t) = &self.terminal {
            fields.push(Field::new("terminal", DataType::Boolean, false));
            cols.push(Arc::new(BooleanArray::from(t.clone())));
        }
        RecordBatch::try_new(Arc::new(Schema::new(fields)), cols).unwrap()
    }

    /// Writes the rows to `path` with row groups of `row_group_size` rows.
    pub fn write(&self, path: &Path, row_group_size: usize) {
        write_batches(path, &[self.batch()], row_group_size, &[]);
    }
}

/// Generates a grid-world log in `dir` via the library; returns (log, behavior policy, eval
/// policy, exact v(π_e)).
pub fn gridworld(
    dir: &Path,
    name: &str,
    episodes: u64,
    slip: f64,
    seed: u64,
    row_group_size: usize,
) -> (PathBuf, PathBuf, PathBuf, f64) {
    let out = dir.join(format!("{name}.parquet"));
    let options = GridworldOptions {
        episodes,
        slip,
        seed,
        write: WriteOptions {
            row_group_size,
            ..WriteOptions::default()
        },
        ..GridworldOptions::default()
    };
    let s = generate_gridworld(&options, &out).unwrap();
    (s.log, s.behavior_policy, s.eval_policy, s.true_value)
}

/// A diagnosis' held-out one-step and open-loop errors shrink by at least `share` from
/// `before` (the original model's) to `after` (the corrected one's).
pub fn assert_errors_shrink(
    before: &ripe::diagnose::verify::Errors,
    after: &ripe::diagnose::verify::Errors,
    share: f64,
    what: &str,
) {
    for (name, b, a) in [
        ("one-step", before.one_step_rms, after.one_step_rms),
        ("open-loop", before.open_loop_rms, after.open_loop_rms),
    ] {
        assert!(a <= (1.0 - share) * b, "{what}: {name} {b} -> {a}");
    }
}
