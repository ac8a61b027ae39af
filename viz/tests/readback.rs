//! Write recordings to `.rrd` files, read them back with rerun's own dataframe reader, and check
//! the entity layout, the archetypes and the values.

use mujoco_rs::prelude::{MjData, MjModel};
use std::sync::Arc;
use viz::read::{
    Item, ViewInfo, column, entities, index_values, latest, layout, num_rows, open, rows, tensor_f64, timeline,
};
use viz::{EpisodeLog, GeomFrame, GeomKind, Recorder, actuator_names, geom_frame, geom_shapes};

const SHAPES_XML: &str = r#"
<mujoco model="shapes">
  <option timestep="0.01"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" rgba="0.8 0.9 0.8 1"/>
    <body name="body" pos="0 0 1">
      <freejoint/>
      <geom name="box" type="box" size="0.1 0.2 0.3" pos="0.5 0 0" rgba="1 0 0 1"/>
      <geom name="capsule" type="capsule" size="0.05 0.25" pos="-0.5 0 0" euler="0 90 0"/>
      <geom name="sphere" type="sphere" size="0.15" pos="0 0.5 0"/>
      <geom name="cylinder" type="cylinder" size="0.07 0.12" pos="0 -0.5 0" euler="30 0 0"/>
      <geom name="ellipsoid" type="ellipsoid" size="0.1 0.2 0.05" pos="0 0 0.5"/>
    </body>
  </worldbody>
</mujoco>
"#;

struct Fixture {
    actions: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    spectra: Vec<Vec<f64>>,
    freqs: Vec<f64>,
}

fn fixture(steps: usize, dims: usize) -> Fixture {
    let actions =
        (0..steps).map(|t| (0..dims).map(|j| ((t * 7 + j * 3) as f64 * 0.37).sin()).collect()).collect::<Vec<_>>();
    let rewards = (0..steps).map(|t| 1.0 / (t as f64 + 3.0)).collect();
    let bins = steps / 2 + 1;
    // Values with full f64 mantissas, so a float32 detour would show.
    let spectra =
        (0..dims).map(|j| (0..bins).map(|b| (b as f64 + 1.0).ln() / 3.0 + j as f64 * 1e-9).collect()).collect();
    let freqs = (0..bins).map(|b| b as f64 * 100.0 / steps as f64).collect();
    Fixture { actions, rewards, spectra, freqs }
}

#[test]
fn shapes_of_a_model_follow_mujoco_sizes() {
    let model = MjModel::from_xml_string(SHAPES_XML).unwrap();
    let shapes = geom_shapes(&model);
    let got: Vec<(&str, GeomKind)> = shapes.iter().map(|s| (s.name.as_str(), s.kind)).collect();
    assert_eq!(
        got,
        [
            ("floor", GeomKind::Plane),
            ("box", GeomKind::Box),
            ("capsule", GeomKind::Capsule),
            ("sphere", GeomKind::Sphere),
            ("cylinder", GeomKind::Cylinder),
            ("ellipsoid", GeomKind::Ellipsoid),
        ]
    );
    assert_eq!(shapes[1].size, [0.1, 0.2, 0.3]);
    assert_eq!(shapes[2].size[..2], [0.05, 0.25]);
    assert_eq!(shapes[4].size[..2], [0.07, 0.12]);
    assert_eq!(shapes[1].rgba, [1.0, 0.0, 0.0, 1.0]);
}

