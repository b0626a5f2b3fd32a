//! A Gaussian around the walk engine (Section 7.4.1.4): the policy class GAT searches on
//! `nao-walk-engine`, A ~ N(engine_θ(n, ḡ), diag σ²) over the 15 joint targets, θ the 15
//! parameters of Table 7.1.
//!
//! The mean is what [`crate::sim::nao_walk_engine::NaoWalkEngine::run`] sends at control cycle
//! n with the low-passed gyro rates ḡ, the observation of the task's environment. The gait
//! never reads the gyroscope, so the engine's open-loop poses are tabulated once per θ
//! ([`Plan`], [`PLAN_CYCLES`] cycles) and each step adds only the support ankles' feedback.
//!
//! # Formula
//! π(a|n, ḡ) = Π_j N(a_j; μ_j(θ; n, ḡ), σ_j²). θ ↦ μ is not differentiable: the support
//! switches at the first cycle past each multiple of the step period, so μ jumps as the period
//! moves a switch by a cycle, and the ranges clamp it. ∂ ln π/∂θ is therefore NaN: the walk
//! engine is searched by CMA-ES (Section 7.4.1.4), which needs no gradient.

use std::sync::Arc;

use super::Policy;
use super::gaussian::{DiagNormal, check_box, sample_gaussian};
use crate::domains::env::{EnvRng, Point, Space};
use crate::policy::PolicySpec;
use crate::sim::joints::NUM_JOINTS;
use crate::sim::nao_walk_engine::{FULL_SPEED, Plan, REAL_TIME_LIMIT};
use crate::sim::walk_engine::CYCLE;
use crate::sim::walk_params::{self, WalkParams};

/// Control cycles tabulated per θ: [`REAL_TIME_LIMIT`], the longest episode of the bundled
/// worlds (later cycles are computed on demand, the same numbers more slowly).
pub const PLAN_CYCLES: usize = (REAL_TIME_LIMIT / CYCLE) as usize;

/// A ~ N(engine_θ(n, ḡ), diag exp(2λ)) on the [`FULL_SPEED`] command.
#[derive(Debug, Clone)]
pub struct GaussianWalkEnginePolicy {
    /// θ as last set (a candidate outside Table 7.1's ranges is clamped into them for the plan).
    theta: [f64; walk_params::NUM_PARAMS],
    /// The engine's poses; `None` for a θ with a NaN.
    plan: Option<Arc<Plan>>,
    noise: DiagNormal,
}

impl GaussianWalkEnginePolicy {
    /// The policy around the engine with parameters `params`, λ = `log_std` (one per joint in
    /// [`crate::sim::joints::Joint::ALL`] order).
    ///
    /// # Errors
    /// A description of a `log_std` of a length other than 15 or with non-finite entries.
    pub fn new(params: WalkParams, log_std: &[f64]) -> Result<Self, String> {
        let noise = DiagNormal::of_dim(log_std, NUM_JOINTS, "the walk engine")?;
        let mut p = GaussianWalkEnginePolicy {
            theta: params.to_vector(),
            plan: None,
            noise,
        };
        p.set_params(&params.to_vector());
        Ok(p)
    }

    /// The engine's parameters (θ clamped into Table 7.1's ranges); `None` for a θ with a NaN.
    pub fn walk_params(&self) -> Option<&WalkParams> {
        self.plan.as_deref().map(Plan::params)
    }

    fn mean(&self, observation: &Point) -> Option<[f64; NUM_JOINTS]> {
        let plan = self.plan.as_deref()?;
        let &[n, pitch, roll] = observation.as_vector()? else {
            return None;
        };
        (n >= 0.0 && n.fract() == 0.0).then(|| plan.command(n as usize, [pitch, roll]))
    }

    fn action<'a>(&self, action: &'a Point) -> Option<&'a [f64]> {
        action.as_vector().filter(|a| a.len() == NUM_JOINTS)
    }
}

impl Policy for GaussianWalkEnginePolicy {
    fn num_params(&self) -> usize {
        walk_params::NUM_PARAMS
    }

    fn params(&self) -> Vec<f64> {
        self.theta.to_vec()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.theta.copy_from_slice(params);
        self.plan = WalkParams::clamped(params)
            .ok()
            .map(|p| Arc::new(Plan::new(FULL_SPEED, &p, PLAN_CYCLES)));
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        self.log_prob(observation, action).exp()
    }

    fn log_prob(&self, observation: &Point, action: &Point) -> f64 {
        match (self.mean(observation), self.action(action)) {
            (Some(mu), Some(a)) => self.noise.log_density(a, &mu),
            _ => f64::NAN,
        }
    }

    /// NaN: the mean is not differentiable in θ (module docs).
    fn grad_log_prob(&self, _observation: &Point, _action: &Point, grad: &mut [f64]) {
        grad.fill(f64::NAN);
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        self.sample_with_prob(observation, rng, out);
    }

