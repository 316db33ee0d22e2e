//! Kick environments: a G1 world reset at a reference time with the ball at a
//! matched-context offset, stepped one policy step (4 physics steps) at a time,
//! cut to the kick window, and measured as the response RISE scores.
//! [`step_all`] steps a batch in parallel with rayon; every environment is
//! independent and deterministic, so results do not depend on the thread count.

use super::DECIMATION;
use super::kick::{BallSetup, Foot, Impact};
use super::randomisation::Variation;
use super::world::{G1World, WorldConfig, base_height_and_tilt};
use crate::model::Model;
use crate::model::reach::{horizontal_envelope, max_speed_along, point_jacobian, velocity_limits};
use crate::motion::Motion;
use crate::rise::Response;
use crate::rng::SplitMix64;
use bk_shared::action::{ACTION_DIM, DEFAULT_ACTION_SCALE, joint_targets};
use bk_shared::joints::NUM_JOINTS;
use bk_shared::observation::{OBS_DIM, ObservationInput, assemble};
use bk_shared::rotation::{Quat, point_in_base, velocity_in_base};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use std::sync::Arc;

/// Where on the ball a kick is asked to strike ([`KickTask::desired_strike`]),
/// against which the patch error `e_patch` is measured.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Strike {
    /// Ours, what the shipped policies were trained on: the ball's back-right
    /// side seen along the kick, `(−0.9, −0.42, −0.1)/|·|` in the heading
    /// frame, 26° round from its back: an inside curl with the right foot.
    #[default]
    Ours,
    /// The paper's start (`sec:mechanism`): the ball's right side at its
    /// equator, a quarter turn round from the back along the kick direction
    /// `d` (`d × ẑ`). A centred straight kick (struck at `−r·d`) misses it by
    /// `√2·r`, 15.6 cm at r = 0.11 m: the paper's 15.78 cm at initialization.
    Paper,
}

impl Strike {
    /// The desired strike point, a unit direction from the ball's centre, for
    /// a kick along `kick_direction` (heading frame).
    pub fn point(self, kick_direction: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Strike::Ours => Vector3::new(-0.9, -0.42, -0.1).normalize(),
            Strike::Paper => {
                let d = Vector3::new(kick_direction.x, kick_direction.y, 0.0)
                    .try_normalize(1e-9)
                    .unwrap_or(Vector3::x());
                d.cross(&Vector3::z())
            }
        }
    }

    /// Whether this is [`Strike::Ours`] (a config leaves the default unwritten).
    pub fn is_ours(&self) -> bool {
        *self == Strike::Ours
    }
}

impl std::fmt::Display for Strike {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Strike::Ours => "ours",
            Strike::Paper => "paper",
        })
    }
}

/// `--strike ours|paper`, for a command's arguments (`#[command(flatten)]`).
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct StrikeArg {
    /// Where on the ball the kick is asked to strike: `ours` (the ball's
    /// back-right side, what the shipped policies were trained on) or `paper`
    /// (its right side, a quarter turn from a straight kick's contact: the
    /// paper's starting point, 15.8 cm of patch error for a centred kick).
    #[arg(id = "strike", long = "strike", value_name = "STRIKE", value_enum, default_value_t = Strike::Ours)]
    pub set: Strike,
}

/// Everything shared by the environments of one task.
#[derive(Clone, Debug)]
pub struct KickTask {
    /// The robot.
    pub model: Model,
    /// World settings (PD gains included).
    pub world: WorldConfig,
    /// Ball and contact.
    pub ball: BallSetup,
    /// The reference at the policy rate (50 Hz).
    pub motion: Motion,
    /// Reference frame of the strike (fastest low instep).
    pub strike_frame: usize,
    /// First and last policy step of an episode (reference frames).
    pub window: (usize, usize),
    /// Nominal ball centre relative to the pelvis at the window start (heading frame), m.
    pub ball_nominal: Vector3<f64>,
    /// Desired strike point on the ball, a unit direction from its centre (heading frame).
    pub desired_strike: Vector3<f64>,
    /// Intended kick direction (heading frame).
    pub kick_direction: Vector3<f64>,
    /// Pelvis height below which the robot has fallen, m.
    pub fall_height: f32,
    /// Tilt beyond which the robot has fallen, rad.
    pub fall_tilt: f32,
    /// Policy steps after the window's last frame during which the reference
    /// holds that frame (phase 1): the robot stands after the follow-through,
    /// as the runtime keeps the policy running once the reference is over.
    pub stand_steps: usize,
    /// What [`KickTask::plant_feet`] did, if the reference's feet are planted.
    pub planting: Option<crate::motion::planting::PlantReport>,
}

/// The instep point on the right foot, in the ankle-roll frame: where a
/// straight kick strikes.
pub const INSTEP: [f64; 3] = [0.1, 0.0, -0.02];

/// The medial forefoot on the right sole box, in the ankle-roll frame: its
/// inner (+y) face, 8 cm ahead of the ankle, mid-height: where an inside curl
/// strikes.
pub const MEDIAL_FOREFOOT: [f64; 3] = [0.08, 0.035, -0.015];

/// The reference frame where the right instep moves fastest forward while
/// below the ball's centre height, and the instep positions (pelvis as in the
/// reference).
pub fn reference_strike(
    model: &Model,
    motion: &Motion,
    ball_radius: f64,
) -> (usize, Vec<Point3<f64>>) {
    strike_with_base(model, motion, ball_radius, |f| f.root_pose())
}

