//! A Gaussian around the dissertation's linear walk policy (Section 7.4.1.3): the policy class
//! GAT searches on `nao-walk-linear`, A ~ N(π(x, y, t), diag σ²) over the 15 joint targets.
//!
//! # Formula
//! For left joint i (of [`LEFT_JOINTS`]) with input u = ⟨x, y, sin(c·t)⟩,
//! μ_i = w_i·u + b_i, and for its mirror m, μ_m = s_i·μ_i − 2 s_i b_i with s_i = +1 for a roll
//! joint and −1 otherwise (the reflection around ψ = b of [`LinearWalkPolicy`]). With
//! g_j = (a_j − μ_j)/σ_j² and G_i = g_i + s_i g_m (g_i alone for LHipYawPitch, its own mirror):
//! ∂ ln π/∂w_ik = G_i u_k, ∂ ln π/∂b_i = G_i − 2 s_i g_m, and
//! ∂ ln π/∂c = Σ_i G_i w_i,sin t cos(c·t). θ = (w row by row, b, c), 33 numbers; σ is fixed.

use super::Policy;
use super::gaussian::{DiagNormal, check_box, sample_gaussian};
use crate::domains::env::{EnvRng, Point, Space};
use crate::policy::PolicySpec;
use crate::sim::joints::NUM_JOINTS;
use crate::sim::nao_walk_linear::{LEFT_JOINTS, LinearWalkPolicy};

/// The number of parameters: 8 rows of 3 weights, 8 offsets and the frequency.
pub const NUM_PARAMS: usize = 3 * LEFT_JOINTS.len() + LEFT_JOINTS.len() + 1;

/// A ~ N(π(x, y, t), diag exp(2λ)) with π the linear walk policy.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianLinearWalkPolicy {
    walk: LinearWalkPolicy,
    noise: DiagNormal,
}

impl GaussianLinearWalkPolicy {
    /// The policy around `walk` with λ = `log_std`, one per joint in [`crate::sim::joints::Joint::ALL`]
    /// order.
    ///
    /// # Errors
    /// A description of a `log_std` of a length other than 15 or with non-finite entries, or
    /// of a non-finite weight, offset or frequency.
    pub fn new(walk: LinearWalkPolicy, log_std: &[f64]) -> Result<Self, String> {
        let noise = DiagNormal::of_dim(log_std, NUM_JOINTS, "the walk policy")?;
        let p = GaussianLinearWalkPolicy { walk, noise };
        if let Some(k) = p.params().iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "the walk policy's parameter {k} (w row by row, then b, then c) is not finite"
            ));
        }
        Ok(p)
    }

    /// The mean, π.
    pub fn walk(&self) -> &LinearWalkPolicy {
        &self.walk
    }

    fn mean(&self, observation: &Point) -> Option<[f64; NUM_JOINTS]> {
        observation
            .as_vector()
            .filter(|s| s.len() == 3)
            .map(|s| self.walk.act(s))
    }

    fn action<'a>(&self, action: &'a Point) -> Option<&'a [f64]> {
        action.as_vector().filter(|a| a.len() == NUM_JOINTS)
    }
}

impl Policy for GaussianLinearWalkPolicy {
    fn num_params(&self) -> usize {
        NUM_PARAMS
    }

    fn params(&self) -> Vec<f64> {
        let mut p: Vec<f64> = self.walk.w.iter().flatten().copied().collect();
        p.extend_from_slice(&self.walk.b);
        p.push(self.walk.c);
        p
    }

