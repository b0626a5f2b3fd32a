//! The GSL loop of Algorithm 5 (`ripe::grounding::gsl`) on the Arm Control, Linear Walk and
//! Walk Engine tasks, and `ripe gat`'s handling of bad input.

use crate::common;

use ripe::domains::truth::monte_carlo_value;
use ripe::grounding::family;
use ripe::grounding::gsl::{GslOptions, GslResult, Method, RealData, SimData, Source};
use ripe::grounding::history::{Direction, History, samples};
use ripe::grounding::task::Task;
use ripe::grounding::{ForwardFit, Grounded, Grounding, GroundingOptions, ModelSpec, record_log};
use ripe::learn::sampled::SampledBatch;
use ripe::policies::Policy;
use ripe::policy::{PolicySpec, load_policy};
use ripe::sim::nao_arm::NaoArm;
use ripe::sim::nao_walk_engine::{NaoWalkEngine, REAL_TIME_LIMIT, SIM_TIME_LIMIT};
use ripe::sim::nao_walk_linear::{FallPenalty, NaoWalkLinear};
use ripe::sim::walk_params::WalkParams;
use ripe::sim::world::World;

fn world(name: &str) -> World {
    World::bundled(name).unwrap()
}

/// A small run: 2 iterations of 6 generations of 8 candidates, 20 + 20 grounding trajectories,
/// 3 real evaluations per generation.
fn small(method: Method, seed: u64) -> GslOptions {
    GslOptions {
        method,
        iterations: 2,
        real_episodes: 20,
        sim_episodes: 20,
        eval_episodes: 3,
        generations: 6,
        population: Some(8),
        seed,
        ..GslOptions::default()
    }
}

fn run(real: &str, sim: &str, options: &GslOptions) -> GslResult {
    Task::NaoArm
        .run((&world(real), &world(sim)), options, &mut |_, _| Ok(()))
        .unwrap()
        .0
}

/// v̂ in real on 20 trajectories of streams no run uses.
fn real_value(theta: &[f64]) -> f64 {
    let policy = family::nao_arm().policy(theta);
    monte_carlo_value(&NaoArm::new(&world("real")), &policy, 20, 0xFEED).0
}

/// The first arm joint's mean angle over cycles 150–200 of a constant command `b` in `env`.
fn settled<E: ripe::grounding::JointEnvironment>(env: &E, b: f64) -> f64 {
    let angles = ripe::experiments::step_response::response(env, b, (200, 5), |_| {});
    angles[150..].iter().sum::<f64>() / 50.0
}

#[test]
fn an_open_loop_f_settles_the_grounded_shoulder_nearer_real() {
    // From π₀'s data (a constant 1.0 rad target, 50 + 50 trajectories, k = 6, α = 1), the
    // grounded shoulder's settled angle under constant commands the data never saw, against
    // `real`'s: least squares on one-step changes leaves it 0.05–0.13 rad off; f fitted open
    // loop less than half of that.
    let (real, sim) = (NaoArm::new(&world("real")), NaoArm::new(&world("sim")));
    let policy = family::nao_arm().policy(family::nao_arm().initial());
    let real_log = record_log(&real, &policy, 200, 11, (0, 50)).unwrap();
    let sim_log = record_log(&sim, &policy, 200, 12, (0, 50)).unwrap();
    let grounded = |forward_fit| {
        let options = GroundingOptions {
            history: 6,
            forward_fit,
            ..GroundingOptions::default()
        };
        let grounding = Grounding::fit(&real_log, &sim_log, &options).unwrap();
        Grounded::new(sim.clone(), grounding, 1.0).unwrap()
    };
    let (one_step, open_loop) = (
        grounded(ForwardFit::OneStep),
        grounded(ForwardFit::OpenLoop),
    );
    for b in [0.75, 0.81, 0.9] {
        let want = settled(&real, b);
        let (a, c) = (settled(&one_step, b), settled(&open_loop, b));
        println!("b = {b}: real {want:.4}, grounded one-step {a:.4}, open-loop {c:.4}");
        assert!(
            (c - want).abs() < 0.5 * (a - want).abs(),
            "b = {b}: real {want}, one-step {a}, open-loop {c}"
        );
    }
}

