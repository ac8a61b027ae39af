//! `workbench export`: a trained policy as an ONNX file, to run on a robot without the workbench.
//!
//! The graph computes what evaluation feeds the environment, and nothing else:
//! raw observation → the run's frozen normaliser `(x − mean)/(std + eps)`, when it has one →
//! the actor mean (`methods::frozen`: Local SN's and Liu-Lipschitz's weight normalisations
//! folded into the weights) → clipped to the action bounds. LipsNet's output
//! K(h)·f(h)/(‖J_f(h)‖_F + ε) stays a function of the input, so its Jacobian is built from
//! ordinary ops as the workbench builds it: J = W_L·diag(φ'(z_{L−1}))⋯diag(φ'(z₁))·W₁, from
//! the output side, with φ' as the same ops (docs/methods.md §4.6).
//!
//! One input `observation` (batch, obs_dim) and one output `action` (batch, act_dim), both f32;
//! standard ONNX opset 13 only, so any runtime loads it. The run's task, method and seed ride
//! along as metadata.

use crate::policy::Policy;
use anyhow::{Context, Result, bail};
use methods::{Activation, Dense, FrozenActor, FrozenMlp};
use prost::Message;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use tasks::BoxSpace;
use tract_onnx::pb;
use tract_onnx::prelude::*;

pub const INPUT: &str = "observation";
pub const OUTPUT: &str = "action";
/// ONNX opset 13 (IR version 7): the oldest with `Unsqueeze` taking its axes as an input,
/// old enough for every current runtime.
const OPSET: i64 = 13;
const IR_VERSION: i64 = 7;

/// The nodes and constants of a graph under construction; every value gets a fresh name.
#[derive(Default)]
struct Graph {
    nodes: Vec<pb::NodeProto>,
    initializers: Vec<pb::TensorProto>,
    count: usize,
    /// Scalar constants by their f32 bits, so each value is stored once.
    scalars: std::collections::HashMap<u32, String>,
}

fn float_tensor(name: &str, values: Vec<f32>, dims: &[usize]) -> pb::TensorProto {
    pb::TensorProto {
        name: name.to_string(),
        dims: dims.iter().map(|d| *d as i64).collect(),
        data_type: pb::tensor_proto::DataType::Float as i32,
        float_data: values,
        ..Default::default()
    }
}

fn int_attr(name: &str, i: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i,
        ..Default::default()
    }
}

fn ints_attr(name: &str, ints: Vec<i64>) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Ints as i32,
        ints,
        ..Default::default()
    }
}

impl Graph {
    fn fresh(&mut self, hint: &str) -> String {
        self.count += 1;
        format!("{hint}_{}", self.count)
    }

    /// A float constant of shape `dims` (`&[]` for a scalar).
    fn constant(&mut self, hint: &str, values: Vec<f32>, dims: &[usize]) -> String {
        let name = self.fresh(hint);
        self.initializers.push(float_tensor(&name, values, dims));
        name
    }

    fn scalar(&mut self, v: f64) -> String {
        let v = v as f32;
        if let Some(name) = self.scalars.get(&v.to_bits()) {
            return name.clone();
        }
        let name = self.constant("c", vec![v], &[]);
        self.scalars.insert(v.to_bits(), name.clone());
        name
    }

    /// An int64 vector constant (`Unsqueeze`'s axes).
    fn ints(&mut self, hint: &str, values: Vec<i64>) -> String {
        let name = self.fresh(hint);
        self.initializers.push(pb::TensorProto {
            name: name.clone(),
            dims: vec![values.len() as i64],
            data_type: pb::tensor_proto::DataType::Int64 as i32,
            int64_data: values,
            ..Default::default()
        });
        name
    }

    /// One node of `op` on `inputs`; returns its output's name.
    fn op_with(&mut self, op: &str, inputs: &[&str], attribute: Vec<pb::AttributeProto>) -> String {
        let out = self.fresh(&op.to_lowercase());
        self.node(op, inputs, attribute, out)
    }