/// As [`reference_strike`] with the pelvis held at `base` throughout (the
/// reference's joints played with a pinned pelvis), and where to put the ball
/// for that strike: one radius ahead of the instep along its motion, on the ground.
pub fn pinned_strike(
    model: &Model,
    motion: &Motion,
    ball_radius: f64,
    base: &Isometry3<f64>,
) -> (usize, Point3<f64>) {
    let (strike, instep) = strike_with_base(model, motion, ball_radius, |_| *base);
    let d = instep[strike] - instep[strike.saturating_sub(1)];
    let dir = Vector3::new(d.x, d.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let mut p = instep[strike] + dir * ball_radius;
    p.z = ball_radius;
    (strike, p)
}

fn strike_with_base(
    model: &Model,
    motion: &Motion,
    ball_radius: f64,
    base_of: impl Fn(&crate::motion::Frame) -> Isometry3<f64>,
) -> (usize, Vec<Point3<f64>>) {
    let right = model
        .frame("right_ankle_roll_link")
        .expect("the G1 has a right foot");
    let instep: Vec<Point3<f64>> = motion
        .frames
        .iter()
        .map(|f| {
            let poses = model.body_poses(&base_of(f), &model.q_from_table(&f.q).expect("G1 model"));
            model.frame_pose(&poses, right) * Point3::from(INSTEP)
        })
        .collect();
    let ground = instep.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    // Moving forward (along the pelvis heading): the reference kicks lift the
    // foot forward and bring it back down; the way back is fast and low too,
    // but it would strike the ball backwards.
    let forward = |i: usize| {
        let x = base_of(&motion.frames[i]).rotation * Vector3::x();
        let d = instep[i] - instep[i - 1];
        d.x * x.x + d.y * x.y > 0.0
    };
    let strike = (1..instep.len())
        .filter(|&i| instep[i].z - ground < ball_radius && forward(i))
        .max_by(|&i, &j| {
            let vi = (instep[i] - instep[i - 1]).norm();
            let vj = (instep[j] - instep[j - 1]).norm();
            vi.total_cmp(&vj)
        })
        .unwrap_or(instep.len() / 2);
    (strike, instep)
}

/// Where the ball goes for the strike at frame `strike` of `motion` (instep
/// positions `instep`): one radius `r` ahead of the instep along its motion,
/// on the ground, relative to the pelvis at frame `start` in its heading
/// frame; and that direction of motion in the same frame (the kick direction).
fn ball_placement(
    motion: &Motion,
    instep: &[Point3<f64>],
    strike: usize,
    start: usize,
    r: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let f0 = &motion.frames[start];
    let heading = heading_of(&f0.root_rot);
    let d = instep[strike] - instep[strike.saturating_sub(1)];
    let dir = Vector3::new(d.x, d.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let ball_world = instep[strike] + dir * r;
    let mut nominal = heading.inverse() * (ball_world.coords - f0.root_pos);
    nominal.z = 0.0; // relative to the ground below the pelvis; the centre is set at r
    (nominal, heading.inverse() * dir)
}

pub(crate) fn heading_of(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let (_, _, yaw) = q.euler_angles();
    UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
}

impl KickTask {
    /// A task on `motion` (any rate; resampled to 50 Hz), with the kick window
    /// from `before_s` before to `after_s` after the reference strike.
    pub fn new(
        model: Model,
        world: WorldConfig,
        ball: BallSetup,
        motion: &Motion,
        before_s: f64,
        after_s: f64,
    ) -> KickTask {
        let motion = motion.resampled(50.0);
        let r = ball.ball.radius;
        let (strike, instep) = reference_strike(&model, &motion, r);
        let start = strike.saturating_sub((before_s * 50.0).round() as usize);
        let end = (strike + (after_s * 50.0).round() as usize).min(motion.frames.len() - 1);
        let (nominal, kick_direction) = ball_placement(&motion, &instep, strike, start, r);
        KickTask {
            model,
            world,
            ball,
            strike_frame: strike,
            window: (start, end),
            ball_nominal: nominal,
            // Strike the ball's back-right side (seen along the kick): an inside
            // curl with the right foot.
            desired_strike: Strike::Ours.point(&kick_direction),
            kick_direction,
            fall_height: 0.45,
            fall_tilt: 1.0,
            stand_steps: 0,
            planting: None,
            motion,
        }
    }
}

/// One reference frame of [`KickTask::strike_reach`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachFrame {
    /// The frame.
    pub frame: usize,
    /// The reference instep's speed there (backward difference), m/s.
    pub reference_speed: f64,
    /// Where the reference instep is from the ball's nominal centre, m: along
    /// the kick direction `d`, and to the side along `d × ẑ` (positive towards
    /// the ball's right side seen along the kick, as
    /// [`KickEnv::lateral_offset`]).
    pub reference_offset: (f64, f64),
    /// The largest instep speed along the kick direction with every joint at
    /// its velocity limit, the pelvis still ([`max_speed_along`]), m/s.
    pub max_speed: f64,
    /// Where the right foot points: the angle from the kick direction `d` to
    /// its sole's forward axis, flattened, counter-clockwise seen from above
    /// (positive: the toes turned to the left of the kick), radians. A foot
    /// square to the kick has 0; its front face then meets the ball in the
    /// vertical plane through the centre along `d`.
    pub foot_yaw: f64,
}

impl KickTask {
    /// The instep's Jacobian at reference frame `k` ([`point_jacobian`]).
    fn instep_jacobian(&self, k: usize) -> Vec<Vector3<f64>> {
        let f = &self.motion.frames[k];
        let q = self.model.q_from_table(&f.q).expect("a G1 model");
        self.instep_jacobian_at(&f.root_pose(), &q)
    }

    /// The instep's Jacobian with the pelvis at `base` and the joints at `q`
    /// (model order), the pelvis held still ([`point_jacobian`]).
    pub(crate) fn instep_jacobian_at(&self, base: &Isometry3<f64>, q: &[f64]) -> Vec<Vector3<f64>> {
        let right = self
            .model
            .frame("right_ankle_roll_link")
            .expect("the G1 has a right foot");
        let local = right.offset * Point3::from(INSTEP);
        point_jacobian(&self.model, base, q, right.body, &local)
    }

    /// The kick direction in the world frame of the reference (the task's is
    /// in the heading frame of the window's first frame).
    pub(crate) fn world_kick_direction(&self) -> Vector3<f64> {
        heading_of(&self.motion.frames[self.window.0].root_rot) * self.kick_direction
    }

    /// The ball's nominal centre in the reference's world frame (the task's
    /// is relative to the pelvis at the window's first frame, in its heading
    /// frame, on the ground).
    pub(crate) fn ball_centre_in_reference(&self) -> Vector3<f64> {
        let f0 = &self.motion.frames[self.window.0];
        let mut c = heading_of(&f0.root_rot) * self.ball_nominal;
        c.x += f0.root_pos.x;
        c.y += f0.root_pos.y;
        c.z = self.ball.ball.radius;
        c
    }

    /// The kicking foot's speed envelope over the window's frames
    /// ([`crate::model::reach`]): per frame, the reference instep's speed and
    /// place, and the largest instep speed along the kick direction the
    /// joints' velocity limits allow with the pelvis still.
    pub fn strike_reach(&self) -> Vec<ReachFrame> {
        let limits = velocity_limits(&self.model);
        let d = self.world_kick_direction();
        let (_, instep) = reference_strike(&self.model, &self.motion, self.ball.ball.radius);
        let ball = self.ball_centre_in_reference();
        let side = Strike::Paper.point(&d);
        let right = self
            .model
            .frame("right_ankle_roll_link")
            .expect("the G1 has a right foot");
        (self.window.0.max(1)..=self.window.1.min(self.motion.frames.len() - 1))
            .map(|k| ReachFrame {
                foot_yaw: {
                    let f = &self.motion.frames[k];
                    let q = self.model.q_from_table(&f.q).expect("a G1 model");
                    let poses = self.model.body_poses(&f.root_pose(), &q);
                    let x = self.model.frame_pose(&poses, right).rotation * Vector3::x();
                    foot_yaw(&x, &d)
                },
                frame: k,
                reference_speed: (instep[k] - instep[k - 1]).norm() * self.motion.rate_hz,
                reference_offset: (
                    (instep[k].coords - ball).dot(&d),
                    (instep[k].coords - ball).dot(&side),
                ),
                max_speed: max_speed_along(&self.instep_jacobian(k), &limits, &d),
            })
            .collect()
    }

    /// The horizontal envelope at the strike frame ([`horizontal_envelope`],
    /// `n` directions from the kick direction), the pelvis still.
    pub fn strike_envelope(&self, n: usize) -> Vec<(f64, f64)> {
        let limits = velocity_limits(&self.model);
        let d = self.world_kick_direction();
        horizontal_envelope(&self.instep_jacobian(self.strike_frame), &limits, &d, n)
    }

    /// Asks this task's kicks to strike at `strike` (the patch error is
    /// measured against it); call after [`KickTask::plant_feet`], which
    /// recomputes the kick direction.
    pub fn with_strike(mut self, strike: Strike) -> KickTask {
        self.desired_strike = strike.point(&self.kick_direction);
        self
    }

    /// Ends the window with a return to `pose` over `steps` policy steps: the
    /// frames after the window's last are dropped and replaced by joint angles
    /// blended (smoothstep) from that frame to `pose`, the pelvis turning
    /// upright about its heading and moving to the height that keeps the lower
    /// sole on the ground; the window then ends on `pose` (what the stand
    /// holds). The kick reference's own last frames are not a balanced stance
    /// on this model (held with stiff gains they topple; the default pose stands).
    pub fn return_to(mut self, pose: &[f64; NUM_JOINTS], steps: usize) -> KickTask {
        let end = self.window.1;
        self.motion.frames.truncate(end + 1);
        let last = self.motion.frames[end];
        let upright = heading_of(&last.root_rot);
        let dt = 1.0 / self.motion.rate_hz;
        let right = self.model.frame("right_ankle_roll_link").expect("G1");
        let left = self.model.frame("left_ankle_roll_link").expect("G1");
        let lowest = |root: &Isometry3<f64>, q: &[f64; NUM_JOINTS]| -> f64 {
            let poses = self
                .model
                .body_poses(root, &self.model.q_from_table(q).expect("G1"));
            [left, right]
                .iter()
                .map(|f| (self.model.frame_pose(&poses, f) * Point3::origin()).z)
                .fold(f64::INFINITY, f64::min)
        };
        let ground = lowest(&last.root_pose(), &last.q);
        for k in 1..=steps {
            let u = k as f64 / steps as f64;
            let w = u * u * (3.0 - 2.0 * u);
            let q: [f64; NUM_JOINTS] =
                std::array::from_fn(|j| last.q[j] + w * (pose[j] - last.q[j]));
            let rot = last.root_rot.slerp(&upright, w);
            let mut root = Isometry3::from_parts(Translation3::from(last.root_pos), rot);
            root.translation.vector.z += ground - lowest(&root, &q);
            let prev = *self.motion.frames.last().expect("frames");
            self.motion.frames.push(crate::motion::Frame {
                time: prev.time + dt,
                root_pos: root.translation.vector,
                root_rot: rot,
                q,
                dq: std::array::from_fn(|j| (q[j] - prev.q[j]) / dt),
            });
        }
        self.window.1 = self.motion.frames.len() - 1;
        self
    }

    /// Plants the reference's feet over the window ([`crate::motion::planting::plant`]):
    /// the support foot where the window starts it, the kicking foot where it
    /// lands, the last `return_steps` frames (those of [`KickTask::return_to`])
    /// moving the pelvis over the planted feet as `stance` stands.
    pub fn plant_feet(mut self, return_steps: usize, stance: &[f64; NUM_JOINTS]) -> KickTask {
        let return_from = self.window.1.saturating_sub(return_steps);
        let report = crate::motion::planting::plant(
            &self.model,
            &mut self.motion,
            self.window,
            self.strike_frame,
            return_from,
            stance,
        );
        self.planting = Some(report);
        // The ball where the planted reference's instep strikes.
        let (_, instep) = reference_strike(&self.model, &self.motion, self.ball.ball.radius);
        (self.ball_nominal, self.kick_direction) = ball_placement(
            &self.motion,
            &instep,
            self.strike_frame,
            self.window.0,
            self.ball.ball.radius,
        );
        self
    }

    /// The phase of reference frame `k` within the kick window, `(k − start) /
    /// (end − start)`: the runtime plays the window as the policy file's
    /// reference ([`KickTask::window_reference`]) and computes the same phase
    /// from it.
    pub fn window_phase(&self, k: usize) -> f32 {
        let (a, b) = self.window;
        if b > a {
            (k.clamp(a, b) - a) as f32 / (b - a) as f32
        } else {
            1.0
        }
    }

    /// The reference frame the policy tracks at episode frame `k`: the window's
    /// frames, then its last frame held (the stand).
    pub fn reference_frame(&self, k: usize) -> usize {
        k.min(self.window.1)
    }

    /// The frame at which an episode ends: the window's end plus the stand.
    pub fn episode_end(&self) -> usize {
        self.window.1 + self.stand_steps
    }

    /// The reference joint angles of the kick window (frames `start..=end`), as
    /// a policy file stores them.
    pub fn window_reference(&self) -> Vec<[f32; NUM_JOINTS]> {
        self.motion.frames[self.window.0..=self.window.1]
            .iter()
            .map(|f| f.q.map(|v| v as f32))
            .collect()
    }
}

/// A matched context: where the ball is relative to its nominal place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Context {
    /// Ball offset (x, y) in the heading frame, m (the paper: within ±5 cm).
    pub ball_offset: [f64; 2],
}

