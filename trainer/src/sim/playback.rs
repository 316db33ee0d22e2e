//! A kick reference played through PD alone, the pelvis pinned (no policy
//! balances the robot): what the reference's own strike does to the ball
//! (`bk-train kick`).

use super::{Context, G1World, KickEnv, KickTask, WorldConfig};
use crate::ball::calibration::ContactPreset;
use crate::ball::flight::Flight;
use crate::model::Model;
use crate::motion::Motion;
use crate::rise::Response;
use std::sync::Arc;

/// Seconds of the reference played before its strike frame.
pub const BEFORE_STRIKE_S: f64 = 0.5;
/// Seconds played after it (the ball has left the foot by then).
pub const AFTER_STRIKE_S: f64 = 0.3;

/// What a played reference did.
#[derive(Clone, Debug)]
pub struct Playback {
    /// The task it was played as (its strike frame and window).
    pub task: Arc<KickTask>,
    /// The kick's response (`None`: no foot touched the ball).
    pub response: Option<Response>,
    /// The ball's flight to the plane `distance` m ahead.
    pub flight: Option<Flight>,
}

/// Plays `reference` on the G1 with the standing gains, the pelvis pinned and
/// the ball `offset` (x, y, m) from its nominal spot, under the contact set
/// `contact`, from [`BEFORE_STRIKE_S`] before the strike to
/// [`AFTER_STRIKE_S`] after; the ball is followed to `distance` m.
pub fn play_reference(
    reference: &Motion,
    contact: ContactPreset,
    offset: [f64; 2],
    distance: f64,
) -> Playback {
    let world = WorldConfig {
        gains: G1World::standing_gains(),
        ..WorldConfig::default()
    };
    let task = Arc::new(KickTask::new(
        Model::builtin_g1(),
        world,
        contact.ball_setup(),
        reference,
        BEFORE_STRIKE_S,
        AFTER_STRIKE_S,
    ));
    let mut env = KickEnv::reset(
        task.clone(),
        Context {
            ball_offset: offset,
        },
    );
    env.world.set_root_pinned(true);
    while env.step(&[0.0; bk_shared::joints::NUM_JOINTS]).is_none() {}
    Playback {
        response: env.response(),
        flight: env.flight(distance),
        task,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_reference_strikes_the_ball_with_its_right_foot() {
        let p = play_reference(
            &Motion::embedded_kick(),
            ContactPreset::Legacy,
            [0.0, 0.0],
            5.0,
        );
        let r = p.response.expect("the reference touches the ball");
        assert!(r.correct_foot, "{r:?}");
        assert!(r.v_ball > 1.0, "{r:?}");
        assert!(p.task.window.0 < p.task.strike_frame && p.task.strike_frame < p.task.window.1);
    }
}
