//! Properties every estimate must have whatever the log's layout, and exact answers in the
//! cases where theory pins them down:
//! - the same log gives the same estimates however it is cut into files, row groups and
//!   batches, and bit-identical ones on any thread count;
//! - on-policy data (π_e = π_b) makes every importance-sampling estimator the average return;
//! - on random small logs, the estimators match a direct computation from the rows, WIS lies
//!   within the range of the returns, and the weighted estimators ignore a common scale of π_e;
//! - in a deterministic world seen everywhere, the model is exact, so DR = WDR = MB = v(π_e).

use crate::common;

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::{Array, Int64Array, RecordBatch};
use common::{Rows, gridworld, write_batches};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use proptest::prelude::*;
use ripe::domains::generate::{GridworldOptions, generate_gridworld};
use ripe::estimate::{EstimateOptions, EstimateReport, estimate};
use ripe::estimators::EstimatorKind;
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::{PolicySpec, TabularPolicy};

/// Relative tolerance for "the same estimate": summation order may differ between layouts.
const REL: f64 = 1e-9;

/// |a − b| ≤ rel · max(|a|, |b|, 1): relative for large values, absolute near 0.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}

fn run(inputs: &[PathBuf], policy: Option<&TabularPolicy>, batch_size: usize) -> EstimateReport {
    let log = LogSet::open(inputs, ColumnMap::new(), Needs::all()).unwrap();
    let options = EstimateOptions {
        eval_policy: policy.cloned(),
        batch_size,
        ..EstimateOptions::default()
    };
    estimate(&log, &options).unwrap()
}

fn run_default(inputs: &[PathBuf], policy: Option<&TabularPolicy>) -> EstimateReport {
    run(inputs, policy, EstimateOptions::default().batch_size)
}

/// Every estimate (and standard error) of `got` equals `want`'s within [`REL`], and both read
/// the same episodes and steps.
fn assert_same(want: &EstimateReport, got: &EstimateReport, label: &str) {
    assert_eq!(
        want.estimates.keys().collect::<Vec<_>>(),
        got.estimates.keys().collect::<Vec<_>>(),
        "{label}: different estimators ran"
    );
    for (name, &w) in &want.estimates {
        let g = got.estimates[name];
        assert!(close(w, g, REL), "{label}: {name} = {g}, expected {w}");
    }
    for (name, &w) in &want.diagnostics.std_errors {
        let g = got.diagnostics.std_errors[name];
        assert!(
            close(w, g, REL),
            "{label}: std error of {name} = {g}, expected {w}"
        );
    }
    assert_eq!(
        want.diagnostics.episodes, got.diagnostics.episodes,
        "{label}: episodes"
    );
    assert_eq!(
        want.diagnostics.steps, got.diagnostics.steps,
        "{label}: steps"
    );
    assert_eq!(
        want.diagnostics.episode_length, got.diagnostics.episode_length,
        "{label}: lengths"
    );
    assert_eq!(
        want.diagnostics.horizon, got.diagnostics.horizon,
        "{label}: horizon"
    );
    assert_eq!(
        want.diagnostics.model_pairs, got.diagnostics.model_pairs,
        "{label}: model pairs"
    );
}

/// Every estimate, standard error and weight diagnostic of `a` and `b` has the same bits.
fn assert_bit_identical(a: &EstimateReport, b: &EstimateReport, label: &str) {
    let bits = |m: &BTreeMap<String, f64>| {
        m.iter()
            .map(|(k, v)| (k.clone(), v.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        bits(&a.estimates),
        bits(&b.estimates),
        "{label}: estimates differ in their bits"
    );
    assert_eq!(
        bits(&a.diagnostics.std_errors),
        bits(&b.diagnostics.std_errors),
        "{label}: std errors differ"
    );
    let opt_bits = |x: Option<f64>| x.map(f64::to_bits);
    assert_eq!(
        opt_bits(a.diagnostics.effective_sample_size),
        opt_bits(b.diagnostics.effective_sample_size),
        "{label}: ESS"
    );
    assert_eq!(
        opt_bits(a.diagnostics.max_weight_share),
        opt_bits(b.diagnostics.max_weight_share),
        "{label}: max share"
    );
    assert_eq!(a, b, "{label}: reports differ");
}

/// The whole file as one record batch, and its key-value metadata.
fn read_whole(path: &Path) -> (RecordBatch, Vec<(String, String)>) {
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap()).unwrap();
    let meta = builder.metadata().file_metadata();
    let rows = usize::try_from(meta.num_rows()).unwrap();
    let kv: Vec<(String, String)> = meta
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .filter_map(|k| k.value.clone().map(|v| (k.key.clone(), v)))
                .collect()
        })
        .unwrap_or_default();
    let batches: Vec<RecordBatch> = builder
        .with_batch_size(rows)
        .build()
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(batches.len(), 1, "expected one batch of {rows} rows");
    (batches.into_iter().next().unwrap(), kv)
}