#[test]
fn recording_reads_back_with_layout_archetypes_and_values() {
    let model = Arc::new(MjModel::from_xml_string(SHAPES_XML).unwrap());
    let shapes = geom_shapes(&model);
    let mut data: tasks::mujoco_env::Physics = MjData::new(Box::new((*model).clone()));
    let steps = 9;
    let frames: Vec<GeomFrame> = (0..steps)
        .map(|_| {
            for _ in 0..2 {
                data.step();
            }
            geom_frame(&data)
        })
        .collect();
    // The body falls: the frames differ, so per-step transforms are really per step.
    assert_ne!(frames[0].pos[1], frames[steps - 1].pos[1]);

    let fx = fixture(steps, 2);
    let control_dt = 0.02;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    {
        let rec = Recorder::to_file(&path, "viz_test").unwrap();
        for it in 0..3u64 {
            let scalars = vec![("loss".to_owned(), 1.5 - it as f64), ("return".to_owned(), 10.0 * it as f64)];
            rec.training(it, 1000 * (it + 1), &scalars).unwrap();
        }
        let names = ["hip".to_owned(), String::new()];
        rec.episode(&EpisodeLog {
            index: 0,
            control_dt,
            actions: &fx.actions,
            action_names: &names,
            rewards: &fx.rewards,
            spectra: &fx.spectra,
            frequencies_hz: &fx.freqs,
            frames: &frames,
            geoms: &shapes,
        })
        .unwrap();
        rec.flush().unwrap();
    }

    let (engine, blueprint) = open(&path);
    let blueprint = blueprint.expect("the layout is in the file");

    // Layout: a training tab (shown first, on the iteration timeline) and a tab for the episode.
    let root = layout(&blueprint);
    let Item::Container { kind, children, active, .. } = &root else { panic!("root is a container") };
    assert_eq!(kind, "Tabs");
    assert_eq!(children.iter().map(Item::name).collect::<Vec<_>>(), ["training", "episode 0"]);
    assert_eq!(*active, Some(0));
    assert_eq!(timeline(&blueprint).as_deref(), Some("iteration"));
    let training = root.child("training").unwrap();
    assert!(matches!(training, Item::Container { kind, .. } if kind == "Grid"));
    let got: Vec<(&str, &str, &[String])> =
        training.views().iter().map(|v| (v.class.as_str(), v.origin.as_str(), v.contents.as_slice())).collect();
    assert_eq!(
        got,
        [
            ("TimeSeries", "/train", &["/train/loss".to_owned()][..]),
            ("TimeSeries", "/train", &["/train/return".to_owned()][..])
        ],
        "one plot per training metric"
    );
    let episode = root.child("episode 0").unwrap();
    let views: Vec<&ViewInfo> = episode.views();
    let summary: Vec<(&str, &str, Vec<&str>)> = views
        .iter()
        .map(|v| (v.class.as_str(), v.origin.as_str(), v.contents.iter().map(String::as_str).collect()))
        .collect();
    assert_eq!(
        summary,
        [
            ("3D", "/world", vec!["/world/episode_0/**"]),
            ("TimeSeries", "/eval/episode_0/reward", vec!["/eval/episode_0/reward"]),
            (
                "TimeSeries",
                "/eval/episode_0/actions",
                vec!["/eval/episode_0/actions/dim_0", "/eval/episode_0/actions/dim_1"]
            ),
            (
                "BarChart",
                "/eval/episode_0/spectrum",
                vec!["/eval/episode_0/spectrum/dim_0", "/eval/episode_0/spectrum/dim_1"]
            ),
        ]
    );
    assert_eq!(views[2].name, "actions 0–1 vs sim_time (s)", "the x axis is named");
    assert!(views[3].name.contains("vs frequency (Hz), 0 Hz (the mean) left out"), "{}", views[3].name);
    // The 3D eye looks at the first solid geom (the floor plane is not the robot), from close by.
    let eye = format!("{}/EyeControls3D", views[0].path);
    let target: Vec<rerun::components::Position3D> = latest(&blueprint, &eye, "EyeControls3D:look_target").unwrap();
    assert_eq!(target[0].0.0, frames[0].pos[1].map(|v| v as f32));
    let position: Vec<rerun::components::Position3D> = latest(&blueprint, &eye, "EyeControls3D:position").unwrap();
    let distance = (0..3).map(|a| (position[0].0.0[a] - target[0].0.0[a]).powi(2)).sum::<f32>().sqrt();
    assert!((1.0..6.0).contains(&distance), "the eye is {distance} m from the robot, not framing the floor");
    let legend: Vec<rerun::blueprint::components::Corner2D> =
        latest(&blueprint, &format!("{}/PlotLegend", views[2].path), "PlotLegend:corner").unwrap();
    assert_eq!(legend[0], rerun::blueprint::components::Corner2D::RightTop);
    // The legend of the two actions sits above their data (the y range leaves it room); the
    // single reward has none (its title names it).
    let visible = |v: &ViewInfo| -> bool {
        let b: Vec<rerun::components::Visible> =
            latest(&blueprint, &format!("{}/PlotLegend", v.path), "PlotLegend:visible").unwrap();
        b[0].0.0
    };
    assert!(visible(views[2]) && !visible(views[1]) && !visible(views[3]), "actions: legend; reward, bars: none");
    let range: Vec<rerun::components::Range1D> =
        latest(&blueprint, &format!("{}/ScalarAxis", views[2].path), "ScalarAxis:range").unwrap();
    let [lo, hi] = range[0].0.0;
    let values = fx.actions.iter().flatten().copied();
    let (min, max) = values.clone().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    assert!(lo < min && lo > min - 0.1 * (max - min), "{lo} vs data from {min}");
    assert!(hi > max + 0.4 * (max - min), "{hi}: no room for the legend over the data up to {max}");

    // Entity paths.
    let paths = entities(&engine);
    for want in [
        "/train/loss",
        "/train/return",
        "/eval/episode_0/actions/dim_0",
        "/eval/episode_0/actions/dim_1",
        "/eval/episode_0/reward",
        "/eval/episode_0/spectrum/dim_0",
        "/eval/episode_0/spectrum/dim_1",
        "/world/episode_0/geom_0_floor",
        "/world/episode_0/geom_1_box",
        "/world/episode_0/geom_2_capsule",
        "/world/episode_0/geom_3_sphere",
        "/world/episode_0/geom_4_cylinder",
        "/world/episode_0/geom_5_ellipsoid",
    ] {
        assert!(paths.iter().any(|p| p == want), "{want} missing; have {paths:?}");
    }
    assert!(!paths.iter().any(|p| p == "/eval/episode_0/actions/dim_2"), "only 2 action dims");

    // Archetypes and components, static where they should be.
    let has = |entity: &str, component: &str, is_static: bool| {
        let c = column(&engine, entity, component).unwrap_or_else(|| panic!("{entity}: no {component}"));
        assert_eq!(c.is_static, is_static, "{entity} {component} static");
    };
    has("/train/loss", "Scalars:scalars", false);
    has("/train/loss", "SeriesLines:names", true);
    has("/eval/episode_0/actions/dim_0", "SeriesLines:colors", true);
    has("/eval/episode_0/actions/dim_0", "Scalars:scalars", false);
    has("/eval/episode_0/reward", "Scalars:scalars", false);
    has("/eval/episode_0/spectrum/dim_0", "BarChart:values", true);
    has("/eval/episode_0/spectrum/dim_0", "BarChart:abscissa", true);
    has("/world/episode_0/geom_0_floor", "Boxes3D:half_sizes", true);
    has("/world/episode_0/geom_1_box", "Boxes3D:half_sizes", true);
    has("/world/episode_0/geom_2_capsule", "Capsules3D:lengths", true);
    has("/world/episode_0/geom_2_capsule", "Capsules3D:radii", true);
    has("/world/episode_0/geom_2_capsule", "Capsules3D:translations", true);
    has("/world/episode_0/geom_3_sphere", "Ellipsoids3D:half_sizes", true);
    has("/world/episode_0/geom_4_cylinder", "Cylinders3D:lengths", true);
    has("/world/episode_0/geom_5_ellipsoid", "Ellipsoids3D:half_sizes", true);
    for g in ["geom_0_floor", "geom_1_box", "geom_2_capsule", "geom_5_ellipsoid"] {
        has(&format!("/world/episode_0/{g}"), "Transform3D:translation", false);
        has(&format!("/world/episode_0/{g}"), "Transform3D:quaternion", false);
    }
    assert!(column(&engine, "/world", "ViewCoordinates:xyz").is_some(), "world is Z-up");

    // One row per control step, on both episode timelines; one per iteration for training.
    for e in ["/eval/episode_0/actions/dim_0", "/eval/episode_0/reward", "/world/episode_0/geom_2_capsule"] {
        assert_eq!(num_rows(&engine, e, "step"), steps as u64, "{e} rows on step");
        assert_eq!(num_rows(&engine, e, "sim_time"), steps as u64, "{e} rows on sim_time");
    }
    assert_eq!(index_values(&engine, "/eval/episode_0/actions/dim_0", "step"), (0..steps as i64).collect::<Vec<_>>());
    let nanos: Vec<i64> = (0..steps).map(|i| (i as f64 * control_dt * 1e9).round() as i64).collect();
    assert_eq!(index_values(&engine, "/eval/episode_0/reward", "sim_time"), nanos);
    assert_eq!(num_rows(&engine, "/train/loss", "iteration"), 3);
    assert_eq!(index_values(&engine, "/train/loss", "timesteps"), [1000, 2000, 3000]);

    // Values, exactly.
    let loss: Vec<Vec<rerun::components::Scalar>> = rows(&engine, "/train/loss", "Scalars:scalars", Some("iteration"));
    assert_eq!(loss.iter().map(|r| r[0].0.0).collect::<Vec<_>>(), [1.5, 0.5, -0.5]);
    let dim1: Vec<Vec<rerun::components::Scalar>> =
        rows(&engine, "/eval/episode_0/actions/dim_1", "Scalars:scalars", Some("step"));
    assert_eq!(dim1.iter().map(|r| r[0].0.0).collect::<Vec<_>>(), fx.actions.iter().map(|a| a[1]).collect::<Vec<_>>());
    let reward: Vec<Vec<rerun::components::Scalar>> =
        rows(&engine, "/eval/episode_0/reward", "Scalars:scalars", Some("step"));
    assert_eq!(reward.iter().map(|r| r[0].0.0).collect::<Vec<_>>(), fx.rewards);

    // The bars start at the first non-zero frequency: the fixture's bin 0 is at 0 Hz.
    assert_eq!(fx.freqs[0], 0.0);
    for (j, spectrum) in fx.spectra.iter().enumerate() {
        let e = format!("/eval/episode_0/spectrum/dim_{j}");
        let values: Vec<Vec<rerun::components::TensorData>> = rows(&engine, &e, "BarChart:values", None);
        assert_eq!(values.len(), 1, "one static bar chart");
        assert_eq!(values[0][0].0.shape.to_vec(), [spectrum.len() as u64 - 1]);
        assert_eq!(tensor_f64(&values[0][0]), spectrum[1..], "spectrum dim {j} is the input past 0 Hz, bit for bit");
        let abscissa: Vec<Vec<rerun::components::TensorData>> = rows(&engine, &e, "BarChart:abscissa", None);
        assert_eq!(tensor_f64(&abscissa[0][0]), fx.freqs[1..]);
        // Each bar is one bin wide (not rerun's default of 1 Hz): the bins tile the axis.
        let widths: Vec<Vec<rerun::components::Length>> = rows(&engine, &e, "BarChart:widths", None);
        let spacing = (fx.freqs[1] - fx.freqs[0]) as f32;
        assert!((spacing - 100.0 / steps as f32).abs() < 1e-6);
        assert_eq!(widths[0].iter().map(|w| w.0.0).collect::<Vec<_>>(), vec![spacing; fx.freqs.len() - 1]);
        // An action dim's bars have its line's colour.
        let bar: Vec<Vec<rerun::components::Color>> = rows(&engine, &e, "BarChart:color", None);
        let line: Vec<Vec<rerun::components::Color>> =
            rows(&engine, &format!("/eval/episode_0/actions/dim_{j}"), "SeriesLines:colors", None);
        assert_eq!(bar[0], line[0]);
    }
    let names: Vec<Vec<rerun::components::Name>> =
        rows(&engine, "/eval/episode_0/actions/dim_0", "SeriesLines:names", None);
    assert_eq!(names[0][0].0.as_str(), "0 hip", "series named after the actuator");

    // Shapes: MuJoCo sizes in the geom's frame.
    let half: Vec<Vec<rerun::components::HalfSize3D>> =
        rows(&engine, "/world/episode_0/geom_1_box", "Boxes3D:half_sizes", None);
    assert_eq!(half[0][0].0.0, [0.1f32, 0.2, 0.3]);
    let floor: Vec<Vec<rerun::components::HalfSize3D>> =
        rows(&engine, "/world/episode_0/geom_0_floor", "Boxes3D:half_sizes", None);
    assert_eq!(floor[0][0].0.0[..2], [10.0f32, 10.0], "infinite plane drawn 20 m wide");
    let lengths: Vec<Vec<rerun::components::Length>> =
        rows(&engine, "/world/episode_0/geom_2_capsule", "Capsules3D:lengths", None);
    assert_eq!(lengths[0][0].0.0, 0.5f32, "capsule length = 2 · half-length");
    let shift: Vec<Vec<rerun::components::Translation3D>> =
        rows(&engine, "/world/episode_0/geom_2_capsule", "Capsules3D:translations", None);
    assert_eq!(shift[0][0].0.0, [0.0f32, 0.0, -0.25], "capsule starts at -half-length");
    let sphere: Vec<Vec<rerun::components::HalfSize3D>> =
        rows(&engine, "/world/episode_0/geom_3_sphere", "Ellipsoids3D:half_sizes", None);
    assert_eq!(sphere[0][0].0.0, [0.15f32; 3]);

    // Poses: every step's geom_xpos, and the rotation of geom_xmat.
    let g = 2; // the rotated capsule
    let e = "/world/episode_0/geom_2_capsule";
    let tr: Vec<Vec<rerun::components::Translation3D>> = rows(&engine, e, "Transform3D:translation", Some("step"));
    assert_eq!(tr.len(), steps);
    for (t, row) in tr.iter().enumerate() {
        assert_eq!(row[0].0.0, frames[t].pos[g].map(|v| v as f32), "step {t}");
    }
    let quat: Vec<Vec<rerun::components::RotationQuat>> = rows(&engine, e, "Transform3D:quaternion", Some("step"));
    for (t, row) in quat.iter().enumerate() {
        let [x, y, z, w] = row[0].0.0.map(f64::from);
        // Rotate local x by q and compare with the first column of geom_xmat.
        let m = frames[t].mat[g];
        let col0 = [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + z * w), 2.0 * (x * z - y * w)];
        for (a, b) in col0.iter().zip([m[0], m[3], m[6]]) {
            assert!((a - b).abs() < 1e-6, "step {t}: {col0:?} vs {m:?}");
        }
    }
}

