//! The diagnosis: fit every candidate of the effect library, name the one with the strongest
//! evidence, add it to the model, and repeat on what remains; then say which residuals no
//! candidate explains, and verify on held-out episodes.
//!
//! # Rules
//! A round fits every candidate against the current model (the previous rounds' effects in
//! place) and scores it by ΔBIC ([`Evidence`]) over the variables it can change, and by the
//! share of those variables' structured residual it explains,
//! (RSS_without − RSS_with) / (RSS_without − min(n·σ̂², RSS_with)), σ̂ the white-noise level
//! of [`noise_std`] (a fit that leaves less than n·σ̂² shows that the "noise" was a model
//! error that changes from one step to the next — a gyroscope's spikes at touchdowns — and
//! explains all of it). The effects already named on the candidate's variables (at its joint,
//! or on the walking body) are refitted with it
//! (forward stepwise selection with re-estimation, [`fit_with`]): an effect named early stands
//! in for those not yet named — a much softer servo for a delay — and only a joint refit lets
//! it give that part back. Ranges are always those of the original model. Going down the
//! scores by ΔBIC, a candidate whose variables no better one claimed this round is named when
//! ΔBIC > `min_delta_bic`, it explains at least `min_explained` and its variables' residual
//! RMS is above rounding and the fits' precision (see below): an effect outside the
//! library is not forced into a name that removes a sliver of it. Where a round names nothing,
//! pairs of the best candidates on each set of variables are fitted together and a pair may
//! be named at once (`name_pairs`): two missing effects may each explain too little alone.
//! (Effects on disjoint variables do not interact, so naming the best of each in one round is
//! the sequential greedy search, done faster.) Candidates within 2 of a named one's ΔBIC on
//! shared variables are reported as alternatives the data cannot tell apart. A candidate
//! named again refines the earlier finding. The search stops when a round names nothing,
//! alone or in a pair, or after `max_rounds`;
//! then each finding is refitted jointly with the others on its variables, its integer parameters
//! searched again (backfitting), and scored against the final model without it. A clean log
//! names nothing.
//!
//! Then each noise candidate ([`Replay::noise_library`], a sensor's noise, which moves no
//! prediction) is named where its variables' residuals are white and spread unlike the model
//! says ([`Evidence::noise`]).
//!
//! A variable whose remaining open-loop residual RMS exceeds twice its white-noise level is
//! reported [`Unexplained`], with where its residuals live (RMS below 10⁻⁹, or below 10⁻⁵ of
//! what it was before the diagnosis, is rounding and the fits' precision).

use rayon::prelude::*;
use serde::Serialize;

use super::criterion::Evidence;
use super::effect::Candidate;
use super::fit::{Fit, fit_with};
use super::localise::{VariableResiduals, localise};
use super::replay::{
    Mode, Replay, autocorrelation, kurtosis, noise_std, residuals, sum_of_squares,
};
use super::verify::{Errors, errors};
use crate::error::{Error, Result};

/// Residual RMS below this is rounding, not a model error.
const ROUNDING: f64 = 1e-9;

/// The share of a variable's residual RMS before the diagnosis under which what remains is
/// the fits' precision (their simplex stops at 10⁻⁷ of a range), not a model error.
const FIT_PRECISION: f64 = 1e-5;

/// The residual RMS of `variables` under which nothing is left to explain: rounding, or the
/// fits' precision on the largest of their RMS `before` the diagnosis.
fn precision(before: &[VariableResiduals], variables: &[usize]) -> f64 {
    variables
        .iter()
        .filter_map(|&v| before.get(v))
        .map(|b| FIT_PRECISION * b.open_loop_rms)
        .fold(ROUNDING, f64::max)
}

/// The diagnosis' settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DiagnoseOptions {
    /// ΔBIC an effect needs to be named (10: very strong evidence).
    pub min_delta_bic: f64,
    /// The share of the structured residual an effect must explain to be named.
    pub min_explained: f64,
    /// The most rounds (each names at most one effect per set of variables).
    pub max_rounds: usize,
    /// The share of episodes held out for verification (the last ones).
    pub holdout: f64,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            min_delta_bic: 10.0,
            min_explained: 0.5,
            max_rounds: 10,
            holdout: 0.25,
        }
    }
}

