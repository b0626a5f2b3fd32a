//! The command line on small logs generated at test time: output formats and their keys,
//! `ripe weights` against a hand computation, Arrow IPC on stdout and closed pipes,
//! `ripe inspect`, deterministic `ripe generate`, `--column` renaming, and logs split into
//! several files.

use crate::common;

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type};
use arrow_schema::{Field, Schema};
use common::{Rows, gridworld, ripe, write_batches};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::Value;
use tempfile::TempDir;

const ALL: [&str; 8] = [
    "is",
    "wis",
    "pdis",
    "pdwis",
    "dr",
    "wdr",
    "mb",
    "on_policy_mc",
];

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// Runs `args`, asserts success, returns stdout.
fn run_ok(args: &[String]) -> Vec<u8> {
    let out = ripe().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "ripe {args:?} failed ({:?}): {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn strings(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// `ripe estimate ARGS --format json`, parsed.
fn estimate_json(args: &[String]) -> Value {
    let mut a = strings(&["estimate"]);
    a.extend_from_slice(args);
    a.extend(strings(&["--format", "json"]));
    let out = run_ok(&a);
    serde_json::from_slice(&out)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out)))
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object()
        .unwrap_or_else(|| panic!("not an object: {v}"))
        .keys()
        .cloned()
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn estimates(v: &Value) -> BTreeMap<String, f64> {
    v["estimates"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, x)| (k.clone(), x.as_f64().unwrap()))
        .collect()
}

