//! A run directory: what `train` writes and `eval` reads.
//!
//! `config.toml` (resolved configuration), `metrics.csv` (one row per PPO iteration, appended
//! as training goes), `model.safetensors` (the final policy) and `eval.json`, with their sha256
//! in `manifest.json` ([`crate::manifest`]). Final files are written to a temporary name and
//! renamed, so a file that exists is complete; the manifest says that it is unchanged.

use crate::config::TrainConfig;
use crate::digest::sha256_hex;
use crate::eval::{self, EvalSummary};
use crate::policy::Policy;
use crate::ppo::{IterationMetrics, Trainer};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use methods::Rng;
use rand::SeedableRng;
use std::io::Write;
use std::path::{Path, PathBuf};

pub use crate::files::{CHECKPOINT, CONFIG, DEPLOY, DRAWS, EVAL, METRICS, MODEL, MODEL_SHA256};
pub use crate::files::{move_into_place, write_atomic};

/// Appends one CSV row per iteration; the header comes from the first row's field names.
struct MetricsCsv {
    path: PathBuf,
    file: std::fs::File,
    wrote_header: bool,
}

impl MetricsCsv {
    fn create(path: &Path) -> Result<Self> {
        let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self { path: path.to_path_buf(), file, wrote_header: false })
    }

    /// Reopen keeping the header and the first `rows` rows (those up to a checkpoint). A row
    /// torn by a crash (fewer fields than the header, or not the next iteration) ends what is
    /// kept, with a warning if rows before the checkpoint are missing. The kept part is written
    /// to a new file and moved into place, so a crash while reopening loses nothing.
    fn reopen(path: &Path, rows: usize) -> Result<Self> {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let kept = whole_rows(&text, rows);
        if !kept.is_empty() && kept.len() < 1 + rows {
            eprintln!(
                "warning: {} keeps {} of the {rows} rows before the checkpoint (a crash cut it short); training goes on from the checkpoint",
                path.display(),
                kept.len() - 1
            );
        }
        let mut contents = kept.join("\n");
        if !contents.is_empty() {
            contents.push('\n');
        }
        write_atomic(path, contents.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .with_context(|| format!("cannot reopen {}", path.display()))?;
        Ok(Self { path: path.to_path_buf(), file, wrote_header: !kept.is_empty() })
    }

    fn append(&mut self, m: &IterationMetrics) -> Result<()> {
        let value = serde_json::to_value(m)?;
        let fields = value.as_object().expect("metrics serialise as an object");
        let mut text = String::new();
        if !self.wrote_header {
            text = format!("{}\n", fields.keys().cloned().collect::<Vec<_>>().join(","));
        }
        let cells: Vec<String> = fields
            .values()
            .map(|v| match v {
                serde_json::Value::Null => "nan".to_string(),
                other => other.to_string(),
            })
            .collect();
        text.push_str(&cells.join(","));
        text.push('\n');
        self.file
            .write_all(text.as_bytes())
            .and_then(|()| self.file.flush())
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        self.wrote_header = true;
        Ok(())
    }
}

/// The header of a metrics CSV and its first `rows` whole rows: each with the header's field
/// count and the next iteration number (1, 2, ...) first.
fn whole_rows(text: &str, rows: usize) -> Vec<&str> {
    let mut lines = text.lines();
    let Some(header) = lines.next().filter(|h| !h.is_empty()) else { return Vec::new() };
    let fields = header.split(',').count();
    let mut kept = vec![header];
    for (i, line) in lines.take(rows).enumerate() {
        let whole = line.split(',').count() == fields && line.split(',').next() == Some((i + 1).to_string().as_str());
        if !whole {
            break;
        }
        kept.push(line);
    }
    kept
}

/// `randomization.csv`: the dynamics each training episode was drawn with, a row per episode.
struct DrawsCsv {
    path: PathBuf,
    file: Option<std::fs::File>,
}

impl DrawsCsv {
    fn new(path: PathBuf) -> Self {
        Self { path, file: None }
    }

