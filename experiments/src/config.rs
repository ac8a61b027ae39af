//! The configuration of one training run, from defaults, a TOML file and CLI overrides —
//! in that order — validated before anything is written.

use crate::ppo::PpoConfig;
use crate::seeds;
use anyhow::{Context, Result, bail};
use methods::{Family, Method, MethodParams};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A training run. Written back resolved as `config.toml` in the run directory.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// The task: a registered name (`workbench tasks`), or a `[task]` table with `name` and
    /// the task's own options (`domain_randomization = false`, `[task.commands]`, ...).
    pub task: tasks::TaskParams,
    /// Method name (`workbench methods`).
    pub method: String,
    pub seed: u64,
    /// Environment steps to train for; rounded up to whole rollouts as SB3 does.
    pub total_timesteps: usize,
    /// Deterministic evaluation episodes after training.
    pub eval_episodes: usize,
    /// Write a resumable checkpoint every this many PPO iterations (0 = never).
    pub checkpoint_every: usize,
    /// PPO hyperparameters. Unset fields take SB3's defaults for Gymnasium tasks and rsl_rl's
    /// ([`PpoConfig::robotics`]) for the robotics families.
    pub ppo: PpoConfig,
    /// Hyperparameters of the architectures and regularisers. Unset fields take the paper's
    /// values for the task's column of its hyperparameter table (`workbench methods`).
    pub params: MethodParams,
    /// The held-out dynamics `workbench deploy` evaluates the trained policy on (robot tasks).
    pub deploy: crate::deploy::DeployConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            task: tasks::TaskParams::named("pendulum"),
            method: "vanilla".into(),
            seed: 0,
            total_timesteps: 150_000,
            eval_episodes: 10,
            checkpoint_every: 10,
            ppo: PpoConfig::default(),
            params: MethodParams::default(),
            deploy: crate::deploy::DeployConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Parse TOML text (a config file) over the defaults.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| anyhow::anyhow!("{origin}: {}", e.to_string().trim_end()))
    }

    /// Defaults, then `file` if given, then each `key=value` override (TOML values; dotted keys
    /// reach into tables, e.g. `ppo.n_steps=1024`).
    pub fn resolve(file: Option<&Path>, overrides: &[String]) -> Result<Self> {
        let mut table: toml::Table = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read config file {}", path.display()))?;
                // Parse once as the struct for the error message with line and column.
                Self::from_toml(&text, &path.display().to_string())?;
                text.parse()?
            }
            None => toml::Table::new(),
        };
        for item in overrides {
            apply_override(&mut table, item)?;
        }
        if table.get("method").and_then(|m| m.as_str()).is_some_and(methods::method::without_dr) {
            apply_override(&mut table, "task.domain_randomization=false")?;
        }
        // The task's defaults under the user's keys; an unknown task is named by validation.
        if let Ok(info) = tasks::registry::info(&task_name(&table)) {
            let family = family_of(info)?;
            fill_section(&mut table, "params", MethodParams::paper(family), "[params.caps]")?;
            if let Some(deployment) = &info.deploy {
                fill_section(&mut table, "deploy", (deployment.defaults)(), "[deploy]")?;
            }
            fill_ppo_for_family(&mut table, family)?;
        }
        checked(table, "override")
    }

    pub fn validate(&self) -> Result<()> {
        if methods::method::without_dr(&self.method) {
            let dr = self.task.options.get("domain_randomization");
            if family_of(tasks::registry::info(&self.task.name)?)? == Family::Gymnasium {
                bail!("method {}: task '{}' has no domain randomisation to turn off", self.method, self.task.name);
            }
            if dr != Some(&toml::Value::Boolean(false)) {
                bail!(
                    "method {} trains without domain randomisation, but task.domain_randomization is set; drop it, or use the method without _no_dr",
                    self.method
                );
            }
        }
        // Building the task checks its options (a few ms for a MuJoCo model).
        tasks::make_with(&self.task).map_err(|e| anyhow::anyhow!("task: {e}"))?;
        self.resolved_method()?;
        if self.total_timesteps == 0 {
            bail!("total_timesteps must be at least 1");
        }
        if self.seed > seeds::MAX_SEED {
            bail!("seed must be at most {}", seeds::MAX_SEED);
        }
        self.ppo.validate()
    }

    /// The method this configuration trains, and warnings about it (a no-op regulariser, ...).
    pub fn resolved_method(&self) -> Result<(Method, Vec<String>)> {
        Method::new(&self.method, self.params.clone()).map_err(|e| anyhow::anyhow!("method: {e}"))
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a TrainConfig always serialises")
    }
}