/// Row indices where an episode starts.
fn episode_starts(batch: &RecordBatch) -> Vec<usize> {
    let episode = batch
        .column_by_name("episode")
        .unwrap()
        .as_any()
        .downcast_ref::<Int64Array>()
        .unwrap();
    (0..episode.len())
        .filter(|&i| i == 0 || episode.value(i) != episode.value(i - 1))
        .collect()
}

/// A slippery grid-world log (slip 0.2, seed 11) of `episodes` episodes in one file with one
/// row group; returns (log, π_e, the reference report from that file). Every episode has its
/// own random stream, so a shorter log is a prefix of a longer one.
///
/// Decoding costs about a millisecond per row group in the debug profile, so the layouts with
/// tiny row groups use the shorter logs (about 32 steps per episode: 300 episodes ≈ 9,700
/// rows, 100 ≈ 3,200, 50 ≈ 1,600).
fn slippery(dir: &Path, episodes: u64) -> (PathBuf, TabularPolicy, EstimateReport) {
    let (log, _, eval, _) = gridworld(dir, &format!("base{episodes}"), episodes, 0.2, 11, 1 << 20);
    let (_, policy) = PolicySpec::load(&eval).unwrap();
    let reference = run_default(std::slice::from_ref(&log), Some(&policy));
    for kind in EstimatorKind::ALL {
        assert!(
            reference.estimates.contains_key(kind.name()),
            "{} did not run: {:?}",
            kind,
            reference.diagnostics.unavailable
        );
    }
    assert_eq!(reference.diagnostics.episodes, episodes);
    (log, policy, reference)
}

/// Writes `log` again at `path` with row groups of `rows` rows, checking that it has them.
fn rewrite(log: &Path, path: &Path, rows: usize) -> PathBuf {
    let (batch, kv) = read_whole(log);
    let kv: Vec<(&str, &str)> = kv.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    write_batches(path, std::slice::from_ref(&batch), rows, &kv);
    let opened = LogSet::open(&[path], ColumnMap::new(), Needs::all()).unwrap();
    assert_eq!(
        opened.files[0].row_groups.len(),
        batch.num_rows().div_ceil(rows),
        "row groups of {rows}"
    );
    path.to_path_buf()
}

/// Writes `log` again as three files `part-0..2.parquet` in `dir`, cut at episode boundaries
/// near a third and two thirds of the rows, with `row_group_size` rows per row group.
fn split_in_three(log: &Path, dir: &Path, row_group_size: usize) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let (batch, kv) = read_whole(log);
    let kv: Vec<(&str, &str)> = kv.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
    let starts = episode_starts(&batch);
    let n = batch.num_rows();
    let cut = |target: usize| starts.iter().copied().find(|&s| s >= target).unwrap();
    let bounds = [0, cut(n / 3), cut(2 * n / 3), n];
    assert!(
        bounds.windows(2).all(|w| w[0] < w[1]),
        "degenerate split {bounds:?}"
    );
    (0..3)
        .map(|k| {
            let path = dir.join(format!("part-{k}.parquet"));
            let part = batch.slice(bounds[k], bounds[k + 1] - bounds[k]);
            write_batches(&path, &[part], row_group_size, &kv);
            path
        })
        .collect()
}

