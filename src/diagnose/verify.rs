//! How far the model is from the measurements on episodes the diagnosis did not fit: one-step
//! and open-loop errors, the distance between measured and simulated value distributions, and
//! the gap in the logged commands' value.

use serde::Serialize;

use super::replay::{Mode, Replay, Trace, difference, residuals, rms};

/// A model's errors on held-out episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Errors {
    /// One-step residual RMS over every variable (of mixed units where [`Errors::by_unit`]
    /// has more than one).
    pub one_step_rms: f64,
    /// Open-loop residual RMS over every variable.
    pub open_loop_rms: f64,
    /// The same two over the variables of each unit, in the order the units first appear.
    pub by_unit: Vec<UnitErrors>,
    /// Per variable: (one-step RMS, open-loop RMS).
    pub per_variable: Vec<(f64, f64)>,
    /// The mean over variables of the Wasserstein-1 distance between the measured values and
    /// the open-loop replay's, pooled over steps and episodes.
    pub distribution_distance: f64,
    /// v(π, real) − v(π, sim) of the logged commands: the mean return of the measured traces
    /// minus that of the open-loop replays, where the task's reward is a function of the
    /// measured variables.
    pub value_gap: Option<f64>,
}

/// One-step and open-loop residual RMS over the variables of one unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnitErrors {
    /// The variables' unit.
    pub unit: String,
    /// How many variables have it.
    pub variables: usize,
    /// One-step residual RMS over them.
    pub one_step_rms: f64,
    /// Open-loop residual RMS over them.
    pub open_loop_rms: f64,
}

/// The variables of each of `units`, grouped by unit in order of first appearance.
fn by_unit(units: &[&str]) -> Vec<(String, Vec<usize>)> {
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (v, &u) in units.iter().enumerate() {
        match groups.iter_mut().find(|(name, _)| name == u) {
            Some((_, members)) => members.push(v),
            None => groups.push((u.to_string(), vec![v])),
        }
    }
    groups
}

/// `model`'s errors on `episodes`.
pub fn errors<R: Replay>(sim: &R, model: &R::Model, episodes: &[R::Episode]) -> Errors {
    let v = sim.variables().len();
    let all: Vec<usize> = (0..v).collect();
    let one = residuals(sim, model, episodes, Mode::OneStep);
    let measured: Vec<Trace> = episodes.iter().map(|e| sim.measured(e)).collect();
    let replayed: Vec<Trace> = episodes
        .iter()
        .map(|e| sim.replay(model, e, Mode::OpenLoop))
        .collect();
    let open: Vec<Trace> = measured
        .iter()
        .zip(&replayed)
        .map(|(m, r)| difference(m, r))
        .collect();
    let distance = (0..v)
        .map(|j| {
            let pool = |ts: &[Trace]| ts.iter().flat_map(|t| t.column(j)).collect::<Vec<_>>();
            wasserstein1(pool(&measured), pool(&replayed))
        })
        .sum::<f64>()
        / v.max(1) as f64;
    let values: Option<Vec<f64>> = episodes
        .iter()
        .zip(measured.iter().zip(&replayed))
        .map(|(e, (m, r))| Some(sim.value(e, m)? - sim.value(e, r)?))
        .collect();
    Errors {
        one_step_rms: rms(&one, &all),
        open_loop_rms: rms(&open, &all),
        by_unit: by_unit(&sim.units())
            .into_iter()
            .map(|(unit, members)| UnitErrors {
                unit,
                variables: members.len(),
                one_step_rms: rms(&one, &members),
                open_loop_rms: rms(&open, &members),
            })
            .collect(),
        per_variable: (0..v)
            .map(|j| (rms(&one, &[j]), rms(&open, &[j])))
            .collect(),
        distribution_distance: distance,
        value_gap: values
            .filter(|g| !g.is_empty())
            .map(|g| g.iter().sum::<f64>() / g.len() as f64),
    }
}

/// W₁ between the empirical distributions of `a` and `b` (equal sizes): the mean absolute
/// difference of their sorted values.
pub fn wasserstein1(mut a: Vec<f64>, mut b: Vec<f64>) -> f64 {
    if a.is_empty() || a.len() != b.len() {
        return 0.0;
    }
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f64>() / a.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variables_group_by_unit_in_order_of_first_appearance() {
        let groups = by_unit(&["rad", "m", "rad", "rad/s", "m"]);
        let expected = [("rad", vec![0, 2]), ("m", vec![1, 4]), ("rad/s", vec![3])];
        assert_eq!(groups.len(), expected.len());
        for ((unit, members), (u, m)) in groups.iter().zip(&expected) {
            assert_eq!((unit.as_str(), members), (*u, m));
        }
    }

    #[test]
    fn wasserstein_is_hand_computed() {
        // Sorted: (0, 1, 5) vs (1, 2, 2): |0−1| + |1−2| + |5−2| = 5, over 3.
        assert!((wasserstein1(vec![5.0, 0.0, 1.0], vec![2.0, 1.0, 2.0]) - 5.0 / 3.0).abs() < 1e-12);
        assert_eq!(wasserstein1(vec![1.0, 2.0], vec![2.0, 1.0]), 0.0);
    }
}