impl Context {
    /// Offsets uniform in ±`range` m.
    pub fn sample(rng: &mut SplitMix64, range: f64) -> Context {
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        Context {
            ball_offset: [range * (2.0 * u() - 1.0), range * (2.0 * u() - 1.0)],
        }
    }

    /// A fixed bank of `n` contexts from `seed`.
    pub fn bank(n: usize, seed: u64, range: f64) -> Vec<Context> {
        let mut rng = SplitMix64::new(seed);
        (0..n).map(|_| Context::sample(&mut rng, range)).collect()
    }
}

/// Why an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The pelvis fell below the height limit or tilted too far.
    Fall,
    /// The kick window is over.
    WindowEnd,
    /// The action held a NaN or infinity.
    NonFiniteAction,
    /// The simulation produced a non-finite state.
    NonFiniteState,
    /// A joint moved faster than its velocity limit.
    JointSpeed,
    /// Not the environment's: an evaluation that needs only the first
    /// impact (`prior::Horizon::FirstImpact`) stopped the episode there, so
    /// what would have followed was not simulated.
    Struck,
}

/// One environment.
pub struct KickEnv {
    task: Arc<KickTask>,
    /// The world.
    pub world: G1World,
    /// Reference frame of the current policy step.
    pub frame: usize,
    prev_action: [f32; ACTION_DIM],
    /// Set once the episode ended.
    pub done: Option<Termination>,
    /// The context it was reset with.
    pub context: Context,
    /// This episode's domain randomisation.
    pub variation: Variation,
    /// Policy steps taken.
    pub steps: usize,
    /// Largest |q̇| / velocity limit over the joints during the last policy step.
    pub peak_speed_ratio: f32,
    noise_rng: SplitMix64,
    noise: [f32; OBS_DIM],
}