/// One candidate's fit in one round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    /// The candidate.
    pub candidate: Candidate,
    /// Its fit.
    pub fit: Fit,
    /// Its evidence against the round's model.
    pub evidence: Evidence,
    /// The share of the structured residual it explains.
    pub explained: f64,
    /// The effects already named on its variables, refitted with it: their labels and
    /// parameters.
    pub refitted: Vec<(String, Fit)>,
}

/// One round of the search: every candidate's score, best first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    /// Scores by ΔBIC, highest first.
    pub scores: Vec<Score>,
    /// The scores named in this round (at most one per set of variables).
    pub named: Vec<usize>,
}

/// A named effect.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// The effect and where it acts; its parameters' `current` values are those without it.
    pub candidate: Candidate,
    /// Its parameters, refitted with every other named effect in place.
    pub fit: Fit,
    /// The final model against the final model without this effect.
    pub evidence: Evidence,
    /// The share of the structured residual it explained when named.
    pub explained: f64,
    /// Candidates on shared variables the data could not tell from it when it was named (ΔBIC
    /// within 2).
    pub alternatives: Vec<String>,
    /// The effect it was named together with, where neither explained enough alone (the
    /// pairs of the module's rules).
    pub together: Option<String>,
}

/// A residual no candidate explains.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unexplained {
    /// Where its residuals live.
    pub residuals: VariableResiduals,
    /// Its white-noise level σ̂.
    pub noise: f64,
    /// The lag-1 autocorrelation of its open-loop residuals (near 1: a slow, systematic error).
    pub autocorrelation: f64,
}

/// What the diagnosis found.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis<M> {
    /// The model with every named effect added.
    #[serde(skip)]
    pub model: M,
    /// The settings it ran with.
    pub options: DiagnoseOptions,
    /// Episodes fitted on and held out.
    pub episodes: (usize, usize),
    /// Where the residuals lived before.
    pub before: Vec<VariableResiduals>,
    /// The named effects, in the order found.
    pub findings: Vec<Finding>,
    /// Every round's scores.
    pub rounds: Vec<Round>,
    /// What remains unexplained.
    pub unexplained: Vec<Unexplained>,
    /// Held-out errors of the original model.
    pub held_out_before: Errors,
    /// Held-out errors of the corrected model.
    pub held_out_after: Errors,
}

/// Diagnoses `model` against `episodes` (the last `options.holdout` of them held out).
///
/// # Errors
/// A usage error with fewer than two episodes, or a holdout share outside (0, 1).
pub fn diagnose<R: Replay>(
    sim: &R,
    model: &R::Model,
    episodes: &[R::Episode],
    options: &DiagnoseOptions,
) -> Result<Diagnosis<R::Model>> {
    if episodes.len() < 2 {
        return Err(Error::usage(format!(
            "the diagnosis needs at least 2 episodes (one to fit, one to verify), got {}",
            episodes.len()
        )));
    }
    if !(options.holdout > 0.0 && options.holdout < 1.0) {
        return Err(Error::usage(format!(
            "the held-out share must be in (0, 1), got {}",
            options.holdout
        )));
    }
    let held =
        ((episodes.len() as f64 * options.holdout).round() as usize).clamp(1, episodes.len() - 1);
    let (train, test) = episodes.split_at(episodes.len() - held);
    let before = localise(sim, model, train);
    let mut current = model.clone();
    let (mut findings, mut rounds): (Vec<Finding>, Vec<Round>) = (Vec::new(), Vec::new());
    for _ in 0..options.max_rounds {
        let mut round = score_round(sim, model, &current, &findings, train);
        let mut taken: Vec<usize> = Vec::new();
        for (i, s) in round.scores.iter().enumerate() {
            let free = !s.candidate.variables.iter().any(|v| taken.contains(v));
            if !free || !identified(&s.candidate, &s.fit) {
                continue;
            }
            taken.extend(&s.candidate.variables);
            let e = &s.evidence;
            let left = (e.rss_without / e.n.max(1) as f64).sqrt();
            if e.delta_bic > options.min_delta_bic
                && s.explained >= options.min_explained
                && left > precision(&before, &s.candidate.variables)
            {
                round.named.push(i);
            }
        }
        if round.named.is_empty() {
            let named = name_pairs(
                sim,
                model,
                &mut current,
                &mut findings,
                train,
                &round,
                options,
            );
            rounds.push(round);
            if named {
                continue;
            }
            break;
        }
        for &i in &round.named {
            let best = &round.scores[i];
            current = sim.apply(&current, &best.candidate, &best.fit.params);
            for (label, refit) in &best.refitted {
                if let Some(f) = findings.iter_mut().find(|f| &f.candidate.label() == label) {
                    current = sim.apply(&current, &f.candidate, &refit.params);
                    f.fit = refit.clone();
                }
            }
            let alternatives = round
                .scores
                .iter()
                .filter(|s| {
                    interacts(&s.candidate, &best.candidate)
                        && s.candidate.effect != best.candidate.effect
                        && best.evidence.delta_bic - s.evidence.delta_bic < 2.0
                })
                .map(|s| s.candidate.effect.clone())
                .collect();
            match findings
                .iter_mut()
                .find(|f| f.candidate.label() == best.candidate.label())
            {
                // A refit of an effect already named: keep its off values.
                Some(f) => f.fit = best.fit.clone(),
                None => findings.push(Finding {
                    candidate: best.candidate.clone(),
                    fit: best.fit.clone(),
                    evidence: best.evidence,
                    explained: best.explained,
                    alternatives,
                    together: None,
                }),
            }
        }
        rounds.push(round);
    }
    current = backfit(sim, model, current, &mut findings, train);
    prune(
        sim,
        &mut current,
        &mut findings,
        train,
        options.min_delta_bic,
    );
    current = name_noise(sim, current, &mut findings, train, options);
    let unexplained = unexplained(sim, &current, train, &before);
    Ok(Diagnosis {
        options: *options,
        episodes: (train.len(), test.len()),
        before,
        findings,
        rounds,
        unexplained,
        held_out_before: errors(sim, model, test),
        held_out_after: errors(sim, &current, test),
        model: current,
    })
}

