//! `--rrd` recordings of training and of an Ant evaluation, read back with rerun's reader:
//! entity paths, archetypes, step counts, and that the logged spectrum is the one Sm uses.
#![cfg(feature = "rerun")]

use std::path::Path;
use std::process::Command;
use viz::read::{Item, entities, latest, layout, num_rows, open, rows, tensor_f64, timeline};
use viz::rerun;

fn wb(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_workbench")).args(args).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn scalars(engine: &viz::read::Engine, entity: &str, index: &str) -> Vec<f64> {
    let r: Vec<Vec<rerun::components::Scalar>> = rows(engine, entity, "Scalars:scalars", Some(index));
    r.iter().map(|v| v[0].0.0).collect()
}

#[test]
fn ant_training_and_evaluation_recordings_hold_scalars_shapes_poses_actions_and_spectra() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("ant");
    let train_rrd = tmp.path().join("train.rrd");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    wb(&[
        "train",
        "--task",
        "ant",
        "--steps",
        "512",
        "--set",
        "ppo.n_steps=256",
        "--episodes",
        "1",
        "--out",
        &s(&run),
        "--rrd",
        &s(&train_rrd),
    ]);
    let (engine, blueprint) = open(&train_rrd);
    // Training and the final evaluation episode: a training tab (first, on `iteration`) and the
    // episode's tab.
    let blueprint = blueprint.expect("a layout is saved with the recording");
    let root = layout(&blueprint);
    let Item::Container { children, active, .. } = &root else { panic!("root is a container") };
    assert_eq!(children.iter().map(Item::name).collect::<Vec<_>>(), ["training", "episode 0"]);
    assert_eq!(*active, Some(0));
    assert_eq!(timeline(&blueprint).as_deref(), Some("iteration"));
    let loss = root.child("training").unwrap().views().into_iter().find(|v| v.contents == ["/train/loss"]);
    assert!(loss.is_some(), "the loss has its own plot");
    let paths = entities(&engine);
    for p in ["/train/loss", "/train/value_loss", "/train/ep_return_mean", "/train/eval_sm", "/train/eval_return"] {
        assert!(paths.contains(&p.to_string()), "{p} missing from {paths:?}");
    }
    assert_eq!(num_rows(&engine, "/train/loss", "iteration"), 2, "one row per PPO iteration");

    let eval_rrd = tmp.path().join("eval.rrd");
    let o = wb(&["eval", &s(&run), "--episodes", "2", "--json", "--rrd", &s(&eval_rrd)]);
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (engine, blueprint) = open(&eval_rrd);
    let paths = entities(&engine);

    // An evaluation: no training tab; one tab per episode, the 3D view of that episode alone
    // with the eye on the Ant's torso, its actions in two plots of four (two legs each).
    let blueprint = blueprint.expect("a layout is saved with the recording");
    let root = layout(&blueprint);
    let Item::Container { children, active, .. } = &root else { panic!("root is a container") };
    assert_eq!(children.iter().map(Item::name).collect::<Vec<_>>(), ["episode 0", "episode 1"]);
    assert_eq!(*active, Some(0));
    assert_eq!(timeline(&blueprint).as_deref(), Some("sim_time"));
    for k in 0..2 {
        let views = root.child(&format!("episode {k}")).unwrap().views();
        let world = views.iter().find(|v| v.class == "3D").expect("a 3D view");
        assert_eq!(world.contents, [format!("/world/episode_{k}/**")]);
        // The eye looks at the torso's start (about 0.75 m up) from a few metres, not at the
        // 80 m floor.
        let eye = |what: &str| -> [f32; 3] {
            let p: Vec<rerun::components::Position3D> =
                latest(&blueprint, &format!("{}/EyeControls3D", world.path), &format!("EyeControls3D:{what}")).unwrap();
            p[0].0.0
        };
        let (target, position) = (eye("look_target"), eye("position"));
        assert!(target[0].abs() < 0.5 && target[1].abs() < 0.5 && (0.3..1.5).contains(&target[2]), "{target:?}");
        let distance = (0..3).map(|a| (position[a] - target[a]).powi(2)).sum::<f32>().sqrt();
        assert!((1.5..8.0).contains(&distance), "{distance}");
        let actions: Vec<usize> =
            views.iter().filter(|v| v.origin.ends_with("/actions")).map(|v| v.contents.len()).collect();
        assert_eq!(actions, [4, 4]);
        assert_eq!(views.iter().filter(|v| v.class == "BarChart").count(), 2);
    }
    // Series are named after the Ant's actuators.
    let name: Vec<Vec<rerun::components::Name>> =
        rows(&engine, "/eval/episode_0/actions/dim_0", "SeriesLines:names", None);
    assert!(name[0][0].0.as_str().starts_with("0 hip"), "{:?}", name[0][0]);
    for k in 0..2 {
        let steps = summary["lengths"][k].as_u64().unwrap();
        for j in 0..8 {
            let actions = format!("/eval/episode_{k}/actions/dim_{j}");
            assert_eq!(num_rows(&engine, &actions, "step"), steps, "{actions}: one row per control step");
        }
        // Every Ant geom is drawn: the floor plane, the torso sphere, the leg capsules.
        let geoms: Vec<&String> =
            paths.iter().filter(|p| p.starts_with(&format!("/world/episode_{k}/geom_"))).collect();
        assert_eq!(geoms.len(), 14, "{geoms:?}");
        assert!(geoms.iter().any(|g| g.ends_with("_torso_geom")) && geoms.iter().any(|g| g.ends_with("_floor")));
        let torso = geoms.iter().find(|g| g.ends_with("_torso_geom")).unwrap();
        assert_eq!(num_rows(&engine, torso, "step"), steps, "a pose per control step");
    }
    // The logged spectrum is the spectrum of the logged actions, as the Sm computation takes it
    // (the paper convention by default: |FFT| of the env-unit actions), from the first non-zero
    // bin: the 0 Hz bin, which would set the scale, is left out.
    let actions = scalars(&engine, "/eval/episode_0/actions/dim_3", "step");
    let logged: Vec<Vec<rerun::components::TensorData>> =
        rows(&engine, "/eval/episode_0/spectrum/dim_3", "BarChart:values", None);
    let expected = workbench::smoothness::fft_magnitudes(&actions);
    assert_eq!(tensor_f64(&logged[0][0]), expected[1..]);
    // Bars one bin wide (not rerun's default 1 Hz): the logged bins' spacing, which is about
    // 1 / (steps · control_dt) (the bins are labelled `linspace(0, rate/2, n)` as the reference
    // code does, so the spacing is n/(n-1) of that).
    let abscissa: Vec<Vec<rerun::components::TensorData>> =
        rows(&engine, "/eval/episode_0/spectrum/dim_3", "BarChart:abscissa", None);
    let freqs = tensor_f64(&abscissa[0][0]);
    assert!(freqs[0] > 0.0, "the bars start past 0 Hz: {}", freqs[0]);
    let spacing = freqs[1] - freqs[0];
    let fft_spacing = 1.0 / (actions.len() as f64 * tasks::make("ant").unwrap().spec().control_dt);
    assert!((spacing / fft_spacing - 1.0).abs() < 0.01, "{spacing} vs {fft_spacing}");
    let widths: Vec<Vec<rerun::components::Length>> =
        rows(&engine, "/eval/episode_0/spectrum/dim_3", "BarChart:widths", None);
    assert_eq!(widths[0].len(), freqs.len());
    assert!(widths[0].iter().all(|w| w.0.0 == spacing as f32), "{:?} vs {spacing}", &widths[0][..3]);
    let sm = workbench::smoothness::smoothness_of_spectrum(&expected);
    assert!(sm.is_finite() && sm > 0.0);
}