impl KickEnv {
    /// Reference-state initialisation at the window start, ball at the context.
    pub fn reset(task: Arc<KickTask>, context: Context) -> KickEnv {
        Self::reset_with(task, context, 1.0)
    }

    /// As [`KickEnv::reset`] with the reference joint velocities scaled by
    /// `velocity_scale` (0: start at rest in the window's first pose set down
    /// on both feet, as the gantry lets go after the runtime's soft
    /// start and hold); the nominal robot and ball.
    pub fn reset_with(task: Arc<KickTask>, context: Context, velocity_scale: f32) -> KickEnv {
        let nominal = Variation::nominal(task.model.bodies.len(), &task.ball);
        Self::reset_varied(task, context, velocity_scale, nominal)
    }

    /// As [`KickEnv::reset_with`] with one episode's domain randomisation.
    pub fn reset_varied(
        task: Arc<KickTask>,
        context: Context,
        velocity_scale: f32,
        variation: Variation,
    ) -> KickEnv {
        let start = task.window.0;
        Self::reset_at(task, context, velocity_scale, variation, start)
    }

    /// As [`KickEnv::reset_varied`] at reference frame `frame` of the window
    /// (DeepMimic's reference-state initialisation at a later phase: the
    /// robot in that frame's pose and joint velocities, the lower sole on the
    /// ground). Starting after the strike the ball is put 5 m away (the kick is
    /// over; the episode trains what follows it).
    pub fn reset_at(
        task: Arc<KickTask>,
        context: Context,
        velocity_scale: f32,
        variation: Variation,
        frame: usize,
    ) -> KickEnv {
        let frame = frame.clamp(task.window.0, task.window.1);
        let f = &task.motion.frames[frame];
        let mut world = if frame == task.window.0 && velocity_scale == 0.0 {
            // At rest in the window's first pose: as the gantry sets the robot
            // down after the runtime's soft start, on both feet (or on the
            // support sole alone, dropped from a height: the variation's); the joints
            // off the pose by the episode's start offsets, the drivers on it.
            let mut q = f.q;
            for (x, o) in q.iter_mut().zip(variation.start_offset) {
                *x += o as f64;
            }
            let mut w = if variation.on_support_sole {
                G1World::set_down_on_left_sole(&task.model, &task.world, &q, Some(&variation))
            } else {
                G1World::set_down_on_both_feet(&task.model, &task.world, &q, Some(&variation))
            };
            w.set_targets(&f.q.map(|x| x as f32));
            w
        } else {
            let tilt_only = heading_of(&f.root_rot).inverse() * f.root_rot;
            G1World::with_variation(&task.model, &task.world, &f.q, tilt_only, Some(&variation))
        };
        world.set_joint_velocities(&f.dq.map(|v| v as f32 * velocity_scale));
        let b = world.base_pose().translation;
        let r = variation.ball.ball.radius;
        let away = if frame > task.strike_frame.saturating_sub(5) {
            5.0
        } else {
            0.0
        };
        let center = [
            b.x + (task.ball_nominal.x + context.ball_offset[0]) as f32 + away,
            b.y + (task.ball_nominal.y + context.ball_offset[1]) as f32,
            r as f32,
        ];
        world.place_ball(variation.ball, center);
        let mut env = KickEnv {
            frame,
            task,
            world,
            prev_action: [0.0; ACTION_DIM],
            done: None,
            context,
            steps: 0,
            peak_speed_ratio: 0.0,
            noise_rng: SplitMix64::new(variation.noise_seed),
            noise: [0.0; OBS_DIM],
            variation,
        };
        env.draw_noise();
        env
    }

    fn draw_noise(&mut self) {
        self.noise = [0.0; OBS_DIM];
        self.variation
            .add_noise(&mut self.noise_rng, &mut self.noise);
    }

    /// The observation the policy sees in training: [`KickEnv::observation`]
    /// plus this step's observation noise (none without randomisation).
    pub fn noisy_observation(&self) -> [f32; OBS_DIM] {
        let mut o = self.observation();
        for (x, n) in o.iter_mut().zip(self.noise) {
            *x += n;
        }
        o
    }

    /// The previous action (what the observation reports).
    pub fn prev_action(&self) -> [f32; ACTION_DIM] {
        self.prev_action
    }

    /// The actor observation (`eq:obs-action`) through the shared function.
    pub fn observation(&self) -> [f32; OBS_DIM] {
        let q = self.world.joint_positions();
        let dq = self.world.joint_velocities();
        let base = self.world.base_pose();
        let (v, w) = self.world.base_velocity();
        let rot = Quat {
            w: base.rotation.w,
            x: base.rotation.x,
            y: base.rotation.y,
            z: base.rotation.z,
        };
        let omega_b = rot.rotate_inverse(w.to_array());
        let frames = &self.task.motion.frames;
        let next = self.task.reference_frame(self.frame + 1);
        let ref_next: [f32; NUM_JOINTS] = frames[next].q.map(|x| x as f32);
        let (ball_p, ball_v) = match &self.world.ball {
            Some(b) => {
                let rb = &self.world.world.bodies[b.handle];
                (rb.translation().to_array(), rb.linvel().to_array())
            }
            None => ([0.0; 3], [0.0; 3]),
        };
        let bp = base.translation.to_array();
        let input = ObservationInput {
            joint_pos: &q,
            joint_vel: &dq,
            base_ang_vel: omega_b,
            base_orientation: rot,
            ref_joint_pos: &ref_next,
            ref_phase: self.task.window_phase(next),
            ball_pos: point_in_base(bp, rot, ball_p),
            ball_vel: velocity_in_base(bp, rot, v.to_array(), w.to_array(), ball_p, ball_v),
            prev_action: &self.prev_action,
        };
        let mut o = [0.0; OBS_DIM];
        assemble(&input, &mut o);
        o
    }

