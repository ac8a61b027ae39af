//! Sweeps: methods × tasks × seeds, each cell one isolated training run.
//!
//! A sweep directory holds `sweep.toml` (the resolved sweep) and `cells/<task>/<method>/s<seed>/`
//! run directories. A cell is trained by a child `workbench cell` process into
//! `s<seed>.partial`, which is renamed into place only when training, evaluation and
//! deployment are complete, so a cell directory that exists is a finished result. Running a
//! sweep again skips finished cells and resumes the rest from their last checkpoints; runs are
//! deterministic per seed, so an interrupted and resumed sweep gives exactly the numbers of an
//! uninterrupted one.

use crate::config::TrainConfig;
use anyhow::{Context, Result, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A sweep file (TOML). Every cell gets `set` applied as `--set` overrides.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub methods: Vec<String>,
    pub tasks: Vec<String>,
    /// Seeds to run, e.g. `[0, 1, 2]`.
    pub seeds: Vec<u64>,
    /// Training steps per task; a task without an entry uses the paper's budget.
    #[serde(default)]
    pub budgets: BTreeMap<String, usize>,
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
    /// Config overrides for every cell (`"ppo.n_steps=1024"`, ...).
    #[serde(default)]
    pub set: Vec<String>,
    /// `[grid]`: axes over any config key, e.g. `"params.caps.lambda_t" = [0.01, 0.1, 1.0]`.
    /// Each method gets the Cartesian product of the axes that concern it (see
    /// [`Sweep::points`]), applied after `set`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    /// `[task_set]`: overrides for one task's cells only, after `set`, e.g.
    /// `shadow_hand = ["task.goal_rotation=\"z\""]`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub task_set: BTreeMap<String, Vec<String>>,
    /// `[filters]`: low-pass action filters beside the methods.
    #[serde(default, skip_serializing_if = "Filters::is_empty")]
    pub filters: Filters,
}

/// A sweep's action filters (`tasks::action_filter`), e.g.
/// `[filters] methods = ["vanilla"]`, `eval = [{ kind = "ema", alpha = 0.2 }]`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Filters {
    /// The methods whose cells get the filters; empty: every method of the sweep.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub methods: Vec<String>,
    /// At evaluation and deployment only: for each trained cell and filter, a cell
    /// `<variant>+<filter>` evaluated from that cell's weights, not trained.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub eval: Vec<tasks::action_filter::FilterSpec>,
    /// In the training loop too: a trained cell `<variant>+trained-<filter>` per filter.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub train: Vec<tasks::action_filter::FilterSpec>,
}

impl Filters {
    fn is_empty(&self) -> bool {
        self.eval.is_empty() && self.train.is_empty()
    }

    fn applies_to(&self, method: &str) -> bool {
        self.methods.is_empty() || self.methods.iter().any(|m| m == method)
    }
}

/// The grid key that carries a train-time filter in a cell's point.
pub const FILTER_AXIS: &str = "task.action_filter";

/// A cell evaluated with an action filter from another cell's weights.
#[derive(Debug, Clone)]
pub struct FilterCell {
    pub base: Cell,
    pub filter: tasks::action_filter::FilterSpec,
}

impl FilterCell {
    /// `vanilla+ema(0.2)`; with a grid point, the filter joins the method:
    /// `vanilla+ema(0.2)@ppo.ent_coef=0.0`.
    pub fn variant(&self) -> String {
        let base = self.base.variant();
        match base.split_once(POINT_SEPARATOR) {
            Some((method, point)) => format!("{method}+{}{POINT_SEPARATOR}{point}", self.filter.label()),
            None => format!("{base}+{}", self.filter.label()),
        }
    }

    pub fn dir(&self, sweep_dir: &Path) -> PathBuf {
        sweep_dir.join("cells").join(&self.base.task).join(self.variant()).join(format!("s{}", self.base.seed))
    }

    pub fn label(&self) -> String {
        format!("{} {} s{}", self.base.task, self.variant(), self.base.seed)
    }
}

fn default_eval_episodes() -> usize {
    10
}

/// The paper's eight methods.
pub const PAPER_METHODS: [&str; 8] =
    ["vanilla", "caps", "l2c2", "local_sn", "liu_lipschitz", "lipsnet", "lipsnet_caps", "lipsnet_l2c2"];

/// The quadruped tasks.
pub const QUADRUPED_TASKS: [&str; 3] = ["velocity", "handstand", "imitation"];

/// Steps per quadruped task in `robotics_quick`. On 2 cores Vanilla trains its [512, 256, 128]
/// nets at ~5 k env steps/s and LipsNet+L2C2 at ~0.5 k (its Jacobian norm), so the six cells
/// take about 3 · 250 k · (1/5000 + 1/500) s ≈ 28 min.
pub const ROBOTICS_QUICK_STEPS: usize = 250_000;

/// `robotics`' tasks and budgets: each the budget at which Vanilla meets the task's acceptance
/// in `results/<task>/` (velocity 5 M; handstand from the hind legs 2.4 M; imitation and the
/// hand's `rotate_z` at their committed runs' steps). Velocity runs last: which of its seeds
/// walk under the rsl_rl schedule is still being settled (results/robotics/NOTES.md), and its
/// cells do not depend on the other tasks'.
pub const ROBOTICS_BUDGETS: [(&str, usize); 4] =
    [("handstand", 2_400_000), ("imitation", 1_413_120), ("shadow_hand", 4_669_440), ("velocity", 5_000_000)];

/// The command ranges of `results/velocity/train.toml`, where Vanilla walks at 5 M steps; the
/// task's defaults (legged_gym's ±1 m/s in x and y, ±1 rad/s) are not learnt in that budget (the
/// first robotics sweep's Vanilla cell fell in every episode at 2 M steps with them).
pub const VELOCITY_ACCEPTED_COMMANDS: [&str; 3] = [
    "task.commands.lin_vel_x=[0.0, 1.0]",
    "task.commands.lin_vel_y=[0.0, 0.0]",
    "task.commands.ang_vel_yaw=[-0.5, 0.5]",
];

/// Named sweeps. `quick`: Pendulum, the eight methods, two seeds, the paper's 150k steps
/// (about 5 minutes on 2 cores). `gymnasium`: every Gymnasium-family task (Pendulum, Reacher,
/// Ant, Lunar), the eight methods, three seeds, the paper's budgets and 100 evaluation
/// episodes per seed (the protocol of `results/gymnasium/`; a few hours on 2 cores). `robotics_quick`: the quadruped tasks, Vanilla and
/// LipsNet+L2C2, one seed, [`ROBOTICS_QUICK_STEPS`] each (about half an hour on 2 cores), each cell
/// deployed too. `robotics`: the eight methods on the robot tasks at [`ROBOTICS_BUDGETS`], DR
/// on, velocity at [`VELOCITY_ACCEPTED_COMMANDS`], the hand on `rotate_z`, seeds 0 and 1 (every cell of seed 0 runs first), each deployed.
/// `pareto_quick`: Pendulum, Vanilla and the four regularised methods at five
/// weights each (`[grid]`, [`pareto_quick_grid`]), two seeds, 150k steps: the Pareto fronts of
/// `report`. `paper`: every registered task at the paper's budgets, 9 seeds.
pub fn preset(name: &str) -> Result<Sweep> {
    let methods = PAPER_METHODS.iter().map(|m| m.to_string()).collect();
    match name {
        "quick" => Ok(Sweep {
            methods,
            tasks: vec!["pendulum".into()],
            seeds: vec![0, 1],
            budgets: BTreeMap::new(),
            eval_episodes: 20,
            set: Vec::new(),
            grid: BTreeMap::new(),
            task_set: BTreeMap::new(),
            filters: Filters::default(),
        }),
        "gymnasium" => Ok(Sweep {
            methods,
            tasks: tasks::registry()
                .iter()
                .filter(|t| t.family == methods::Family::Gymnasium.name())
                .map(|t| t.name.to_string())
                .collect(),
            seeds: vec![0, 1, 2],
            budgets: BTreeMap::new(),
            eval_episodes: 100,
            set: Vec::new(),
            grid: BTreeMap::new(),
            task_set: BTreeMap::new(),
            filters: Filters::default(),
        }),
        "robotics_quick" => Ok(Sweep {
            methods: vec!["vanilla".into(), "lipsnet_l2c2".into()],
            tasks: QUADRUPED_TASKS.map(String::from).to_vec(),
            seeds: vec![0],
            budgets: QUADRUPED_TASKS.iter().map(|t| (t.to_string(), ROBOTICS_QUICK_STEPS)).collect(),
            eval_episodes: 20,
            set: Vec::new(),
            grid: BTreeMap::new(),
            task_set: BTreeMap::new(),
            filters: Filters::default(),
        }),
        "robotics" => Ok(Sweep {
            methods,
            tasks: ROBOTICS_BUDGETS.iter().map(|(t, _)| t.to_string()).collect(),
            seeds: vec![0, 1],
            budgets: ROBOTICS_BUDGETS.iter().map(|(t, n)| (t.to_string(), *n)).collect(),
            eval_episodes: 20,
            set: Vec::new(),
            grid: BTreeMap::new(),
            task_set: BTreeMap::from([
                ("velocity".to_string(), VELOCITY_ACCEPTED_COMMANDS.map(String::from).to_vec()),
                ("shadow_hand".to_string(), vec!["task.goal_rotation=\"z\"".into(), "task.goal_range=0.25".into()]),
            ]),
            filters: Filters::default(),
        }),
        "pareto_quick" => Ok(Sweep {
            methods: ["vanilla", "caps", "l2c2", "lipsnet_caps", "lipsnet_l2c2"].map(String::from).to_vec(),
            tasks: vec!["pendulum".into()],
            seeds: vec![0, 1],
            budgets: BTreeMap::new(),
            eval_episodes: 20,
            set: Vec::new(),
            grid: pareto_quick_grid(),
            task_set: BTreeMap::new(),
            filters: Filters::default(),
        }),
        "paper" => Ok(Sweep {
            methods,
            tasks: tasks::registry().iter().map(|t| t.name.to_string()).collect(),
            seeds: (0..9).collect(),
            budgets: BTreeMap::new(),
            // The paper evaluates 1000 episodes per seed for the Gymnasium tasks.
            eval_episodes: 1000,
            set: Vec::new(),
            grid: BTreeMap::new(),
            task_set: BTreeMap::new(),
            filters: Filters::default(),
        }),
        other => {
            bail!(
                "unknown sweep preset '{other}'; presets: quick, gymnasium, robotics_quick, robotics, pareto_quick, paper"
            )
        }
    }
}

