//! BPG's gradients against the exact variance of a two-step MDP, enumerated trajectory by
//! trajectory; and its running estimate against `ripe estimate` on the log it writes.

use rand::RngExt;

use super::gradient::{EpisodeTerms, add_score_terms};
use super::variance::{is_second_moment, is_variance};
use super::*;
use crate::domains::env::{EnvInfo, EnvRng, Outcome, Point, TabularMdp, Transition};
use crate::models::ModelValues;
use crate::policies::softmax::SoftmaxPolicy;

/// State 0: action a moves to state 1 with probability `P[a]`, else to state 2, reward
/// `R0[a]`; states 1 and 2: action b ends the episode with reward `R1[s − 1][b]`. L = 2.
struct TwoStep;

const P: [f64; 2] = [0.7, 0.2];
const R0: [f64; 2] = [1.0, -0.5];
const R1: [[f64; 2]; 2] = [[4.0, 0.0], [-2.0, 3.0]];

impl TabularMdp for TwoStep {
    fn num_states(&self) -> usize {
        3
    }
    fn num_actions(&self) -> usize {
        2
    }
    fn initial(&self) -> Vec<(usize, f64)> {
        vec![(0, 1.0)]
    }
    fn outcomes(&self, s: usize, a: usize) -> Vec<Outcome> {
        let to = |next, prob, reward, terminal| Outcome {
            next,
            prob,
            reward,
            terminal,
        };
        match s {
            0 => vec![to(1, P[a], R0[a], false), to(2, 1.0 - P[a], R0[a], false)],
            _ => vec![to(s, 1.0, R1[s - 1][a], true)],
        }
    }
}

impl Environment for TwoStep {
    type State = usize;
    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "two-step".into(),
            observation: Space::Discrete { n: 3 },
            action: Space::Discrete { n: 2 },
            horizon: 2,
            gamma: 0.9,
            constants: Vec::new(),
        }
    }
    fn reset(&self, _: &mut EnvRng) -> usize {
        0
    }
    fn observe(&self, state: &usize, out: &mut Point) {
        *out = Point::Discrete(*state);
    }
    fn step(&self, state: &mut usize, action: &Point, rng: &mut EnvRng) -> Transition {
        let a = action.as_discrete().unwrap_or(0);
        let outcomes = self.outcomes(*state, a);
        let u = rng.random::<f64>();
        let o = if u < outcomes[0].prob || outcomes.len() == 1 {
            outcomes[0]
        } else {
            outcomes[1]
        };
        *state = o.next;
        Transition {
            reward: o.reward,
            terminal: o.terminal,
        }
    }
}

const GAMMA: f64 = 0.9;

/// One trajectory of the two-step MDP: probability under π_θ's dynamics and its steps.
struct Trajectory {
    states: [usize; 2],
    actions: [usize; 2],
    rewards: [f64; 2],
    dynamics: f64,
}

fn trajectories() -> Vec<Trajectory> {
    let mut out = Vec::new();
    for a0 in 0..2 {
        for o1 in TwoStep.outcomes(0, a0) {
            for a1 in 0..2 {
                let o2 = TwoStep.outcomes(o1.next, a1)[0];
                out.push(Trajectory {
                    states: [0, o1.next],
                    actions: [a0, a1],
                    rewards: [o1.reward, o2.reward],
                    dynamics: o1.prob,
                });
            }
        }
    }
    out
}

fn policy(theta: &[f64]) -> SoftmaxPolicy {
    let rows: Vec<Vec<f64>> = theta.chunks(2).map(<[f64]>::to_vec).collect();
    SoftmaxPolicy::new(&rows, 1.0).unwrap()
}

fn eval() -> SoftmaxPolicy {
    policy(&[0.3, -0.4, 1.0, 0.0, -0.5, 0.5])
}

/// A deliberately wrong model: counts of a few made-up episodes, solved for π_e.
fn model() -> ModelValues {
    let mut counts = TabularCounts::new(3, 2);
    counts.add_episode(&[0, 1], &[0, 0], &[1.0, 3.0], LastStep::Terminal);
    counts.add_episode(&[0, 2], &[1, 1], &[0.0, 1.0], LastStep::Terminal);
    counts.add_episode(&[0, 2], &[0, 0], &[1.0, -1.0], LastStep::Terminal);
    let table = eval().to_spec().to_table().unwrap();
    counts.solve(&table, GAMMA, 2)
}