/// The mean over 10 episodes of the RMS difference of the first arm joint's angle from
/// `real`'s, over the steps both episodes last, and the mean episode length in `env`.
fn arm_gap<E: ripe::grounding::JointEnvironment>(
    env: &E,
    real: &NaoArm,
    policy: &dyn ripe::policies::Policy,
) -> (f64, f64) {
    let (mut gap, mut length) = (0.0, 0.0);
    for e in 0..10 {
        let (x, _) = ripe::grounding::record(env, policy, 200, 77, e);
        let (r, _) = ripe::grounding::record(real, policy, 200, 77, e);
        let pairs: Vec<(f64, f64)> = x.iter().zip(&r).step_by(2).map(|(a, b)| (*a, *b)).collect();
        let mean = pairs.iter().map(|(a, b)| (a - b).powi(2)).sum::<f64>() / pairs.len() as f64;
        gap += mean.sqrt() / 10.0;
        length += (x.len() / 2 - 1) as f64 / 10.0;
    }
    (gap, length)
}

#[test]
fn the_grounded_simulators_data_fits_f_sim_inverse_where_the_plain_simulators_ends() {
    // π₁ commands 0.75 rad: `real-arm`'s shoulders hold the arms short of 45° all episode,
    // `sim`'s quicker ones lift them past it within a few steps, ending the episode. So π₁'s
    // plain-simulator data covers only the first steps, and an f_sim⁻¹ fitted on it sends the
    // re-grounded arm far from real's (SimData::Plain). The same simulator's transitions
    // under g₀'s commands, the grounding fitted on π₀'s data, stay where real's arm goes
    // (SimData::Grounded), and the re-grounded arm follows real's closely, closer than g₀'s.
    let (real, sim) = (NaoArm::new(&world("real-arm")), NaoArm::new(&world("sim")));
    let arm = family::nao_arm();
    // θ₀ is a constant target of 1.0 rad (biases 1, weights 0): 0.75·θ₀ targets 0.75.
    let theta: Vec<f64> = arm.initial().iter().map(|v| 0.75 * v).collect();
    let (pi0, pi1) = (arm.policy(arm.initial()), arm.policy(&theta));
    let options = GroundingOptions {
        history: 6,
        ..GroundingOptions::default()
    };
    let fit = |real_log: &ripe::grounding::JointLog, sim_log: &ripe::grounding::JointLog| {
        let g = Grounding::fit(real_log, sim_log, &options).unwrap();
        Grounded::new(sim.clone(), g, 1.0).unwrap()
    };
    let g0 = fit(
        &record_log(&real, &pi0, 200, 1, (0, 50)).unwrap(),
        &record_log(&sim, &pi0, 200, 2, (0, 50)).unwrap(),
    );
    let real_log = record_log(&real, &pi1, 200, 3, (0, 50)).unwrap();
    let plain_log = record_log(&sim, &pi1, 200, 4, (0, 50)).unwrap();
    let grounded_log = record_log(&g0, &pi1, 200, 4, (0, 50)).unwrap();
    let (plain_steps, grounded_steps) = (
        plain_log.transitions() as f64 / 50.0,
        grounded_log.transitions() as f64 / 50.0,
    );
    let (g0_gap, _) = arm_gap(&g0, &real, &pi1);
    let (plain_gap, _) = arm_gap(&fit(&real_log, &plain_log), &real, &pi1);
    let (grounded_gap, grounded_length) = arm_gap(&fit(&real_log, &grounded_log), &real, &pi1);
    println!(
        "π₁'s simulator data: {plain_steps} steps an episode plain, {grounded_steps} grounded; \
         RMS gap to real's arm: g₀ {g0_gap:.4}, re-grounded on plain data {plain_gap:.4}, \
         on grounded data {grounded_gap:.4} rad ({grounded_length} steps)"
    );
    assert!(plain_steps < 10.0 && grounded_steps > 150.0);
    assert!(
        grounded_gap < 0.2 * plain_gap && grounded_gap < 0.5 * g0_gap && grounded_length > 150.0,
        "g₀ {g0_gap}, plain {plain_gap}, grounded {grounded_gap} ({grounded_length} steps)"
    );
}

