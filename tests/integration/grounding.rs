//! GAT's grounding on a synthetic multi-joint system (Section 7.4, the shape of Fig. 7.6):
//! a "simulator" whose joints reach their commands at once, and a "real world" with a
//! first-order lag, a one-step command delay and per-joint gain errors.

use ripe::domains::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};
use ripe::domains::noise::standard_normal;
use ripe::grounding::history::{Direction, History, samples};
use ripe::grounding::regressor::{Encoding, ModelSpec};
use ripe::grounding::{
    Grounded, Grounding, GroundingOptions, JointEnvironment, JointLog, NoiseEnvelope, record,
    record_log,
};
use ripe::learn::train::MlpTraining;
use ripe::policies::features::FeatureMap;
use ripe::policies::gaussian::GaussianLinearPolicy;
use ripe::ris::mlp::MlpArchitecture;

const JOINTS: usize = 3;
/// The commands' frequency in radians per step.
const OMEGA: f64 = 0.15;
const HORIZON: usize = 100;

/// The joints: x_{t+1} = x_t + β (K ⊙ a_{t−d} − x_t) + σ Z, and, with `saturation` v,
/// the change passed through v tanh(·/v) (a speed limit no linear model fits).
#[derive(Debug, Clone)]
struct Joints {
    lag: f64,
    delay: bool,
    gain: [f64; JOINTS],
    noise: f64,
    saturation: Option<f64>,
}

impl Joints {
    /// The simulator: β = 1, no delay, K = 1, no noise.
    fn sim() -> Self {
        Joints {
            lag: 1.0,
            delay: false,
            gain: [1.0; JOINTS],
            noise: 0.0,
            saturation: None,
        }
    }

    /// The real world: β = 0.3, a one-step delay, K = (0.8, 0.9, 1.15), σ = 10⁻³.
    fn real() -> Self {
        Joints {
            lag: 0.3,
            delay: true,
            gain: [0.8, 0.9, 1.15],
            noise: 1e-3,
            saturation: None,
        }
    }
}

/// x_t, a_{t−1} (x_0 before the first command), t.
#[derive(Debug, Clone)]
struct JointState {
    x: [f64; JOINTS],
    previous: [f64; JOINTS],
    t: usize,
}

impl Environment for Joints {
    type State = JointState;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "joints".into(),
            observation: Space::unbounded(JOINTS + 2),
            action: Space::unbounded(JOINTS),
            horizon: HORIZON,
            gamma: 1.0,
            constants: Vec::new(),
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> JointState {
        let mut x = [0.0; JOINTS];
        x.iter_mut().for_each(|v| *v = 0.1 * standard_normal(rng));
        JointState {
            x,
            previous: x,
            t: 0,
        }
    }

    fn observe(&self, s: &JointState, out: &mut Point) {
        let v = out.vector_mut(JOINTS + 2);
        v[..JOINTS].copy_from_slice(&s.x);
        v[JOINTS] = (OMEGA * s.t as f64).sin();
        v[JOINTS + 1] = (OMEGA * s.t as f64).cos();
    }

    fn step(&self, s: &mut JointState, action: &Point, rng: &mut EnvRng) -> Transition {
        let a = action.as_vector().expect("vector commands");
        let used = if self.delay {
            s.previous
        } else {
            [a[0], a[1], a[2]]
        };
        for ((x, &u), &k) in s.x.iter_mut().zip(&used).zip(&self.gain) {
            let mut change = self.lag * (k * u - *x);
            if let Some(v) = self.saturation {
                change = v * (change / v).tanh();
            }
            *x += change + self.noise * standard_normal(rng);
        }
        s.previous.copy_from_slice(a);
        s.t += 1;
        Transition {
            reward: -s.x.iter().map(|v| v * v).sum::<f64>(),
            terminal: false,
        }
    }
}

impl JointEnvironment for Joints {
    fn joints(&self) -> usize {
        JOINTS
    }

    fn positions(&self, s: &JointState, out: &mut [f64]) {
        out.copy_from_slice(&s.x);
    }
}

