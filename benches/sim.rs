//! Speed of the bundled NAO simulator: control steps (10 ms cycles) per second on one core,
//! in each bundled world, with a swaying command so the body switches support and the
//! actuators work.
//!
//! Run: `cargo bench --bench sim` (one world: `cargo bench --bench sim -- real`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use ripe::domains::env::EnvRng;
use ripe::sim::Joint;
use ripe::sim::robot::{Robot, STAND};
use ripe::sim::world::{BUNDLED, World};

/// Control steps per measured iteration.
const STEPS: u64 = 10_000;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim");
    group.throughput(Throughput::Elements(STEPS));
    for name in BUNDLED {
        let world = World::bundled(name).expect("a bundled world");
        let mut robot = Robot::new(&world);
        let commands: Vec<[f64; 15]> = (0..100)
            .map(|t| {
                let mut c = STAND;
                let phase = (t as f64 * std::f64::consts::TAU / 100.0).sin();
                c[Joint::LHipRoll.index()] = 0.08 * phase;
                c[Joint::RHipRoll.index()] = 0.08 * phase;
                c[Joint::LAnkleRoll.index()] = -0.08 * phase;
                c[Joint::RAnkleRoll.index()] = -0.08 * phase;
                c[Joint::LShoulderPitch.index()] = 1.2 + 0.3 * phase;
                c
            })
            .collect();
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut rng = EnvRng::seed_from_u64(1);
                robot.reset(&mut rng);
                for t in 0..STEPS as usize {
                    robot.step(&commands[t % commands.len()], &mut rng);
                }
                robot.sensors().pelvis[0]
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
