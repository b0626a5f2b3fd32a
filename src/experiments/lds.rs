//! `ripe experiment ris-lds`: Fig. 5.6 (Section 5.5.2.2). The 2-D linear dynamical system
//! (Appendix F.3.3; real states and actions, L = 20) with its default linear-Gaussian π_b
//! and π_e; IS, WIS and PDIS with OIS weights and RIS(0) weights, π_D a Gaussian with mean
//! linear in degree-2 polynomial features fitted by least squares (Fig. 5.6a), and IS with
//! that π_D fitted on a second independent dataset or on both (Fig. 5.6b). The truth is Monte
//! Carlo.

use crate::domains::catalog::Domain;
use crate::error::Result;
use crate::estimators::EstimatorKind::{self, Is, Pdis, Wis};
use crate::ris::BehaviorClass;

use super::plan::{Plan, SettingPlan};
use super::trials::{Scale, Weights};
use super::{Comparison, Experiment, ExperimentResult, Figure};

/// The IS variants of Fig. 5.6a.
const VARIANTS: [EstimatorKind; 3] = [Is, Wis, Pdis];

/// Runs the experiment at `scale` with the truth from `truth_episodes` rollouts of π_e.
///
/// # Errors
/// Any error of generation, fitting or estimation.
pub fn run(
    scale: &Scale,
    truth_episodes: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let out = Plan {
        domain: Domain::Lds,
        settings: vec![SettingPlan {
            name: "off-policy",
            on_policy: false,
            methods: vec![
                (Weights::Ois, VARIANTS.to_vec()),
                (Weights::Ris(0), VARIANTS.to_vec()),
                (Weights::Independent, vec![Is]),
                (Weights::ExtraData, vec![Is]),
            ],
        }],
        class: BehaviorClass::Linear { degree: 2 },
        smoothing: None,
        scale,
        truth_episodes,
        progress,
    }
    .execute()?;
    let comparison = |estimator, baseline, candidate, claim| Comparison {
        setting: "off-policy",
        estimator,
        baseline,
        candidate,
        claim,
    };
    Ok(ExperimentResult {
        experiment: Experiment::RisLds,
        scale: scale.clone(),
        rows: out.rows,
        figures: vec![
            Figure {
                file: "fig5_6a.svg".into(),
                title: "Fig. 5.6a: LDS, OIS vs RIS(0)".into(),
                setting: "off-policy",
                series: VARIANTS
                    .iter()
                    .flat_map(|&k| [(k, Weights::Ois), (k, Weights::Ris(0))])
                    .collect(),
            },
            Figure {
                file: "fig5_6b.svg".into(),
                title: "Fig. 5.6b: LDS, estimates of π_b".into(),
                setting: "off-policy",
                series: [
                    Weights::Ois,
                    Weights::Ris(0),
                    Weights::Independent,
                    Weights::ExtraData,
                ]
                .iter()
                .map(|&w| (Is, w))
                .collect(),
            },
        ],
        comparisons: vec![
            comparison(
                Is,
                Weights::Ois,
                Weights::Ris(0),
                "Fig. 5.6a: RIS lowers the MSE of IS",
            ),
            comparison(
                Wis,
                Weights::Ois,
                Weights::Ris(0),
                "Fig. 5.6a: WIS similar with either weights",
            ),
            comparison(
                Pdis,
                Weights::Ois,
                Weights::Ris(0),
                "Fig. 5.6a: RIS lowers the MSE of PDIS",
            ),
            comparison(
                Is,
                Weights::Ois,
                Weights::Independent,
                "Fig. 5.6b: estimating π_b from other data does not give RIS's improvement",
            ),
            comparison(
                Is,
                Weights::Ois,
                Weights::ExtraData,
                "Fig. 5.6b: estimating π_b from other data does not give RIS's improvement",
            ),
        ],
        settings: out.settings,
        notes: out.notes,
        sections: Vec::new(),
        files: Vec::new(),
    })
}