/// The best candidates of a round per set of variables that are tried in pairs.
const PAIR_CANDIDATES: usize = 4;

/// Where a round named nothing, names two effects at once on a set of variables: the
/// residual a joint leaves may need two missing effects together (a backlash and an offset,
/// each explaining a third of it alone, or nothing of it against a delay and a servo that
/// stand in for both). Among the [`PAIR_CANDIDATES`] best-scoring candidates of each set of
/// variables (ΔBIC above `min_delta_bic`, identified), each pair is fitted jointly, the second
/// starting from its own fit, with the effects already named there refitted too. A pair is
/// named when together they explain at least `min_explained` of the structured residual,
/// each adds ΔBIC above `min_delta_bic` to the other alone, and both are identified in the
/// joint fit; the best such pair of each set by residual sum of squares, and no two pairs on
/// a shared variable. Returns whether a pair was named.
fn name_pairs<R: Replay>(
    sim: &R,
    original: &R::Model,
    current: &mut R::Model,
    findings: &mut Vec<Finding>,
    episodes: &[R::Episode],
    round: &Round,
    options: &DiagnoseOptions,
) -> bool {
    let mut groups: Vec<(Vec<usize>, Vec<&Score>)> = Vec::new();
    for s in &round.scores {
        if s.evidence.delta_bic <= options.min_delta_bic || !identified(&s.candidate, &s.fit) {
            continue;
        }
        let vars = &s.candidate.variables;
        match groups.iter_mut().find(|(v, _)| v == vars) {
            Some((_, g)) if g.len() < PAIR_CANDIDATES => g.push(s),
            Some(_) => {}
            None => groups.push((vars.clone(), vec![s])),
        }
    }
    let base = residuals(sim, current, episodes, Mode::OpenLoop);
    let model = &*current;
    let pairs: Vec<Pair> = groups
        .par_iter()
        .filter(|(_, g)| g.len() >= 2)
        .flat_map(|(vars, g)| {
            let (rss_without, n) = sum_of_squares(&base, vars);
            let structured = rss_without - noise_floor(n, noise_std(&base, vars));
            (0..g.len())
                .flat_map(|i| (i + 1..g.len()).map(move |j| (i, j)))
                .filter_map(|(i, j)| {
                    let fit = fit_pair(sim, original, model, findings, episodes, g[i], g[j])?;
                    let explained = (rss_without - fit.rss) / structured.max(f64::MIN_POSITIVE);
                    let adds = |alone: f64, k: usize| {
                        Evidence::new(n, k, alone, fit.rss).delta_bic > options.min_delta_bic
                    };
                    let (ka, kb) = (fit.parts[0].1.params.len(), fit.parts[1].1.params.len());
                    let evidence = Evidence::new(n, ka + kb, rss_without, fit.rss);
                    (explained.min(1.0) >= options.min_explained
                        && adds(g[i].fit.rss, kb)
                        && adds(g[j].fit.rss, ka))
                    .then(|| Pair {
                        variables: vars.clone(),
                        fit,
                        explained: explained.min(1.0),
                        evidence,
                    })
                })
                .collect::<Vec<_>>()
        })
        .collect();
    // As a round names singles: at most one pair on any variable, the best sets first.
    let mut taken: Vec<usize> = Vec::new();
    for (vars, _) in &groups {
        let Some(pair) = pairs
            .iter()
            .filter(|p| &p.variables == vars)
            .min_by(|a, b| a.fit.rss.total_cmp(&b.fit.rss))
        else {
            continue;
        };
        if vars.iter().any(|v| taken.contains(v)) {
            continue;
        }
        taken.extend(vars);
        let best = &pair.fit;
        for (candidate, fit) in &best.refitted {
            *current = sim.apply(current, candidate, &fit.params);
            if let Some(f) = findings
                .iter_mut()
                .find(|f| f.candidate.label() == candidate.label())
            {
                f.fit = fit.clone();
            }
        }
        let labels = [best.parts[0].0.label(), best.parts[1].0.label()];
        for (k, (candidate, fit)) in best.parts.iter().enumerate() {
            *current = sim.apply(current, candidate, &fit.params);
            findings.push(Finding {
                candidate: candidate.clone(),
                fit: fit.clone(),
                evidence: pair.evidence,
                explained: pair.explained,
                alternatives: Vec::new(),
                together: Some(labels[1 - k].clone()),
            });
        }
    }
    !taken.is_empty()
}

