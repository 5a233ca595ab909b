//! `wmr-server baseline`: the paper's experiments (or user scenarios) run offline with PI and STC.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use wmr_envs::controller::{Controller, ControllerKind};
use wmr_envs::metrics::RunMetrics;
use wmr_envs::reference::ReferenceMode;
use wmr_envs::scenario::{self, Scenario};
use wmr_envs::sim::{run as run_scenario, RunOptions, RunOutcome};

/// Which baseline controllers to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerChoice {
    /// PI controller with integral action, eq. (6).
    Pi,
    /// Super-twisting controller, eq. (13).
    Stc,
    /// Both, PI first.
    Both,
}

/// Which reference construction to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReferenceChoice {
    /// The paper's parabolas (22)/(24) for the virtual point, chosen by Algorithm 1.
    Paper,
    /// A planned path for the robot centre with its heading fed forward (beyond the paper).
    Centre,
}

/// Built-in scenario suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SuiteChoice {
    /// The paper's eight cases (Figs. 4 and 7).
    Paper,
    /// `--count` seeded random starts in [-5, 5]^2, any heading, goal at the origin with any heading.
    Random,
}

/// Arguments of `wmr-server baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// A built-in suite (default `paper` when no scenario is named).
    #[arg(long, value_enum)]
    pub suite: Option<SuiteChoice>,
    /// A paper scenario by name (repeatable): fig4-theta0, fig4-theta150, fig4-theta220,
    /// fig4-theta315, fig7-p1, fig7-p2, fig7-p3, fig7-p4.
    #[arg(long = "scenario", value_name = "NAME")]
    pub scenarios: Vec<String>,
    /// A JSON scenario file: {"scenarios": [{"name", "start": [x, y, theta_deg], "goal": [x, y,
    /// theta_deg], "tau", "disturbance": [d1, d2]}, ...]}; missing fields take the paper's defaults.
    #[arg(long = "scenarios", value_name = "FILE")]
    pub scenario_file: Option<PathBuf>,
    /// Controller(s) to run.
    #[arg(long, value_enum, default_value = "both")]
    pub controller: ControllerChoice,
    /// Reference construction (repeat for both, e.g. `--reference paper --reference centre`).
    #[arg(long, value_enum, default_values = ["paper"])]
    pub reference: Vec<ReferenceChoice>,
    /// Number of scenarios of the random suite.
    #[arg(long, default_value_t = 1000)]
    pub count: usize,
    /// Seed of the random suite and of the disturbance and noise draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Success tolerance on the final position error, cm (summary line).
    #[arg(long, default_value_t = 1.0)]
    pub tolerance_cm: f64,
    /// Success tolerance on the final orientation error, degrees (summary line).
    #[arg(long, default_value_t = 1.0)]
    pub tolerance_deg: f64,
    /// Write a CSV time series (t, x, y, theta, z_x, z_y, zd_x, zd_y: the env's state columns;
    /// v, w: the command) per run into DIR.
    #[arg(long, value_name = "DIR")]
    pub trace: Option<PathBuf>,
    /// Print one JSON object per run instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One run as printed by `--json`: the scenario, the plan chosen and the metrics (flattened,
/// so every metric is a top-level field).
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    pub scenario: String,
    pub controller: &'static str,
    pub reference: &'static str,
    pub direction: &'static str,
    pub trajectory: &'static str,
    pub escaped_axis: bool,
    #[serde(flatten)]
    pub metrics: RunMetrics,
}

impl RunRecord {
    fn new(s: &Scenario, o: &RunOutcome) -> Self {
        Self {
            scenario: s.name.clone(),
            controller: o.controller.name(),
            reference: o.plan.mode.name(),
            direction: o.plan.direction.name(),
            trajectory: o.plan.trajectory.label(),
            escaped_axis: o.plan.escaped_axis,
            metrics: o.metrics,
        }
    }

