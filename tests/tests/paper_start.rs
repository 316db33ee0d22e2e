//! The paper's starting point (issue 41): the strike point a quarter turn
//! round the ball from a straight kick's contact, and the starvation
//! diagnostics of a start computed on a bank (`fig:starvation`).

use bk_trainer::ball::calibration::ContactPreset;
use bk_trainer::motion::planting::ReferenceFeet;
use bk_trainer::rise::FixedTerms;
use bk_trainer::rise::excitation::Starvation;
use bk_trainer::sim::{Context, Strike};

/// The shipped prior, measured against the paper's strike point on 16
/// contexts: the patch channel is starved (raw excitation at σ_patch 0.02 far
/// below 1e-10), the patch error is about √2·r = 15.6 cm (a straight kick's
/// contact a quarter turn from the point), and the right foot kicks. On the
/// 4,096 evaluation contexts it measures 13.83 cm and 3.82 rad/s of sidespin:
/// near the paper's 15.78 cm but not spin-free, which is why the paper's
/// start needs a straight prior retrained (issue 41; not yet shipped).
#[test]
fn the_shipped_prior_is_starved_at_the_paper_strike_point() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bytes = std::fs::read(root.join("policies/prior.bkp")).unwrap();
    let task = bk_trainer::learning::imitation::task_at(
        ContactPreset::Legacy,
        ReferenceFeet::Planted,
        Strike::Paper,
    );
    let ours = bk_trainer::learning::imitation::task(ContactPreset::Legacy, ReferenceFeet::Planted);
    let contexts = Context::bank(16, 2026, 0.05);
    let diagnostics = |task| {
        let episodes =
            bk_trainer::experiment::prior::first_impacts(&bytes, task, &contexts).unwrap();
        let r = 0.11;
        let rows: Vec<_> = episodes
            .iter()
            .map(|e| bk_trainer::experiment::adapt::scored_response(e, r))
            .collect();
        Starvation::of(&rows, &FixedTerms::default(), 0.02)
    };
    let (paper, ours) = (diagnostics(&task), diagnostics(&ours));
    eprintln!("{paper}\n{ours}");
    let [_, _, starved, right_foot] = paper.paper_start();
    assert!(starved && right_foot, "{paper}");
    assert!((0.12..0.18).contains(&paper.mean_patch_m), "{paper}");
    // against our point the same kicks are within reach of the kernel
    assert!(ours.mean_patch_m < 0.09, "{ours}");
    assert!(
        ours.raw_patch_excitation > 1e3 * paper.raw_patch_excitation,
        "{ours}"
    );
}
