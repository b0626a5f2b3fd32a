//! Throughput of the bootstrap engine, in resampled episodes (or steps) per second, on
//! per-episode statistics made up here (the `ripe estimate` pass that computes them from a
//! log is the `estimate` bench's):
//! - `bootstrap:pdis`: 10 000 resamples of 100 000 episodes (Algorithm 6 over PDIS's terms);
//! - `bootstrap:wdr`: resamples of 100 000 and 10 000 episodes of L = 100 steps, with the
//!   per-step normalisers recomputed on every resample (the matrix form of
//!   `ripe::bound::matrix`). `RIPE_BENCH_FULL=1` runs the full 10 000 resamples of 100 000.
//!
//! Run: `cargo bench --bench bound` (threads: `RAYON_NUM_THREADS`).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ripe::bound::resample::replicates;
use ripe::bound::sample::{PerDecisionTerms, Statistic};

/// Uniform on [0, 1).
fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// WDR's per-step statistics of `m` episodes of `len` steps: running products of ratios
/// in [0.5, 1.5), terms in [−0.5, 0.5), v̂(S_0) in [0, 1).
fn wdr_terms(m: usize, len: usize) -> Statistic {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut t = PerDecisionTerms {
        offsets: vec![0],
        base: Some(Vec::with_capacity(m)),
        ..PerDecisionTerms::default()
    };
    for _ in 0..m {
        let mut w = 1.0;
        for _ in 0..len {
            w *= 0.5 + uniform(&mut rng);
            t.rho.push(w);
            t.x.push(uniform(&mut rng) - 0.5);
        }
        t.offsets.push(t.rho.len());
        if let Some(base) = &mut t.base {
            base.push(uniform(&mut rng));
        }
    }
    Statistic::PerDecision(t)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("bound");
    group.sample_size(10);

    let (m, b) = (100_000u32, 10_000usize);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pdis = Statistic::Mean((0..m).map(|_| uniform(&mut rng)).collect());
    group.throughput(Throughput::Elements(m as u64 * b as u64));
    group.bench_function("bootstrap:pdis b=10000 m=100000", |bench| {
        bench.iter(|| black_box(replicates(&[&pdis], m, 7, b, None).unwrap()))
    });

    let full = std::env::var_os("RIPE_BENCH_FULL").is_some();
    let sizes: &[(u32, usize)] = if full {
        &[(100_000, 10_000)]
    } else {
        &[(100_000, 1_000), (10_000, 1_000)]
    };
    for &(m, b) in sizes {
        let wdr = wdr_terms(m as usize, 100);
        group.throughput(Throughput::Elements(m as u64 * b as u64 * 100));
        group.bench_function(
            format!("bootstrap:wdr b={b} m={m} L=100 (steps)"),
            |bench| bench.iter(|| black_box(replicates(&[&wdr], m, 7, b, None).unwrap())),
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
