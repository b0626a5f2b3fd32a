//! Cart-pole (Section 4.4.1) as a [`Replay`]: the whole state (x, ẋ, θ, θ̇) is measured, so a
//! one-step replay starts from each logged state exactly. Candidates: a weaker or stronger
//! motor, viscous friction on the cart and at the pole's hinge, and a different pole length.
//!
//! # Formula
//! With F = ±`force`, the cart's friction enters as a force, F' = F − μ_c·ẋ, the accelerations
//! are those of [`CartPoleDynamics::accelerations`] at F', less μ_p·θ̇ on θ̈, integrated by
//! [`euler`]. μ_c = μ_p = 0 and F = 10 N is Gym's cart-pole, the `cartpole` domain.

use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::effect::{Candidate, Param, Scale};
use super::replay::{Mode, Replay, Trace};
use crate::domains::cartpole::{CartPoleDynamics, FORCE, GYM_DYNAMICS, START_HALF_WIDTH, euler};
use crate::domains::env::EnvRng;
use crate::domains::noise::standard_normal;
use crate::domains::sample::episode_rng;
use crate::error::{Error, Location, Result};
use crate::io::{Episodes, LogSet, Needs, ScanOptions, ValuesRef, Visitor, scan};

/// A cart-pole model: Gym's constants, the motor's force and two frictions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CartPoleModel {
    /// g (m/s²).
    pub gravity: f64,
    /// The cart's mass (kg).
    pub cart_mass: f64,
    /// The pole's mass (kg).
    pub pole_mass: f64,
    /// The pole's half-length l (m).
    pub half_length: f64,
    /// The motor's force magnitude (N).
    pub force: f64,
    /// μ_c, viscous friction on the cart (N·s/m). Off: 0.
    pub cart_friction: f64,
    /// μ_p, viscous friction at the hinge (1/s). Off: 0.
    pub pole_friction: f64,
}

impl Default for CartPoleModel {
    /// The `cartpole` domain's dynamics.
    fn default() -> Self {
        CartPoleModel {
            gravity: GYM_DYNAMICS.gravity,
            cart_mass: GYM_DYNAMICS.cart_mass,
            pole_mass: GYM_DYNAMICS.pole_mass,
            half_length: GYM_DYNAMICS.half_length,
            force: FORCE,
            cart_friction: 0.0,
            pole_friction: 0.0,
        }
    }
}

impl CartPoleModel {
    /// One step from `s` with action 1 (push right) or 0 (push left).
    pub fn step(&self, s: &[f64; 4], action: i64) -> [f64; 4] {
        let dynamics = CartPoleDynamics {
            cart_mass: self.cart_mass,
            pole_mass: self.pole_mass,
            half_length: self.half_length,
            gravity: self.gravity,
            ..GYM_DYNAMICS
        };
        let push = if action == 1 { self.force } else { -self.force };
        let (x_acc, theta_acc) =
            dynamics.accelerations(s[2], s[3], push - self.cart_friction * s[1]);
        euler(s, x_acc, theta_acc - self.pole_friction * s[3])
    }

    fn field(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "force" => &mut self.force,
            "cart_friction" => &mut self.cart_friction,
            "pole_friction" => &mut self.pole_friction,
            "half_length" => &mut self.half_length,
            _ => return None,
        })
    }
}

/// One measured cart-pole episode.
#[derive(Debug, Clone, PartialEq)]
pub struct CartPoleEpisode {
    /// s_0.
    pub start: [f64; 4],
    /// a_0 … a_{T−1}.
    pub actions: Vec<i64>,
    /// s_1 … s_T, T × 4.
    pub states: Trace,
}

/// Cart-pole's replay.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CartPoleReplay;

const VARIABLES: [&str; 4] = ["x", "x_dot", "theta", "theta_dot"];

/// The units of [`VARIABLES`].
const UNITS: [&str; 4] = ["m", "m/s", "rad", "rad/s"];

fn state(t: &Trace, i: usize) -> [f64; 4] {
    std::array::from_fn(|v| t.at(i, v))
}

impl Replay for CartPoleReplay {
    type Episode = CartPoleEpisode;
    type Model = CartPoleModel;

    fn variables(&self) -> Vec<String> {
        VARIABLES.iter().map(|s| s.to_string()).collect()
    }