/// a_j = b_j + A sin(ω t + φ_j) + N(0, σ²): a fixed sinusoidal policy on φ = (1, x, sin, cos).
fn sinusoid(noise: f64) -> GaussianLinearPolicy {
    let rows: Vec<Vec<f64>> = (0..JOINTS)
        .map(|j| {
            let phase = j as f64 * 1.3;
            let mut row = vec![0.0; JOINTS + 3];
            row[0] = -0.2 + 0.1 * j as f64;
            row[JOINTS + 1] = 0.5 * phase.cos();
            row[JOINTS + 2] = 0.5 * phase.sin();
            row
        })
        .collect();
    GaussianLinearPolicy::new(
        FeatureMap::identity(JOINTS + 2),
        &rows,
        &[noise.ln(); JOINTS],
        false,
    )
    .unwrap()
}

/// A constant command c on every joint (σ = 10⁻⁹).
fn constant(c: f64) -> GaussianLinearPolicy {
    commands(&[c; JOINTS])
}

/// Grounding fitted from 50 real and 50 simulator episodes of the sinusoid (Section 7.4.1.2).
fn ground(real: &Joints, options: &GroundingOptions) -> Grounding {
    let policy = sinusoid(0.05);
    let real_log = record_log(real, &policy, HORIZON, 1, (0, 50)).unwrap();
    let sim_log = record_log(&Joints::sim(), &policy, HORIZON, 2, (0, 50)).unwrap();
    Grounding::fit(&real_log, &sim_log, options).unwrap()
}

/// Root mean squared difference of two position sequences.
fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn grounded_trajectories_match_the_real_world_far_better_than_the_plain_simulator() {
    let real = Joints::real();
    let grounding = ground(&real, &GroundingOptions::default());
    let grounded = Grounded::new(Joints::sim(), grounding.clone(), 1.0).unwrap();
    // Fig. 7.6: a constant −15° command from rest, and the sinusoid, on held-out seeds.
    for (name, policy, bound) in [
        ("−15° step", constant(-15f64.to_radians()), 0.1),
        ("sinusoid", sinusoid(0.05), 0.1),
    ] {
        let (mut plain_err, mut grounded_err) = (0.0, 0.0);
        for e in 0..10 {
            let (r, _) = record(&real, &policy, HORIZON, 99, e);
            let (s, _) = record(&Joints::sim(), &policy, HORIZON, 99, e);
            let (g, _) = record(&grounded, &policy, HORIZON, 99, e);
            plain_err += rms(&s, &r) / 10.0;
            grounded_err += rms(&g, &r) / 10.0;
        }
        println!(
            "{name}: RMS position error vs real: plain sim {plain_err:.4} rad, grounded {grounded_err:.4} rad"
        );
        assert!(
            grounded_err < bound * plain_err,
            "{name}: grounded {grounded_err} vs plain {plain_err}"
        );
    }
}

#[test]
fn one_step_predictions_match_held_out_real_transitions() {
    // The test: with a delay and gain errors in real, the grounded simulator's next
    // positions match real ones on held-out episodes better than the plain simulator's.
    let real = Joints::real();
    let grounding = ground(&real, &GroundingOptions::default());
    let held = record_log(&real, &sinusoid(0.05), HORIZON, 7, (0, 10)).unwrap();
    let (mut plain, mut grounded, mut n) = (0.0, 0.0, 0.0);
    for e in 0..held.episodes() {
        let (pos, cmd) = held.episode(e);
        let mut agent = History::new(&pos[..JOINTS], 2).unwrap();
        let mut applied = agent.clone();
        let mut g = [0.0; JOINTS];
        for (t, a) in cmd.chunks_exact(JOINTS).enumerate() {
            let next = &pos[(t + 1) * JOINTS..(t + 2) * JOINTS];
            grounding.transform((&agent, &applied), a, 1.0, &mut g);
            // The simulator's joints reach their command: x_{t+1} = g_t or a_t.
            plain += rms(a, next).powi(2);
            grounded += rms(&g, next).powi(2);
            n += 1.0;
            agent.advance(a, next);
            applied.advance(&g, next);
        }
    }
    let (plain, grounded) = ((plain / n).sqrt(), (grounded / n).sqrt());
    println!("one-step RMS error vs real: plain {plain:.5} rad, grounded {grounded:.5} rad");
    // Real's own noise is 10⁻³ per step: the grounded error is near it.
    assert!(
        grounded < 2e-3 && plain > 0.05,
        "plain {plain}, grounded {grounded}"
    );
}

