//! A regulariser from outside the methods crate is one type and one `register` call: from then
//! on it is a method by name, trained by the same PPO loop as the built-in ones.
//!
//! Its own test binary, so that the registration cannot leak into the tests that iterate over
//! the built-in regularisers.

use methods::regularizer::{LossTerms, Minibatch};
use methods::{Method, MethodParams, Regularizer, Rng, Tensor};
use workbench::ppo::{PpoConfig, Trainer};

/// A penalty on the actor mean's size, 0.1·mean(μ(s)²): not a published method, only a test.
struct MeanSize;

impl LossTerms for MeanSize {
    fn name(&self) -> &'static str {
        "mean_size"
    }

    fn loss_terms(&self, b: &Minibatch, _rng: &mut Rng) -> methods::Result<Vec<(&'static str, Tensor)>> {
        Ok(vec![("mean_size", (b.mean_obs.sqr()?.mean_all()? * 0.1)?)])
    }
}

fn one_iteration(name: &str) -> (Vec<workbench::ppo::IterationMetrics>, Vec<u32>) {
    let (method, warnings) = Method::new(name, MethodParams::default()).unwrap();
    assert!(warnings.is_empty(), "{name}: {warnings:?}");
    let cfg = PpoConfig { n_steps: 128, batch_size: 64, n_epochs: 2, n_envs: 2, ..PpoConfig::default() };
    let mut t = Trainer::new(&tasks::TaskParams::named("pendulum"), cfg, method, 3).unwrap();
    let metrics = t.run(256, &mut |_, _| Ok(())).unwrap();
    let x = t.policy.obs_tensor(&[0.3, -0.8, 0.5]).unwrap();
    let mean: Vec<f32> = t.policy.actor.forward(&x, false).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    (metrics, mean.iter().map(|v| v.to_bits()).collect())
}

#[test]
fn a_regulariser_registered_from_a_test_trains_by_name_like_a_built_in_one() {
    let unknown = Method::new("mlp+mean_size", MethodParams::default()).unwrap_err();
    assert!(unknown.contains("regularizer one of none, caps, l2c2") && !unknown.ends_with("mean_size"), "{unknown}");

    Regularizer::register(&MeanSize).unwrap();
    assert!(Regularizer::register(&MeanSize).unwrap_err().contains("exists already"));
    assert!(Regularizer::all().iter().any(|r| r.name() == "mean_size"));
    assert!(!Regularizer::built_in().iter().any(|r| r.name() == "mean_size"));
    let unknown = Method::new("mlp+nope", MethodParams::default()).unwrap_err();
    assert!(unknown.ends_with("regularizer one of none, caps, l2c2, mean_size"), "{unknown}");

    let (with, with_bits) = one_iteration("mlp+mean_size");
    let (without, without_bits) = one_iteration("vanilla");
    let last = with.last().unwrap();
    let term = last.method.get("mean_size").copied();
    assert!(term.is_some_and(|v| v.is_finite() && v > 0.0), "the term is logged: {:?}", last.method);
    assert!(!without.last().unwrap().method.contains_key("mean_size"));
    assert_ne!(with_bits, without_bits, "the term changes the trained actor");
    // The same seed and method again: the same bits.
    assert_eq!(one_iteration("mlp+mean_size").1, with_bits);
}