    fn units(&self) -> Vec<&'static str> {
        UNITS.to_vec()
    }

    fn library(&self, m: &CartPoleModel) -> Vec<Candidate> {
        let one =
            |effect: &str, name: &str, unit: &str, lo: f64, hi: f64, scale, current| Candidate {
                effect: effect.into(),
                site: "cart-pole".into(),
                params: vec![Param::new(name, unit, lo, hi, scale, current)],
                variables: (0..VARIABLES.len()).collect(),
            };
        vec![
            one("motor force", "force", "N", 1.0, 30.0, Scale::Log, m.force),
            one(
                "cart friction",
                "cart_friction",
                "N·s/m",
                0.0,
                5.0,
                Scale::Linear,
                m.cart_friction,
            ),
            one(
                "pole friction",
                "pole_friction",
                "1/s",
                0.0,
                5.0,
                Scale::Linear,
                m.pole_friction,
            ),
            one(
                "pole length",
                "half_length",
                "m",
                0.1,
                2.0,
                Scale::Log,
                m.half_length,
            ),
        ]
    }

    fn apply(&self, m: &CartPoleModel, candidate: &Candidate, params: &[f64]) -> CartPoleModel {
        let mut out = *m;
        for (p, &v) in candidate.params.iter().zip(params) {
            if let Some(x) = out.field(&p.name) {
                *x = v;
            }
        }
        out
    }

    fn measured(&self, e: &CartPoleEpisode) -> Trace {
        e.states.clone()
    }

    fn replay(&self, m: &CartPoleModel, e: &CartPoleEpisode, mode: Mode) -> Trace {
        let mut out = Trace::with_capacity(4, e.actions.len());
        let mut s = e.start;
        for (t, &a) in e.actions.iter().enumerate() {
            if mode == Mode::OneStep && t > 0 {
                s = state(&e.states, t - 1);
            }
            s = m.step(&s, a);
            out.values.extend_from_slice(&s);
        }
        out
    }
}

/// `episodes` cart-pole episodes of `steps` uniformly random pushes in `model`, from Gym's
/// starts, every logged state with N(0, `noise`²) added; episode i from its own stream of
/// `seed`. Episodes are not cut at the failure thresholds.
pub fn excite(
    model: &CartPoleModel,
    episodes: usize,
    steps: usize,
    noise: f64,
    seed: u64,
) -> Vec<CartPoleEpisode> {
    (0..episodes)
        .into_par_iter()
        .map(|i| {
            let mut rng: EnvRng = episode_rng(seed, i as u64);
            let w = START_HALF_WIDTH;
            let mut s: [f64; 4] = std::array::from_fn(|_| rng.random_range(-w..w));
            let start = s;
            let mut actions = Vec::with_capacity(steps);
            let mut states = Trace::with_capacity(4, steps);
            for _ in 0..steps {
                let a = rng.random_range(0..2i64);
                s = model.step(&s, a);
                actions.push(a);
                for x in s {
                    states.values.push(x + noise * standard_normal(&mut rng));
                }
            }
            CartPoleEpisode {
                start,
                actions,
                states,
            }
        })
        .collect()
}

struct CartPolePass<'a> {
    log: &'a LogSet,
}

impl Visitor for CartPolePass<'_> {
    type State = Vec<((usize, u64), CartPoleEpisode)>;

    fn init(&self) -> Self::State {
        Vec::new()
    }

    fn visit(&self, out: &mut Self::State, episodes: &Episodes<'_>) -> Result<()> {
        let steps = &episodes.steps;
        let (Some(ValuesRef::Vector { dim: 4, data: s }), Some(ValuesRef::Discrete(a))) =
            (steps.state, steps.action)
        else {
            return Err(Error::data(
                Location::file(&self.log.files[steps.file].path).column("state"),
                "cart-pole logs have 4-component states and integer actions",
            ));
        };
        for (i, r) in episodes.ranges().enumerate() {
            if r.len() < 2 {
                continue;
            }
            let row = |t: usize| -> [f64; 4] { std::array::from_fn(|v| s[(r.start + t) * 4 + v]) };
            let mut states = Trace::with_capacity(4, r.len() - 1);
            for t in 1..r.len() {
                states.values.extend_from_slice(&row(t));
            }
            out.push((
                (steps.file, episodes.first_row_of(i)),
                CartPoleEpisode {
                    start: row(0),
                    actions: a[r.start..r.end - 1].to_vec(),
                    states,
                },
            ));
        }
        Ok(())
    }

    fn merge(&self, into: &mut Self::State, other: Self::State) {
        into.extend(other);
    }
}

/// The measured episodes of a `cartpole` log, in file and row order.
///
/// # Errors
/// A data error naming the file when the state or action columns do not fit cart-pole; the
/// scan's errors.
pub fn read_log(log: &LogSet) -> Result<Vec<CartPoleEpisode>> {
    let options = ScanOptions::new(Needs {
        state: true,
        action: true,
        terminal: true,
        ..Needs::default()
    });
    let (mut episodes, _) = scan(log, &options, &CartPolePass { log })?;
    episodes.sort_by_key(|(k, _)| *k);
    Ok(episodes.into_iter().map(|(_, e)| e).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::cartpole::CartPole;
    use crate::domains::env::{Environment, Point};
    use rand::SeedableRng;

    #[test]
    fn the_default_model_steps_exactly_as_the_domain() {
        let env = CartPole::default();
        let mut rng = EnvRng::seed_from_u64(2);
        let mut s = env.reset(&mut rng);
        let model = CartPoleModel::default();
        for t in 0..20 {
            let a = (t % 3 == 0) as i64;
            let want = model.step(&s, a);
            env.step(&mut s, &Point::Discrete(a as usize), &mut rng);
            assert_eq!(s, want, "t = {t}");
        }
    }

    #[test]
    fn friction_slows_the_cart() {
        let m = CartPoleModel {
            cart_friction: 2.0,
            ..CartPoleModel::default()
        };
        let s = [0.0, 1.0, 0.0, 0.0];
        assert!(m.step(&s, 1)[1] < CartPoleModel::default().step(&s, 1)[1]);
    }
}
