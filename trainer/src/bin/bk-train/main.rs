//! `bk-train`: the offline side of Banana Kick, one subcommand per file.

mod adapt;
mod calibrate;
mod common;
mod compare;
mod crosscheck;
mod curve;
mod export;
mod flight;
mod kick;
mod model;
mod play;
mod prior;
mod report;
mod retarget;
mod score;

use anyhow::Result;
use bk_trainer::report::plot::Format;
use clap::{Parser, Subcommand};

/// Banana Kick trainer: teaches the simulated G1 a banana kick and evaluates it as the paper does.
///
/// The workflow, one command a step (each writes a folder the next reads):
///   retarget  human mocap → a G1 kick reference          (bk-train retarget --human H.csv --output R.csv)
///   prior     PPO imitation prior on that reference       (bk-train prior --reference R.csv --out runs/prior)
///   adapt     RISE (or a baseline) evolves the kick       (bk-train adapt --checkpoint runs/prior/checkpoint.bkppo --out runs/rise)
///   compare   the paper's comparison over methods × seeds (bk-train compare --out runs/compare)
///   export    a checkpoint as the runtime's policy file, or a policy as ONNX
///   play      a policy on matched contexts; score: the paper's fixed evaluation of responses
/// Then `bk-sim2sim --policy FILE` checks the policy through the runtime in rapier and MuJoCo.
///
/// Also: the G1 model and layouts (model), a ball's flight (flight), the contact calibration
/// (calibrate), the actuators against MuJoCo (crosscheck), a reference played through PD (kick),
/// and a run's report page and curve (report, curve). Figures: PNG, or SVG with --format svg
/// (a file named on the command line takes its format from its extension).
#[derive(Parser)]
#[command(version, verbatim_doc_comment)]
struct Cli {
    /// Figures as `png` or `svg` (prior's curve, crosscheck, compare).
    #[arg(long, global = true, value_enum, default_value_t = Format::Png)]
    format: Format,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Retarget a human motion (`*.human.csv`: 24 SMPL joint positions) to the G1 by
    /// inverse kinematics; compare with the robot reference beside it.
    Retarget(retarget::Args),
    /// Train the ordinary-kick prior (PPO on the imitation task) in a run folder:
    /// checkpoints, log.csv, curve.png; --resume continues a run bit-exactly.
    Prior(prior::Args),
    /// Adapt the prior with RISE or one of its baselines (one seed) in a run folder:
    /// every candidate's checkpoint and bank responses, state.json, log.csv, final.bkp;
    /// --resume continues an interrupted run.
    Adapt(adapt::Args),
    /// Run the paper's comparison: RISE, the LP curriculum, RISE w/o ranking, RISE w/o
    /// feedback and direct-final PPO over seeds under one budget; print Table tab:matched
    /// and Table tab:physical-outcomes; write comparison.json, responses-<method>.csv
    /// (for `bk-train score`) and the figures. Rerun to resume an interrupted comparison.
    Compare(compare::Args),
    /// Write a run's checkpoint as a frozen policy file (the runtime's format),
    /// and/or a policy as ONNX (normalisation + MLP, for onnxruntime or Netron).
    #[command(group(clap::ArgGroup::new("source").required(true)))]
    Export(export::Args),
    /// Roll a frozen policy out on matched contexts (actor mean): summary,
    /// responses CSV and a top-view flight PNG.
    Play(play::Args),
    /// Score kick responses with the paper's fixed evaluation protocol (Table II columns).
    ///
    /// The CSV has one row per seed and matched context:
    /// seed,context,e_patch_m,v_tan_mps,spin_radps,v_ball_mps,alignment,correct_foot[,spin_total_radps]
    /// (spin_radps: the sidespin; spin_total_radps: |ω|, taken as the sidespin when left out)
    Score(score::Args),
    /// Write RUN/report.html: a prior, adaptation or comparison run's settings,
    /// tables, every figure (linked beside it) and the commands that
    /// reproduce it (`prior`, `adapt` and `compare` write it at their end).
    Report(report::Args),
    /// Draw a run's curve again from its folder: a prior's training curve (reward,
    /// right foot first, falls: three panels), or an adaptation run's frontier
    /// advance Δ against its prior over the iterations spent, with κ (and the patch
    /// error and sidespin beside it), and its table.
    Curve(curve::Args),
    /// Print the G1 model, the joint table, the observation/action layouts and their hash.
    Model(model::Args),
    /// Fly a ball alone (gravity, drag, Magnus lift) from the origin along +x and report
    /// the top-view bow, heading change and lateral error at a target plane.
    Flight(flight::Args),
    /// Fit the foot-ball contact parameters (restitution, its speed slope, friction,
    /// tangential restitution) to measured kicks by least squares (--data), or fit
    /// a named contact set to the published figures and write its residual table
    /// (--preset; the figures are carried in data/kick-calibration/).
    ///
    /// --data CSV: impact_speed_mps,impact_angle_deg,offset_m,foot_mass_kg,ball_speed_mps,ball_spin_radps,source
    Calibrate(calibrate::Args),
    /// Play a kick reference through PD in the simulated world (pelvis pinned: no
    /// policy balances the robot yet) and report the kick's response and the
    /// ball's flight.
    Kick(kick::Args),
    /// Cross-check the simulated actuators against MuJoCo (python3 with the
    /// `mujoco` package): per-joint step responses with the pelvis pinned and
    /// two scenarios under load, played in both engines; writes table.txt,
    /// crosscheck.json and one PNG per scenario (orange rapier, blue MuJoCo,
    /// dashed: the target) to --out.
    Crosscheck(crosscheck::Args),
}

fn main() -> Result<()> {
    bk_cli::quiet_user_errors();
    let cli = Cli::parse();
    let fmt = cli.format;
    match cli.command {
        Command::Model(a) => model::run(a, fmt),
        Command::Flight(a) => flight::run(a, fmt),
        Command::Calibrate(a) => calibrate::run(a, fmt),
        Command::Crosscheck(a) => crosscheck::run(a, fmt),
        Command::Prior(a) => prior::run(a, fmt),
        Command::Report(a) => report::run(a, fmt),
        Command::Curve(a) => curve::run(a, fmt),
        Command::Adapt(a) => adapt::run(a, fmt),
        Command::Compare(a) => compare::run(a, fmt),
        Command::Retarget(a) => retarget::run(a, fmt),
        Command::Export(a) => export::run(a, fmt),
        Command::Play(a) => play::run(a, fmt),
        Command::Kick(a) => kick::run(a, fmt),
        Command::Score(a) => score::run(a, fmt),
    }
}