    /// One node whose output is called `out`.
    fn node(&mut self, op: &str, inputs: &[&str], attribute: Vec<pb::AttributeProto>, out: String) -> String {
        self.nodes.push(pb::NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![out.clone()],
            name: out.clone(),
            op_type: op.into(),
            attribute,
            ..Default::default()
        });
        out
    }

    fn op(&mut self, op: &str, inputs: &[&str]) -> String {
        self.op_with(op, inputs, Vec::new())
    }

    /// x·Wᵀ + b for a (batch, in) `x`, as one `Gemm` on W as stored, (out, in). Returns the
    /// output and the weight's name (LipsNet's Jacobian reuses the weight).
    fn dense(&mut self, x: &str, layer: &Dense) -> (String, String) {
        let w = self.constant("weight", layer.weight.clone(), &[layer.out_dim, layer.in_dim]);
        let b = self.constant("bias", layer.bias.clone(), &[layer.out_dim]);
        (self.op_with("Gemm", &[x, &w, &b], vec![int_attr("transB", 1)]), w)
    }

    fn activation(&mut self, act: Activation, z: &str) -> String {
        match act {
            Activation::Tanh => self.op("Tanh", &[z]),
            Activation::Relu => self.op("Relu", &[z]),
            Activation::Elu => self.op("Elu", &[z]),
        }
    }

    /// φ'(z) as `methods::Activation::derivative` computes it; `h` = φ(z).
    fn activation_derivative(&mut self, act: Activation, z: &str, h: &str) -> String {
        let zero = self.scalar(0.0);
        let one = self.scalar(1.0);
        match act {
            Activation::Tanh => {
                let h2 = self.op("Mul", &[h, h]);
                self.op("Sub", &[&one, &h2])
            }
            Activation::Relu => {
                let positive = self.op("Greater", &[z, &zero]);
                self.op_with("Cast", &[&positive], vec![int_attr("to", pb::tensor_proto::DataType::Float as i64)])
            }
            Activation::Elu => {
                let positive = self.op("Greater", &[z, &zero]);
                let negative_part = self.op("Min", &[z, &zero]);
                let exp = self.op("Exp", &[&negative_part]);
                self.op("Where", &[&positive, &one, &exp])
            }
        }
    }

    /// relu(x) + log(1 + e^−|x|), the overflow-free softplus the workbench uses.
    fn softplus(&mut self, x: &str) -> String {
        let one = self.scalar(1.0);
        let abs = self.op("Abs", &[x]);
        let neg = self.op("Neg", &[&abs]);
        let exp = self.op("Exp", &[&neg]);
        let sum = self.op("Add", &[&one, &exp]);
        let log = self.op("Log", &[&sum]);
        let relu = self.op("Relu", &[x]);
        self.op("Add", &[&relu, &log])
    }

    /// `activation(layer(·))` through `layers`.
    fn hidden(&mut self, x: &str, layers: &[Dense], act: Activation) -> String {
        let mut h = x.to_string();
        for layer in layers {
            let (z, _) = self.dense(&h, layer);
            h = self.activation(act, &z);
        }
        h
    }

    fn mlp(&mut self, x: &str, m: &FrozenMlp) -> String {
        let h = self.hidden(x, &m.hidden, m.activation);
        self.dense(&h, &m.output).0
    }

    /// K(h)·f(h)/(sqrt(Σ J² + tiny) + ε), as `methods::lipsnet::LipsNet::forward`.
    fn lipsnet(&mut self, h: &str, f: &FrozenMlp, k: &FrozenMlp, eps: f64, norm_tiny: f64) -> String {
        // f's forward, keeping φ'(z_l) as (B, 1, H_l) for the Jacobian.
        let mut x = h.to_string();
        let mut hidden = Vec::with_capacity(f.hidden.len()); // (weight, φ'(z) as (B, 1, H))
        let axis1 = self.ints("axes", vec![1]);
        for layer in &f.hidden {
            let (z, w) = self.dense(&x, layer);
            x = self.activation(f.activation, &z);
            let d = self.activation_derivative(f.activation, &z, &x);
            hidden.push((w, self.op("Unsqueeze", &[&d, &axis1])));
        }
        let (f_value, w_out) = self.dense(&x, &f.output);
        // G ← (G·φ'(z_l)) @ W_l from G = W_out: (out, H) then (B, out, H_{l−1}) by broadcasting.
        let norm = if f.hidden.is_empty() {
            // No hidden layer: J = W_out for every input, so its norm is a constant.
            let sq: f64 = f.output.weight.iter().map(|w| (*w as f64).powi(2)).sum();
            self.scalar((sq + norm_tiny).sqrt())
        } else {
            let mut g = w_out;
            for (w, d) in hidden.iter().rev() {
                let scaled = self.op("Mul", &[&g, d]);
                g = self.op("MatMul", &[&scaled, w]);
            }
            let sq =
                self.op_with("ReduceSumSquare", &[&g], vec![ints_attr("axes", vec![1, 2]), int_attr("keepdims", 0)]);
            let tiny = self.scalar(norm_tiny);
            let sq = self.op("Add", &[&sq, &tiny]);
            let norm = self.op("Sqrt", &[&sq]);
            self.op("Unsqueeze", &[&norm, &axis1])
        };
        let eps = self.scalar(eps);
        let denom = self.op("Add", &[&norm, &eps]);
        let k_raw = self.mlp(h, k);
        let k_value = self.softplus(&k_raw);
        let kf = self.op("Mul", &[&k_value, &f_value]);
        self.op("Div", &[&kf, &denom])
    }
}