    /// One policy step: targets = reference frame + 0.25 · action, then four
    /// physics steps; with action latency the drivers keep the previous
    /// targets for the episode's first `action_delay` physics steps (a push, if
    /// this episode has one now, changes the base velocity first).
    /// Returns the termination, if the episode ended.
    pub fn step(&mut self, action: &[f32; ACTION_DIM]) -> Option<Termination> {
        if self.done.is_some() {
            return self.done;
        }
        if !action.iter().all(|a| a.is_finite()) {
            self.done = Some(Termination::NonFiniteAction);
            return self.done;
        }
        // Action latency: the drivers keep the previous command for the
        // episode's first `delay` physics steps of this policy step.
        let k = self.task.reference_frame(self.frame);
        let origin: [f32; NUM_JOINTS] = self.task.motion.frames[k].q.map(|x| x as f32);
        let mut targets = [0.0; NUM_JOINTS];
        joint_targets(action, &origin, DEFAULT_ACTION_SCALE, &mut targets);
        let delay = self.variation.action_delay.min(DECIMATION);
        if let Some((at, dv)) = self.variation.push
            && at == self.steps
        {
            self.world.push_base([dv[0], dv[1], 0.0]);
        }
        let drives = *self.world.drives();
        let mut peak = 0.0f32;
        for i in 0..DECIMATION {
            if i == delay {
                self.world.set_targets(&targets);
            }
            self.world.step();
            let dq = self.world.joint_velocities();
            for (v, d) in dq.iter().zip(&drives) {
                peak = peak.max(v.abs() / d.velocity_limit);
            }
        }
        if delay == DECIMATION {
            self.world.set_targets(&targets);
        }
        self.peak_speed_ratio = peak;
        self.prev_action = *action;
        self.frame += 1;
        self.steps += 1;
        self.draw_noise();
        let base = self.world.base_pose();
        let finite = base.translation.is_finite()
            && self.world.joint_positions().iter().all(|q| q.is_finite());
        let (h, tilt) = base_height_and_tilt(&base);
        self.done = if !finite || peak.is_nan() {
            Some(Termination::NonFiniteState)
        } else if h < self.task.fall_height || tilt > self.task.fall_tilt {
            Some(Termination::Fall)
        } else if peak > 1.0 {
            Some(Termination::JointSpeed)
        } else if self.frame >= self.task.episode_end() {
            Some(Termination::WindowEnd)
        } else {
            None
        };
        self.done
    }

    /// The first foot–ball impact, if any.
    pub fn first_impact(&self) -> Option<&Impact> {
        self.world.ball.as_ref().and_then(|b| b.impacts.first())
    }

    /// The ball's launch elevation after the first impact, radians: its
    /// velocity's angle above the horizontal (positive: lofted, a ball that
    /// flies and curves in the air before it lands); `None` before the ball
    /// is touched.
    pub fn launch_elevation(&self) -> Option<f64> {
        let v = self.first_impact()?.ball_velocity;
        Some(v.z.atan2(v.x.hypot(v.y)))
    }

    /// How far the right instep ([`INSTEP`]) is to the side of the ball's
    /// centre line along the kick now, m (as [`KickEnv::lateral_offset`]:
    /// positive towards the ball's right side seen along the kick); `None`
    /// without a ball.
    pub fn instep_lateral(&self) -> Option<f64> {
        let c = self.ball_centre()?;
        let (p, _) = self.world.foot_point(Foot::Right, &Point3::from(INSTEP));
        Some(lateral_offset(&(p.coords - c), &self.task.kick_direction))
    }

    /// The ball's centre now, world frame, m; `None` without a ball.
    fn ball_centre(&self) -> Option<Vector3<f64>> {
        let ball = self.world.ball.as_ref()?;
        let c = self.world.world.bodies[ball.handle].translation();
        Some(Vector3::new(c.x as f64, c.y as f64, c.z as f64))
    }

    /// Where the right foot points now: the angle from the kick direction to
    /// its sole's forward axis, flattened ([`foot_yaw`]: counter-clockwise,
    /// positive with the toes turned to the left of the kick), radians.
    pub fn right_foot_yaw(&self) -> f64 {
        let body = &self.world.world.bodies[self.world.foot_link(Foot::Right)];
        let x = crate::sim::world::isometry(body.position()).rotation * Vector3::x();
        foot_yaw(&x, &self.task.kick_direction)
    }

    /// Where the right sole would push the ball now: the yaw from the kick
    /// direction of the normal a contact with the ball, where it is, would
    /// have ([`crate::sim::G1World::sole_normal_towards`]; [`foot_yaw`]:
    /// counter-clockwise, positive to the left of the kick), radians. At the
    /// impact it is the contact normal's ([`KickEnv::strike_angles`]); a
    /// centred contact has 0. `None` without a ball.
    pub fn right_sole_normal_yaw(&self) -> Option<f64> {
        let c = self.ball_centre()?;
        let n = self.world.sole_normal_towards(Foot::Right, &c)?;
        Some(foot_yaw(&n, &self.task.kick_direction))
    }

    /// How far the first impact's contact point lies to the side of the ball's
    /// centre, m: its offset from the ball's centre along `d × ẑ` (`d` the
    /// kick direction, flattened), positive towards the ball's right side seen
    /// along the kick (where [`Strike::Paper`] asks for the strike). A centred
    /// kick, struck in the vertical plane through the ball's centre along `d`,
    /// has 0; `None` before the ball is touched.
    pub fn lateral_offset(&self) -> Option<f64> {
        let imp = self.first_impact()?;
        Some(lateral_offset(
            &imp.contact_offset,
            &self.task.kick_direction,
        ))
    }

    /// The first impact's directions seen from above, against the kick
    /// direction `d` ([`foot_yaw`]: counter-clockwise, positive to the left of
    /// the kick), radians: where the striking foot was moving, and the contact
    /// normal (where the ball is pushed). A square, straight kick has both 0;
    /// their difference is what makes the tangential speed and the sidespin.
    /// `None` before the ball is touched.
    pub fn strike_angles(&self) -> Option<(f64, f64)> {
        let imp = self.first_impact()?;
        let d = &self.task.kick_direction;
        Some((foot_yaw(&imp.foot_velocity, d), foot_yaw(&imp.normal, d)))
    }

