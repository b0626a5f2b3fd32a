//! Where the residuals live: per measured variable, their size in one-step and open-loop
//! replays, their share of the whole, their size under conditions (direction of motion,
//! near a reversal, early or late in the episode, large or small commands, and the
//! simulator's own, such as a leg's stance and swing), and the lag at
//! which one-step residuals correlate most with changes of the variable's command.

use rayon::prelude::*;
use serde::Serialize;

use super::replay::{Mode, Replay, Trace, residuals, rms};

/// The longest command lag examined (steps).
pub const MAX_LAG: usize = 10;

/// The residuals' size under one condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// What holds, e.g. `rising`.
    pub name: String,
    /// One-step residual RMS while it holds.
    pub rms: f64,
    /// Steps where it holds.
    pub steps: usize,
}

/// The strongest correlation of one-step residuals with past command changes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LagPeak {
    /// k: residual at t against the command change at t − k.
    pub lag: usize,
    /// The correlation there.
    pub correlation: f64,
}

/// Where one variable's residuals live.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariableResiduals {
    /// The variable.
    pub variable: String,
    /// One-step residual RMS.
    pub one_step_rms: f64,
    /// Open-loop residual RMS.
    pub open_loop_rms: f64,
    /// Its share of all variables' one-step squared residuals.
    pub share: f64,
    /// RMS by condition.
    pub conditions: Vec<Condition>,
    /// The lag profile's peak, for a variable driven by a command.
    pub lag: Option<LagPeak>,
}

/// Where the residuals of `episodes` replayed under `model` live, variable by variable.
pub fn localise<R: Replay>(
    sim: &R,
    model: &R::Model,
    episodes: &[R::Episode],
) -> Vec<VariableResiduals> {
    let names = sim.variables();
    let one = residuals(sim, model, episodes, Mode::OneStep);
    let open = residuals(sim, model, episodes, Mode::OpenLoop);
    let measured: Vec<Trace> = episodes.iter().map(|e| sim.measured(e)).collect();
    let all: Vec<usize> = (0..names.len()).collect();
    let total = rms(&one, &all).powi(2) * names.len() as f64;
    (0..names.len())
        .into_par_iter()
        .map(|v| {
            let drives: Vec<Option<Vec<f64>>> = episodes.iter().map(|e| sim.drive(e, v)).collect();
            let phases: Vec<Vec<(String, Vec<bool>)>> =
                episodes.iter().map(|e| sim.phases(e, v)).collect();
            let one_step_rms = rms(&one, &[v]);
            VariableResiduals {
                variable: names[v].clone(),
                one_step_rms,
                open_loop_rms: rms(&open, &[v]),
                share: if total > 0.0 {
                    one_step_rms.powi(2) / total
                } else {
                    0.0
                },
                conditions: [
                    conditions(&one, &measured, &drives, v),
                    phase_conditions(&one, &phases, v),
                ]
                .concat(),
                lag: lag_peak(&one, &drives, v),
            }
        })
        .collect()
}

/// The residual RMS under each condition.
fn conditions(
    residuals: &[Trace],
    measured: &[Trace],
    drives: &[Option<Vec<f64>>],
    v: usize,
) -> Vec<Condition> {
    const NAMES: [&str; 9] = [
        "rising",
        "falling",
        "at rest",
        "within 2 steps of a reversal",
        "away from reversals",
        "first half of the episode",
        "second half of the episode",
        "command step above the median",
        "command step at or below the median",
    ];
    let mut sums = [(0.0, 0usize); NAMES.len()];
    let mut add = |i: usize, r: f64| {
        sums[i].0 += r * r;
        sums[i].1 += 1;
    };
    for ((r, m), d) in residuals.iter().zip(measured).zip(drives) {
        let steps = r.steps();
        let x = m.column(v);
        let motion: Vec<f64> = (0..steps)
            .map(|t| if t == 0 { 0.0 } else { x[t] - x[t - 1] })
            .collect();
        let scale = motion.iter().map(|d| d.abs()).fold(0.0, f64::max) * 1e-3;
        let sign = |d: f64| {
            if d > scale {
                1
            } else if d < -scale {
                -1
            } else {
                0
            }
        };
        let reversal: Vec<bool> = (0..steps)
            .map(|t| t >= 1 && sign(motion[t]) * sign(motion[t - 1]) < 0)
            .collect();
        let command_steps: Option<Vec<f64>> = d.as_ref().map(|u| {
            (0..steps)
                .map(|t| (u[t] - if t == 0 { x[0] } else { x[t - 1] }).abs())
                .collect()
        });
        let median = command_steps.as_ref().map(|c| {
            let mut s = c.clone();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        });
        for t in 0..steps {
            let e = r.at(t, v);
            add(
                match sign(motion[t]) {
                    1 => 0,
                    -1 => 1,
                    _ => 2,
                },
                e,
            );
            let near = (t.saturating_sub(2)..(t + 3).min(steps)).any(|s| reversal[s]);
            add(if near { 3 } else { 4 }, e);
            add(if 2 * t < steps { 5 } else { 6 }, e);
            if let (Some(c), Some(med)) = (&command_steps, median) {
                add(if c[t] > med { 7 } else { 8 }, e);
            }
        }
    }
    NAMES
        .iter()
        .zip(sums)
        .filter(|(_, (_, n))| *n > 0)
        .map(|(name, (s, n))| Condition {
            name: name.to_string(),
            rms: (s / n as f64).sqrt(),
            steps: n,
        })
        .collect()
}

/// The residual RMS under each of the simulator's own conditions ([`Replay::phases`]), in the
/// order they are first met.
fn phase_conditions(
    residuals: &[Trace],
    phases: &[Vec<(String, Vec<bool>)>],
    v: usize,
) -> Vec<Condition> {
    let mut sums: Vec<(String, f64, usize)> = Vec::new();
    for (r, p) in residuals.iter().zip(phases) {
        for (name, holds) in p {
            let i = match sums.iter().position(|s| &s.0 == name) {
                Some(i) => i,
                None => {
                    sums.push((name.clone(), 0.0, 0));
                    sums.len() - 1
                }
            };
            for (t, _) in holds.iter().enumerate().filter(|(_, h)| **h) {
                let e = r.at(t, v);
                sums[i].1 += e * e;
                sums[i].2 += 1;
            }
        }
    }
    sums.into_iter()
        .filter(|s| s.2 > 0)
        .map(|(name, s, n)| Condition {
            name,
            rms: (s / n as f64).sqrt(),
            steps: n,
        })
        .collect()
}

/// The lag k ∈ 0..=[`MAX_LAG`] maximising |corr(r_t, Δu_{t−k})|, Δu_t = u_t − u_{t−1}.
fn lag_peak(residuals: &[Trace], drives: &[Option<Vec<f64>>], v: usize) -> Option<LagPeak> {
    if drives.iter().any(Option::is_none) || drives.is_empty() {
        return None;
    }
    let profile: Vec<f64> = (0..=MAX_LAG)
        .map(|k| {
            let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
            for (r, d) in residuals.iter().zip(drives) {
                let u = d.as_ref().expect("checked above");
                for t in (k + 1)..r.steps() {
                    let (x, y) = (r.at(t, v), u[t - k] - u[t - k - 1]);
                    sxy += x * y;
                    sxx += x * x;
                    syy += y * y;
                }
            }
            if sxx > 0.0 && syy > 0.0 {
                sxy / (sxx * syy).sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let lag = (0..profile.len()).max_by(|&a, &b| profile[a].abs().total_cmp(&profile[b].abs()))?;
    Some(LagPeak {
        lag,
        correlation: profile[lag],
    })
}
