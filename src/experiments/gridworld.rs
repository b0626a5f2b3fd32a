//! `ripe experiment ris-gridworld`: Fig. 5.4 (Section 5.5.2.1). The deterministic 4×4 grid
//! world (Appendix F.1.1) with its default softmax π_b and π_e; IS, WIS, PDIS, DR and WDR each
//! with OIS and RIS(0) weights (Fig. 5.4a), and IS with π_D fitted on a second independent
//! dataset of the same size or on both, Laplace-smoothed with α = 1 (Fig. 5.4b); then both
//! again on-policy, π_e := π_b (Figs. 5.4c/d).

use crate::domains::catalog::Domain;
use crate::error::Result;
use crate::estimators::EstimatorKind::{self, Dr, Is, Pdis, Wdr, Wis};
use crate::ris::BehaviorClass;

use super::plan::{Plan, SettingPlan};
use super::trials::{Scale, Weights};
use super::{Comparison, Experiment, ExperimentResult, Figure};

/// The IS variants of Fig. 5.4a.
const VARIANTS: [EstimatorKind; 5] = [Is, Wis, Pdis, Dr, Wdr];

/// Runs the experiment at `scale`.
///
/// # Errors
/// Any error of generation, fitting or estimation.
pub fn run(scale: &Scale, progress: &mut dyn FnMut(&str)) -> Result<ExperimentResult> {
    let methods = vec![
        (Weights::Ois, VARIANTS.to_vec()),
        (Weights::Ris(0), VARIANTS.to_vec()),
        (Weights::Independent, vec![Is]),
        (Weights::ExtraData, vec![Is]),
    ];
    let settings = ["off-policy", "on-policy"]
        .into_iter()
        .map(|name| SettingPlan {
            name,
            on_policy: name == "on-policy",
            methods: methods.clone(),
        })
        .collect();
    let out = Plan {
        domain: Domain::Gridworld,
        settings,
        class: BehaviorClass::Counts,
        smoothing: Some(1.0),
        scale,
        truth_episodes: 0,
        progress,
    }
    .execute()?;
    let pairs = |w| {
        VARIANTS
            .iter()
            .flat_map(move |&k| [(k, Weights::Ois), (k, w)])
    };
    let alternatives = vec![
        (Is, Weights::Ois),
        (Is, Weights::Ris(0)),
        (Is, Weights::Independent),
        (Is, Weights::ExtraData),
    ];
    let mut figures = Vec::new();
    let mut comparisons = Vec::new();
    for (setting, a, b, what) in [
        ("off-policy", "a", "b", "Grid World off-policy"),
        ("on-policy", "c", "d", "Grid World on-policy (π_e := π_b)"),
    ] {
        figures.push(Figure {
            file: format!("fig5_4{a}.svg"),
            title: format!("Fig. 5.4{a}: {what}, OIS vs RIS(0)"),
            setting,
            series: pairs(Weights::Ris(0)).collect(),
        });
        figures.push(Figure {
            file: format!("fig5_4{b}.svg"),
            title: format!("Fig. 5.4{b}: {what}, estimates of π_b"),
            setting,
            series: alternatives.clone(),
        });
        let off = setting == "off-policy";
        for &estimator in &VARIANTS {
            comparisons.push(Comparison {
                setting,
                estimator,
                baseline: Weights::Ois,
                candidate: Weights::Ris(0),
                claim: if off {
                    "Fig. 5.4a: RIS weights lower the MSE of every IS variant"
                } else {
                    "Fig. 5.4c: similar trends on-policy: RIS lowers MSE even where OIS weights are unnecessary"
                },
            });
        }
        comparisons.push(Comparison {
            setting,
            estimator: Is,
            baseline: Weights::Ois,
            candidate: Weights::Independent,
            claim: if off {
                "Fig. 5.4b: high MSE at small m, approaching OIS as m grows"
            } else {
                "Fig. 5.4d: similar to Fig. 5.4b"
            },
        });
        comparisons.push(Comparison {
            setting,
            estimator: Is,
            baseline: Weights::Ois,
            candidate: Weights::ExtraData,
            claim: if off {
                "Fig. 5.4b: high MSE initially, decreasing faster than OIS's"
            } else {
                "Fig. 5.4d: similar to Fig. 5.4b"
            },
        });
        comparisons.push(Comparison {
            setting,
            estimator: Is,
            baseline: Weights::Ris(0),
            candidate: Weights::ExtraData,
            claim: "Fig. 5.4b: only π_D from D alone lowers MSE over OIS at every m",
        });
    }
    Ok(ExperimentResult {
        experiment: Experiment::RisGridworld,
        scale: scale.clone(),
        rows: out.rows,
        figures,
        comparisons,
        settings: out.settings,
        notes: out.notes,
        sections: Vec::new(),
        files: Vec::new(),
    })
}
