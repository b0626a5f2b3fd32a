//! `ripe experiment ris-singlepath`: Fig. 5.5 (Section 5.5.2.1). The five-state single-path
//! MDP (Fig. 5.3, Appendix F.3.1; L = 5, π_b(a0) = 0.6, π_e(a0) = 0.4) and IS with OIS,
//! RIS(0), RIS(3) and RIS(4) weights, and REG (Appendix D.3), which is given the MDP's d_0
//! and P.

use crate::domains::catalog::Domain;
use crate::error::Result;
use crate::estimators::EstimatorKind::Is;
use crate::ris::BehaviorClass;

use super::plan::{Plan, SettingPlan};
use super::trials::{Scale, Weights};
use super::{Comparison, Experiment, ExperimentResult, Figure};

/// The weightings of Fig. 5.5.
const WEIGHTS: [Weights; 5] = [
    Weights::Ois,
    Weights::Ris(0),
    Weights::Ris(3),
    Weights::Ris(4),
    Weights::Reg,
];

/// Runs the experiment at `scale`.
///
/// # Errors
/// Any error of generation, fitting or estimation.
pub fn run(scale: &Scale, progress: &mut dyn FnMut(&str)) -> Result<ExperimentResult> {
    let out = Plan {
        domain: Domain::Singlepath,
        settings: vec![SettingPlan {
            name: "off-policy",
            on_policy: false,
            methods: WEIGHTS.iter().map(|&w| (w, vec![Is])).collect(),
        }],
        class: BehaviorClass::Counts,
        smoothing: None,
        scale,
        truth_episodes: 0,
        progress,
    }
    .execute()?;
    let comparison = |baseline, candidate, claim| Comparison {
        setting: "off-policy",
        estimator: Is,
        baseline,
        candidate,
        claim,
    };
    Ok(ExperimentResult {
        experiment: Experiment::RisSinglepath,
        scale: scale.clone(),
        rows: out.rows,
        figures: vec![Figure {
            file: "fig5_5.svg".into(),
            title: "Fig. 5.5: Single Path, IS with OIS and RIS(n) weights, and REG".into(),
            setting: "off-policy",
            series: WEIGHTS.iter().map(|&w| (Is, w)).collect(),
        }],
        comparisons: vec![
            comparison(
                Weights::Ois,
                Weights::Ris(0),
                "Fig. 5.5: RIS(0) outperforms OIS for all sample sizes",
            ),
            comparison(
                Weights::Ois,
                Weights::Ris(3),
                "Fig. 5.5: higher n inaccurate at small m, increasingly accurate with more data",
            ),
            comparison(
                Weights::Ois,
                Weights::Ris(4),
                "Fig. 5.5: higher n inaccurate at small m, increasingly accurate with more data",
            ),
            comparison(
                Weights::Ris(0),
                Weights::Ris(4),
                "Fig. 5.5: higher n better than RIS(0) only with more data (RIS(4) reaches MSE ≈ 1e-31)",
            ),
            comparison(
                Weights::Ois,
                Weights::Reg,
                "Fig. 5.5: REG inaccurate at small m, its MSE falling faster than OIS's",
            ),
            comparison(
                Weights::Ris(4),
                Weights::Reg,
                "Fig. 5.5: REG more biased than RIS(4) at small m, eventually below it (both reach MSE ≈ 1e-31)",
            ),
        ],
        settings: out.settings,
        notes: out.notes,
        sections: Vec::new(),
        files: Vec::new(),
    })
}