    fn set_params(&mut self, params: &[f64]) {
        let (w, rest) = params.split_at(3 * LEFT_JOINTS.len());
        for (row, value) in self.walk.w.iter_mut().zip(w.chunks_exact(3)) {
            row.copy_from_slice(value);
        }
        self.walk.b.copy_from_slice(&rest[..LEFT_JOINTS.len()]);
        self.walk.c = rest[LEFT_JOINTS.len()];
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

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        grad.fill(f64::NAN);
        let (Some(mut g), Some(a), Some(s)) = (
            self.mean(observation),
            self.action(action),
            observation.as_vector(),
        ) else {
            return;
        };
        self.noise.grad(a, &mut g, None);
        let t = s[2];
        let u = [s[0], s[1], (self.walk.c * t).sin()];
        let dsin_dc = t * (self.walk.c * t).cos();
        let (gw, rest) = grad.split_at_mut(3 * LEFT_JOINTS.len());
        let (gb, gc) = rest.split_at_mut(LEFT_JOINTS.len());
        gc[0] = 0.0;
        for (i, j) in LEFT_JOINTS.iter().enumerate() {
            let m = j.mirror();
            let (total, offset) = if m == *j {
                (g[j.index()], g[j.index()])
            } else {
                let sign = if j.is_roll() { 1.0 } else { -1.0 };
                let gm = g[m.index()];
                let total = g[j.index()] + sign * gm;
                (total, total - 2.0 * sign * gm)
            };
            for k in 0..3 {
                gw[3 * i + k] = total * u[k];
            }
            gb[i] = offset;
            gc[0] += total * self.walk.w[i][2] * dsin_dc;
        }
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
        PolicySpec::LinearWalk {
            w: self.walk.w.to_vec(),
            b: self.walk.b.to_vec(),
            c: self.walk.c,
            log_std: self.noise.log_std().to_vec(),
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        check_box(observation, 3)
            .map_err(|e| format!("the walk policy reads (gyro x, gyro y, t): {e}"))?;
        check_box(action, NUM_JOINTS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policies::test_support::{
        assert_gaussian_samples, assert_gradient_matches, random_vec,
    };
    use crate::sim::joints::Joint;
    use rand::SeedableRng;

    fn random_policy(rng: &mut EnvRng) -> GaussianLinearWalkPolicy {
        let walk = LinearWalkPolicy {
            w: [[0.0; 3]; 8],
            b: [0.0; 8],
            c: 0.0,
        };
        let mut p = GaussianLinearWalkPolicy::new(walk, &random_vec(rng, NUM_JOINTS, 1.0)).unwrap();
        let mut theta = random_vec(rng, NUM_PARAMS, 1.0);
        theta[NUM_PARAMS - 1] = 6.0;
        p.set_params(&theta);
        assert_eq!(p.params(), theta);
        p
    }

    #[test]
    fn the_gradient_matches_finite_differences_for_every_parameter() {
        let mut rng = EnvRng::seed_from_u64(31);
        for _ in 0..5 {
            let mut p = random_policy(&mut rng);
            let s = Point::Vector(vec![0.3, -0.7, 1.37]);
            let mut a = p.walk.act(&[0.3, -0.7, 1.37]).to_vec();
            for (x, d) in a.iter_mut().zip(random_vec(&mut rng, NUM_JOINTS, 0.5)) {
                *x += d;
            }
            assert_gradient_matches(&mut p, &s, &Point::Vector(a), 1e-6);
        }
    }

    #[test]
    fn the_density_is_the_hand_computed_normal_around_the_walk() {
        // b = 0 everywhere but the knee (0.8), w_sin = 0.2 on the knee; at sin(c·t) = 1 the
        // mean is 1.0 (left knee), 0.6 (right knee), 0 elsewhere. σ = 0.1 on every joint;
        // a = μ except the left knee at 1.05: ln π = −½ (0.05/0.1)² − 15 ln(0.1 √(2π)).
        let mut walk = LinearWalkPolicy {
            w: [[0.0; 3]; 8],
            b: [0.0; 8],
            c: 1.0,
        };
        walk.b[3] = 0.8;
        walk.w[3][2] = 0.2;
        let p = GaussianLinearWalkPolicy::new(walk, &[0.1f64.ln(); NUM_JOINTS]).unwrap();
        let s = Point::Vector(vec![0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let mut a = p.mean(&s).unwrap();
        assert!((a[Joint::RKneePitch.index()] - 0.6).abs() < 1e-12);
        a[Joint::LKneePitch.index()] = 1.05;
        let want = -0.125 - 15.0 * (0.1 * (2.0 * std::f64::consts::PI).sqrt()).ln();
        let got = p.log_prob(&s, &Point::Vector(a.to_vec()));
        assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        assert!(
            p.prob(&Point::Vector(vec![0.0, 0.0]), &Point::Vector(a.to_vec()))
                .is_nan()
        );
        assert!(p.prob(&s, &Point::Vector(vec![0.0; 3])).is_nan());
    }

    #[test]
    fn samples_are_normal_around_the_walk_and_the_file_round_trips() {
        let mut rng = EnvRng::seed_from_u64(8);
        let p = random_policy(&mut rng);
        let s = Point::Vector(vec![-0.2, 0.1, 0.4]);
        let mu = p.mean(&s).unwrap();
        let sd: Vec<f64> = p.noise.log_std().iter().map(|l| l.exp()).collect();
        assert_gaussian_samples(&p, &s, &mu, &sd);
        let text = serde_json::to_string(&p.to_spec()).unwrap();
        let back = serde_json::from_str::<PolicySpec>(&text)
            .unwrap()
            .to_policy()
            .unwrap();
        assert_eq!(back.params(), p.params());
        let a = Point::Vector(mu.to_vec());
        assert_eq!(back.prob(&s, &a).to_bits(), p.prob(&s, &a).to_bits());
        assert!(GaussianLinearWalkPolicy::new(p.walk.clone(), &[0.0; 14]).is_err());
        let mut short = serde_json::to_value(p.to_spec()).unwrap();
        short["b"].as_array_mut().unwrap().pop();
        let err = serde_json::from_value::<PolicySpec>(short)
            .unwrap()
            .to_policy()
            .err()
            .unwrap();
        assert!(err.contains("b has 7 entries"), "{err}");
        let mut bad = p.walk.clone();
        bad.c = f64::NAN;
        assert!(GaussianLinearWalkPolicy::new(bad, &[0.0; NUM_JOINTS]).is_err());
    }
}