#[test]
fn ant_episode_from_the_embedded_task() {
    let mut task = tasks::make("ant").unwrap();
    let act_dim = task.spec().act_dim();
    let dt = task.spec().control_dt;
    task.reset(Some(3), &mut vec![0.0; task.spec().obs_dim()]);
    let shapes = geom_shapes(task.physics().unwrap().model());
    assert_eq!(shapes[0].kind, GeomKind::Plane);
    assert!(shapes.iter().filter(|s| s.kind == GeomKind::Capsule).count() >= 8);
    let (mut actions, mut rewards, mut frames) = (Vec::new(), Vec::new(), Vec::new());
    let mut obs = vec![0.0; task.spec().obs_dim()];
    for t in 0..12 {
        let a: Vec<f32> = (0..act_dim).map(|j| ((t + j) as f32 * 0.5).sin()).collect();
        let r = task.step(&a, &mut obs);
        actions.push(a.iter().map(|v| *v as f64).collect::<Vec<f64>>());
        rewards.push(r.reward);
        frames.push(geom_frame(task.physics().unwrap()));
    }
    let spectra = vec![vec![0.25; 7]; act_dim];
    let freqs: Vec<f64> = (0..7).map(|b| b as f64).collect();
    let names = actuator_names(task.physics().unwrap().model());
    assert_eq!(names.len(), act_dim);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nested/ant.rrd");
    {
        let rec = Recorder::to_file(&path, "viz_ant").unwrap();
        for index in [0, 1] {
            let ep = EpisodeLog {
                index,
                control_dt: dt,
                actions: &actions,
                action_names: &names,
                rewards: &rewards,
                spectra: &spectra,
                frequencies_hz: &freqs,
                frames: &frames,
                geoms: &shapes,
            };
            rec.episode(&ep).unwrap();
        }
        rec.flush().unwrap();
    }
    let (engine, blueprint) = open(&path);

    // An evaluation recording: no training tab, a tab per episode (the first shown), the time
    // panel on sim_time; each episode's 3D view holds that episode alone, its eye on the torso;
    // the 8 actions in two plots of 4, their spectra likewise.
    let blueprint = blueprint.expect("the layout is in the file");
    let root = layout(&blueprint);
    let Item::Container { children, active, .. } = &root else { panic!("root is a container") };
    assert_eq!(children.iter().map(Item::name).collect::<Vec<_>>(), ["episode 0", "episode 1"]);
    assert_eq!(*active, Some(0));
    assert_eq!(timeline(&blueprint).as_deref(), Some("sim_time"));
    for k in [0, 1] {
        let views = root.child(&format!("episode {k}")).unwrap().views();
        let world: Vec<&&ViewInfo> = views.iter().filter(|v| v.class == "3D").collect();
        assert_eq!(world.len(), 1);
        assert_eq!(world[0].contents, [format!("/world/episode_{k}/**")]);
        let target: Vec<rerun::components::Position3D> =
            latest(&blueprint, &format!("{}/EyeControls3D", world[0].path), "EyeControls3D:look_target").unwrap();
        assert_eq!(target[0].0.0, frames[0].pos[1].map(|v| v as f32), "the eye is on the torso");
        let groups = |class: &str, what: &str| -> Vec<Vec<String>> {
            views.iter().filter(|v| v.class == class && v.origin.ends_with(what)).map(|v| v.contents.clone()).collect()
        };
        let dims = |what: &str, r: std::ops::Range<usize>| -> Vec<String> {
            r.map(|j| format!("/eval/episode_{k}/{what}/dim_{j}")).collect()
        };
        assert_eq!(groups("TimeSeries", "/actions"), [dims("actions", 0..4), dims("actions", 4..8)]);
        assert_eq!(groups("BarChart", "/spectrum"), [dims("spectrum", 0..4), dims("spectrum", 4..8)]);
        assert_eq!(groups("TimeSeries", "/reward"), [[format!("/eval/episode_{k}/reward")]]);
    }
    assert!(root.views().iter().all(|v| !v.origin.starts_with("/train")), "no training view");

    let paths = entities(&engine);
    for k in [0, 1] {
        let floor = format!("/world/episode_{k}/geom_0_floor");
        assert!(paths.contains(&floor), "{floor} missing; have {paths:?}");
        assert_eq!(num_rows(&engine, &floor, "step"), 12);
        let last = format!("/eval/episode_{k}/actions/dim_{}", act_dim - 1);
        assert_eq!(num_rows(&engine, &last, "step"), 12);
    }
    let torso = "/world/episode_1/geom_1_torso_geom";
    assert!(column(&engine, torso, "Ellipsoids3D:half_sizes").is_some());
    let tr: Vec<Vec<rerun::components::Translation3D>> = rows(&engine, torso, "Transform3D:translation", Some("step"));
    assert_eq!(tr[11][0].0.0, frames[11].pos[1].map(|v| v as f32));
}

