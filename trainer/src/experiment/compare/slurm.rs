//! The comparison grid as a Slurm job array: one task per (method, seed), each
//! resuming its run folder, so a grid continues where it stopped when resubmitted.

use crate::experiment::adapt::AdaptError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::{CompareConfig, tasks};
use crate::experiment::adapt::io;

/// The configuration a comparison folder was started with
/// (`compare-config.json`: the settings and the prior), so that a job-array
/// task and `--collect` use exactly those.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridFile {
    /// The comparison's settings.
    pub config: CompareConfig,
    /// The prior's checkpoint every run starts from.
    pub prior: PathBuf,
}

impl GridFile {
    /// The file's name in a comparison folder.
    pub const NAME: &'static str = "compare-config.json";

    /// Writes it into `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), AdaptError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let p = dir.join(Self::NAME);
        crate::files::durable::write_atomic(
            &p,
            &serde_json::to_vec_pretty(self).expect("plain data"),
        )
        .map_err(io(&p))
    }

    /// Reads it from `dir`, if it is there.
    pub fn read(dir: &Path) -> Result<Option<GridFile>, AdaptError> {
        let p = dir.join(Self::NAME);
        if !p.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&p).map_err(io(&p))?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| AdaptError::State {
                path: p,
                what: e.to_string(),
            })
    }
}

/// What each array task of [`slurm_script`] asks the scheduler for.
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmResources {
    /// CPU cores per task (the trainer's collection and update use them all).
    pub cpus: u32,
    /// Memory per task, GiB.
    pub mem_gib: u32,
    /// Wall-clock limit per task, hours (a task that hits it resumes when
    /// resubmitted: runs are resumable).
    pub hours: u32,
}

/// A Slurm job-array script for the grid in `dir`: one array task per
/// method × seed ([`tasks`]), each running `bk-train compare --out DIR
/// --task $SLURM_ARRAY_TASK_ID` with the binary at `bk_train` (`$BK_TRAIN`
/// overrides it), on a filesystem every node shares. `script` is where the
/// script is written (its comments say how to submit it). `sbatch` it, then
/// `bk-train compare --out DIR --collect`.
pub fn slurm_script(
    dir: &Path,
    cfg: &CompareConfig,
    bk_train: &Path,
    res: &SlurmResources,
    script: &Path,
) -> String {
    let n = tasks(cfg).len();
    let list: Vec<String> = tasks(cfg)
        .iter()
        .enumerate()
        .map(|(k, (m, s))| format!("#   {k:>3}  {} seed {s}", m.name()))
        .collect();
    let q = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    format!(
        r#"#!/bin/bash
# The paper's comparison grid as a Slurm job array, written by `bk-train compare --emit-slurm`.
# Submit:   sbatch {script}
# Then:     bk-train compare --out {dir} --collect
# Relative paths here are relative to the folder `--emit-slurm` ran in: submit from there.
# Each task resumes its run folder under {dir} (which every node must see) and
# caches its terminal evaluation there; a task that hits the time limit
# continues where it stopped when resubmitted (sbatch --array=K {script}).
# Tasks (SLURM_ARRAY_TASK_ID: method, seed):
{list}
#SBATCH --job-name=bk-compare
#SBATCH --array=0-{last}
#SBATCH --cpus-per-task={cpus}
#SBATCH --mem={mem}G
#SBATCH --time={hours}:00:00
#SBATCH --output={log}
set -euo pipefail
: "${{SLURM_ARRAY_TASK_ID:?set by Slurm (or by hand, to run one task here)}}"
BK_TRAIN="${{BK_TRAIN:-{bin}}}"
exec "$BK_TRAIN" compare --out {qdir} --task "$SLURM_ARRAY_TASK_ID"
"#,
        script = script.display(),
        dir = dir.display(),
        list = list.join("\n"),
        last = n.saturating_sub(1),
        cpus = res.cpus,
        mem = res.mem_gib,
        hours = res.hours,
        log = dir.join("slurm-%A_%a.log").display(),
        bin = bk_train.display(),
        qdir = q(dir),
    )
}
