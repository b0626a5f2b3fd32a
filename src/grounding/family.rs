//! The policy families the GSL loop searches (Algorithm 5's π_θ, optimised by CMA-ES,
//! Section 7.4.1.1): θ ∈ ℝⁿ ↦ a policy, with the start θ₀ and CMA-ES's initial deviation of
//! each parameter.
//!
//! - [`nao_arm`]: the Arm Control task's linear policy (Section 7.4.1.2),
//!   a_t = W (x_t, x_{t−1}) + b, 10 parameters, as a Gaussian of a small fixed deviation
//!   [`ARM_EXPLORATION_STD`] so that the grounding data explore around the mean.
//! - [`nao_walk_linear`]: the Linear Walk task's policy (Section 7.4.1.3), 33 parameters, as
//!   a Gaussian of deviation [`WALK_EXPLORATION_STD`].
//! - [`nao_walk_engine`]: the walk engine's 15 parameters of Table 7.1 (Section 7.4.1.4), as
//!   a Gaussian of deviation [`ENGINE_EXPLORATION_STD`], searched within Table 7.1's ranges.

use crate::error::{Error, Result};
use crate::learn::cma_es::Bounds;
use crate::policies::Policy;
use crate::policies::features::FeatureMap;
use crate::policies::gaussian::GaussianLinearPolicy;
use crate::policies::linear_walk::{GaussianLinearWalkPolicy, NUM_PARAMS};
use crate::policies::walk_engine::GaussianWalkEnginePolicy;
use crate::sim::joints::{Joint, NUM_JOINTS};
use crate::sim::nao_arm::ARM_JOINTS;
use crate::sim::nao_walk_linear::{LEFT_JOINTS, LinearWalkPolicy};
use crate::sim::robot::STAND;
use crate::sim::walk_params::{TABLE_7_1, WalkParams};

/// σ of the Arm Control policy's actions (rad): small against the arm's travel of π/4.
pub const ARM_EXPLORATION_STD: f64 = 0.005;
/// π₀ of the Arm Control task: the constant target (rad) on both shoulder pitches, 57° short
/// of hanging at π/2 and 12° short of the goal π/4 (Section 7.4.1.2 does not give its π₀).
pub const ARM_INITIAL_TARGET: f64 = 1.0;
/// CMA-ES's initial deviation of every Arm Control parameter. A weight's change multiplies
/// an angle near 1 rad, so the 0.1 of earlier versions moved a candidate's command by about
/// 0.1 rad, ten times the width of the reward's peak; at 0.02 the best real return of 5
/// trials of `ripe gat --task nao-arm --real real` (seed 0) rose from a mean of 151,219 to
/// 505,512 for GAT and from 677,924 to 1,143,073 for No Ground.
pub const ARM_SIGMA: f64 = 0.02;

/// σ of the Linear Walk policy's joint targets (rad).
pub const WALK_EXPLORATION_STD: f64 = 0.005;
/// π₀'s step frequency: c = 2π · 1.25 Hz (rad/s).
pub const WALK_INITIAL_FREQUENCY: f64 = 2.0 * std::f64::consts::PI * 1.25;
/// π₀'s sway: the amplitude (rad) of the sine on the hip roll, and against it on the ankle
/// roll, which rocks the robot from foot to foot with its soles flat.
pub const WALK_INITIAL_SWAY: f64 = 0.06;
/// π₀'s stepping: the amplitude (rad) of the sine on the hip pitch, and against it on the ankle
/// pitch, which the reflection turns into the other leg's opposite swing.
pub const WALK_INITIAL_STEP: f64 = 0.03;
/// CMA-ES's initial deviations of the Linear Walk parameters: the gyroscope weights (rad per
/// rad/s), the sine's weights and the offsets (rad), and the frequency (rad/s).
pub const WALK_SIGMA: (f64, f64, f64, f64) = (0.002, 0.03, 0.03, 0.5);

/// σ of the walk engine's joint targets (rad): the grounding data's spread around the
/// engine's commands, small against the ankles' 0.03 rad of backlash in `real`.
pub const ENGINE_EXPLORATION_STD: f64 = 0.002;

/// A family of policies of one class: a template whose parameters θ are replaced.
#[derive(Debug, Clone)]
pub struct PolicyFamily<P> {
    template: P,
    initial: Vec<f64>,
    sigma: Vec<f64>,
    bounds: Option<Bounds>,
}