/// The keys `train --resume DIR --set` may change: those a checkpoint does not fix.
const RESUMABLE: &[&str] = &["ppo.", "total_timesteps", "checkpoint_every", "eval_episodes"];

/// A run's configuration `text` with `items` (`key=value`) applied, for a resume with changed
/// options (a diverged run continued at a saner learning rate, a longer budget). Only the
/// keys of [`RESUMABLE`] may change: the method, the task and the seed are in the checkpoint.
pub fn override_for_resume(text: &str, origin: &str, items: &[String]) -> Result<TrainConfig> {
    let mut table: toml::Table = text.parse().with_context(|| format!("cannot parse {origin}"))?;
    for item in items {
        let key = item.split_once('=').map_or(item.as_str(), |(k, _)| k).trim();
        if !RESUMABLE.iter().any(|r| if r.ends_with('.') { key.starts_with(r) } else { key == *r }) {
            bail!(
                "--set {key}: a resume may change only ppo.*, total_timesteps, checkpoint_every and eval_episodes \
                 (the method, task and seed are fixed by the checkpoint); train a new run for the rest"
            );
        }
        apply_override(&mut table, item)?;
    }
    checked(table, "--set")
}

/// The configuration `table` holds, validated; `what` names where a bad key came from.
fn checked(table: toml::Table, what: &str) -> Result<TrainConfig> {
    let cfg: TrainConfig = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("{what}: {}", e.to_string().trim_end()))?;
    cfg.validate()?;
    Ok(cfg)
}

/// `task` with `task.<key>=<value>` overrides applied (an evaluation on other dynamics or
/// commands); anything but a task key is refused, as the rest is fixed by the trained run.
pub fn override_task(task: &tasks::TaskParams, items: &[String]) -> Result<tasks::TaskParams> {
    if items.is_empty() {
        return Ok(task.clone());
    }
    let mut table = toml::Table::new();
    table.insert("task".into(), toml::Value::try_from(task)?);
    for item in items {
        if !item.trim_start().starts_with("task.") {
            bail!(
                "--set {item}: only the task can change here (task.<key>=<value>); the rest is fixed by the trained run"
            );
        }
        apply_override(&mut table, item)?;
    }
    let task: tasks::TaskParams = table.remove("task").expect("inserted").try_into()?;
    tasks::make_with(&task).map_err(|e| anyhow::anyhow!("--set: {e}"))?;
    Ok(task)
}

/// `deploy` with `deploy.<key>=<value>` overrides applied (`workbench deploy --set`).
pub fn override_deploy(deploy: &crate::deploy::DeployConfig, items: &[String]) -> Result<crate::deploy::DeployConfig> {
    let mut table = toml::Table::new();
    table.insert("deploy".into(), toml::Value::try_from(deploy)?);
    for item in items {
        if !item.trim_start().starts_with("deploy.") {
            bail!("--set {item}: only the deployment can change here (deploy.<key>=<value>)");
        }
        apply_override(&mut table, item)?;
    }
    let deploy: crate::deploy::DeployConfig = table
        .remove("deploy")
        .expect("inserted")
        .try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("--set: {}", e.message()))?;
    deploy.validate().map_err(anyhow::Error::msg)?;
    Ok(deploy)
}

/// The task a config table names: `task = "x"` or `[task] name = "x"` (default pendulum).
fn task_name(table: &toml::Table) -> String {
    match table.get("task") {
        Some(toml::Value::Table(t)) => t.get("name").and_then(|n| n.as_str()),
        Some(t) => t.as_str(),
        None => None,
    }
    .unwrap_or("pendulum")
    .to_string()
}

/// The family of a registered task: the column of the paper's table, and the PPO, its
/// defaults come from.
pub fn family_of(info: &tasks::registry::TaskInfo) -> Result<Family> {
    Family::named(info.family).map_err(|e| anyhow::anyhow!("task {}: {e}", info.name))
}