/// `pareto_quick`'s axes: five weights of each regulariser's main term, a decade either side of
/// the paper's Gymnasium value (CAPS λ_T 0.1, L2C2 λ_upper 1; docs/methods.md §9).
fn pareto_quick_grid() -> BTreeMap<String, Vec<toml::Value>> {
    let axis = |values: [f64; 5]| values.map(toml::Value::Float).to_vec();
    BTreeMap::from([
        ("params.caps.lambda_t".to_string(), axis([0.01, 0.03, 0.1, 0.3, 1.0])),
        ("params.l2c2.lambda_upper".to_string(), axis([0.1, 0.3, 1.0, 3.0, 10.0])),
    ])
}

/// The 1-based line of the first occurrence of `needle` in `text`, for error messages;
/// a needle `key:NAME` finds the line that assigns `NAME = ...`.
fn line_of(text: &str, needle: &str) -> Option<usize> {
    let found = match needle.strip_prefix("key:") {
        Some(key) => text
            .lines()
            .position(|l| l.trim_start().strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('='))),
        None => text.lines().position(|l| l.contains(needle)),
    };
    found.map(|i| i + 1)
}

/// One cell of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Cell {
    pub task: String,
    pub method: String,
    /// The cell's grid point: `(key, value as TOML)` per axis that concerns its method, in key
    /// order; empty without a grid.
    pub point: Vec<(String, String)>,
    pub seed: u64,
}

/// Separates a method from its grid point in a cell's directory name: `caps@caps.lambda_t=0.1`.
pub const POINT_SEPARATOR: char = '@';

impl Cell {
    pub fn dir(&self, sweep_dir: &Path) -> PathBuf {
        sweep_dir.join("cells").join(&self.task).join(self.variant()).join(format!("s{}", self.seed))
    }

    /// The method with its grid point, as the report's rows name it: `caps@caps.lambda_t=0.1`
    /// (keys lose their `params.` prefix; several axes are joined by `,`).
    pub fn variant(&self) -> String {
        // A train-time filter is named after the method (`vanilla+trained-ema(0.2)`), not as a point.
        let filter = self.point.iter().find(|(k, _)| k == FILTER_AXIS);
        let method = match filter.and_then(|(_, v)| tasks::action_filter::FilterSpec::from_toml(v)) {
            Some(f) => format!("{}+trained-{}", self.method, f.label()),
            None => self.method.clone(),
        };
        let point: Vec<String> = self
            .point
            .iter()
            .filter(|(k, _)| k != FILTER_AXIS)
            .map(|(k, v)| format!("{}={}", k.strip_prefix("params.").unwrap_or(k), v.trim_matches('"')))
            .collect();
        if point.is_empty() {
            return method;
        }
        let name = format!("{method}{POINT_SEPARATOR}{}", point.join(","));
        name.chars().map(|c| if c == '/' || c.is_whitespace() { '_' } else { c }).collect()
    }

    pub fn label(&self) -> String {
        format!("{} {} s{}", self.task, self.variant(), self.seed)
    }
}

/// Split a report row's method into the method and its grid point (`caps@caps.lambda_t=0.1` →
/// `caps`, `[("caps.lambda_t", "0.1")]`).
pub fn split_variant(variant: &str) -> (&str, Vec<(&str, &str)>) {
    match variant.split_once(POINT_SEPARATOR) {
        None => (variant, Vec::new()),
        Some((method, point)) => (method, point.split(',').filter_map(|kv| kv.split_once('=')).collect()),
    }
}

impl Sweep {
    /// Parse and validate a sweep file; errors name the offending line.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read sweep file {}", path.display()))?;
        let name = path.display().to_string();
        let sweep: Sweep =
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("{name}: {}", e.to_string().trim_end()))?;
        sweep.validate(&|needle| line_of(&text, needle).map(|l| format!("{name} line {l}")).unwrap_or(name.clone()))?;
        Ok(sweep)
    }

    /// Check every cell's configuration before anything runs. `at(value)` locates a value
    /// for the message.
    pub fn validate(&self, at: &dyn Fn(&str) -> String) -> Result<()> {
        for (field, len) in [("methods", self.methods.len()), ("tasks", self.tasks.len()), ("seeds", self.seeds.len())]
        {
            if len == 0 {
                bail!("{}: `{field}` is empty", at(&format!("key:{field}")));
            }
        }
        let mut seen = BTreeSet::new();
        for (field, list) in [("methods", &self.methods), ("tasks", &self.tasks)] {
            for v in list {
                if !seen.insert((field, v.clone())) {
                    bail!("{}: '{v}' appears twice in `{field}` (duplicate cells)", at(&format!("\"{v}\"")));
                }
            }
        }
        let mut seeds = BTreeSet::new();
        for s in &self.seeds {
            if !seeds.insert(*s) {
                bail!("{}: seed {s} appears twice (duplicate cells)", at("key:seeds"));
            }
        }
        for (task, steps) in &self.budgets {
            let here = at(&format!("key:{task}"));
            if !self.tasks.contains(task) {
                bail!("{here}: budget for '{task}', which is not in `tasks`");
            }
            if *steps == 0 {
                bail!("{here}: the budget of '{task}' is 0; give a positive number of steps");
            }
        }
        for task in self.task_set.keys() {
            if !self.tasks.contains(task) {
                bail!("{}: task_set for '{task}', which is not in `tasks`", at(&format!("key:{task}")));
            }
        }
        if self.eval_episodes == 0 {
            bail!("{}: eval_episodes must be at least 1", at("key:eval_episodes"));
        }
        for task in &self.tasks {
            tasks::registry::info(task).map_err(|e| anyhow::anyhow!("{}: {e}", at(&format!("\"{task}\""))))?;
        }
        for method in &self.methods {
            methods::method::parse(method).map_err(|e| anyhow::anyhow!("{}: {e}", at(&format!("\"{method}\""))))?;
        }
        for (key, values) in &self.grid {
            let here = at(&format!("\"{key}\""));
            if values.is_empty() {
                bail!("{here}: the grid axis '{key}' has no values");
            }
            let texts: BTreeSet<String> = values.iter().map(|v| v.to_string()).collect();
            if texts.len() != values.len() {
                bail!("{here}: the grid axis '{key}' repeats a value (duplicate cells)");
            }
            let Some(method) = self.methods.iter().find(|m| axis_concerns(key, m)) else {
                bail!(
                    "{here}: the grid axis '{key}' concerns none of the methods: a `params.<part>.` key applies \
                     to the methods whose architecture or regulariser is <part> (e.g. params.caps. to caps, \
                     lipsnet_caps)"
                );
            };
            for v in values {
                let probe = Cell {
                    task: self.tasks[0].clone(),
                    method: method.clone(),
                    point: vec![(key.clone(), v.to_string())],
                    seed: self.seeds[0],
                };
                self.cell_config(&probe).map_err(|e| anyhow::anyhow!("{here}: grid axis '{key}' = {v}: {e:#}"))?;
            }
        }
        for m in &self.filters.methods {
            if !self.methods.contains(m) {
                bail!("{}: filters.methods names '{m}', which is not in `methods`", at(&format!("\"{m}\"")));
            }
        }
        for cell in self.cells() {
            self.cell_config(&cell).map_err(|e| anyhow::anyhow!("{}: {e:#}", at("key:set")))?;
        }
        // Each eval-time filter must suit each task's control rate: once per task and filter.
        let mut checked = BTreeSet::new();
        for f in self.filter_cells() {
            if !checked.insert((f.base.task.clone(), f.filter.label())) {
                continue;
            }
            let mut task = self.cell_config(&f.base)?.task;
            task.options.insert(tasks::action_filter::OPTION.into(), toml::Value::try_from(&f.filter)?);
            tasks::make_with(&task)
                .map_err(|e| anyhow::anyhow!("{}: filters.eval {}: {e}", at("[filters]"), f.filter.label()))?;
        }
        Ok(())
    }

    /// The grid points of `method`: the Cartesian product of the axes that concern it, in key
    /// order with the last axis varying fastest; one empty point when none does.
    pub fn points(&self, method: &str) -> Vec<Vec<(String, String)>> {
        let mut points = vec![Vec::new()];
        for (key, values) in self.grid.iter().filter(|(k, _)| axis_concerns(k, method)) {
            points = points
                .into_iter()
                .flat_map(|p| {
                    values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((key.clone(), v.to_string()));
                        q
                    })
                })
                .collect();
        }
        points
    }

    /// Tasks × methods × grid points × seeds, in that nesting.
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        for task in &self.tasks {
            for method in &self.methods {
                for base in self.points(method) {
                    let filtered = self.filters.train.iter().filter(|_| self.filters.applies_to(method)).map(|f| {
                        let mut p = base.clone();
                        p.push((FILTER_AXIS.to_string(), f.to_toml()));
                        p
                    });
                    for point in std::iter::once(base.clone()).chain(filtered) {
                        for seed in &self.seeds {
                            cells.push(Cell {
                                task: task.clone(),
                                method: method.clone(),
                                point: point.clone(),
                                seed: *seed,
                            });
                        }
                    }
                }
            }
        }
        cells
    }

    /// The eval-time filter cells: every trained cell without a filter of the filters'
    /// methods, with each `filters.eval` filter.
    pub fn filter_cells(&self) -> Vec<FilterCell> {
        let bases = self
            .cells()
            .into_iter()
            .filter(|c| self.filters.applies_to(&c.method) && !c.point.iter().any(|(k, _)| k == FILTER_AXIS));
        bases
            .flat_map(|b| self.filters.eval.iter().map(move |f| FilterCell { base: b.clone(), filter: f.clone() }))
            .collect()
    }

    pub fn budget(&self, task: &str) -> usize {
        self.budgets.get(task).copied().unwrap_or_else(|| tasks::registry::info(task).map_or(1, |i| i.paper_steps))
    }

    /// The full training configuration of a cell.
    pub fn cell_config(&self, cell: &Cell) -> Result<TrainConfig> {
        let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
        let mut overrides = vec![
            format!("task={}", quoted(&cell.task)),
            format!("method={}", quoted(&cell.method)),
            format!("seed={}", cell.seed),
            format!("total_timesteps={}", self.budget(&cell.task)),
            format!("eval_episodes={}", self.eval_episodes),
        ];
        overrides.extend(self.set.iter().cloned());
        overrides.extend(self.task_set.get(&cell.task).into_iter().flatten().cloned());
        overrides.extend(cell.point.iter().map(|(k, v)| format!("{k}={v}")));
        TrainConfig::resolve(None, &overrides)
    }
}

