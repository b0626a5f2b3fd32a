//! Throughput of the bootstrap engine: `bootstrap:pdis` (Algorithm 6 over PDIS's per-episode
//! terms), 10 000 resamples of 100 000 episodes, in resampled episodes per second. The
//! per-episode terms are computed once by the `ripe estimate` pass (see the `estimate`
//! bench); this measures the resampling that follows.
//!
//! Run: `cargo bench --bench bound` (threads: `RAYON_NUM_THREADS`).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ripe::bound::resample::replicates;
use ripe::bound::sample::Statistic;

fn bench(c: &mut Criterion) {
    let (m, b) = (100_000u32, 10_000usize);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let terms: Vec<f64> = (0..m)
        .map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        .collect();
    let pdis = Statistic::Mean(terms);
    let mut group = c.benchmark_group("bound");
    group.sample_size(10);
    group.throughput(Throughput::Elements(m as u64 * b as u64));
    group.bench_function("bootstrap:pdis b=10000 m=100000", |bench| {
        bench.iter(|| black_box(replicates(&[&pdis], m, 7, b)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
