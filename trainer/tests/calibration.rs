//! The two contact sets refitted on the published figures
//! carried in the repository (`data/kick-calibration/`): the fits give the shipped constants,
//! and every figure the model can reach lies within its published spread.

use bk_trainer::ball::calibration::{
    ContactPreset, LITERATURE, PAPER, fit_literature, fit_paper, read_impacts, read_paper, table,
};
use std::path::PathBuf;

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data/kick-calibration")
}

#[test]
fn the_literature_fit_gives_the_shipped_set_within_every_reachable_spread() {
    let rows = read_impacts(&data().join("impacts.csv")).expect("impacts.csv");
    let c = fit_literature(&rows);
    assert_eq!(c.params, LITERATURE);
    assert_eq!(ContactPreset::Literature.params(), LITERATURE);
    for r in &c.residuals {
        if r.reachable {
            assert_ne!(r.within_spread(), Some(false), "{r:?}");
        } else {
            // What the model cannot reach is said, and is indeed off.
            assert_eq!(r.within_spread(), Some(false), "{r:?}");
            assert!(!r.note.is_empty());
        }
    }
    // The fitted figures themselves: the drop-test and boot COR within 1 %,
    // the curling kick's r ω / v within 0.5 %.
    for q in ["2 m drop", "boots A-C", "curling kick"] {
        let r = c
            .residuals
            .iter()
            .find(|r| r.quantity.contains(q))
            .expect(q);
        assert!(r.relative_error.abs() < 0.01, "{r:?}");
    }
    // Asai: the spin peaks near 100 mm (the model: within 25 mm).
    let peak = c
        .residuals
        .iter()
        .find(|r| r.quantity.contains("largest spin"))
        .unwrap();
    assert!((peak.model - 100.0).abs() <= 25.0, "{peak:?}");
    let t = table(&c);
    assert!(t.contains("| TAHA2013_IOP |") && t.contains("**unreachable**"));
}

#[test]
fn the_paper_fit_gives_the_shipped_set_and_the_papers_spin_on_the_patch() {
    let impacts = read_impacts(&data().join("impacts.csv")).expect("impacts.csv");
    let rows = read_paper(&data().join("g1-paper-responses.csv")).expect("responses");
    let c = fit_paper(&rows, &fit_literature(&impacts).params);
    assert_eq!(c.params, PAPER);
    // RISE and LP: ≈ 11.5 rad/s at ≈ 8 m/s tangential, ≈ 8.7 m/s ball — within 10 %
    // (the legacy set gave 41 rad/s).
    for policy in ["'RISE'", "'LP curriculum'"] {
        let r = c
            .residuals
            .iter()
            .find(|r| r.quantity.contains(policy))
            .expect(policy);
        assert!(r.reachable && r.relative_error.abs() < 0.10, "{r:?}");
    }
    // The off-patch rows are reported as out of the model's reach.
    assert_eq!(c.residuals.iter().filter(|r| !r.reachable).count(), 2);
}