    /// Reopen keeping the rows of iterations up to `iteration` (those before a checkpoint).
    fn reopen(path: PathBuf, iteration: usize) -> Result<Self> {
        let Ok(text) = std::fs::read_to_string(&path) else { return Ok(Self::new(path)) };
        let kept: Vec<&str> = text
            .lines()
            .enumerate()
            .filter(|(i, l)| {
                *i == 0 || l.split(',').next().and_then(|k| k.parse::<usize>().ok()).is_some_and(|k| k <= iteration)
            })
            .map(|(_, l)| l)
            .collect();
        // A new file moved into place: a crash while reopening loses nothing.
        let contents: String = kept.iter().map(|l| format!("{l}\n")).collect();
        write_atomic(&path, contents.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("cannot reopen {}", path.display()))?;
        Ok(Self { path, file: Some(file) })
    }

    fn append(&mut self, iteration: usize, draws: &[(usize, Vec<(String, f64)>)]) -> Result<()> {
        let Some(first) = draws.first() else { return Ok(()) };
        if self.file.is_none() {
            let mut file =
                std::fs::File::create(&self.path).with_context(|| format!("cannot create {}", self.path.display()))?;
            let names: Vec<&str> = first.1.iter().map(|(n, _)| n.as_str()).collect();
            writeln!(file, "iteration,env,{}", names.join(","))
                .with_context(|| format!("cannot write {}", self.path.display()))?;
            self.file = Some(file);
        }
        let file = self.file.as_mut().expect("opened above");
        let mut text = String::new();
        for (env, values) in draws {
            // A record for reading, not the state: the checkpoint keeps the draws bitwise.
            let cells: Vec<String> = values.iter().map(|(_, v)| format!("{v:.6}")).collect();
            text.push_str(&format!("{iteration},{env},{}\n", cells.join(",")));
        }
        file.write_all(text.as_bytes())
            .and_then(|()| file.flush())
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(())
    }
}

/// A progress bar over environment steps, hidden when stderr is not a terminal.
pub fn progress_bar(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} steps ({per_sec}, eta {eta}) {msg}",
        )
        .expect("valid template"),
    );
    bar.set_prefix(label.to_string());
    bar
}

/// Called after every iteration (and its checkpoint) with the trainer; an error stops the run.
pub type Observer<'a> = &'a mut dyn FnMut(&Trainer, &IterationMetrics) -> Result<()>;

/// Train `cfg` into `out` (which must not hold a run already), then evaluate.
pub fn train(cfg: &TrainConfig, out: &Path, show_progress: bool) -> Result<EvalSummary> {
    train_observed(cfg, out, show_progress, &mut |_, _| Ok(()))
}

/// [`train`] with an observer of each iteration (live inspection).
pub fn train_observed(cfg: &TrainConfig, out: &Path, show_progress: bool, observer: Observer) -> Result<EvalSummary> {
    cfg.validate()?;
    if out.join(CONFIG).exists() {
        bail!(
            "{} already holds a run; choose another --out, or continue it with `train --resume` (finished results are never overwritten)",
            out.display()
        );
    }
    let mut trainer = new_trainer(cfg)?;
    let created = !out.exists();
    let result = (|| {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        write_atomic(&out.join(CONFIG), cfg.to_toml().as_bytes())?;
        crate::manifest::record(out, &[CONFIG])?;
        let csv = MetricsCsv::create(&out.join(METRICS))?;
        let mut draws = DrawsCsv::new(out.join(DRAWS));
        draws.append(0, &trainer.take_initial_draws())?;
        train_from(cfg, out, trainer, (csv, draws), show_progress, observer)
    })();
    match result {
        Err(e) if crate::files::StorageFault::of(&e).is_some() && !out.join(CHECKPOINT).exists() => {
            // Nothing in it could be resumed: leave no partial run behind.
            discard_unfinished_run(out, created);
            Err(e.context(format!("nothing was kept in {}", out.display())))
        }
        other => other,
    }
}

/// Remove what a fresh run that failed before its first checkpoint wrote into `out` (the
/// folder too, if the run created it).
fn discard_unfinished_run(out: &Path, created: bool) {
    if created {
        let _ = std::fs::remove_dir_all(out);
        return;
    }
    for name in [CONFIG, METRICS, DRAWS, MODEL, EVAL, crate::manifest::MANIFEST, "checkpoint.new"] {
        let path = out.join(name);
        let _ = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
    }
}

