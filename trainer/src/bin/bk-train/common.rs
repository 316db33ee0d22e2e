//! What the subcommands share: the adaptation settings, parsers of numbers
//! and files, the stop flag and the progress bar.

use anyhow::{Context, Result};
use std::path::PathBuf;

/// The settings every adaptation run shares (the `cpu` preset's defaults).
#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// The prior's PPO checkpoint to start from.
    #[arg(
        long = "checkpoint",
        value_name = "FILE",
        alias = "prior",
        default_value = "policies/prior.bkppo"
    )]
    pub(crate) prior: PathBuf,
    /// PPO iterations per round (the inner budget).
    #[arg(long, default_value_t = 60)]
    pub(crate) inner: u64,
    /// PPO iterations per run (the environment-interaction budget).
    #[arg(long, default_value_t = 480)]
    pub(crate) budget: u64,
    /// Matched contexts in the bank the methods evaluate candidates on.
    #[arg(long, default_value_t = 512)]
    pub(crate) bank: usize,
    /// Domain randomisation of the training episodes: `on` (the ranges of
    /// `bk_trainer::sim::randomisation`), `off` (the nominal robot), or a JSON
    /// file of ranges (the `randomisation` object of a run's config.json).
    #[arg(long, default_value = "on", value_parser = parse_randomisation)]
    pub(crate) randomisation: RandomisationSource,
    #[command(flatten)]
    pub(crate) contact: bk_trainer::ball::calibration::ContactArg,
    #[command(flatten)]
    pub(crate) feet: bk_trainer::motion::planting::FeetArg,
    #[command(flatten)]
    pub(crate) strike: bk_trainer::sim::StrikeArg,
    /// The fixed reward's weights: a JSON file of the fields to change (the
    /// `weights` object of the prior run's config.json); give the prior's.
    #[arg(long)]
    pub(crate) weights: Option<PathBuf>,
    /// The starting objective η_0 as `w_tan,w_spin,w_speed,σ_patch,σ_tan,σ_spin`
    /// (RISE and the curriculum start there; direct-final trains on it):
    /// default the task's own, `1,1,1,0.02,3,15`. To fine-tune an adapted
    /// policy at the objective it was accepted at, give that round's η
    /// (`incumbent_eta` in its state.json) with `--method direct`.
    #[arg(long, value_parser = parse_eta)]
    pub(crate) eta0: Option<bk_trainer::rise::objective::Eta>,
    /// RISE's acceptance threshold κ on the frontier advance Δ
    /// (`eq:acceptance`; Table `tab:exp-config`: 0.15): a candidate is kept
    /// when Δ ≥ κ (and its correct-foot rate ≥ q_min). RISE and RISE w/o
    /// ranking use it; the other methods do not test Δ.
    #[arg(long, value_parser = parse_kappa)]
    pub(crate) kappa: Option<f64>,
}

/// Parses `--kappa`: a finite number ≥ 0.
pub(crate) fn parse_kappa(s: &str) -> std::result::Result<f64, String> {
    let k: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if !(k.is_finite() && k >= 0.0) {
        return Err(format!(
            "κ must be a finite number ≥ 0 (the paper's: 0.15), not {s}"
        ));
    }
    Ok(k)
}

/// `N` comma-separated numbers (`what`, e.g. "three numbers wx,wy,wz", names
/// them in the error).
pub(crate) fn numbers<const N: usize>(
    s: &str,
    what: &str,
) -> std::result::Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!("expected {what}"));
    }
    let mut v = [0.0f64; N];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p.parse().map_err(|_| format!("{p:?} is not a number"))?;
    }
    Ok(v)
}

/// Parses `--eta0`: six positive numbers, comma-separated.
pub(crate) fn parse_eta(s: &str) -> std::result::Result<bk_trainer::rise::objective::Eta, String> {
    let a: [f64; 6] = numbers(
        s,
        "six numbers w_tan,w_spin,w_speed,sigma_patch,sigma_tan,sigma_spin",
    )?;
    if a.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err("every entry of η must be a positive number".into());
    }
    Ok(bk_trainer::rise::objective::Eta::from_array(a))
}

impl RunArgs {
    pub(crate) fn config(
        &self,
        method: bk_trainer::experiment::adapt::Method,
        seed: u64,
    ) -> Result<bk_trainer::experiment::adapt::AdaptConfig> {
        let base = bk_trainer::experiment::adapt::AdaptConfig::cpu(method, seed);
        Ok(bk_trainer::experiment::adapt::AdaptConfig {
            inner_iterations: self.inner,
            budget_iterations: self.budget,
            bank_size: self.bank,
            randomisation: self.randomisation.load()?,
            contact: self.contact.set,
            feet: self.feet.set,
            strike: self.strike.set,
            weights: match &self.weights {
                Some(path) => imitation_weights(path)?,
                None => Default::default(),
            },
            eta0: self
                .eta0
                .unwrap_or_else(bk_trainer::experiment::adapt::final_objective),
            rise: bk_trainer::rise::continuation::RiseConfig {
                kappa: self.kappa.unwrap_or(base.rise.kappa),
                ..base.rise
            },
            ..base
        })
    }
}

