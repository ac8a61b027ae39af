//! The `[task]` table of a run: the task's name and the keys of its own configuration.
//!
//! In a config file it is either `task = "ant"` (defaults) or a table,
//! `[task] name = "velocity"` plus the task's keys (`domain_randomization = false`, ...).
//! Each task reads the keys into its own `#[serde(deny_unknown_fields, default)]` struct, so
//! a misspelt key is an error that names it.

use crate::TaskError;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Debug, Clone, PartialEq, Default)]
pub struct TaskParams {
    pub name: String,
    /// Every key of the table but `name`, for the task to read.
    pub options: toml::Table,
}

impl TaskParams {
    /// A task with its defaults.
    pub fn named(name: &str) -> Self {
        Self { name: name.to_string(), options: toml::Table::new() }
    }

    /// The options as the task's config struct `C`; errors name the bad key as `task.<key>`.
    pub fn parse<C: serde::de::DeserializeOwned>(&self, task: &'static str) -> Result<C, TaskError> {
        toml::Value::Table(self.options.clone()).try_into().map_err(|e: toml::de::Error| TaskError::Config {
            task,
            reason: e.to_string().trim_end().replace("\n", " "),
        })
    }

    /// For tasks without options: any key is an error naming it.
    pub fn expect_none(&self, task: &'static str) -> Result<(), TaskError> {
        match self.options.keys().next() {
            None => Ok(()),
            Some(key) => Err(TaskError::Config {
                task,
                reason: format!("unknown key `task.{key}`: this task takes no options (set only task.name)"),
            }),
        }
    }
}

impl Serialize for TaskParams {
    /// A bare name when there are no options (the form every Gymnasium config uses), else a table.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.options.is_empty() {
            return s.serialize_str(&self.name);
        }
        let mut table = toml::Table::new();
        table.insert("name".into(), toml::Value::String(self.name.clone()));
        table.extend(self.options.clone());
        table.serialize(s)
    }
}

impl<'de> Deserialize<'de> for TaskParams {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(name) => Ok(Self::named(&name)),
            toml::Value::Table(mut table) => match table.remove("name") {
                Some(toml::Value::String(name)) => Ok(Self { name, options: table }),
                Some(other) => Err(D::Error::custom(format!("task.name must be a string, not {other}"))),
                None => Err(D::Error::custom("the [task] table needs a `name` (e.g. name = \"velocity\")")),
            },
            other => Err(D::Error::custom(format!("task must be a name or a table, not {other}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize, PartialEq, Default)]
    #[serde(deny_unknown_fields, default)]
    struct Toy {
        speed: f64,
    }

    #[test]
    fn name_or_table_round_trips_and_bad_keys_are_named() {
        #[derive(Serialize, Deserialize, Debug, PartialEq)]
        struct Wrap {
            task: TaskParams,
        }
        let plain: Wrap = toml::from_str("task = \"ant\"").unwrap();
        assert_eq!(plain.task, TaskParams::named("ant"));
        assert_eq!(toml::to_string(&plain).unwrap().trim(), "task = \"ant\"");
        let table: Wrap = toml::from_str("[task]\nname = \"velocity\"\nspeed = 2.0\n").unwrap();
        assert_eq!(table.task.parse::<Toy>("velocity").unwrap(), Toy { speed: 2.0 });
        assert_eq!(toml::from_str::<Wrap>(&toml::to_string(&table).unwrap()).unwrap(), table);
        let mut bad = table.task.clone();
        bad.options.insert("sped".into(), toml::Value::Float(1.0));
        let err = bad.parse::<Toy>("velocity").unwrap_err().to_string();
        assert!(err.contains("sped"), "{err}");
        let err = table.task.expect_none("ant").unwrap_err().to_string();
        assert!(err.contains("task.speed"), "{err}");
        assert!(toml::from_str::<Wrap>("[task]\nspeed = 1.0\n").unwrap_err().to_string().contains("name"));
    }
}
