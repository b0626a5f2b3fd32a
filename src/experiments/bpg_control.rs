//! Chapter 3's experiments beyond the small grid world (Sections 3.5.2.3 and 3.5.3):
//!
//! - `bpg-continuous` (Fig. 3.4): Cart Pole Swing Up and Acrobot with their Gaussian MLP π_e
//!   (Appendix F.1.2); BPG (IS, α per domain, 500 trajectories per iteration) against MC.
//! - `dr-bpg` (Fig. 3.5a): the 10×10 stochastic grid world; DR-BPG against ASE (DR with
//!   π_b = π_e), each with the model built once from the first 10 iterations ("Fixed") and
//!   rebuilt from all data every iteration ("Update").

use std::fmt::Write as _;

use crate::domains::catalog::{Domain, DomainOptions, DomainTask, PolicyPair, truth, with_domain};
use crate::domains::env::{Environment, TabularMdp};
use crate::error::Result;
use crate::learn::bpg::Objective;

use super::bpg::{Panel, SeriesSpec, Trace, csv, figure, pair, run_series, shape};
use super::table::mean_and_ci;
use super::trials::Scale;
use super::{Experiment, ExperimentConfig, ExperimentResult};

/// BPG's step size in Cart Pole Swing Up (Fig. 3.4a). The dissertation's 5·10⁻⁵ was swept
/// for rllab's domains (Appendix F.1.3) and diverges in ours, where −IS² is far larger, so it
/// was chosen the same way: of 10⁻⁷, 3·10⁻⁸, 10⁻⁸, 3·10⁻⁹ and 10⁻⁹ (10 trials of 50
/// iterations, seed 5), the one with the lowest final MSE.
pub const SWINGUP_STEP: f64 = 3e-9;

/// BPG's step size in Acrobot (Fig. 3.4b), chosen by the same sweep.
pub const ACROBOT_STEP: f64 = 1e-8;

/// Step size of DR-BPG (the dissertation does not give it).
pub const DR_STEP: f64 = 1e-6;

/// A panel run inside its domain: the domain's π_e, its truth, then each series.
struct PanelTask<'a> {
    name: &'static str,
    series: Vec<SeriesSpec>,
    scale: &'a Scale,
    truth_episodes: u64,
    salt: u64,
    progress: &'a mut dyn FnMut(&str),
}

impl DomainTask for PanelTask<'_> {
    type Output = (Panel, String);

    fn run<E: Environment>(
        self,
        env: &E,
        mdp: Option<&dyn TabularMdp>,
        defaults: &dyn Fn() -> Result<PolicyPair>,
    ) -> Result<(Panel, String)> {
        let pair = defaults()?;
        let t = truth(env, mdp, pair.eval.as_ref(), self.truth_episodes, 0x5EED)?;
        let note = format!(
            "{}: π_e {}; v(π_e) = {:?} ({}{})",
            self.name,
            pair.recipe,
            t.value,
            t.method,
            t.std_error
                .map_or(String::new(), |se| format!(", standard error {se:.3e}"))
        );
        let mut series = Vec::new();
        for s in self.series {
            let traces = run_series(
                env,
                pair.eval.as_ref(),
                &s,
                self.scale,
                self.salt,
                &mut *self.progress,
            )?;
            series.push((s, traces));
        }
        let panel = Panel {
            name: self.name.into(),
            truth: t.value,
            series,
        };
        Ok((panel, note))
    }
}

