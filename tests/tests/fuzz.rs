//! The parsers under 11,000 seeded, generated and mutated inputs (#15): config files, `--set`
//! values, sweep files, numeric CSVs (`smoothness --csv`, `rollout --actions`), weights,
//! checkpoints and motion clips. Each input gets a clear error or a valid result, never a panic, and leaves no
//! partial file. The seed is fixed, so a failure reproduces; proptest shrinks it to a small case.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::Path;
use workbench::TrainConfig;

/// A runner with a fixed seed and no failure files written into the checkout.
fn runner(cases: u32, seed: u8) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]))
}

/// Edits of a byte string: (where, byte, kind) with kind 0 flip a bit, 1 insert, 2 delete,
/// 3 overwrite, 4 cut the rest.
fn edits() -> impl Strategy<Value = Vec<(usize, u8, u8)>> {
    prop::collection::vec((any::<usize>(), any::<u8>(), 0u8..5), 1..6)
}

fn mutate(seed: &[u8], edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut v = seed.to_vec();
    for &(at, byte, kind) in edits {
        let i = if v.is_empty() { 0 } else { at % v.len() };
        match kind {
            0 if !v.is_empty() => v[i] ^= 1 << (byte % 8),
            1 => v.insert(i, byte),
            2 if !v.is_empty() => {
                v.remove(i);
            }
            3 if !v.is_empty() => v[i] = byte,
            4 => v.truncate(i),
            _ => {}
        }
    }
    v
}

/// A message a user can act on: not empty, not a Debug dump of an internal value.
fn clear(e: &anyhow::Error) -> bool {
    let m = format!("{e:#}");
    !m.trim().is_empty() && !m.contains("panicked")
}

fn no_partial_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".partial"), "a partial file was left: {name}");
    }
}

const CONFIG: &str = r#"task = "pendulum"
method = "vanilla"
seed = 3
total_timesteps = 2048
eval_episodes = 2
checkpoint_every = 4

[ppo]
n_steps = 256
learning_rate = 0.0003
clip_range = 0.2

[params.caps]
lambda_t = 0.1
"#;

/// `cases` mutations of `seed_text` written to a file `name`, each read by `parse`, which must
/// give a valid result or a clear error.
fn mutated_files(cases: u32, rng_seed: u8, name: &str, seed_text: &str, parse: impl Fn(&Path) -> anyhow::Result<()>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    runner(cases, rng_seed)
        .run(&edits(), |e| {
            std::fs::write(&path, mutate(seed_text.as_bytes(), &e)).unwrap();
            if let Err(err) = parse(&path) {
                prop_assert!(clear(&err), "{err:#}");
            }
            Ok(())
        })
        .unwrap();
    no_partial_files(dir.path());
}

#[test]
fn config_files_mutated_3000_times() {
    mutated_files(3000, 1, "config.toml", CONFIG, |p| TrainConfig::resolve(Some(p), &[]).map(|_| ()));
}

/// Keys a user sets, with values of every kind (and junk), some of them in range.
fn set_items() -> impl Strategy<Value = Vec<String>> {
    let keys = prop::sample::select(vec![
        "seed",
        "total_timesteps",
        "method",
        "task",
        "ppo.n_steps",
        "ppo.batch_size",
        "ppo.num_minibatches",
        "ppo.learning_rate",
        "ppo.gamma",
        "ppo.n_envs",
        "ppo.lr_schedule",
        "params.caps.lambda_t",
        "params.l2c2.lambda_lower",
        "params.lipsnet.eps",
        "task.domain_randomization",
        "task.max_episode_steps",
        "eval_episodes",
        "ppo",
        "",
        "nope.deeper.still",
    ]);
    let values = prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| v.to_string()),
        (0u32..5000).prop_map(|v| v.to_string()),
        Just("true".to_string()),
        Just("\"ant\"".to_string()),
        Just("\"lipsnet+caps\"".to_string()),
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
        "[ -~]{0,12}",
    ];
    prop::collection::vec((keys, values).prop_map(|(k, v)| format!("{k}={v}")), 1..4)
}

#[test]
fn set_values_generated_3000_times() {
    runner(3000, 2)
        .run(&set_items(), |items| {
            if let Err(err) = TrainConfig::resolve(None, &items) {
                prop_assert!(clear(&err), "{items:?}: {err:#}");
            }
            Ok(())
        })
        .unwrap();
}

const SWEEP: &str = r#"methods = ["vanilla", "caps"]
tasks = ["pendulum"]
seeds = [0, 1]
eval_episodes = 2
set = ["ppo.n_steps=256"]
[budgets]
pendulum = 2048
[grid]
"params.caps.lambda_t" = [0.01, 0.1]
"#;