#[test]
fn inconsistent_episodes_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let rec = Recorder::to_file(&dir.path().join("bad.rrd"), "viz_bad").unwrap();
    let fx = fixture(8, 2);
    let ok = EpisodeLog {
        index: 0,
        control_dt: 0.05,
        actions: &fx.actions,
        rewards: &fx.rewards,
        spectra: &fx.spectra,
        frequencies_hz: &fx.freqs,
        ..Default::default()
    };
    rec.episode(&ok).unwrap();
    let short = &fx.freqs[1..];
    let err = rec.episode(&EpisodeLog { frequencies_hz: short, ..ok }).unwrap_err();
    assert!(err.to_string().contains("frequencies"), "{err}");
    let ragged = vec![vec![0.0; 2], vec![0.0; 3]];
    assert!(rec.episode(&EpisodeLog { actions: &ragged, ..ok }).is_err());
    let frame = GeomFrame { time: 0.0, pos: vec![[0.0; 3]], mat: vec![[0.0; 9]] };
    assert!(rec.episode(&EpisodeLog { frames: std::slice::from_ref(&frame), ..ok }).is_err(), "1 pose, 0 geoms");
    assert!(rec.episode(&EpisodeLog { control_dt: f64::NAN, ..ok }).is_err());
}

/// A local port nothing listens on: bound by the OS for us, then released. (The default port
/// 9876 may be a researcher's open viewer, which `spawn` would reuse.)
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