/// Continue a killed `train` run in `dir` from its last checkpoint (or from the start if it
/// had none); the result is bitwise the one an uninterrupted run gives.
pub fn resume(dir: &Path, show_progress: bool) -> Result<EvalSummary> {
    resume_with(dir, &[], show_progress)
}

/// [`resume`] with changed options (`ppo.*`, `total_timesteps`, ...; see
/// [`crate::config::override_for_resume`]): the run's `config.toml` records them, and the
/// iterations from the checkpoint on train with them, e.g. a diverged run at a saner rate.
pub fn resume_with(dir: &Path, overrides: &[String], show_progress: bool) -> Result<EvalSummary> {
    resume_observed(dir, overrides, show_progress, &mut |_, _| Ok(()))
}

/// [`resume_with`] with an observer of each iteration.
pub fn resume_observed(
    dir: &Path,
    overrides: &[String],
    show_progress: bool,
    observer: Observer,
) -> Result<EvalSummary> {
    let cfg_path = dir.join(CONFIG);
    if !cfg_path.exists() {
        bail!("{} is not a run directory (no {CONFIG})", dir.display());
    }
    let text = crate::manifest::read_verified_text(dir, CONFIG)?;
    let cfg = TrainConfig::from_toml(&text, &cfg_path.display().to_string())?;
    cfg.validate()?;
    // Finished once its manifest records the weights and the evaluation (or, from before
    // manifests, once both exist). A run killed between writing them and recording them still
    // has its checkpoint, and goes on from there to the same bytes.
    let finished = match crate::manifest::check(dir, &[CONFIG, MODEL, EVAL]) {
        crate::manifest::Status::Verified => true,
        crate::manifest::Status::Unverified => dir.join(MODEL).exists() && dir.join(EVAL).exists(),
        crate::manifest::Status::Damaged(_) => false,
    };
    if finished {
        bail!("the run in {} has finished; nothing to resume", dir.display());
    }
    let changed = !overrides.is_empty();
    let cfg = match changed {
        false => cfg,
        true => {
            let cfg = crate::config::override_for_resume(&text, &cfg_path.display().to_string(), overrides)?;
            write_atomic(&cfg_path, cfg.to_toml().as_bytes())?;
            crate::manifest::record(dir, &[CONFIG])?;
            cfg
        }
    };
    let mut trainer = new_trainer(&cfg)?;
    let checkpoint = [CHECKPOINT, "checkpoint.old"]
        .iter()
        .map(|c| dir.join(c))
        .find(|c| c.join(crate::ppo::CHECKPOINT_STATE).exists());
    if let Some(c) = &checkpoint {
        checkpoint_intact(c)?;
        trainer.load_checkpoint(c)?;
        // The checkpoint keeps the adaptive schedule's current rate; a rate the user set wins.
        if overrides.iter().any(|o| o.trim_start().starts_with("ppo.learning_rate=")) {
            trainer.optimizer.lr = cfg.ppo.learning_rate;
        }
        eprintln!("resuming {} from iteration {} ({} steps)", dir.display(), trainer.iteration, trainer.timesteps);
        if changed {
            eprintln!("with {} from here on (recorded in {CONFIG})", overrides.join(" "));
        }
    } else {
        eprintln!("no checkpoint in {}; training from the start", dir.display());
    }
    let csv = MetricsCsv::reopen(&dir.join(METRICS), trainer.iteration)?;
    let draws = DrawsCsv::reopen(dir.join(DRAWS), trainer.iteration)?;
    train_from(&cfg, dir, trainer, (csv, draws), show_progress, observer)
}

fn new_trainer(cfg: &TrainConfig) -> Result<Trainer> {
    let (method, warnings) = cfg.resolved_method()?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    Trainer::new(&cfg.task, cfg.ppo.clone(), method, cfg.seed)
}