/// The `[ppo]` defaults of a family: SB3's for `gymnasium`, rsl_rl's for the robotics ones,
/// with a smaller initial action std where rsl_rl's 1.0 leaves nothing to learn from:
/// - `motion_imitation`: Peng et al.'s 0.125 rad (`imitation_policies.py`, `pi_init_std`), i.e.
///   0.25 at the task's action scale 0.5; at 1.0 every joint is ~0.5 rad off the clip, where
///   `exp(−5 Σ Δq²)` pays nothing;
/// - `handstand`: 0.5, i.e. 0.25 rad; at 0.5 rad of noise per joint and step the robot tumbles
///   out of the stance within a second and the clipped reward is zero on nearly every step;
/// - `velocity`: no entropy bonus. With the reward clipped at zero, a policy that falls earns
///   ~0 and the bonus alone widens its std; at our 3072-sample rollouts (legged_gym's are 98 k)
///   it outweighs the noisy tracking gradient. At rsl_rl's 0.01 seed 0 fell in every episode;
///   without it seeds 0–4 walk 20, 18, 20, 19 and 20 of 20 (results/robotics/NOTES.md);
/// - `shadow_hand`: IsaacGymEnvs' `ShadowHandPPO.yaml` where it is not a GPU's batch: learning
///   rate 5e-4 under an adaptive KL of 0.016, no entropy bonus, rewards scaled by 0.01 (its
///   `scale_value`; a goal pays 250). Its 16384 envs × 8 steps in minibatches of 32768 become
///   256 × 16 in 2 minibatches of 2048: with rsl_rl's 128 × 24 in 4 of 768 the gradient noise
///   alone moved the 20-D Gaussian by KL 0.025 per update at the 1e-5 floor of the adaptive
///   rate, which sat there; minibatches of 2048 let it settle at ~1.5e-4 (probe runs, seed 0).
///   Its `bounds_loss_coef` 1e-4 is rl_games' penalty on the mean past ±1.1. It belongs to the
///   paper's PPO; at this batch it does not keep the trained mean inside (72 % of its entries
///   sit past ±1.1, against 67 % without it; results/shadow_hand/bounds_loss).
pub fn ppo_defaults(family: Family) -> PpoConfig {
    let robotics = |std: f64| PpoConfig { log_std_init: std.ln(), ..PpoConfig::robotics() };
    match family {
        Family::Gymnasium => PpoConfig::default(),
        Family::MotionImitation => robotics(0.25),
        Family::Handstand => robotics(0.5),
        Family::ShadowHand => PpoConfig {
            learning_rate: 5e-4,
            desired_kl: 0.016,
            ent_coef: 0.0,
            reward_scale: 0.01,
            n_envs: 256,
            n_steps: 16,
            batch_size: 256 * 16 / 2,
            num_minibatches: Some(2),
            bounds_loss_coef: 1e-4,
            ..PpoConfig::robotics()
        },
        Family::Velocity => PpoConfig { ent_coef: 0.0, ..PpoConfig::robotics() },
    }
}

/// Put the family's `[ppo]` defaults under the user's `[ppo]` keys (the user's win). A user who
/// sets `batch_size` without `num_minibatches` gets minibatches of that size, not the preset's.
pub fn fill_ppo_for_family(table: &mut toml::Table, family: Family) -> Result<()> {
    let mut defaults = ppo_defaults(family);
    if let Some(toml::Value::Table(user)) = table.get("ppo")
        && user.contains_key("batch_size")
        && !user.contains_key("num_minibatches")
    {
        defaults.num_minibatches = None;
    }
    fill_section(table, "ppo", defaults, "[ppo]")
}

/// `table[key]` = `defaults` under whatever keys the user set there (the user's win).
fn fill_section(table: &mut toml::Table, key: &str, defaults: impl serde::Serialize, example: &str) -> Result<()> {
    let toml::Value::Table(mut merged) = toml::Value::try_from(defaults)? else {
        bail!("the defaults of [{key}] are not a table")
    };
    if let Some(user) = table.remove(key) {
        let toml::Value::Table(user) = user else { bail!("{key} must be a table, e.g. {example}") };
        merge(&mut merged, user);
    }
    table.insert(key.into(), toml::Value::Table(merged));
    Ok(())
}

