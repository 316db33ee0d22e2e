//! A ball that stays where it is: publishes a fixed [`BallState`] (valid, at
//! rest, in the base frame) at a fixed rate. It stands in for perception on a
//! bench, in hardware-in-the-loop runs and in the bridge's end-to-end tests,
//! where there is no simulator to say where the ball is.

use bk_firmware_config::ServiceNames;
use bk_runtime::clock::monotonic_ns;
use bk_runtime::ipc::{IpcError, create_node, publisher};
use bk_shared::ipc::BallState;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Where the kick expects the ball, in the base frame of the robot standing
/// in its default pose: what the simulated G1's perception reports before a
/// kick (`bk-sim`'s ball, placed where the embedded reference strikes).
pub fn nominal_position() -> [f32; 3] {
    crate::sim::SimG1::new(&crate::sim::SimSetup::default())
        .ball_state(0, 0)
        .position
}

/// The state published: valid, at `position`, not moving.
pub fn state(position: [f32; 3], sequence: u64, now_ns: u64) -> BallState {
    let mut b = BallState::new();
    b.valid = 1;
    b.sequence = sequence;
    b.timestamp_ns = now_ns;
    b.position = position;
    b
}

/// Publishes the ball at `rate_hz` on `services.ball_state` until `stop`;
/// returns how many states were sent.
pub fn run(
    services: &ServiceNames,
    position: [f32; 3],
    rate_hz: f64,
    stop: &AtomicBool,
) -> Result<u64, IpcError> {
    let node = create_node(&format!("bk_ball_{}", std::process::id()))?;
    let ball = publisher::<BallState>(&node, &services.ball_state)?;
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let mut k = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let _ = ball.send_copy(state(position, k, monotonic_ns()));
        k += 1;
        std::thread::sleep(period);
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ball_is_valid_at_rest_in_front_of_the_robot() {
        let p = nominal_position();
        assert!(p[0] > 0.1 && p[0] < 1.0, "in front: {p:?}");
        assert!(p[2] < -0.3, "on the ground below the pelvis: {p:?}");
        let s = state(p, 3, 42);
        assert_eq!((s.valid, s.sequence, s.timestamp_ns), (1, 3, 42));
        assert_eq!(s.velocity, [0.0; 3]);
    }
}
