//! `workbench`: train, evaluate and inspect smooth continuous-control policies.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use workbench::smoothness::{self, Convention};
use workbench::{bench, config::TrainConfig, csvio, display, eval, perf, report, run};

#[derive(Parser)]
#[command(
    name = "workbench",
    version,
    about = "Train PPO policies with smoothing methods on MuJoCo tasks; measure return and smoothness (Sm)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where to stream an inspection (rerun viewer or recording).
#[derive(clap::Args, Debug, Clone, Default)]
struct InspectArgs {
    /// Stream to a rerun viewer (spawned from PATH; `pip install rerun-sdk==0.36.3`).
    #[arg(long)]
    rerun: bool,
    /// Save a rerun recording to this .rrd file (open it with `rerun FILE`).
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
}

/// `workbench train`'s arguments.
#[derive(clap::Args)]
struct TrainArgs {
    /// Task name (see `workbench tasks`).
    #[arg(long)]
    task: Option<String>,
    /// Method name (e.g. vanilla).
    #[arg(long)]
    method: Option<String>,
    #[arg(long)]
    seed: Option<u64>,
    /// Environment steps to train for (rounded up to whole rollouts).
    #[arg(long)]
    steps: Option<usize>,
    /// Output run directory (must not hold a run yet).
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the killed run in this directory from its last checkpoint.
    /// With --set, only ppo.*, total_timesteps, checkpoint_every and eval_episodes may change
    /// (e.g. a diverged run continued at a lower ppo.learning_rate).
    #[arg(long, conflicts_with_all = ["task", "method", "seed", "steps", "out", "config", "episodes"])]
    resume: Option<PathBuf>,
    /// TOML file with any TrainConfig fields (see the config.toml of a run for the full set).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override a config field, e.g. --set ppo.n_steps=1024 (repeatable; applied last).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Evaluation episodes after training.
    #[arg(long)]
    episodes: Option<usize>,
    #[command(flatten)]
    inspect: InspectArgs,
}