/// (Pr(h | θ), X(h), the gradient sample Σ_i κ_i ψ_i) of every trajectory.
fn enumerate(theta: &[f64], objective: Objective) -> Vec<(f64, f64, Vec<f64>)> {
    let (b, e, values) = (policy(theta), eval(), model());
    trajectories()
        .iter()
        .map(|h| {
            let obs = h.states.map(Point::Discrete);
            let act = h.actions.map(Point::Discrete);
            let pb = [b.prob(&obs[0], &act[0]), b.prob(&obs[1], &act[1])];
            let pe = [e.prob(&obs[0], &act[0]), e.prob(&obs[1], &act[1])];
            let rho = vec![pe[0] / pb[0], pe[0] / pb[0] * (pe[1] / pb[1])];
            let terms = match objective {
                Objective::Is => EpisodeTerms::is(rho, &h.rewards, GAMMA),
                Objective::Pdis => EpisodeTerms::pdis(rho, &h.rewards, GAMMA),
                Objective::DrFixed | Objective::DrUpdate => {
                    let [s0, s1] = h.states;
                    let [a0, a1] = h.actions;
                    let delta = [
                        h.rewards[0] - values.q(s0, a0, 0) + GAMMA * values.v(s1, 1),
                        h.rewards[1] - values.q(s1, a1, 1),
                    ];
                    EpisodeTerms::dr(rho, values.v(s0, 0), &delta, GAMMA)
                }
            };
            let (x, kappa) = terms.coefficients();
            let (mut g, mut scratch) = (vec![0.0; 6], vec![0.0; 6]);
            add_score_terms(&b, (&obs, &act), &kappa, 0.0, &mut g, &mut scratch);
            (pb[0] * h.dynamics * pb[1], x, g)
        })
        .collect()
}

/// E_θ[X²], by enumeration.
fn second_moment(theta: &[f64], objective: Objective) -> f64 {
    enumerate(theta, objective)
        .iter()
        .map(|(p, x, _)| p * x * x)
        .sum()
}

/// E_θ[Σ_i κ_i ψ_i] and the variance of each component, by enumeration.
fn expected_gradient(theta: &[f64], objective: Objective) -> (Vec<f64>, Vec<f64>) {
    let all = enumerate(theta, objective);
    let (mut mean, mut square) = (vec![0.0; 6], vec![0.0; 6]);
    for (p, _, g) in &all {
        for j in 0..6 {
            mean[j] += p * g[j];
            square[j] += p * g[j] * g[j];
        }
    }
    let var = square.iter().zip(&mean).map(|(s, m)| s - m * m).collect();
    (mean, var)
}

const THETA: [f64; 6] = [0.1, 0.6, -0.3, 0.2, 0.8, -0.1];

fn check_against_finite_differences(objective: Objective) {
    let all = enumerate(&THETA, objective);
    // Unbiased whatever π_θ: E[X] = v(π_e) by dynamic programming.
    let v = exact_value(&TwoStep, &eval().to_spec().to_table().unwrap(), GAMMA, 2);
    let mean: f64 = all.iter().map(|(p, x, _)| p * x).sum();
    assert!(
        (mean - v).abs() < 1e-12,
        "{objective:?}: E[X] = {mean}, v = {v}"
    );
    let (grad, _) = expected_gradient(&THETA, objective);
    let h = 1e-5;
    for j in 0..6 {
        let (mut up, mut down) = (THETA, THETA);
        up[j] += h;
        down[j] -= h;
        // Var = E[X²] − v², and v does not depend on θ.
        let numeric = (second_moment(&up, objective) - second_moment(&down, objective)) / (2.0 * h);
        assert!(
            (numeric - grad[j]).abs() < 1e-6 * (1.0 + numeric.abs()),
            "{objective:?} θ[{j}]: finite difference {numeric}, BPG {}",
            grad[j]
        );
    }
}

use crate::domains::env::exact_value;

#[test]
fn is_gradient_matches_finite_differences_of_the_exact_variance() {
    check_against_finite_differences(Objective::Is);
    // The enumerated variance is the dynamic program's.
    let (b, e) = (policy(&THETA), eval());
    let (bt, et) = (
        b.to_spec().to_table().unwrap(),
        e.to_spec().to_table().unwrap(),
    );
    let enumerated = second_moment(&THETA, Objective::Is);
    assert!((is_second_moment(&TwoStep, &bt, &et, GAMMA, 2) - enumerated).abs() < 1e-12);
    let v = exact_value(&TwoStep, &et, GAMMA, 2);
    assert!((is_variance(&TwoStep, &bt, &et, GAMMA, 2) - (enumerated - v * v)).abs() < 1e-12);
}

#[test]
fn pdis_gradient_matches_finite_differences_of_the_exact_variance() {
    check_against_finite_differences(Objective::Pdis);
}

#[test]
fn dr_gradient_matches_finite_differences_of_the_exact_variance() {
    check_against_finite_differences(Objective::DrFixed);
}