/// Two candidates fitted together ([`fit_pair`]).
struct PairFit {
    /// The two candidates (their `current` values those without them) and their fits.
    parts: [(Candidate, Fit); 2],
    /// The effects already named on their variables, refitted with them.
    refitted: Vec<(Candidate, Fit)>,
    /// The joint residual sum of squares.
    rss: f64,
}

/// A pair that [`name_pairs`] may name.
struct Pair {
    /// The variables both act on.
    variables: Vec<usize>,
    /// The joint fit.
    fit: PairFit,
    /// The share of the structured residual they explain together.
    explained: f64,
    /// The pair against the model without both.
    evidence: Evidence,
}

/// Fits `a` and `b` jointly under `model` (`b` starting from its own fit, the findings on
/// their variables refitted too); `None` unless both are identified in the joint fit.
fn fit_pair<R: Replay>(
    sim: &R,
    original: &R::Model,
    model: &R::Model,
    findings: &[Finding],
    episodes: &[R::Episode],
    a: &Score,
    b: &Score,
) -> Option<PairFit> {
    let with_b = sim.apply(model, &b.candidate, &b.fit.params);
    let library = library_at(sim, original, &with_b);
    let at = |label: &str| library.iter().find(|c| c.label() == label).cloned();
    let mut others: Vec<Candidate> = findings
        .iter()
        .filter(|f| interacts(&f.candidate, &a.candidate))
        .filter_map(|f| at(&f.candidate.label()))
        .collect();
    others.push(at(&b.candidate.label())?);
    let (fit_a, mut parts) = fit_with(sim, &with_b, &at(&a.candidate.label())?, &others, episodes);
    let fit_b = parts.pop()?;
    if !(identified(&a.candidate, &fit_a) && identified(&b.candidate, &fit_b)) {
        return None;
    }
    let rss = fit_a.rss;
    Some(PairFit {
        parts: [(a.candidate.clone(), fit_a), (b.candidate.clone(), fit_b)],
        refitted: others.into_iter().zip(parts).collect(),
        rss,
    })
}

/// Sweeps of [`backfit`].
const BACKFIT_SWEEPS: usize = 2;

