//! What a kick did, observed tick by tick from the plant's state and the
//! runtime's status: faults, the pelvis, the first contact, the ball's
//! flight, tracking, joint speeds; summed up as a [`Sim2SimReport`].

use super::plant::*;
use bk_shared::ipc::{JointCommand, RuntimeMode};
use bk_shared::joints::NUM_JOINTS;
use bk_trainer::sim::{BallSetup, env::flight_of};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One kick's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sim2SimReport {
    /// The engine.
    pub engine: String,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks in `Running` (the policy).
    pub running_ticks: u64,
    /// Whether the runtime faulted (entered `Damping`), and its fault flags.
    pub faults: u32,
    /// Seconds after release of the first fault, if any.
    pub fault_after_s: Option<f64>,
    /// What damped the runtime, in words (`bk_shared::ipc::fault::Trip`):
    /// the fault, the joint or sensor, the value and the limit.
    pub damped_by: Option<String>,
    /// Lowest pelvis height after release, m.
    pub min_pelvis_height: f64,
    /// Pelvis height and tilt (rad) at the end.
    pub final_pelvis: (f64, f64),
    /// Standing at the end (pelvis above 0.6 m, tilt under 0.5 rad).
    pub standing: bool,
    /// The first foot on the ball (`right`, `left`, `none`).
    pub first_foot: String,
    /// The kicking foot's speed at the first contact, m/s.
    pub foot_speed: f64,
    /// The ball's velocity after the contact (world), m/s.
    pub ball_velocity: [f64; 3],
    /// Its spin then (world), rad/s.
    pub ball_spin: [f64; 3],
    /// Bow and heading change of its flight (our flight model), m and degrees.
    pub bow_m: f64,
    /// Heading change, degrees.
    pub heading_change_deg: f64,
    /// The flight before the first landing alone (our flight model; `None`:
    /// launched along the ground, or no kick).
    #[serde(default)]
    pub carry: Option<bk_trainer::ball::flight::Carry>,
    /// Per joint (joint-table order): peak |q̇| after release, rad/s.
    pub peak_joint_speed: Vec<f64>,
    /// RMS of command − measured angle while running, rad.
    pub tracking_rms: f64,
    /// The largest |command − measured| while running, rad.
    pub tracking_max: f64,
    /// The largest |command − measured| on the last tick of the soft start or
    /// hold, rad: how
    /// far the pose handed to the policy at the release is from the reference
    /// pose it was trained to start from.
    pub hold_gap: f64,
    /// Per tick after the release: seconds since the release, pelvis height
    /// (m) and tilt (rad), for [`plot_pelvis`] (not in the JSON).
    #[serde(skip)]
    pub pelvis: Vec<[f64; 3]>,
    /// Per tick after the release: seconds since the release, the support
    /// (left) ankle's pitch torque (N·m) and how far the pelvis is ahead of
    /// that foot (m, world x): what holds the robot up on one leg, for
    /// [`plot_pelvis`] (not in the JSON).
    #[serde(skip)]
    pub support: Vec<[f64; 3]>,
}

/// A kick's figures, accumulated tick by tick from the runtime's mode, its
/// command and the plant's state: one way for the in-process run ([`run`])
/// and for a plant behind the robot's DDS interface ([`crate::dds_g1`]).
pub struct KickObserver {
    report: Sim2SimReport,
    released: Option<u64>,
    sq: f64,
    n: u64,
    contact_tick: Option<u64>,
    task: std::sync::Arc<bk_trainer::sim::KickTask>,
}

impl KickObserver {
    /// Nothing observed yet, for a run of `ticks` ticks on `engine` of a
    /// policy trained on `task` (where the ball goes, which way the kick aims:
    /// [`bk_trainer::learning::imitation::task_for_policy`]).
    pub fn new(
        engine: String,
        ticks: u64,
        task: std::sync::Arc<bk_trainer::sim::KickTask>,
    ) -> KickObserver {
        KickObserver {
            report: Sim2SimReport {
                engine,
                ticks,
                running_ticks: 0,
                faults: 0,
                fault_after_s: None,
                damped_by: None,
                min_pelvis_height: f64::INFINITY,
                final_pelvis: (0.0, 0.0),
                standing: false,
                first_foot: "none".into(),
                foot_speed: 0.0,
                ball_velocity: [0.0; 3],
                ball_spin: [0.0; 3],
                bow_m: 0.0,
                heading_change_deg: 0.0,
                carry: None,
                peak_joint_speed: vec![0.0; NUM_JOINTS],
                tracking_rms: 0.0,
                tracking_max: 0.0,
                hold_gap: 0.0,
                pelvis: Vec::new(),
                support: Vec::new(),
            },
            released: None,
            sq: 0.0,
            n: 0,
            contact_tick: None,
            task,
        }
    }