/// Deep-merge `over` into `base` (tables merge, anything else replaces).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Set `a.b.c=value` in a TOML table; the value is parsed as TOML, falling back to a string.
fn apply_override(table: &mut toml::Table, item: &str) -> Result<()> {
    let Some((key, raw)) = item.split_once('=') else {
        bail!("override '{item}' is not of the form key=value (e.g. ppo.n_steps=1024)");
    };
    let value: toml::Value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let mut parts: Vec<&str> = key.trim().split('.').collect();
    // `task = "velocity"` becomes `[task] name = "velocity"` once an option reaches into it.
    if parts.len() > 1
        && parts[0] == "task"
        && let Some(toml::Value::String(name)) = table.get("task")
    {
        let name = toml::Value::String(name.clone());
        table.insert("task".into(), toml::Value::Table(toml::Table::from_iter([("name".to_string(), name)])));
    }
    let last = parts.pop().filter(|k| !k.is_empty()).with_context(|| format!("override '{item}' has an empty key"))?;
    let mut cur = table;
    for p in parts {
        cur = cur
            .entry(p)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .with_context(|| format!("override '{item}': '{p}' is not a table"))?;
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_reach_nested_fields_and_typos_are_named() {
        let cfg =
            TrainConfig::resolve(None, &["ppo.n_steps=512".into(), "task=reacher".into(), "seed=3".into()]).unwrap();
        assert_eq!((cfg.ppo.n_steps, cfg.task.name.as_str(), cfg.seed), (512, "reacher", 3));
        let err = TrainConfig::resolve(None, &["ppo.n_step=512".into()]).unwrap_err().to_string();
        assert!(err.contains("n_step"), "{err}");
        let err = TrainConfig::from_toml("seed = 1\n[ppo]\nbatchsize = 3\n", "x.toml").unwrap_err().to_string();
        assert!(err.contains("batchsize") && err.contains("line 3"), "{err}");
    }

    #[test]
    fn no_dr_methods_train_their_method_with_the_randomisation_off() {
        let cfg = TrainConfig::resolve(None, &["task=\"velocity\"".into(), "method=\"vanilla_no_dr\"".into()]).unwrap();
        assert_eq!(cfg.task.options.get("domain_randomization"), Some(&toml::Value::Boolean(false)));
        assert_eq!(cfg.resolved_method().unwrap().0.label(), "mlp+none");
        let on = TrainConfig::resolve(None, &["task=\"velocity\"".into()]).unwrap();
        assert!(on.task.options.get("domain_randomization").is_none());
        let err = TrainConfig::resolve(None, &["task=\"ant\"".into(), "method=\"vanilla_no_dr\"".into()])
            .unwrap_err()
            .to_string();
        assert!(err.contains("no domain randomisation"), "{err}");
        let edited = TrainConfig { method: "vanilla_no_dr".into(), ..on };
        assert!(edited.validate().unwrap_err().to_string().contains("task.domain_randomization"));
    }

    #[test]
    fn method_params_default_to_the_paper_and_user_values_win() {
        let cfg = TrainConfig::resolve(None, &["method=\"caps\"".into(), "params.caps.sigma=0.3".into()]).unwrap();
        assert_eq!((cfg.params.caps.sigma, cfg.params.caps.lambda_s), (0.3, 0.5));
        let err = TrainConfig::resolve(None, &["params.caps.sigmaa=0.3".into()]).unwrap_err().to_string();
        assert!(err.contains("sigmaa"), "{err}");
        let err = TrainConfig::resolve(None, &["method=\"lipsnet+capz\"".into()]).unwrap_err().to_string();
        assert!(err.contains("unknown method 'lipsnet+capz'"), "{err}");
        let (m, warnings) =
            TrainConfig::resolve(None, &["method=\"l2c2\"".into(), "params.l2c2.lambda_lower=0.0".into()])
                .unwrap()
                .resolved_method()
                .unwrap();
        assert_eq!(m.regularizer, methods::Regularizer::L2C2);
        assert_eq!(warnings.len(), 1, "λ_lower = 0 turns L2C2 off and must warn");
    }

    #[test]
    fn task_options_come_from_overrides_or_a_table_and_typos_are_named() {
        let set = |items: &[&str]| TrainConfig::resolve(None, &items.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        let cfg =
            set(&["task=velocity", "task.domain_randomization=false", "task.commands.lin_vel_y=[0.0, 0.0]"]).unwrap();
        assert_eq!(cfg.task.name, "velocity");
        assert_eq!(cfg.task.options["domain_randomization"], toml::Value::Boolean(false));
        assert_eq!(TrainConfig::from_toml(&cfg.to_toml(), "t").unwrap(), cfg, "{}", cfg.to_toml());
        let from_file = TrainConfig::from_toml("[task]\nname = \"velocity\"\nepisode_s = 5.0\n", "f").unwrap();
        assert_eq!(from_file.task.options["episode_s"], toml::Value::Float(5.0));
        let err = set(&["task=velocity", "task.domain_randomisation=false"]).unwrap_err().to_string();
        assert!(err.contains("domain_randomisation"), "{err}");
        let err = set(&["task=ant", "task.episode_s=5.0"]).unwrap_err().to_string();
        assert!(err.contains("task.episode_s"), "{err}");
    }

    #[test]
    fn imitation_takes_the_robotics_ppo_and_elu_actor() {
        let cfg = TrainConfig::resolve(None, &["task=imitation".into()]).unwrap();
        assert_eq!(cfg.ppo, PpoConfig { log_std_init: 0.25f64.ln(), ..PpoConfig::robotics() });
        assert_eq!(cfg.params.mlp.hidden, vec![512, 256, 128]);
        assert_eq!(cfg.params.mlp.activation, methods::activation::Activation::Elu);
    }

    #[test]
    fn every_registered_task_has_a_family_and_family_names_are_their_serde_names() {
        for info in tasks::registry() {
            family_of(info).unwrap();
        }
        for f in Family::ALL {
            assert_eq!(toml::Value::try_from(f).unwrap().as_str(), Some(f.name()));
            assert_eq!(Family::named(f.name()), Ok(f));
        }
        assert!(Family::named("gym").unwrap_err().contains("use one of gymnasium, shadow_hand"));
    }

    #[test]
    fn resolved_config_round_trips_through_toml() {
        let cfg = TrainConfig::default();
        assert_eq!(TrainConfig::from_toml(&cfg.to_toml(), "t").unwrap(), cfg);
    }

    #[test]
    fn robotics_families_default_ppo_to_rsl_rl_and_user_keys_win() {
        let user = |text: &str| -> toml::Table { text.parse().unwrap() };
        let resolve = |mut t: toml::Table, family: &str| -> Result<TrainConfig> {
            let family = Family::named(family).map_err(anyhow::Error::msg)?;
            fill_ppo_for_family(&mut t, family)?;
            toml::Value::Table(t).try_into().map_err(|e: toml::de::Error| anyhow::anyhow!("{e}"))
        };
        // No [ppo] at all: the preset, which for velocity has no entropy bonus.
        let velocity = resolve(user("seed = 1"), "velocity").unwrap().ppo;
        assert_eq!(velocity, PpoConfig { ent_coef: 0.0, ..PpoConfig::robotics() });
        // User keys win; the rest stays rsl_rl's.
        let cfg = resolve(user("[ppo]\nn_envs = 4096\nclip_value_loss = false\n"), "handstand").unwrap();
        let want = PpoConfig { n_envs: 4096, clip_value_loss: false, ..ppo_defaults(Family::Handstand) };
        assert_eq!(cfg.ppo, want);
        assert!((cfg.ppo.log_std_init - 0.5f64.ln()).abs() < 1e-12, "handstand starts at std 0.5");
        assert_eq!(cfg.ppo.minibatches(4096 * 24), (4096 * 24 / 4, 4));
        // A batch_size alone means minibatches of that size.
        let cfg = resolve(user("[ppo]\nbatch_size = 100\n"), "shadow_hand").unwrap();
        assert_eq!((cfg.ppo.num_minibatches, cfg.ppo.minibatches(1536)), (None, (100, 16)));
        // Unknown keys are still named.
        let err = resolve(user("[ppo]\nn_stepz = 3\n"), "motion_imitation").unwrap_err().to_string();
        assert!(err.contains("n_stepz"), "{err}");
        // Gymnasium keeps SB3's defaults untouched.
        assert_eq!(resolve(user("seed = 1"), "gymnasium").unwrap().ppo, PpoConfig::default());
        assert_eq!(ppo_defaults(Family::Gymnasium), PpoConfig::default());
        // And through the registry, a Gymnasium task resolves exactly as before.
        assert_eq!(TrainConfig::resolve(None, &[]).unwrap().ppo, PpoConfig::default());
    }
}
