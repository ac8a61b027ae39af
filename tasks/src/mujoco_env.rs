//! What the MuJoCo tasks share: the embedded models, state setting and frame-skipped stepping,
//! as Gymnasium's `MujocoEnv` does them.

use crate::{BoxSpace, TaskError, TaskRng, TaskSpec, TaskState, TimeLimit};
use mujoco_rs::prelude::*;
use rand::SeedableRng;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The simulation of one environment, with its own copy of the compiled model so that domain
/// randomisation can change this env's masses, friction and gains (`MjData<Arc<_>>` cannot).
pub type Physics = MjData<Box<MjModel>>;

/// MJCF models written by this project (models/), embedded in the binary.
pub const MODELS: &[(&str, &str)] = &[
    ("reacher", include_str!("../../models/reacher.xml")),
    ("ant", include_str!("../../models/ant.xml")),
    ("go1", include_str!("../../models/go1.xml")),
    ("lunar", include_str!("../../models/lunar.xml")),
    ("hand", include_str!("../../models/hand.xml")),
];

/// The MJCF text of an embedded model.
pub fn model_xml(name: &str) -> Option<&'static str> {
    MODELS.iter().find(|(n, _)| *n == name).map(|(_, xml)| *xml)
}

/// Compile each embedded model once per process; every environment copies it ([`own_copy`]).
pub fn shared_model(task: &'static str, model: &'static str) -> Result<Arc<MjModel>, TaskError> {
    static CACHE: OnceLock<Mutex<HashMap<&'static str, Arc<MjModel>>>> = OnceLock::new();
    let mut cache = CACHE.get_or_init(Default::default).lock().expect("model cache poisoned");
    if let Some(m) = cache.get(model) {
        return Ok(m.clone());
    }
    let xml =
        model_xml(model).ok_or_else(|| TaskError::Model { task, reason: format!("no embedded model '{model}'") })?;
    let compiled = MjModel::from_xml_string(xml).map_err(|e| TaskError::Model { task, reason: e.to_string() })?;
    let compiled = Arc::new(compiled);
    cache.insert(model, compiled.clone());
    Ok(compiled)
}

/// A model copy this env owns (`mj_copyModel`): bitwise the shared one until changed.
pub fn own_copy(model: &Arc<MjModel>) -> Box<MjModel> {
    Box::new(MjModel::clone(model))
}

/// One MuJoCo environment: simulation data, initial state, frame skip, and the episode's
/// generator and clock — what every MuJoCo task has, so each task file holds only its own
/// observation, reward and reset distribution.
pub struct Sim {
    pub data: Physics,
    pub init_qpos: Vec<f64>,
    pub init_qvel: Vec<f64>,
    pub frame_skip: usize,
    pub rng: TaskRng,
    pub limit: TimeLimit,
    /// Warnings counted before the last reset (`mj_resetData` clears MuJoCo's counters).
    past_warnings: u64,
}

impl Sim {
    pub fn new(model: Arc<MjModel>, frame_skip: usize, max_episode_steps: usize) -> Self {
        let data = MjData::new(own_copy(&model));
        let init_qpos = data.qpos().to_vec();
        let init_qvel = data.qvel().to_vec();
        Self {
            data,
            init_qpos,
            init_qvel,
            frame_skip,
            rng: TaskRng::seed_from_u64(0),
            limit: TimeLimit::new(max_episode_steps),
            past_warnings: 0,
        }
    }