    /// The position error the mode regulates: the virtual point (paper) or the centre (centre).
    pub fn goal_error_m(&self) -> f64 {
        if self.reference == ReferenceMode::Paper.name() {
            self.metrics.point_error()
        } else {
            self.metrics.final_centre_error_m
        }
    }
}

/// The scenarios the arguments select, in order.
pub fn select_scenarios(args: &BaselineArgs) -> Result<Vec<Scenario>> {
    let mut out = Vec::new();
    match args.suite {
        Some(SuiteChoice::Paper) => out.extend(scenario::paper_suite()),
        Some(SuiteChoice::Random) => {
            if args.count == 0 {
                bail!("--count must be at least 1");
            }
            out.extend(scenario::random_suite(args.count, args.seed, 5.0));
        }
        None => {}
    }
    for name in &args.scenarios {
        out.push(scenario::by_name(name).map_err(anyhow::Error::msg)?);
    }
    if let Some(path) = &args.scenario_file {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read scenario file {}", path.display()))?;
        let file = scenario::parse_file(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        out.extend(file);
    }
    if args.suite.is_none() && args.scenarios.is_empty() && args.scenario_file.is_none() {
        out.extend(scenario::paper_suite());
    }
    Ok(out)
}

fn kinds(c: ControllerChoice) -> Vec<ControllerKind> {
    match c {
        ControllerChoice::Pi => vec![ControllerKind::Pi],
        ControllerChoice::Stc => vec![ControllerKind::Stc],
        ControllerChoice::Both => vec![ControllerKind::Pi, ControllerKind::Stc],
    }
}

fn modes(r: &[ReferenceChoice]) -> Vec<ReferenceMode> {
    let mut out = Vec::new();
    for c in r {
        let m = match c {
            ReferenceChoice::Paper => ReferenceMode::Paper,
            ReferenceChoice::Centre => ReferenceMode::Centre,
        };
        if !out.contains(&m) {
            out.push(m);
        }
    }
    out
}

/// One job: a scenario with a controller and a reference mode.
struct Job<'a> {
    scenario: &'a Scenario,
    kind: ControllerKind,
    mode: ReferenceMode,
}

/// Runs every job, spread over the available cores, results in job order.
fn run_jobs(jobs: &[Job], seed: u64, trace: bool) -> Result<Vec<RunOutcome>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(jobs.len().max(1));
    let chunk = jobs.len().div_ceil(threads.max(1)).max(1);
    let results: Vec<Result<Vec<RunOutcome>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    part.iter()
                        .map(|j| {
                            let opts = RunOptions { mode: j.mode, seed, record_trace: trace, ..Default::default() };
                            run_scenario(j.scenario, Controller::paper(j.kind), &opts)
                                .map_err(|e| anyhow::anyhow!("scenario '{}' ({}): {e}", j.scenario.name, j.mode.name()))
                        })
                        .collect()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a worker thread panicked"))))
            .collect()
    });
    let mut out = Vec::with_capacity(jobs.len());
    for r in results {
        out.extend(r?);
    }
    Ok(out)
}

fn write_trace(dir: &Path, rec: &RunRecord, o: &RunOutcome) -> Result<()> {
    let file = dir.join(format!("{}-{}-{}.csv", rec.scenario, rec.controller, rec.reference));
    let mut w = csv::Writer::from_path(&file).with_context(|| format!("cannot write {}", file.display()))?;
    for row in o.trace.as_deref().unwrap_or_default() {
        w.serialize(row)?;
    }
    w.flush()?;
    Ok(())
}