#[test]
fn a_sweep_recording_holds_every_cells_curve_and_episodes() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(
        &sweep,
        "methods = [\"vanilla\", \"local_sn\"]\ntasks = [\"pendulum\"]\nseeds = [0]\neval_episodes = 2\nset = [\"ppo.n_steps=256\"]\n[budgets]\npendulum = 512\n",
    )
    .unwrap();
    let (out, rrd) = (tmp.path().join("sweep"), tmp.path().join("sweep.rrd"));
    wb(&["bench", "--sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--rrd", rrd.to_str().unwrap()]);
    let (engine, _) = open(&rrd);
    let paths = entities(&engine);
    for cell in ["pendulum/vanilla/s0", "pendulum/local_sn/s0"] {
        let loss = format!("/train/{cell}/loss");
        assert!(paths.contains(&loss), "{loss} missing");
        assert_eq!(num_rows(&engine, &loss, "iteration"), 2, "{cell}: one row per iteration of its metrics.csv");
    }
    assert!(paths.iter().any(|p| p.as_str() == "/train/pendulum/local_sn/s0/sn_sigma"));
    for k in 0..4 {
        assert_eq!(num_rows(&engine, &format!("/eval/episode_{k}/actions/dim_0"), "step"), 200, "episode {k}");
    }
}