#[test]
fn with_real_equal_to_sim_g_is_the_identity_on_held_out_data() {
    // f fitted on sim and f_sim⁻¹ on sim: g(w, a) = f_sim⁻¹(w, f(w, a)) ≈ a.
    let env = NaoArm::new(&world("sim"));
    let policy = family::nao_arm().policy(family::nao_arm().initial());
    let fit_a = record_log(&env, &policy, 200, 1, (0, 20)).unwrap();
    let fit_b = record_log(&env, &policy, 200, 2, (0, 20)).unwrap();
    let grounding = Grounding::fit(&fit_a, &fit_b, &GroundingOptions::default()).unwrap();
    let held = record_log(&env, &policy, 200, 3, (0, 5)).unwrap();
    let s = samples(&held, 2, Direction::Forward).unwrap();
    assert!(!s.is_empty());
    let (mut moved, mut travel, mut n) = (0.0, 0.0, 0.0);
    for e in 0..held.episodes() {
        let (pos, cmd) = held.episode(e);
        let mut window = History::new(&pos[..2], 2).unwrap();
        let mut g = [0.0; 2];
        for (t, a) in cmd.chunks_exact(2).enumerate() {
            grounding.transform((&window, &window), a, 1.0, &mut g);
            let x = &pos[t * 2..t * 2 + 2];
            moved += (g[0] - a[0]).powi(2) + (g[1] - a[1]).powi(2);
            travel += (a[0] - x[0]).powi(2) + (a[1] - x[1]).powi(2);
            n += 1.0;
            window.advance(a, &pos[(t + 1) * 2..(t + 2) * 2]);
        }
    }
    let (moved, travel) = ((moved / n).sqrt(), (travel / n).sqrt());
    println!("RMS |g − a| = {moved:.2e} rad against RMS |a − x| = {travel:.2e} rad");
    assert!(
        moved < 0.01 * travel,
        "g moved a by {moved}, a − x is {travel}"
    );
}

#[test]
fn with_real_equal_to_sim_gat_does_no_worse_than_no_ground() {
    for seed in 0..2 {
        let gat = run("sim", "sim", &small(Method::Gat, seed));
        let plain = run("sim", "sim", &small(Method::NoGround, seed));
        let (g, p) = (real_value(&gat.best), real_value(&plain.best));
        println!(
            "seed {seed}: GAT {g:.1}, No Ground {p:.1} (π₀ {:.1})",
            gat.initial_real
        );
        assert!(g >= 0.9 * p, "seed {seed}: GAT {g} vs No Ground {p}");
    }
}

#[test]
fn a_short_gat_run_improves_real_performance_over_pi0() {
    let start = real_value(family::nao_arm().initial());
    for seed in 0..3 {
        let t = std::time::Instant::now();
        let options = small(Method::Gat, seed);
        let gat = run("real", "sim", &options);
        let plain = run("real", "sim", &small(Method::NoGround, seed));
        let noise = run("real", "sim", &small(Method::NoiseEnvelope, seed));
        let v = real_value(&gat.best);
        println!(
            "seed {seed}: real v̂ π₀ {start:.1}, GAT {v:.1} ({} real trajectories, {} iterations), No Ground {:.1}, NOISE-ENVELOPE {:.1}; {:.1} s",
            gat.real_trajectories,
            gat.iterations.len(),
            real_value(&plain.best),
            real_value(&noise.best),
            t.elapsed().as_secs_f64()
        );
        assert!(v > 1.5 * start, "seed {seed}: GAT {v} vs π₀ {start}");
        // Every real trajectory is counted: π₀'s evaluation, per iteration 20 for data and 3
        // per generation.
        let per_iteration = options.real_episodes + options.eval_episodes * options.generations;
        assert_eq!(
            gat.real_trajectories,
            options.eval_episodes + per_iteration * gat.iterations.len() as u64
        );
    }
}