/// Runs the command.
pub fn run(args: &BaselineArgs) -> Result<()> {
    let scenarios = select_scenarios(args)?;
    let mut jobs = Vec::new();
    for mode in modes(&args.reference) {
        for s in &scenarios {
            for kind in kinds(args.controller) {
                jobs.push(Job { scenario: s, kind, mode });
            }
        }
    }
    if let Some(dir) = &args.trace {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create trace directory {}", dir.display()))?;
    }
    let started = std::time::Instant::now();
    let outcomes = run_jobs(&jobs, args.seed, args.trace.is_some())?;
    let elapsed = started.elapsed();
    let records: Vec<RunRecord> = jobs.iter().zip(&outcomes).map(|(j, o)| RunRecord::new(j.scenario, o)).collect();
    if let Some(dir) = &args.trace {
        for (r, o) in records.iter().zip(&outcomes) {
            write_trace(dir, r, o)?;
        }
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.json {
        for r in &records {
            writeln!(out, "{}", serde_json::to_string(r)?)?;
        }
        return Ok(());
    }
    let show_rows = records.len() <= 64;
    if show_rows {
        print_table(&mut out, &records)?;
    }
    print_summary(&mut out, &records, args)?;
    writeln!(out, "{} runs in {:.1} ms", records.len(), elapsed.as_secs_f64() * 1e3)?;
    Ok(())
}

fn print_table(out: &mut impl Write, records: &[RunRecord]) -> Result<()> {
    writeln!(
        out,
        "{:<16} {:<4} {:<7} {:<9} {:<8} {:>9} {:>9} {:>9} {:>8} {:>6} {:>6} {:>8} {:>8}",
        "scenario",
        "ctrl",
        "ref",
        "direction",
        "traj",
        "point cm",
        "centre cm",
        "orient°",
        "MSE cm²",
        "peak v",
        "peak w",
        "settle v",
        "settle w"
    )?;
    for r in records {
        writeln!(
            out,
            "{:<16} {:<4} {:<7} {:<9} {:<8} {:>9.3} {:>9.3} {:>9.3} {:>8.3} {:>6.3} {:>6.3} {:>8.4} {:>8.4}",
            r.scenario,
            r.controller,
            r.reference,
            r.direction,
            r.trajectory,
            r.metrics.point_error() * 100.0,
            r.metrics.final_centre_error_m * 100.0,
            r.metrics.final_orientation_error_deg,
            r.metrics.tracking_mse() * 1e4,
            r.metrics.peak_v,
            r.metrics.peak_w,
            r.metrics.settled_v,
            r.metrics.settled_w
        )?;
    }
    Ok(())
}

fn print_summary(out: &mut impl Write, records: &[RunRecord], args: &BaselineArgs) -> Result<()> {
    let mut groups: Vec<(&str, &str)> = Vec::new();
    for r in records {
        if !groups.contains(&(r.reference, r.controller)) {
            groups.push((r.reference, r.controller));
        }
    }
    for (reference, controller) in groups {
        let g: Vec<_> = records.iter().filter(|r| r.reference == reference && r.controller == controller).collect();
        let ok = g
            .iter()
            .filter(|r| {
                r.goal_error_m() * 100.0 < args.tolerance_cm
                    && r.metrics.final_orientation_error_deg.abs() < args.tolerance_deg
            })
            .count();
        let within_limits = g.iter().filter(|r| r.metrics.peak_v <= 1.0 && r.metrics.peak_w <= 3.0).count();
        let finite = g
            .iter()
            .filter(|r| {
                [
                    r.metrics.point_error(),
                    r.metrics.final_centre_error_m,
                    r.metrics.final_orientation_error_deg,
                    r.metrics.tracking_mse(),
                ]
                .iter()
                .all(|v| v.is_finite())
            })
            .count();
        let what = if reference == "paper" { "virtual point" } else { "centre" };
        writeln!(
            out,
            "{reference:<7} {controller:<4} success (|{what} error| < {} cm and |orientation error| < {} deg): {}/{} ({:.1} %); peak |v| <= 1 m/s and |w| <= 3 rad/s: {}/{}; finite: {}/{}",
            args.tolerance_cm,
            args.tolerance_deg,
            ok,
            g.len(),
            100.0 * ok as f64 / g.len() as f64,
            within_limits,
            g.len(),
            finite,
            g.len()
        )?;
    }
    Ok(())
}