#[test]
fn splitting_into_files_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (log, policy, reference) = slippery(dir.path(), 300);
    let parts_dir = dir.path().join("parts");
    let parts = split_in_three(&log, &parts_dir, 1 << 20);

    let listed = run_default(&parts, Some(&policy));
    assert_eq!(listed.input.files.len(), 3);
    assert_same(&reference, &listed, "three files, listed");

    let pattern = parts_dir.join("part-*.parquet");
    let globbed = run_default(&[pattern], Some(&policy));
    assert_eq!(globbed.input.files, listed.input.files);
    assert_same(&reference, &globbed, "three files, glob");

    let folder = run_default(std::slice::from_ref(&parts_dir), Some(&policy));
    assert_eq!(folder.input.files, listed.input.files);
    assert_same(&reference, &folder, "three files, folder");

    // Small row groups inside the split files too: episodes span row groups, and a file ends
    // in the middle of a row group's worth of rows.
    let (short, policy, reference) = slippery(dir.path(), 100);
    let small = split_in_three(&short, &dir.path().join("parts7"), 7);
    assert_same(
        &reference,
        &run(&small, Some(&policy), 3),
        "three files, row groups of 7, batches of 3",
    );
}

#[test]
fn row_group_size_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (log, policy, reference) = slippery(dir.path(), 300);
    let big = rewrite(&log, &dir.path().join("rg65536.parquet"), 65_536);
    assert_same(
        &reference,
        &run_default(&[big], Some(&policy)),
        "row groups of 65536",
    );

    let (log, policy, reference) = slippery(dir.path(), 100);
    let seven = rewrite(&log, &dir.path().join("rg7.parquet"), 7);
    assert_same(
        &reference,
        &run_default(&[seven], Some(&policy)),
        "row groups of 7",
    );
    // The generator's own writer with small row groups gives the same log too.
    let (generated, _, _, _) = gridworld(dir.path(), "gen7", 100, 0.2, 11, 7);
    assert_same(
        &reference,
        &run_default(&[generated], Some(&policy)),
        "generated with row groups of 7",
    );

    let (log, policy, reference) = slippery(dir.path(), 50);
    let one = rewrite(&log, &dir.path().join("rg1.parquet"), 1);
    assert_same(
        &reference,
        &run_default(&[one], Some(&policy)),
        "row groups of 1",
    );
}

#[test]
fn batch_size_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (log, policy, reference) = slippery(dir.path(), 300);
    for batch_size in [1, 2, 3, 8192] {
        let whole = run(std::slice::from_ref(&log), Some(&policy), batch_size);
        assert_same(&reference, &whole, &format!("batches of {batch_size}"));
    }
    // Batches smaller than row groups smaller than episodes.
    let (log, policy, reference) = slippery(dir.path(), 100);
    let seven = rewrite(&log, &dir.path().join("rg7.parquet"), 7);
    for batch_size in [1, 2, 3] {
        let grouped = run(std::slice::from_ref(&seven), Some(&policy), batch_size);
        assert_same(
            &reference,
            &grouped,
            &format!("row groups of 7, batches of {batch_size}"),
        );
    }
}

#[test]
fn thread_count_changes_no_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (log, policy, reference) = slippery(dir.path(), 100);
    // Many row groups, so the scan decodes several at once and merges their states.
    let seven = rewrite(&log, &dir.path().join("rg7.parquet"), 7);
    let parts = split_in_three(&log, &dir.path().join("parts"), 5);
    let on = |threads: usize, inputs: &[PathBuf], batch_size: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run(inputs, Some(&policy), batch_size))
    };
    for (inputs, batch_size, label) in [
        (vec![log.clone()], 8192, "one row group"),
        (vec![seven.clone()], 8192, "row groups of 7"),
        (vec![seven], 3, "row groups of 7, batches of 3"),
        (parts, 2, "three files, row groups of 5, batches of 2"),
    ] {
        let one = on(1, &inputs, batch_size);
        let two = on(2, &inputs, batch_size);
        assert_bit_identical(&one, &two, label);
        assert_same(&reference, &one, label);
    }
}