impl<P: Policy + Clone> PolicyFamily<P> {
    /// The family of `template`'s class, θ₀ its parameters, with CMA-ES deviations `sigma`
    /// (one per parameter).
    ///
    /// # Errors
    /// A usage error for a deviation count other than the parameters', or a deviation that is
    /// not positive and finite.
    pub fn new(template: P, sigma: Vec<f64>) -> Result<Self> {
        let initial = template.params();
        if sigma.len() != initial.len() {
            return Err(Error::usage(format!(
                "{} deviations for {} policy parameters",
                sigma.len(),
                initial.len()
            )));
        }
        if sigma.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::usage(
                "every CMA-ES deviation must be positive and finite",
            ));
        }
        Ok(PolicyFamily {
            template,
            initial,
            sigma,
            bounds: None,
        })
    }

    /// The same family searched within `bounds` (CMA-ES maps every candidate into the box).
    ///
    /// # Errors
    /// A usage error for bounds of another length than θ's, or a θ₀ outside them.
    pub fn with_bounds(mut self, bounds: Bounds) -> Result<Self> {
        if bounds.len() != self.initial.len() {
            return Err(Error::usage(format!(
                "{} bounds for {} policy parameters",
                bounds.len(),
                self.initial.len()
            )));
        }
        if !bounds.contains(&self.initial) {
            return Err(Error::usage("θ₀ lies outside the bounds"));
        }
        self.bounds = Some(bounds);
        Ok(self)
    }

    /// The box CMA-ES searches, if any.
    pub fn bounds(&self) -> Option<&Bounds> {
        self.bounds.as_ref()
    }

    /// θ₀.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }

    /// CMA-ES's initial deviation of each parameter.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// π_θ (`theta.len()` the parameters').
    pub fn policy(&self, theta: &[f64]) -> P {
        let mut p = self.template.clone();
        p.set_params(theta);
        p
    }
}

/// The Arm Control family: A ~ N(W (1, x_t, x_{t−1}), σ² I) on the observation
/// (x_t, x_{t−1}) of [`crate::sim::nao_arm`], θ = W row by row (per shoulder: the intercept
/// b, then the weights of L_t, R_t, L_{t−1}, R_{t−1}); θ₀ the constant target
/// [`ARM_INITIAL_TARGET`], deviations [`ARM_SIGMA`], σ = [`ARM_EXPLORATION_STD`].
pub fn nao_arm() -> PolicyFamily<GaussianLinearPolicy> {
    let joints = ARM_JOINTS.len();
    let rows: Vec<Vec<f64>> = (0..joints)
        .map(|_| {
            let mut row = vec![0.0; 2 * joints + 1];
            row[0] = ARM_INITIAL_TARGET;
            row
        })
        .collect();
    let template = GaussianLinearPolicy::new(
        FeatureMap::identity(2 * joints),
        &rows,
        &vec![ARM_EXPLORATION_STD.ln(); joints],
        false,
    )
    .expect("finite weights, one row and one deviation per shoulder");
    let n = template.num_params();
    PolicyFamily::new(template, vec![ARM_SIGMA; n]).expect("n positive deviations")
}

/// The Linear Walk family: A ~ N(π(x, y, t), σ² I) of
/// [`crate::sim::nao_walk_linear`]'s observation, θ = (w row by row, b, c) as in
/// [`crate::policies::linear_walk`]; θ₀ a gentle walk in place: b the standing pose of the
/// left side, a sine of [`WALK_INITIAL_FREQUENCY`] that sways the hips and ankles in roll by
/// [`WALK_INITIAL_SWAY`] and swings the legs in pitch by [`WALK_INITIAL_STEP`], no gyroscope
/// feedback (the dissertation's π₀ steps in place: "its feet never break the friction of the
/// carpet", Section 7.4.2.2); deviations [`WALK_SIGMA`], σ = [`WALK_EXPLORATION_STD`].
pub fn nao_walk_linear() -> PolicyFamily<GaussianLinearWalkPolicy> {
    let mut walk = LinearWalkPolicy {
        w: [[0.0; 3]; 8],
        b: [0.0; 8],
        c: WALK_INITIAL_FREQUENCY,
    };
    for (i, j) in LEFT_JOINTS.iter().enumerate() {
        walk.b[i] = STAND[j.index()];
    }
    let mut sine = |joint: Joint, amplitude: f64| {
        let i = LEFT_JOINTS
            .iter()
            .position(|j| *j == joint)
            .expect("a left joint");
        walk.w[i][2] = amplitude;
    };
    sine(Joint::LHipRoll, WALK_INITIAL_SWAY);
    sine(Joint::LAnkleRoll, -WALK_INITIAL_SWAY);
    sine(Joint::LHipPitch, WALK_INITIAL_STEP);
    sine(Joint::LAnklePitch, -WALK_INITIAL_STEP);
    let template = GaussianLinearWalkPolicy::new(walk, &[WALK_EXPLORATION_STD.ln(); NUM_JOINTS])
        .expect("finite parameters, one deviation per joint");
    let (gyro, sine, offset, frequency) = WALK_SIGMA;
    let mut sigma = Vec::with_capacity(NUM_PARAMS);
    for _ in LEFT_JOINTS {
        sigma.extend([gyro, gyro, sine]);
    }
    sigma.extend([offset; LEFT_JOINTS.len()]);
    sigma.push(frequency);
    PolicyFamily::new(template, sigma).expect("33 positive deviations")
}

