//! Bench: the evaluation protocol and the RISE proposal at the paper's sizes.
//!
//! `cargo bench -p bk-trainer --bench rise_eval` prints the median wall time of
//! - scoring 5 seeds × 4,096 contexts with 10,000 bootstrap resamples (one core),
//! - ranking the whole Table I candidate grid on a 4,096-response bank,
//! - the shipped prior on a 512-context bank, episodes run to their end against
//!   episodes stopped at the first impact (what the bank and the terminal
//!   evaluation now do; same responses): all cores.

use bk_trainer::evaluation::bootstrap::BootstrapConfig;
use bk_trainer::evaluation::{EvalConstants, Thresholds, summarize};
use bk_trainer::rise::excitation::{DEFAULT_DISTANCE_FLOORS, Normalizers};
use bk_trainer::rise::proposal::{Admissible, CandidateGrid, RankInputs, rank};
use bk_trainer::rise::{Eta, FixedTerms, Response};
use bk_trainer::rng::SplitMix64;
use std::time::{Duration, Instant};

fn responses(n: usize, seed: u64) -> Vec<Response> {
    let mut rng = SplitMix64::new(seed);
    let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    (0..n)
        .map(|_| {
            let (e, t, w, v, a) = (u(), u(), u(), u(), u());
            Response::new(
                0.01 + 0.08 * e,
                5.0 + 5.0 * t,
                15.0 * w,
                7.0 + 3.0 * v,
                0.8 + 0.2 * a,
                u() < 0.9,
            )
        })
        .collect()
}

fn median(mut t: Vec<Duration>) -> Duration {
    t.sort();
    t[t.len() / 2]
}

fn main() {
    // Scoring: 5 seeds × 4,096 matched contexts, 10,000 resamples.
    let rows = responses(5 * 4096, 1);
    let other = responses(5 * 4096, 2);
    let (c, th, b) = (
        EvalConstants::default(),
        Thresholds::default(),
        BootstrapConfig::default(),
    );
    let mut times = Vec::new();
    let mut sink = 0.0;
    for _ in 0..5 {
        let t = Instant::now();
        let s = summarize(&rows, Some(&other), &c, &th, &b);
        times.push(t.elapsed());
        sink += s.score_ci_low;
    }
    println!(
        "score 5 x 4096 rows, 10000 bootstrap resamples: median {:.1} ms (5 runs)",
        median(times).as_secs_f64() * 1e3
    );

    // Ranking: the whole grid (3 x 4 x 5 x 4^3 = 3840 candidates) on 4,096 responses.
    let bank = responses(4096, 3);
    let fixed = FixedTerms::default();
    let z = Normalizers::from_bank(&bank, &fixed, DEFAULT_DISTANCE_FLOORS);
    let (grid, adm, cur) = (
        CandidateGrid::default(),
        Admissible::default(),
        Eta::initial(),
    );
    let inputs = RankInputs {
        current: &cur,
        delta: f64::INFINITY,
        beta: 1.0,
        fixed: &fixed,
        normalizers: &z,
        grid: &grid,
        admissible: &adm,
        exclude: &[],
    };
    let mut times = Vec::new();
    let mut n = 0;
    for _ in 0..50 {
        let t = Instant::now();
        let ranked = rank(&bank, &inputs);
        times.push(t.elapsed());
        n = ranked.len();
        sink += ranked[0].score;
    }
    println!(
        "rank {n} admissible candidates on a 4096-response bank: median {:.3} ms (50 runs)",
        median(times).as_secs_f64() * 1e3
    );

    // The bank: the shipped prior on 512 matched contexts, both horizons.
    use bk_trainer::ball::calibration::ContactPreset;
    use bk_trainer::experiment::prior::{evaluate_policy, first_impacts};
    use bk_trainer::motion::planting::ReferenceFeet;
    let policy = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../policies/prior.bkp");
    let bytes = std::fs::read(&policy).expect("the shipped prior");
    let task = bk_trainer::learning::imitation::task(ContactPreset::Paper, ReferenceFeet::Planted);
    let contexts = bk_trainer::sim::Context::bank(512, 7, 0.05);
    let (mut full, mut short) = (Vec::new(), Vec::new());
    let (mut steps_full, mut steps_short) = (0, 0);
    for _ in 0..3 {
        let t = Instant::now();
        let e = evaluate_policy(&bytes, &task, &contexts, 1.0).expect("evaluates");
        full.push(t.elapsed());
        steps_full = e.iter().map(|e| e.steps).sum::<usize>();
        let t = Instant::now();
        let e = first_impacts(&bytes, &task, &contexts).expect("evaluates");
        short.push(t.elapsed());
        steps_short = e.iter().map(|e| e.steps).sum::<usize>();
    }
    println!(
        "prior on 512 contexts: whole episodes median {:.2} s ({:.1} policy steps each), to the first impact {:.2} s ({:.1} steps each) (3 runs)",
        median(full).as_secs_f64(),
        steps_full as f64 / 512.0,
        median(short).as_secs_f64(),
        steps_short as f64 / 512.0
    );
    std::hint::black_box(sink);
}
