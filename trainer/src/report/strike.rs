//! Where the kicks meet the ball, against where the ball was put: the figure
//! `bk-train play --strike-map` draws.
//!
//! A straight kick that follows the ball strikes it at its centre wherever it
//! lies; one that swings the same way every time strikes a ball put to its
//! right on the ball's left half and one put to its left on its right half.
//! The paper's start asks for the former over the ±5 cm contexts (a mean
//! |sidespin| under 1 rad/s), so this figure shows which one a prior is.

use super::plot::{Figure, PlotError, Series, Style, write_panels};
use crate::experiment::prior::Episode;
use crate::sim::Strike;
use nalgebra::Vector3;
use std::path::Path;

/// One right-foot kick's place in the figure: the ball's sideways offset from
/// its nominal place, m (along `d × ẑ`, positive to the right of the kick, as
/// [`crate::sim::KickEnv::lateral_offset`]), and what the strike did there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrikePoint {
    /// The ball's sideways offset, m.
    pub ball_side: f64,
    /// The contact's sideways offset from the ball's centre, m.
    pub contact_side: f64,
    /// Where the foot moved and the contact normal pointed, radians from
    /// the kick direction (positive to its left).
    pub moving: f64,
    /// See `moving`.
    pub normal: f64,
    /// |sidespin|, rad/s.
    pub sidespin: f64,
}

/// The right-foot kicks of `episodes` (kick direction `d`, heading frame) as
/// [`StrikePoint`]s; the others are left out.
pub fn strike_points(episodes: &[Episode], d: &Vector3<f64>) -> Vec<StrikePoint> {
    let side = Strike::Paper.point(d);
    episodes
        .iter()
        .filter_map(|e| {
            let r = e.response.as_ref().filter(|r| r.correct_foot)?;
            let (moving, normal, _) = e.strike_angles?;
            let [x, y] = e.context.ball_offset;
            Some(StrikePoint {
                ball_side: x * side.x + y * side.y,
                contact_side: e.lateral_offset?,
                moving,
                normal,
                sidespin: r.spin,
            })
        })
        .collect()
}

/// Draws three panels against the ball's sideways offset (cm): the contact's
/// sideways offset on the ball (cm), the foot's direction and the contact
/// normal (degrees from the kick), and |sidespin| (rad/s).
pub fn strike_map(
    points: &[StrikePoint],
    title: &str,
    caption: &str,
    path: &Path,
) -> Result<(), PlotError> {
    let x = "ball's sideways offset from its nominal place, cm (+ right of the kick)";
    let of = |f: &dyn Fn(&StrikePoint) -> f64| -> Vec<(f64, f64)> {
        points.iter().map(|p| (100.0 * p.ball_side, f(p))).collect()
    };
    let place = Figure::new(
        "Where on the ball: the contact's sideways offset from its centre",
        x,
        "contact offset, cm (+ the ball's right)",
    )
    .with(Series::new(
        "kicks",
        of(&|p| 100.0 * p.contact_side),
        Style::Dots,
        0,
    ))
    .with(Series::new(
        "a swing that ignores the ball (−ball offset)",
        {
            let (lo, hi) = points.iter().fold((0.0f64, 0.0f64), |(lo, hi), p| {
                (lo.min(p.ball_side), hi.max(p.ball_side))
            });
            vec![(100.0 * lo, -100.0 * lo), (100.0 * hi, -100.0 * hi)]
        },
        Style::Line,
        3,
    ))
    .mark(0.0, "centred: the foot follows the ball");
    let angles = Figure::new(
        "Which way: the foot's motion and the contact normal",
        x,
        "degrees from the kick direction (+ left)",
    )
    .with(Series::new(
        "foot moving",
        of(&|p| p.moving.to_degrees()),
        Style::Dots,
        1,
    ))
    .with(Series::new(
        "contact normal",
        of(&|p| p.normal.to_degrees()),
        Style::Dots,
        2,
    ))
    .mark(0.0, "along the kick");
    let spin = Figure::new("What it gives: sidespin", x, "|sidespin|, rad/s")
        .with(Series::new("kicks", of(&|p| p.sidespin), Style::Dots, 0))
        .mark(1.0, "the paper's start: mean under 1 rad/s");
    write_panels(title, caption, &[place, angles, spin], 1000, 380, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rise::Response;
    use crate::sim::{Context, Termination};

    fn episode(offset: [f64; 2], lateral: f64, foot: bool) -> Episode {
        Episode {
            context: Context {
                ball_offset: offset,
            },
            response: Some(Response {
                e_patch: 0.14,
                v_tan: 1.0,
                spin: 2.5,
                spin_total: 3.0,
                v_ball: 7.0,
                alignment: 0.9,
                correct_foot: foot,
            }),
            end: Termination::WindowEnd,
            flight: None,
            steps: 60,
            foot_point: None,
            launch_elevation: None,
            lateral_offset: Some(lateral),
            strike_angles: Some((0.1, 0.2, 0.0)),
        }
    }

    #[test]
    fn the_ball_offset_is_taken_along_the_kicks_right() {
        // Kicked along +x: its right is −y. A ball 3 cm to −y is 3 cm right;
        // one 2 cm ahead is not to the side. Left-foot kicks are left out.
        let eps = [
            episode([0.0, -0.03], 0.01, true),
            episode([0.02, 0.0], -0.01, true),
            episode([0.0, 0.03], 0.0, false),
        ];
        let p = strike_points(&eps, &Vector3::x());
        assert_eq!(p.len(), 2);
        assert!((p[0].ball_side - 0.03).abs() < 1e-12, "{p:?}");
        assert!(p[1].ball_side.abs() < 1e-12);
        assert_eq!(
            (p[0].contact_side, p[0].normal, p[0].sidespin),
            (0.01, 0.2, 2.5)
        );
        let dir = std::env::temp_dir().join(format!("bk-strike-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("map.svg");
        strike_map(&p, "t", "c", &path).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.contains("contact normal") && svg.contains("sidespin"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