/// Whether a grid axis applies to `method`: a `params.<part>.` key to the methods whose
/// architecture or regulariser is `<part>` (a CAPS weight means nothing to L2C2), any other key
/// to every method.
pub fn axis_concerns(key: &str, method: &str) -> bool {
    let Some(part) = key.strip_prefix("params.").and_then(|k| k.split('.').next()) else { return true };
    match methods::method::parse(method) {
        Ok((arch, reg)) => arch.name() == part || reg.name() == part,
        Err(_) => false,
    }
}

/// Which of a sweep's cells one `bench` invocation runs (`--tasks`, `--methods`, `--seeds`); an
/// empty list takes them all. The sweep stays whole: its `sweep.toml`, its report and a later
/// run of the whole sweep see every cell, so a slice can run ahead (the short cells of one task
/// while a long one waits) without forking the sweep.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    pub tasks: Vec<String>,
    pub methods: Vec<String>,
    pub seeds: Vec<u64>,
}

impl Selection {
    /// Every named task, method and seed must be one of the sweep's: a typo would select nothing.
    pub fn check(&self, sweep: &Sweep) -> Result<()> {
        fn each<T: PartialEq + std::fmt::Display>(flag: &str, picked: &[T], all: &[T]) -> Result<()> {
            if let Some(p) = picked.iter().find(|p| !all.contains(p)) {
                let all: Vec<String> = all.iter().map(T::to_string).collect();
                bail!("{flag} {p}: not in the sweep, whose {} are {}", &flag[2..], all.join(", "));
            }
            Ok(())
        }
        each("--tasks", &self.tasks, &sweep.tasks)?;
        each("--methods", &self.methods, &sweep.methods)?;
        each("--seeds", &self.seeds, &sweep.seeds)
    }

    pub fn admits(&self, cell: &Cell) -> bool {
        (self.tasks.is_empty() || self.tasks.contains(&cell.task))
            && (self.methods.is_empty() || self.methods.contains(&cell.method))
            && (self.seeds.is_empty() || self.seeds.contains(&cell.seed))
    }
}

/// What happened to the cells of one `bench` invocation.
#[derive(Debug, Default)]
pub struct BenchOutcome {
    pub skipped: usize,
    pub completed: usize,
    pub failed: Vec<(Cell, String)>,
    /// Why the sweep stopped starting cells: a cell, or `bench` itself, could not write (a
    /// full disk, a read-only folder, no permission). The cells it had not run are left as
    /// they were, and no report is written.
    pub stopped: Option<String>,
}

/// A cell that stopped on a [`crate::files::StorageFault`] rather than failed.
#[derive(Debug)]
struct StorageStop(String);

impl std::fmt::Display for StorageStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for StorageStop {}

/// Run every unfinished cell that `selection` admits with `jobs` child processes at a time.
pub fn run(sweep: &Sweep, dir: &Path, jobs: usize, show_progress: bool, selection: &Selection) -> Result<BenchOutcome> {
    selection.check(sweep)?;
    // Each cell steps its envs on its share of the cores, so `jobs` cells do not oversubscribe.
    let cores_per_cell = (tasks::vec_env::cores() / jobs.max(1)).max(1);
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    record_sweep(sweep, dir)?;
    let cells = sweep.cells();
    remove_stale_partials(&cells, dir);
    let cells: Vec<Cell> = cells.into_iter().filter(|c| selection.admits(c)).collect();
    let (done, mut todo): (Vec<Cell>, Vec<Cell>) = cells.into_iter().partition(|c| is_complete(&c.dir(dir)));
    for cell in todo.iter().filter(|c| c.dir(dir).exists()) {
        eprintln!("{}: damaged ({}); running it again", cell.label(), cell_status(&cell.dir(dir)).describe());
    }
    // Every cell of the first seed before any of the next: an unfinished sweep then has whole
    // seeds of the table.
    todo.sort_by_key(|c| c.seed);
    // Bars on a terminal; in a log or a Slurm output file, where bars are hidden, plain lines.
    let plain = show_progress && !std::io::stderr().is_terminal();
    let multi = if show_progress && !plain {
        MultiProgress::new()
    } else {
        MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden())
    };
    let total_cells = done.len() + todo.len();
    let started_cells = std::sync::atomic::AtomicUsize::new(done.len());
    let overall = multi.add(ProgressBar::new((done.len() + todo.len()) as u64));
    overall.set_style(
        ProgressStyle::with_template("sweep [{elapsed_precise}] {wide_bar} {pos}/{len} cells {msg}").expect("template"),
    );
    overall.set_position(done.len() as u64);
    let queue = Mutex::new(todo.into_iter());
    let stop = std::sync::atomic::AtomicBool::new(false);
    let outcome = Mutex::new(BenchOutcome { skipped: done.len(), ..Default::default() });
    let exe = std::env::current_exe().context("cannot locate the workbench executable")?;
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| {
                loop {
                    if stop.load(std::sync::atomic::Ordering::SeqCst) {
                        break;
                    }
                    let Some(cell) = queue.lock().expect("queue").next() else { break };
                    let line = multi.insert_before(&overall, ProgressBar::new_spinner());
                    line.set_style(
                        ProgressStyle::with_template("  {spinner} {prefix:<32} {elapsed:>5} {msg}").expect("template"),
                    );
                    line.set_prefix(cell.label());
                    line.set_message("training");
                    line.enable_steady_tick(Duration::from_millis(250));
                    let n = started_cells.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                    let budget = sweep.cell_config(&cell).map_or(sweep.budget(&cell.task), |c| c.total_timesteps);
                    let mut shown = CellProgress::new(budget as u64);
                    if plain {
                        eprintln!("[{n}/{total_cells}] {}: training {} steps", cell.label(), shown.total);
                    }
                    let result = run_cell(&exe, sweep, &cell, dir, cores_per_cell, &mut |steps| {
                        let said = shown.observe(steps, Instant::now());
                        line.set_message(shown.message());
                        if plain && said {
                            eprintln!("  {}: {}", cell.label(), shown.message());
                        }
                    });
                    let mut out = outcome.lock().expect("outcome");
                    let said = match result {
                        Ok(summary) => {
                            out.completed += 1;
                            summary
                        }
                        Err(e) if e.is::<StorageStop>() || crate::files::StorageFault::of(&e).is_some() => {
                            stop.store(true, std::sync::atomic::Ordering::SeqCst);
                            out.stopped.get_or_insert_with(|| format!("{}: {e:#}", cell.label()));
                            format!("STOPPED: {e:#}")
                        }
                        Err(e) => {
                            out.failed.push((cell.clone(), format!("{e:#}")));
                            format!("FAILED: {e:#}")
                        }
                    };
                    if plain {
                        eprintln!("[{n}/{total_cells}] {}: {said}", cell.label());
                    }
                    line.finish_with_message(said);
                    overall.inc(1);
                }
            });
        }
    });
    overall.finish();
    let mut outcome = outcome.into_inner().expect("outcome");
    if outcome.stopped.is_none() {
        run_filter_cells(sweep, dir, selection, &mut outcome);
    }
    Ok(outcome)
}

