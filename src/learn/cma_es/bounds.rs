//! Box bounds for CMA-ES by a smooth, periodic transformation of the search space: the
//! algorithm samples and adapts in ℝⁿ as if unbounded, and every candidate is mapped into the
//! box before it is evaluated.
//!
//! # Formula
//! Per coordinate with bounds l < u, the margins a_l = min((u − l)/2, (1 + |l|)/20) and
//! a_u = min((u − l)/2, (1 + |u|)/20). x is first shifted by a multiple of the period
//! 2(u − l + a_l + a_u) into [l − a_l, u + a_u + (u − l + a_l + a_u)) and reflected at
//! u + a_u, which puts it in [l − a_l, u + a_u]; then
//! - T(x) = l + (x − (l − a_l))² / (4 a_l) for x < l + a_l,
//! - T(x) = u − (x − (u + a_u))² / (4 a_u) for x > u − a_u,
//! - T(x) = x in between.
//!
//! T is the identity inside the box away from its faces, continuous with a continuous first
//! derivative everywhere, and T(ℝ) = \[l, u\]: a bound is reached (T = l at x = l − a_l) with
//! zero slope, so the distribution can sit on it. With one bound finite the other side is the
//! identity and x beyond the finite margin is reflected once. This is the transformation of
//! pycma's `BoundTransform` (N. Hansen, `cma.transformations.BoxConstraintsLinQuadTransformation`,
//! <https://github.com/CMA-ES/pycma>); the tutorial (Hansen, 2016, Appendix B.3) lists it among
//! the boundary-handling options, next to resampling and repair with a penalty. It needs no
//! penalty weight and wastes no evaluations on infeasible points, which the GAT policies'
//! joint limits would otherwise make frequent.

use crate::error::{Error, Result};

/// A checked box: per coordinate l_i < u_i, either may be infinite.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Bounds {
    /// The box \[`lower`, `upper`\].
    ///
    /// # Errors
    /// A usage error for lengths that differ, a NaN, or l_i ≥ u_i.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        if lower.len() != upper.len() {
            return Err(Error::usage(format!(
                "{} lower bounds but {} upper bounds",
                lower.len(),
                upper.len()
            )));
        }
        if let Some(i) = (0..lower.len())
            .find(|&i| lower[i].is_nan() || upper[i].is_nan() || lower[i] >= upper[i])
        {
            return Err(Error::usage(format!(
                "bound {i}: the lower bound {} is not below the upper bound {}",
                lower[i], upper[i]
            )));
        }
        Ok(Bounds { lower, upper })
    }

    /// Coordinates n.
    pub fn len(&self) -> usize {
        self.lower.len()
    }

    /// Whether the box has no coordinates.
    pub fn is_empty(&self) -> bool {
        self.lower.is_empty()
    }

    /// l.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// u.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Whether `x` lies in the box.
    pub fn contains(&self, x: &[f64]) -> bool {
        x.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(&v, (&l, &u))| l <= v && v <= u)
    }

    /// T(x) into `out`, coordinate by coordinate (module docs).
    pub fn transform(&self, x: &[f64], out: &mut [f64]) {
        for ((o, &v), (&l, &u)) in out
            .iter_mut()
            .zip(x)
            .zip(self.lower.iter().zip(&self.upper))
        {
            *o = transform_one(v, l, u);
        }
    }
}

/// T(x) for one coordinate with bounds l < u (either may be infinite).
fn transform_one(x: f64, l: f64, u: f64) -> f64 {
    match (l.is_finite(), u.is_finite()) {
        (false, false) => x,
        (true, false) => {
            let a = (1.0 + l.abs()) / 20.0;
            let x = if x < l - a { 2.0 * (l - a) - x } else { x };
            if x < l + a {
                l + (x - (l - a)).powi(2) / (4.0 * a)
            } else {
                x
            }
        }
        (false, true) => -transform_one(-x, -u, f64::INFINITY),
        (true, true) => {
            let half = (u - l) / 2.0;
            let al = half.min((1.0 + l.abs()) / 20.0);
            let au = half.min((1.0 + u.abs()) / 20.0);
            let (start, end) = (l - al, u + au);
            let period = 2.0 * (end - start);
            let mut y = start + (x - start).rem_euclid(period);
            if y > end {
                y = 2.0 * end - y;
            }
            if y < l + al {
                l + (y - start).powi(2) / (4.0 * al)
            } else if y > u - au {
                u - (y - end).powi(2) / (4.0 * au)
            } else {
                y
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_values() {
        // l = 0, u = 10: a_l = min(5, 1/20) = 0.05, a_u = min(5, 11/20) = 0.55.
        let (l, u) = (0.0, 10.0);
        assert_eq!(transform_one(5.0, l, u), 5.0);
        // x = l − a_l maps to l; x = 0 (inside the lower margin): 0 + 0.05²/0.2 = 0.0125.
        assert!((transform_one(-0.05, l, u) - 0.0).abs() < 1e-15);
        assert!((transform_one(0.0, l, u) - 0.0125).abs() < 1e-15);
        // x = u + a_u = 10.55 maps to u; x = 11.1 reflects to 10.0: 10 − 0.55²/2.2 = 9.8625.
        assert!((transform_one(10.55, l, u) - 10.0).abs() < 1e-12);
        assert!((transform_one(11.1, l, u) - 9.8625).abs() < 1e-12);
        // One period later (2 · 10.6 = 21.2) the same value.
        assert!((transform_one(5.0 + 21.2, l, u) - 5.0).abs() < 1e-12);
        // Lower bound only, l = 1: a = 0.1; x = 0.8 reflects to 1.0 → 1 + 0.1²/0.4 = 1.025.
        assert!((transform_one(0.8, 1.0, f64::INFINITY) - 1.025).abs() < 1e-12);
        assert_eq!(transform_one(7.0, 1.0, f64::INFINITY), 7.0);
        // Upper bound only, the mirror image.
        assert!((transform_one(-0.8, f64::NEG_INFINITY, -1.0) + 1.025).abs() < 1e-12);
        assert_eq!(transform_one(-3.0, f64::NEG_INFINITY, f64::INFINITY), -3.0);
    }

    #[test]
    fn maps_everything_into_the_box_continuously() {
        let b = Bounds::new(vec![-1.0, 0.0, 2.0], vec![1.0, 0.01, f64::INFINITY]).unwrap();
        let mut prev: Option<Vec<f64>> = None;
        let mut out = [0.0; 3];
        for k in -400_000..=400_000 {
            let v = f64::from(k) * 1e-4;
            b.transform(&[v, v, v], &mut out);
            assert!(b.contains(&out), "T({v}) = {out:?}");
            if let Some(p) = &prev {
                // Slope at most 1: a step of 1e-4 moves T by at most 1e-4.
                for (a, c) in p.iter().zip(&out) {
                    assert!((a - c).abs() <= 1e-4 + 1e-12, "jump at {v}");
                }
            }
            prev = Some(out.to_vec());
        }
    }

    #[test]
    fn bad_boxes_are_usage_errors() {
        assert!(Bounds::new(vec![0.0], vec![0.0]).is_err());
        assert!(Bounds::new(vec![1.0], vec![0.0]).is_err());
        assert!(Bounds::new(vec![f64::NAN], vec![0.0]).is_err());
        assert!(Bounds::new(vec![0.0, 1.0], vec![1.0]).is_err());
    }
}