/// The numbers of the object `"section": { ... }` of pretty-printed JSON, parsed exactly from
/// their text (serde_json's default float parsing may be off by an ulp).
fn raw_numbers(json: &str, section: &str) -> BTreeMap<String, f64> {
    let start = json
        .find(&format!("\"{section}\": {{"))
        .unwrap_or_else(|| panic!("no {section} in {json}"));
    let mut out = BTreeMap::new();
    for line in json[start..].lines().skip(1) {
        let line = line.trim().trim_end_matches(',');
        if line.starts_with('}') {
            break;
        }
        let (key, value) = line.split_once(": ").unwrap_or_else(|| panic!("{line}"));
        out.insert(
            key.trim_matches('"').to_string(),
            value.parse().unwrap_or_else(|e| panic!("{line}: {e}")),
        );
    }
    out
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// A grid-world log of `episodes` episodes with slip 0.1 (so no estimator is degenerate).
fn small_gridworld(
    dir: &Path,
    name: &str,
    episodes: u64,
    row_group_size: usize,
) -> (PathBuf, PathBuf) {
    let (log, _behavior, eval, _truth) = gridworld(dir, name, episodes, 0.1, 11, row_group_size);
    (log, eval)
}

/// Every batch and the key-value metadata of a Parquet file.
fn read_parquet(path: &Path) -> (Vec<RecordBatch>, Vec<(String, String)>) {
    let file = std::fs::File::open(path).unwrap();
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let kv = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default();
    let batches = builder
        .with_batch_size(1 << 20)
        .build()
        .unwrap()
        .map(Result::unwrap)
        .collect();
    (batches, kv)
}

fn names(batch: &RecordBatch) -> Vec<String> {
    batch
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect()
}

fn f64s(batches: &[RecordBatch], name: &str) -> Vec<f64> {
    batches
        .iter()
        .flat_map(|b| {
            b.column_by_name(name)
                .unwrap_or_else(|| panic!("no column {name}"))
                .as_primitive::<Float64Type>()
                .values()
                .to_vec()
        })
        .collect()
}

fn i64s(batches: &[RecordBatch], name: &str) -> Vec<i64> {
    batches
        .iter()
        .flat_map(|b| {
            b.column_by_name(name)
                .unwrap_or_else(|| panic!("no column {name}"))
                .as_primitive::<Int64Type>()
                .values()
                .to_vec()
        })
        .collect()
}

fn assert_all_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-12 * w.abs().max(1.0),
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

/// The Worked example of schemas/trajectory.md: two episodes, π_b uniform over two actions.
fn worked_example() -> Rows {
    Rows::from_episodes(&[
        &[(0, 1, 1.0, 0.5, 0.8), (1, 0, 2.0, 0.5, 0.4)],
        &[(0, 0, 0.0, 0.5, 0.2)],
    ])
}

/// Two episodes whose weights are easy by hand: ratios [2, 2, 0.5 | 0.5, 2], so
/// ρ = [2, 4, 2 | 0.5, 1] (the product restarts at episode 1).
fn two_episodes() -> Rows {
    Rows::from_episodes(&[
        &[
            (0, 0, 1.0, 0.5, 1.0),
            (1, 1, 0.0, 0.25, 0.5),
            (2, 0, 1.0, 0.5, 0.25),
        ],
        &[(0, 1, 0.0, 0.5, 0.25), (3, 0, 1.0, 0.5, 1.0)],
    ])
}

// ---------------------------------------------------------------------------------------------
// ripe estimate.

#[test]
fn estimate_json_with_a_policy_has_every_estimator() {
    let dir = TempDir::new().unwrap();
    let (log, eval) = small_gridworld(dir.path(), "g", 300, 1 << 20);
    let v = estimate_json(&[p(&log), "--eval-policy".into(), p(&eval)]);
    assert_eq!(keys(&v), set(&["estimates", "diagnostics", "input"]), "{v}");
    assert_eq!(keys(&v["estimates"]), set(&ALL), "{v}");
    assert!(
        v["diagnostics"]["unavailable"]
            .as_object()
            .unwrap()
            .is_empty(),
        "{v}"
    );
    assert_eq!(v["diagnostics"]["episodes"], 300);
    assert_eq!(v["diagnostics"]["horizon"], 100);
    assert_eq!(v["diagnostics"]["horizon_source"], "metadata");
    assert_eq!(v["input"]["eval_source"], "policy file");
    assert_eq!(v["input"]["files"][0], p(&log));
    for (name, x) in estimates(&v) {
        assert!(x.is_finite(), "{name} = {x}");
    }
}

#[test]
fn estimate_json_without_a_policy_explains_the_missing_model_estimators() {
    let dir = TempDir::new().unwrap();
    let (log, _) = small_gridworld(dir.path(), "g", 300, 1 << 20);
    let v = estimate_json(&[p(&log)]);
    assert_eq!(keys(&v), set(&["estimates", "diagnostics", "input"]));
    assert_eq!(
        keys(&v["estimates"]),
        set(&["is", "wis", "pdis", "pdwis", "on_policy_mc"]),
        "{v}"
    );
    let unavailable = &v["diagnostics"]["unavailable"];
    assert_eq!(keys(unavailable), set(&["dr", "wdr", "mb"]), "{v}");
    for name in ["dr", "wdr", "mb"] {
        let why = unavailable[name].as_str().unwrap();
        assert!(why.contains("--eval-policy"), "{name}: {why}");
    }
    assert_eq!(v["input"]["eval_source"], "eval_prob column");
}

#[test]
fn estimate_json_runs_only_the_estimators_asked_for() {
    let dir = TempDir::new().unwrap();
    let (log, eval) = small_gridworld(dir.path(), "g", 200, 1 << 20);
    let v = estimate_json(&[p(&log), "--estimators".into(), "is,wis".into()]);
    assert_eq!(keys(&v["estimates"]), set(&["is", "wis"]), "{v}");
    assert!(
        v["diagnostics"]["unavailable"]
            .as_object()
            .unwrap()
            .is_empty(),
        "{v}"
    );
    let w = estimate_json(&[
        p(&log),
        "--eval-policy".into(),
        p(&eval),
        "--estimators".into(),
        "wis, mb".into(),
    ]);
    assert_eq!(keys(&w["estimates"]), set(&["wis", "mb"]), "{w}");
    // The same estimator gives the same value whatever else runs beside it.
    let all = estimate_json(&[p(&log)]);
    assert_eq!(v["estimates"]["wis"], all["estimates"]["wis"]);
}

#[test]
fn estimate_csv_parses_and_matches_json() {
    let dir = TempDir::new().unwrap();
    let (log, eval) = small_gridworld(dir.path(), "g", 200, 1 << 20);
    let base = strings(&["estimate", &p(&log), "--eval-policy", &p(&eval)]);
    let with = |format: &str| {
        let mut a = base.clone();
        a.extend(strings(&["--format", format]));
        String::from_utf8(run_ok(&a)).unwrap()
    };
    let json = with("json");
    let (want, want_se) = (
        raw_numbers(&json, "estimates"),
        raw_numbers(&json, "std_errors"),
    );
    assert_eq!(want.len(), 8, "{json}");
    let text = with("csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("estimator,estimate,std_error"));
    let (mut seen, mut seen_se) = (BTreeMap::new(), BTreeMap::new());
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), 3, "{line}");
        let value: f64 = fields[1].parse().unwrap_or_else(|e| panic!("{line}: {e}"));
        seen.insert(fields[0].to_string(), value);
        if !fields[2].is_empty() {
            let se: f64 = fields[2].parse().unwrap_or_else(|e| panic!("{line}: {e}"));
            seen_se.insert(fields[0].to_string(), se);
        }
    }
    assert_eq!(seen, want);
    assert_eq!(seen_se, want_se);
}

