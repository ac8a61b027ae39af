//! A gait figure of a trained legged policy: one deterministic evaluation episode, the trunk's
//! path from above and the feet's heights over its first seconds.
//!
//! `cargo run --release -p workbench --example gait -- RUN_DIR OUT.png [task.KEY=VALUE ...]`

use anyhow::{Context, Result};
use workbench::{config, eval, plots, run};

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = args.next().context("usage: gait RUN_DIR OUT.png [task.KEY=VALUE ...]")?;
    let out = args.next().context("usage: gait RUN_DIR OUT.png [task.KEY=VALUE ...]")?;
    let overrides: Vec<String> = args.collect();
    let mut loaded = run::load(std::path::Path::new(&dir))?;
    loaded.config.task = config::override_task(&loaded.config.task, &overrides)?;
    let episode = eval::run_episodes_recorded(&loaded.policy, &loaded.config.task, loaded.config.seed, 1, true)?
        .pop()
        .context("no episode")?;
    let task = workbench::tasks::make_with(&loaded.config.task)?;
    let model = task.physics().context("not a MuJoCo task")?.model();
    let names: Vec<String> = (0..model.ffi().ngeom as usize)
        .map(|g| {
            model.id_to_name(workbench::tasks::mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, g).unwrap_or("").to_string()
        })
        .collect();
    let trunk = names.iter().position(|n| n.starts_with("trunk")).context("no trunk geom")?;
    let mut paths = vec![("trunk".to_string(), episode.frames.iter().map(|f| f.pos[trunk]).collect())];
    for (g, name) in names.iter().enumerate().filter(|(_, n)| n.ends_with("_foot")) {
        paths.push((name.clone(), episode.frames.iter().map(|f| f.pos[g]).collect()));
    }
    plots::draw_gait(std::path::Path::new(&out), &paths, task.spec().control_dt, 3.0)?;
    println!("episode of {} steps, return {:.2}; wrote {out}", episode.actions.len(), episode.ret);
    Ok(())
}