/// Swap a fresh checkpoint into `out/checkpoint`, keeping the previous one until it is written.
fn write_checkpoint(trainer: &Trainer, out: &Path) -> Result<()> {
    let (new, cur, old) = (out.join("checkpoint.new"), out.join(CHECKPOINT), out.join("checkpoint.old"));
    let _ = std::fs::remove_dir_all(&new);
    let files = [crate::ppo::CHECKPOINT_POLICY, crate::ppo::CHECKPOINT_STATE];
    // Synced before the manifest vouches for them, so that after a power loss the checkpoint
    // is whole or refused, never read short.
    let sync = |name: &str| {
        let path = new.join(name);
        std::fs::File::open(&path).and_then(|f| f.sync_all()).with_context(|| format!("cannot sync {}", path.display()))
    };
    let written = trainer
        .save_checkpoint(&new)
        .with_context(|| format!("cannot write the checkpoint {}", new.display()))
        .and_then(|()| files.iter().try_for_each(|f| sync(f)))
        .and_then(|()| crate::manifest::record(&new, &files));
    if let Err(e) = written {
        // The previous checkpoint stays in place, whole.
        let _ = std::fs::remove_dir_all(&new);
        return Err(e);
    }
    let _ = std::fs::remove_dir_all(&old);
    if cur.exists() {
        std::fs::rename(&cur, &old)?;
    }
    std::fs::rename(&new, &cur)?;
    let _ = std::fs::remove_dir_all(&old);
    std::fs::File::open(out)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("cannot sync the folder {}", out.display()))
}