/// The last iteration of each panel's series, for `summary.md`: the MSE of the running
/// estimate and the mean batch variance of the per-episode estimates (what BPG lowers), each
/// with its 95% half-width over the trials and its ratio to the panel's first α = 0 series.
/// The variance does not depend on how well v(π_e) itself is known, which the MSE does.
fn final_table(panels: &[&Panel], claim: &str) -> String {
    let mut s = String::from(
        "## The last iteration

MSE of the running estimate and mean batch variance of the per-episode estimates, ± their 95% half-widths over the trials; each ratio is to the panel's first α = 0 series.

| panel | series | MSE | MSE ratio | batch variance | variance ratio |
| --- | --- | --- | --- | --- | --- |
",
    );
    for p in panels {
        // Every trial counts, a diverged one too (its infinity or NaN shows in the table).
        let last = |traces: &[Trace]| {
            let of = |f: &dyn Fn(&Trace) -> Option<f64>| {
                mean_and_ci(&traces.iter().filter_map(f).collect::<Vec<_>>())
            };
            (
                of(&|t| t.estimates.last().map(|x| (x - p.truth).powi(2))),
                of(&|t| t.variances.last().copied()),
            )
        };
        let baseline = p
            .series
            .iter()
            .find(|(s, _)| s.options.step_size == 0.0)
            .map_or((f64::NAN, f64::NAN), |(_, t)| {
                let ((mse, _), (var, _)) = last(t);
                (mse, var)
            });
        for (spec, traces) in &p.series {
            let ((mse, mse_ci), (var, var_ci)) = last(traces);
            let _ = writeln!(
                s,
                "| {} | {} | {mse:.4e} ± {mse_ci:.2e} | {:.3} | {var:.4e} ± {var_ci:.2e} | {:.3} |",
                p.name,
                spec.label,
                mse / baseline.0,
                var / baseline.1
            );
        }
    }
    let _ = writeln!(s, "\n{claim}");
    s
}

/// `bpg-continuous`: Fig. 3.4.
///
/// # Errors
/// Any error of the domains or of BPG.
pub fn continuous(
    config: &ExperimentConfig,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    for (salt, (domain, name, step)) in [
        (Domain::CartpoleSwingup, "cartpole-swingup", SWINGUP_STEP),
        (Domain::Acrobot, "acrobot", ACROBOT_STEP),
    ]
    .into_iter()
    .enumerate()
    {
        let series = pair(
            Objective::Is,
            config.step_size.unwrap_or(step),
            shape(config, 200),
            ("BPG", "MC"),
        );
        let task = PanelTask {
            name,
            series,
            scale,
            truth_episodes: config.truth_episodes,
            salt: salt as u64,
            progress: &mut *progress,
        };
        let (panel, note) = with_domain(domain, &DomainOptions::default(), task)?;
        notes.push(note);
        panels.push(panel);
    }
    let o = panels[0].series[0].0.options;
    let steps: Vec<String> = panels
        .iter()
        .map(|p| format!("{:e} in {}", p.series[0].0.options.step_size, p.name))
        .collect();
    notes.push(format!(
        "BPG: {} iterations of {} episodes, α = {}, IS with the baseline; MC: α = 0",
        o.iterations,
        o.batch,
        steps.join(", ")
    ));
    let refs: Vec<&Panel> = panels.iter().collect();
    let section = final_table(
        &refs,
        "The dissertation (Fig. 3.4): BPG lowers MSE faster than MC in both; the gap is large in Cart Pole Swing Up and much smaller in Acrobot.",
    );
    let files = vec![
        ("bpg.csv".into(), csv(&panels)),
        figure(
            "fig3_4a.svg",
            "Fig. 3.4a: Cart Pole Swing Up",
            &[&panels[0]],
            false,
        ),
        figure("fig3_4b.svg", "Fig. 3.4b: Acrobot", &[&panels[1]], false),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::BpgContinuous,
        scale,
        notes,
        vec![section],
        files,
    ))
}