#[test]
fn one_bpg_step_follows_the_exact_gradient() {
    // One iteration of k episodes without a baseline and α = 1 moves θ by −ĝ, the mean of k
    // gradient samples: within 5 standard errors of the exact E[Σ κ ψ] in every component.
    let k = 40_000;
    let (grad, var) = expected_gradient(&THETA, Objective::Is);
    let options = BpgOptions {
        objective: Objective::Is,
        iterations: 1,
        batch: k,
        step_size: 1.0,
        baseline: false,
        model_iterations: 1,
        seed: 3,
    };
    let mut b = policy(&THETA);
    bpg(&TwoStep, &mut b, &eval(), &options, |_, _| Ok(())).unwrap();
    for j in 0..6 {
        let step = THETA[j] - b.params()[j];
        let se = (var[j] / k as f64).sqrt();
        assert!(
            (step - grad[j]).abs() < 5.0 * se,
            "θ[{j}]: step {step}, exact gradient {} ± {se}",
            grad[j]
        );
    }
}

/// Runs BPG in `env` and writes its log to a temporary file; returns the last iteration and
/// the log.
fn run_with_log<E: Environment>(
    env: &E,
    eval: &dyn Policy,
    options: &BpgOptions,
) -> (Iteration, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.parquet");
    let mut log = crate::io::write::LogWriter::new(&path, &env.info(), env.info().horizon, &[]);
    let mut behavior = initial_behavior(eval).unwrap();
    let mut last = None;
    bpg(env, behavior.as_mut(), eval, options, |it, batch| {
        last = Some(it.clone());
        log.write(&batch.steps)
    })
    .unwrap();
    log.finish().unwrap();
    (last.unwrap(), dir)
}

fn estimate_log(
    dir: &tempfile::TempDir,
    kind: crate::estimators::EstimatorKind,
    eval: Option<TabularPolicy>,
) -> f64 {
    use crate::estimate::{EstimateOptions, estimate};
    use crate::io::{ColumnMap, LogSet, Needs};
    let log = LogSet::open(
        &[dir.path().join("log.parquet")],
        ColumnMap::new(),
        Needs::default(),
    )
    .unwrap();
    let options = EstimateOptions {
        estimators: vec![kind],
        eval_policy: eval,
        ..EstimateOptions::default()
    };
    estimate(&log, &options).unwrap().estimates[kind.name()]
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn ripe_estimate_on_the_log_reproduces_the_running_estimate() {
    use crate::domains::gridworld::Gridworld;
    use crate::estimators::EstimatorKind;
    let world = Gridworld::new(0.0).unwrap();
    let eval = world.toward_goal(1.0).to_policy().unwrap();
    for (objective, kind) in [
        (Objective::Is, EstimatorKind::Is),
        (Objective::Pdis, EstimatorKind::Pdis),
    ] {
        let options = BpgOptions {
            objective,
            iterations: 4,
            batch: 30,
            step_size: 1e-4,
            ..BpgOptions::gridworld()
        };
        let (last, dir) = run_with_log(&world, eval.as_ref(), &options);
        assert!(
            last.adapted && last.params != eval.params(),
            "θ moved, so π_b changed"
        );
        assert_eq!(last.episodes, 120);
        let from_log = estimate_log(&dir, kind, None);
        assert!(
            close(from_log, last.estimate),
            "{objective:?}: log {from_log}, BPG {}",
            last.estimate
        );
    }
    // DR with the model rebuilt from all data is `ripe estimate`'s DR on the whole log.
    let stochastic = Gridworld::stochastic();
    let eval = stochastic.toward_goal(2.0).to_policy().unwrap();
    let options = BpgOptions {
        objective: Objective::DrUpdate,
        iterations: 3,
        batch: 30,
        step_size: 1e-5,
        ..BpgOptions::gridworld()
    };
    let (last, dir) = run_with_log(&stochastic, eval.as_ref(), &options);
    let table = eval.to_spec().to_table().unwrap();
    let from_log = estimate_log(&dir, EstimatorKind::Dr, Some(table));
    assert!(
        close(from_log, last.estimate),
        "DR: log {from_log}, BPG {}",
        last.estimate
    );
}

#[test]
fn bpg_lowers_the_exact_variance_of_the_two_step_mdp() {
    // From π_θ = π_e, 100 iterations of 50 episodes: the exact Var[IS] of the final π_θ is
    // below π_e's in every one of 8 seeded runs, and well below on average.
    let e = eval();
    let et = e.to_spec().to_table().unwrap();
    let start = is_variance(&TwoStep, &et, &et, GAMMA, 2);
    let mut finals = Vec::new();
    for seed in 0..8 {
        let options = BpgOptions {
            objective: Objective::Is,
            iterations: 100,
            batch: 50,
            step_size: 2e-3,
            baseline: true,
            model_iterations: 1,
            seed,
        };
        let mut b = initial_behavior(&e).unwrap();
        bpg(&TwoStep, b.as_mut(), &e, &options, |_, _| Ok(())).unwrap();
        let bt = b.to_spec().to_table().unwrap();
        finals.push(is_variance(&TwoStep, &bt, &et, GAMMA, 2));
    }
    let mean = finals.iter().sum::<f64>() / 8.0;
    assert!(finals.iter().all(|&v| v < start), "{start} -> {finals:?}");
    assert!(mean < 0.8 * start, "{start} -> mean {mean}");
}