#[test]
fn bad_viewer_url_and_missing_viewer_are_errors() {
    let url = format!("http://127.0.0.1:{}", free_port());
    let err = Recorder::connect("viz_url", Some(&url)).err().expect("not a rerun proxy url");
    assert!(err.to_string().contains("connecting to Rerun"), "{err}");

    // No viewer on the port and no executable to start: an error that says what to install.
    let opts = rerun::SpawnOptions {
        port: free_port(),
        executable_path: Some("/nonexistent/viz-test/rerun".into()),
        ..Default::default()
    };
    let err = Recorder::spawn_with("viz_spawn", &opts).err().expect("no rerun executable to spawn");
    assert!(format!("{err:#}").contains("rerun-sdk==0.36.3"), "{err:#}");
    assert!(format!("{err:#}").contains(&format!("port {}", opts.port)), "{err:#}");

    // Without `rerun` on PATH, the default executable fails the same way (on a free port, so an
    // open viewer elsewhere is not reused).
    let on_path =
        std::env::var_os("PATH").map(|p| std::env::split_paths(&p).any(|d| d.join("rerun").is_file())).unwrap_or(false);
    if !on_path {
        let opts = rerun::SpawnOptions { port: free_port(), ..Default::default() };
        let err = Recorder::spawn_with("viz_spawn", &opts).err().expect("no rerun executable to spawn");
        assert!(format!("{err:#}").contains("rerun-sdk==0.36.3"), "{err:#}");
    }
}

