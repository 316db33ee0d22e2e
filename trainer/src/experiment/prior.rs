//! Training the ordinary-kick prior ([`crate::learning::imitation`] under [`crate::learning::ppo`]),
//! with checkpoints, a training log, resume, and export to the frozen policy
//! format the runtime loads.
//!
//! A run lives in one folder: `config.json` (what was asked), `checkpoint.bkppo`
//! (rewritten atomically every `checkpoint_every` iterations and at the end),
//! `log.csv` (one row per iteration) and, from [`export`], the policy file.
//! `--resume` reloads the checkpoint and rebuilds the environments from their
//! seed and the iteration count, so the result has the same bytes as an
//! uninterrupted run.

use crate::files::durable::write_atomic;
use crate::learning::imitation::{ImitationEnv, Tally};
use crate::learning::ppo::{IterationStats, Ppo, PpoConfig};
use crate::sim::KickTask;
use bk_shared::action::{ACTION_DIM, ActionOrigin, DEFAULT_ACTION_SCALE};
use bk_shared::mlp::Activation;
use bk_shared::observation::OBS_DIM;
use bk_shared::policy::{PolicyMeta, ReferenceMotion, encode, encoded_len};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A training run's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PriorConfig {
    /// PPO.
    pub ppo: PpoConfig,
    /// Iterations to reach.
    pub iterations: u64,
    /// Checkpoint every this many iterations.
    pub checkpoint_every: u64,
    /// Ball offsets within ± this, m.
    pub context_range: f64,
    /// Domain randomisation of the training episodes.
    #[serde(default)]
    pub randomisation: crate::sim::Randomisation,
    /// A PPO checkpoint a new run starts from (its networks, normaliser and
    /// optimiser state; iteration count reset to 0), instead of from scratch.
    #[serde(default)]
    pub init: Option<String>,
    /// With `init`: the warm-started policy's action std is set to this
    /// (every dimension; [`Ppo::set_action_std`]) instead of the checkpoint's.
    #[serde(default)]
    pub init_action_std: Option<f32>,
    /// The reward's weights and scales (and the episodes' start mix); runs
    /// before this field existed used the defaults.
    #[serde(default)]
    pub weights: crate::learning::imitation::ImitationWeights,
    /// The foot–ball contact set (`legacy` for runs before the calibration).
    #[serde(default)]
    pub contact: crate::ball::calibration::ContactPreset,
    /// The reference motion trained on: a G1 reference CSV (`*.robot.csv`, as
    /// `bk-train retarget` writes it), as given on the command line; `None`
    /// (and absent from the file): the embedded `kick_level2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// The reference's feet (`retargeted` for runs before planting).
    #[serde(default)]
    pub feet: crate::motion::planting::ReferenceFeet,
}

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum PriorError {
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The checkpoint.
    #[error(transparent)]
    Checkpoint(#[from] crate::learning::ppo::CheckpointError),
    /// A resumed run with other settings.
    #[error(
        "{path}: the run was started with other settings ({what}); use a new folder or the same settings"
    )]
    Mismatch {
        /// The config file.
        path: PathBuf,
        /// What differs.
        what: String,
    },
    /// The policy file.
    #[error("export: {0}")]
    Export(String),
    /// The reference motion could not be read (its file and line).
    #[error(transparent)]
    Reference(#[from] crate::files::csv::CsvError),
}

