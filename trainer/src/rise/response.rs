//! The measurable physical response of one kick (`eq:task-param`):
//! `y = (e_patch, v_tan, ω, v_ball)`, plus the contact alignment α and whether
//! the correct foot struck the ball first.

use serde::{Deserialize, Serialize};

/// One response channel of `y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Channel {
    /// Contact-patch error `e_patch`, m.
    Patch,
    /// Tangential foot speed at impact `v_tan`, m/s.
    Tan,
    /// Ball sidespin after contact `ω` (about the vertical), rad/s.
    Spin,
    /// Ball speed after contact `v_ball`, m/s.
    Speed,
}

/// The channels in the order of `y`.
pub const CHANNELS: [Channel; 4] = [Channel::Patch, Channel::Tan, Channel::Spin, Channel::Speed];

impl Channel {
    /// Index in `y`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Short name (`patch`, `tan`, `spin`, `speed`).
    pub fn name(self) -> &'static str {
        match self {
            Channel::Patch => "patch",
            Channel::Tan => "tan",
            Channel::Spin => "spin",
            Channel::Speed => "speed",
        }
    }
}

/// The response of one kick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// Distance from the contact point on the ball to the desired strike point, m.
    pub e_patch: f64,
    /// Tangential foot speed at impact, m/s.
    pub v_tan: f64,
    /// Ball sidespin after contact, rad/s: the spin's component about the
    /// world vertical, |ω·ẑ|, the part whose Magnus force (∝ ω × v) bends a
    /// ball kicked along the ground sideways. Topspin and backspin (about
    /// horizontal axes) only lift or dip it. This is the paper's spin channel
    /// `ω` for a curved kick (`eq:task-param`); [`Response::spin_total`] is
    /// |ω|.
    pub spin: f64,
    /// Ball spin rate after contact |ω|, rad/s, about any axis (what the
    /// straight prior is penalised for; reported beside the sidespin).
    #[serde(default)]
    pub spin_total: f64,
    /// Ball speed after contact, m/s.
    pub v_ball: f64,
    /// Normalised contact alignment α (1 = foot velocity along the intended direction).
    pub alignment: f64,
    /// The correct (right) foot touched the ball first.
    pub correct_foot: bool,
}

impl Response {
    /// A response from its values, all of its spin about the vertical
    /// (`spin_total == spin`).
    pub const fn new(
        e_patch: f64,
        v_tan: f64,
        spin: f64,
        v_ball: f64,
        alignment: f64,
        correct_foot: bool,
    ) -> Response {
        Response {
            e_patch,
            v_tan,
            spin,
            spin_total: spin,
            v_ball,
            alignment,
            correct_foot,
        }
    }

    /// `y` as an array in [`CHANNELS`] order.
    pub fn y(&self) -> [f64; 4] {
        [self.e_patch, self.v_tan, self.spin, self.v_ball]
    }

    /// One channel of `y`.
    pub fn channel(&self, k: Channel) -> f64 {
        self.y()[k.index()]
    }

    /// True if every value is finite.
    pub fn is_finite(&self) -> bool {
        self.y().iter().all(|v| v.is_finite()) && self.alignment.is_finite()
    }
}

/// `μ(θ) = E[y]`: the mean of each channel over responses, with the correct-foot
/// rate `q(θ)` and the mean alignment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanResponse {
    /// Mean `y`, [`CHANNELS`] order.
    pub y: [f64; 4],
    /// Mean alignment.
    pub alignment: f64,
    /// Correct-foot rate `q`.
    pub correct_foot_rate: f64,
    /// Number of responses.
    pub n: usize,
    /// Mean |ω| (spin about any axis) beside the sidespin channel `y[2]`,
    /// rad/s; `None` in results written before it was kept.
    #[serde(default)]
    pub spin_total: Option<f64>,
}

impl MeanResponse {
    /// Means over `responses` (all zero for none).
    pub fn of(responses: &[Response]) -> MeanResponse {
        let n = responses.len();
        let mut y = [0.0; 4];
        let mut alignment = 0.0;
        let mut correct = 0usize;
        let mut spin_total = 0.0;
        for r in responses {
            spin_total += r.spin_total;
            for (acc, v) in y.iter_mut().zip(r.y()) {
                *acc += v;
            }
            alignment += r.alignment;
            correct += r.correct_foot as usize;
        }
        let d = n.max(1) as f64;
        MeanResponse {
            y: y.map(|v| v / d),
            alignment: alignment / d,
            correct_foot_rate: correct as f64 / d,
            n,
            spin_total: Some(spin_total / d),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(e: f64, t: f64, w: f64, v: f64, ok: bool) -> Response {
        Response::new(e, t, w, v, 0.9, ok)
    }

    #[test]
    fn mean_hand_computed() {
        let m = MeanResponse::of(&[r(0.1, 4.0, 0.0, 8.0, true), r(0.2, 6.0, 10.0, 9.0, false)]);
        assert!((m.y[0] - 0.15).abs() < 1e-15);
        assert_eq!(m.y[1..], [5.0, 5.0, 8.5]);
        assert_eq!(m.correct_foot_rate, 0.5);
        assert_eq!(m.n, 2);
        assert_eq!(m.spin_total, Some(5.0));
        assert_eq!(MeanResponse::of(&[]).n, 0);
    }

    #[test]
    fn channel_order() {
        let x = r(0.1, 4.0, 3.0, 8.0, true);
        for k in CHANNELS {
            assert_eq!(x.channel(k), x.y()[k.index()]);
        }
        assert_eq!(x.channel(Channel::Spin), 3.0);
    }
}