#[test]
fn action_dims_are_grouped_by_at_most_four() {
    use viz::blueprint::action_groups;
    assert!(action_groups(0).is_empty());
    assert_eq!(action_groups(1), vec![(0..1)]);
    assert_eq!(action_groups(4), vec![(0..4)]);
    assert_eq!(action_groups(6), [0..3, 3..6], "HalfCheetah, Walker2d: one leg each");
    assert_eq!(action_groups(8), [0..4, 4..8], "Ant: two legs each");
    let humanoid = action_groups(17);
    assert_eq!(humanoid.len(), 5);
    assert!(humanoid.iter().all(|r| (3..=4).contains(&r.len())));
    assert_eq!(humanoid.last().unwrap().end, 17);
}

#[test]
fn the_layout_follows_what_was_logged_across_flushes_and_drop() {
    let dir = tempfile::tempdir().unwrap();
    let fx = fixture(8, 1);
    let ep = |index| EpisodeLog {
        index,
        control_dt: 0.05,
        actions: &fx.actions,
        rewards: &fx.rewards,
        spectra: &fx.spectra,
        frequencies_hz: &fx.freqs,
        ..Default::default()
    };

    // Training only, never flushed: the layout is sent when the recorder is dropped.
    let path = dir.path().join("train.rrd");
    {
        let rec = Recorder::to_file(&path, "viz_train_only").unwrap();
        rec.training(0, 10, &[("loss".to_owned(), 1.0)]).unwrap();
    }
    let (_, blueprint) = open(&path);
    let root = layout(&blueprint.expect("a layout is sent on drop"));
    assert_eq!(root.views().iter().map(|v| v.contents.clone()).collect::<Vec<_>>(), [["/train/loss"]]);

    // A sweep flushes after each cell: one blueprint, updated to hold every episode, with no
    // 3D view for an analytic task.
    let path = dir.path().join("sweep.rrd");
    {
        let rec = Recorder::to_file(&path, "viz_sweep").unwrap();
        rec.training(0, 10, &[("a/loss".to_owned(), 1.0)]).unwrap();
        rec.episode(&ep(0)).unwrap();
        rec.flush().unwrap();
        rec.training(0, 10, &[("b/loss".to_owned(), 2.0)]).unwrap();
        rec.episode(&ep(1)).unwrap();
        rec.flush().unwrap();
    }
    let (_, blueprint) = open(&path);
    let root = layout(&blueprint.expect("a layout"));
    let Item::Container { children, .. } = &root else { panic!("root is a container") };
    assert_eq!(children.iter().map(Item::name).collect::<Vec<_>>(), ["training", "episode 0", "episode 1"]);
    let loss = root.child("training").unwrap().views();
    assert_eq!(loss.len(), 1, "the cells' losses share one plot");
    assert_eq!(loss[0].contents, ["/train/a/loss", "/train/b/loss"]);
    let ep1 = root.child("episode 1").unwrap().views();
    assert!(ep1.iter().all(|v| v.class != "3D"), "no geometry, no 3D view");
    assert_eq!(ep1.iter().filter(|v| v.class == "BarChart").count(), 1);
}