/// The task a run trains on: its reference motion (`reference`, else the
/// embedded one), contact set and feet.
pub fn task_of(
    reference: Option<&str>,
    contact: crate::ball::calibration::ContactPreset,
    feet: crate::motion::planting::ReferenceFeet,
) -> Result<Arc<KickTask>, PriorError> {
    Ok(match reference {
        Some(path) => crate::learning::imitation::task_from(
            &crate::motion::Motion::read_robot_csv(Path::new(path))?,
            contact,
            feet,
            crate::sim::Strike::Ours,
        ),
        None => crate::learning::imitation::task(contact, feet),
    })
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> PriorError + '_ {
    move |source| PriorError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The environments of a run after `iterations` iterations: rebuilt from the
/// seed and stepped with the checkpoint's own policy is not needed — the
/// environments reset themselves every episode, so a resumed run starts them
/// afresh from a seed derived from the iteration (the same in both runs).
fn environments(task: &Arc<KickTask>, cfg: &PriorConfig, iteration: u64) -> ImitationEnv {
    ImitationEnv::with_settings(
        task.clone(),
        cfg.ppo.num_envs,
        cfg.ppo.seed ^ iteration.wrapping_mul(0x9E37_79B9_7F4A_7C15),
        cfg.context_range,
        cfg.randomisation.clone(),
        cfg.weights.clone(),
    )
}

/// The log's header.
pub const LOG_HEADER: &str = "iteration,mean_reward,episode_return,episode_length,episodes,right_foot_pct,left_foot_pct,fall_pct,right_ball_speed_mps,kl,learning_rate,action_std,surrogate_loss,value_loss,collect_s,update_s";

fn log_row(s: &IterationStats, t: &Tally) -> String {
    let pct = |n: u64| {
        if t.episodes > 0 {
            100.0 * n as f64 / t.episodes as f64
        } else {
            0.0
        }
    };
    let speed = if t.right > 0 {
        t.right_speed_sum / t.right as f64
    } else {
        0.0
    };
    format!(
        "{},{:.5},{:.4},{:.2},{},{:.2},{:.2},{:.2},{:.3},{:.5},{:.3e},{:.4},{:.5},{:.5},{:.3},{:.3}",
        s.iteration,
        s.mean_reward,
        s.mean_episode_return,
        s.mean_episode_length,
        s.episodes,
        pct(t.right),
        pct(t.left),
        pct(t.falls),
        speed,
        s.kl,
        s.learning_rate,
        s.action_std,
        s.surrogate_loss,
        s.value_loss,
        s.collect_s,
        s.update_s
    )
}

/// Trains (or resumes) the prior in `dir`; `progress` sees every iteration.
/// Checkpoints are written every `checkpoint_every` iterations, and whenever
/// `stop` returns true (then training returns early).
pub fn train(
    dir: &Path,
    cfg: &PriorConfig,
    resume: bool,
    mut progress: impl FnMut(&IterationStats, &Tally),
    stop: impl Fn() -> bool,
) -> Result<Ppo, PriorError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let config_path = dir.join("config.json");
    let checkpoint = dir.join("checkpoint.bkppo");
    let log_path = dir.join("log.csv");
    let task = task_of(cfg.reference.as_deref(), cfg.contact, cfg.feet)?;
    let mut ppo = if resume && checkpoint.exists() {
        let saved = read_config(dir)?;
        if saved.ppo != cfg.ppo
            || saved.context_range != cfg.context_range
            || saved.randomisation != cfg.randomisation
            || saved.weights != cfg.weights
            || saved.contact != cfg.contact
            || saved.feet != cfg.feet
            || saved.reference != cfg.reference
        {
            return Err(PriorError::Mismatch {
                path: config_path,
                what: "PPO settings, context range, randomisation, weights, contact set, reference or its feet".into(),
            });
        }
        Ppo::load(&checkpoint)?
    } else {
        let json = serde_json::to_vec_pretty(cfg).expect("serialises");
        write_atomic(&config_path, &json).map_err(io(&config_path))?;
        write_atomic(&log_path, format!("{LOG_HEADER}\n").as_bytes()).map_err(io(&log_path))?;
        match &cfg.init {
            Some(path) => {
                let mut ppo = Ppo::load(Path::new(path))?;
                if ppo.config.actor_hidden != cfg.ppo.actor_hidden
                    || ppo.config.critic_hidden != cfg.ppo.critic_hidden
                {
                    return Err(PriorError::Mismatch {
                        path: PathBuf::from(path),
                        what: "network widths".into(),
                    });
                }
                ppo.reconfigure(cfg.ppo.clone());
                if let Some(std) = cfg.init_action_std {
                    ppo.set_action_std(std);
                }
                ppo.iteration = 0;
                ppo.rng = crate::rng::SplitMix64::new(cfg.ppo.seed);
                ppo
            }
            None => Ppo::new(cfg.ppo.clone(), OBS_DIM, ACTION_DIM),
        }
    };
    // Keep only the log rows up to the checkpoint (a crash may have left more).
    truncate_log(&log_path, ppo.iteration).map_err(io(&log_path))?;
    let mut log = std::fs::OpenOptions::new()
        .append(true)
        .open(&log_path)
        .map_err(io(&log_path))?;
    let mut env = environments(&task, cfg, ppo.iteration);
    // The phase observation is already in [0, 1]: do not normalise it.
    for i in bk_shared::observation::REF_PHASE {
        ppo.normalizer.frozen[i] = true;
    }
    while ppo.iteration < cfg.iterations {
        env.tally = Tally::default();
        let stats = ppo.iterate(&mut env);
        writeln!(log, "{}", log_row(&stats, &env.tally)).map_err(io(&log_path))?;
        progress(&stats, &env.tally);
        let stopping = stop();
        if ppo.iteration.is_multiple_of(cfg.checkpoint_every)
            || ppo.iteration == cfg.iterations
            || stopping
        {
            log.flush().map_err(io(&log_path))?;
            ppo.save(&checkpoint).map_err(io(&checkpoint))?;
            // Environments restart from the checkpoint's iteration, in both an
            // uninterrupted and a resumed run.
            env = environments(&task, cfg, ppo.iteration);
        }
        if stopping {
            break;
        }
    }
    Ok(ppo)
}

