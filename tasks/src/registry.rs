//! Task names -> constructors (with each task's default configuration).

use crate::ant::{Ant, AntConfig};
use crate::deploy::Deployment;
use crate::imitation::Imitation;
use crate::pendulum::{Pendulum, PendulumConfig};
use crate::reacher::{Reacher, ReacherConfig};
use crate::velocity::Velocity;
use crate::{Task, TaskError, TaskParams};

/// One registry entry.
pub struct TaskInfo {
    pub name: &'static str,
    pub summary: &'static str,
    /// The reference definition the task reproduces.
    pub reference: &'static str,
    /// Training budget the paper used, in environment steps.
    pub paper_steps: usize,
    /// Column of the paper's hyperparameter table the task's method defaults come from
    /// (`gymnasium`, `shadow_hand`, `motion_imitation`, `velocity`, `handstand`).
    pub family: &'static str,
    /// Build the task from its `[task]` table (`TaskParams::parse` into the task's config).
    pub make: fn(&TaskParams) -> Result<Box<dyn Task>, TaskError>,
    /// Deployment on held-out dynamics (`workbench deploy`), for the robots that have one.
    pub deploy: Option<Deployment>,
}

/// The paper: "*Velocity* and *ShadowHand* are trained for 300M timesteps".
const PAPER_SHADOW_HAND_STEPS: usize = 300_000_000;

pub fn registry() -> &'static [TaskInfo] {
    &[
        TaskInfo {
            name: "pendulum",
            summary: "swing a pendulum up and hold it (analytic)",
            reference: "Gymnasium Pendulum-v1",
            paper_steps: 150_000,
            family: "gymnasium",
            make: |p| {
                p.expect_none("pendulum")?;
                Ok(Box::new(Pendulum::new(PendulumConfig::default())))
            },
            deploy: None,
        },
        TaskInfo {
            name: "reacher",
            summary: "two-link arm reaches a random target (MuJoCo)",
            reference: "Gymnasium Reacher-v4",
            paper_steps: 400_000,
            family: "gymnasium",
            make: |p| {
                p.expect_none("reacher")?;
                Ok(Box::new(Reacher::new(ReacherConfig::default())?))
            },
            deploy: None,
        },
        TaskInfo {
            name: "ant",
            summary: "quadruped runs forward (MuJoCo)",
            reference: "Gymnasium Ant-v4",
            paper_steps: 400_000,
            family: "gymnasium",
            make: |p| {
                p.expect_none("ant")?;
                Ok(Box::new(Ant::new(AntConfig::default())?))
            },
            deploy: None,
        },
        TaskInfo {
            name: "lunar",
            summary: "land between the flags with a main and two side engines (planar MuJoCo)",
            reference: "Gymnasium LunarLanderContinuous-v3 (Box2D), re-created in MuJoCo; deltas in tasks/src/lunar.rs",
            paper_steps: 400_000,
            family: "gymnasium",
            make: |p| {
                p.expect_none("lunar")?;
                Ok(Box::new(crate::lunar::Lunar::new()?))
            },
            deploy: None,
        },
        TaskInfo {
            name: "shadow_hand",
            summary: "a Shadow-class hand turns a cube to goal orientations (MuJoCo)",
            reference: "IsaacGymEnvs ShadowHand (full_state observations), on our mesh-free hand model",
            paper_steps: PAPER_SHADOW_HAND_STEPS,
            family: "shadow_hand",
            make: |p| Ok(Box::new(crate::shadow_hand::ShadowHand::from_params(p)?)),
            deploy: Some(crate::shadow_hand::DEPLOYMENT),
        },
        TaskInfo {
            name: "velocity",
            summary: "Go1-class quadruped tracks velocity commands, with domain randomisation (MuJoCo)",
            reference: "legged_gym flat velocity tracking (Rudin et al. 2021) without the action-rate term",
            paper_steps: 300_000_000,
            family: "velocity",
            make: |p| Ok(Box::new(Velocity::from_params(p)?)),
            deploy: Some(crate::quadruped::DEPLOYMENT),
        },
        TaskInfo {
            name: "handstand",
            summary: "Go1-class quadruped stands on its hind legs, with domain randomisation (MuJoCo)",
            reference: "MuJoCo Playground Go1Footstand, contact cost on the lifted feet, plus the paper's regularisers",
            paper_steps: 150_000_000,
            family: "handstand",
            make: |p| Ok(Box::new(crate::handstand::Handstand::from_params(p)?)),
            deploy: Some(crate::quadruped::DEPLOYMENT),
        },
        TaskInfo {
            name: "imitation",
            summary: "Go1-class quadruped imitates the dog_pace clip retargeted from Laikago, with domain randomisation (MuJoCo)",
            reference: "Peng et al. 2020 motion imitation (motion_imitation imitation_task.py), 50 Hz, no action filter",
            // The paper: "Motion Imitation and Handstand task are trained for 150M timesteps".
            paper_steps: 150_000_000,
            family: "motion_imitation",
            make: |p| Ok(Box::new(Imitation::from_params(p)?)),
            deploy: Some(crate::quadruped::DEPLOYMENT),
        },
    ]
}

/// The names of all registered tasks, comma-separated (for error messages).
pub fn known_names() -> String {
    registry().iter().map(|t| t.name).collect::<Vec<_>>().join(", ")
}

pub fn info(name: &str) -> Result<&'static TaskInfo, TaskError> {
    registry()
        .iter()
        .find(|t| t.name == name)
        .ok_or_else(|| TaskError::UnknownTask { name: name.to_string(), known: known_names() })
}

/// Build a task by name, with its defaults.
pub fn make(name: &str) -> Result<Box<dyn Task>, TaskError> {
    make_with(&TaskParams::named(name))
}

/// Build the task a `[task]` table names, with its options.
pub fn make_with(params: &TaskParams) -> Result<Box<dyn Task>, TaskError> {
    let info = info(&params.name)?;
    let Some(filter) = params.options.get(crate::action_filter::OPTION) else { return (info.make)(params) };
    // `task.action_filter` wraps whichever task in the filter; the task never sees the key.
    let spec: crate::action_filter::FilterSpec = filter.clone().try_into().map_err(|e: toml::de::Error| {
        TaskError::Config { task: info.name, reason: format!("task.action_filter: {}", e.to_string().trim_end()) }
    })?;
    let mut inner = params.clone();
    inner.options.remove(crate::action_filter::OPTION);
    Ok(Box::new(crate::action_filter::Filtered::new((info.make)(&inner)?, &spec)?))
}