/// The Linear Walk task (Section 7.4.1.3): π₀ steps in place in both worlds, and one GSL
/// iteration of each method finds a policy that moves the robot forward in real.
#[test]
fn one_gsl_iteration_on_the_linear_walk_moves_the_robot_forward_in_real() {
    let real = world("real");
    let real_walk = NaoWalkLinear::new(&real, FallPenalty::ZeroDistance);
    let start = family::nao_walk_linear();
    let pi0 = monte_carlo_value(&real_walk, &start.policy(start.initial()), 10, 0xFEED).0;
    assert!(pi0.abs() < 0.01, "π₀ travels {pi0} m");
    for method in Method::ALL {
        let options = GslOptions {
            method,
            iterations: 1,
            sim_episodes: 20,
            generations: 6,
            seed: 3,
            ..Task::NaoWalkLinear.default_options()
        };
        let (result, spec) = Task::NaoWalkLinear
            .run((&real, &world("sim")), &options, &mut |_, _| Ok(()))
            .unwrap();
        assert_eq!(spec.kind(), "linear_walk");
        let policy = spec.to_policy().unwrap();
        assert_eq!(policy.params(), result.best);
        let fresh = monte_carlo_value(&real_walk, policy.as_ref(), 10, 0xFEED).0;
        println!(
            "{method}: best in real {:.3} m on the loop's evaluations, {fresh:.3} m on 10 fresh",
            result.best_real
        );
        assert!(
            result.best_real > pi0 + 0.03,
            "{method}: {}",
            result.best_real
        );
        assert!(fresh > pi0 + 0.01, "{method}: {fresh}");
    }
}

#[test]
fn ripe_gat_on_the_linear_walk_writes_a_walk_policy_file_and_the_logs() {
    let tmp = common::temp_dir("gat_walk_cli");
    let out = tmp.path();
    let o = common::ripe()
        .args([
            "gat",
            "--task",
            "nao-walk-linear",
            "--real",
            "real",
            "--sim",
            "sim",
        ])
        .args([
            "--iterations",
            "1",
            "--generations",
            "2",
            "--population",
            "4",
        ])
        .args([
            "--real-episodes",
            "3",
            "--sim-episodes",
            "3",
            "--eval-episodes",
            "2",
        ])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let policy = load_policy(&out.join("policy.json")).unwrap();
    assert!(matches!(policy.to_spec(), PolicySpec::LinearWalk { .. }));
    assert_eq!(policy.num_params(), 33);
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2, "{csv}");
    // π₀'s evaluation, 3 data trajectories and 2 evaluations per generation: 2 + 3 + 4.
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results[0]["result"]["real_trajectories"], 9, "{results}");
    for log in ["real_trial0.parquet", "sim_trial0.parquet"] {
        assert!(std::fs::metadata(out.join(log)).unwrap().len() > 0, "{log}");
    }
    // f and f_sim⁻¹ of the one GAT iteration: linear maps of the 2kJ = 2·6·15 inputs.
    let models: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("models_trial0_iter0.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(models["history"], 6, "{models}");
    for model in ["forward", "inverse"] {
        let m = &models[model];
        assert_eq!(
            (m["inputs"].as_u64(), m["targets"].as_u64()),
            (Some(180), Some(15))
        );
        assert_eq!(m["model"]["kind"], "linear");
        let w = m["model"]["coefficients"].as_array().unwrap();
        assert_eq!(w.len(), 181 * 15);
    }
    assert!(!out.join("models_trial0_iter1.json").exists());
}