/// `dr-bpg`: Fig. 3.5a.
///
/// # Errors
/// Any error of BPG.
pub fn dr_bpg(
    config: &ExperimentConfig,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let mut series = Vec::new();
    for (objective, what) in [
        (Objective::DrFixed, "Fixed"),
        (Objective::DrUpdate, "Update"),
    ] {
        let labels = (format!("DR-BPG ({what})"), format!("ASE ({what})"));
        let two = pair(
            objective,
            config.step_size.unwrap_or(DR_STEP),
            shape(config, 500),
            (&labels.0, &labels.1),
        );
        series.extend(two);
    }
    let task = PanelTask {
        name: "gridworld-stochastic",
        series,
        scale,
        truth_episodes: config.truth_episodes,
        salt: 0,
        progress,
    };
    let (panel, note) = with_domain(Domain::GridworldStochastic, &DomainOptions::default(), task)?;
    let o = panel.series[0].0.options;
    let notes = vec![
        "domain `gridworld-stochastic` (Section 3.5.3): 10×10, the intended move with probability 0.9".to_string(),
        note,
        format!(
            "DR-BPG: {} iterations of {} episodes, α = {:e} (not given in the dissertation), with the baseline; the Fixed model is built from the first {} iterations, when the search starts; ASE: α = 0",
            o.iterations, o.batch, o.step_size, o.model_iterations
        ),
    ];
    let section = final_table(
        &[&panel],
        "The dissertation (Fig. 3.5a, 300 trials): with the fixed model DR-BPG has the lowest MSE (significant, p < 0.05); with the updated model it is competitive with ASE, not significantly lower.",
    );
    let files = vec![
        ("bpg.csv".into(), csv(std::slice::from_ref(&panel))),
        figure(
            "fig3_5a.svg",
            "Fig. 3.5a: DR-BPG vs ASE, stochastic Grid World",
            &[&panel],
            false,
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::DrBpg,
        scale,
        notes,
        vec![section],
        files,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A panel "toy" of v(π_e) = `truth` with a BPG and an MC series, each trial given as its
    /// (estimates, variances) per iteration.
    fn panel(truth: f64, bpg: &[(&[f64], &[f64])], mc: &[(&[f64], &[f64])]) -> Panel {
        let iterations = bpg.first().map_or(0, |t| t.0.len());
        let specs = pair(Objective::Is, 1e-6, (iterations, 10), ("BPG", "MC"));
        let traces = |trials: &[(&[f64], &[f64])]| {
            trials
                .iter()
                .map(|(e, v)| Trace {
                    estimates: e.to_vec(),
                    variances: v.to_vec(),
                    params: Vec::new(),
                })
                .collect()
        };
        Panel {
            name: "toy".into(),
            truth,
            series: specs.into_iter().zip([traces(bpg), traces(mc)]).collect(),
        }
    }

    #[test]
    fn final_table_reports_the_last_iteration_against_the_on_policy_series() {
        // Truth 1. BPG's last squared errors 0 and 4 (mean 2, half-width 1.96·√8/√2 = 3.92),
        // variances 3 and 5; MC's 1 and 9 (mean 5), variances 10 and 10.
        let panel = panel(
            1.0,
            &[(&[7.0, 1.0], &[9.0, 3.0]), (&[0.0, 3.0], &[9.0, 5.0])],
            &[(&[5.0, 0.0], &[1.0, 10.0]), (&[2.0, 4.0], &[1.0, 10.0])],
        );
        let table = final_table(&[&panel], "claim");
        assert!(
            table.contains("| toy | BPG | 2.0000e0 ± 3.92e0 | 0.400 | 4.0000e0 ± 1.96e0 | 0.400 |"),
            "{table}"
        );
        assert!(
            table.contains("| toy | MC | 5.0000e0 ± 7.84e0 | 1.000 | 1.0000e1 ± 0.00e0 | 1.000 |"),
            "{table}"
        );
        assert!(table.trim_end().ends_with("claim"));
    }

    #[test]
    fn final_table_shows_a_diverged_trial() {
        let panel = panel(
            0.0,
            &[(&[f64::INFINITY], &[1.0]), (&[1.0], &[1.0])],
            &[(&[1.0], &[1.0])],
        );
        let table = final_table(&[&panel], "");
        assert!(table.contains("| toy | BPG | inf"), "{table}");
    }
}
