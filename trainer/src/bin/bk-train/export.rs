//! `bk-train export`: Write a run's checkpoint as a frozen policy file (the runtime's format),

use anyhow::{Context, Result};
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train export`.
#[derive(clap::Args)]
pub struct Args {
    /// Checkpoint (`checkpoint.bkppo` of a run) to freeze into --output,
    /// with the reference of the task it was trained on: contact set and
    /// reference feet from `NAME-config.json` beside `NAME.bkppo`, else
    /// the folder's config.json (a prior or an adaptation run's); the
    /// default task, with a note, without either.
    #[arg(long, group = "source")]
    pub checkpoint: Option<PathBuf>,
    /// Policy file to write from --checkpoint.
    #[arg(long, requires = "checkpoint")]
    pub output: Option<PathBuf>,
    /// An existing policy file to export as ONNX (instead of --checkpoint).
    #[arg(long, group = "source", requires = "onnx")]
    pub policy: Option<PathBuf>,
    /// Also write the policy as an ONNX model here.
    #[arg(long)]
    pub onnx: Option<PathBuf>,
}

/// Runs `bk-train export`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        checkpoint,
        output,
        policy,
        onnx,
    } = args;
    export_cmd(
        checkpoint.as_deref(),
        output.as_deref(),
        policy.as_deref(),
        onnx.as_deref(),
    )?;
    Ok(())
}

fn export_cmd(
    checkpoint: Option<&std::path::Path>,
    output: Option<&std::path::Path>,
    policy: Option<&std::path::Path>,
    onnx: Option<&std::path::Path>,
) -> Result<()> {
    let bytes = match (checkpoint, policy) {
        (Some(checkpoint), _) => {
            let ppo = bk_trainer::learning::ppo::Ppo::load(checkpoint)?;
            // The task the checkpoint was trained on (contact set, reference
            // feet): its run's settings beside it, else the default, said so.
            let task = match bk_trainer::experiment::prior::task_of_checkpoint(checkpoint)? {
                Some((task, from)) => {
                    println!("task from {}", from.display());
                    task
                }
                None => {
                    eprintln!(
                        "note: no run settings beside {} (NAME-config.json or config.json): \
                         the default task (retargeted feet, legacy contact)",
                        checkpoint.display()
                    );
                    bk_trainer::learning::imitation::default_task()
                }
            };
            let bytes = bk_trainer::experiment::prior::export(&ppo, &task)?;
            let Some(output) = output else {
                anyhow::bail!("--checkpoint needs --output (the policy file to write)");
            };
            std::fs::write(output, &bytes)
                .with_context(|| format!("writing {}", output.display()))?;
            println!(
                "wrote {} ({} bytes): actor {:?}, {} reference frames at 50 Hz, iteration {}",
                output.display(),
                bytes.len(),
                ppo.actor.widths,
                task.window.1 - task.window.0 + 1,
                ppo.iteration
            );
            bytes
        }
        (None, Some(policy)) => {
            std::fs::read(policy).with_context(|| format!("reading {}", policy.display()))?
        }
        (None, None) => anyhow::bail!("give --checkpoint or --policy"),
    };
    if let Some(onnx) = onnx {
        let from = policy
            .or(output)
            .unwrap_or(std::path::Path::new("checkpoint"));
        let model = bk_trainer::export::onnx::policy_to_onnx(&bytes)
            .with_context(|| format!("exporting {} as ONNX", from.display()))?;
        std::fs::write(onnx, &model).with_context(|| format!("writing {}", onnx.display()))?;
        println!(
            "wrote {} ({} bytes): ONNX opset {}, input obs [batch, {}], output action [batch, {}]",
            onnx.display(),
            model.len(),
            bk_trainer::export::onnx::OPSET,
            bk_shared::observation::OBS_DIM,
            bk_shared::action::ACTION_DIM
        );
    }
    Ok(())
}