#[test]
fn sweep_files_mutated_2000_times() {
    mutated_files(2000, 3, "sweep.toml", SWEEP, |p| workbench::bench::Sweep::from_file(p).map(|_| ()));
}

#[test]
fn numeric_csvs_mutated_1500_times() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("actions.csv");
    let seed = "a0,a1\n0.5,-0.25\n1e-3,2\n-1,0\n";
    runner(1500, 4)
        .run(&(edits(), prop::option::of(0usize..4)), |(e, columns)| {
            std::fs::write(&path, mutate(seed.as_bytes(), &e)).unwrap();
            match workbench::csvio::read_numeric(&path, columns) {
                Ok(t) => prop_assert!(t.rows.iter().flatten().all(|x| x.is_finite())),
                Err(err) => prop_assert!(clear(&err), "{err:#}"),
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn weights_and_motion_clips_mutated_500_times() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let cfg = TrainConfig::resolve(None, &["total_timesteps=256".into(), "ppo.n_steps=256".into()]).unwrap();
    workbench::run::train(&cfg, &run, false).unwrap();
    // Without the manifest the weights are read as a run from before manifests, so the
    // safetensors parser itself sees every mutation.
    std::fs::remove_file(run.join("manifest.json")).unwrap();
    let weights = std::fs::read(run.join("model.safetensors")).unwrap();
    runner(300, 5)
        .run(&edits(), |e| {
            std::fs::write(run.join("model.safetensors"), mutate(&weights, &e)).unwrap();
            if let Err(err) = workbench::run::load(&run) {
                prop_assert!(clear(&err), "{err:#}");
            }
            Ok(())
        })
        .unwrap();

    let clip_path = tasks::imitation::clip_path("");
    let clip = std::fs::read(&clip_path).expect("the motion clip (./wb setup fetches it)");
    let path = dir.path().join("clip.txt");
    runner(200, 6)
        .run(&edits(), |e| {
            std::fs::write(&path, mutate(&clip, &e)).unwrap();
            if let Err(err) = tasks::imitation::load_clip(&path) {
                prop_assert!(!err.to_string().trim().is_empty());
            }
            Ok(())
        })
        .unwrap();
    no_partial_files(&run);
}

/// Checkpoints: a mutated `state.json` (its weights' hash left as it was) or mutated weights
/// (with the hash taken out, so the safetensors parser sees them) load with a clear error or
/// into a trainer that then trains an iteration without panicking.
#[test]
fn checkpoints_mutated_1000_times() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = TrainConfig::resolve(None, &["ppo.n_steps=64".into(), "ppo.n_envs=2".into()]).unwrap();
    let trainer = || workbench::Trainer::new(&cfg.task, cfg.ppo.clone(), cfg.resolved_method().unwrap().0, cfg.seed);
    let mut first = trainer().unwrap();
    first.run(128, &mut |_, _| Ok(())).unwrap();
    let checkpoint = dir.path().join("checkpoint");
    first.save_checkpoint(&checkpoint).unwrap();
    let state_path = checkpoint.join(workbench::ppo::CHECKPOINT_STATE);
    let policy_path = checkpoint.join(workbench::ppo::CHECKPOINT_POLICY);
    let (state, policy) = (std::fs::read(&state_path).unwrap(), std::fs::read(&policy_path).unwrap());
    let unhashed = {
        let mut v: serde_json::Value = serde_json::from_slice(&state).unwrap();
        v["policy_sha256"] = serde_json::Value::Null;
        serde_json::to_vec(&v).unwrap()
    };
    runner(1000, 7)
        .run(&(edits(), any::<bool>()), |(e, weights)| {
            if weights {
                std::fs::write(&state_path, &unhashed).unwrap();
                std::fs::write(&policy_path, mutate(&policy, &e)).unwrap();
            } else {
                std::fs::write(&state_path, mutate(&state, &e)).unwrap();
                std::fs::write(&policy_path, &policy).unwrap();
            }
            let mut t = trainer().unwrap();
            match t.load_checkpoint(&checkpoint) {
                Err(err) => {
                    let names_it = format!("{err:#}").contains(&checkpoint.display().to_string());
                    prop_assert!(clear(&err) && names_it, "{err:#}");
                }
                Ok(()) => {
                    let next = t.timesteps.saturating_add(1).min(t.timesteps + 128);
                    if let Err(err) = t.run(next, &mut |_, _| Ok(())) {
                        prop_assert!(clear(&err), "{err:#}");
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    no_partial_files(&checkpoint);
}