/// Refits each named effect jointly with the others on its variables (effects named early were
/// fitted while later ones were missing, and a joint refit in a later round holds their
/// integer parameters), then scores each against the final model without it.
fn backfit<R: Replay>(
    sim: &R,
    original: &R::Model,
    mut model: R::Model,
    findings: &mut [Finding],
    episodes: &[R::Episode],
) -> R::Model {
    for _ in 0..BACKFIT_SWEEPS {
        for i in 0..findings.len() {
            let library = library_at(sim, original, &model);
            let at = |label: &str| library.iter().find(|c| c.label() == label).cloned();
            let Some(c) = at(&findings[i].candidate.label()) else {
                continue;
            };
            let others: Vec<Candidate> = findings
                .iter()
                .filter(|o| interacts(&o.candidate, &c) && o.candidate.label() != c.label())
                .filter_map(|o| at(&o.candidate.label()))
                .collect();
            if others.is_empty() {
                continue;
            }
            let (refit, parts) = fit_with(sim, &model, &c, &others, episodes);
            if refit.rss < findings[i].fit.rss {
                model = sim.apply(&model, &c, &refit.params);
                findings[i].fit = refit;
                for (o, part) in others.iter().zip(parts) {
                    model = sim.apply(&model, o, &part.params);
                    if let Some(f) = findings
                        .iter_mut()
                        .find(|f| f.candidate.label() == o.label())
                    {
                        f.fit = part;
                    }
                }
            }
        }
    }
    score_each(sim, &model, findings, episodes);
    model
}

/// Scores each of `findings` against `model` without it: its evidence in the final model.
fn score_each<R: Replay>(
    sim: &R,
    model: &R::Model,
    findings: &mut [Finding],
    episodes: &[R::Episode],
) {
    let with = residuals(sim, model, episodes, Mode::OpenLoop);
    for f in findings.iter_mut() {
        let without = sim.apply(model, &f.candidate, &f.candidate.current());
        let r = residuals(sim, &without, episodes, Mode::OpenLoop);
        let (rss_without, n) = sum_of_squares(&r, &f.candidate.variables);
        let (rss_with, _) = sum_of_squares(&with, &f.candidate.variables);
        f.evidence = Evidence::new(n, f.candidate.params.len(), rss_without, rss_with);
    }
}

/// Backward elimination after the refit: while the weakest finding's ΔBIC in the final model
/// is at most `min_delta_bic` (the others, refitted with it, took over what it explained when
/// it was named), it is removed — its parameters set back to the model's — and the rest are
/// scored again.
fn prune<R: Replay>(
    sim: &R,
    model: &mut R::Model,
    findings: &mut Vec<Finding>,
    episodes: &[R::Episode],
    min_delta_bic: f64,
) {
    while let Some((weakest, f)) = findings
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.evidence.delta_bic.total_cmp(&b.1.evidence.delta_bic))
    {
        if f.evidence.delta_bic > min_delta_bic {
            break;
        }
        let dropped = findings.remove(weakest);
        *model = sim.apply(model, &dropped.candidate, &dropped.candidate.current());
        score_each(sim, model, findings, episodes);
    }
}

/// Whether `fit` moved at least one of `candidate`'s parameters two standard errors or more
/// from its value in the model (a Wald test at about 95%; an integer parameter's half-unit
/// error makes any step of one count): an effect whose every parameter the data leave within
/// reach of "off" is not identified, whatever its ΔBIC, and another candidate is named instead.
fn identified(candidate: &Candidate, fit: &Fit) -> bool {
    candidate
        .params
        .iter()
        .zip(fit.params.iter().zip(&fit.std_errors))
        .any(|(p, (&value, se))| se.is_some_and(|se| (value - p.current).abs() >= 2.0 * se))
}

/// The lag-1 autocorrelation under which residuals count as white noise.
const WHITE: f64 = 0.2;

/// The most |kurtosis − 3| of residuals that count as Gaussian noise: the spikes a model
/// error leaves where it goes wrong for a cycle are white too, but heavy-tailed.
const MAX_EXCESS_KURTOSIS: f64 = 1.0;