/// `workbench bench`'s arguments.
#[derive(clap::Args)]
struct BenchArgs {
    /// A named sweep: quick (Pendulum, 8 methods, 2 seeds), gymnasium (Pendulum, Reacher, Ant and
    /// Lunar, 8 methods, 3 seeds, 100 evaluation episodes), robotics_quick (the quadruped tasks,
    /// Vanilla and LipsNet+L2C2, 1 seed, ~30 min, each cell also deployed), robotics (the paper's
    /// robot table: 8 methods on velocity, handstand, imitation and the hand, 2 seeds, each
    /// task at Vanilla's acceptance budget, deployed; results/robotics/), pareto_quick (Pendulum,
    /// Vanilla and CAPS, L2C2, LipsNet+CAPS, LipsNet+L2C2 at 5 weights each, 2 seeds: the Pareto
    /// fronts) or paper (every task, paper budgets, 9 seeds; meant for --backend slurm).
    #[arg(long, conflicts_with = "sweep", required_unless_present = "sweep")]
    preset: Option<String>,
    /// A sweep file (TOML: methods, tasks, seeds, [budgets], eval_episodes, set, and [grid]:
    /// axes over any config key, e.g. "params.caps.lambda_t" = [0.01, 0.1, 1.0]).
    #[arg(long)]
    sweep: Option<PathBuf>,
    /// Sweep directory; running again with the same sweep skips finished cells.
    #[arg(long)]
    out: PathBuf,
    /// Cells trained at once (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only these of the sweep's tasks (comma-separated); the report still covers every
    /// finished cell, and the whole sweep runs again without it.
    #[arg(long, value_delimiter = ',')]
    tasks: Vec<String>,
    /// Run only these of the sweep's methods (comma-separated), e.g. --methods vanilla,caps.
    #[arg(long, value_delimiter = ',')]
    methods: Vec<String>,
    /// Run only these of the sweep's seeds (comma-separated).
    #[arg(long, value_delimiter = ',')]
    seeds: Vec<u64>,
    /// Tasks left out of the headline figures (comma-separated).
    #[arg(long, value_delimiter = ',')]
    exclude: Vec<String>,
    /// Where cells run: local child processes, or a Slurm job array (one task per cell).
    #[arg(long, default_value = "local", value_parser = ["local", "slurm"])]
    backend: String,
    /// With --backend slurm: wait for the array to finish, then write the report.
    #[arg(long)]
    wait: bool,
    /// With --backend slurm: an extra sbatch argument (repeatable), e.g. --sbatch-arg=--partition=cpu.
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Sm scale: paper (|FFT| of env-unit actions per episode, the seed paper's numbers) or caps (2/N·|FFT| on [-1, 1], the CAPS code's).
    #[arg(long, value_enum, default_value_t = Convention::Paper)]
    sm_convention: Convention,
    #[command(flatten)]
    inspect: InspectArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Train one policy and evaluate it; writes config.toml, metrics.csv, model.safetensors (and its model.sha256, checked on every load), eval.json.
    Train(TrainArgs),
    /// Evaluate a trained run with deterministic actions: return and Sm, mean and sd.
    Eval {
        /// Run directory written by `train`.
        dir: PathBuf,
        /// Number of evaluation episodes.
        #[arg(long, default_value_t = 10)]
        episodes: usize,
        /// Print JSON with full precision (return_mean, return_std, sm_mean, sm_std on the paper's
        /// scale, sm_caps_mean, sm_caps_std on the CAPS code's, ...).
        #[arg(long)]
        json: bool,
        /// Sm scale: paper (|FFT| of env-unit actions per episode, the seed paper's numbers) or caps (2/N·|FFT| on [-1, 1], the CAPS code's).
        #[arg(long, value_enum, default_value_t = Convention::Paper)]
        sm_convention: Convention,
        /// Change the task for this evaluation only, `task.<key>=<value>` (e.g. held-out
        /// dynamics or command ranges: `--set task.commands.lin_vel_x=[0.0,1.0]`,
        /// `--set task.domain_randomization=false`; a low-pass action filter, whose output Sm
        /// is measured on: `--set 'task.action_filter={kind="butterworth",order=2,cutoff_hz=4.0}'`).
        #[arg(long = "set", value_name = "task.KEY=VALUE")]
        set: Vec<String>,
        #[command(flatten)]
        inspect: InspectArgs,
    },
    /// Evaluate a trained robot policy on held-out dynamics (`[deploy]`: latency, a motor
    /// torque-speed limit, stronger sensor noise, friction and mass beyond training, a push),
    /// each robot with its own defaults (the Go1: 6-second trajectories; the hand: one 10-second
    /// episode, a slippery heavy cube, no motor curve), Sm over each whole trajectory; the
    /// paper's hardware question.
    Deploy {
        /// Run directory written by `train`.
        dir: PathBuf,
        #[arg(long, default_value_t = 20)]
        episodes: usize,
        /// Print the summary as JSON (the keys of `eval --json`, plus `nominal`: the same seeds
        /// and length on the training dynamics); it is also written to `RUN/deploy.json`, where
        /// `report` finds it.
        #[arg(long)]
        json: bool,
        #[arg(long, value_enum, default_value_t = Convention::Paper)]
        sm_convention: Convention,
        /// Change the deployment, `deploy.<key>=<value>` (e.g. `--set deploy.friction=[0.05,0.1]`,
        /// `--set deploy.push_velocity=[0.0,0.0]`), or the task, `task.<key>=<value>` (e.g. an
        /// action filter: `--set 'task.action_filter={kind="ema",alpha=0.2}'`; the figures are then
        /// printed, not written to deploy.json)
        #[arg(long = "set", value_name = "deploy.KEY=VALUE")]
        set: Vec<String>,
        /// Start from the task's own `[deploy]` defaults instead of the run's `config.toml`
        /// (for runs written before their robot had its own, e.g. the hand's).
        #[arg(long)]
        task_defaults: bool,
        #[command(flatten)]
        inspect: InspectArgs,
    },
    /// Replay a trained policy into rerun: actions, spectra and the 3D rollout per episode.
    View {
        /// Run directory written by `train`.
        dir: PathBuf,
        #[arg(long, default_value_t = 3)]
        episodes: usize,
        /// Change the task for this replay only, `task.<key>=<value>` (as `eval --set`; e.g.
        /// `--set 'task.action_filter={kind="ema",alpha=0.2}'`).
        #[arg(long = "set", value_name = "task.KEY=VALUE")]
        set: Vec<String>,
        #[command(flatten)]
        inspect: InspectArgs,
    },
    /// Export a trained run's deterministic policy as ONNX: observation normalisation, the actor
    /// mean (LipsNet's Jacobian normalisation as ONNX ops) and the clip to the action bounds.
    /// The file is checked with tract against the workbench before it is moved into place.
    Export {
        /// Run directory written by `train`.
        dir: PathBuf,
        /// The ONNX file to write (input `observation` (batch, obs_dim), output `action`).
        #[arg(long)]
        out: PathBuf,
        /// Probe observations for the round-trip check (0 skips it).
        #[arg(long, default_value_t = 1000)]
        check: usize,
        /// Print what was written as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Sm of a logged action trajectory (one episode): a CSV with a header row and one column per
    /// action dimension, in the environment's units.
    Smoothness {
        #[arg(long)]
        csv: PathBuf,
        /// Lower action bound(s): the paper convention clips to them, the caps convention maps
        /// [low, high] onto [-1, 1]. One value, or one per column, comma-separated.
        #[arg(long, default_value = "-1", allow_hyphen_values = true)]
        low: String,
        /// Upper action bound(s), as --low.
        #[arg(long, default_value = "1", allow_hyphen_values = true)]
        high: String,
        /// Sampling rate in Hz (only labels frequencies; Sm itself does not depend on it).
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Print JSON with full precision: Sm in both conventions, per dimension and overall.
        #[arg(long)]
        json: bool,
        /// Sm scale: paper (|FFT| of env-unit actions per episode, the seed paper's numbers) or caps (2/N·|FFT| on [-1, 1], the CAPS code's).
        #[arg(long, value_enum, default_value_t = Convention::Paper)]
        sm_convention: Convention,
    },
    /// Replay an action CSV from reset(seed) and write the observations, rewards and flags.
    Rollout {
        #[arg(long)]
        task: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// CSV with a header row and one column per action dimension.
        #[arg(long)]
        actions: PathBuf,
        /// Output CSV: step, obs_0..obs_{n-1}, reward, terminated, truncated.
        #[arg(long)]
        out: PathBuf,
    },
    /// Benchmark the training loop against the raw MuJoCo step rate, as JSON.
    Perf {
        #[arg(long)]
        task: String,
        /// Timed PPO iterations (after one warm-up iteration).
        #[arg(long, default_value_t = 2)]
        iterations: usize,
        /// Parallel environments (default: the task family's PPO preset, e.g. 1 for
        /// Gymnasium tasks, 128 for robots).
        #[arg(long)]
        n_envs: Option<usize>,
        /// Instead: time one PPO update of each of the paper's eight methods, relative to Vanilla,
        /// with its matrix FLOPs, the GFLOP/s it reaches and the machine's measured f32 peak.
        #[arg(long)]
        update_cost: bool,
        /// With --update-cost: only these presets (repeatable; default all eight, Vanilla first).
        #[arg(long = "method", requires = "update_cost")]
        methods: Vec<String>,
        /// Override a config key, as `train --set` (e.g. ppo.learner_threads=2).
        #[arg(long)]
        set: Vec<String>,
    },
    /// List the architectures, regularisers and presets with their hyperparameters.
    Methods {
        /// Which column of the paper's hyperparameter table to show: gymnasium, shadow_hand, motion_imitation,
        /// velocity or handstand.
        #[arg(long, default_value = "gymnasium", value_parser = methods::Family::named)]
        family: methods::Family,
    },
    /// Train a sweep of methods × tasks × seeds in parallel (crash-safe: rerun to resume), then report.
    Bench(BenchArgs),
    /// Write the results table (report.md, results.csv, results.json, plots/) of one or more sweep directories.
    Report {
        /// Sweep directories; their cells are reported together.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the report (default: the sweep directory, when there is one).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Tasks left out of the headline figures (comma-separated), as the paper leaves out Ant and Lunar.
        #[arg(long, value_delimiter = ',')]
        exclude: Vec<String>,
        /// Sm scale: paper (|FFT| of env-unit actions per episode, the seed paper's numbers) or caps (2/N·|FFT| on [-1, 1], the CAPS code's).
        #[arg(long, value_enum, default_value_t = Convention::Paper)]
        sm_convention: Convention,
    },
    /// One sweep cell (used by `bench`): train a config into --out, which appears only when complete.
    #[command(hide = true)]
    Cell {
        #[arg(long)]
        config: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// List the registered tasks with their observation and action sizes.
    Tasks,
    /// Check runs, sweeps or a whole results tree against their manifests (the sha256 of every
    /// file a run wrote) and list what is damaged; exits with status 1 if anything is.
    Verify {
        /// Run directories, sweep directories, or any folder above them (e.g. results/).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// List only what is damaged or unfinished, not every verified run.
        #[arg(long)]
        quiet: bool,
    },
}

fn main() {
    // Rust ignores SIGPIPE, so `workbench methods | head` would panic on the closed pipe; with
    // the default action the process ends quietly, as other command-line tools do.
    // SAFETY: called first in main, before any thread or output exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    if let Err(e) = real_main() {
        // A cause whose text its wrapper already ends with (safetensors' I/O errors) once.
        let mut text = String::new();
        for cause in e.chain().map(|c| c.to_string()) {
            if !text.ends_with(&cause) {
                text = if text.is_empty() { cause } else { format!("{text}: {cause}") };
            }
        }
        eprintln!("error: {text}");
        if let Some(fault) = workbench::files::StorageFault::of(&e) {
            eprintln!("{}", fault.advice());
            std::process::exit(workbench::files::STORAGE_EXIT);
        }
        std::process::exit(1);
    }
}

fn real_main() -> Result<()> {
    // candle's own threads stay off: its matmuls and element-wise maps would run on the global
    // rayon pool and on a barrier pool pinned to the cores, competing with the env pool and the
    // learner's pool (`ppo.learner_threads`), and gemm's own threading changes the bits. Set
    // before any thread starts.
    for var in ["RAYON_NUM_THREADS", "CANDLE_NUM_THREADS"] {
        // SAFETY: single-threaded at this point.
        unsafe { std::env::set_var(var, "1") };
    }
    match Cli::parse().command {
        Command::Train(args) => train_cmd(args)?,
        Command::Eval { dir, episodes, json, sm_convention, set, inspect } => {
            if episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            let mut loaded = run::load(&dir)?;
            loaded.config.task = workbench::config::override_task(&loaded.config.task, &set)?;
            let summary = match open_inspector(&inspect, "workbench-eval")? {
                None => eval::evaluate(&loaded.policy, &loaded.config.task, loaded.config.seed, episodes)?,
                Some(mut ins) => {
                    set_convention(&mut ins, sm_convention);
                    inspect_loaded(&ins, &loaded, episodes)?
                }
            };
            print_summary(&summary, json, sm_convention);
        }
        Command::Deploy { dir, episodes, json, sm_convention, set, task_defaults, inspect } => {
            deploy_cmd(&dir, episodes, json, sm_convention, &set, task_defaults, &inspect)?
        }
        Command::View { dir, episodes, set, inspect } => {
            if episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            let mut loaded = run::load(&dir)?;
            loaded.config.task = workbench::config::override_task(&loaded.config.task, &set)?;
            let target = if inspect.rrd.is_none() { InspectArgs { rerun: true, rrd: None } } else { inspect };
            let ins = open_inspector(&target, "workbench-view")?.expect("a target is set");
            let summary = inspect_loaded(&ins, &loaded, episodes)?;
            print_summary(&summary, false, Convention::Paper);
        }
        Command::Export { dir, out, check, json } => export_cmd(&dir, &out, check, json)?,
        Command::Smoothness { csv, low, high, rate, json, sm_convention } => {
            smoothness_cmd(&csv, (&low, &high), rate, json, sm_convention)?
        }
        Command::Rollout { task, seed, actions, out } => rollout_cmd(&task, seed, &actions, &out)?,
        Command::Perf { task, iterations, n_envs, update_cost, methods: only, set } => {
            perf_cmd(&task, iterations, n_envs, update_cost, &only, &set)?
        }
        Command::Methods { family } => methods_cmd(family)?,
        Command::Bench(args) => bench_cmd(args)?,
        Command::Report { dirs, out, exclude, sm_convention } => {
            let out = match (out, dirs.as_slice()) {
                (Some(o), _) => o,
                (None, [one]) => one.clone(),
                (None, _) => bail!("several sweep directories: say where the report goes with --out DIR"),
            };
            let rep = workbench::publish::write_from(&dirs, &out, &exclude, sm_convention)?;
            println!("{}", rep.markdown());
            eprintln!("wrote report.md, results.csv, results.json and plots/ in {}", out.display());
        }
        Command::Cell { config, out } => {
            let text = std::fs::read_to_string(&config).with_context(|| format!("cannot read {}", config.display()))?;
            let cfg = TrainConfig::from_toml(&text, &config.display().to_string())?;
            bench::train_cell(&cfg, &out)?;
        }
        Command::Tasks => tasks_cmd()?,
        Command::Verify { dirs, quiet } => verify_cmd(&dirs, quiet)?,
    }
    Ok(())
}

/// `workbench deploy`: the held-out dynamics beside the nominal ones, written to `deploy.json`.
fn deploy_cmd(
    dir: &Path,
    episodes: usize,
    json: bool,
    sm_convention: Convention,
    set: &[String],
    task_defaults: bool,
    inspect: &InspectArgs,
) -> Result<()> {
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let loaded = run::load(dir)?;
    let base = match task_defaults {
        true => (workbench::deploy::deployment(&loaded.config.task)?.defaults)(),
        false => loaded.config.deploy.clone(),
    };
    // `task.*` items change the trained task (an eval-time action filter, ...); `deploy.*` the deployment.
    let (task_set, deploy_set): (Vec<String>, Vec<String>) =
        set.iter().cloned().partition(|item| item.trim_start().starts_with("task."));
    let cfg = workbench::config::override_deploy(&base, &deploy_set)?;
    let task = workbench::config::override_task(&loaded.config.task, &task_set)?;
    let (policy, trained, seed) = (&loaded.policy, &task, loaded.config.seed);
    let mut summary = workbench::deploy::evaluate(policy, trained, &cfg, seed, episodes)?;
    if let Some(mut ins) = open_inspector(inspect, "workbench-deploy")? {
        set_convention(&mut ins, sm_convention);
        let (task, eps) = workbench::deploy::run(policy, trained, &cfg, seed, episodes, true)?;
        summary.held_out = log_recorded(&ins, &task, &eps)?;
    }
    // Beside eval.json, where `report` finds it; not when the task was changed, whose figures
    // are not the run's.
    let path = dir.join(run::DEPLOY);
    if task_set.is_empty() {
        run::write_atomic(&path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
        workbench::manifest::add(dir, &[run::DEPLOY])?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("held-out dynamics:");
        print_summary(&summary.held_out, false, sm_convention);
        println!("the training dynamics, same seeds and length:");
        print_summary(&summary.nominal, false, sm_convention);
        match task_set.is_empty() {
            true => println!("written to {}", path.display()),
            false => println!("not written to {} (the task was changed with --set)", path.display()),
        }
    }
    Ok(())
}

/// `workbench verify`: every run and cell under `dirs`, each checked against its manifest.
fn verify_cmd(dirs: &[PathBuf], quiet: bool) -> Result<()> {
    use workbench::bench::{Found, verify_tree};
    let (mut counts, mut damaged) = ([0usize; 4], 0);
    for root in dirs {
        for (dir, found) in verify_tree(root)? {
            let (k, line) = match &found {
                Found::Verified => (0, format!("verified    {}", dir.display())),
                Found::Unverified => (1, format!("unverified  {}  (written before manifests)", dir.display())),
                Found::Unfinished => (2, format!("unfinished  {}", dir.display())),
                Found::Damaged(why) => (3, format!("DAMAGED     {}: {why}", dir.display())),
            };
            counts[k] += 1;
            damaged += usize::from(k == 3);
            if !quiet || k >= 2 {
                println!("{line}");
            }
        }
    }
    let [v, u, f, d] = counts;
    println!("{} runs: {v} verified, {u} unverified, {f} unfinished, {d} damaged", v + u + f + d);
    if damaged > 0 {
        bail!(
            "{damaged} damaged; run the same bench command to re-run damaged sweep cells, or train a damaged run again"
        );
    }
    Ok(())
}

/// `workbench export`: the ONNX file, checked with tract.
fn export_cmd(dir: &Path, out: &Path, check: usize, json: bool) -> Result<()> {
    let r = workbench::export::export(dir, out, check)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        let checked = match r.max_abs_error {
            Some(e) => format!("tract round trip on {} observations: max |Δ| = {e:.2e}", r.checked),
            None => "not checked (--check 0)".into(),
        };
        let norm = if r.obs_normalized { ", observation normaliser included" } else { "" };
        println!(
            "wrote {} ({} -> {}{norm}; {} nodes, {} bytes); {checked}",
            r.path.display(),
            r.obs_dim,
            r.act_dim,
            r.nodes,
            r.bytes
        );
    }
    Ok(())
}

/// `workbench perf`: the training loop against raw physics, or each method's update cost.
fn perf_cmd(
    task: &str,
    iterations: usize,
    n_envs: Option<usize>,
    update_cost: bool,
    only: &[String],
    set: &[String],
) -> Result<()> {
    let train = perf::preset_for(task, n_envs, set)?;
    if update_cost {
        let presets: Vec<&str> = if only.is_empty() {
            methods::method::PRESETS.iter().map(|p| p.0).collect()
        } else {
            only.iter().map(String::as_str).collect()
        };
        let report = perf::update_costs(&train, &presets, iterations.max(1))?;
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let report = perf::run(&train, iterations.max(1))?;
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

/// `workbench tasks`: the registry, a line per task.
fn tasks_cmd() -> Result<()> {
    println!("{:<10} {:>4} {:>4} {:>8} {:>6}  reference / summary", "task", "obs", "act", "dt [s]", "steps");
    for info in tasks::registry() {
        let spec = (info.make)(&tasks::TaskParams::named(info.name))?.spec().clone();
        println!(
            "{:<10} {:>4} {:>4} {:>8.4} {:>6}  {}: {}",
            info.name,
            spec.obs_dim(),
            spec.act_dim(),
            spec.control_dt,
            spec.max_episode_steps,
            info.reference,
            info.summary
        );
    }
    Ok(())
}

/// `workbench train`: a new run, or `--resume` of a killed one.
fn train_cmd(args: TrainArgs) -> Result<()> {
    let TrainArgs { task, method, seed, steps, out, resume, config, set, episodes, inspect } = args;
    if let Some(dir) = resume {
        if inspect.rerun || inspect.rrd.is_some() {
            bail!("--rerun/--rrd are not available with --resume; use `workbench view` on the finished run");
        }
        let summary = run::resume_with(&dir, &set, true)?;
        print_summary(&summary, false, Convention::Paper);
        return Ok(());
    }
    let out = out.context("--out is required")?;
    let mut overrides = Vec::new();
    let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
    if let Some(t) = task {
        overrides.push(format!("task={}", quoted(&t)));
    }
    if let Some(m) = method {
        overrides.push(format!("method={}", quoted(&m)));
    }
    if let Some(s) = seed {
        overrides.push(format!("seed={s}"));
    }
    if let Some(n) = steps {
        overrides.push(format!("total_timesteps={n}"));
    }
    if let Some(k) = episodes {
        overrides.push(format!("eval_episodes={k}"));
    }
    overrides.extend(set);
    let cfg = TrainConfig::resolve(config.as_deref(), &overrides)?;
    let summary = match open_inspector(&inspect, "workbench-train")? {
        None => run::train(&cfg, &out, true)?,
        Some(ins) => {
            let summary = train_inspected(&cfg, &out, &ins)?;
            inspect_episodes(&ins, &out, cfg.eval_episodes)?;
            summary
        }
    };
    print_summary(&summary, false, Convention::Paper);
    eprintln!("run written to {}", out.display());
    Ok(())
}

/// `workbench bench`: a sweep, locally or as a Slurm job array, then its report.
fn bench_cmd(args: BenchArgs) -> Result<()> {
    let BenchArgs {
        preset,
        sweep,
        out,
        jobs,
        tasks,
        methods,
        seeds,
        exclude,
        backend,
        wait,
        sbatch_args,
        sm_convention,
        inspect,
    } = args;
    let selection = bench::Selection { tasks, methods, seeds };
    let mut inspector = open_inspector(&inspect, "workbench-bench")?;
    if let Some(ins) = &mut inspector {
        set_convention(ins, sm_convention);
    }
    let sweep = match (preset, sweep) {
        (Some(p), None) => bench::preset(&p)?,
        (None, Some(f)) => bench::Sweep::from_file(&f)?,
        _ => bail!("give exactly one of --preset and --sweep"),
    };
    if backend == "slurm" {
        let opts = bench::SlurmOptions { wait, sbatch_args, selection: selection.clone() };
        let sub = bench::submit_slurm(&sweep, &out, &opts)?;
        match &sub.job_id {
            None => eprintln!("every cell of the sweep is finished; nothing to submit"),
            Some(id) => eprintln!("submitted job array {id}: {} cells ({})", sub.cells, sub.script.display()),
        }
        if wait || sub.job_id.is_none() {
            let rep = workbench::publish::write(&out, &exclude, sm_convention)?;
            println!("{}", rep.markdown());
            let unfinished =
                sweep.cells().iter().filter(|c| selection.admits(c) && !bench::is_complete(&c.dir(&out))).count();
            if unfinished > 0 {
                bail!("{unfinished} cells did not finish; see {}/logs", out.display());
            }
        } else {
            eprintln!("when it finishes: workbench report {}", out.display());
        }
        return Ok(());
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    selection.check(&sweep)?;
    let cells = sweep.cells().len();
    let picked = sweep.cells().iter().filter(|c| selection.admits(c)).count();
    if picked == cells {
        eprintln!("sweep: {cells} cells into {} ({jobs} at a time)", out.display());
    } else {
        eprintln!("sweep: {picked} of its {cells} cells into {} ({jobs} at a time)", out.display());
    }
    let outcome = bench::run(&sweep, &out, jobs, true, &selection)?;
    eprintln!(
        "{} cells done now, {} were already done, {} failed",
        outcome.completed,
        outcome.skipped,
        outcome.failed.len()
    );
    for (cell, e) in &outcome.failed {
        eprintln!("  failed: {}: {e}", cell.label());
    }
    if let Some(why) = &outcome.stopped {
        // The report is left as it was: it would need room too, and the sweep is not done.
        eprintln!("error: the sweep stopped starting cells, because {why}");
        eprintln!(
            "the {} finished cells are intact (`workbench verify {}` checks them); free some room or fix the folder, \
             then run the same command to go on",
            outcome.completed + outcome.skipped,
            out.display()
        );
        std::process::exit(workbench::files::STORAGE_EXIT);
    }
    let rep = workbench::publish::write(&out, &exclude, sm_convention)?;
    println!("{}", rep.markdown());
    if let Some(ins) = &inspector {
        inspect_sweep(ins, &out)?;
    }
    if !outcome.failed.is_empty() {
        bail!("{} cells failed; rerun the same command to retry them", outcome.failed.len());
    }
    Ok(())
}

#[cfg(feature = "rerun")]
type Inspector = workbench::inspect::Inspector;
#[cfg(not(feature = "rerun"))]
type Inspector = std::convert::Infallible;

#[cfg(feature = "rerun")]
fn set_convention(ins: &mut Inspector, convention: Convention) {
    ins.convention = convention;
}
#[cfg(not(feature = "rerun"))]
fn set_convention(ins: &mut Inspector, _: Convention) {
    match *ins {}
}

/// Every op of the learner allocates its output. With Pendulum's 64-wide nets glibc's malloc
/// and free were a fifth of training, and with LipsNet's Jacobian products of tens of MB glibc
/// mmapped and unmapped each one (4 s of system time in a 6 s update). mimalloc reuses both
/// from its per-thread pages: Pendulum trains in 0.83 of the time, and a LipsNet update has
/// 0.6 s of system time (results/perf/NOTES.md §9).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn open_inspector(args: &InspectArgs, app: &str) -> Result<Option<Inspector>> {
    #[cfg(feature = "rerun")]
    {
        if let Some(p) = &args.rrd {
            workbench::inspect::check_rrd_path(p)?;
        }
        workbench::inspect::Inspector::open(
            &workbench::inspect::Target { viewer: args.rerun, rrd: args.rrd.clone() },
            app,
        )
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = app;
        if args.rerun || args.rrd.is_some() {
            bail!(
                "this workbench was built without the `rerun` feature; rebuild with default features for --rerun/--rrd"
            );
        }
        Ok(None)
    }
}

/// Train with live per-iteration scalars, plus one deterministic evaluation episode each
/// iteration for its return and Sm (on evaluation seeds, so training is unaffected).
fn train_inspected(cfg: &TrainConfig, out: &Path, ins: &Inspector) -> Result<eval::EvalSummary> {
    #[cfg(feature = "rerun")]
    {
        run::train_observed(cfg, out, true, &mut |t, m| {
            let probe = eval::evaluate(&t.policy, &cfg.task, cfg.seed, 1)?;
            ins.training(m, &[("eval_return".into(), probe.return_mean), ("eval_sm".into(), probe.sm_mean)])
        })
    }
    #[cfg(not(feature = "rerun"))]
    match *ins {}
}

/// Log `episodes` evaluation episodes of the run in `dir`.
fn inspect_episodes(ins: &Inspector, dir: &Path, episodes: usize) -> Result<eval::EvalSummary> {
    inspect_loaded(ins, &run::load(dir)?, episodes)
}

fn inspect_loaded(ins: &Inspector, loaded: &run::LoadedRun, episodes: usize) -> Result<eval::EvalSummary> {
    #[cfg(feature = "rerun")]
    {
        ins.episodes(&loaded.policy, &loaded.config.task, loaded.config.seed, episodes)
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = (loaded, episodes);
        match *ins {}
    }
}

fn log_recorded(ins: &Inspector, task: &tasks::TaskParams, eps: &[eval::Episode]) -> Result<eval::EvalSummary> {
    #[cfg(feature = "rerun")]
    {
        ins.log_episodes(task, eps, 0)
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = (task, eps);
        match *ins {}
    }
}

/// Log a finished sweep: each cell's training curve (`train/<task>/<method>/s<seed>/...`), then
/// two evaluation episodes of each cell, numbered on across cells in report order.
fn inspect_sweep(ins: &Inspector, out: &Path) -> Result<()> {
    #[cfg(feature = "rerun")]
    {
        let (cells, _) = report::collect(out)?;
        for (i, c) in cells.iter().enumerate() {
            eprintln!("logging {} {} s{} (episodes {} and {})", c.task, c.method, c.seed, 2 * i, 2 * i + 1);
            ins.training_history(&format!("{}/{}/s{}", c.task, c.method, c.seed), &c.dir.join(run::METRICS))?;
            let loaded = run::load(&c.dir)?;
            ins.episodes_from(&loaded.policy, &loaded.config.task, c.seed, 2, 2 * i)?;
        }
        ins.flush()
    }
    #[cfg(not(feature = "rerun"))]
    match *ins {}
}

fn methods_cmd(family: methods::Family) -> Result<()> {
    use methods::{Architecture, MethodParams, Regularizer, method::PRESETS};
    let params = MethodParams::paper(family);
    let section = |name: &str| -> Result<String> {
        let table = toml::Value::try_from(&params)?;
        let part = table.get(name).cloned().unwrap_or(toml::Value::Table(Default::default()));
        Ok(toml::to_string(&part)?.trim_end().replace('\n', "; "))
    };
    println!("Paper hyperparameters, {family:?} column (override with --set params.<part>.<field>=...):\n");
    println!("architectures:");
    for a in Architecture::ALL {
        println!("  {:<14} [params.{}] {}", a.name(), a.name(), section(a.name())?);
    }
    println!("regularizers:");
    for r in Regularizer::all() {
        if r == Regularizer::NONE {
            println!("  {:<14} (no regulariser)", r.name());
        } else {
            println!("  {:<14} [params.{}] {}", r.name(), r.name(), section(r.name())?);
        }
    }
    println!("presets (the paper's eight; any ARCHITECTURE+REGULARIZER also works, e.g. local_sn+caps):");
    for (name, a, r) in PRESETS {
        println!("  {:<14} = {}+{}", name, a.name(), r.name());
    }
    println!(
        "\nnote: the paper prints L2C2 lambda_lower = 0.0 for Gymnasium, which disables L2C2 under every public\n\
         formula; the preset uses 0.01 (the paper's value elsewhere). --set params.l2c2.lambda_lower=0.0 restores\n\
         the literal table and warns."
    );
    Ok(())
}

fn print_summary(s: &eval::EvalSummary, json: bool, convention: Convention) {
    if json {
        println!("{}", serde_json::to_string_pretty(s).expect("summary serialises"));
    } else {
        let (sm, sd) = s.sm(convention);
        let counted = match convention {
            Convention::Paper => format!("Sm over {} episodes, each at its own length", s.sm_episodes),
            Convention::Caps => format!("Sm over {} episodes cut to length {}", s.sm_caps_episodes, s.median_length),
        };
        println!("task {}  episodes {}  ({counted})", s.task, s.episodes);
        println!("return {:.3} ± {:.3}", s.return_mean, s.return_std);
        println!("Sm     {} ± {}  ({} convention)", display::sig(sm, 4), display::sig(sd, 3), convention.name());
        if s.saturation.is_finite() {
            println!("clip   {:.1} % of action entries on a bound (near 100 %: bang-bang)", 100.0 * s.saturation);
        }
    }
}

/// Parse "-1" or "-1,-2,..." into `dims` bounds.
fn bounds(text: &str, dims: usize, flag: &str) -> Result<Vec<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().with_context(|| format!("{flag}: '{v}' is not a number")))
        .collect::<Result<_>>()?;
    match values.len() {
        1 => Ok(vec![values[0]; dims]),
        n if n == dims => Ok(values),
        n => bail!("{flag} has {n} values; give one, or one per column ({dims})"),
    }
}

fn smoothness_cmd(csv: &Path, (low, high): (&str, &str), rate: f64, json: bool, convention: Convention) -> Result<()> {
    if !(rate > 0.0 && rate.is_finite()) {
        bail!("--rate must be a positive number of Hz");
    }
    let table = csvio::read_numeric(csv, None)?;
    let dims = table.header.len();
    let (low, high) = (bounds(low, dims, "--low")?, bounds(high, dims, "--high")?);
    if let Some(j) = (0..dims).find(|&j| high[j] <= low[j]) {
        bail!("column {} ('{}'): --high must be above --low", j + 1, table.header[j]);
    }
    if table.rows.len() < 4 {
        bail!("{}: {} rows is too short for a spectrum (need at least 4)", csv.display(), table.rows.len());
    }
    let (lo32, hi32): (Vec<f32>, Vec<f32>) =
        (low.iter().map(|v| *v as f32).collect(), high.iter().map(|v| *v as f32).collect());
    // Actions outside the bounds are clipped, as evaluation clips the policy mean.
    let applied: smoothness::Trajectory =
        table.rows.iter().map(|r| r.iter().enumerate().map(|(j, v)| v.clamp(low[j], high[j])).collect()).collect();
    let signal =
        |c: Convention| -> smoothness::Trajectory { applied.iter().map(|row| c.signal(row, &lo32, &hi32)).collect() };
    let per_dim = |c: Convention| -> Vec<f64> {
        c.spectra(&signal(c)).iter().map(|s| smoothness::smoothness_of_spectrum(s)).collect()
    };
    if json {
        let entry = |c: Convention| {
            let d = per_dim(c);
            serde_json::json!({ "sm": d.iter().sum::<f64>() / d.len() as f64, "per_dimension": d })
        };
        let out = serde_json::json!({
            "steps": applied.len(),
            "dimensions": table.header,
            "paper": entry(Convention::Paper),
            "caps": entry(Convention::Caps),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let spectra = convention.spectra(&signal(convention));
    let freqs = smoothness::bin_frequencies(spectra[0].len(), rate);
    println!("{} steps, {} dimensions, rate {rate} Hz, {} convention", applied.len(), dims, convention.name());
    for (j, spec) in spectra.iter().enumerate() {
        let sm = smoothness::smoothness_of_spectrum(spec);
        let peak = (1..spec.len()).max_by(|a, b| spec[*a].total_cmp(&spec[*b])).unwrap_or(0);
        println!(
            "{:<12} Sm {}  peak {:.3} Hz (amplitude {})",
            table.header[j],
            display::sig(sm, 6),
            freqs[peak],
            display::sig(spec[peak], 4)
        );
    }
    println!("Sm {}", display::sig(convention.smoothness(&signal(convention)), 6));
    Ok(())
}

fn rollout_cmd(task_name: &str, seed: u64, actions: &Path, out: &Path) -> Result<()> {
    let mut task = tasks::make(task_name)?;
    let spec = task.spec().clone();
    let table = csvio::read_numeric(actions, Some(spec.act_dim()))?;
    let mut obs = task.reset_obs(Some(seed));
    let header: Vec<String> = std::iter::once("step".to_string())
        .chain((0..spec.obs_dim()).map(|i| format!("obs_{i}")))
        .chain(["reward", "terminated", "truncated"].map(String::from))
        .collect();
    let mut text = header.join(",") + "\n";
    let row = |t: usize, obs: &[f32], r: f64, te: bool, tr: bool| -> String {
        let cells: Vec<String> = obs.iter().map(|o| o.to_string()).collect();
        format!("{t},{},{r},{},{}\n", cells.join(","), te as u8, tr as u8)
    };
    text += &row(0, &obs, 0.0, false, false);
    for (t, a) in table.rows.iter().enumerate() {
        let action: Vec<f32> = a.iter().map(|v| *v as f32).collect();
        let r = task.step(&action, &mut obs);
        text += &row(t + 1, &obs, r.reward, r.terminated, r.truncated);
        if r.done() {
            break;
        }
    }
    run::write_atomic(out, text.as_bytes())?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