fn tensor_value_info(name: &str, width: usize) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    let dim = |value| Dimension { value: Some(value), ..Default::default() };
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: vec![dim(Value::DimParam("batch".into())), dim(Value::DimValue(width as i64))],
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// The ONNX model of `policy`'s deterministic action, clipped to `action`; `metadata` is stored
/// as the model's key/value properties.
pub fn policy_model(policy: &Policy, action: &BoxSpace, metadata: &[(&str, String)]) -> Result<pb::ModelProto> {
    if action.dim() != policy.act_dim {
        bail!("the action bounds have {} dimensions, the policy {}", action.dim(), policy.act_dim);
    }
    let mut g = Graph::default();
    let mut x = INPUT.to_string();
    if let Some(norm) = &policy.obs_norm {
        let d = norm.dim();
        let mean = g.constant("obs_mean", norm.mean.iter().map(|m| *m as f32).collect(), &[d]);
        let scale = g.constant("obs_scale", norm.scale().into_iter().map(|s| s as f32).collect(), &[d]);
        let centred = g.op("Sub", &[&x, &mean]);
        x = g.op("Mul", &[&centred, &scale]);
    }
    let mean = match policy.actor.frozen()? {
        FrozenActor::Mlp(m) => g.mlp(&x, &m),
        FrozenActor::LipsNet { extractor, extractor_activation, f, k, eps, norm_tiny } => {
            let h = g.hidden(&x, &extractor, extractor_activation);
            g.lipsnet(&h, &f, &k, eps, norm_tiny)
        }
    };
    let low = g.constant("action_low", action.low.clone(), &[action.dim()]);
    let high = g.constant("action_high", action.high.clone(), &[action.dim()]);
    let above_low = g.op("Max", &[&mean, &low]);
    g.node("Min", &[&above_low, &high], Vec::new(), OUTPUT.into());

    let graph = pb::GraphProto {
        name: "workbench_policy".into(),
        node: g.nodes,
        initializer: g.initializers,
        input: vec![tensor_value_info(INPUT, policy.obs_dim)],
        output: vec![tensor_value_info(OUTPUT, policy.act_dim)],
        doc_string: "deterministic policy: normalised observation -> actor mean -> clipped to the action bounds".into(),
        ..Default::default()
    };
    Ok(pb::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![pb::OperatorSetIdProto { domain: String::new(), version: OPSET }],
        producer_name: "workbench".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        graph: Some(graph),
        metadata_props: metadata
            .iter()
            .map(|(k, v)| pb::StringStringEntryProto { key: k.to_string(), value: v.clone() })
            .collect(),
        ..Default::default()
    })
}

/// Write `model` to `path` (atomically: a file that exists is complete).
pub fn write(model: &pb::ModelProto, path: &std::path::Path) -> Result<()> {
    crate::run::write_atomic(path, &model.encode_to_vec())
}

/// `n` observations around what the policy was trained on: per dimension mean + 2·std·N(0, 1),
/// with the normaliser's statistics when the run has one and mean 0, std 1 otherwise.
pub fn probe_observations(policy: &Policy, n: usize, seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let d = policy.obs_dim;
    (0..n * d)
        .map(|i| {
            let z: f64 = StandardNormal.sample(&mut rng);
            let (mean, std) = policy.obs_norm.as_ref().map_or((0.0, 1.0), |nm| (nm.mean[i % d], nm.var[i % d].sqrt()));
            (mean + 2.0 * std * z) as f32
        })
        .collect()
}

/// The workbench's own deterministic actions for `obs` (row-major), clipped as evaluation does.
pub fn reference_actions(policy: &Policy, action: &BoxSpace, obs: &[f32]) -> Result<Vec<f32>> {
    let mut a = policy.act_mean(obs)?;
    for row in a.chunks_mut(policy.act_dim) {
        action.clip(row);
    }
    Ok(a)
}

/// Run the ONNX file at `path` with tract on `obs` (row-major, `obs_dim` wide).
pub fn run_onnx(path: &std::path::Path, obs: &[f32], obs_dim: usize) -> Result<Vec<f32>> {
    let rows = obs.len() / obs_dim;
    let plan = tract_onnx::onnx()
        .model_for_path(path)
        .and_then(|m| m.with_input_fact(0, f32::fact([rows, obs_dim]).into()))
        .and_then(|m| m.into_optimized())
        .and_then(|m| m.into_runnable())
        .with_context(|| format!("tract cannot load {}", path.display()))?;
    let out = plan.run(tvec!(Tensor::from_shape(&[rows, obs_dim], obs)?.into()))?;
    Ok(out[0].to_plain_array_view::<f32>()?.iter().copied().collect())
}