fn train_from(
    cfg: &TrainConfig,
    out: &Path,
    mut trainer: Trainer,
    (mut csv, mut draws): (MetricsCsv, DrawsCsv),
    show_progress: bool,
    observer: Observer,
) -> Result<EvalSummary> {
    let bar = if show_progress {
        progress_bar(cfg.total_timesteps as u64, &format!("{} {} s{}", cfg.task.name, cfg.method, cfg.seed))
    } else {
        ProgressBar::hidden()
    };
    bar.set_position(trainer.timesteps.min(cfg.total_timesteps) as u64);
    let result = trainer.run(cfg.total_timesteps, &mut |t, m| {
        csv.append(m)?;
        draws.append(m.iteration, &t.new_draws)?;
        if cfg.checkpoint_every > 0 && m.iteration % cfg.checkpoint_every == 0 && t.timesteps < cfg.total_timesteps {
            write_checkpoint(t, out)?;
        }
        bar.set_position(m.timesteps.min(cfg.total_timesteps) as u64);
        bar.set_message(format!("return {:.1}", m.ep_return_mean));
        observer(t, m)
    });
    bar.finish_and_clear();
    if let Err(e) = result {
        let kept = out.join(CHECKPOINT);
        let hint = if kept.exists() {
            format!(
                "the last good checkpoint is kept in {}; `workbench train --resume {}` continues from it \
                 (add --set ppo.learning_rate=... to change the options)",
                kept.display(),
                out.display()
            )
        } else {
            "no checkpoint was written yet".to_string()
        };
        // A storage fault keeps its I/O error in the chain, for `bench` and the exit status.
        if crate::files::StorageFault::of(&e).is_some() {
            return Err(e.context(hint));
        }
        return Err(anyhow::anyhow!("{e:#}; {hint}"));
    }
    // The configuration the run was trained with must be the one it records.
    crate::manifest::read_verified(out, CONFIG)?;
    save_model(&trainer.policy, &out.join(MODEL))?;
    let summary = eval::evaluate(&trainer.policy, &cfg.task, cfg.seed, cfg.eval_episodes)?;
    write_atomic(&out.join(EVAL), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    // The configuration is recorded again for runs resumed from before manifests (unchanged
    // otherwise: it verified above).
    let mut written = vec![CONFIG, METRICS, MODEL, EVAL];
    if out.join(DRAWS).exists() {
        written.push(DRAWS);
    }
    crate::manifest::record(out, &written)?;
    let _ = std::fs::remove_dir_all(out.join(CHECKPOINT));
    Ok(summary)
}

/// The weights, synced and renamed into place; the manifest records their hash.
fn save_model(policy: &Policy, path: &Path) -> Result<()> {
    let tmp = path.with_extension("safetensors.partial");
    let written = policy.save(&tmp).with_context(|| format!("cannot write {}", tmp.display())).and_then(|()| {
        std::fs::File::open(&tmp).and_then(|f| f.sync_all()).with_context(|| format!("cannot sync {}", tmp.display()))
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    move_into_place(&tmp, path)
}

/// Refuse a checkpoint whose files do not match its manifest (checkpoints from before
/// manifests are read as they are; their weights still carry a hash in `state.json`).
pub fn checkpoint_intact(dir: &Path) -> Result<()> {
    let status = crate::manifest::check(dir, &[crate::ppo::CHECKPOINT_POLICY, crate::ppo::CHECKPOINT_STATE]);
    if let crate::manifest::Status::Damaged(_) = status {
        bail!(
            "{}: the checkpoint is damaged ({}): delete that folder to resume from the one before it (checkpoint.old) if there is one, or train again",
            dir.display(),
            status.describe()
        );
    }
    Ok(())
}

/// Refuse `dir`'s weights if they do not match the hash written with them (runs from before
/// the hash have none, and are read as they are).
pub(crate) fn verify_model(dir: &Path) -> Result<()> {
    let Ok(line) = std::fs::read_to_string(dir.join(MODEL_SHA256)) else { return Ok(()) };
    let recorded = line.split_whitespace().next().unwrap_or_default();
    let actual = sha256_hex(&std::fs::read(dir.join(MODEL))?);
    if recorded != actual {
        bail!(
            "{} does not match the sha256 recorded in {} when it was written: the weights are damaged. \
             Train the run again (in a sweep: delete the cell folder and run the same bench command)",
            dir.join(MODEL).display(),
            dir.join(MODEL_SHA256).display()
        );
    }
    Ok(())
}

/// A finished run loaded back: its configuration and policy.
pub struct LoadedRun {
    pub dir: PathBuf,
    pub config: TrainConfig,
    pub policy: Policy,
}

pub fn load(dir: &Path) -> Result<LoadedRun> {
    let cfg_path = dir.join(CONFIG);
    if !cfg_path.exists() {
        bail!("{} is not a run directory (no {CONFIG}); train one with `workbench train`", dir.display());
    }
    let text = crate::manifest::read_verified_text(dir, CONFIG)?;
    let config = TrainConfig::from_toml(&text, &cfg_path.display().to_string())?;
    config.validate()?;
    let model = dir.join(MODEL);
    if !model.exists() {
        bail!(
            "{} has no {MODEL}: the run did not finish, or its weights were left out (a results folder in git keeps only their hash)",
            dir.display()
        );
    }
    if crate::manifest::lists(dir, MODEL)? {
        crate::manifest::read_verified(dir, MODEL)?;
    } else {
        verify_model(dir)?;
    }
    let spec = tasks::make_with(&config.task)?.spec().clone();
    // The initial weights are overwritten by the checkpoint; the seed only fixes the shapes.
    let (method, _) = config.resolved_method()?;
    let mut policy = Policy::asymmetric(
        spec.obs_dim(),
        Some(spec.critic_obs_dim).filter(|d| *d > 0),
        spec.act_dim(),
        &config.ppo,
        method.architecture,
        &method.params,
        &mut Rng::seed_from_u64(0),
    )?;
    policy.load(&model).with_context(|| format!("cannot load {}", model.display()))?;
    Ok(LoadedRun { dir: dir.to_path_buf(), config, policy })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_metrics_file_keeps_the_whole_rows_up_to_the_checkpoint_and_drops_a_torn_one() {
        let text = "iteration,a,b\n1,0.5,2\n2,0.25,3\n3,0.1,4\n4,0.0";
        assert_eq!(whole_rows(text, 2), ["iteration,a,b", "1,0.5,2", "2,0.25,3"]);
        assert_eq!(whole_rows(text, 4).len(), 4, "the torn 4th row ends what is kept");
        assert_eq!(whole_rows("iteration,a\n1,2\n3,4\n", 2).len(), 2, "a skipped iteration ends it too");
        assert!(whole_rows("", 3).is_empty());

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(METRICS);
        std::fs::write(&path, text).unwrap();
        let mut csv = MetricsCsv::reopen(&path, 4).unwrap();
        writeln!(csv.file, "4,0.0,5").unwrap();
        drop(csv);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "iteration,a,b\n1,0.5,2\n2,0.25,3\n3,0.1,4\n4,0.0,5\n");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(leftovers.len(), 1, "no temporary file is left: {leftovers:?}");
    }
}