#[test]
fn estimate_table_mentions_every_estimator() {
    let dir = TempDir::new().unwrap();
    let (log, eval) = small_gridworld(dir.path(), "g", 200, 1 << 20);
    let text = String::from_utf8(run_ok(&strings(&[
        "estimate",
        &p(&log),
        "--eval-policy",
        &p(&eval),
    ])))
    .unwrap();
    for name in ALL {
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "no row for {name}:\n{text}"
        );
    }
    assert!(text.contains("200 episodes"), "{text}");
    assert!(text.contains("true value"), "{text}");
    // Without a policy the table says why DR, WDR and MB did not run.
    let text = String::from_utf8(run_ok(&strings(&["estimate", &p(&log)]))).unwrap();
    for name in ["dr", "wdr", "mb"] {
        assert!(text.contains(&format!("not run: {name}:")), "{text}");
    }
}

#[test]
fn estimate_table_prints_zero_values() {
    // Every reward is 0, so every estimate and standard error is exactly 0.
    let mut rows = two_episodes();
    rows.reward = vec![0.0; rows.reward.len()];
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("zero.parquet");
    rows.write(&path, 1 << 20);
    let text = String::from_utf8(run_ok(&strings(&["estimate", &p(&path)]))).unwrap();
    let is_row = text
        .lines()
        .find(|l| l.starts_with("is "))
        .unwrap_or_else(|| panic!("{text}"));
    assert_eq!(is_row.split_whitespace().nth(1), Some("0"), "{text}");
}

#[test]
fn estimate_matches_the_worked_example() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("example.parquet");
    worked_example().write(&path, 1 << 20);
    let v = estimate_json(&[p(&path)]);
    let e = estimates(&v);
    let want = [
        ("is", 1.92),
        ("wis", 3.84 / 1.68),
        ("pdis", 2.08),
        ("pdwis", 0.8 + 2.56 / 1.68),
        ("on_policy_mc", 1.5),
    ];
    for (name, x) in want {
        assert!(
            close(e[name], x, 1e-12),
            "{name}: got {}, want {x}",
            e[name]
        );
    }
    assert_eq!(
        v["diagnostics"]["episode_length"],
        serde_json::json!([1, 2])
    );
    assert_eq!(v["diagnostics"]["horizon"], 2);
    assert_eq!(v["diagnostics"]["terminal_episodes"], 2);
}

// ---------------------------------------------------------------------------------------------
// ripe weights.

#[test]
fn weights_parquet_matches_a_hand_computation() {
    let dir = TempDir::new().unwrap();
    let rows = two_episodes();
    let ratio = [2.0, 2.0, 0.5, 0.5, 2.0];
    let rho = [2.0, 4.0, 2.0, 0.5, 1.0];
    let log_rho: Vec<f64> = rho.iter().map(|x: &f64| x.ln()).collect();
    // One batch; row groups and decoded batches of 1 and 2 rows (ρ carried across batches).
    for (k, (row_group, extra)) in [
        (1 << 20, vec![]),
        (1, vec!["--batch-size", "1"]),
        (2, vec!["--batch-size", "2"]),
    ]
    .into_iter()
    .enumerate()
    {
        let log = dir.path().join(format!("log{k}.parquet"));
        write_batches(&log, &[rows.batch()], row_group, &[("ripe.gamma", "0.9")]);
        let out_dir = TempDir::new().unwrap();
        let out = out_dir.path().join("out.parquet");
        let mut a = strings(&["weights", &p(&log), "-o", &p(&out)]);
        a.extend(strings(&extra));
        let stdout = String::from_utf8(run_ok(&a)).unwrap();
        assert!(stdout.contains("wrote 5 rows (2 episodes)"), "{stdout}");
        let (batches, kv) = read_parquet(&out);
        assert_eq!(
            names(&batches[0]),
            strings(&[
                "episode",
                "step",
                "state",
                "action",
                "reward",
                "behavior_prob",
                "eval_prob",
                "terminal",
                "ratio",
                "rho",
                "log_rho"
            ])
        );
        assert_eq!(i64s(&batches, "episode"), rows.episode);
        assert_eq!(i64s(&batches, "step"), rows.step);
        assert_eq!(f64s(&batches, "eval_prob"), rows.eval_prob.clone().unwrap());
        assert_all_close(
            &f64s(&batches, "ratio"),
            &ratio,
            &format!("ratio, layout {k}"),
        );
        assert_all_close(&f64s(&batches, "rho"), &rho, &format!("rho, layout {k}"));
        assert_all_close(
            &f64s(&batches, "log_rho"),
            &log_rho,
            &format!("log_rho, layout {k}"),
        );
        assert!(
            kv.contains(&("ripe.gamma".to_string(), "0.9".to_string())),
            "metadata {kv:?}"
        );
        // Only the output is left in its folder: no temporary files.
        let left: Vec<_> = std::fs::read_dir(out_dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("out.parquet")]);
    }
}

