//! Steps per second of each continuous domain under a fixed action, printed, never asserted:
//! `cargo test --release --lib throughput -- --ignored --nocapture`.

use std::hint::black_box;
use std::time::Instant;

use super::acrobot::Acrobot;
use super::cartpole::CartPole;
use super::cartpole_swingup::CartpoleSwingup;
use super::cliff_world::CliffWorld;
use super::env::{Environment, Point};
use super::lds::Lds;
use super::sample::episode_rng;

/// Steps `env` `steps` times with `action`, observing each state and resetting at terminals
/// and every L steps, and returns steps per second.
fn steps_per_second<E: Environment>(env: &E, action: &Point, steps: usize) -> f64 {
    let info = env.info();
    let mut obs = info.observation.point();
    let mut rng = episode_rng(1, 0);
    let mut state = env.reset(&mut rng);
    let mut t = 0;
    let mut total = 0.0;
    let start = Instant::now();
    for _ in 0..steps {
        env.observe(&state, &mut obs);
        let tr = env.step(&mut state, black_box(action), &mut rng);
        total += tr.reward;
        t += 1;
        if tr.terminal || t == info.horizon {
            state = env.reset(&mut rng);
            t = 0;
        }
    }
    black_box(total);
    steps as f64 / start.elapsed().as_secs_f64()
}

#[test]
#[ignore = "a measurement: run in release with --ignored --nocapture"]
fn throughput() {
    let n = 5_000_000;
    let rows = [
        (
            "lds",
            steps_per_second(&Lds::default(), &Point::Vector(vec![0.3, -0.2]), n),
        ),
        (
            "cliff-world",
            steps_per_second(&CliffWorld::default(), &Point::Vector(vec![1.0, 0.1]), n),
        ),
        (
            "cartpole",
            steps_per_second(&CartPole::default(), &Point::Discrete(1), n),
        ),
        (
            "cartpole-swingup",
            steps_per_second(&CartpoleSwingup::new(), &Point::Vector(vec![3.0]), n),
        ),
        (
            "acrobot",
            steps_per_second(&Acrobot::new(), &Point::Vector(vec![1.0]), n),
        ),
    ];
    println!();
    for (name, rate) in rows {
        println!("{name:>17}: {:>7.1} M steps/s", rate / 1e6);
    }
}