/// max |a − b| over the elements; NaN if any difference is NaN (`f32::max` would drop it).
pub fn max_abs_difference(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, |m, d| if d.is_nan() || d > m { d } else { m })
}

/// Largest |ONNX − workbench| over `n` probe observations (and their action dimensions).
pub fn round_trip_error(policy: &Policy, action: &BoxSpace, path: &std::path::Path, n: usize) -> Result<f32> {
    let obs = probe_observations(policy, n, 0);
    let want = reference_actions(policy, action, &obs)?;
    let got = run_onnx(path, &obs, policy.obs_dim)?;
    if got.len() != want.len() {
        bail!("the ONNX policy returned {} values for {} expected", got.len(), want.len());
    }
    Ok(max_abs_difference(&got, &want))
}

/// The round-trip bound `export` holds a file to (the acceptance: 1e-5).
pub const TOLERANCE: f32 = 1e-5;

/// What [`export`] wrote and measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ExportReport {
    pub path: std::path::PathBuf,
    pub obs_dim: usize,
    pub act_dim: usize,
    pub nodes: usize,
    pub bytes: usize,
    pub obs_normalized: bool,
    /// Probe observations of the round-trip check (0: not checked).
    pub checked: usize,
    pub max_abs_error: Option<f32>,
}

/// Export the run in `dir` to `out`. With `check > 0`, tract runs the file on that many probe
/// observations first, and the file is moved into place only if it agrees with the workbench
/// within [`TOLERANCE`].
pub fn export(dir: &std::path::Path, out: &std::path::Path, check: usize) -> Result<ExportReport> {
    let loaded = crate::run::load(dir)?;
    if let Some(filter) = loaded.config.task.options.get(tasks::action_filter::OPTION) {
        // The ONNX graph is the policy alone; a filter's state would have to be an input and
        // an output of every call, which a deployment stack rarely threads through.
        bail!(
            "{} was trained with task.action_filter = {filter}: the exported policy would miss the filter it learnt \
             with. Export refuses it; filter the actions on the robot with the same coefficients \
             (tasks::action_filter::FilterSpec::coefficients), or export a run trained without a filter",
            dir.display()
        );
    }
    let spec = tasks::make_with(&loaded.config.task)?.spec().clone();
    let (method, _) = loaded.config.resolved_method()?;
    let metadata = [
        ("task", loaded.config.task.name.clone()),
        ("task_options", loaded.config.task.options.to_string()),
        ("method", method.label()),
        ("seed", loaded.config.seed.to_string()),
        ("obs_dim", spec.obs_dim().to_string()),
        ("act_dim", spec.act_dim().to_string()),
        ("source_run", dir.display().to_string()),
    ];
    let model = policy_model(&loaded.policy, &spec.action, &metadata)?;
    let nodes = model.graph.as_ref().map_or(0, |g| g.node.len());
    let bytes = model.encoded_len();
    let folder = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !folder.is_dir() {
        bail!("--out {}: the folder {} does not exist", out.display(), folder.display());
    }
    // Written beside the target and renamed only once checked, so a file at `out` is good.
    let staging = out.with_extension("onnx.partial");
    std::fs::write(&staging, model.encode_to_vec()).with_context(|| format!("cannot write {}", staging.display()))?;
    let max_abs_error = match check {
        0 => None,
        n => Some(round_trip_error(&loaded.policy, &spec.action, &staging, n)?),
    };
    if let Some(e) = max_abs_error.filter(|e| e.is_nan() || *e > TOLERANCE) {
        bail!(
            "the exported graph disagrees with the workbench by {e:.3e} (> {TOLERANCE:e}) on {check} probe \
             observations; left at {} for inspection, not moved to {}",
            staging.display(),
            out.display()
        );
    }
    std::fs::rename(&staging, out)
        .with_context(|| format!("cannot move {} to {}", staging.display(), out.display()))?;
    Ok(ExportReport {
        path: out.to_path_buf(),
        obs_dim: spec.obs_dim(),
        act_dim: spec.act_dim(),
        nodes,
        bytes,
        obs_normalized: loaded.policy.obs_norm.is_some(),
        checked: check,
        max_abs_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_anywhere_makes_the_difference_nan() {
        assert_eq!(max_abs_difference(&[1.0, 2.0, -3.0], &[1.5, 2.0, -1.0]), 2.0);
        assert!(max_abs_difference(&[f32::NAN, 2.0], &[0.0, 9.0]).is_nan());
        assert!(max_abs_difference(&[0.0, 2.0], &[0.0, f32::NAN]).is_nan());
    }
}