#[test]
fn weights_from_a_policy_file_replace_eval_prob() {
    let dir = TempDir::new().unwrap();
    let rows = two_episodes();
    let log = dir.path().join("log.parquet");
    rows.write(&log, 2);
    let policy = dir.path().join("policy.json");
    std::fs::write(
        &policy,
        r#"{"kind":"tabular","num_states":4,"num_actions":2,"probs":[[0.25,0.75],[0.25,0.75],[0.25,0.75],[0.25,0.75]]}"#,
    )
    .unwrap();
    let out = dir.path().join("out.parquet");
    run_ok(&strings(&[
        "weights",
        &p(&log),
        "--eval-policy",
        &p(&policy),
        "-o",
        &p(&out),
    ]));
    let (batches, _) = read_parquet(&out);
    assert_eq!(
        names(&batches[0]),
        strings(&[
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
        ])
    );
    // Actions [0, 1, 0 | 1, 0]; π_b [0.5, 0.25, 0.5 | 0.5, 0.5].
    assert_all_close(
        &f64s(&batches, "eval_prob"),
        &[0.25, 0.75, 0.25, 0.75, 0.25],
        "eval_prob",
    );
    assert_all_close(
        &f64s(&batches, "ratio"),
        &[0.5, 3.0, 0.5, 1.5, 0.5],
        "ratio",
    );
    assert_all_close(&f64s(&batches, "rho"), &[0.5, 1.5, 0.75, 1.5, 0.75], "rho");
}

#[test]
fn weights_to_stdout_is_an_arrow_ipc_stream() {
    let dir = TempDir::new().unwrap();
    let (log, _) = small_gridworld(dir.path(), "g", 100, 500);
    let out = dir.path().join("out.parquet");
    run_ok(&strings(&["weights", &p(&log), "-o", &p(&out)]));
    let (parquet, _) = read_parquet(&out);
    let stream = run_ok(&strings(&[
        "weights",
        &p(&log),
        "-o",
        "-",
        "--batch-size",
        "1000",
    ]));
    let reader =
        arrow_ipc::reader::StreamReader::try_new(std::io::Cursor::new(stream), None).unwrap();
    let batches: Vec<RecordBatch> = reader.map(Result::unwrap).collect();
    assert!(batches.len() > 1, "expected several batches");
    assert_eq!(names(&batches[0]), names(&parquet[0]));
    for name in ["ratio", "rho", "log_rho", "reward"] {
        assert_eq!(f64s(&batches, name), f64s(&parquet, name), "{name}");
    }
    assert_eq!(i64s(&batches, "episode"), i64s(&parquet, "episode"));
    let rows: usize = batches.iter().map(RecordBatch::num_rows).sum();
    let (input, _) = read_parquet(&log);
    assert_eq!(rows, input.iter().map(RecordBatch::num_rows).sum::<usize>());
}

