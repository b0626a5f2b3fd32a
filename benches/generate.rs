//! Throughput of `ripe generate` to Parquet — sampling in parallel over episodes, encoding on
//! the sink's own threads — in steps per second, for each domain (Monte Carlo truth off).
//!
//! Run: `cargo bench --bench generate` (steps per domain: `RIPE_BENCH_STEPS`, default about
//! 2 million; threads: `RAYON_NUM_THREADS`; one domain: `cargo bench --bench generate -- lds`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ripe::domains::catalog::{self, Domain, DomainOptions, PolicyOverrides};
use ripe::domains::generate::GenerateOptions;

fn bench(c: &mut Criterion) {
    let steps: u64 = std::env::var("RIPE_BENCH_STEPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000_000);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let out = dir.path().join("bench.parquet");
    let domain_options = DomainOptions::default();
    let mut group = c.benchmark_group("generate");
    group.sample_size(10);
    for domain in Domain::ALL {
        let run = |episodes: u64| {
            let options = GenerateOptions {
                episodes,
                seed: 1,
                ..GenerateOptions::default()
            };
            catalog::generate_domain(
                domain,
                &domain_options,
                PolicyOverrides::default(),
                2,
                &options,
                &out,
            )
            .expect("a generated log")
        };
        // Size each domain's run from a pilot's mean episode length, so every run has about
        // `steps` steps whatever the domain's horizon.
        let pilot = run(1000);
        let episodes = (steps * 1000 / pilot.steps.max(1)).max(1);
        group.throughput(Throughput::Elements(run(episodes).steps));
        group.bench_function(domain.name(), |b| b.iter(|| run(episodes)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