    /// Where training puts the ball relative to the pelvis (x, y), m.
    pub fn ball_from_pelvis(&self) -> [f64; 2] {
        [self.task.ball_nominal.x, self.task.ball_nominal.y]
    }

    /// The gantry let go at `tick`.
    pub fn release(&mut self, tick: u64) {
        self.released = Some(tick);
    }

    /// Whether the gantry has let go.
    pub fn released(&self) -> bool {
        self.released.is_some()
    }

    /// The tick at which the gantry let go, once it has.
    pub fn released_at(&self) -> Option<u64> {
        self.released
    }

    /// The runtime's mode and faults and the command it sent at `tick`, with
    /// the plant's state before the step.
    pub fn command(
        &mut self,
        tick: u64,
        mode: u32,
        flags: u32,
        cmd: &JointCommand,
        s: &PlantState,
    ) {
        let r = &mut self.report;
        if mode == RuntimeMode::Hold as u32 || mode == RuntimeMode::SoftStart as u32 {
            r.hold_gap = (0..NUM_JOINTS)
                .map(|t| (cmd.q[t] as f64 - s.q[t]).abs())
                .fold(0.0, f64::max);
        }
        if mode == RuntimeMode::Running as u32 {
            r.running_ticks += 1;
            for t in 0..NUM_JOINTS {
                let e = (cmd.q[t] as f64 - s.q[t]).abs();
                self.sq += e * e;
                self.n += 1;
                r.tracking_max = r.tracking_max.max(e);
            }
        }
        if let Some(rel) = self.released {
            if flags != 0 && r.faults == 0 {
                r.fault_after_s = Some(tick.saturating_sub(rel) as f64 * 0.005);
            }
            r.faults |= flags;
        }
    }

    /// The plant's state after the step of `tick`.
    pub fn stepped(&mut self, tick: u64, s: &PlantState) {
        let r = &mut self.report;
        if let Some(at) = self.released {
            r.pelvis.push([
                (tick - at) as f64 * crate::sim::DT,
                s.base_position[2],
                bk_trainer::sim::mujoco::tilt(&s.base_quat),
            ]);
            r.min_pelvis_height = r.min_pelvis_height.min(s.base_position[2]);
            for t in 0..NUM_JOINTS {
                r.peak_joint_speed[t] = r.peak_joint_speed[t].max(s.dq[t].abs());
            }
        }
        if let Some(fc) = &s.first_contact
            && self.contact_tick.is_none()
        {
            self.contact_tick = Some(tick);
            r.first_foot = fc.foot.clone();
            r.foot_speed = Vector3::from(fc.foot_velocity).norm();
        }
        // The ball's launch: 20 ms after the first contact (past MuJoCo's
        // soft contact; our impact model resolves in one step).
        if self.contact_tick.is_some_and(|k| tick == k + 4) {
            r.ball_velocity = s.ball_velocity;
            r.ball_spin = s.ball_spin;
            let f = flight_of(
                &BallSetup::default(),
                &self.task.kick_direction,
                s.ball_position[2],
                &Vector3::from(s.ball_velocity),
                &Vector3::from(s.ball_spin),
                20.0,
            );
            r.bow_m = f.bow_m;
            r.heading_change_deg = f.heading_change_deg;
            r.carry = f.carry;
        }
    }

    /// The figures, with the plant's last state.
    pub fn finish(mut self, s: &PlantState, ticks: u64) -> Sim2SimReport {
        let tilt = bk_trainer::sim::mujoco::tilt(&s.base_quat);
        self.report.ticks = ticks;
        self.report.final_pelvis = (s.base_position[2], tilt);
        self.report.standing = s.base_position[2] > 0.6 && tilt < 0.5;
        if self.n > 0 {
            self.report.tracking_rms = (self.sq / self.n as f64).sqrt();
        }
        self.report
    }
}
