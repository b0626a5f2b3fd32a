//! Speed of the grounding models' predictions, the grounded simulator's inner loop (two a
//! control step: f, then f_sim⁻¹): predictions per second on one core for a full linear map
//! and a per-joint one, at the walk engine's shape (J = 15 joints, k = 6 steps of history:
//! 180 inputs).
//!
//! Run: `cargo bench --bench grounding`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use ripe::domains::env::EnvRng;
use ripe::domains::noise::standard_normal;
use ripe::grounding::Encoding;
use ripe::grounding::history::{Samples, input_width};
use ripe::grounding::regressor::{fit_linear, fit_per_joint_linear};

/// The walk engine's joints and steps of history.
const JOINTS: usize = 15;
const HISTORY: usize = 6;
/// Predictions per measured iteration.
const PREDICTIONS: u64 = 1_000;

fn bench(c: &mut Criterion) {
    let p = input_width(JOINTS, HISTORY);
    let mut rng = EnvRng::seed_from_u64(3);
    let rows = 2 * p;
    let mut samples = Samples {
        inputs_dim: p,
        targets_dim: JOINTS,
        ..Samples::default()
    };
    for r in 0..rows {
        samples
            .inputs
            .extend((0..p).map(|_| standard_normal(&mut rng)));
        samples
            .targets
            .extend((0..JOINTS).map(|_| 0.1 * standard_normal(&mut rng)));
        samples.episode.push(r as u64 / 10);
    }
    let all: Vec<usize> = (0..rows).collect();
    let models = [
        ("linear", fit_linear(&samples, &all, Encoding::Raw)),
        (
            "per-joint-linear",
            fit_per_joint_linear(&samples, &all, Encoding::Raw),
        ),
    ];
    let mut group = c.benchmark_group("predict");
    group.throughput(Throughput::Elements(PREDICTIONS));
    for (name, model) in models {
        let model = model.expect("the fit succeeds");
        let mut out = vec![0.0; JOINTS];
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut total = 0.0;
                for r in 0..PREDICTIONS as usize {
                    model.predict(samples.row(r % rows).0, &mut out);
                    total += out[0];
                }
                total
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
