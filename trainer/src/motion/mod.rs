//! Reference motions and what is done to them: the kick references (below),
//! retargeting a human mocap clip to the G1 ([`retarget`]) and planting the
//! reference's feet ([`planting`]).
//!
//! Reference motions: the G1 kick references (`*.robot.csv`: frame, time, pelvis
//! position and quaternion, 23 joint angles at 30 fps), resampled to the policy
//! rate with joint velocities and phase.

pub mod planting;
pub mod retarget;

use crate::files::csv::{self, CsvError};
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// One frame of a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Time from the start, s.
    pub time: f64,
    /// Pelvis position, world, m.
    pub root_pos: Vector3<f64>,
    /// Pelvis orientation, world.
    pub root_rot: UnitQuaternion<f64>,
    /// Joint angles, joint-table order, rad.
    pub q: [f64; NUM_JOINTS],
    /// Joint velocities, rad/s (finite differences after resampling).
    pub dq: [f64; NUM_JOINTS],
}

impl Frame {
    /// The pelvis pose (world) of this frame.
    pub fn root_pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.root_pos), self.root_rot)
    }
}

/// A reference motion at a fixed rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Frames, evenly spaced.
    pub frames: Vec<Frame>,
    /// Frame rate, Hz.
    pub rate_hz: f64,
}

/// The columns of a `*.robot.csv` file.
pub fn robot_csv_columns() -> Vec<&'static str> {
    let mut c = vec![
        "frame", "time_s", "root_x", "root_y", "root_z", "root_qx", "root_qy", "root_qz", "root_qw",
    ];
    c.extend(JOINTS.iter().map(|j| j.name));
    c
}

/// The embedded default reference: ASAP's `kick_level2` right-foot kick
/// retargeted to the G1 (MIT licence, see THIRD_PARTY.md), 101 frames at 30 fps
/// (`data/motions/g1_kick/kick_level2.robot.csv`).
pub const EMBEDDED_KICK_CSV: &str =
    include_str!("../../../data/motions/g1_kick/kick_level2.robot.csv");

impl Motion {
    /// The embedded default kick reference ([`EMBEDDED_KICK_CSV`]).
    pub fn embedded_kick() -> Motion {
        Self::parse_robot_csv(EMBEDDED_KICK_CSV, "embedded kick_level2.robot.csv")
            .expect("the embedded reference parses (tested)")
    }

    /// Reads a `*.robot.csv` reference.
    pub fn read_robot_csv(path: &std::path::Path) -> Result<Motion, CsvError> {
        Self::parse_robot_csv(&csv::read(path)?, &path.display().to_string())
    }

    /// Parses `*.robot.csv` text; the rate comes from the time column.
    pub fn parse_robot_csv(text: &str, path: &str) -> Result<Motion, CsvError> {
        let columns = robot_csv_columns();
        let mut frames = Vec::new();
        for r in csv::records(text, path, &columns)? {
            let n = |i| r.number(i);
            let quat = Quaternion::new(n(8)?, n(5)?, n(6)?, n(7)?);
            if (quat.norm() - 1.0).abs() > 0.05 {
                return Err(r.error(format!("root quaternion norm {:.3} is not 1", quat.norm())));
            }
            let mut q = [0.0; NUM_JOINTS];
            for (k, v) in q.iter_mut().enumerate() {
                *v = n(9 + k)?;
            }
            let time = n(1)?;
            if frames.last().is_some_and(|f: &Frame| time <= f.time) {
                return Err(r.error(format!("time_s = {time} does not increase")));
            }
            frames.push(Frame {
                time,
                root_pos: Vector3::new(n(2)?, n(3)?, n(4)?),
                root_rot: UnitQuaternion::from_quaternion(quat),
                q,
                dq: [0.0; NUM_JOINTS],
            });
        }
        if frames.len() < 2 {
            return Err(CsvError {
                path: path.to_string(),
                line: 2,
                reason: "a motion needs at least two frames".into(),
            });
        }
        let rate_hz = (frames.len() - 1) as f64 / (frames[frames.len() - 1].time - frames[0].time);
        let mut m = Motion { frames, rate_hz };
        m.differentiate();
        Ok(m)
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.frames.last().map_or(0.0, |f| f.time) - self.frames.first().map_or(0.0, |f| f.time)
    }

    /// The frame at time `t` (clamped to the motion), linear in position and
    /// joints, spherical in orientation.
    pub fn sample(&self, t: f64) -> Frame {
        let t0 = self.frames[0].time;
        let u = ((t - t0) * self.rate_hz).clamp(0.0, (self.frames.len() - 1) as f64);
        let i = (u.floor() as usize).min(self.frames.len() - 2);
        let a = &self.frames[i];
        let b = &self.frames[i + 1];
        let s = u - i as f64;
        Frame {
            time: t0 + u / self.rate_hz,
            root_pos: a.root_pos.lerp(&b.root_pos, s),
            root_rot: a.root_rot.slerp(&b.root_rot, s),
            q: std::array::from_fn(|k| a.q[k] + s * (b.q[k] - a.q[k])),
            dq: std::array::from_fn(|k| a.dq[k] + s * (b.dq[k] - a.dq[k])),
        }
    }