#[test]
fn a_grounded_simulators_log_holds_the_commands_g_applied() {
    // The simulator's joints reach their command in one step (x_{t+1} = a_t), so a log of the
    // simulator's own transitions has x_{t+1} = command_t: the grounded log's commands are g's,
    // which differ from the policy's (real's gains and delay make g move them).
    let grounded = Grounded::new(
        Joints::sim(),
        ground(&Joints::real(), &GroundingOptions::default()),
        1.0,
    )
    .unwrap();
    let policy = sinusoid(0.05);
    for e in 0..3 {
        let (x, g) = record(&grounded, &policy, HORIZON, 4, e);
        let next = &x[JOINTS..];
        let off = next
            .iter()
            .zip(&g)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(off < 1e-12, "x_(t+1) − g_t up to {off}");
        let (_, a) = record(&Joints::sim(), &policy, HORIZON, 4, e);
        assert!(
            rms(&a, &g) > 0.05,
            "g moved the commands by {}",
            rms(&a, &g)
        );
    }
}

#[test]
fn alpha_zero_is_the_plain_simulator_bit_for_bit() {
    let grounding = ground(&Joints::real(), &GroundingOptions::default());
    let grounded = Grounded::new(Joints::sim(), grounding, 0.0).unwrap();
    let policy = sinusoid(0.05);
    for e in 0..5 {
        let plain = record(&Joints::sim(), &policy, HORIZON, 3, e);
        let zero = record(&grounded, &policy, HORIZON, 3, e);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&plain.0), bits(&zero.0));
        assert_eq!(bits(&plain.1), bits(&zero.1));
    }
    assert!(
        Grounded::new(
            Joints::sim(),
            ground(&Joints::real(), &GroundingOptions::default()),
            1.5
        )
        .is_err()
    );
}

#[test]
fn a_real_world_equal_to_the_simulator_makes_g_the_identity() {
    let grounding = ground(&Joints::sim(), &GroundingOptions::default());
    let policy = sinusoid(0.05);
    let grounded = Grounded::new(Joints::sim(), grounding, 1.0).unwrap();
    let (plain, _) = record(&Joints::sim(), &policy, HORIZON, 5, 0);
    let (g, _) = record(&grounded, &policy, HORIZON, 5, 0);
    let err = rms(&plain, &g);
    assert!(err < 1e-9, "g moved the simulator by {err}");
}

#[test]
fn linear_models_recover_the_known_dynamics() {
    // Noise-free real world: Δx_t = β (K_j a_{t−1} − x_t), so f's coefficients on x_t are −β,
    // on a_{t−1} β K_j, and 0 elsewhere (intercept, x_{t−1}, a_t).
    let real = Joints {
        noise: 0.0,
        ..Joints::real()
    };
    let log = record_log(&real, &sinusoid(0.05), HORIZON, 11, (0, 20)).unwrap();
    let s = samples(&log, 2, Direction::Forward).unwrap();
    let rows: Vec<usize> = (0..s.len()).collect();
    let fit = ripe::grounding::regressor::fit_linear(&s, &rows, Encoding::Raw).unwrap();
    let w = fit.coefficients().unwrap();
    // Inputs: x_t (0..3), x_{t−1} (3..6), a_{t−1} (6..9), a_t (9..12); row 0 the intercept.
    for j in 0..JOINTS {
        for f in 0..=4 * JOINTS {
            let truth = if f == 1 + j {
                -0.3
            } else if f == 1 + 2 * JOINTS + j {
                0.3 * real.gain[j]
            } else {
                0.0
            };
            let got = w[f * JOINTS + j];
            assert!(
                (got - truth).abs() < 1e-9,
                "joint {j}, input {f}: {got} vs {truth}"
            );
        }
    }
}

#[test]
fn model_selection_picks_the_mlp_for_a_speed_limit_and_reports_errors() {
    // A speed limit of 0.05 rad a step: the linear forward model cannot follow it.
    let real = Joints {
        saturation: Some(0.05),
        ..Joints::real()
    };
    let mlp = ModelSpec::Mlp(MlpArchitecture {
        hidden_layers: 1,
        width: 16,
    });
    let options = GroundingOptions {
        candidates: vec![ModelSpec::Linear, mlp],
        encoding: Encoding::Raw,
        training: MlpTraining {
            max_steps: 400,
            learning_rate: 0.02,
            ..MlpTraining::default()
        },
        ..GroundingOptions::default()
    };
    let grounding = ground(&real, &options);
    let scores = &grounding.forward_scores;
    println!("forward model validation MSE: {scores:?}");
    println!(
        "inverse model validation MSE: {:?}",
        grounding.inverse_scores
    );
    assert_eq!(scores.len(), 2);
    assert!(
        scores[1].validation_mse < 0.5 * scores[0].validation_mse,
        "{scores:?}"
    );
    // The simulator's inverse is linear in raw angles: the line wins there. (With sine–cosine
    // targets it would not: sin a and cos a are not linear in the inputs.)
    let inv = &grounding.inverse_scores;
    assert!(inv[0].validation_mse <= inv[1].validation_mse, "{inv:?}");
}