/// The spread of the shoulders' commands around their episode means in the grounding data of
/// `source` that a one-iteration GAT run with `grounding_std` collects.
fn grounding_command_spread(grounding_std: Option<f64>, source: Source) -> f64 {
    let options = GslOptions {
        iterations: 1,
        generations: 1,
        grounding_std,
        ..small(Method::Gat, 3)
    };
    let mut spreads = Vec::new();
    Task::NaoArm
        .run(
            (&world("real"), &world("sim")),
            &options,
            &mut |s, batch| {
                if s == source {
                    spreads.push(spread(batch));
                }
                Ok(())
            },
        )
        .unwrap();
    // In real, π₀'s evaluation comes first, then the data, then the generation's evaluation.
    spreads[if source == Source::Real { 1 } else { 0 }]
}

/// The RMS deviation of a batch's actions from their episode's mean, over every coordinate.
fn spread(batch: &SampledBatch) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for w in batch.offsets.windows(2) {
        let a: Vec<&[f64]> = batch.actions[w[0]..w[1]]
            .iter()
            .map(|p| p.as_vector().unwrap())
            .collect();
        for joint in 0..a[0].len() {
            let mean = a.iter().map(|x| x[joint]).sum::<f64>() / a.len() as f64;
            sum += a.iter().map(|x| (x[joint] - mean).powi(2)).sum::<f64>();
            n += a.len();
        }
    }
    (sum / n as f64).sqrt()
}

#[test]
fn a_grounding_sigma_widens_the_grounding_data() {
    // π₀ of nao-arm commands a constant target with σ = 0.005 rad: its own data spread is σ,
    // and a grounding σ of 0.05 collects it with σ = 0.05, in real and in the simulator.
    for source in [Source::Real, Source::Sim] {
        let own = grounding_command_spread(None, source);
        let wide = grounding_command_spread(Some(0.05), source);
        assert!((own - 0.005).abs() < 0.0005, "{source:?}: {own}");
        assert!((wide - 0.05).abs() < 0.005, "{source:?}: {wide}");
    }
}

#[test]
fn same_seed_same_bytes_on_one_and_two_threads() {
    for method in Method::ALL {
        let options = GslOptions {
            iterations: 1,
            generations: 3,
            ..small(method, 5)
        };
        let bytes = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| serde_json::to_string(&run("real", "sim", &options)).unwrap())
        };
        assert_eq!(bytes(1), bytes(2), "{method}");
    }
    // The second grounding's simulator data from the first grounded simulator.
    let options = GslOptions {
        generations: 3,
        sim_data: SimData::Grounded,
        ..small(Method::Gat, 5)
    };
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run("real-arm", "sim", &options))
    };
    let one = on(1);
    assert_eq!(
        one.iterations.len(),
        2,
        "the run stopped before re-grounding"
    );
    assert_eq!(
        serde_json::to_string(&one).unwrap(),
        serde_json::to_string(&on(2)).unwrap()
    );
    let a = run(
        "real",
        "sim",
        &GslOptions {
            iterations: 1,
            generations: 2,
            ..small(Method::Gat, 1)
        },
    );
    let b = run(
        "real",
        "sim",
        &GslOptions {
            iterations: 1,
            generations: 2,
            ..small(Method::Gat, 2)
        },
    );
    assert_ne!(a, b);
}