/// A settings object from the JSON file at `path`: `unreadable` says what the
/// flag expected when the file cannot be read; a parse error names the file,
/// line and column, then `expected`.
pub(crate) fn json_file<T: serde::de::DeserializeOwned>(
    path: &str,
    unreadable: impl FnOnce() -> String,
    expected: &str,
) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(unreadable)?;
    serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{path}:{}:{}: {e} (expected {expected})",
            e.line(),
            e.column()
        )
    })
}

/// The reward weights a `--weights FILE` names: the fields given, the
/// defaults for the others; an unknown field is an error (file:line:column).
pub(crate) fn imitation_weights(
    path: &std::path::Path,
) -> Result<bk_trainer::learning::imitation::ImitationWeights> {
    let path = path.display().to_string();
    json_file(
        &path,
        || format!("--weights {path}: expected a readable JSON file"),
        "fields of a run's config.json `weights`",
    )
}

/// `--randomisation`: the ranges of the training episodes' domain
/// randomisation.
#[derive(Clone, Debug)]
pub(crate) enum RandomisationSource {
    /// The ranges of `bk_trainer::sim::randomisation` (`on`).
    On,
    /// The nominal robot (`off`).
    Off,
    /// A JSON file of ranges (the `randomisation` object of a run's config.json).
    File(PathBuf),
}

/// Parses `--randomisation`: `on`, `off`, or a path.
pub(crate) fn parse_randomisation(s: &str) -> std::result::Result<RandomisationSource, String> {
    Ok(match s {
        "on" => RandomisationSource::On,
        "off" => RandomisationSource::Off,
        "" => return Err("expected `on`, `off` or a JSON file".into()),
        path => RandomisationSource::File(PathBuf::from(path)),
    })
}

impl RandomisationSource {
    /// The ranges (a file is read and checked here, with its line on error).
    pub(crate) fn load(&self) -> Result<bk_trainer::sim::Randomisation> {
        match self {
            RandomisationSource::On => Ok(bk_trainer::sim::Randomisation::default()),
            RandomisationSource::Off => Ok(bk_trainer::sim::Randomisation::off()),
            RandomisationSource::File(path) => {
                let r: bk_trainer::sim::Randomisation = json_file(
                    &path.to_string_lossy(),
                    || {
                        format!(
                            "--randomisation {}: expected `on`, `off` or a readable JSON file",
                            path.display()
                        )
                    },
                    "the ranges of a run's config.json `randomisation`",
                )?;
                unknown_ranges(path)?;
                Ok(r)
            }
        }
    }
}

/// A range in a `--randomisation` file that the ranges do not have (a typo,
/// or a newer file) is an error naming the file, its line and the known
/// ranges, not a term silently left off. (Run configs written before a range
/// was removed are still read as they are: this checks the option's file.)
fn unknown_ranges(path: &std::path::Path) -> Result<()> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let given: serde_json::Value = serde_json::from_str(&text)?;
    let known = bk_trainer::sim::Randomisation::names();
    let Some(given) = given.as_object() else {
        anyhow::bail!(
            "{}: expected a JSON object of ranges (the `randomisation` of a run's config.json)",
            path.display()
        );
    };
    if let Some(k) = given.keys().find(|k| !known.contains(*k)) {
        let line = text
            .lines()
            .position(|l| l.contains(&format!("\"{k}\"")))
            .map_or(0, |i| i + 1);
        anyhow::bail!(
            "{}:{line}: unknown range `{k}` (expected one of {})",
            path.display(),
            known.join(", ")
        );
    }
    Ok(())
}

pub(crate) fn stop_flag() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    bk_cli::stop_on_signals().context("signal handler")
}

pub(crate) fn bar(len: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} it ({eta} left) {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::unknown_ranges;

    /// A range the file names that the ranges do not have is an error with
    /// the file, its line and the known names; a range left unwritten when
    /// off (`armature_scale`) is known.
    #[test]
    fn a_randomisation_file_naming_an_unknown_range_says_where() {
        let dir = std::env::temp_dir().join(format!("bk-ranges-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.json");
        std::fs::write(
            &good,
            "{\n  \"push\": [0.5, 0.3],\n  \"armature_scale\": [0.5, 2.0]\n}\n",
        )
        .unwrap();
        unknown_ranges(&good).unwrap();
        let bad = dir.join("bad.json");
        std::fs::write(
            &bad,
            "{\n  \"push\": [0.5, 0.3],\n  \"armature\": [0.5, 2.0]\n}\n",
        )
        .unwrap();
        let e = unknown_ranges(&bad).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}:3: unknown range `armature`", bad.display())),
            "{e}"
        );
        assert!(
            e.contains("armature_scale") && e.contains("point_feet"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