#[test]
fn a_height_field_is_drawn_as_its_terrain_mesh() {
    // 3 rows × 4 columns, x ∈ [−1, 1], y ∈ [−2, 2], elevations scaled by 0.5.
    let xml = r#"<mujoco><asset><hfield name="terrain" nrow="3" ncol="4" size="1 2 0.5 0.1"
        elevation="0 1 0 1  0.5 0.5 0.5 0.5  1 0 1 0"/></asset>
        <worldbody><geom name="ground" type="hfield" hfield="terrain"/></worldbody></mujoco>"#;
    let model = std::sync::Arc::new(MjModel::from_xml_string(xml).unwrap());
    let shapes = geom_shapes(&model);
    assert_eq!(shapes[0].kind, GeomKind::HeightField);
    let (nrow, ncol, z) = shapes[0].terrain.clone().expect("the grid is read from the model");
    assert_eq!((nrow, ncol, z.len()), (3, 4, 12));
    let data: tasks::mujoco_env::Physics = MjData::new(Box::new((*model).clone()));
    let frames = vec![geom_frame(&data)];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hfield.rrd");
    {
        let rec = Recorder::to_file(&path, "viz_hfield").unwrap();
        let (actions, rewards) = (vec![vec![0.0]], vec![0.0]);
        let spectra: Vec<Vec<f64>> = vec![vec![]];
        rec.episode(&EpisodeLog {
            index: 0,
            control_dt: 0.02,
            actions: &actions,
            rewards: &rewards,
            spectra: &spectra,
            frequencies_hz: &[],
            frames: &frames,
            geoms: &shapes,
            ..Default::default()
        })
        .unwrap();
        rec.flush().unwrap();
    }
    let (engine, _) = open(&path);
    let entity = "/world/episode_0/geom_0_ground";
    let vertices: Vec<Vec<rerun::components::Position3D>> = rows(&engine, entity, "Mesh3D:vertex_positions", None);
    let v = &vertices[0];
    assert_eq!(v.len(), 12);
    // MuJoCo stores the XML's first row (the +y edge) last: grid row 0 is the −y edge, here
    // the XML's last row "1 0 1 0"; elevations are scaled by size[2] = 0.5.
    assert_eq!((v[0].0.x(), v[0].0.y(), v[0].0.z()), (-1.0, -2.0, 0.5), "−x, −y corner");
    assert_eq!(v[1].0.z(), 0.0);
    assert_eq!((v[4].0.y(), v[4].0.z()), (0.0, 0.25), "the middle row");
    assert_eq!((v[11].0.x(), v[11].0.y(), v[11].0.z()), (1.0, 2.0, 0.5), "+x, +y corner: the XML's first row");
    let triangles: Vec<Vec<rerun::components::TriangleIndices>> =
        rows(&engine, entity, "Mesh3D:triangle_indices", None);
    assert_eq!(triangles[0].len(), 2 * 2 * 3, "two triangles per grid cell");
}