    /// The kick's response (`eq:task-param` plus alignment and the correct-foot
    /// flag), measured at the first impact; `None` before the ball is touched.
    pub fn response(&self) -> Option<Response> {
        let imp = self.first_impact()?;
        let r = self.variation.ball.ball.radius;
        let desired = self.task.desired_strike * r;
        let u = imp.foot_velocity;
        let ut = u - imp.normal * u.dot(&imp.normal);
        let speed = u.norm();
        let alignment = if speed > 1e-9 {
            (u.dot(&self.task.kick_direction) / speed).clamp(0.0, 1.0)
        } else {
            0.0
        };
        Some(Response {
            e_patch: (imp.contact_offset - desired).norm(),
            v_tan: ut.norm(),
            spin: imp.ball_spin.z.abs(),
            spin_total: imp.ball_spin.norm(),
            v_ball: imp.ball_velocity.norm(),
            alignment,
            correct_foot: imp.foot == Foot::Right,
        })
    }
}

impl KickEnv {
    /// The ball's flight after the first impact, integrated alone
    /// ([`crate::ball::flight`]) in a frame whose +x is the intended kick direction,
    /// to the target plane `distance` m ahead or to the ground.
    pub fn flight(&self, distance: f64) -> Option<crate::ball::flight::Flight> {
        let imp = self.first_impact()?;
        Some(flight_of(
            &self.variation.ball,
            &self.task.kick_direction,
            imp.ball_position.z,
            &imp.ball_velocity,
            &imp.ball_spin,
            distance,
        ))
    }
}

/// The angle from the flattened kick direction `d` to the flattened axis `x`,
/// counter-clockwise seen from above, radians ([`ReachFrame::foot_yaw`]).
pub fn foot_yaw(x: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let a = x.y.atan2(x.x) - d.y.atan2(d.x);
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The component of a contact point's `offset` from the ball's centre along
/// `d × ẑ`, `d` the kick direction flattened ([`KickEnv::lateral_offset`]).
pub fn lateral_offset(offset: &Vector3<f64>, kick_direction: &Vector3<f64>) -> f64 {
    offset.dot(&Strike::Paper.point(kick_direction))
}

/// The flight of a ball launched at height `z` with `velocity` and `spin`
/// (world frame), integrated alone ([`crate::ball::flight`]) in a frame whose +x is
/// `kick_direction`, over the pitch to the target plane `distance` m ahead
/// ([`crate::ball::flight::path`]): kicked upwards it flies, bounces on the world's
/// ball–ground contact (`BallSetup::ground_restitution`, `ground_friction`) and
/// rolls; kicked along the ground (the reference kicks are ground passes) it
/// rolls from the start.
pub fn flight_of(
    ball: &BallSetup,
    kick_direction: &Vector3<f64>,
    z: f64,
    velocity: &Vector3<f64>,
    spin: &Vector3<f64>,
    distance: f64,
) -> crate::ball::flight::Flight {
    use crate::ball::flight::{BallState, FlightSettings, path};
    let d = kick_direction;
    let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, -d.y.atan2(d.x));
    let start = BallState {
        p: [0.0, 0.0, z],
        v: (yaw * velocity).into(),
        w: (yaw * spin).into(),
    };
    let settings = FlightSettings {
        target_x: distance,
        ground_z: ball.ball.radius,
        max_time: crate::ball::flight::PATH_MAX_TIME_S,
        ..FlightSettings::default()
    };
    path(&ball.ball, &ball.aero, &settings, &ball.ground(), start)
}

