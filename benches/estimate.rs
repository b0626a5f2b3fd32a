//! Throughput of `ripe estimate` end to end — Parquet decode, weights, estimators — in steps
//! per second, on a generated slippery grid-world log.
//!
//! Run: `cargo bench --bench estimate` (log size: `RIPE_BENCH_EPISODES`, default 400 000
//! episodes ≈ 11 million steps; threads: `RAYON_NUM_THREADS`).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ripe::domains::generate::{GridworldOptions, generate_gridworld};
use ripe::estimate::{EstimateOptions, estimate};
use ripe::estimators::EstimatorKind;
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::PolicySpec;

fn bench(c: &mut Criterion) {
    let episodes: u64 = std::env::var("RIPE_BENCH_EPISODES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(400_000);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("bench.parquet");
    let options = GridworldOptions {
        episodes,
        slip: 0.1,
        seed: 3,
        ..GridworldOptions::default()
    };
    let summary = generate_gridworld(&options, &path).expect("the benchmark log");
    let (_, policy) = PolicySpec::load(&summary.eval_policy).expect("the evaluation policy");
    let log = LogSet::open(&[&path], ColumnMap::new(), Needs::default()).expect("the log");

    let mut group = c.benchmark_group("estimate");
    group.sample_size(10);
    group.throughput(Throughput::Elements(summary.steps));
    let cases: [(&str, Vec<EstimatorKind>, bool); 4] = [
        ("decode+mc", vec![EstimatorKind::OnPolicyMc], false),
        (
            "is-family(eval_prob column)",
            vec![
                EstimatorKind::Is,
                EstimatorKind::Wis,
                EstimatorKind::Pdis,
                EstimatorKind::Pdwis,
            ],
            false,
        ),
        (
            "is-family(policy file)",
            vec![
                EstimatorKind::Is,
                EstimatorKind::Wis,
                EstimatorKind::Pdis,
                EstimatorKind::Pdwis,
            ],
            true,
        ),
        ("all(two passes)", EstimatorKind::ALL.to_vec(), true),
    ];
    for (name, estimators, with_policy) in cases {
        let options = EstimateOptions {
            estimators,
            eval_policy: with_policy.then(|| policy.clone()),
            ..EstimateOptions::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| black_box(estimate(&log, &options).expect("estimates")))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