fn truncate_log(path: &Path, iterations: u64) -> std::io::Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return write_atomic(path, format!("{LOG_HEADER}\n").as_bytes());
    };
    let keep: Vec<&str> = text.lines().take(1 + iterations as usize).collect();
    write_atomic(path, (keep.join("\n") + "\n").as_bytes())
}

/// The policy file of a learner: its actor, normaliser, the kick window's
/// reference (actions are residuals on it) at 50 Hz.
pub fn export(ppo: &Ppo, task: &KickTask) -> Result<Vec<u8>, PriorError> {
    let reference = task.window_reference();
    let (mean, std) = ppo.normalizer.mean_std();
    let meta = PolicyMeta {
        widths: &ppo.actor.widths,
        activation: Activation::Elu,
        action_origin: ActionOrigin::ReferencePose,
        action_scale: DEFAULT_ACTION_SCALE,
        reference: Some(ReferenceMotion {
            rate_hz: 50.0,
            frames: &reference,
        }),
    };
    let mut out = vec![0u8; encoded_len(&ppo.actor.widths, Some(reference.len()))];
    encode(&meta, &mean, &std, ppo.actor_params(), &mut out)
        .map_err(|e| PriorError::Export(e.to_string()))?;
    Ok(out)
}

/// Reads a run's training log (for plots): the rows as numbers.
pub fn read_log(path: &Path) -> Result<Vec<Vec<f64>>, PriorError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    Ok(text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect())
}

/// A run's settings, `dir/config.json`.
pub fn read_config(dir: &Path) -> Result<PriorConfig, PriorError> {
    let path = dir.join("config.json");
    let bytes = std::fs::read(&path).map_err(io(&path))?;
    serde_json::from_slice(&bytes).map_err(|e| PriorError::Mismatch {
        path,
        what: e.to_string(),
    })
}

/// The task a checkpoint was trained on, as far as a frozen policy needs it
/// (the contact set and the reference's feet, which fix the reference frames
/// it stores), from the run settings beside it: `NAME-config.json` for a
/// checkpoint kept as `NAME.bkppo` (as in `policies/`), else the folder's
/// `config.json` (a prior run's or an adaptation run's: both carry the two
/// fields). Returns the settings file used, or `None` where there is none.
pub fn task_of_checkpoint(
    checkpoint: &Path,
) -> Result<Option<(Arc<KickTask>, PathBuf)>, PriorError> {
    #[derive(Deserialize)]
    struct TaskSettings {
        #[serde(default)]
        contact: crate::ball::calibration::ContactPreset,
        #[serde(default)]
        feet: crate::motion::planting::ReferenceFeet,
        #[serde(default)]
        reference: Option<String>,
    }
    let dir = checkpoint.parent().unwrap_or(Path::new("."));
    let stem = checkpoint
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for path in [
        dir.join(format!("{stem}-config.json")),
        dir.join("config.json"),
    ] {
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        let t: TaskSettings = serde_json::from_slice(&bytes).map_err(|e| PriorError::Mismatch {
            path: path.clone(),
            what: format!("{e}: expected a run's config.json (its `contact` and `feet`)"),
        })?;
        return Ok(Some((
            task_of(t.reference.as_deref(), t.contact, t.feet)?,
            path,
        )));
    }
    Ok(None)
}

/// Iterations per point of [`plot_curve`]: environments reset together, so a
/// single iteration sees few episodes or many.
pub const CURVE_WINDOW: usize = 10;

/// [`CURVE_WINDOW`] consecutive rows of a run's log (`log.csv`, [`read_log`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// The first and the last iteration in it.
    pub iterations: (f64, f64),
    /// Mean reward per step over its iterations.
    pub mean_reward: f64,
    /// Episodes that ended in it.
    pub episodes: f64,
    /// Right foot first and falls, % of those episodes (`None` without any).
    pub right_pct: Option<f64>,
    /// See `right_pct`.
    pub falls_pct: Option<f64>,
}

/// The log in windows of [`CURVE_WINDOW`] rows (complete rows only), the
/// rates weighted by the episodes that ended in each iteration.
pub fn windows(log: &[Vec<f64>]) -> Vec<Window> {
    // columns: 0 iteration, 1 mean reward, 4 episodes ended, 5 right foot first %, 7 falls %
    log.chunks(CURVE_WINDOW)
        .filter(|w| w.iter().all(|r| r.len() > 7))
        .map(|w| {
            let episodes: f64 = w.iter().map(|r| r[4]).sum();
            let rate = |c: usize| {
                (episodes > 0.0).then(|| w.iter().map(|r| r[4] * r[c]).sum::<f64>() / episodes)
            };
            Window {
                iterations: (w[0][0], w[w.len() - 1][0]),
                mean_reward: w.iter().map(|r| r[1]).sum::<f64>() / w.len() as f64,
                episodes,
                right_pct: rate(5),
                falls_pct: rate(7),
            }
        })
        .collect()
}

