//! The configuration of one training run, from defaults, a TOML file and CLI overrides —
//! in that order — validated before anything is written.

use crate::ppo::PpoConfig;
use crate::seeds;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A training run. Written back resolved as `config.toml` in the run directory.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Registered task name (`workbench tasks`).
    pub task: String,
    /// Method name (`workbench methods`).
    pub method: String,
    pub seed: u64,
    /// Environment steps to train for; rounded up to whole rollouts as SB3 does.
    pub total_timesteps: usize,
    /// Deterministic evaluation episodes after training.
    pub eval_episodes: usize,
    pub ppo: PpoConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            task: "pendulum".into(),
            method: "vanilla".into(),
            seed: 0,
            total_timesteps: 150_000,
            eval_episodes: 10,
            ppo: PpoConfig::default(),
        }
    }
}

/// Methods this build can train.
pub const METHODS: &[&str] = &["vanilla"];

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
        let cfg: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("override: {}", e.to_string().trim_end()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<()> {
        tasks::registry::info(&self.task).map_err(|e| anyhow::anyhow!("task: {e}"))?;
        if !METHODS.contains(&self.method.as_str()) {
            bail!("method: unknown method '{}'; known methods: {}", self.method, METHODS.join(", "));
        }
        if self.total_timesteps == 0 {
            bail!("total_timesteps must be at least 1");
        }
        if self.seed > seeds::MAX_SEED {
            bail!("seed must be at most {}", seeds::MAX_SEED);
        }
        self.ppo.validate()
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a TrainConfig always serialises")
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
        assert_eq!((cfg.ppo.n_steps, cfg.task.as_str(), cfg.seed), (512, "reacher", 3));
        let err = TrainConfig::resolve(None, &["ppo.n_step=512".into()]).unwrap_err().to_string();
        assert!(err.contains("n_step"), "{err}");
        let err = TrainConfig::from_toml("seed = 1\n[ppo]\nbatchsize = 3\n", "x.toml").unwrap_err().to_string();
        assert!(err.contains("batchsize") && err.contains("line 3"), "{err}");
    }

    #[test]
    fn resolved_config_round_trips_through_toml() {
        let cfg = TrainConfig::default();
        assert_eq!(TrainConfig::from_toml(&cfg.to_toml(), "t").unwrap(), cfg);
    }
}
