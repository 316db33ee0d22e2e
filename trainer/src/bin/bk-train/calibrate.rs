//! `bk-train calibrate`: Fit the foot-ball contact parameters (restitution, its speed slope, friction,

use anyhow::{Context, Result};
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// `--preset`: the contact sets that are fitted to data.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FitPreset {
    /// Fitted to the published human-kick and ball figures (impacts.csv).
    Literature,
    /// Fitted to the paper's simulated G1 responses, with literature's restitution.
    Paper,
}

impl FitPreset {
    fn name(self) -> &'static str {
        match self {
            FitPreset::Literature => "literature",
            FitPreset::Paper => "paper",
        }
    }
}

/// The arguments of `bk-train calibrate`.
#[derive(clap::Args)]
pub struct Args {
    /// Measurements.
    #[arg(long, required_unless_present = "preset", conflicts_with = "preset")]
    pub data: Option<PathBuf>,
    /// A named contact set to fit: `literature` (impacts.csv) or `paper`
    /// (g1-paper-responses.csv, with literature's restitution).
    #[arg(long, value_enum)]
    pub preset: Option<FitPreset>,
    /// The calibration data folder (impacts.csv, g1-paper-responses.csv);
    /// default: the tables carried in the repository and built into this
    /// binary (data/kick-calibration/).
    #[arg(long, value_name = "DIR", requires = "preset")]
    pub data_dir: Option<PathBuf>,
    /// With --preset: write the residual table (NAME.md) and the fit
    /// (NAME.json) to this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Curvature radius of the foot's striking surface, m.
    #[arg(long, default_value_t = 0.05)]
    pub foot_radius: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `bk-train calibrate`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        data,
        preset,
        data_dir,
        out,
        foot_radius,
        json,
    } = args;
    match (data, preset) {
        (Some(data), _) => calibrate(&data, foot_radius, json)?,
        (None, Some(preset)) => {
            calibrate_preset(preset.name(), data_dir.as_deref(), out.as_deref(), json)?
        }
        (None, None) => anyhow::bail!("calibrate: give --data FILE or --preset NAME"),
    };
    Ok(())
}

fn calibrate_preset(
    preset: &str,
    dir: Option<&std::path::Path>,
    out: Option<&std::path::Path>,
    json: bool,
) -> Result<()> {
    use bk_trainer::ball::calibration::{
        EMBEDDED_IMPACTS_CSV, EMBEDDED_PAPER_CSV, fit_literature, fit_paper, parse_impacts,
        parse_paper, read_impacts, read_paper, table,
    };
    const CARRIED: &str = "data/kick-calibration";
    let impacts = match dir {
        Some(dir) => read_impacts(&dir.join("impacts.csv"))?,
        None => parse_impacts(EMBEDDED_IMPACTS_CSV, &format!("{CARRIED}/impacts.csv"))?,
    };
    let literature = fit_literature(&impacts);
    let c = if preset == "paper" {
        let rows = match dir {
            Some(dir) => read_paper(&dir.join("g1-paper-responses.csv"))?,
            None => parse_paper(
                EMBEDDED_PAPER_CSV,
                &format!("{CARRIED}/g1-paper-responses.csv"),
            )?,
        };
        fit_paper(&rows, &literature.params)
    } else {
        literature
    };
    if let Some(out) = out {
        std::fs::create_dir_all(out).with_context(|| format!("--out {}", out.display()))?;
        let md = out.join(format!("{preset}.md"));
        std::fs::write(&md, table(&c)).with_context(|| format!("{}", md.display()))?;
        let js = out.join(format!("{preset}.json"));
        std::fs::write(&js, serde_json::to_string_pretty(&c)? + "\n")
            .with_context(|| format!("{}", js.display()))?;
        eprintln!("wrote {} and {}", md.display(), js.display());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        print!("{}", table(&c));
    }
    Ok(())
}

fn calibrate(data: &std::path::Path, foot_radius: f64, json: bool) -> Result<()> {
    use bk_trainer::ball::contact::ContactParams;
    use bk_trainer::ball::fit::{Setup, fit, predict, read};
    anyhow::ensure!(
        foot_radius.is_finite() && foot_radius > 0.0 && foot_radius < 1.0,
        "--foot-radius {foot_radius}: allowed 0 < r < 1 m"
    );
    let rows = read(data)?;
    let setup = Setup {
        foot_radius,
        ..Setup::default()
    };
    let report = fit(&rows, &setup, &ContactParams::default());
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let p = &report.params;
    println!(
        "fitted contact parameters on {} kicks ({} evaluations): restitution {:.4} - {:.5}/(m/s), floor {}, friction {:.3}, tangential restitution {:.3}",
        report.n,
        report.evaluations,
        p.restitution,
        p.restitution_slope,
        p.restitution_min,
        p.friction,
        p.tangential_restitution
    );
    println!(
        "rms residuals: ball speed {:.3} m/s, spin {:.3} rad/s",
        report.rms_speed, report.rms_spin
    );
    println!(
        "{:>8} {:>7} {:>7} {:>6} | {:>8} {:>8} | {:>8} {:>8} | source",
        "u m/s", "angle", "offset", "m_f", "v meas", "v model", "w meas", "w model"
    );
    for m in &rows {
        let (v, w) = predict(p, &setup, m);
        println!(
            "{:>8.2} {:>7.1} {:>7.3} {:>6.2} | {:>8.2} {:>8.2} | {:>8.2} {:>8.2} | {}",
            m.impact_speed,
            m.impact_angle_deg,
            m.offset,
            m.foot_mass,
            m.ball_speed,
            v,
            m.ball_spin,
            w,
            m.source
        );
    }
    Ok(())
}