/// RealData::All: f is fitted on every real trajectory the run has used so far, π₀'s and the
/// generations' evaluations included, and no further real trajectory is used for it.
#[test]
fn with_all_real_data_f_sees_every_real_trajectory_so_far_and_costs_none_more() {
    let options = |real_data| GslOptions {
        generations: 3,
        real_data,
        ..small(Method::Gat, 5)
    };
    let current = run("real-arm", "sim", &options(RealData::Current));
    assert!(
        current
            .iterations
            .iter()
            .all(|it| it.forward_data_episodes == 20)
    );
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run("real-arm", "sim", &options(RealData::All)))
    };
    let all = on(1);
    let it = &all.iterations;
    assert_eq!(it.len(), 2, "the run stopped before re-grounding");
    // The first grounding: π₀'s 3 evaluations and its 20 data trajectories.
    assert_eq!(it[0].forward_data_episodes, 3 + 20);
    // The second: all of the first iteration's (its 3 generations' evaluations included)
    // and π₁'s 20.
    assert_eq!(it[0].real_trajectories, 3 + 20 + 3 * 3);
    assert_eq!(it[1].forward_data_episodes, it[0].real_trajectories + 20);
    // The count of real trajectories is that of Algorithm 5: n per grounding, 3 per evaluation.
    let used: u64 = 3 + it
        .iter()
        .map(|i| 20 + 3 * i.generations.len() as u64)
        .sum::<u64>();
    assert_eq!(all.real_trajectories, used);
    // The larger dataset fits another f, and the same seed gives the same run on two threads.
    assert_ne!(it[0].forward_scores, current.iterations[0].forward_scores);
    assert_eq!(
        serde_json::to_string(&all).unwrap(),
        serde_json::to_string(&on(2)).unwrap()
    );
    // The baselines fit nothing.
    let none = run("real-arm", "sim", &small(Method::NoGround, 5));
    assert!(
        none.iterations
            .iter()
            .all(|it| it.forward_data_episodes == 0)
    );
}

#[test]
fn bad_options_are_usage_errors() {
    for options in [
        GslOptions {
            alpha: 1.5,
            ..GslOptions::default()
        },
        GslOptions {
            generations: 0,
            ..GslOptions::default()
        },
        GslOptions {
            real_episodes: 0,
            ..GslOptions::default()
        },
        GslOptions {
            grounding_std: Some(0.0),
            ..GslOptions::default()
        },
    ] {
        let err = Task::NaoArm
            .run(
                (&world("real"), &world("sim")),
                &options,
                &mut |_, _| Ok(()),
            )
            .unwrap_err();
        assert!(err.is_usage(), "{err}");
    }
    // A linear f of (2·50·2 + 1)·2 = 402 coefficients, more than an open-loop fit takes:
    // refused before any trajectory is sampled.
    let wide = GslOptions {
        grounding: GroundingOptions {
            history: 50,
            forward_fit: ForwardFit::OpenLoop,
            ..GroundingOptions::default()
        },
        ..GslOptions::default()
    };
    let err = Task::NaoArm
        .run((&world("real"), &world("sim")), &wide, &mut |_, _| {
            panic!("a trajectory was sampled")
        })
        .unwrap_err();
    assert!(err.is_usage() && err.to_string().contains("402"), "{err}");
    // A per-joint f has 2·(1 + 100) = 202 free coefficients there: the error suggests it, and
    // an open-loop fit takes it.
    assert!(
        err.to_string().contains("--models per-joint-linear"),
        "{err}"
    );
    let per_joint = |history| GroundingOptions {
        history,
        candidates: vec![ModelSpec::PerJointLinear],
        ..wide.grounding.clone()
    };
    assert!(per_joint(50).check(2).is_ok());
    // At k = 100 the per-joint f itself has 2·(1 + 200) = 402: named, and not suggested.
    let err = per_joint(100).check(2).unwrap_err().to_string();
    assert!(
        err.contains("a per-joint-linear one") && err.contains("402"),
        "{err}"
    );
    assert!(!err.contains("--models"), "{err}");
    // No Ground collects no data: zero data episodes are fine there.
    let options = GslOptions {
        real_episodes: 0,
        ..small(Method::NoGround, 0)
    };
    assert!(options.validate().is_ok());
    // Nor does it fit f: the open-loop limit binds GAT's options alone.
    let unfitted = GslOptions {
        method: Method::NoGround,
        ..wide.clone()
    };
    assert!(unfitted.check(2).is_ok());
    assert!(wide.check(2).unwrap_err().to_string().contains("402"));
    assert!("gat-ish".parse::<Method>().unwrap_err().is_usage());
    for data in [SimData::Plain, SimData::Grounded] {
        assert_eq!(data.to_string().parse::<SimData>().unwrap(), data);
    }
    assert!("real".parse::<SimData>().unwrap_err().is_usage());
    for data in [RealData::Current, RealData::All] {
        assert_eq!(data.to_string().parse::<RealData>().unwrap(), data);
    }
    assert!("every".parse::<RealData>().unwrap_err().is_usage());
}

