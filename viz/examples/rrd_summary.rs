//! What an evaluation recording holds, read back from the `.rrd` file: its entities, the action
//! and spectrum series per episode, and the path of every geom whose name matches a filter
//! (start, end, height range). A text view of a recording for machines without a viewer:
//!
//! `cargo run --release -p viz --example rrd_summary -- eval.rrd [GEOM_SUBSTRING...]`

use rerun::components::Translation3D;
use std::collections::BTreeMap;
use viz::read;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: rrd_summary FILE.rrd [GEOM_SUBSTRING...]");
        std::process::exit(2);
    };
    let filters: Vec<String> = args.collect();
    let (engine, _) = read::open(std::path::Path::new(&path));
    let entities = read::entities(&engine);
    let mut per_episode: BTreeMap<String, (usize, usize, usize)> = BTreeMap::new();
    for e in &entities {
        let parts: Vec<&str> = e.trim_start_matches('/').split('/').collect();
        if parts.len() >= 3 && parts[1].starts_with("episode_") {
            let slot = per_episode.entry(parts[1].to_string()).or_default();
            match (parts[0], parts[2]) {
                ("eval", "actions") if parts.len() == 4 => slot.0 += 1,
                ("eval", "spectrum") if parts.len() == 4 => slot.1 += 1,
                ("world", _) => slot.2 += 1,
                _ => {}
            }
        }
    }
    println!("{} entities", entities.len());
    for (ep, (actions, spectra, geoms)) in &per_episode {
        println!("{ep}: {actions} action series, {spectra} spectra, {geoms} geoms");
    }
    for e in entities.iter().filter(|e| e.starts_with("/world/") && filters.iter().any(|f| e.contains(f.as_str()))) {
        let rows: Vec<Vec<Translation3D>> = read::rows(&engine, e, "Transform3D:translation", Some("step"));
        let xyz: Vec<[f32; 3]> = rows.iter().filter_map(|r| r.first()).map(|t| [t.0.x(), t.0.y(), t.0.z()]).collect();
        let (Some(first), Some(last)) = (xyz.first(), xyz.last()) else { continue };
        let (lo, hi) = xyz.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[2]), b.max(p[2])));
        println!(
            "{e}: {} steps, from ({:.2}, {:.2}, {:.3}) to ({:.2}, {:.2}, {:.3}), z in [{lo:.3}, {hi:.3}]",
            xyz.len(),
            first[0],
            first[1],
            first[2],
            last[0],
            last[1],
            last[2]
        );
    }
}