#[test]
fn weights_to_a_closed_pipe_exit_zero() {
    // The Arrow stream of this log is several MB, far more than a pipe holds, so ripe is still
    // writing when the reader goes away after 10 bytes.
    let dir = TempDir::new().unwrap();
    let (log, _) = small_gridworld(dir.path(), "g", 800, 1 << 20);
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("ripe"))
        .args(["weights", &p(&log), "-o", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut head = [0u8; 10];
    stdout.read_exact(&mut head).unwrap();
    drop(stdout);
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(
        status.success(),
        "exit {:?}, stderr: {stderr}",
        status.code()
    );
    assert!(stderr.is_empty(), "stderr: {stderr}");
}

// ---------------------------------------------------------------------------------------------
// ripe inspect.

#[test]
fn inspect_table() {
    let dir = TempDir::new().unwrap();
    let (log, _) = small_gridworld(dir.path(), "g", 200, 1000);
    let json: Value = serde_json::from_slice(&run_ok(&strings(&[
        "inspect",
        &p(&log),
        "--format",
        "json",
    ])))
    .unwrap();
    let text = String::from_utf8(run_ok(&strings(&["inspect", &p(&log)]))).unwrap();
    let steps = json["steps"].as_u64().unwrap();
    let groups = json["files"][0]["row_groups"].as_u64().unwrap();
    assert_eq!(groups, steps.div_ceil(1000));
    assert!(
        text.contains(&format!("{} ({steps} rows, {groups} row groups)", p(&log))),
        "{text}"
    );
    assert!(
        text.contains(&format!(
            "episodes        200 ({} terminal)",
            json["terminal_episodes"]
        )),
        "{text}"
    );
    assert!(text.contains(&format!("steps           {steps}")), "{text}");
    for column in [
        "episode",
        "step",
        "state",
        "action",
        "reward",
        "behavior_prob",
        "eval_prob",
        "terminal",
    ] {
        assert!(
            text.lines()
                .any(|l| l.starts_with(&format!("  {column:<14}"))),
            "no {column}:\n{text}"
        );
    }
    assert!(text.contains("ripe.domain             gridworld"), "{text}");
}

#[test]
fn inspect_json_on_a_tiny_log() {
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("tiny.parquet");
    write_batches(
        &path,
        &[two_episodes().batch()],
        2,
        &[("ripe.gamma", "0.9"), ("ripe.domain", "toy")],
    );
    let v: Value = serde_json::from_slice(&run_ok(&strings(&[
        "inspect",
        &p(&path),
        "--format",
        "json",
    ])))
    .unwrap();
    assert_eq!(v["episodes"], 2);
    assert_eq!(v["steps"], 5);
    assert_eq!(v["terminal_episodes"], 2);
    assert_eq!(v["files"][0]["rows"], 5);
    assert_eq!(v["files"][0]["row_groups"], 3);
    assert_eq!(v["length_histogram"], serde_json::json!({"2": 1, "3": 1}));
    assert_eq!(v["reward_range"], serde_json::json!([0.0, 1.0]));
    assert_eq!(v["reward_mean"], 0.6);
    assert_eq!(v["behavior_prob_range"], serde_json::json!([0.25, 0.5]));
    assert_eq!(v["eval_prob_range"], serde_json::json!([0.25, 1.0]));
    assert_eq!(v["states"]["distinct"], 4);
    assert_eq!(v["states"]["range"], serde_json::json!([0, 3]));
    assert_eq!(v["actions"]["top"], serde_json::json!([[0, 3], [1, 2]]));
    assert_eq!(
        v["metadata"],
        serde_json::json!({"ripe.domain": "toy", "ripe.gamma": "0.9"})
    );
    assert_eq!(
        v["schema"][0],
        serde_json::json!(["episode", "episode", "Int64"])
    );
    assert_eq!(v["schema"].as_array().unwrap().len(), 8);
}

#[test]
fn inspect_table_on_a_tiny_log() {
    // The tiny log has a reward of exactly 0, so the table prints a 0.
    let dir = TempDir::new().unwrap();
    let path = dir.path().join("tiny.parquet");
    two_episodes().write(&path, 1 << 20);
    let text = String::from_utf8(run_ok(&strings(&["inspect", &p(&path)]))).unwrap();
    assert!(text.contains("episodes        2 (2 terminal)"), "{text}");
    assert!(text.contains("steps           5"), "{text}");
    assert!(
        text.lines()
            .any(|l| l.starts_with("reward") && l.contains(" .. ")),
        "{text}"
    );
}

// ---------------------------------------------------------------------------------------------
// ripe generate.

fn generate(dir: &Path, threads: &str, seed: &str, episodes: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let out = dir.join("log.parquet");
    // A strong behavior policy keeps the episodes short.
    let stdout = run_ok(&strings(&[
        "--threads",
        threads,
        "generate",
        "gridworld",
        "--seed",
        seed,
        "--episodes",
        episodes,
        "--behavior-strength",
        "5",
        "--slip",
        "0.1",
        "--row-group-size",
        "20000",
        "-o",
        &p(&out),
    ]));
    let stdout = String::from_utf8(stdout).unwrap();
    assert!(
        stdout.contains(&format!("wrote {episodes} episodes")),
        "{stdout}"
    );
    out
}

#[test]
fn generate_is_deterministic_whatever_the_thread_count() {
    // 8300 episodes are two sampling chunks (of 8192), so two threads really share the work;
    // the file has several row groups.
    let dir = TempDir::new().unwrap();
    let one = generate(&dir.path().join("one"), "1", "5", "8300");
    let two = generate(&dir.path().join("two"), "2", "5", "8300");
    assert!(
        std::fs::read(&one).unwrap() == std::fs::read(&two).unwrap(),
        "--threads 1 and 2 differ"
    );
    for policy in ["log.behavior_policy.json", "log.eval_policy.json"] {
        assert_eq!(
            std::fs::read(dir.path().join("one").join(policy)).unwrap(),
            std::fs::read(dir.path().join("two").join(policy)).unwrap(),
            "{policy}"
        );
    }
    let (batches, _) = read_parquet(&one);
    assert_eq!(i64s(&batches, "episode").last(), Some(&8299));
}

#[test]
fn generate_depends_on_the_seed() {
    let dir = TempDir::new().unwrap();
    let five = generate(&dir.path().join("five"), "2", "5", "300");
    let again = generate(&dir.path().join("again"), "2", "5", "300");
    let six = generate(&dir.path().join("six"), "2", "6", "300");
    assert!(
        std::fs::read(&five).unwrap() == std::fs::read(&again).unwrap(),
        "seed 5 twice differs"
    );
    assert!(
        std::fs::read(&five).unwrap() != std::fs::read(&six).unwrap(),
        "seeds 5 and 6 give the same file"
    );
    // Not only the ripe.seed metadata differs: the sampled trajectories do.
    let (a, _) = read_parquet(&five);
    let (b, _) = read_parquet(&six);
    assert!(
        i64s(&a, "action") != i64s(&b, "action"),
        "seeds 5 and 6 sample the same actions"
    );
}

// ---------------------------------------------------------------------------------------------
// --column and several files.

/// `batches` with every field renamed through `rename`.
fn renamed(batches: &[RecordBatch], rename: &[(&str, &str)]) -> Vec<RecordBatch> {
    batches
        .iter()
        .map(|b| {
            let fields: Vec<Field> = b
                .schema()
                .fields()
                .iter()
                .map(|f| {
                    let to = rename
                        .iter()
                        .find(|(from, _)| from == f.name())
                        .map_or(f.name().as_str(), |(_, to)| to);
                    f.as_ref().clone().with_name(to)
                })
                .collect();
            RecordBatch::try_new(Arc::new(Schema::new(fields)), b.columns().to_vec()).unwrap()
        })
        .collect()
}

fn kv_refs(kv: &[(String, String)]) -> Vec<(&str, &str)> {
    kv.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect()
}

#[test]
fn column_mapping_gives_the_same_estimates() {
    let dir = TempDir::new().unwrap();
    let (log, eval) = small_gridworld(dir.path(), "g", 300, 2000);
    let (batches, kv) = read_parquet(&log);
    let rename = [
        ("episode", "mdp_id"),
        ("step", "sequence_number"),
        ("state", "obs"),
        ("action", "act"),
        ("reward", "r"),
        ("behavior_prob", "pscore"),
        ("eval_prob", "target_pscore"),
        ("terminal", "done"),
    ];
    let other = dir.path().join("renamed.parquet");
    write_batches(&other, &renamed(&batches, &rename), 2000, &kv_refs(&kv));
    let mut mapping = Vec::new();
    for (canonical, source) in rename {
        mapping.push("--column".to_string());
        mapping.push(format!("{canonical}={source}"));
    }
    for policy in [vec![], vec!["--eval-policy".to_string(), p(&eval)]] {
        let mut a = vec![p(&log)];
        a.extend(policy.clone());
        let want = estimate_json(&a);
        let mut b = vec![p(&other)];
        b.extend(policy.clone());
        b.extend(mapping.clone());
        let got = estimate_json(&b);
        assert_eq!(got["estimates"], want["estimates"], "policy {policy:?}");
        assert_eq!(got["diagnostics"], want["diagnostics"], "policy {policy:?}");
        if policy.is_empty() {
            assert_eq!(
                got["input"]["eval_source"],
                "eval_prob (target_pscore) column"
            );
        }
    }
    // Without the mapping the renamed log is missing its columns.
    let out = ripe().args(["estimate", &p(&other)]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("column episode"));
}

#[test]
fn several_files_a_glob_and_a_folder_give_the_same_estimates() {
    let dir = TempDir::new().unwrap();
    let (log, eval) = small_gridworld(dir.path(), "g", 300, 1 << 20);
    let (batches, kv) = read_parquet(&log);
    assert_eq!(batches.len(), 1);
    let batch = &batches[0];
    let episode = batch
        .column_by_name("episode")
        .unwrap()
        .as_primitive::<Int64Type>();
    // Cut before episodes 100 and 200.
    let cut = |e: i64| (0..episode.len()).find(|&i| episode.value(i) == e).unwrap();
    let bounds = [0, cut(100), cut(200), batch.num_rows()];
    let parts = dir.path().join("parts");
    std::fs::create_dir(&parts).unwrap();
    let mut files = Vec::new();
    for k in 0..3 {
        let path = parts.join(format!("part{k}.parquet"));
        write_batches(
            &path,
            &[batch.slice(bounds[k], bounds[k + 1] - bounds[k])],
            1000,
            &kv_refs(&kv),
        );
        files.push(p(&path));
    }
    let policy = ["--eval-policy".to_string(), p(&eval)];
    let with_policy = |inputs: Vec<String>| {
        let mut a = inputs;
        a.extend_from_slice(&policy);
        estimate_json(&a)
    };
    let want = with_policy(vec![p(&log)]);
    let inputs = [
        files.clone(),
        vec![format!("{}/part*.parquet", parts.display())],
        vec![p(&parts)],
    ];
    for input in inputs {
        let got = with_policy(input.clone());
        assert_eq!(got["input"]["files"], serde_json::json!(files), "{input:?}");
        for key in [
            "episodes",
            "steps",
            "episode_length",
            "terminal_episodes",
            "horizon",
        ] {
            assert_eq!(
                got["diagnostics"][key], want["diagnostics"][key],
                "{key}, {input:?}"
            );
        }
        let (g, w) = (estimates(&got), estimates(&want));
        assert_eq!(g.keys().collect::<Vec<_>>(), w.keys().collect::<Vec<_>>());
        for (name, x) in &w {
            assert!(
                close(g[name], *x, 1e-9),
                "{name}: {} from {input:?}, {x} from one file",
                g[name]
            );
        }
    }
    // `ripe weights` over the parts gives the rows of the whole log.
    let mut a = strings(&["weights"]);
    a.extend(files.clone());
    a.extend(strings(&["-o", "-"]));
    let stream = run_ok(&a);
    let split: Vec<RecordBatch> =
        arrow_ipc::reader::StreamReader::try_new(std::io::Cursor::new(stream), None)
            .unwrap()
            .map(Result::unwrap)
            .collect();
    let whole = run_ok(&strings(&["weights", &p(&log), "-o", "-"]));
    let whole: Vec<RecordBatch> =
        arrow_ipc::reader::StreamReader::try_new(std::io::Cursor::new(whole), None)
            .unwrap()
            .map(Result::unwrap)
            .collect();
    assert_eq!(f64s(&split, "rho"), f64s(&whole, "rho"));
    assert_eq!(i64s(&split, "step"), i64s(&whole, "step"));
}

/// The README's Fig. 7.6 command: a negative `--command` is a value, not a flag, and the
/// plot follows it.
#[test]
fn plot_rollout_takes_a_negative_command() {
    let dir = TempDir::new().unwrap();
    let svg = |degrees: &str| {
        let out = dir.path().join(format!("arm{degrees}.svg"));
        let run = ripe()
            .args([
                "plot-rollout",
                "--joint",
                "LShoulderPitch",
                "--command",
                degrees,
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        std::fs::read_to_string(&out).unwrap()
    };
    let (down, up) = (svg("-15"), svg("10"));
    assert!(
        down.starts_with("<svg") || down.starts_with("<?xml"),
        "{}",
        &down[..50]
    );
    assert_ne!(down, up);
}