/// Names each noise candidate of `sim` whose variables' open-loop residuals under `model` (every
/// other finding in place) are white, Gaussian (kurtosis within [`MAX_EXCESS_KURTOSIS`] of 3)
/// and spread unlike the model's noise level: σ̂ is their white-noise level ([`noise_std`],
/// which a slow model error barely moves), with standard error σ̂·√(3/(4n)) (see
/// [`noise_floor`]); the evidence is [`Evidence::noise`], and it is named when ΔBIC >
/// `min_delta_bic`, the lag-1 autocorrelation is under [`WHITE`] and the white part is at
/// least `min_explained` of the residuals' mean square.
fn name_noise<R: Replay>(
    sim: &R,
    mut model: R::Model,
    findings: &mut Vec<Finding>,
    episodes: &[R::Episode],
    options: &DiagnoseOptions,
) -> R::Model {
    let open = residuals(sim, &model, episodes, Mode::OpenLoop);
    for candidate in sim.noise_library(&model) {
        let (rss, n) = sum_of_squares(&open, &candidate.variables);
        let sigma = noise_std(&open, &candidate.variables);
        let evidence = Evidence::noise(n, 1, rss, candidate.params[0].current, sigma);
        let explained = if rss > 0.0 {
            (n as f64 * sigma * sigma / rss).min(1.0)
        } else {
            0.0
        };
        let white = autocorrelation(&open, &candidate.variables).abs() < WHITE;
        let gaussian = (kurtosis(&open, &candidate.variables) - 3.0).abs() < MAX_EXCESS_KURTOSIS;
        if evidence.delta_bic > options.min_delta_bic
            && white
            && gaussian
            && explained >= options.min_explained
        {
            model = sim.apply(&model, &candidate, &[sigma]);
            findings.push(Finding {
                fit: Fit {
                    params: vec![sigma],
                    std_errors: vec![Some(sigma * (3.0 / (4.0 * n as f64)).sqrt())],
                    rss,
                    n,
                    evaluations: 0,
                },
                candidate,
                evidence,
                explained,
                alternatives: Vec::new(),
                together: None,
            });
        }
    }
    model
}

/// Whether two candidates change shared variables (and so are refitted together): the
/// effects at one joint, or the body's effects on a walk.
fn interacts(a: &Candidate, b: &Candidate) -> bool {
    a.variables.iter().any(|v| b.variables.contains(v))
}

/// The library with `original`'s ranges and `current`'s values: a refit searches the ranges
/// the original model set, not ranges re-centred on an earlier fit.
fn library_at<R: Replay>(sim: &R, original: &R::Model, current: &R::Model) -> Vec<Candidate> {
    let now = sim.library(current);
    sim.library(original)
        .into_iter()
        .map(|mut c| {
            if let Some(n) = now.iter().find(|n| n.label() == c.label()) {
                for (p, q) in c.params.iter_mut().zip(&n.params) {
                    p.current = q.current;
                }
            }
            c
        })
        .collect()
}

/// The residual sum of squares of `n` residuals that white noise of level `noise` ([`noise_std`])
/// can account for: n·σ̂², raised by two of the estimate's standard errors. For white residuals
/// the differences' estimate has Var(σ̂²) ≈ 3σ⁴/n (d_t = e_t − e_{t−1} has Var(d_t²) = 8σ⁴ and
/// Cov(d_t², d_{t+1}²) = 2σ⁴), so a fit that leaves only noise is not judged to have left
/// structure because σ̂ came out a few per cent low.
fn noise_floor(n: usize, noise: f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let n = n as f64;
    n * noise * noise * (1.0 + 2.0 * (3.0 / n).sqrt())
}

/// Every candidate fitted against `model` with the `findings` on its variables refitted with it,
/// best ΔBIC first.
fn score_round<R: Replay>(
    sim: &R,
    original: &R::Model,
    model: &R::Model,
    findings: &[Finding],
    episodes: &[R::Episode],
) -> Round {
    let base = residuals(sim, model, episodes, Mode::OpenLoop);
    let library = library_at(sim, original, model);
    let mut scores: Vec<Score> = library
        .par_iter()
        .map(|candidate| {
            let others: Vec<Candidate> = library
                .iter()
                .filter(|o| {
                    o.label() != candidate.label()
                        && interacts(o, candidate)
                        && findings.iter().any(|f| f.candidate.label() == o.label())
                })
                .cloned()
                .collect();
            let (rss_without, n) = sum_of_squares(&base, &candidate.variables);
            let noise = noise_std(&base, &candidate.variables);
            let (fit, parts) = fit_with(sim, model, candidate, &others, episodes);
            let rss_with = fit.rss.min(rss_without);
            let evidence = Evidence::new(n, candidate.params.len(), rss_without, rss_with);
            let structured = rss_without - noise_floor(n, noise).min(rss_with);
            let explained = if structured > 0.0 {
                ((rss_without - rss_with) / structured).clamp(0.0, 1.0)
            } else {
                0.0
            };
            Score {
                candidate: candidate.clone(),
                fit,
                evidence,
                explained,
                refitted: others.iter().map(|o| o.label()).zip(parts).collect(),
            }
        })
        .collect();
    scores.sort_by(|a, b| b.evidence.delta_bic.total_cmp(&a.evidence.delta_bic));
    Round {
        scores,
        named: Vec::new(),
    }
}

