//! Benchmark (not a test): cost of one closed-loop step and wall time of the paper suite.
//! Run with `cargo bench -p wmr-envs`.

use std::time::Instant;
use wmr_envs::controller::{Controller, ControllerKind};
use wmr_envs::episode::Episode;
use wmr_envs::reference::{centre_path, PlanLimits, ReferenceMode};
use wmr_envs::scenario::{paper, paper_suite, random_suite};
use wmr_envs::sim::{run, RunOptions};
use wmr_envs::task::{Action, PoseEnv, ResetOptions, TaskConfig};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// `WMR_BENCH=planning cargo bench -p wmr-envs` runs the planning comparison alone (to iterate
/// on the planner); unset, every part runs.
fn main() {
    if std::env::var("WMR_BENCH").is_ok_and(|v| v == "planning") {
        planning();
        return;
    }
    if std::env::var("WMR_BENCH").is_ok_and(|v| v == "planner-only") {
        planner_only();
        return;
    }
    if std::env::var("WMR_BENCH").is_ok_and(|v| v == "estimator") {
        estimator();
        return;
    }
    steps();
    estimator();
    planning();
    suite();
}

/// Cost of the estimator: an STC-driven env step under pose noise (the `noise` suite's 1 cm /
/// 1 deg) with and without the EKF, in alternated rounds, and their ratio.
fn estimator() {
    let noise = serde_json::json!({"position_std": 0.01, "heading_std": 1f64.to_radians()});
    let cfg = |extra: serde_json::Value| {
        let mut c = serde_json::json!({"noise": noise, "include_reference": false});
        c.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
        TaskConfig::from_json(&c.to_string()).unwrap()
    };
    let plain = cfg(serde_json::json!({}));
    let ekf = cfg(serde_json::json!({"estimator": "ekf", "feedforward": true}));
    let time = |c: &TaskConfig| {
        let mut env = PoseEnv::new(c.clone()).unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        let (mut n, t) = (0usize, Instant::now());
        for seed in 0..4 {
            env.reset(seed, &ResetOptions::default(), &mut obs).unwrap();
            env.ensure_plan(); // outside the step being measured: the plan is the same either way
            loop {
                n += 1;
                if env.step(Action::Baseline(ControllerKind::Stc), &mut obs).unwrap().terminated {
                    break;
                }
            }
        }
        t.elapsed().as_secs_f64() * 1e9 / n as f64
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..9 {
        a.push(time(&plain));
        b.push(time(&ekf));
    }
    let (a, b) = (median(a), median(b));
    println!(
        "task env step, STC under 1 cm / 1 deg pose noise: {a:.0} ns/step; with the EKF and feed-forward: {b:.0} ns/step ({:.2}x; medians of 9 alternated rounds)",
        b / a
    );
}

fn steps() {
    let s = paper("fig4-theta0").unwrap();
    for (kind, mode) in [(ControllerKind::Pi, ReferenceMode::Paper), (ControllerKind::Stc, ReferenceMode::Centre)] {
        let mut per_step = Vec::new();
        for _ in 0..7 {
            let mut ep = Episode::new(&s, mode, &PlanLimits::default(), 0).unwrap();
            let mut c = Controller::paper(kind);
            let t = Instant::now();
            while !ep.done() {
                let (v, w) = ep.baseline_command(&mut c).expect("Episode::new plans");
                ep.advance(v, w);
            }
            per_step.push(t.elapsed().as_secs_f64() * 1e9 / ep.n as f64);
        }
        println!(
            "closed-loop step ({}, {} reference): {:.0} ns/step (median of 7 episodes)",
            kind.name(),
            mode.name(),
            median(per_step)
        );
    }
    let mut env = PoseEnv::new(TaskConfig::default()).unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let mut per_step = Vec::new();
    for seed in 0..7 {
        env.reset(seed, &ResetOptions::default(), &mut obs).unwrap();
        env.episode(); // plan now, outside the timing (reset defers it to the first step)
        let t = Instant::now();
        let mut n = 0;
        loop {
            n += 1;
            if env.step(Action::Agent([0.3, -0.2]), &mut obs).unwrap().terminated {
                break;
            }
        }
        per_step.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    println!(
        "task env step (agent action, observation written): {:.0} ns/step (median of 7 episodes)",
        median(per_step)
    );
    // the default config plans every episode (its observation has the reference entries);
    // without them nothing reads the plan, so no episode plans (see `PoseEnv`)
    let no_reference = TaskConfig { include_reference: false, ..TaskConfig::default() };
    for (n, cfg, what) in [
        (64usize, TaskConfig::default(), ""),
        (1024, TaskConfig::default(), ""),
        (4096, TaskConfig::default(), ""),
        (1024, no_reference.clone(), ", no reference entries (no plan)"),
        (4096, no_reference, ", no reference entries (no plan)"),
    ] {
        // clones of one env, as a server session makes them (they share its config)
        let mut envs = vec![PoseEnv::new(cfg).unwrap(); n];
        let d = envs[0].obs_dim();
        let mut out = vec![0.0f32; n * d];
        for (i, e) in envs.iter_mut().enumerate() {
            e.reset(i as u64, &ResetOptions::default(), &mut out[i * d..(i + 1) * d]).unwrap();
        }
        let mut per_step = Vec::new();
        for _ in 0..7 {
            let t = Instant::now();
            for _ in 0..50 {
                for (i, e) in envs.iter_mut().enumerate() {
                    let o = &mut out[i * d..(i + 1) * d];
                    if e.step(Action::Agent([0.3, -0.2]), o).unwrap().terminated {
                        e.reset(i as u64, &ResetOptions::default(), o).unwrap();
                    }
                }
            }
            per_step.push(t.elapsed().as_secs_f64() * 1e9 / (50 * n) as f64);
        }
        let ns = median(per_step);
        println!(
            "task env step in a batch of {n}{what} (one thread): {ns:.0} ns/env-step = {:.2e} env-steps/s",
            1e9 / ns
        );
    }
    let (mut resets, mut plans) = (Vec::new(), Vec::new());
    for seed in 0..50 {
        let t = Instant::now();
        env.reset(seed, &ResetOptions::default(), &mut obs).unwrap();
        resets.push(t.elapsed().as_secs_f64() * 1e6);
        let t = Instant::now();
        std::hint::black_box(env.episode());
        plans.push(t.elapsed().as_secs_f64() * 1e6);
    }
    println!(
        "task env reset: {:.1} us, then its centre-mode planning (deferred to the first step): {:.0} us (medians of 50)",
        median(resets),
        median(plans)
    );
}

fn planning() {
    // centre-mode planning: the planner against its exhaustive reference on the task's random
    // problems, pass for pass (a pass plans every problem with one of them; medians of 7 each)
    let problems = random_suite(200, 12, 5.0);
    let pass = |f: &dyn Fn(&wmr_envs::scenario::Scenario)| {
        let t = Instant::now();
        for s in &problems {
            f(s);
        }
        t.elapsed().as_secs_f64() * 1e6 / problems.len() as f64
    };
    let (mut fast, mut slow) = (Vec::new(), Vec::new());
    for _ in 0..7 {
        fast.push(pass(&|s| {
            std::hint::black_box(centre_path::plan(&s.start, &s.goal, s.tau, s.l, &PlanLimits::default()));
        }));
        slow.push(pass(&|s| {
            std::hint::black_box(centre_path::exhaustive::plan(&s.start, &s.goal, s.tau, s.l, &PlanLimits::default()));
        }));
    }
    let (fast, slow) = (median(fast), median(slow));
    println!(
        "centre planning: {fast:.1} us per plan, exhaustive reference {slow:.1} us: {:.2}x cheaper (medians of 7 passes)",
        slow / fast
    );
}

/// `WMR_BENCH=planner-only`: the planner alone for a few seconds (a target for `perf record`
/// without the reference's samples); the fastest and the median pass of 200 plans (the
/// fastest is the least disturbed by a busy neighbour).
fn planner_only() {
    let problems = random_suite(200, 12, 5.0);
    let t = Instant::now();
    let mut passes = Vec::new();
    while t.elapsed().as_secs_f64() < 5.0 {
        let p = Instant::now();
        for s in &problems {
            std::hint::black_box(centre_path::plan(&s.start, &s.goal, s.tau, s.l, &PlanLimits::default()));
        }
        passes.push(p.elapsed().as_secs_f64() * 1e6 / problems.len() as f64);
    }
    let fastest = passes.iter().copied().fold(f64::INFINITY, f64::min);
    println!("centre planner alone: {fastest:.2} us per plan in the fastest pass, {:.2} median", median(passes));
}

fn suite() {
    let mut suite_ms = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        for s in paper_suite() {
            for kind in [ControllerKind::Pi, ControllerKind::Stc] {
                std::hint::black_box(run(&s, Controller::paper(kind), &RunOptions::default()).unwrap());
            }
        }
        suite_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "paper suite, 8 cases x PI and STC, one thread: {:.1} ms wall (median of 5; target well under 100 ms)",
        median(suite_ms)
    );
}
