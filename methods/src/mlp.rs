//! A plain multilayer perceptron: `Linear` layers with an activation between them and a linear
//! output, as Stable-Baselines3's `mlp_extractor` + head.

pub use crate::linear::Linear;
use crate::{Activation, ParamStore, Rng};
use candle_core::{Result, Tensor};

/// Hidden layers with `activation`, then a linear output layer.
#[derive(Clone)]
pub struct Mlp {
    pub hidden: Vec<Linear>,
    pub output: Linear,
    pub activation: Activation,
}

impl Mlp {
    /// SB3 initialisation: hidden layers orthogonal with gain √2, the output layer with
    /// `out_gain` (0.01 for the policy mean, 1 for the value), zero biases.
    pub fn new(
        ps: &mut ParamStore,
        name: &str,
        sizes: (usize, &[usize], usize),
        activation: Activation,
        out_gain: f64,
        rng: &mut Rng,
    ) -> Result<Self> {
        let (inp, hidden_sizes, out) = sizes;
        let hidden = hidden_layers(ps, name, inp, hidden_sizes, rng)?;
        let prev = hidden.last().map_or(inp, Linear::out_dim);
        let output = Linear::orthogonal(ps, &format!("{name}.out"), prev, out, out_gain, rng)?;
        Ok(Self { hidden, output, activation })
    }

    /// The last hidden features (input of the output layer).
    pub fn features(&self, x: &Tensor) -> Result<Tensor> {
        apply_hidden(&self.hidden, self.activation, x)
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.output.forward(&self.features(x)?)
    }
}

/// SB3's hidden stack (`mlp_extractor` of one branch): `{name}.{i}` layers of `sizes`, orthogonal
/// with gain √2, zero biases, drawn from `rng` in layer order.
pub fn hidden_layers(
    ps: &mut ParamStore,
    name: &str,
    inp: usize,
    sizes: &[usize],
    rng: &mut Rng,
) -> Result<Vec<Linear>> {
    let mut layers = Vec::with_capacity(sizes.len());
    let mut prev = inp;
    for (i, h) in sizes.iter().enumerate() {
        layers.push(Linear::orthogonal(ps, &format!("{name}.{i}"), prev, *h, std::f64::consts::SQRT_2, rng)?);
        prev = *h;
    }
    Ok(layers)
}

/// `activation(layer(·))` through every layer (the identity for no layers).
pub fn apply_hidden(layers: &[Linear], activation: Activation, x: &Tensor) -> Result<Tensor> {
    let mut h = x.clone();
    for layer in layers {
        h = layer.forward_act(&h, activation)?;
    }
    Ok(h)
}

/// The plain MLP as an actor mean (Vanilla, CAPS, L2C2).
impl crate::actor::ActorNet for Mlp {
    fn forward(&self, x: &Tensor, _train: bool) -> Result<Tensor> {
        Mlp::forward(self, x)
    }

    fn frozen(&self) -> Result<crate::frozen::FrozenActor> {
        Ok(crate::frozen::FrozenActor::Mlp(crate::frozen::FrozenMlp::of(&self.hidden, self.activation, &self.output)?))
    }
}