    /// The motion resampled at `rate_hz`, velocities recomputed.
    pub fn resampled(&self, rate_hz: f64) -> Motion {
        let n = (self.duration() * rate_hz).floor() as usize + 1;
        let t0 = self.frames[0].time;
        let frames = (0..n)
            .map(|k| self.sample(t0 + k as f64 / rate_hz))
            .collect();
        let mut m = Motion { frames, rate_hz };
        m.differentiate();
        m
    }

    /// Central differences (one-sided at the ends).
    pub fn differentiate(&mut self) {
        let n = self.frames.len();
        let h = 1.0 / self.rate_hz;
        let qs: Vec<[f64; NUM_JOINTS]> = self.frames.iter().map(|f| f.q).collect();
        for (i, f) in self.frames.iter_mut().enumerate() {
            let (a, b, span) = match i {
                0 => (0, 1.min(n - 1), h),
                i if i == n - 1 => (i - 1, i, h),
                i => (i - 1, i + 1, 2.0 * h),
            };
            f.dq = std::array::from_fn(|k| (qs[b][k] - qs[a][k]) / span);
        }
    }

    /// A synthetic 2 s reference at 30 fps: the default pose with the right leg
    /// swinging forward around t = 1 s. For tests and benchmarks that must not
    /// depend on the project data folder.
    pub fn synthetic_swing() -> Motion {
        let mut frames = Vec::new();
        for i in 0..61 {
            let t = i as f64 / 30.0;
            let swing = (-((t - 1.0) / 0.15).powi(2)).exp();
            let mut q = bk_shared::joints::DEFAULT_POSE.map(f64::from);
            q[6] -= 0.9 * swing; // right hip pitch forward
            q[9] += 0.3 * swing; // right knee
            frames.push(Frame {
                time: t,
                root_pos: Vector3::new(0.0, 0.0, 0.78),
                root_rot: UnitQuaternion::identity(),
                q,
                dq: [0.0; NUM_JOINTS],
            });
        }
        let mut m = Motion {
            frames,
            rate_hz: 30.0,
        };
        m.differentiate();
        m
    }

    /// Phase of frame `i`: `i / (F − 1)`.
    pub fn phase(&self, i: usize) -> f64 {
        i as f64 / (self.frames.len() - 1).max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_kick_parses_at_30_fps() {
        let m = Motion::embedded_kick();
        assert_eq!(m.frames.len(), 101);
        assert!((m.rate_hz - 30.0).abs() < 1e-4, "{}", m.rate_hz);
    }

    fn csv_with(rows: &[(f64, f64)]) -> String {
        let mut s = robot_csv_columns().join(",");
        s.push('\n');
        for (i, (t, q0)) in rows.iter().enumerate() {
            s.push_str(&format!("{i},{t},0,0,0.8,0,0,0,1"));
            for k in 0..NUM_JOINTS {
                s.push_str(&format!(",{}", if k == 3 { *q0 } else { 0.0 }));
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn resampling_and_velocities_hand_computed() {
        // Knee from 0 to 0.3 rad linearly over 0.1 s at 30 fps (frames 0, 1/30, 2/30, 3/30).
        let rows: Vec<(f64, f64)> = (0..4).map(|i| (i as f64 / 30.0, 0.1 * i as f64)).collect();
        let m = Motion::parse_robot_csv(&csv_with(&rows), "m.csv").unwrap();
        assert!((m.rate_hz - 30.0).abs() < 1e-9);
        assert!(
            (m.frames[1].dq[3] - 3.0).abs() < 1e-9,
            "0.1 rad per 1/30 s = 3 rad/s"
        );
        let r = m.resampled(50.0);
        assert_eq!(r.frames.len(), 6); // 0.1 s at 50 Hz: 0, 0.02, …, 0.1
        assert!(
            (r.frames[2].q[3] - 0.12).abs() < 1e-9,
            "{}",
            r.frames[2].q[3]
        );
        assert!((r.frames[2].dq[3] - 3.0).abs() < 1e-9);
        assert_eq!(r.phase(5), 1.0);
    }

    #[test]
    fn defects_are_reported_with_the_line() {
        let rows = [(0.0, 0.0), (0.0, 0.1)];
        let e = Motion::parse_robot_csv(&csv_with(&rows), "m.csv").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.reason.contains("does not increase"));
        let e = Motion::parse_robot_csv("frame,time_s\n0,0\n", "m.csv").unwrap_err();
        assert!(e.reason.contains("header must be exactly"));
        let e = Motion::read_robot_csv(std::path::Path::new("/nonexistent/kick.csv")).unwrap_err();
        assert!(e.to_string().contains("cannot read"));
    }
}