/// The Walk Engine family: A ~ N(engine_θ(n, ḡ), σ² I) of
/// [`crate::policies::walk_engine`], θ the 15 parameters of Table 7.1; θ₀ their initial values
/// (π₀), deviations and bounds the table's CMA-ES steps and ranges
/// ([`crate::sim::walk_params::TABLE_7_1`]), σ = [`ENGINE_EXPLORATION_STD`].
pub fn nao_walk_engine() -> PolicyFamily<GaussianWalkEnginePolicy> {
    let template = GaussianWalkEnginePolicy::new(
        WalkParams::default(),
        &[ENGINE_EXPLORATION_STD.ln(); NUM_JOINTS],
    )
    .expect("one finite deviation per joint");
    let bounds = Bounds::new(
        TABLE_7_1.map(|s| s.low).to_vec(),
        TABLE_7_1.map(|s| s.high).to_vec(),
    )
    .expect("Table 7.1's ranges are ordered");
    PolicyFamily::new(template, WalkParams::sigmas().to_vec())
        .and_then(|f| f.with_bounds(bounds))
        .expect("15 positive deviations and π₀ inside Table 7.1's ranges")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::Point;

    #[test]
    fn the_arm_family_has_ten_parameters_and_maps_them_to_the_mean() {
        let family = nao_arm();
        assert_eq!(family.initial().len(), 10);
        // θ: left row (0.5, 1, 0, 0, 0), right row (0, 0, 0, 0, 2) on x = (0.1, 0.2, 0.3, 0.4):
        // μ = (0.5 + 0.1, 2 · 0.4) = (0.6, 0.8).
        let mut theta = vec![0.0; 10];
        theta[0] = 0.5;
        theta[1] = 1.0;
        theta[9] = 2.0;
        let p = family.policy(&theta);
        let mut mu = [0.0; 2];
        assert!(p.mean(&Point::Vector(vec![0.1, 0.2, 0.3, 0.4]), &mut mu));
        assert!((mu[0] - 0.6).abs() < 1e-12 && (mu[1] - 0.8).abs() < 1e-12);
        assert_eq!(family.policy(family.initial()).params(), family.initial());
        assert!(PolicyFamily::new(p.clone(), vec![0.1; 3]).is_err());
        assert!(PolicyFamily::new(p, vec![0.0; 10]).is_err());
    }

    #[test]
    fn the_walk_family_starts_from_the_standing_pose_and_a_sine() {
        let family = nao_walk_linear();
        assert_eq!((family.initial().len(), family.sigma().len()), (33, 33));
        let walk = family.policy(family.initial()).walk().clone();
        // At t = 0 (sin = 0) every joint stands; a quarter period later both hips roll by
        // the sway, the ankles against it, and the hips pitch by ± the step.
        assert_eq!(walk.act(&[0.0, 0.0, 0.0]), STAND);
        let quarter = 0.25 * std::f64::consts::TAU / WALK_INITIAL_FREQUENCY;
        let a = walk.act(&[0.0, 0.0, quarter]);
        let moved = |j: Joint| a[j.index()] - STAND[j.index()];
        for (j, want) in [
            (Joint::LHipRoll, WALK_INITIAL_SWAY),
            (Joint::RHipRoll, WALK_INITIAL_SWAY),
            (Joint::LAnkleRoll, -WALK_INITIAL_SWAY),
            (Joint::RAnkleRoll, -WALK_INITIAL_SWAY),
            (Joint::LHipPitch, WALK_INITIAL_STEP),
            (Joint::RHipPitch, -WALK_INITIAL_STEP),
            (Joint::LKneePitch, 0.0),
        ] {
            assert!(
                (moved(j) - want).abs() < 1e-12,
                "{}: {}",
                j.name(),
                moved(j)
            );
        }
    }
}
