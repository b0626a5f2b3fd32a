//! A candidate effect: what it is, where it acts, its named parameters with their ranges, and
//! which measured variables it can change.

use serde::Serialize;

/// How a parameter's range is searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Evenly spaced values.
    Linear,
    /// Evenly spaced logarithms (a positive range spanning decades).
    Log,
    /// Every integer in the range.
    Integer,
}

/// One named parameter of a candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    /// Its name, as the model file writes it (e.g. `delay_steps`, `servo.kp`).
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// The least value searched.
    pub lo: f64,
    /// The largest value searched.
    pub hi: f64,
    /// How the range is searched.
    pub scale: Scale,
    /// Its value in the model the candidate is fitted against (where the effect is off, or
    /// as the model already has it).
    pub current: f64,
    /// The same quantity in a unit readers think in: the factor to it and its name (a delay
    /// of control cycles also in ms).
    pub also: Option<(f64, String)>,
    /// Grid points its fit searches, where the objective is too rough for the default
    /// (`fit`'s 13 for one parameter, 7 per parameter of several).
    pub points: Option<usize>,
}

impl Param {
    /// The parameter `name` (in `unit`) searched over \[`lo`, `hi`\] on `scale`, its value in
    /// the model `current`.
    pub fn new(name: &str, unit: &str, lo: f64, hi: f64, scale: Scale, current: f64) -> Param {
        Param {
            name: name.into(),
            unit: unit.into(),
            lo,
            hi,
            scale,
            current,
            also: None,
            points: None,
        }
    }

    /// The parameter also reported as `factor`·value `unit`.
    pub fn also(self, factor: f64, unit: &str) -> Param {
        Param {
            also: Some((factor, unit.into())),
            ..self
        }
    }

    /// The parameter searched on a grid of `points` points.
    pub fn dense(self, points: usize) -> Param {
        Param {
            points: Some(points),
            ..self
        }
    }

    /// The parameter's value at u ∈ \[0, 1\] along its range (rounded for an integer one).
    pub fn at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.scale {
            Scale::Linear => self.lo + u * (self.hi - self.lo),
            Scale::Log => (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp(),
            Scale::Integer => (self.lo + u * (self.hi - self.lo)).round(),
        }
    }

    /// Where `value` lies along the range, in \[0, 1\].
    pub fn position(&self, value: f64) -> f64 {
        let u = match self.scale {
            Scale::Linear | Scale::Integer => (value - self.lo) / (self.hi - self.lo),
            Scale::Log => (value.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln()),
        };
        if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Its value in the model, and for an integer parameter the values one step either side
    /// within the range.
    pub fn neighbours(&self) -> Vec<f64> {
        match self.scale {
            Scale::Integer => [self.current - 1.0, self.current, self.current + 1.0]
                .into_iter()
                .filter(|v| (self.lo..=self.hi).contains(v))
                .collect(),
            _ => vec![self.current],
        }
    }

    /// `count` grid points along the range (every integer for an integer parameter), with the
    /// current value among them.
    pub fn grid(&self, count: usize) -> Vec<f64> {
        let mut g: Vec<f64> = match self.scale {
            Scale::Integer => {
                let (lo, hi) = (self.lo.round() as i64, self.hi.round() as i64);
                (lo..=hi).map(|i| i as f64).collect()
            }
            _ => (0..count)
                .map(|i| self.at(i as f64 / (count.max(2) - 1) as f64))
                .collect(),
        };
        g.push(self.current);
        g.sort_by(f64::total_cmp);
        g.dedup();
        g
    }
}

/// A candidate effect at one site.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The effect's kind, e.g. `command delay`.
    pub effect: String,
    /// Where it acts, e.g. a joint's name.
    pub site: String,
    /// Its parameters.
    pub params: Vec<Param>,
    /// The measured variables it can change (trace indices).
    pub variables: Vec<usize>,
}

impl Candidate {
    /// The parameters' values in the model it is fitted against.
    pub fn current(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.current).collect()
    }

    /// Several candidates at one site acting together, as one: their parameters in order,
    /// the variables any of them changes, the effects named "a + b".
    pub fn joint(parts: &[&Candidate]) -> Candidate {
        let mut variables: Vec<usize> = parts.iter().flat_map(|c| c.variables.clone()).collect();
        variables.sort_unstable();
        variables.dedup();
        Candidate {
            effect: parts
                .iter()
                .map(|c| c.effect.as_str())
                .collect::<Vec<_>>()
                .join(" + "),
            site: parts.first().map(|c| c.site.clone()).unwrap_or_default(),
            params: parts.iter().flat_map(|c| c.params.clone()).collect(),
            variables,
        }
    }

    /// "effect on site".
    pub fn label(&self) -> String {
        format!("{} on {}", self.effect, self.site)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(scale: Scale, lo: f64, hi: f64, current: f64) -> Param {
        Param::new("p", "", lo, hi, scale, current)
    }

    #[test]
    fn ranges_map_to_the_unit_interval_and_back() {
        let log = param(Scale::Log, 0.1, 10.0, 1.0);
        assert!((log.at(0.5) - 1.0).abs() < 1e-12);
        assert!((log.position(10.0) - 1.0).abs() < 1e-12);
        let lin = param(Scale::Linear, -1.0, 1.0, 0.0);
        assert_eq!(lin.at(0.75), 0.5);
        assert_eq!(lin.position(5.0), 1.0);
        let int = param(Scale::Integer, 0.0, 4.0, 0.0);
        assert_eq!(int.at(0.6), 2.0);
    }

    #[test]
    fn grids_hold_the_current_value() {
        assert_eq!(
            param(Scale::Integer, 0.0, 3.0, 0.0).grid(9),
            vec![0.0, 1.0, 2.0, 3.0]
        );
        assert_eq!(
            param(Scale::Linear, 0.0, 1.0, 0.3).grid(3),
            vec![0.0, 0.3, 0.5, 1.0]
        );
    }
}