/// The variables whose open-loop residuals under `model` remain structured.
fn unexplained<R: Replay>(
    sim: &R,
    model: &R::Model,
    episodes: &[R::Episode],
    before: &[VariableResiduals],
) -> Vec<Unexplained> {
    let open = residuals(sim, model, episodes, Mode::OpenLoop);
    localise(sim, model, episodes)
        .into_iter()
        .enumerate()
        .filter_map(|(v, residuals)| {
            let noise = noise_std(&open, &[v]);
            let structured = residuals.open_loop_rms > 2.0 * noise
                && residuals.open_loop_rms > precision(before, &[v]);
            structured.then(|| Unexplained {
                residuals,
                noise,
                autocorrelation: autocorrelation(&open, &[v]),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::effect::{Param, Scale};
    use super::super::replay::Trace;
    use super::*;
    use crate::domains::noise::standard_normal;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn an_effect_is_identified_when_a_parameter_moved_two_standard_errors() {
        let param = |name: &str, current| Param::new(name, "", 0.0, 10.0, Scale::Linear, current);
        let candidate = Candidate {
            effect: "PD-gain change".into(),
            site: "joint".into(),
            params: vec![param("kp", 5.0), param("kd", 1.0)],
            variables: vec![0],
        };
        let fit = |params: Vec<f64>, std_errors: Vec<Option<f64>>| Fit {
            params,
            std_errors,
            rss: 0.0,
            n: 10,
            evaluations: 0,
        };
        // k_p 3 ± 1 is two errors from 5: identified, whatever k_d does.
        let moved = fit(vec![3.0, 1.1], vec![Some(1.0), Some(1.0)]);
        assert!(identified(&candidate, &moved));
        // k_p 4 ± 0.6 is within two errors of 5, and the residuals do not depend on k_d: not
        // identified.
        let vague = fit(vec![4.0, 9.0], vec![Some(0.6), None]);
        assert!(!identified(&candidate, &vague));
        // A step of one in an integer parameter (error half a unit) counts.
        let delay = Candidate {
            params: vec![param("delay_steps", 0.0)],
            ..candidate.clone()
        };
        assert!(identified(&delay, &fit(vec![1.0], vec![Some(0.5)])));
    }

    #[test]
    fn the_noise_levels_spread_is_the_floors_allowance() {
        // White unit-variance residuals: σ̂² from their differences scatters about 1 with
        // variance 3/n, so the floor's two standard errors cover it about 97.5% of the time.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (n, trials) = (1000, 400);
        let estimates: Vec<f64> = (0..trials)
            .map(|_| {
                let trace = Trace {
                    variables: 1,
                    values: (0..n).map(|_| standard_normal(&mut rng)).collect(),
                };
                noise_std(&[trace], &[0]).powi(2)
            })
            .collect();
        let mean = estimates.iter().sum::<f64>() / trials as f64;
        let var = estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (trials - 1) as f64;
        assert!((mean - 1.0).abs() < 0.01, "mean {mean}");
        assert!(
            (var * n as f64 / 3.0 - 1.0).abs() < 0.2,
            "n·Var = {}",
            var * n as f64
        );
        let covered = estimates
            .iter()
            .filter(|&&e| noise_floor(n, e.sqrt()) >= n as f64)
            .count();
        assert!(
            covered as f64 >= 0.95 * trials as f64,
            "{covered} of {trials}"
        );
        assert_eq!(noise_floor(0, 1.0), 0.0);
    }
}