/// The training curve of the run in `dir` (its `log.csv` and `config.json`)
/// as three panels — mean reward, right foot first, falls — each point a
/// window of [`CURVE_WINDOW`] iterations, the rates weighted by the episodes
/// that ended in it; written to `path` (PNG, or SVG for `.svg`).
pub fn plot_curve(dir: &Path, path: &Path) -> Result<(), PriorError> {
    use crate::report::plot::{Figure, Series, Style, write_panels};
    let windows = windows(&read_log(&dir.join("log.csv"))?);
    let cfg = read_config(dir)?;
    let series = |f: &dyn Fn(&Window) -> Option<f64>| -> Vec<(f64, f64)> {
        windows
            .iter()
            .filter_map(|w| f(w).map(|v| (w.iterations.1, v)))
            .collect()
    };
    let panel = |title: &str, y: &str, pts, colour| {
        Figure::new(title, "PPO iteration", y).with(Series::new("", pts, Style::LineDots, colour))
    };
    let randomised = cfg.randomisation.label();
    write_panels(
        &format!("Prior training: {}", crate::report::plot::shown(dir)),
        &format!(
            "per {CURVE_WINDOW} iterations, rates over the episodes that ended; {} envs x {} steps, seed {}, randomisation {randomised}{}",
            cfg.ppo.num_envs,
            cfg.ppo.steps_per_env,
            cfg.ppo.seed,
            cfg.init.as_ref().map(|i| format!(", from {i}")).unwrap_or_default()
        ),
        &[
            panel(
                "mean reward per step",
                "reward",
                series(&|w| Some(w.mean_reward)),
                0,
            ),
            panel("right foot first", "% of episodes", series(&|w| w.right_pct), 1),
            panel("falls", "% of episodes", series(&|w| w.falls_pct), 3),
        ],
        900,
        230,
        path,
    )
    .map_err(|e| PriorError::Export(e.to_string()))
}

/// A tiny run (4 envs × 8 steps, 16-unit networks, one iteration) for tests.
#[cfg(test)]
pub(crate) fn tiny_config() -> PriorConfig {
    PriorConfig {
        ppo: crate::learning::ppo::PpoConfig {
            num_envs: 4,
            steps_per_env: 8,
            actor_hidden: vec![16],
            critic_hidden: vec![16],
            ..crate::learning::ppo::PpoConfig::cpu()
        },
        iterations: 1,
        checkpoint_every: 1,
        context_range: 0.05,
        randomisation: crate::sim::Randomisation::default(),
        init: None,
        init_action_std: None,
        weights: crate::learning::imitation::ImitationWeights::default(),
        contact: crate::ball::calibration::ContactPreset::Legacy,
        reference: None,
        feet: crate::motion::planting::ReferenceFeet::Retargeted,
    }
}

