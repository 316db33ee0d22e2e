//! `bk-train model`: Print the G1 model, the joint table, the observation/action layouts and their hash.

use anyhow::{Context, Result};
use bk_trainer::model::{Model, RobotDescription};
use bk_trainer::report::model;
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train model`.
#[derive(clap::Args)]
pub struct Args {
    /// Load this URDF instead of the built-in model; its joints must match the
    /// joint table exactly, otherwise every difference is listed and the command fails.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Write the URDF's description as Rust source (the built-in data format) to this file.
    #[arg(long, requires = "urdf")]
    pub emit_rust: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `bk-train model`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        urdf,
        emit_rust,
        json,
    } = args;
    {
        let model = match &urdf {
            None => Model::builtin_g1(),
            Some(path) => {
                let desc = RobotDescription::from_urdf_file(path)?;
                if let Some(out) = &emit_rust {
                    std::fs::write(out, desc.to_rust(&path.display().to_string()))
                        .with_context(|| format!("writing {}", out.display()))?;
                    eprintln!("wrote {}", out.display());
                }
                Model::g1_from_description(&desc)?
            }
        };
        if json {
            println!("{:#}", model::model_json(&model));
        } else {
            print!("{}", model::model_report(&model));
        }
    };
    Ok(())
}
