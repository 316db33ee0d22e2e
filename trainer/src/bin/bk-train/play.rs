//! `bk-train play`: Roll a frozen policy out on matched contexts (actor mean): summary,

use super::common::*;
use anyhow::{Context, Result};
use bk_trainer::report::plot::Format;
use std::path::PathBuf;

/// The arguments of `bk-train play`.
#[derive(clap::Args)]
pub struct Args {
    /// Policy file.
    #[arg(long)]
    pub policy: PathBuf,
    /// Contexts (ball offsets within ±5 cm).
    #[arg(long, default_value_t = 64)]
    pub contexts: usize,
    /// Seed of the context bank.
    #[arg(long, default_value_t = 2026)]
    pub seed: u64,
    /// Responses CSV to write (the format `bk-train score` reads).
    #[arg(long)]
    pub responses: Option<PathBuf>,
    /// Top view of up to 20 flights (SVG for `.svg`, else PNG).
    #[arg(long = "plot", value_name = "FILE", alias = "png")]
    pub png: Option<PathBuf>,
    /// Where the right-foot kicks met the ball against where it was put:
    /// the contact's sideways offset, the foot's direction and the contact
    /// normal, and the sidespin, each against the ball's sideways offset
    /// (SVG for `.svg`, else PNG).
    #[arg(long, value_name = "FILE")]
    pub strike_map: Option<PathBuf>,
    /// Start each episode at rest in the window's first pose (as on the
    /// robot) instead of with the reference's joint velocities.
    #[arg(long)]
    pub at_rest: bool,
    /// Evaluate on the nominal robot (`off`) or on robots, balls and
    /// sensors drawn as in training (`on`: friction, masses, gains,
    /// 0–20 ms action latency, pushes, noise), seeded by `--seed`.
    /// Or a JSON file of ranges (the `randomisation` object of a run's config.json).
    #[arg(long, default_value = "off", value_parser = parse_randomisation)]
    pub randomisation: RandomisationSource,
    #[command(flatten)]
    pub contact: bk_trainer::ball::calibration::ContactArg,
    #[command(flatten)]
    pub feet: bk_trainer::motion::planting::FeetArg,
    #[command(flatten)]
    pub strike: bk_trainer::sim::StrikeArg,
}

/// Runs `bk-train play`.
pub fn run(args: Args, _fmt: Format) -> Result<()> {
    let Args {
        policy,
        contexts,
        seed,
        responses,
        png,
        strike_map,
        at_rest,
        randomisation: r,
        contact,
        feet,
        strike,
    } = args;
    play_cmd(
        &policy,
        contexts,
        seed,
        responses.as_deref(),
        png.as_deref(),
        strike_map.as_deref(),
        &PlayConditions {
            at_rest,
            randomisation: r.load()?,
            contact: contact.set,
            feet: feet.set,
            strike: strike.set,
        },
    )?;
    Ok(())
}

/// Where `play` kicks: the start, the robots and balls drawn, the contact set.
struct PlayConditions {
    at_rest: bool,
    randomisation: bk_trainer::sim::Randomisation,
    contact: bk_trainer::ball::calibration::ContactPreset,
    feet: bk_trainer::motion::planting::ReferenceFeet,
    strike: bk_trainer::sim::Strike,
}

fn play_cmd(
    policy: &std::path::Path,
    contexts: usize,
    seed: u64,
    responses: Option<&std::path::Path>,
    png: Option<&std::path::Path>,
    strike_map: Option<&std::path::Path>,
    conditions: &PlayConditions,
) -> Result<()> {
    use bk_trainer::experiment::adapt::{responses_csv, scored_response};
    use bk_trainer::rise::Response;
    let PlayConditions {
        at_rest,
        randomisation,
        contact,
        feet,
        strike,
    } = conditions;
    let at_rest = *at_rest;
    let bytes = std::fs::read(policy).with_context(|| format!("reading {}", policy.display()))?;
    let task = bk_trainer::learning::imitation::task_at(*contact, *feet, *strike);
    let bank = bk_trainer::sim::Context::bank(contexts, seed, 0.05);
    let scale = if at_rest { 0.0 } else { 1.0 };
    let episodes = bk_trainer::experiment::prior::evaluate_policy_varied(
        &bytes,
        &task,
        &bank,
        scale,
        randomisation,
        seed,
        0.0,
    )
    .with_context(|| format!("{}", policy.display()))?;
    println!("{}", bk_trainer::experiment::prior::summary(&episodes));
    let r = task.ball.ball.radius;
    let rows: Vec<Response> = episodes.iter().map(|e| scored_response(e, r)).collect();
    println!(
        "strike {strike}: {}",
        bk_trainer::rise::excitation::Starvation::of(
            &rows,
            &bk_trainer::rise::FixedTerms::default(),
            0.02
        )
    );
    if let Some(path) = responses {
        std::fs::write(path, responses_csv(seed, &rows))
            .with_context(|| format!("writing {}", path.display()))?;
        println!("responses: {}", path.display());
    }
    if let Some(path) = png {
        let flights: Vec<Vec<[f64; 4]>> = episodes
            .iter()
            .filter_map(|e| e.flight.as_ref().map(|f| f.samples.clone()))
            .take(20)
            .collect();
        bk_trainer::report::plot::top_view(
            &format!("Ball paths from above: {}", policy.display()),
            &format!(
                "{} of {} kicks, contexts seed {seed}{}, randomisation {}, contact {contact}",
                flights.len(),
                episodes.len(),
                if at_rest { ", from rest" } else { "" },
                randomisation.label()
            ),
            &[("ball path", 0, &flights[..])],
            path,
        )?;
        println!("top view (kick direction +x): {}", path.display());
    }
    if let Some(path) = strike_map {
        use bk_trainer::report::strike::{strike_map, strike_points};
        let points = strike_points(&episodes, &task.kick_direction);
        strike_map(
            &points,
            &format!("Where the kicks meet the ball: {}", policy.display()),
            &format!(
                "{} right-foot kicks of {}, contexts seed {seed} (ball within ±5 cm){}, randomisation {}, contact {contact}",
                points.len(),
                episodes.len(),
                if at_rest { ", from rest" } else { "" },
                randomisation.label()
            ),
            path,
        )?;
        println!("strike map: {}", path.display());
    }
    Ok(())
}