/// Trains [`tiny_config`] in `dir` and returns its checkpoint, for tests.
#[cfg(test)]
pub(crate) fn tiny_prior(dir: &Path) -> PathBuf {
    train(dir, &tiny_config(), false, |_, _| {}, || false).expect("a tiny prior trains");
    dir.join("checkpoint.bkppo")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stopping_at_the_first_impact_keeps_every_response_and_flight() {
        use crate::ball::calibration::ContactPreset;
        use crate::motion::planting::ReferenceFeet;
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies");
        let task = crate::learning::imitation::task(ContactPreset::Paper, ReferenceFeet::Planted);
        let contexts = crate::sim::Context::bank(6, 11, 0.05);
        for name in ["prior.bkp", "banana_kick.bkp"] {
            let bytes = std::fs::read(root.join(name)).unwrap();
            let full = evaluate_policy(&bytes, &task, &contexts, 1.0).unwrap();
            let short = first_impacts(&bytes, &task, &contexts).unwrap();
            for (f, s) in full.iter().zip(&short) {
                assert!(f.response.is_some(), "{name}: every context is struck");
                assert_eq!(f.response, s.response, "{name}");
                assert_eq!(f.flight, s.flight, "{name}");
                assert_eq!(f.foot_point, s.foot_point, "{name}");
                assert_eq!(s.end, crate::sim::Termination::Struck);
                assert_ne!(f.end, crate::sim::Termination::Struck);
                // The kick lands in the first half of the episode.
                assert!(2 * s.steps < f.steps, "{name}: {} of {}", s.steps, f.steps);
            }
        }
    }

    #[test]
    fn a_checkpoint_is_exported_on_the_task_its_run_settings_name() {
        use crate::ball::calibration::ContactPreset;
        use crate::motion::planting::ReferenceFeet;
        let dir = std::env::temp_dir().join(format!("bk-task-of-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let reference = |c, f| crate::learning::imitation::task(c, f).window_reference();
        let planted = reference(ContactPreset::Legacy, ReferenceFeet::Planted);
        assert_ne!(
            planted,
            reference(ContactPreset::Legacy, ReferenceFeet::Retargeted)
        );
        let of = |name: &str| task_of_checkpoint(&dir.join(name)).unwrap();
        // nothing beside it: none (the CLI then says it uses the default)
        assert!(of("round-004.bkppo").is_none());
        // an adaptation run's config.json (not a prior's): its feet
        std::fs::write(
            dir.join("config.json"),
            r#"{"method": "DirectFinal", "feet": "planted", "contact": "legacy"}"#,
        )
        .unwrap();
        let (task, from) = of("round-004.bkppo").unwrap();
        assert_eq!(from, dir.join("config.json"));
        assert_eq!(task.window_reference(), planted);
        // NAME-config.json beside NAME.bkppo comes first
        std::fs::write(dir.join("prior-config.json"), r#"{"feet": "retargeted"}"#).unwrap();
        let (task, from) = of("prior.bkppo").unwrap();
        assert_eq!(from, dir.join("prior-config.json"));
        assert_eq!(
            task.window_reference(),
            reference(ContactPreset::Legacy, ReferenceFeet::Retargeted)
        );
        // settings that are not a run's: an error naming the file
        std::fs::write(dir.join("bad-config.json"), "[1, 2]").unwrap();
        let err = task_of_checkpoint(&dir.join("bad.bkppo"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("bad-config.json"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    fn tiny() -> PriorConfig {
        PriorConfig {
            iterations: 4,
            checkpoint_every: 2,
            ..tiny_config()
        }
    }

    #[test]
    fn resumed_training_gives_the_same_bytes_and_exports_a_loadable_policy() {
        let base = std::env::temp_dir().join(format!("bk-prior-{}", std::process::id()));
        let (a, b) = (base.join("a"), base.join("b"));
        let cfg = tiny();
        let straight = train(&a, &cfg, false, |_, _| {}, || false).unwrap();
        // interrupted after 2 iterations, then resumed
        let half = PriorConfig {
            iterations: 2,
            ..cfg.clone()
        };
        train(&b, &half, false, |_, _| {}, || false).unwrap();
        let resumed = train(&b, &cfg, true, |_, _| {}, || false).unwrap();
        assert_eq!(straight.params, resumed.params);
        assert_eq!(
            std::fs::read(a.join("checkpoint.bkppo")).unwrap(),
            std::fs::read(b.join("checkpoint.bkppo")).unwrap()
        );
        let log = read_log(&b.join("log.csv")).unwrap();
        assert_eq!(log.len(), 4);
        assert_eq!(log[3][0], 4.0);
        // other settings are refused on resume
        let other = PriorConfig {
            context_range: 0.01,
            ..cfg.clone()
        };
        assert!(matches!(
            train(&b, &other, true, |_, _| {}, || false),
            Err(PriorError::Mismatch { .. })
        ));
        let mut weights = crate::learning::imitation::ImitationWeights::default();
        weights.root.2 = 20.0;
        let other = PriorConfig {
            weights,
            ..cfg.clone()
        };
        assert!(matches!(
            train(&b, &other, true, |_, _| {}, || false),
            Err(PriorError::Mismatch { .. })
        ));
        // export: the shared reader accepts it, with the window as reference
        let task = crate::learning::imitation::default_task();
        let bytes = export(&straight, &task).unwrap();
        let view = bk_shared::policy::PolicyView::parse(&bytes).unwrap();
        assert_eq!(view.widths(), &[OBS_DIM, 16, ACTION_DIM]);
        let (_, frames) = view.reference.as_ref().unwrap();
        assert_eq!(frames.len(), (task.window.1 - task.window.0 + 1) * 23);
        let _ = std::fs::remove_dir_all(&base);
    }
}

/// One evaluated episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// The context.
    pub context: crate::sim::Context,
    /// The response at the first contact (`None`: the ball was not touched).
    pub response: Option<crate::rise::Response>,
    /// How the episode ended.
    pub end: crate::sim::Termination,
    /// The ball's flight after the first contact, to 20 m or the ground.
    pub flight: Option<crate::ball::flight::Flight>,
    /// Policy steps taken until `end` (50 Hz).
    pub steps: usize,
    /// Where on the striking sole the first contact was, in its ankle-roll
    /// frame, m.
    pub foot_point: Option<nalgebra::Vector3<f64>>,
    /// The ball's launch elevation after the first contact, radians
    /// ([`crate::sim::KickEnv::launch_elevation`]).
    pub launch_elevation: Option<f64>,
    /// How far to the side of the ball's centre the first contact was, m
    /// ([`crate::sim::KickEnv::lateral_offset`]: positive towards the ball's
    /// right side seen along the kick).
    pub lateral_offset: Option<f64>,
    /// Where the striking foot moved and where the contact normal pointed at
    /// the first contact ([`crate::sim::KickEnv::strike_angles`]), and where
    /// the right foot pointed at the end of that policy step
    /// ([`crate::sim::KickEnv::right_foot_yaw`]), radians from the kick
    /// direction.
    pub strike_angles: Option<(f64, f64, f64)>,
}

/// How far an evaluation simulates each episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Horizon {
    /// To the episode's own end (window over, fall, …): falls and the
    /// stance after the kick are measured.
    Episode,
    /// To the first impact (or the episode's end if the ball is never
    /// touched): the response and the ball's path, which depend on that
    /// impact alone ([`crate::sim::KickEnv::response`],
    /// [`crate::sim::KickEnv::flight`]), are the same as over the whole
    /// episode; the episode's `end` is [`crate::sim::Termination::Struck`].
    FirstImpact,
}

/// How each episode of an evaluation is rolled out.
#[derive(Clone, Copy, Debug)]
pub struct Rollout<'a> {
    /// Each episode starts with the reference's joint velocities × this
    /// (1: reference-state initialisation; 0: at rest, as on the robot).
    pub velocity_scale: f32,
    /// Robots, balls and sensors are drawn from these ranges (episode `i`'s
    /// draw seeded by `seed` and `i`; observation noise included).
    pub randomisation: &'a crate::sim::Randomisation,
    /// The seed of the draws.
    pub seed: u64,
    /// The standard deviation of independent Gaussian noise on each action
    /// (from the same seeded stream), as PPO's exploration adds in training;
    /// 0 runs the mean, as deployed.
    pub action_std: f32,
    /// How far each episode is simulated.
    pub horizon: Horizon,
}

/// Runs a frozen policy file (exactly as the runtime evaluates it: the shared
/// parser, normalisation and MLP) with its mean action on each context, each
/// episode starting with the reference's joint velocities × `velocity_scale`
/// (1: reference-state initialisation; 0: at rest, as on the robot).
pub fn evaluate_policy(
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[crate::sim::Context],
    velocity_scale: f32,
) -> Result<Vec<Episode>, PriorError> {
    let off = crate::sim::Randomisation::off();
    evaluate_policy_varied(bytes, task, contexts, velocity_scale, &off, 0, 0.0)
}

/// The first impacts of a frozen policy file (actor mean, nominal robot,
/// reference-state starts) on `contexts`: [`evaluate_policy`] with each
/// episode stopped at its first impact ([`Horizon::FirstImpact`]). Its
/// responses and flights are those of the whole episodes, at a fraction of
/// the cost: what the adaptation's bank and the comparison's terminal
/// evaluation measure.
pub fn first_impacts(
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[crate::sim::Context],
) -> Result<Vec<Episode>, PriorError> {
    let off = crate::sim::Randomisation::off();
    roll_out(
        bytes,
        task,
        contexts,
        &Rollout {
            velocity_scale: 1.0,
            randomisation: &off,
            seed: 0,
            action_std: 0.0,
            horizon: Horizon::FirstImpact,
        },
    )
}

/// As [`evaluate_policy`] on robots, balls and sensors drawn from
/// `randomisation` as in training (episode `i`'s draw seeded by `seed` and
/// `i`; observation noise included): how robust the policy is. With
/// `action_std` > 0 each action gets independent Gaussian noise of that
/// standard deviation (from the same seeded stream), as PPO's exploration
/// adds in training: 0 runs the mean, as deployed.
pub fn evaluate_policy_varied(
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[crate::sim::Context],
    velocity_scale: f32,
    randomisation: &crate::sim::Randomisation,
    seed: u64,
    action_std: f32,
) -> Result<Vec<Episode>, PriorError> {
    roll_out(
        bytes,
        task,
        contexts,
        &Rollout {
            velocity_scale,
            randomisation,
            seed,
            action_std,
            horizon: Horizon::Episode,
        },
    )
}

/// Runs a frozen policy file on each context as `how` says (in parallel;
/// episode `i` is the same whatever the thread count).
pub fn roll_out(
    bytes: &[u8],
    task: &Arc<KickTask>,
    contexts: &[crate::sim::Context],
    how: &Rollout<'_>,
) -> Result<Vec<Episode>, PriorError> {
    use crate::sim::KickEnv;
    use bk_shared::mlp::normalize;
    use bk_shared::mlp::packed::{Kernel, forward_packed, pack, packed_len, packed_scratch_len};
    use rayon::prelude::*;
    let view = bk_shared::policy::PolicyView::parse(bytes)
        .map_err(|e| PriorError::Export(e.to_string()))?;
    let widths = view.widths().to_vec();
    let mut params = vec![0.0; view.params.len()];
    let mut mean = vec![0.0; OBS_DIM];
    let mut std = vec![0.0; OBS_DIM];
    let e = |e: bk_shared::policy::PolicyError| PriorError::Export(e.to_string());
    view.params.copy_to(&mut params).map_err(e)?;
    view.obs_mean.copy_to(&mut mean).map_err(e)?;
    view.obs_std.copy_to(&mut std).map_err(e)?;
    let activation = view.activation;
    // The runtime's forward: packed weights, the kernel it would choose here.
    let mut packed = vec![0.0; packed_len(&widths)];
    pack(&widths, &params, &mut packed).map_err(|e| PriorError::Export(e.to_string()))?;
    let kernel = Kernel::detect();
    let steps = task.episode_end() - task.window.0;
    Ok(contexts
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let mut rng = crate::rng::SplitMix64::new(
                how.seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let v = how
                .randomisation
                .sample(&mut rng, task.model.bodies.len(), &task.ball, steps);
            let mut env = KickEnv::reset_varied(task.clone(), *c, how.velocity_scale, v);
            let mut scratch = vec![0.0; packed_scratch_len(&widths)];
            let mut norm = vec![0.0; OBS_DIM];
            // The right foot's yaw at the end of the policy step that struck.
            let mut struck_yaw = None;
            let end = loop {
                let o = env.noisy_observation();
                normalize(&o, &mean, &std, &mut norm);
                let mut a = [0.0f32; ACTION_DIM];
                let run = forward_packed(
                    kernel,
                    &widths,
                    activation,
                    &packed,
                    &norm,
                    &mut scratch,
                    &mut a,
                );
                if run.is_err() {
                    break crate::sim::Termination::NonFiniteAction;
                }
                if how.action_std > 0.0 {
                    for x in &mut a {
                        *x += how.action_std * rng.normal() as f32;
                    }
                }
                let t = env.step(&a);
                if struck_yaw.is_none() && env.first_impact().is_some() {
                    struck_yaw = Some(env.right_foot_yaw());
                }
                if let Some(t) = t {
                    break t;
                }
                if how.horizon == Horizon::FirstImpact && env.first_impact().is_some() {
                    break crate::sim::Termination::Struck;
                }
            };
            Episode {
                context: *c,
                response: env.response(),
                end,
                flight: env.flight(TARGET_DISTANCE_M),
                steps: env.steps,
                foot_point: env.first_impact().map(|i| i.foot_point),
                launch_elevation: env.launch_elevation(),
                lateral_offset: env.lateral_offset(),
                strike_angles: env
                    .strike_angles()
                    .zip(struck_yaw)
                    .map(|((m, n), y)| (m, n, y)),
            }
        })
        .collect())
}

/// The target plane of an evaluated episode's ball path, m ahead of the ball.
pub const TARGET_DISTANCE_M: f64 = 20.0;

/// A summary of evaluated episodes, as `bk-train play` prints it.
pub fn summary(episodes: &[Episode]) -> String {
    let n = episodes.len().max(1) as f64;
    let right: Vec<&crate::rise::Response> = episodes
        .iter()
        .filter_map(|e| e.response.as_ref())
        .filter(|r| r.correct_foot)
        .collect();
    let left = episodes
        .iter()
        .filter(|e| e.response.as_ref().is_some_and(|r| !r.correct_foot))
        .count();
    let falls = episodes
        .iter()
        .filter(|e| e.end == crate::sim::Termination::Fall)
        .count();
    let fast = right.iter().filter(|r| r.v_ball > 3.0).count();
    let criterion = episodes
        .iter()
        .filter(|e| {
            e.end != crate::sim::Termination::Fall
                && e.response
                    .as_ref()
                    .is_some_and(|r| r.correct_foot && r.v_ball > 3.0)
        })
        .count();
    let mean = |f: &dyn Fn(&crate::rise::Response) -> f64| {
        if right.is_empty() {
            0.0
        } else {
            right.iter().map(|r| f(r)).sum::<f64>() / right.len() as f64
        }
    };
    let bows: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.flight.as_ref().map(|f| f.bow_m))
        .collect();
    let mean_bow = if bows.is_empty() {
        0.0
    } else {
        bows.iter().sum::<f64>() / bows.len() as f64
    };
    let headings: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.flight.as_ref().map(|f| f.heading_change_deg))
        .collect();
    // The flight before the first landing, and what the ground adds after it.
    let med = |f: &dyn Fn(&crate::ball::flight::Flight) -> Option<f64>| {
        crate::evaluation::statistics::median_of_some(
            episodes.iter().map(|e| e.flight.as_ref().and_then(f)),
        )
        .unwrap_or(f64::NAN)
    };
    let elevations: Vec<f64> = episodes
        .iter()
        .filter_map(|e| e.launch_elevation.map(f64::to_degrees))
        .collect();
    let carried = episodes
        .iter()
        .filter(|e| e.flight.as_ref().is_some_and(|f| f.carry.is_some()))
        .count();
    let air = format!(
        "\nin the air (launch to first landing): median launch elevation {:+.1}°, {} of {} kicks fly; median carry {:.2} m in {:.2} s (apex {:.2} m), bow {:.3} m, heading change {:+.1}° (the rest of the path, on the ground: {:+.1}°)",
        crate::evaluation::statistics::median(&elevations),
        carried,
        bows.len(),
        med(&|f| f.carry.map(|c| c.distance_m)),
        med(&|f| f.carry.map(|c| c.time_s)),
        med(&|f| f.carry.map(|c| c.apex_m)),
        med(&|f| f.carry.map(|c| c.bow_m)),
        med(&|f| f.carry.map(|c| c.heading_change_deg)),
        med(&|f| Some(f.heading_change_deg - f.carry.map_or(0.0, |c| c.heading_change_deg))),
    );
    // Where the right sole struck, and how far that is from the instep (a
    // straight kick's place) and the medial forefoot (an inside curl's).
    let points: Vec<nalgebra::Vector3<f64>> = episodes
        .iter()
        .filter(|e| e.response.as_ref().is_some_and(|r| r.correct_foot))
        .filter_map(|e| e.foot_point)
        .collect();
    let foot = if points.is_empty() {
        String::new()
    } else {
        let m = points.iter().sum::<nalgebra::Vector3<f64>>() / points.len() as f64;
        let from = |p: [f64; 3]| {
            let p = nalgebra::Vector3::from(p);
            points.iter().map(|q| (q - p).norm()).sum::<f64>() / points.len() as f64
        };
        format!(
            "\nright sole struck at ({:+.3}, {:+.3}, {:+.3}) m in the ankle frame (mean); from the instep {:.3} m, from the medial forefoot {:.3} m",
            m.x,
            m.y,
            m.z,
            from(crate::sim::env::INSTEP),
            from(crate::sim::env::MEDIAL_FOREFOOT)
        )
    };
    // Where on the ball: the contact's sideways offset from its centre.
    let lateral: Vec<f64> = episodes
        .iter()
        .filter(|e| e.response.as_ref().is_some_and(|r| r.correct_foot))
        .filter_map(|e| e.lateral_offset)
        .collect();
    let foot = if lateral.is_empty() {
        foot
    } else {
        let k = lateral.len() as f64;
        format!(
            "{foot}\nball struck {:+.1} cm to the side of its centre (mean, + its right seen along the kick; mean |·| {:.1} cm)",
            100.0 * lateral.iter().sum::<f64>() / k,
            100.0 * lateral.iter().map(|l| l.abs()).sum::<f64>() / k
        )
    };
    let angles: Vec<(f64, f64, f64)> = episodes
        .iter()
        .filter(|e| e.response.as_ref().is_some_and(|r| r.correct_foot))
        .filter_map(|e| e.strike_angles)
        .collect();
    let foot = if angles.is_empty() {
        foot
    } else {
        let k = angles.len() as f64;
        format!(
            "{foot}\nright foot moving {:+.1}° from the kick direction, contact normal {:+.1}°, the foot pointing {:+.1}° (means, + to the left of the kick)",
            angles.iter().map(|a| a.0).sum::<f64>().to_degrees() / k,
            angles.iter().map(|a| a.1).sum::<f64>().to_degrees() / k,
            angles.iter().map(|a| a.2).sum::<f64>().to_degrees() / k
        )
    };
    format!(
        "{} episodes: right foot first {:.1} % (ball > 3 m/s: {:.1} %), left foot first {:.1} %, ball untouched {:.1} %, falls {:.1} %\n\
         prior criterion (right foot first, ball > 3 m/s, no fall in the window): {:.1} %\n\
         right-foot kicks: ball speed {:.2} m/s, sidespin {:.2} rad/s (|ω| {:.2}), patch error {:.3} m, tangential foot speed {:.2} m/s, alignment {:.3}\n\
         path to {:.0} m (flight, bounces, roll): mean bow {:.3} m, median bow {:.3} m, median heading change {:+.1}° over {} kicks",
        episodes.len(),
        100.0 * right.len() as f64 / n,
        100.0 * fast as f64 / n,
        100.0 * left as f64 / n,
        100.0 * episodes.iter().filter(|e| e.response.is_none()).count() as f64 / n,
        100.0 * falls as f64 / n,
        100.0 * criterion as f64 / n,
        mean(&|r| r.v_ball),
        mean(&|r| r.spin),
        mean(&|r| r.spin_total),
        mean(&|r| r.e_patch),
        mean(&|r| r.v_tan),
        mean(&|r| r.alignment),
        TARGET_DISTANCE_M,
        mean_bow,
        crate::evaluation::statistics::median(&bows),
        crate::evaluation::statistics::median(&headings),
        bows.len()
    ) + &air
        + &foot
}
