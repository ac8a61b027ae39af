//! Named trainable variables, saved and loaded as safetensors.

use candle_core::{DType, Device, Result, Tensor, Var};
use std::collections::HashMap;
use std::path::Path;

/// Every trainable variable of a model, by name. Names are unique; insertion order is kept
/// so optimiser state lines up with variables deterministically.
#[derive(Default)]
pub struct ParamStore {
    vars: Vec<(String, Var)>,
}

impl ParamStore {
    pub fn new() -> Self {
        Self::default()
    }

    /// Register a new variable initialised from `values` (shape `shape`).
    pub fn add(&mut self, name: impl Into<String>, values: Vec<f32>, shape: &[usize]) -> Result<Var> {
        let name = name.into();
        assert!(self.vars.iter().all(|(n, _)| *n != name), "parameter '{name}' registered twice");
        let var = Var::from_tensor(&Tensor::from_vec(values, shape, &Device::Cpu)?)?;
        self.vars.push((name, var.clone()));
        Ok(var)
    }

    pub fn vars(&self) -> Vec<Var> {
        self.vars.iter().map(|(_, v)| v.clone()).collect()
    }

    pub fn named(&self) -> &[(String, Var)] {
        &self.vars
    }

    pub fn get(&self, name: &str) -> Option<&Var> {
        self.vars.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// Number of scalar parameters.
    pub fn count(&self) -> usize {
        self.vars.iter().map(|(_, v)| v.elem_count()).sum()
    }

    /// The variables as named tensors (for a checkpoint that adds more tensors).
    pub fn tensors(&self) -> HashMap<String, Tensor> {
        self.vars.iter().map(|(n, v)| (n.clone(), v.as_tensor().clone())).collect()
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        candle_core::safetensors::save(&self.tensors(), path)
    }

    /// Overwrite every variable from a safetensors file written by [`ParamStore::save`] for
    /// the same architecture; a missing name or a shape mismatch is an error.
    pub fn load(&self, path: &Path) -> Result<()> {
        self.load_map(&candle_core::safetensors::load(path, &Device::Cpu)?)
    }

    /// Overwrite every variable from `map` (extra entries are ignored).
    pub fn load_map(&self, map: &HashMap<String, Tensor>) -> Result<()> {
        for (name, var) in &self.vars {
            let t =
                map.get(name).ok_or_else(|| candle_core::Error::Msg(format!("checkpoint has no tensor '{name}'")))?;
            if t.dims() != var.dims() {
                return Err(candle_core::Error::Msg(format!(
                    "checkpoint tensor '{name}' has shape {:?}, the model expects {:?}",
                    t.dims(),
                    var.dims()
                )));
            }
            var.set(&t.to_dtype(DType::F32)?)?;
        }
        Ok(())
    }
}