/// Evaluate (and deploy) each eval-time filter cell whose base cell is finished, in this
/// process: no training, so no child process is needed.
fn run_filter_cells(sweep: &Sweep, dir: &Path, selection: &Selection, outcome: &mut BenchOutcome) {
    for cell in sweep.filter_cells().into_iter().filter(|c| selection.admits(&c.base)) {
        let out = cell.dir(dir);
        if is_complete(&out) {
            outcome.skipped += 1;
            continue;
        }
        if !is_complete(&cell.base.dir(dir)) {
            continue; // its base cell failed, and is listed as failed
        }
        eprintln!("  {}: evaluating with the filter", cell.label());
        match filter_cell(&cell.base.dir(dir), &cell.filter, &out) {
            Ok(()) => outcome.completed += 1,
            Err(e) if crate::files::StorageFault::of(&e).is_some() => {
                outcome.stopped = Some(format!("{}: {e:#}", cell.label()));
                return;
            }
            Err(e) => outcome.failed.push((cell.base.clone(), format!("{}: {e:#}", cell.variant()))),
        }
    }
}

/// A run folder `out` holding `base`'s policy evaluated with `filter` on its task: its config
/// (the base's, with `task.action_filter`), the weights (linked, or copied), `eval.json` and,
/// on robot tasks, `deploy.json`. Written into `s<seed>.partial` and moved into place.
pub fn filter_cell(base: &Path, filter: &tasks::action_filter::FilterSpec, out: &Path) -> Result<()> {
    use crate::run::{CONFIG, EVAL, METRICS, MODEL};
    let loaded = crate::run::load(base)?;
    let mut cfg = loaded.config.clone();
    cfg.task.options.insert(tasks::action_filter::OPTION.into(), toml::Value::try_from(filter)?);
    let name = out.file_name().and_then(|n| n.to_str()).context("cell directory name")?;
    let parent = out.parent().context("a cell directory has a parent")?;
    std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    // Two `bench` processes on one folder never evaluate one filter cell at once.
    let lock_path = out.with_file_name(format!("{name}.lock"));
    let Some(_lock) = CellLock::try_acquire(&lock_path)? else {
        bail!("{} is being evaluated by another process (it holds {})", out.display(), lock_path.display());
    };
    if is_complete(out) {
        return Ok(());
    }
    let partial = out.with_file_name(format!("{name}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).with_context(|| format!("cannot clear {}", partial.display()))?;
    }
    std::fs::create_dir_all(&partial).with_context(|| format!("cannot create {}", partial.display()))?;
    let result = (|| {
        crate::run::write_atomic(&partial.join(CONFIG), cfg.to_toml().as_bytes())?;
        // The policy and its training curve are the base cell's.
        for file in [MODEL, METRICS] {
            let to = partial.join(file);
            if file == METRICS && !base.join(file).exists() {
                continue; // a committed cell may keep it gzipped, or leave it out
            }
            if std::fs::hard_link(base.join(file), &to).is_err() {
                std::fs::copy(base.join(file), &to).with_context(|| format!("cannot write {}", to.display()))?;
            }
        }
        let summary = crate::eval::evaluate(&loaded.policy, &cfg.task, cfg.seed, cfg.eval_episodes)?;
        crate::run::write_atomic(&partial.join(EVAL), serde_json::to_string_pretty(&summary)?.as_bytes())?;
        let written: Vec<&str> =
            [CONFIG, METRICS, MODEL, EVAL].into_iter().filter(|f| partial.join(f).exists()).collect();
        crate::manifest::record(&partial, &written)?;
        if tasks::registry::info(&cfg.task.name)?.deploy.is_some() {
            deploy_into(&partial, &loaded.policy, &cfg)?;
        }
        if out.exists() {
            std::fs::remove_dir_all(out).with_context(|| format!("cannot clear {}", out.display()))?;
        }
        std::fs::rename(&partial, out).with_context(|| format!("cannot move {} into place", partial.display()))
    })();
    match &result {
        Err(_) => drop(std::fs::remove_dir_all(&partial)),
        // Whoever takes the lock next finds the cell complete, so the file can go.
        Ok(()) => drop(std::fs::remove_file(&lock_path)),
    }
    result
}

/// Robot cells are deployed on the held-out dynamics too, for the report's deployment table:
/// `deploy.json` in `dir`, added to its manifest.
fn deploy_into(dir: &Path, policy: &crate::Policy, cfg: &TrainConfig) -> Result<()> {
    let summary = crate::deploy::evaluate(policy, &cfg.task, &cfg.deploy, cfg.seed, cfg.eval_episodes)?;
    crate::run::write_atomic(&dir.join(crate::run::DEPLOY), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    crate::manifest::add(dir, &[crate::run::DEPLOY])
}

/// Delete what killed sweeps left for processes that no longer run: the `s<seed>.config-<pid>.toml`
/// that a `bench` hands its cell process, and the `*.partial-<pid>` folders of earlier versions
/// (today's `*.partial` folders are kept: they resume).
fn remove_stale_partials(cells: &[Cell], dir: &Path) {
    let parents: BTreeSet<PathBuf> = cells.iter().filter_map(|c| c.dir(dir).parent().map(Path::to_path_buf)).collect();
    let owner = |name: &str| -> Option<u32> {
        let (_, tail) = name.rsplit_once(".partial-").or_else(|| name.rsplit_once(".config-"))?;
        tail.strip_suffix(".toml").unwrap_or(tail).parse().ok()
    };
    for parent in parents {
        let Ok(entries) = std::fs::read_dir(&parent) else { continue };
        for e in entries.filter_map(|e| e.ok()) {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(pid) = owner(&name) else { continue };
            if !Path::new(&format!("/proc/{pid}")).exists() {
                let path = e.path();
                let _ = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
            }
        }
    }
}

/// The files a finished cell's manifest must list.
const CELL_FILES: &[&str] = &[crate::run::CONFIG, crate::run::EVAL, crate::run::MODEL];

/// What a cell folder holds: verified against its manifest, or, for a cell from before
/// manifests, unverified when its evaluation reads back and its weights match `model.sha256`
/// (or only that hash is there: a results folder in git leaves the weights out).
pub fn cell_status(cell_dir: &Path) -> crate::manifest::Status {
    use crate::manifest::Status;
    match crate::manifest::check(cell_dir, CELL_FILES) {
        Status::Unverified => {
            let eval = std::fs::read_to_string(cell_dir.join(crate::run::EVAL));
            if !eval.is_ok_and(|text| serde_json::from_str::<crate::EvalSummary>(&text).is_ok()) {
                return Status::Damaged(vec![(crate::run::EVAL.into(), "missing, or does not parse".into())]);
            }
            // Cells from before manifests carry model.sha256; one with neither lost its manifest.
            if !cell_dir.join(crate::run::MODEL_SHA256).is_file() {
                return Status::Damaged(vec![(crate::manifest::MANIFEST.into(), "missing".into())]);
            }
            if !cell_dir.join(crate::run::MODEL).is_file() {
                return Status::Unverified; // the weights left out, their hash kept
            }
            match crate::run::verify_model(cell_dir) {
                Ok(()) => Status::Unverified,
                Err(e) => Status::Damaged(vec![(crate::run::MODEL.into(), format!("{e:#}"))]),
            }
        }
        other => other,
    }
}

/// A cell directory holds a finished run (it is renamed into place at the end) when it is not
/// damaged ([`cell_status`]). A damaged cell is not finished: `bench` runs it again and
/// `report` lists it as damaged.
pub fn is_complete(cell_dir: &Path) -> bool {
    !matches!(cell_status(cell_dir), crate::manifest::Status::Damaged(_))
}

/// How far a running cell has got, for its progress line: the steps its log says it has
/// trained against its budget, with a remaining time from the rate seen so far (a resumed
/// cell's earlier steps are not counted into the rate).
#[derive(Debug, Clone)]
pub struct CellProgress {
    pub total: u64,
    first: Option<(u64, Instant)>,
    last: Option<(u64, Instant)>,
    /// The last tenth of the budget a plain line was printed for.
    said_tenth: Option<u64>,
}

impl CellProgress {
    pub fn new(total: u64) -> Self {
        Self { total: total.max(1), first: None, last: None, said_tenth: None }
    }

    /// Record `steps` seen at `now`; true when they passed into a new tenth of the budget (a
    /// plain log gets a line then, not at every iteration).
    pub fn observe(&mut self, steps: u64, now: Instant) -> bool {
        self.first.get_or_insert((steps, now));
        self.last = Some((steps, now));
        let tenth = (steps.min(self.total) * 10 / self.total).min(10);
        let new = self.said_tenth.is_none_or(|t| tenth > t);
        if new {
            self.said_tenth = Some(tenth);
        }
        new
    }

    /// Seconds left at the rate since the first observation, once there is one.
    pub fn remaining_secs(&self) -> Option<f64> {
        let ((s0, t0), (s1, t1)) = (self.first?, self.last?);
        let rate = (s1.saturating_sub(s0)) as f64 / t1.duration_since(t0).as_secs_f64();
        (rate.is_finite() && rate > 0.0).then(|| self.total.saturating_sub(s1) as f64 / rate)
    }

    /// `"1.23M/2.40M steps (51 %), 14 min left"`, or, past the budget, that it is evaluating.
    pub fn message(&self) -> String {
        let Some((steps, _)) = self.last else { return "training".into() };
        if steps >= self.total {
            return "evaluating (and deploying)".into();
        }
        let count = |n: u64| match self.total {
            1_000_000.. => format!("{:.2}M", n as f64 / 1e6),
            1_000.. => format!("{:.1}k", n as f64 / 1e3),
            _ => n.to_string(),
        };
        let left = match self.remaining_secs() {
            Some(s) if s >= 90.0 => format!(", {:.0} min left", s / 60.0),
            Some(s) => format!(", {s:.0} s left"),
            None => String::new(),
        };
        format!("{}/{} steps ({} %){left}", count(steps), count(self.total), steps * 100 / self.total)
    }
}

/// How a cell process says, in its log, how many steps it has trained after each iteration.
pub const STEPS_LINE: &str = "trained steps: ";

/// The steps of the last complete [`STEPS_LINE`] in a cell's log: how far it has trained.
/// `None` before the first. (The log, not the run's files: reading those would add system
/// calls on them that depend on timing, and `scripts/kill-check.sh` counts those calls.)
pub fn steps_logged(log: &Path) -> Option<u64> {
    use std::io::{Read, Seek, SeekFrom};
    let mut file = std::fs::File::open(log).ok()?;
    let len = file.metadata().ok()?.len();
    file.seek(SeekFrom::Start(len.saturating_sub(4096))).ok()?;
    let mut tail = Vec::new();
    file.read_to_end(&mut tail).ok()?;
    let tail = String::from_utf8_lossy(&tail);
    let complete = &tail[..tail.rfind('\n')?];
    complete.lines().rev().find_map(|l| l.strip_prefix(STEPS_LINE)?.trim().parse().ok())
}

/// Train one cell in a child process; returns a one-line summary. `on_steps` hears how far it
/// has trained, every couple of seconds.
fn run_cell(
    exe: &Path,
    sweep: &Sweep,
    cell: &Cell,
    dir: &Path,
    cores: usize,
    on_steps: &mut dyn FnMut(u64),
) -> Result<String> {
    let cfg = sweep.cell_config(cell)?;
    let final_dir = cell.dir(dir);
    let parent = final_dir.parent().expect("cell dirs have a parent");
    std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    let config_path = parent.join(format!("s{}.config-{}.toml", cell.seed, std::process::id()));
    crate::run::write_atomic(&config_path, cfg.to_toml().as_bytes())?;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let log = logs.join(format!("{}__{}__s{}.log", cell.task, cell.variant(), cell.seed));
    let log_file = std::fs::File::create(&log).with_context(|| format!("cannot create {}", log.display()))?;
    let started = Instant::now();
    let mut command = Command::new(exe);
    command
        .arg("cell")
        .arg("--config")
        .arg(&config_path)
        .arg("--out")
        .arg(&final_dir)
        .env(tasks::vec_env::THREADS_ENV, cores.to_string())
        .stdout(log_file.try_clone()?)
        .stderr(log_file);
    end_with_this_thread(&mut command);
    let mut child = command.spawn().context("cannot start the cell process")?;
    let mut last_read = None::<Instant>;
    let status = loop {
        if let Some(status) = child.try_wait().context("cannot wait for the cell process")? {
            break status;
        }
        if last_read.is_none_or(|t| t.elapsed() >= Duration::from_secs(2)) {
            last_read = Some(Instant::now());
            if let Some(steps) = steps_logged(&log) {
                on_steps(steps);
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let _ = std::fs::remove_file(&config_path);
    if status.code() == Some(crate::files::STORAGE_EXIT) {
        let err = std::fs::read_to_string(&log).unwrap_or_default();
        let said = err.lines().find_map(|l| l.strip_prefix("error: ")).map(str::to_string);
        if said.is_none() {
            let _ = std::fs::remove_file(&log); // empty: the disk had no room even for it
        }
        let said = said.unwrap_or_else(|| {
            "the cell process could not write its files (a full disk, a read-only folder or no permission; \
             its log could not be written either)"
                .into()
        });
        return Err(StorageStop(said).into());
    }
    if !status.success() {
        let err = std::fs::read_to_string(&log).unwrap_or_default();
        let last = err.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("cell process failed");
        let last = last.strip_prefix("error: ").unwrap_or(last);
        bail!("{last} (log: {})", log.display());
    }
    let summary: crate::EvalSummary =
        serde_json::from_str(&std::fs::read_to_string(final_dir.join(crate::run::EVAL))?)?;
    Ok(format!(
        "return {:.2}  Sm {}  ({:.0} s)",
        summary.return_mean,
        crate::display::sig(summary.sm_mean, 4),
        started.elapsed().as_secs_f64()
    ))
}

/// A cell process ends (SIGTERM) when the `bench` thread that started it does: a killed sweep
/// leaves no cell training on, holding its lock, beside the next sweep. Its checkpoint stays,
/// and the next sweep resumes from it.
fn end_with_this_thread(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: prctl, getppid and _exit are async-signal-safe, as pre_exec requires.
    unsafe {
        command.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The sweep died before the prctl took hold.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// The child side: train `cfg` into `<cell>.partial` beside `final_dir`, then rename it into
/// place. An interrupted cell resumes there from its last checkpoint when its config is the
/// same (runs are deterministic, so it ends bitwise as an uninterrupted one); otherwise it
/// starts over. A lock on `<cell>.lock` keeps two processes (local workers, Slurm tasks) off
/// one cell; the kernel releases it when its holder dies. A cell finished meanwhile by
/// another process is left as it is.
pub fn train_cell(cfg: &TrainConfig, final_dir: &Path) -> Result<()> {
    if is_complete(final_dir) {
        return Ok(());
    }
    let name = final_dir.file_name().and_then(|n| n.to_str()).context("cell directory name")?;
    // A Slurm array task (or a direct call) may be the first to write under this folder.
    let parent = final_dir.parent().context("a cell directory has a parent")?;
    std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    let lock_path = final_dir.with_file_name(format!("{name}.lock"));
    let Some(lock) = CellLock::try_acquire(&lock_path)? else {
        bail!(
            "{} is being trained by another process (it holds {}); run the sweep again once that one has finished",
            final_dir.display(),
            lock_path.display()
        );
    };
    if is_complete(final_dir) {
        return Ok(());
    }
    // The holder of the lock records why its run failed, for `report` (not a second process
    // that found the cell taken).
    let result = train_locked(cfg, final_dir, &final_dir.with_file_name(format!("{name}.partial")));
    match &result {
        Ok(()) => {
            let _ = std::fs::remove_file(failed_marker(final_dir));
            // Whoever takes the lock next finds the cell complete, so the file can go.
            let _ = std::fs::remove_file(&lock_path);
        }
        // A full disk or a read-only folder is not the run's failure: the cell is simply not done.
        Err(e) if crate::files::StorageFault::of(e).is_some() => {}
        Err(e) => {
            let _ = crate::run::write_atomic(&failed_marker(final_dir), format!("{e:#}\n").as_bytes());
        }
    }
    drop(lock);
    result
}

/// [`train_cell`]'s work once it holds the cell's lock.
fn train_locked(cfg: &TrainConfig, final_dir: &Path, partial: &Path) -> Result<()> {
    let partial = partial.to_path_buf();
    if only_its_evaluation_is_damaged(final_dir) {
        eprintln!("{}: {}; evaluating it again", final_dir.display(), cell_status(final_dir).describe());
        if partial.exists() {
            std::fs::remove_dir_all(&partial).with_context(|| format!("cannot clear {}", partial.display()))?;
        }
        std::fs::rename(final_dir, &partial).with_context(|| format!("cannot move {} aside", final_dir.display()))?;
    }
    if only_its_evaluation_is_damaged(&partial) {
        // The weights verify: evaluating them again gives the cell's results bitwise.
        let loaded = crate::run::load(&partial)?;
        let summary = crate::eval::evaluate(&loaded.policy, &cfg.task, cfg.seed, cfg.eval_episodes)?;
        crate::run::write_atomic(&partial.join(crate::run::EVAL), serde_json::to_string_pretty(&summary)?.as_bytes())?;
        crate::manifest::record(&partial, &[crate::run::EVAL])?;
    }
    let same_config =
        crate::manifest::read_verified_text(&partial, crate::run::CONFIG).is_ok_and(|text| text == cfg.to_toml());
    let checkpoint = partial.join(crate::run::CHECKPOINT);
    let damaged_checkpoint = checkpoint.exists() && crate::run::checkpoint_intact(&checkpoint).is_err();
    if damaged_checkpoint {
        eprintln!("{}: its checkpoint is damaged; training the cell from the start", partial.display());
    }
    if (!same_config || damaged_checkpoint) && partial.exists() {
        std::fs::remove_dir_all(&partial).with_context(|| format!("cannot clear {}", partial.display()))?;
    }
    if !trained(&partial) {
        // A line per iteration in the cell's log, which its `bench` reads for the progress line.
        // Not eprintln!, which panics when the log cannot be written (a full disk): the run
        // itself then stops on its own files, cleanly.
        let mut say_steps = |_: &crate::ppo::Trainer, m: &crate::ppo::IterationMetrics| {
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "{STEPS_LINE}{}", m.timesteps);
            Ok(())
        };
        if same_config && !damaged_checkpoint {
            crate::run::resume_observed(&partial, &[], false, &mut say_steps)?;
        } else {
            crate::run::train_observed(cfg, &partial, false, &mut say_steps)?;
        }
    }
    if tasks::registry::info(&cfg.task.name)?.deploy.is_some() {
        deploy_into(&partial, &crate::run::load(&partial)?.policy, cfg)?;
    }
    if final_dir.exists() && !is_complete(final_dir) {
        std::fs::remove_dir_all(final_dir)?;
    }
    std::fs::rename(&partial, final_dir).with_context(|| format!("cannot move {} into place", partial.display()))
}

/// What `workbench verify` finds in one run or cell folder.
#[derive(Debug)]
pub enum Found {
    Verified,
    Unverified,
    /// Its training or evaluation did not finish (a killed run, a cell still training).
    Unfinished,
    Damaged(String),
}

/// Every run and sweep cell at or under `root` (folders with a `config.toml`; in-progress
/// `.partial` cells, checkpoints and logs are left out), each with what its manifest says.
pub fn verify_tree(root: &Path) -> Result<Vec<(PathBuf, Found)>> {
    use crate::manifest::Status;
    if !root.is_dir() {
        bail!("{} is not a folder", root.display());
    }
    let mut found = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        if dir.join(crate::run::CONFIG).is_file() {
            // A single run from before manifests may have no model.sha256 either.
            let legacy_run =
                !dir.join(crate::manifest::MANIFEST).exists() && !dir.join(crate::run::MODEL_SHA256).exists();
            let status = match legacy_run {
                true if dir.join(crate::run::EVAL).exists() => Status::Unverified,
                _ => cell_status(&dir),
            };
            // A killed run: its manifest lacks the final files, or it predates manifests and has
            // no evaluation.
            let legacy_unfinished =
                !dir.join(crate::manifest::MANIFEST).exists() && !dir.join(crate::run::EVAL).exists();
            let unfinished = status.is_unfinished() || legacy_unfinished && matches!(status, Status::Damaged(_));
            found.push((
                dir.clone(),
                match status {
                    _ if unfinished => Found::Unfinished,
                    Status::Verified => Found::Verified,
                    Status::Unverified => Found::Unverified,
                    damaged => Found::Damaged(damaged.describe()),
                },
            ));
            continue;
        }
        let mut subdirs: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("cannot read {}", dir.display()))?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.is_dir())
            .filter(|p| {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
                !(name.starts_with('.') || name.ends_with(".partial") || name == "logs" || name == "target")
            })
            .collect();
        subdirs.sort();
        stack.extend(subdirs.into_iter().rev());
    }
    Ok(found)
}

/// `s<seed>.failed` beside a cell: why its last run failed (a diverged run, ...), until it
/// finishes.
pub fn failed_marker(cell_dir: &Path) -> PathBuf {
    let name = cell_dir.file_name().and_then(|n| n.to_str()).unwrap_or("cell");
    cell_dir.with_file_name(format!("{name}.failed"))
}

/// Whether the run in `dir` has finished training (its deployment may be missing or damaged).
fn trained(dir: &Path) -> bool {
    let status = cell_status(dir);
    let undamaged = match &status {
        crate::manifest::Status::Damaged(files) => files.iter().all(|(f, _)| f == crate::run::DEPLOY),
        _ => true,
    };
    undamaged && dir.join(crate::run::EVAL).exists()
}

/// Whether a finished cell's damage lies in its evaluation or deployment alone, with its
/// weights there and verified, so that evaluating it again restores it.
fn only_its_evaluation_is_damaged(cell_dir: &Path) -> bool {
    let crate::manifest::Status::Damaged(files) = crate::manifest::check(cell_dir, CELL_FILES) else { return false };
    let results_only = files.iter().all(|(f, _)| f == crate::run::EVAL || f == crate::run::DEPLOY);
    results_only && cell_dir.join(crate::run::MODEL).is_file()
}

/// An exclusive `flock` on a cell's lock file, held while the value lives.
struct CellLock(#[allow(dead_code)] std::fs::File);

impl CellLock {
    /// The lock, or `None` if another process holds it.
    fn try_acquire(path: &Path) -> Result<Option<Self>> {
        use std::os::fd::AsRawFd;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(path)
            .with_context(|| format!("cannot open the cell lock {}", path.display()))?;
        // SAFETY: flock on a descriptor this function owns.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
            return Ok(Some(Self(file)));
        }
        let err = std::io::Error::last_os_error();
        if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
            return Ok(None);
        }
        Err(err).with_context(|| format!("cannot lock {}", path.display()))
    }
}

/// How to submit a sweep to Slurm.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    /// Block until the job array finishes (`sbatch --wait`).
    pub wait: bool,
    /// Extra `sbatch` arguments (`--partition=gpu`, `--time=04:00:00`, ...).
    pub sbatch_args: Vec<String>,
    /// The cells to submit.
    pub selection: Selection,
}

/// What a Slurm submission did.
#[derive(Debug)]
pub struct SlurmSubmission {
    pub job_id: Option<String>,
    pub cells: usize,
    pub script: PathBuf,
}

/// Write a job array with one task per unfinished cell and submit it with `sbatch`. Each
/// array task runs `workbench cell` into the shared sweep directory, exactly as a local
/// worker does, so `workbench report` aggregates either. The sweep directory and this
/// executable must be visible on the compute nodes (a shared filesystem).
pub fn submit_slurm(sweep: &Sweep, dir: &Path, opts: &SlurmOptions) -> Result<SlurmSubmission> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir = dir.canonicalize()?;
    opts.selection.check(sweep)?;
    record_sweep(sweep, &dir)?;
    let cells: Vec<Cell> =
        sweep.cells().into_iter().filter(|c| opts.selection.admits(c) && !is_complete(&c.dir(&dir))).collect();
    let slurm = dir.join("slurm");
    std::fs::create_dir_all(slurm.join("cells"))?;
    std::fs::create_dir_all(dir.join("logs"))?;
    let script = slurm.join("array.sbatch");
    if cells.is_empty() {
        return Ok(SlurmSubmission { job_id: None, cells: 0, script });
    }
    // The table is tab-separated, one line per cell, so no path may hold a tab or a line break.
    if dir.to_str().is_none_or(|d| d.contains(['\t', '\n', '\r'])) {
        bail!(
            "the sweep directory {} has a tab, a line break or non-UTF-8 bytes in its path, which the Slurm array \
             script cannot pass on; choose another --out",
            dir.display()
        );
    }
    let mut table = String::new();
    for (i, cell) in cells.iter().enumerate() {
        let cfg_path = slurm.join("cells").join(format!("{i}.toml"));
        crate::run::write_atomic(&cfg_path, sweep.cell_config(cell)?.to_toml().as_bytes())?;
        table.push_str(&format!("{}\t{}\t{}\n", i, cfg_path.display(), cell.dir(&dir).display()));
    }
    crate::run::write_atomic(&slurm.join("cells.tsv"), table.as_bytes())?;
    let exe = std::env::current_exe().context("cannot locate the workbench executable")?;
    let text = array_script(cells.len(), &slurm.join("cells.tsv"), &exe)?;
    crate::run::write_atomic(&script, text.as_bytes())?;
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable").arg(format!("--output={}/slurm-%A_%a.log", dir.join("logs").display()));
    if opts.wait {
        cmd.arg("--wait");
    }
    cmd.args(&opts.sbatch_args).arg(&script);
    let out = cmd.output().context("cannot run sbatch: is Slurm installed and on PATH?")?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let job_id =
        stdout.lines().next().map(|l| l.split(';').next().unwrap_or(l).trim().to_string()).filter(|s| !s.is_empty());
    if !out.status.success() {
        bail!(
            "sbatch failed ({}){}: {}",
            out.status,
            job_id.as_ref().map(|j| format!(" for job {j}")).unwrap_or_default(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(SlurmSubmission { job_id, cells: cells.len(), script })
}

/// How many times an array task runs a cell again whose process was killed.
const KILLED_CELL_RETRIES: usize = 3;

/// The job array script: `cells` array tasks, task i running `exe cell` on line i + 1 of the
/// tab-separated `table` (index, config, cell directory).
fn array_script(cells: usize, table: &Path, exe: &Path) -> Result<String> {
    // Every path enters bash single-quoted, so spaces, quotes and `$(…)` in it stay text.
    let quoted = |p: &Path| -> Result<String> {
        let text = p.to_str().with_context(|| format!("{} is not UTF-8", p.display()))?;
        Ok(shlex::try_quote(text).with_context(|| format!("cannot quote {} for bash", p.display()))?.into_owned())
    };
    Ok(format!(
        r#"#!/bin/bash
# A workbench sweep: one array task per unfinished cell (written by `workbench bench --backend slurm`).
#SBATCH --job-name=workbench-sweep
#SBATCH --array=0-{last}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
# A task whose node is lost, or that is preempted, goes back in the queue and its cell resumes
# from its last checkpoint (`checkpoint_every` iterations; set it in the sweep's `set`).
#SBATCH --requeue
#SBATCH --open-mode=append
# (--output is given to sbatch on its command line: #SBATCH lines cannot quote a path.)
set -uo pipefail
line=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" {table}) || exit 1
IFS=$'	' read -r index config out <<< "$line"
# A cell process killed on a node that lives on (the OOM killer, a stray kill) resumes from its
# checkpoint in place, up to {retries} times; a run that fails (a status below 128) is not retried.
for attempt in $(seq 1 {retries}); do
  {exe} cell --config "$config" --out "$out" && exit 0
  status=$?
  (( status >= 128 )) || exit "$status"
  echo "workbench cell for $out was killed by signal $((status - 128)) (attempt $attempt); resuming it from its checkpoint" >&2
done
exit "$status"
"#,
        retries = KILLED_CELL_RETRIES,
        last = cells.saturating_sub(1),
        table = quoted(table)?,
        exe = quoted(exe)?,
    ))
}

/// Record the sweep in `dir/sweep.toml`, refusing a directory that holds another sweep.
fn record_sweep(sweep: &Sweep, dir: &Path) -> Result<()> {
    let sweep_file = dir.join("sweep.toml");
    let text = toml::to_string(sweep)?;
    match std::fs::read_to_string(&sweep_file) {
        Ok(existing) if existing != text => bail!(
            "{} holds a different sweep ({}); use another --out, or the same sweep to resume",
            dir.display(),
            sweep_file.display()
        ),
        Ok(_) => Ok(()),
        Err(_) => crate::run::write_atomic(&sweep_file, text.as_bytes()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_file(text: &str) -> tempfile::NamedTempFile {
        let f = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
        std::fs::write(f.path(), text).unwrap();
        f
    }

    fn err(text: &str) -> String {
        Sweep::from_file(sweep_file(text).path()).unwrap_err().to_string()
    }

    #[test]
    fn steps_logged_reads_the_last_complete_steps_line_of_a_log() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("cell.log");
        assert_eq!(steps_logged(&log), None, "no log yet");
        std::fs::write(&log, "resuming from iteration 3\n").unwrap();
        assert_eq!(steps_logged(&log), None, "no steps line yet");
        let mut text = String::from("resuming from iteration 3\n");
        for i in 1..=500u64 {
            text.push_str(&format!("{STEPS_LINE}{}\n", i * 3072));
            if i % 100 == 0 {
                text.push_str("warning: something else the cell said\n");
            }
        }
        // A line being written when the log was read is not counted.
        text.push_str(&format!("{STEPS_LINE}15"));
        std::fs::write(&log, &text).unwrap();
        assert_eq!(steps_logged(&log), Some(500 * 3072));
    }

    #[test]
    fn cell_progress_says_each_tenth_once_with_the_time_left() {
        let mut p = CellProgress::new(100_000);
        let t0 = Instant::now();
        assert_eq!(p.message(), "training");
        // A resumed cell: its first sight is at 30k steps, and the rate counts from there.
        assert!(p.observe(30_000, t0), "the first sight is said");
        assert!(!p.observe(35_000, t0 + Duration::from_secs(50)), "still in the same tenth");
        assert_eq!(p.remaining_secs(), Some(650.0));
        assert_eq!(p.message(), "35.0k/100.0k steps (35 %), 11 min left");
        assert!(p.observe(41_000, t0 + Duration::from_secs(110)));
        assert_eq!(p.remaining_secs(), Some(590.0));
        assert!(!p.observe(41_000, t0 + Duration::from_secs(111)));
        assert!(p.observe(102_400, t0 + Duration::from_secs(724)), "past the budget (whole rollouts)");
        assert_eq!(p.message(), "evaluating (and deploying)");
        let mut big = CellProgress::new(2_400_000);
        big.observe(1_230_000, t0);
        big.observe(1_330_000, t0 + Duration::from_secs(1));
        assert_eq!(big.message(), "1.33M/2.40M steps (55 %), 11 s left");
    }

    #[test]
    fn bad_sweeps_are_rejected_naming_the_line() {
        let ok = "methods = [\"vanilla\", \"caps\"]\ntasks = [\"pendulum\"]\nseeds = [0, 1]\n";
        assert_eq!(Sweep::from_file(sweep_file(ok).path()).unwrap().cells().len(), 4);
        let e = err("methods = [\"vanilla\"]\ntasks = [\"pendulum\"]\nseeds = [0]\nbudget = 3\n");
        assert!(e.contains("budget") && e.contains("line 4"), "{e}");
        let e = err("methods = [\"vanilla\",\n  \"vanila\"]\ntasks = [\"pendulum\"]\nseeds = [0]\n");
        assert!(e.contains("unknown method 'vanila'") && e.contains("line 2"), "{e}");
        let e = err("methods = [\"vanilla\"]\ntasks = [\"pendulum\", \"cartpole\"]\nseeds = [0]\n");
        assert!(e.contains("unknown task 'cartpole'") && e.contains("line 2"), "{e}");
        let e = err("methods = [\"vanilla\"]\ntasks = [\"pendulum\"]\nseeds = [0]\n[budgets]\npendulum = 0\n");
        assert!(e.contains("budget of 'pendulum' is 0") && e.contains("line 5"), "{e}");
        let e = err("methods = [\"caps\", \"caps\"]\ntasks = [\"pendulum\"]\nseeds = [0]\n");
        assert!(e.contains("duplicate") && e.contains("line 1"), "{e}");
        let e = err("methods = [\"caps\"]\ntasks = [\"pendulum\"]\nseeds = [3, 3]\n");
        assert!(e.contains("seed 3 appears twice") && e.contains("line 3"), "{e}");
        let e = err("methods = [\"caps\"]\ntasks = [\"pendulum\"]\nseeds = [3]\nset = [\"ppo.n_stepz=3\"]\n");
        assert!(e.contains("n_stepz") && e.contains("line 4"), "{e}");
    }

    #[test]
    fn grid_axes_cross_the_methods_they_concern_in_key_order() {
        let text = "methods = [\"vanilla\", \"caps\", \"lipsnet_l2c2\"]\ntasks = [\"pendulum\"]\nseeds = [0, 1]\n\
                    [grid]\n\"params.l2c2.lambda_upper\" = [1.0, 10.0]\n\"params.caps.lambda_t\" = [0.01, 0.1]\n\
                    \"ppo.learning_rate\" = [0.0003, 0.001]\n";
        let sweep = Sweep::from_file(sweep_file(text).path()).unwrap();
        let cells = sweep.cells();
        // vanilla: the learning rate only (2); caps: lambda_t × learning rate (4); lipsnet_l2c2:
        // lambda_upper × learning rate (4); each × 2 seeds.
        assert_eq!(cells.len(), (2 + 4 + 4) * 2);
        let names: Vec<String> = cells.iter().map(|c| format!("{}/s{}", c.variant(), c.seed)).collect();
        assert_eq!(
            names[..8],
            [
                "vanilla@ppo.learning_rate=0.0003/s0",
                "vanilla@ppo.learning_rate=0.0003/s1",
                "vanilla@ppo.learning_rate=0.001/s0",
                "vanilla@ppo.learning_rate=0.001/s1",
                // Axes in key order (caps.… before ppo.…), the last varying fastest.
                "caps@caps.lambda_t=0.01,ppo.learning_rate=0.0003/s0",
                "caps@caps.lambda_t=0.01,ppo.learning_rate=0.0003/s1",
                "caps@caps.lambda_t=0.01,ppo.learning_rate=0.001/s0",
                "caps@caps.lambda_t=0.01,ppo.learning_rate=0.001/s1",
            ]
        );
        assert_eq!(names[16], "lipsnet_l2c2@l2c2.lambda_upper=10.0,ppo.learning_rate=0.0003/s0");
        let dir = cells[4].dir(Path::new("sw"));
        assert_eq!(dir, Path::new("sw/cells/pendulum/caps@caps.lambda_t=0.01,ppo.learning_rate=0.0003/s0"));
        // The point reaches the cell's configuration.
        let cfg = sweep.cell_config(&cells[6]).unwrap();
        assert_eq!((cfg.params.caps.lambda_t, cfg.ppo.learning_rate), (0.01, 0.001));
        let (method, point) = split_variant("caps@caps.lambda_t=0.01,ppo.learning_rate=0.001");
        assert_eq!((method, point), ("caps", vec![("caps.lambda_t", "0.01"), ("ppo.learning_rate", "0.001")]));
        assert_eq!(split_variant("vanilla"), ("vanilla", vec![]));
        // No grid: the cells and their directories are as before.
        let plain = Sweep { grid: BTreeMap::new(), ..sweep };
        assert_eq!(plain.cells().len(), 6);
        assert_eq!(plain.cells()[2].dir(Path::new("sw")), Path::new("sw/cells/pendulum/caps/s0"));
    }

    #[test]
    fn bad_grid_axes_are_named() {
        let head = "methods = [\"caps\"]\ntasks = [\"pendulum\"]\nseeds = [0]\n[grid]\n";
        let e = err(&format!("{head}\"params.caps.lambda_tt\" = [0.1]\n"));
        assert!(e.contains("params.caps.lambda_tt") && e.contains("line 5"), "{e}");
        let e = err(&format!("{head}\"params.l2c2.lambda_upper\" = [0.1]\n"));
        assert!(e.contains("params.l2c2.lambda_upper") && e.contains("concerns none of the methods"), "{e}");
        let e = err(&format!("{head}\"params.caps.lambda_t\" = []\n"));
        assert!(e.contains("no values"), "{e}");
        let e = err(&format!("{head}\"params.caps.lambda_t\" = [0.1, 0.1]\n"));
        assert!(e.contains("repeats a value"), "{e}");
        let e = err(&format!("{head}\"ppo.n_epochs\" = [\"ten\"]\n"));
        assert!(e.contains("ppo.n_epochs"), "{e}");
    }

    #[test]
    fn presets_cover_the_paper() {
        let q = preset("quick").unwrap();
        assert_eq!((q.methods.len(), q.tasks.clone(), q.seeds.len()), (8, vec!["pendulum".to_string()], 2));
        assert_eq!(q.budget("pendulum"), 150_000);
        let p = preset("paper").unwrap();
        assert_eq!(p.seeds.len(), 9);
        assert_eq!(p.eval_episodes, 1000, "the paper's 1000 evaluation episodes per seed");
        // Every task the workbench hosts, at the paper's budget for it.
        let hosted: Vec<&str> = tasks::registry().iter().map(|t| t.name).collect();
        assert_eq!(p.tasks, hosted);
        for t in tasks::registry() {
            assert_eq!(p.budget(t.name), t.paper_steps, "{}", t.name);
        }
        assert!(p.budget("ant") == 400_000 && p.budget("pendulum") == 150_000 && p.budget("lunar") == 400_000);
        let g = preset("gymnasium").unwrap();
        assert_eq!(g.tasks, ["pendulum", "reacher", "ant", "lunar"].map(String::from).to_vec());
        assert_eq!((g.methods.len(), g.seeds.len(), g.eval_episodes), (8, 3, 100));
        assert_eq!(p.methods, PAPER_METHODS.map(String::from).to_vec());
        assert!(preset("fast").is_err());
        let pq = preset("pareto_quick").unwrap();
        // Vanilla once, and each of the four regularised methods at its five weights, × 2 seeds.
        assert_eq!(pq.cells().len(), (1 + 4 * 5) * 2);
        assert!(pq.cells().iter().all(|c| c.point.len() <= 1), "each method crosses only its own weight");
        pq.validate(&|_| "pareto_quick".into()).unwrap();
        let r = preset("robotics_quick").unwrap();
        assert_eq!(r.tasks, QUADRUPED_TASKS.map(String::from).to_vec());
        assert_eq!((r.methods.clone(), r.seeds.clone()), (vec!["vanilla".into(), "lipsnet_l2c2".into()], vec![0]));
        assert!(QUADRUPED_TASKS.iter().all(|t| r.budget(t) == ROBOTICS_QUICK_STEPS));
        assert!(QUADRUPED_TASKS.iter().all(|t| hosted.contains(t) && p.tasks.iter().any(|x| x == t)));
        assert_eq!(
            (p.budget("velocity"), p.budget("handstand"), p.budget("imitation")),
            (300_000_000, 150_000_000, 150_000_000)
        );
    }

    #[test]
    fn the_robotics_preset_is_the_eight_methods_on_the_robots_with_the_hand_on_rotate_z() {
        let r = preset("robotics").unwrap();
        r.validate(&|_| "robotics".into()).unwrap();
        assert_eq!(r.methods, PAPER_METHODS.map(String::from).to_vec());
        assert_eq!(r.tasks, ["handstand", "imitation", "shadow_hand", "velocity"].map(String::from).to_vec());
        assert_eq!(r.cells().len(), 8 * 4 * 2);
        assert_eq!((r.budget("velocity"), r.budget("handstand")), (5_000_000, 2_400_000));
        let config = |task: &str| {
            let cell = r.cells().into_iter().find(|c| c.task == task).unwrap();
            r.cell_config(&cell).unwrap()
        };
        let hand = config("shadow_hand");
        assert_eq!(hand.task.options.get("goal_rotation").and_then(|v| v.as_str()), Some("z"));
        assert_eq!(hand.task.options.get("goal_range").and_then(|v| v.as_float()), Some(0.25));
        // Velocity runs at the committed acceptance run's commands.
        let velocity = config("velocity");
        let commands = velocity.task.options.get("commands").and_then(|c| c.as_table()).unwrap();
        assert_eq!(commands.get("lin_vel_x").unwrap().to_string(), "[0.0, 1.0]");
        assert_eq!(commands.get("ang_vel_yaw").unwrap().to_string(), "[-0.5, 0.5]");
        // The hand's overrides reach no other task, and DR is on everywhere.
        assert!(config("velocity").task.options.get("goal_rotation").is_none());
        for task in &r.tasks {
            assert_ne!(config(task).task.options.get("domain_randomization").and_then(|v| v.as_bool()), Some(false));
        }
        // The sweep file committed beside the robot table is this preset.
        let text = include_str!("../../results/robotics/robotics.toml");
        assert_eq!(toml::from_str::<Sweep>(text).unwrap(), r);
    }

    /// Paths with spaces, quotes and `$(…)` reach the cell process as text, never as shell.
    #[test]
    fn the_array_script_passes_hostile_paths_as_text() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("a b$(touch pwned)it's");
        std::fs::create_dir_all(&dir).unwrap();
        let (config, out) = (dir.join("0.toml"), dir.join("cells/x/s0"));
        let table = dir.join("cells.tsv");
        std::fs::write(&table, format!("0\t{}\t{}\n", config.display(), out.display())).unwrap();
        // A stand-in for the workbench that records its arguments, one per line.
        let exe = dir.join("fake wb$(touch pwned2)");
        let args = tmp.path().join("args.txt");
        std::fs::write(&exe, format!("#!/bin/bash\nprintf '%s\\n' \"$@\" > '{}'\n", args.display())).unwrap();
        std::process::Command::new("chmod").arg("+x").arg(&exe).status().unwrap();
        let script = dir.join("array.sbatch");
        std::fs::write(&script, array_script(1, &table, &exe).unwrap()).unwrap();
        let status = std::process::Command::new("bash")
            .arg(&script)
            .env("SLURM_ARRAY_TASK_ID", "0")
            .current_dir(tmp.path())
            .status()
            .unwrap();
        assert!(status.success());
        let got = std::fs::read_to_string(&args).unwrap();
        let want = format!("cell\n--config\n{}\n--out\n{}\n", config.display(), out.display());
        assert_eq!(got, want);
        for name in ["pwned", "pwned2"] {
            assert!(!tmp.path().join(name).exists() && !dir.join(name).exists(), "{name} was created");
        }
    }

    /// A cell process killed by a signal runs again (and resumes); a failed run does not.
    #[test]
    fn the_array_script_runs_a_killed_cell_again_but_not_a_failed_one() {
        let tmp = tempfile::tempdir().unwrap();
        let table = tmp.path().join("cells.tsv");
        std::fs::write(&table, "0\tc.toml\tcells/x/s0\n").unwrap();
        let runs = tmp.path().join("runs");
        let task = |fake: &str| {
            let _ = std::fs::remove_file(&runs);
            let exe = tmp.path().join("fake-wb");
            std::fs::write(&exe, format!("#!/bin/bash\necho run >> '{}'\n{fake}\n", runs.display())).unwrap();
            std::process::Command::new("chmod").arg("+x").arg(&exe).status().unwrap();
            let script = tmp.path().join("array.sbatch");
            std::fs::write(&script, array_script(1, &table, &exe).unwrap()).unwrap();
            let status =
                std::process::Command::new("bash").arg(&script).env("SLURM_ARRAY_TASK_ID", "0").status().unwrap();
            (status.code(), std::fs::read_to_string(&runs).unwrap().lines().count())
        };
        // Killed on its first two runs, then it finishes.
        let killed_twice = format!("[[ $(wc -l < '{}') -le 2 ]] && kill -9 $$; exit 0", runs.display());
        assert_eq!(task(&killed_twice), (Some(0), 3));
        assert_eq!(task("exit 1"), (Some(1), 1), "a failed run is not retried");
        assert_eq!(task("kill -9 $$"), (Some(128 + 9), KILLED_CELL_RETRIES), "retries are bounded");
    }

    #[test]
    fn task_set_for_a_task_outside_the_sweep_is_refused() {
        let e =
            err("methods = [\"vanilla\"]\ntasks = [\"pendulum\"]\nseeds = [0]\n[task_set]\nreacher = [\"seed=1\"]\n");
        assert!(e.contains("task_set for 'reacher'") && e.contains("line 5"), "{e}");
    }
}