#[test]
fn on_policy_importance_sampling_is_the_average_return() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("on_policy.parquet");
    let options = GridworldOptions {
        episodes: 300,
        slip: 0.2,
        seed: 5,
        eval_strength: 0.5,
        behavior_strength: 0.5,
        ..GridworldOptions::default()
    };
    let summary = generate_gridworld(&options, &out).unwrap();
    assert_eq!(Some(summary.true_value), summary.behavior_value);
    let (_, policy) = PolicySpec::load(&summary.eval_policy).unwrap();
    // π_e(A_t|S_t) from the eval_prob column, then from the policy file.
    for (label, policy) in [("eval_prob column", None), ("policy file", Some(&policy))] {
        let report = run_default(std::slice::from_ref(&out), policy);
        let mc = report.estimates["on_policy_mc"];
        for name in ["is", "wis", "pdis", "pdwis"] {
            let v = report.estimates[name];
            assert!(
                close(v, mc, 1e-9),
                "{label}: {name} = {v}, on_policy_mc = {mc}"
            );
        }
        // Every weight is 1, so the effective sample size is m.
        assert_eq!(report.diagnostics.max_weight, Some(1.0), "{label}");
        let ess = report.diagnostics.effective_sample_size.unwrap();
        assert!(close(ess, 300.0, 1e-9), "{label}: ESS = {ess}");
    }
}

#[test]
fn deterministic_world_makes_the_model_estimators_exact() {
    let dir = tempfile::tempdir().unwrap();
    let (log, _, eval, true_value) = gridworld(dir.path(), "det", 2000, 0.0, 3, 1 << 20);
    let (_, policy) = PolicySpec::load(&eval).unwrap();
    let report = run_default(&[log], Some(&policy));
    let d = &report.diagnostics;
    let exact = d.true_value.expect("the generator writes ripe.true_value");
    assert_eq!(exact, true_value);
    // Every (s, a) with s not the goal is reachable: 15 states × 4 actions, each seen at least
    // twice, so the tabular model is the true deterministic model.
    assert_eq!(d.model_pairs, Some(15 * 4));
    assert_eq!(d.rare_pair_share, Some(0.0));
    for name in ["dr", "wdr", "mb"] {
        let v = report.estimates[name];
        assert!(
            (v - exact).abs() <= 1e-9,
            "{name} = {v}, exact v(π_e) = {exact}"
        );
    }
    // The importance-sampling estimates are only estimates: not the exact value.
    assert!((report.estimates["is"] - exact).abs() > 1e-6);
}

// ---------------------------------------------------------------------------------------
// Random small discrete logs.

/// One step: (state, action, reward, π_b(a|s), π_e(a|s)).
type Step = (i64, i64, f64, f64, f64);

fn episodes_strategy() -> impl Strategy<Value = Vec<Vec<Step>>> {
    let step = (0i64..4, 0i64..3, -5.0f64..5.0, 0.01f64..=1.0, 0.01f64..=1.0);
    prop::collection::vec(prop::collection::vec(step, 1..=6), 2..=8)
}

/// The estimators computed directly from the definitions of Section 2.2.3.1, with γ = 1,
/// L = the longest episode and ended episodes absorbing (weight frozen, reward 0).
struct Direct {
    returns: Vec<f64>,
    is: f64,
    wis: f64,
    pdis: f64,
    pdwis: f64,
    mc: f64,
}

fn direct(episodes: &[Vec<Step>]) -> Direct {
    let m = episodes.len() as f64;
    let rho: Vec<Vec<f64>> = episodes
        .iter()
        .map(|ep| {
            ep.iter()
                .scan(1.0, |w, &(_, _, _, pb, pe)| {
                    *w *= pe / pb;
                    Some(*w)
                })
                .collect()
        })
        .collect();
    let returns: Vec<f64> = episodes
        .iter()
        .map(|ep| ep.iter().map(|s| s.2).sum())
        .collect();
    let full: Vec<f64> = rho.iter().map(|r| *r.last().unwrap()).collect();
    let is = full.iter().zip(&returns).map(|(w, g)| w * g).sum::<f64>() / m;
    let wis = full.iter().zip(&returns).map(|(w, g)| w * g).sum::<f64>() / full.iter().sum::<f64>();
    let pdis = episodes
        .iter()
        .zip(&rho)
        .map(|(ep, r)| ep.iter().zip(r).map(|(s, w)| w * s.2).sum::<f64>())
        .sum::<f64>()
        / m;
    let horizon = episodes.iter().map(Vec::len).max().unwrap();
    let pdwis = (0..horizon)
        .map(|t| {
            let num: f64 = episodes
                .iter()
                .zip(&rho)
                .filter(|(ep, _)| ep.len() > t)
                .map(|(ep, r)| r[t] * ep[t].2)
                .sum();
            let den: f64 = rho.iter().map(|r| r[t.min(r.len() - 1)]).sum();
            num / den
        })
        .sum();
    let mc = returns.iter().sum::<f64>() / m;
    Direct {
        returns,
        is,
        wis,
        pdis,
        pdwis,
        mc,
    }
}