    /// The spec of a task on this simulation: unbounded observations, symmetric action bounds.
    pub fn spec(
        &self,
        name: &'static str,
        obs_dim: usize,
        act_dim: usize,
        act_bound: f32,
        reward_terms: &'static [&'static str],
    ) -> TaskSpec {
        TaskSpec {
            name,
            observation: BoxSpace::symmetric(obs_dim, f32::INFINITY),
            action: BoxSpace::symmetric(act_dim, act_bound),
            control_dt: self.dt(),
            max_episode_steps: self.limit.max,
            substeps: self.frame_skip,
            reward_terms,
            critic_obs_dim: 0,
        }
    }

    /// The task state: generator, episode clock and simulation.
    pub fn save_state(&self) -> TaskState {
        TaskState {
            rng: self.rng.clone(),
            elapsed: self.limit.elapsed,
            values: self.save(),
            extra: Vec::new(),
            task: None,
        }
    }

    pub fn load_state(&mut self, s: &TaskState, task: &'static str) -> Result<(), TaskError> {
        self.load(&s.values, task)?;
        self.rng = s.rng.clone();
        self.limit.elapsed = s.elapsed;
        Ok(())
    }

    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// Seconds per control step: `timestep * frame_skip`.
    pub fn dt(&self) -> f64 {
        self.model().opt().timestep * self.frame_skip as f64
    }

    /// Gymnasium's `set_state`: reset the data, write qpos/qvel, run `mj_forward`.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.past_warnings += self.current_warnings();
        self.data.reset();
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
    }

    /// Gymnasium's `do_simulation`: write ctrl, then `frame_skip` calls of `mj_step`.
    /// MuJoCo clamps `ctrl` to `ctrlrange` for ctrl-limited actuators.
    pub fn do_simulation(&mut self, action: &[f32]) {
        for (c, a) in self.data.ctrl_mut().iter_mut().zip(action) {
            *c = *a as f64;
        }
        for _ in 0..self.frame_skip {
            self.data.step();
        }
    }

    /// The full integration state (`mjSTATE_INTEGRATION`: time, qpos, qvel, act, warm start,
    /// controls, applied forces, ...) followed by the body positions `xpos`. After `mj_step`
    /// those are the kinematics of the last evaluation inside the step, not of the final qpos,
    /// and Gymnasium's rewards read them (`get_body_com`), so they are part of the state.
    pub fn save(&self) -> Vec<f64> {
        let mut values = self.data.state(MjtState::mjSTATE_INTEGRATION as u32).into_vec();
        values.extend(self.data.xpos().iter().flatten());
        values
    }

    /// Restore [`Sim::save`]: the state, the derived quantities by `mj_forward` (the state set
    /// again so the forward pass leaves no trace), then the saved `xpos`.
    pub fn load(&mut self, values: &[f64], task: &'static str) -> Result<(), TaskError> {
        let spec = MjtState::mjSTATE_INTEGRATION as u32;
        let n_state = self.model().state_size(spec);
        let n_xpos = 3 * self.data.xpos().len();
        if values.len() != n_state + n_xpos {
            let reason = format!("{} values, the model's state has {}", values.len(), n_state + n_xpos);
            return Err(TaskError::State { task, reason });
        }
        let (state, xpos) = values.split_at(n_state);
        let err = |e: MjDataError| TaskError::State { task, reason: e.to_string() };
        self.data.set_state(state, spec).map_err(err)?;
        self.data.forward();
        self.data.set_state(state, spec).map_err(err)?;
        // SAFETY: xpos holds nbody×3 doubles, the length checked above; no other borrow is live.
        let dst = unsafe { std::slice::from_raw_parts_mut(self.data.ffi_mut().xpos, n_xpos) };
        dst.copy_from_slice(xpos);
        Ok(())
    }

    /// World position of a body frame (Gymnasium's `get_body_com`, which reads `xpos`).
    pub fn body_xpos(&self, body: usize) -> [f64; 3] {
        self.data.xpos()[body]
    }

    /// Id of a named body; the embedded models are ours, so a missing name is a bug.
    pub fn body_id(&self, name: &str) -> usize {
        self.model()
            .name_to_id(MjtObjBase::mjOBJ_BODY, name)
            .unwrap_or_else(|| panic!("embedded model has no body '{name}'"))
    }

    /// MuJoCo's own instability warnings (bad qpos/qvel/qacc: it reset the state), in total.
    pub fn instability_warnings(&self) -> u64 {
        self.past_warnings + self.current_warnings()
    }

    fn current_warnings(&self) -> u64 {
        let w = &self.data.ffi().warning;
        [MjtWarning::mjWARN_BADQPOS, MjtWarning::mjWARN_BADQVEL, MjtWarning::mjWARN_BADQACC]
            .iter()
            .map(|k| w[*k as usize].number.max(0) as u64)
            .sum()
    }
}

/// `Σ a²` in f64, the quantity every control cost is built on.
pub fn sum_squares(action: &[f32]) -> f64 {
    action.iter().map(|a| (*a as f64).powi(2)).sum()
}

/// World poses of every geom at one instant (`geom_xpos`, row-major `geom_xmat`), what a viewer
/// needs to draw a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GeomPoses {
    pub time: f64,
    pub pos: Vec<[f64; 3]>,
    pub mat: Vec<[f64; 9]>,
}

pub fn geom_poses(data: &Physics) -> GeomPoses {
    GeomPoses { time: data.time(), pos: data.geom_xpos().to_vec(), mat: data.geom_xmat().to_vec() }
}

/// Address in `sensordata` of a named sensor, or a model error naming it.
pub fn sensor_adr(model: &MjModel, task: &'static str, name: &str) -> Result<usize, TaskError> {
    let id = model
        .name_to_id(MjtObjBase::mjOBJ_SENSOR, name)
        .ok_or_else(|| TaskError::Model { task, reason: format!("the model has no sensor '{name}'") })?;
    Ok(model.sensor_adr()[id] as usize)
}

/// Id of a named object, or a model error naming it.
pub fn object_id(model: &MjModel, task: &'static str, kind: MjtObjBase, name: &str) -> Result<usize, TaskError> {
    model
        .name_to_id(kind, name)
        .ok_or_else(|| TaskError::Model { task, reason: format!("the model has no {kind:?} '{name}'") })
}
