//! `ripe learn bpg` as a library call: BPG in one of the domains, writing everything it
//! sampled as a ripe log (`log.parquet`), one row per iteration with the running estimate and
//! θ (`iterations.csv`), and the final behavior policy and π_e as policy files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{BpgOptions, bpg};
use crate::domains::catalog::{Domain, DomainOptions, DomainTask, PolicyPair, truth, with_domain};
use crate::domains::env::{Environment, TabularMdp};
use crate::domains::generate::Truth;
use crate::error::{Error, Result};
use crate::io::metadata;
use crate::io::write::LogWriter;
use crate::io::write::write_text_atomic;
use crate::policies::Policy;
use crate::progress::Progress;

/// What to run and where to write it.
pub struct BpgRun {
    /// The domain.
    pub domain: Domain,
    /// Its options.
    pub domain_options: DomainOptions,
    /// π_e; `None`: the domain's default.
    pub eval: Option<Box<dyn Policy>>,
    /// BPG's settings.
    pub options: BpgOptions,
    /// Monte Carlo rollouts for v(π_e) where it is not exact.
    pub truth_episodes: u64,
    /// The folder of the outputs (created if needed).
    pub out: PathBuf,
}

/// What a run wrote and found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BpgSummary {
    /// The log of every sampled episode.
    pub log: PathBuf,
    /// One row per iteration.
    pub iterations: PathBuf,
    /// The final behavior policy.
    pub behavior_policy: PathBuf,
    /// π_e.
    pub eval_policy: PathBuf,
    /// Episodes sampled.
    pub episodes: u64,
    /// The final running estimate of v(π_e).
    pub estimate: f64,
    /// v(π_e).
    pub truth: Truth,
}

/// Runs BPG as `run` says.
///
/// # Errors
/// A usage error for invalid options or a π_e that does not fit the domain; an I/O error when
/// an output cannot be written.
pub fn run_bpg(run: BpgRun) -> Result<BpgSummary> {
    std::fs::create_dir_all(&run.out).map_err(|e| Error::io(&run.out, e))?;
    let domain = run.domain;
    let options = run.domain_options;
    with_domain(domain, &options, run)
}

impl DomainTask for BpgRun {
    type Output = BpgSummary;

    fn run<E: Environment>(
        self,
        env: &E,
        mdp: Option<&dyn TabularMdp>,
        defaults: &dyn Fn() -> Result<PolicyPair>,
    ) -> Result<BpgSummary> {
        self.options.validate()?;
        let info = env.info();
        let eval = match self.eval {
            Some(p) => p,
            None => defaults()?.eval,
        };
        eval.check_spaces(&info.observation, &info.action)
            .map_err(|m| Error::usage(format!("π_e does not fit {}: {m}", info.name)))?;
        let truth = truth(env, mdp, eval.as_ref(), self.truth_episodes, 0x5EED)?;
        let mut behavior = super::initial_behavior(eval.as_ref())?;
        let dir = &self.out;
        let path = |name: &str| dir.join(name);
        let o = &self.options;
        let extra = vec![
            (
                metadata::TRUE_VALUE.to_string(),
                format!("{:?}", truth.value),
            ),
            ("ripe.bpg.objective".into(), o.objective.name().into()),
            ("ripe.bpg.batch".into(), o.batch.to_string()),
            ("ripe.bpg.step_size".into(), format!("{:?}", o.step_size)),
            ("ripe.seed".into(), o.seed.to_string()),
            ("ripe.eval_policy".into(), "eval_policy.json".into()),
        ];
        let mut log = LogWriter::new(&path("log.parquet"), &info, info.horizon, &extra);
        let mut csv = header(behavior.num_params());
        let mut last = (0, f64::NAN);
        let bar = Progress::new("bpg", o.iterations);
        bpg(env, behavior.as_mut(), eval.as_ref(), o, |it, batch| {
            log.write(&batch.steps)?;
            let _ = write!(
                csv,
                "{},{},{:?},{:?},{:?},{}",
                it.iteration,
                it.episodes,
                it.estimate,
                it.batch_mean,
                it.batch_variance,
                it.adapted
            );
            for p in &it.params {
                let _ = write!(csv, ",{p:?}");
            }
            csv.push('\n');
            last = (it.episodes, it.estimate);
            bar.tick();
            Ok(())
        })?;
        bar.finish();
        log.finish()?;
        let summary = BpgSummary {
            log: path("log.parquet"),
            iterations: path("iterations.csv"),
            behavior_policy: path("behavior_policy.json"),
            eval_policy: path("eval_policy.json"),
            episodes: last.0,
            estimate: last.1,
            truth,
        };
        write_text_atomic(&summary.iterations, &csv)?;
        save(&behavior.to_spec(), &summary.behavior_policy)?;
        save(&eval.to_spec(), &summary.eval_policy)?;
        Ok(summary)
    }
}

fn save(spec: &crate::policy::PolicySpec, path: &Path) -> Result<()> {
    write_text_atomic(path, &(spec.to_json()? + "\n"))
}

/// The header of `iterations.csv` for `d` parameters.
fn header(d: usize) -> String {
    let mut s = String::from("iteration,episodes,estimate,batch_mean,batch_variance,adapted");
    for j in 0..d {
        let _ = write!(s, ",theta_{j}");
    }
    s.push('\n');
    s
}