/// Writes `episodes` as a log with an eval_prob column, episode ids from `first_id`.
fn write_log(path: &Path, episodes: &[Vec<Step>], first_id: i64) {
    let refs: Vec<&[Step]> = episodes.iter().map(Vec::as_slice).collect();
    let mut rows = Rows::from_episodes(&refs);
    rows.episode.iter_mut().for_each(|e| *e += first_id);
    rows.write(path, 1 << 20);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn random_discrete_logs(episodes in episodes_strategy(), split in any::<prop::sample::Index>(), u in 0.1f64..=1.0) {
        let dir = tempfile::tempdir().unwrap();
        let whole = dir.path().join("whole.parquet");
        write_log(&whole, &episodes, 0);
        let report = run_default(std::slice::from_ref(&whole), None);
        let want = direct(&episodes);

        // The estimators match their definitions.
        for (name, value) in [("is", want.is), ("wis", want.wis), ("pdis", want.pdis), ("pdwis", want.pdwis), ("on_policy_mc", want.mc)] {
            let got = report.estimates[name];
            prop_assert!(close(got, value, REL), "{} = {}, direct computation {}", name, got, value);
        }

        // WIS is a convex combination of the returns.
        let lo = want.returns.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = want.returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let wis = report.estimates["wis"];
        let slack = 1e-9 * lo.abs().max(hi.abs()).max(1.0);
        prop_assert!(lo - slack <= wis && wis <= hi + slack, "WIS {} outside [{}, {}]", wis, lo, hi);

        // Two files cut at a random episode boundary: the same estimates.
        let k = 1 + split.index(episodes.len() - 1);
        let (a, b) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
        write_log(&a, &episodes[..k], 0);
        write_log(&b, &episodes[k..], k as i64);
        let parts = run_default(&[a, b], None);
        for (name, &w) in &report.estimates {
            let g = parts.estimates[name];
            prop_assert!(close(w, g, REL), "split after {} episodes: {} = {}, one file {}", k, name, g, w);
        }
        prop_assert_eq!(parts.diagnostics.episodes, episodes.len() as u64);

        // π_e scaled by a common c (kept ≤ 1): every full weight scales by c^ℓ and every ρ_t
        // by c^(t+1). That is a common factor of WIS's and PDWIS's normalisers only when every
        // episode has the same length ℓ, so cut every episode to the shortest length first.
        let len = episodes.iter().map(Vec::len).min().unwrap();
        let equal: Vec<Vec<Step>> = episodes.iter().map(|ep| ep[..len].to_vec()).collect();
        let max_pe = equal.iter().flatten().map(|s| s.4).fold(0.0, f64::max);
        let c = u / max_pe;
        let scaled: Vec<Vec<Step>> = equal
            .iter()
            .map(|ep| ep.iter().map(|&(s, a, r, pb, pe)| (s, a, r, pb, (c * pe).min(1.0))).collect())
            .collect();
        let (p, q) = (dir.path().join("equal.parquet"), dir.path().join("scaled.parquet"));
        write_log(&p, &equal, 0);
        write_log(&q, &scaled, 0);
        let (before, after) = (run_default(&[p], None), run_default(&[q], None));
        for name in ["wis", "pdwis"] {
            let (x, y) = (before.estimates[name], after.estimates[name]);
            prop_assert!(close(x, y, REL), "c = {}: {} = {} scaled, {} unscaled", c, name, y, x);
        }
        // IS, a plain mean of ρ_ℓ g, scales by exactly c^ℓ.
        let (x, y) = (before.estimates["is"], after.estimates["is"]);
        let factor = c.powi(len as i32);
        prop_assert!(close(y, factor * x, REL), "c = {}, ℓ = {}: IS = {} scaled, {} · {} expected", c, len, y, factor, x);
    }
}