    fn sample_with_prob(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) -> f64 {
        let mu = self.mean(observation);
        sample_gaussian(&self.noise, out, rng, |x| {
            x.copy_from_slice(&mu.unwrap_or([f64::NAN; NUM_JOINTS]));
            mu.is_some()
        })
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::WalkEngine {
            theta: self.theta.to_vec(),
            names: Some(WalkParams::keys().map(String::from).to_vec()),
            log_std: Some(self.noise.log_std().to_vec()),
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        check_box(observation, 3).map_err(|e| {
            format!("the walk engine reads (cycle, low-passed gyro pitch and roll): {e}")
        })?;
        check_box(action, NUM_JOINTS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::Environment;
    use crate::domains::sample::episode_rng;
    use crate::sim::nao_walk_engine::NaoWalkEngine;
    use crate::sim::world::World;

    fn policy(params: WalkParams) -> GaussianWalkEnginePolicy {
        GaussianWalkEnginePolicy::new(params, &[(1e-3f64).ln(); NUM_JOINTS]).unwrap()
    }

    /// The task's environment driven by the policy's mean sends, cycle by cycle, the targets
    /// of [`NaoWalkEngine::run`] and ends the same way: the return is its v of a walk that
    /// stays up (π_0 in both worlds, a faster gait that falls in real).
    #[test]
    fn the_mean_in_the_environment_is_the_engine_run() {
        let fast = WalkParams {
            base_walk_period: 0.18,
            max_forward: 0.45,
            ..WalkParams::default()
        };
        for (world, params, seed) in [
            ("sim", WalkParams::default(), 0),
            ("real", WalkParams::default(), 1),
            ("real", fast, 0),
        ] {
            let task = NaoWalkEngine::new(&World::bundled(world).unwrap(), 4.0);
            let mut sent = Vec::new();
            let o = task.run(&params, &mut episode_rng(seed, 0), |_, q| sent.push(*q));
            let pi = policy(params);
            let mut rng = episode_rng(seed, 0);
            let mut state = task.reset(&mut rng);
            let mut obs = Point::Vector(vec![]);
            let mut ret = 0.0;
            for (n, q) in sent.iter().enumerate() {
                task.observe(&state, &mut obs);
                assert_eq!(obs.as_vector().unwrap()[0], n as f64);
                let mu = pi.mean(&obs).unwrap();
                assert_eq!(&mu, q, "{world} cycle {n}");
                let t = task.step(&mut state, &Point::Vector(mu.to_vec()), &mut rng);
                ret += t.reward;
                assert_eq!(t.terminal, n + 1 == sent.len(), "{world} cycle {n}");
            }
            let want = if o.fell { 0.0 } else { o.velocity };
            assert_eq!(ret, want, "{world}: {o:?}");
            assert!(sent.len() <= task.info().horizon);
        }
    }

    #[test]
    fn cycles_past_the_plan_continue_the_engine() {
        let params = WalkParams::default();
        let long = Plan::new(FULL_SPEED, &params, 400);
        let short = Plan::new(FULL_SPEED, &params, 150);
        for n in [149, 150, 151, 260, 399] {
            assert_eq!(short.command(n, [0.1, -0.2]), long.command(n, [0.1, -0.2]));
        }
    }

    #[test]
    fn the_density_is_the_gaussian_around_the_mean_and_the_file_round_trips() {
        let mut p = policy(WalkParams::default());
        let s = Point::Vector(vec![57.0, 0.2, -0.1]);
        let mu = p.mean(&s).unwrap();
        let mut a = mu;
        a[4] += 2e-3;
        // Two σ off on one joint: ln N = Σ_j (−ln σ − ½ ln 2π) − ½·2².
        let want = NUM_JOINTS as f64 * (-(1e-3f64).ln() - 0.5 * std::f64::consts::TAU.ln()) - 2.0;
        let got = p.log_prob(&s, &Point::Vector(a.to_vec()));
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        // A fractional or negative cycle, or an observation of the wrong length, has no mean.
        for bad in [vec![57.5, 0.0, 0.0], vec![-1.0, 0.0, 0.0], vec![3.0, 0.0]] {
            assert!(
                p.log_prob(&Point::Vector(bad), &Point::Vector(a.to_vec()))
                    .is_nan()
            );
        }
        let spec = p.to_spec();
        let back = spec.to_policy().unwrap();
        assert_eq!(back.params(), p.params());
        assert_eq!(
            back.log_prob(&s, &Point::Vector(a.to_vec())),
            p.log_prob(&s, &Point::Vector(a.to_vec()))
        );
        // θ out of range is clamped for the plan but kept as set; a NaN leaves no mean.
        let mut theta = p.params();
        theta[1] = 0.01;
        p.set_params(&theta);
        assert_eq!(p.params(), theta);
        assert_eq!(p.walk_params().unwrap().base_walk_period, 0.08);
        theta[1] = f64::NAN;
        p.set_params(&theta);
        assert!(p.walk_params().is_none() && p.mean(&s).is_none());
        let mut grad = vec![0.0; 15];
        p.grad_log_prob(&s, &Point::Vector(a.to_vec()), &mut grad);
        assert!(grad.iter().all(|g| g.is_nan()));
    }
}
