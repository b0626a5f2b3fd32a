//! Pieces the continuous domains share: reading a real action, and the 2-D point mass with
//! linear-Gaussian dynamics behind the linear dynamical system (Appendix F.3.3, Section
//! 6.4.1.3) and Cliff World (Appendix F.4.2).
//!
//! # Formula
//! State s = (x, y, vx, vy) (position, velocity), action a = (ax, ay) (acceleration), time
//! step Δt, noise standard deviation σ, w ~ N(0, I₄) drawn afresh each step:
//!
//! ```text
//! x'  = x  + Δt·vx + σ·w₁        vx' = vx + Δt·ax + σ·w₃
//! y'  = y  + Δt·vy + σ·w₂        vy' = vy + Δt·ay + σ·w₄
//! ```
//!
//! that is s' = A s + B a + σ w with `A = [[I, Δt·I], [0, I]]` and `B = [[0], [Δt·I]]`: a
//! forward Euler step of a frictionless point mass, linear in (s, a) so that a
//! linear-regression model of it converges to the true model (Appendix F.4.2). Actions are
//! not clipped, which would break that linearity.

use super::env::{EnvRng, Point};
use super::noise::fill_normal;

/// The first `N` coordinates of a real action. Missing coordinates (a shorter vector, or a
/// discrete action) read as 0, and so does NaN; ±∞ passes through for the domain to clip.
pub fn real_action<const N: usize>(action: &Point) -> [f64; N] {
    let mut out = [0.0; N];
    if let Some(v) = action.as_vector() {
        for (o, &x) in out.iter_mut().zip(v) {
            *o = if x.is_nan() { 0.0 } else { x };
        }
    }
    out
}

/// A 2-D point mass with linear-Gaussian dynamics (see the module's formula).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    dt: f64,
    noise_std: f64,
}

impl PointMass {
    /// A point mass stepped every `dt` seconds with noise standard deviation `noise_std` on
    /// each of the four state coordinates.
    ///
    /// # Errors
    /// A message when `dt` is not positive and finite or `noise_std` is not finite and ≥ 0.
    pub fn new(dt: f64, noise_std: f64) -> Result<Self, String> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("time step {dt} is not a positive number"));
        }
        if !(noise_std.is_finite() && noise_std >= 0.0) {
            return Err(format!(
                "noise standard deviation {noise_std} is not a number ≥ 0"
            ));
        }
        Ok(PointMass { dt, noise_std })
    }

    /// Δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// σ.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// E[s' | s, a] = A s + B a.
    pub fn mean_next(&self, s: &[f64; 4], a: [f64; 2]) -> [f64; 4] {
        let dt = self.dt;
        [
            s[0] + dt * s[2],
            s[1] + dt * s[3],
            s[2] + dt * a[0],
            s[3] + dt * a[1],
        ]
    }

    /// Moves `s` to s' = A s + B a + σ w. Always draws the four normals (two Box–Muller
    /// pairs), also when σ = 0, so the stream a step uses does not depend on σ.
    pub fn step(&self, s: &mut [f64; 4], a: [f64; 2], rng: &mut EnvRng) {
        let mut w = [0.0; 4];
        fill_normal(rng, self.noise_std, &mut w);
        let mean = self.mean_next(s, a);
        for ((si, m), wi) in s.iter_mut().zip(mean).zip(w) {
            *si = m + wi;
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn reads_actions_leniently() {
        assert_eq!(
            real_action::<2>(&Point::Vector(vec![1.5, -2.0, 9.0])),
            [1.5, -2.0]
        );
        assert_eq!(real_action::<2>(&Point::Vector(vec![3.0])), [3.0, 0.0]);
        assert_eq!(
            real_action::<2>(&Point::Vector(vec![f64::NAN, f64::INFINITY])),
            [0.0, f64::INFINITY]
        );
        assert_eq!(real_action::<1>(&Point::Discrete(4)), [0.0]);
    }

    #[test]
    fn noiseless_step_by_hand() {
        // Δt = 0.5, s = (1, 2, 3, −4), a = (2, 6):
        // x' = 1 + 0.5·3 = 2.5, y' = 2 + 0.5·(−4) = 0, vx' = 3 + 0.5·2 = 4, vy' = −4 + 0.5·6 = −1.
        let pm = PointMass::new(0.5, 0.0).unwrap();
        let mut s = [1.0, 2.0, 3.0, -4.0];
        pm.step(&mut s, [2.0, 6.0], &mut EnvRng::seed_from_u64(1));
        assert_eq!(s, [2.5, 0.0, 4.0, -1.0]);
    }

    #[test]
    fn validates() {
        assert!(PointMass::new(0.0, 0.1).is_err());
        assert!(PointMass::new(f64::NAN, 0.1).is_err());
        assert!(PointMass::new(0.1, -1.0).is_err());
        assert!(PointMass::new(0.1, f64::INFINITY).is_err());
        assert!(PointMass::new(0.1, 0.0).is_ok());
    }
}