/// Steps every environment with its action in parallel (rayon); the results
/// are the same whatever the number of threads.
///
/// # Panics
/// If `actions` is shorter than `envs`.
pub fn step_all(envs: &mut [KickEnv], actions: &[[f32; ACTION_DIM]]) -> Vec<Option<Termination>> {
    assert!(actions.len() >= envs.len(), "one action per environment");
    envs.par_iter_mut()
        .zip(actions.par_iter())
        .map(|(e, a)| e.step(a))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::Strike;

    #[test]
    fn the_paper_strike_is_a_quarter_turn_from_a_centred_kick() {
        let r = 0.11;
        for d in [
            nalgebra::Vector3::new(1.0, 0.0, 0.0),
            nalgebra::Vector3::new(0.8, 0.6, 0.05),
        ] {
            let p = Strike::Paper.point(&d);
            let flat = nalgebra::Vector3::new(d.x, d.y, 0.0).normalize();
            assert!((p.norm() - 1.0).abs() < 1e-12 && p.z.abs() < 1e-12);
            assert!(p.dot(&flat).abs() < 1e-12, "square to the kick");
            // the right side, seen along the kick
            assert!(flat.cross(&p).z < 0.0);
            // a centred straight kick strikes the back, −r·d: √2·r away
            let miss = (-flat * r - p * r).norm();
            assert!((miss - 2f64.sqrt() * r).abs() < 1e-12);
            assert!((miss * 100.0 - 15.56).abs() < 0.01);
        }
        // ours is the shipped policies' point, whatever the direction
        let ours = Strike::Ours.point(&nalgebra::Vector3::new(0.0, 1.0, 0.0));
        assert_eq!(ours, nalgebra::Vector3::new(-0.9, -0.42, -0.1).normalize());
    }

    use super::*;

    fn synthetic_task() -> Arc<KickTask> {
        let motion = Motion::synthetic_swing();
        let world = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        Arc::new(KickTask::new(
            Model::builtin_g1(),
            world,
            BallSetup::default(),
            &motion,
            0.3,
            0.2,
        ))
    }

    #[test]
    fn a_kicked_ball_flies_in_the_kick_frame() {
        // Strike the ball by hand: an impact record as the contact model leaves it.
        let task = synthetic_task();
        let mut env = KickEnv::reset(
            task.clone(),
            Context {
                ball_offset: [0.0; 2],
            },
        );
        let d = task.kick_direction;
        let imp = Impact {
            step: 1,
            foot: Foot::Right,
            ball_position: Vector3::new(0.0, 0.0, 0.11),
            contact_offset: -d * 0.11,
            foot_point: Vector3::new(0.1, 0.0, -0.02),
            normal: d,
            foot_velocity: d * 12.0,
            ball_velocity: d * 15.0 + Vector3::new(0.0, 0.0, 3.0),
            ball_spin: Vector3::new(0.0, 0.0, 20.0),
            approach_speed: 12.0,
        };
        env.world.ball.as_mut().unwrap().impacts.push(imp);
        let f = env.flight(6.0).unwrap();
        assert!(f.reached_target, "landed at {:?}", f.end.p);
        assert!(
            f.lateral_m > 0.0 && f.heading_change_deg > 0.0,
            "+z spin curves left of the kick direction"
        );
        let r = env.response().unwrap();
        assert!(
            r.correct_foot
                && (r.v_ball - (15.0f64 * 15.0 + 9.0).sqrt()).abs() < 1e-9
                && r.spin == 20.0
                && r.spin_total == 20.0
        );
        assert!((r.alignment - 1.0).abs() < 1e-9 && r.v_tan < 1e-9);
        // 15 m/s along the ground, 3 m/s up: atan(3 / 15) = 11.31° of loft
        let e = env.launch_elevation().unwrap().to_degrees();
        assert!((e - 11.3099).abs() < 1e-3, "{e}");
        // topspin does not count as the spin channel: only the part about the vertical
        env.world.ball.as_mut().unwrap().impacts[0].ball_spin = Vector3::new(3.0, 30.0, -4.0);
        let r = env.response().unwrap();
        assert_eq!(r.spin, 4.0);
        assert!((r.spin_total - 925f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn reset_takes_the_reference_joint_velocities() {
        // a window that starts mid-swing (0.1 s before the strike)
        let world = WorldConfig {
            gains: G1World::standing_gains(),
            ..WorldConfig::default()
        };
        let task = Arc::new(KickTask::new(
            Model::builtin_g1(),
            world,
            BallSetup::default(),
            &Motion::synthetic_swing(),
            0.1,
            0.2,
        ));
        let env = KickEnv::reset(
            task.clone(),
            Context {
                ball_offset: [0.0; 2],
            },
        );
        let want = task.motion.frames[task.window.0].dq;
        let got = env.world.joint_velocities();
        for t in 0..NUM_JOINTS {
            assert!(
                (got[t] as f64 - want[t]).abs() < 1e-4,
                "joint {t}: {} vs {}",
                got[t],
                want[t]
            );
        }
        assert!(
            want.iter().any(|v| v.abs() > 0.1),
            "the synthetic swing moves at the window start"
        );
    }

    #[test]
    fn nan_actions_end_the_episode_without_touching_the_state() {
        let task = synthetic_task();
        let mut env = KickEnv::reset(
            task,
            Context {
                ball_offset: [0.0; 2],
            },
        );
        let before = env.world.joint_positions();
        let mut a = [0.0f32; ACTION_DIM];
        a[3] = f32::NAN;
        assert_eq!(env.step(&a), Some(Termination::NonFiniteAction));
        assert_eq!(env.world.joint_positions(), before);
        assert_eq!(
            env.step(&[0.0; ACTION_DIM]),
            Some(Termination::NonFiniteAction),
            "stays done"
        );
        assert!(env.observation().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn same_seed_same_results_on_one_and_two_threads() {
        let task = synthetic_task();
        let contexts = Context::bank(4, 11, 0.05);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut envs: Vec<KickEnv> = contexts
                    .iter()
                    .map(|c| KickEnv::reset(task.clone(), *c))
                    .collect();
                let mut rng = SplitMix64::new(5);
                let mut trace = Vec::new();
                for _ in 0..(task.window.1 - task.window.0) {
                    let actions: Vec<[f32; ACTION_DIM]> = envs
                        .iter()
                        .map(|_| {
                            std::array::from_fn(|_| {
                                ((rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.2
                            })
                        })
                        .collect();
                    step_all(&mut envs, &actions);
                    for e in &envs {
                        trace.extend(e.observation().map(f32::to_bits));
                    }
                }
                let responses: Vec<Option<Response>> = envs.iter().map(|e| e.response()).collect();
                (trace, format!("{responses:?}"))
            })
        };
        let one = run(1);
        let two = run(2);
        assert!(
            one.0 == two.0,
            "observations differ between 1 and 2 threads"
        );
        assert_eq!(one.1, two.1);
    }

    #[test]
    fn the_window_ends_the_episode_and_contexts_move_the_ball() {
        let task = synthetic_task();
        assert!(task.window.0 < task.strike_frame && task.strike_frame < task.window.1);
        let bank = Context::bank(100, 3, 0.05);
        assert!(
            bank.iter()
                .all(|c| c.ball_offset.iter().all(|o| o.abs() <= 0.05))
        );
        let a = KickEnv::reset(
            task.clone(),
            Context {
                ball_offset: [0.0, 0.0],
            },
        );
        let b = KickEnv::reset(
            task.clone(),
            Context {
                ball_offset: [0.03, -0.02],
            },
        );
        let pa = a.world.world.bodies[a.world.ball.as_ref().unwrap().handle].translation();
        let pb = b.world.world.bodies[b.world.ball.as_ref().unwrap().handle].translation();
        assert!(((pb.x - pa.x) - 0.03).abs() < 1e-5 && ((pb.y - pa.y) + 0.02).abs() < 1e-5);
        let mut e = a;
        let mut end = None;
        for _ in 0..200 {
            end = e.step(&[0.0; ACTION_DIM]);
            if end.is_some() {
                break;
            }
        }
        assert!(
            matches!(end, Some(Termination::WindowEnd) | Some(Termination::Fall)),
            "{end:?}"
        );
        assert!(e.frame <= task.window.1);
    }
}
#[cfg(test)]
mod actuator_task_tests {
    use super::*;
    use crate::sim::Randomisation;
    use bk_shared::joints::DEFAULT_POSE;

    fn task() -> Arc<KickTask> {
        crate::learning::imitation::default_task()
    }

    #[test]
    fn the_window_returns_to_the_default_stance_and_the_stand_holds_it() {
        let t = task();
        let last = &t.motion.frames[t.window.1];
        for (q, d) in last.q.iter().zip(DEFAULT_POSE) {
            assert!((q - d as f64).abs() < 1e-9);
        }
        // the stand holds the last frame, phase 1
        assert_eq!(t.reference_frame(t.window.1 + 7), t.window.1);
        assert_eq!(t.window_phase(t.reference_frame(t.window.1 + 7)), 1.0);
        assert_eq!(t.episode_end(), t.window.1 + t.stand_steps);
        // the blend is smooth: no joint jumps by more than 0.1 rad a step
        for w in t.motion.frames[t.window.1 - 20..=t.window.1].windows(2) {
            for j in 0..NUM_JOINTS {
                assert!((w[1].q[j] - w[0].q[j]).abs() < 0.1);
            }
        }
        // the policy file's reference ends on the default pose too
        let r = t.window_reference();
        assert_eq!(r.len(), t.window.1 - t.window.0 + 1);
        assert_eq!(*r.last().unwrap(), DEFAULT_POSE);
    }

    #[test]
    fn a_rest_start_is_off_the_pose_by_its_offsets_with_the_drivers_on_it() {
        let t = task();
        let c = Context {
            ball_offset: [0.0; 2],
        };
        let pose = t.motion.frames[t.window.0].q.map(|x| x as f32);
        let mut v = Variation::nominal(t.model.bodies.len(), &t.ball);
        v.start_offset = std::array::from_fn(|j| if j % 2 == 0 { 0.04 } else { -0.03 });
        let env = KickEnv::reset_varied(t.clone(), c, 0.0, v.clone());
        let q = env.world.joint_positions();
        for j in 0..NUM_JOINTS {
            assert!((q[j] - (pose[j] + v.start_offset[j])).abs() < 1e-4, "{j}");
            assert!((env.world.commands()[j].q - pose[j]).abs() < 1e-6, "{j}");
        }
        // without offsets the start is the pose itself
        let plain = KickEnv::reset_with(t.clone(), c, 0.0);
        let q = plain.world.joint_positions();
        assert!(q.iter().zip(&pose).all(|(a, b)| (a - b).abs() < 1e-4));
        // a start with the reference's velocities ignores them
        let moving = KickEnv::reset_varied(t.clone(), c, 1.0, v);
        let q = moving.world.joint_positions();
        assert!(q.iter().zip(&pose).all(|(a, b)| (a - b).abs() < 1e-4));
    }

    #[test]
    fn a_delayed_action_takes_effect_its_physics_steps_late() {
        let t = task();
        let c = Context {
            ball_offset: [0.0; 2],
        };
        let mut a = [0.0f32; ACTION_DIM];
        a[22] = 1.0;
        let first = t.motion.frames[t.window.0].q.map(|x| x as f32);
        let mut target = [0.0; NUM_JOINTS];
        joint_targets(&a, &first, DEFAULT_ACTION_SCALE, &mut target);
        assert!((target[22] - (first[22] + 0.25)).abs() < 1e-6);
        for delay in 0..=DECIMATION {
            let mut v = Variation::nominal(t.model.bodies.len(), &t.ball);
            v.action_delay = delay;
            let mut late = KickEnv::reset_varied(t.clone(), c, 0.0, v);
            // by hand: `delay` physics steps on the targets the world had,
            // then the new ones
            let mut by_hand = KickEnv::reset_with(t.clone(), c, 0.0);
            for i in 0..DECIMATION {
                if i == delay {
                    by_hand.world.set_targets(&target);
                }
                by_hand.world.step();
            }
            late.step(&a);
            assert_eq!(
                late.world.joint_positions(),
                by_hand.world.joint_positions(),
                "{delay}"
            );
            assert_eq!(late.world.base_pose(), by_hand.world.base_pose(), "{delay}");
            // after the step the driver has the new command
            assert!(
                (late.world.commands()[22].q - target[22]).abs() < 1e-6,
                "{delay}"
            );
        }
        // a whole policy step late: the first step still ran on the old targets
        let mut v = Variation::nominal(t.model.bodies.len(), &t.ball);
        v.action_delay = DECIMATION;
        let mut late = KickEnv::reset_varied(t.clone(), c, 0.0, v);
        let mut now = KickEnv::reset_with(t.clone(), c, 0.0);
        let zero = [0.0f32; ACTION_DIM];
        now.step(&zero);
        late.step(&a);
        assert_eq!(late.world.joint_positions(), now.world.joint_positions());
    }

    #[test]
    fn a_push_changes_the_base_velocity_at_its_step() {
        let t = task();
        let c = Context {
            ball_offset: [0.0; 2],
        };
        let mut v = Variation::nominal(t.model.bodies.len(), &t.ball);
        v.push = Some((1, [0.3, 0.0]));
        let mut pushed = KickEnv::reset_varied(t.clone(), c, 0.0, v);
        let mut calm = KickEnv::reset_with(t.clone(), c, 0.0);
        let a = [0.0f32; ACTION_DIM];
        pushed.step(&a);
        calm.step(&a);
        assert_eq!(pushed.world.base_pose(), calm.world.base_pose(), "not yet");
        pushed.step(&a);
        calm.step(&a);
        let (vp, _) = pushed.world.base_velocity();
        let (vc, _) = calm.world.base_velocity();
        assert!(vp.x - vc.x > 0.1, "{vp:?} vs {vc:?}");
    }

    #[test]
    fn joints_past_their_velocity_limit_end_the_episode() {
        let t = task();
        let c = Context {
            ball_offset: [0.0; 2],
        };
        let mut env = KickEnv::reset_with(t, c, 0.0);
        // Spin the right elbow (limit 37 rad/s) past its limit by hand.
        let mut dq = env.world.joint_velocities();
        dq[22] = 60.0;
        env.world.set_joint_velocities(&dq);
        let end = env.step(&[0.0; ACTION_DIM]);
        assert!(env.peak_speed_ratio > 1.0, "{}", env.peak_speed_ratio);
        assert_eq!(end, Some(Termination::JointSpeed));
    }

    #[test]
    fn randomised_episodes_are_deterministic_and_differ_from_the_nominal() {
        let t = task();
        let c = Context {
            ball_offset: [0.01, -0.02],
        };
        let draw = |seed: u64| {
            let v = Randomisation::default().sample(
                &mut crate::rng::SplitMix64::new(seed),
                t.model.bodies.len(),
                &t.ball,
                t.episode_end() - t.window.0,
            );
            let mut e = KickEnv::reset_varied(t.clone(), c, 0.0, v);
            let mut out = Vec::new();
            for _ in 0..5 {
                e.step(&[0.1; ACTION_DIM]);
                out.extend(e.noisy_observation().map(f32::to_bits));
            }
            out
        };
        assert_eq!(draw(4), draw(4));
        assert_ne!(draw(4), draw(5));
    }
}

#[cfg(test)]
mod strike_tests {
    use super::*;

    #[test]
    fn the_embedded_kick_strikes_on_the_forward_swing() {
        let model = Model::builtin_g1();
        let motion = Motion::embedded_kick().resampled(50.0);
        let (strike, instep) = reference_strike(&model, &motion, 0.11);
        let f = &motion.frames[strike];
        let v = heading_of(&f.root_rot).inverse() * (instep[strike] - instep[strike - 1]) * 50.0;
        // the foot swings forward (and up) through the ball, at over 1 m/s
        assert!(v.x > 1.0, "strike {strike}: {v:?}");
        // the window starts with both feet on the ground (frames before the lift)
        let task = KickTask::new(
            model,
            WorldConfig::default(),
            BallSetup::default(),
            &Motion::embedded_kick(),
            0.5,
            0.3,
        );
        assert!(task.kick_direction.x > 0.5, "{:?}", task.kick_direction);
        assert!(task.ball_nominal.x > 0.1, "{:?}", task.ball_nominal);
    }
}