#[test]
fn the_noise_envelope_perturbs_the_commands_reproducibly() {
    let policy = constant(0.2);
    let noisy = NoiseEnvelope::new(Joints::sim(), 0.1).unwrap();
    let (a, _) = record(&noisy, &policy, HORIZON, 4, 0);
    let (b, _) = record(&noisy, &policy, HORIZON, 4, 0);
    assert_eq!(a, b);
    // The simulator's joints reach command + noise: x_t − 0.2 ~ N(0, 0.1²).
    let dev: Vec<f64> = a[JOINTS..].iter().map(|x| x - 0.2).collect();
    let var = dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64;
    // 300 draws: the variance estimate's sd is σ² √(2/300) = 0.01 · 0.082 ≈ 8e-4.
    assert!((var - 0.01).abs() < 4e-3, "{var}");
    let zero = NoiseEnvelope::new(Joints::sim(), 0.0).unwrap();
    let (c, _) = record(&zero, &policy, HORIZON, 4, 0);
    let (d, _) = record(&Joints::sim(), &policy, HORIZON, 4, 0);
    // The envelope's draws shift the policy's (σ = 10⁻⁹) to other numbers, nothing more.
    assert!(rms(&c, &d) < 1e-8);
    assert!(NoiseEnvelope::new(Joints::sim(), -1.0).is_err());
    let log: JointLog = record_log(&noisy, &policy, HORIZON, 4, (0, 3)).unwrap();
    assert_eq!(log.transitions(), 3 * HORIZON);
}

/// Constant commands c (one per joint).
fn commands(c: &[f64]) -> GaussianLinearPolicy {
    let rows: Vec<Vec<f64>> = c
        .iter()
        .map(|&b| {
            let mut row = vec![0.0; JOINTS + 3];
            row[0] = b;
            row
        })
        .collect();
    GaussianLinearPolicy::new(
        FeatureMap::identity(JOINTS + 2),
        &rows,
        &[1e-9f64.ln(); JOINTS],
        false,
    )
    .unwrap()
}

/// The mean of ‖x_t − 0.4‖² over the last 20 of 60 steps under constant commands c.
fn hold_cost<E: JointEnvironment>(env: &E, c: &[f64], seed: u64) -> f64 {
    let (x, _) = record(env, &commands(c), 60, seed, 0);
    x[40 * JOINTS..]
        .iter()
        .map(|v| (v - 0.4).powi(2))
        .sum::<f64>()
        / 21.0
}

#[test]
fn cma_es_in_the_grounded_simulator_finds_commands_that_work_in_real() {
    // Fit, wrap, optimise: the API of Algorithm 5's loop. Holding the joints at 0.4 needs
    // c = 0.4 in the simulator but c = 0.4 / K in real (K = 0.8, 0.9, 1.15).
    use ripe::learn::cma_es::{CmaEsOptions, minimize};
    let real = Joints::real();
    let grounded = Grounded::new(
        Joints::sim(),
        ground(&real, &GroundingOptions::default()),
        1.0,
    )
    .unwrap();
    let options = CmaEsOptions {
        max_generations: 60,
        seed: 8,
        ..CmaEsOptions::new(vec![0.0; JOINTS], vec![0.2])
    };
    let plain = minimize(&options, |c, e| hold_cost(&Joints::sim(), c, e.seed)).unwrap();
    let ground = minimize(&options, |c, e| hold_cost(&grounded, c, e.seed)).unwrap();
    let (plain_real, ground_real) = (
        hold_cost(&real, &plain.best, 1),
        hold_cost(&real, &ground.best, 1),
    );
    println!(
        "commands from the plain sim {:?}: real cost {plain_real:.2e}; from the grounded sim {:?}: real cost {ground_real:.2e}",
        plain.best, ground.best
    );
    assert!(
        ground_real < 0.05 * plain_real,
        "{ground_real} vs {plain_real}"
    );
    for (c, k) in ground.best.iter().zip(real.gain) {
        assert!((c - 0.4 / k).abs() < 0.02, "{:?}", ground.best);
    }
}