#[test]
fn ripe_gat_rejects_unknown_names_and_a_missing_world() {
    let tmp = common::temp_dir("gat_bad_input");
    let out = tmp.path();
    let run = |args: &[&str]| {
        let o = common::ripe()
            .arg("gat")
            .args(args)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["--task", "nao-leg", "--real", "real", "--sim", "sim"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("nao-leg") && err.contains("nao-arm"), "{err}");
    let (code, err) = run(&[
        "--task",
        "nao-arm",
        "--real",
        "real",
        "--sim",
        "sim",
        "--sim-data",
        "replayed",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("replayed") && err.contains("grounded"),
        "{err}"
    );
    // The walk's linear f has too many coefficients to fit open loop: said before any data
    // is collected.
    let walk: Vec<&str> = "--task nao-walk-linear --real real --sim sim --forward-fit open-loop"
        .split(' ')
        .collect();
    let (code, err) = run(&walk);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("2715") && err.contains("one-step"), "{err}");
    assert!(!out.join("real_trial0.parquet").exists());
    let (code, err) = run(&[
        "--task",
        "nao-arm",
        "--real",
        "no/such/world.json",
        "--sim",
        "sim",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("no/such/world.json")
            && err.contains("bundled world (sim, real, real-arm, real-loaded)"),
        "{err}"
    );
}

fn spec_theta(spec: &PolicySpec) -> Vec<f64> {
    match spec {
        PolicySpec::WalkEngine { theta, .. } => theta.clone(),
        other => panic!("a {} policy", other.kind()),
    }
}

/// The Walk Engine task (Section 7.4.1.4): grounded with π₀'s data as the loop collects it
/// (15 real and 50 simulator trajectories, π₀'s σ raised to the task's grounding σ), the full
/// transformation g (α = 1) moves the simulator's v(π₀) toward real's, with the task's
/// per-joint models and with full linear maps alike.
#[test]
fn grounding_the_walk_engine_moves_the_simulated_velocity_toward_real() {
    let (real, sim) = (
        NaoWalkEngine::new(&world("real"), REAL_TIME_LIMIT),
        NaoWalkEngine::new(&world("sim"), SIM_TIME_LIMIT),
    );
    let start = family::nao_walk_engine();
    let pi0 = start.policy(start.initial());
    let options = Task::NaoWalkEngine.default_options();
    let wide = pi0
        .to_spec()
        .with_min_std(options.grounding_std.unwrap())
        .unwrap()
        .to_policy()
        .unwrap();
    let real_log = record_log(&real, &*wide, real.max_cycles(), 11, (0, 15)).unwrap();
    let sim_log = record_log(&sim, &*wide, sim.max_cycles(), 12, (0, 50)).unwrap();
    let v_real = monte_carlo_value(&real, &pi0, 10, 0xFEED).0;
    let v_sim = monte_carlo_value(&sim, &pi0, 10, 0xFEED).0;
    assert!(v_real > 0.15 && v_sim > v_real + 0.03, "{v_real} {v_sim}");
    assert_eq!(
        options.grounding.candidates,
        vec![ModelSpec::PerJointLinear]
    );
    for models in [ModelSpec::PerJointLinear, ModelSpec::Linear] {
        let grounding = GroundingOptions {
            candidates: vec![models],
            ..options.grounding.clone()
        };
        let grounding = Grounding::fit(&real_log, &sim_log, &grounding).unwrap();
        let grounded = Grounded::new(sim.clone(), grounding, 1.0).unwrap();
        let v_grounded = monte_carlo_value(&grounded, &pi0, 10, 0xFEED).0;
        println!(
            "v(π₀): real {v_real:.4}, sim {v_sim:.4}, grounded sim ({models}) {v_grounded:.4} m/s"
        );
        assert!(
            (v_grounded - v_real).abs() < 0.7 * (v_sim - v_real),
            "{models}: grounded {v_grounded}, sim {v_sim}, real {v_real}"
        );
    }
}

/// `ripe gat ARGS --out DIR` into a fresh temporary folder `DIR` (named after `name`),
/// which it returns; panics unless the command succeeded.
fn ripe_gat(name: &str, args: &str) -> tempfile::TempDir {
    let tmp = common::temp_dir(name);
    let o = common::ripe()
        .arg("gat")
        .args(args.split_whitespace())
        .arg("--out")
        .arg(tmp.path())
        .output()
        .unwrap();
    common::assert_success(&o);
    tmp
}

/// `ripe gat --task nao-walk-engine` grounds with the task's per-joint models: in the files of
/// f and f_sim⁻¹, each joint's change or command has coefficients on that joint's own inputs
/// alone.
#[test]
fn ripe_gat_on_the_walk_engine_fits_each_joint_on_its_own_inputs() {
    let tmp = ripe_gat(
        "gat_engine_per_joint",
        "--task nao-walk-engine --real real --sim sim --iterations 1 --generations 1 \
         --population 4 --eval-episodes 1 --real-episodes 3 --sim-episodes 3",
    );
    let out = tmp.path();
    let models: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("models_trial0_iter0.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(models["forward_scores"][0]["spec"], "per_joint_linear");
    let j = 15;
    for side in ["forward", "inverse"] {
        let w: Vec<f64> = models[side]["model"]["coefficients"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(w.len(), (2 * 6 * j + 1) * j, "{side}");
        let (mut own, mut cross) = (0, 0);
        for (i, c) in w.iter().enumerate().skip(j) {
            if (i / j - 1) % j == i % j {
                own += usize::from(*c != 0.0);
            } else {
                cross += usize::from(*c != 0.0);
            }
        }
        assert_eq!(cross, 0, "{side}: coefficients across joints");
        assert!(
            own > 2 * 6 * j / 2,
            "{side}: {own} of a joint's own coefficients are 0"
        );
    }
}

/// No Ground on the walk engine: CMA-ES in the plain simulator finds gaits faster there than
/// π₀ whose real velocity falls short of it (the simulator is exploited, Section 7.4.2.4); and
/// `ripe gat --task nao-walk-engine` writes a walk-engine policy file that `ripe generate
/// nao-walk` runs.
#[test]
fn ripe_gat_on_the_walk_engine_writes_a_policy_that_ripe_generate_walks() {
    let tmp = ripe_gat(
        "gat_engine_cli",
        "--task nao-walk-engine --real real --sim sim --method no-ground --iterations 1 \
         --generations 4 --population 12 --eval-episodes 2",
    );
    let out = tmp.path();
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(4).map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4, "{csv}");
    let last = rows.last().unwrap();
    // grounded_value (the plain simulator's, for No Ground), sim_value, real_value.
    assert!(last[1] > 0.3 && last[1] > last[2] + 0.05, "{csv}");
    let policy = out.join("policy.json");
    let params = WalkParams::load(&policy).unwrap();
    assert_ne!(params, WalkParams::default());
    let spec = PolicySpec::read(&policy).unwrap();
    assert_eq!(spec.kind(), "walk_engine");
    assert_eq!(load_policy(&policy).unwrap().params(), spec_theta(&spec));
    let log = out.join("walk.parquet");
    let o = common::ripe()
        .args(["generate", "nao-walk", "--world", "sim", "--episodes", "2"])
        .arg("--policy")
        .arg(&policy)
        .arg("-o")
        .arg(&log)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && log.exists(), "{err}");
    // The bundled `sim` plays the simulator: SimSpark's time limit unless --time-limit.
    let opened = ripe::io::LogSet::open(
        &[&log],
        ripe::io::ColumnMap::new(),
        ripe::io::Needs::default(),
    )
    .unwrap();
    let cycles = (SIM_TIME_LIMIT / ripe::sim::walk_engine::CYCLE).round() as usize;
    assert_eq!(opened.files[0].metadata.horizon, Some(cycles));
}
