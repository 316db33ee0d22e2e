//! The ordinary-kick prior's task: DeepMimic-style tracking of the kick
//! reference (Peng et al. 2018) plus a straight-kick term and the paper's fixed
//! regularisers, over batches of [`KickEnv`]s reset by reference-state
//! initialisation at the kick window with matched-context ball offsets, cut
//! early on a fall or a large tracking error.
//!
//! Reward per policy step (weights in [`ImitationWeights`]):
//!
//! ```text
//! r = w_q e^{−k_q Σ(q−q*)²} + w_v e^{−k_v Σ(q̇−q̇*)²} + w_e e^{−k_e Σ_feet ‖p−p*‖²}
//!   + w_r e^{−k_h (h−h*)² − k_t tilt²}                                   (tracking)
//!   + at the first foot contact: [right foot] kick(y) − w_l [left foot]
//!   − c_ω ‖ω_base‖² − c_a ‖a − a_prev‖² − c_q̇ ‖q̇‖² − c_τ ‖τ‖²           (regularisers)
//!   − w_lim Σ_j clamp((|q̇_j|/q̇max_j − 0.9)/0.1, 0, 1)                 (soft speed limit)
//!   − w_slip Σ_{feet on the ground or in the reference's stance} ‖v_foot,xy‖  (stance slip)
//!   − w_fall  on an early termination (a fall, a tracking failure, a joint
//!             past its velocity limit)
//! ```
//!
//! τ is what the actuators applied (the drivers' clipped PD). After the kick
//! window the reference returns to the default stance and holds it (the
//! stand), with zero target velocity. Training episodes are domain-randomised
//! ([`crate::sim::randomisation`]); evaluations run on the nominal robot.
//!
//! In the reward above, `kick(y)` is the [`KickObjective`] of the response `y`: for the prior
//! the straight-kick term `w_k min(v_ball, v_cap)/v_cap · α − c_s |ω|` (`α`:
//! the alignment of the foot's velocity with the kick direction; the paper's
//! straight kick: fast, aligned, near-zero spin); for the adaptation the
//! response objective `λ r_η(y)` of `eq:objective`, the only term RISE and its
//! baselines change.
//!
//! (Runs here: without a spin term the prior learned right-foot kicks at
//! 6.8 m/s with 12 rad/s of spin in 490 iterations; with the bonus multiplied by
//! `e^{−spin/10}` it learned to kick, then to avoid the ball (first contact
//! 98 % at iteration 160, 13 % at 240). The mild linear penalty keeps touching
//! worth more than not. With a fall penalty of 2 the kick sped up (3.1 → 4.5 m/s
//! over iterations 300–500) while falls at the end of the window rose from 0 to
//! 90 %; 10, above the kick bonus, keeps them out.)

use crate::ball::calibration::ContactPreset;
use crate::learning::ppo::VecEnv;
use crate::model::{FEET, Model};
use crate::motion::Motion;
use crate::motion::planting::ReferenceFeet;
use crate::rise::{Eta, FixedTerms, Response};
use crate::rng::SplitMix64;
use crate::sim::{Context, Foot, KickEnv, KickTask, Randomisation, Termination, WorldConfig};
use bk_shared::action::ACTION_DIM;
use bk_shared::joints::{JOINTS, NUM_JOINTS};
use bk_shared::observation::OBS_DIM;
use nalgebra::{Point3, Vector3};
use rapier3d::glamx::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Reward weights and scales. Read from JSON, a missing field keeps its
/// default (`bk-train prior --weights FILE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImitationWeights {
    /// Joint-pose tracking weight and scale.
    pub pose: (f32, f32),
    /// Joint-velocity tracking.
    pub velocity: (f32, f32),
    /// Feet positions (pelvis frame).
    pub feet: (f32, f32),
    /// Root height and tilt: weight, height scale, tilt scale.
    pub root: (f32, f32, f32),
    /// Kick bonus at the first right-foot contact, the ball speed it saturates
    /// at, and the penalty per rad/s of spin (a straight kick).
    pub kick: (f32, f32, f32),
    /// Penalty for a first contact with the left foot.
    pub wrong_foot: f32,
    /// Regularisers: base angular velocity, action rate, joint velocity, torque.
    pub regularisers: [f32; 4],
    /// Penalty on a fall or a tracking failure.
    pub fall: f32,
    /// Largest RMS joint tracking error before the episode is cut, rad.
    pub max_tracking_rms: f32,
    /// Fraction of episodes that start at rest in the window's first pose (as
    /// on the robot after the runtime's soft start), the others with the
    /// reference's joint velocities.
    pub rest_start_fraction: f64,
    /// Fraction of episodes that start late in the window, at a random frame
    /// of its last `late_start_frames` (the return to the stance; the ball
    /// away): DeepMimic's reference-state initialisation, so the stand after
    /// the kick is trained as often as the kick.
    pub late_start_fraction: f64,
    /// How many of the window's last frames a late start draws from.
    pub late_start_frames: usize,
    /// Penalty per joint for speed above 90 % of its velocity limit, reaching
    /// its full value at the limit (past it the episode ends as a fall).
    pub speed_limit: f32,
    /// Penalty per m/s of horizontal speed of each foot that touches the
    /// ground or stands in the reference ([`STANCE_HEIGHT_M`]): a planted foot
    /// neither slides nor hops (0: off, as the priors before).
    pub stance_slip: f32,
    /// Penalty per rad/s of sidespin (`Response::spin`, the spin about the
    /// vertical, which curves the ball) at the first right-foot contact, on
    /// top of `kick`'s penalty on |ω|: the paper's straight prior has none
    /// (0: off, as the priors before).
    pub sidespin: f32,
    /// Penalty per m of the first right-foot contact's sideways offset from
    /// the ball's centre ([`crate::sim::KickEnv::lateral_offset`], taken
    /// absolute) under [`KickObjective::Straight`]: a centred straight kick,
    /// the paper's "ordinary kick with zero spin" (0: off, as the priors
    /// before; then left unwritten, so the configs before it read and write
    /// the same).
    #[serde(skip_serializing_if = "is_zero")]
    pub centring: f32,
    /// The approach's centring: a penalty per m of the right instep's
    /// sideways distance from the ball's centre line
    /// ([`crate::sim::KickEnv::instep_lateral`]), paid each step of the
    /// reference's last `approach.1` frames up to its strike while the ball
    /// is untouched: the same aim as `centring`, taught every step of the
    /// swing rather than once at the contact (0: off, as the priors before;
    /// then unwritten).
    #[serde(skip_serializing_if = "approach_off")]
    pub approach: (f32, usize),
    /// The approach's squareness: a penalty per radian of the yaw from the
    /// kick direction of the normal the right sole would strike the ball
    /// with ([`crate::sim::KickEnv::right_sole_normal_yaw`]: from the sole's
    /// point nearest the ball's centre towards it), paid each step of the
    /// reference's last `square.1` frames up to its strike while the ball is
    /// untouched, under [`KickObjective::Straight`]. A normal along the kick
    /// puts the contact in the vertical plane through the ball's centre
    /// (`centring`'s aim, taught every step of the swing). The policies strike
    /// with the sole box's top front edge, whose normal turns with the foot's
    /// roll as well as its yaw (`bk-train play` prints both: the centred
    /// prior's foot points +2°, its normal +13°), so the foot's yaw alone is
    /// not the aim (0: off, as the priors before; then unwritten).
    #[serde(skip_serializing_if = "approach_off")]
    pub square: (f32, usize),
    /// A bonus for the ball's launch elevation at the first right-foot
    /// contact ([`crate::sim::KickEnv::launch_elevation`]): weight, the
    /// elevation it peaks at and its width, degrees, as a bell
    /// `w exp(−(θ − θ*)² / (2 s²))` ([`ImitationWeights::loft_bonus`]). A
    /// lofted ball curves in the air before it lands; a ground pass curves
    /// only as it rolls. Not a term of the paper's objective (0: off, as
    /// every run before).
    pub loft: (f32, f32, f32),
}

/// Whether a weight is off (`serde`'s `skip_serializing_if`).
fn is_zero(w: &f32) -> bool {
    *w == 0.0
}

/// Whether reference frame `k` is one of the `frames` up to and including
/// `strike_frame` (the approach terms' window).
fn in_last_frames(k: usize, strike_frame: usize, frames: usize) -> bool {
    k <= strike_frame && k + frames > strike_frame
}

/// Whether [`ImitationWeights::approach`] is off.
fn approach_off(a: &(f32, usize)) -> bool {
    a.0 == 0.0
}

impl ImitationWeights {
    /// The approach's centring penalty at reference frame `k` of a task
    /// striking at `strike_frame`, the instep `lateral` m to the side of the
    /// ball's centre line ([`ImitationWeights::approach`]): paid in the
    /// `approach.1` frames up to and including the strike.
    pub fn approach_penalty(&self, k: usize, strike_frame: usize, lateral: f64) -> f32 {
        let (w, frames) = self.approach;
        if w == 0.0 || !in_last_frames(k, strike_frame, frames) {
            return 0.0;
        }
        w * lateral.abs() as f32
    }

    /// The squareness penalty at reference frame `k` of a task striking at
    /// `strike_frame`, the sole's prospective contact normal turned `yaw`
    /// radians from the kick ([`ImitationWeights::square`]): paid in the
    /// `square.1` frames up to and including the strike.
    pub fn square_penalty(&self, k: usize, strike_frame: usize, yaw: f64) -> f32 {
        let (w, frames) = self.square;
        if w == 0.0 || !in_last_frames(k, strike_frame, frames) {
            return 0.0;
        }
        w * yaw.abs() as f32
    }

    /// The centring penalty of a straight kick whose contact lies `lateral`
    /// m to the side of the ball's centre ([`ImitationWeights::centring`]).
    pub fn centring_penalty(&self, lateral: f64) -> f32 {
        self.centring * lateral.abs() as f32
    }

    /// The loft bonus of a launch at `elevation` radians ([`ImitationWeights::loft`]).
    pub fn loft_bonus(&self, elevation: f64) -> f32 {
        let (w, peak, width) = self.loft;
        if w == 0.0 || width <= 0.0 {
            return 0.0;
        }
        let d = elevation.to_degrees() as f32 - peak;
        w * (-d * d / (2.0 * width * width)).exp()
    }
}

impl Default for ImitationWeights {
    fn default() -> Self {
        ImitationWeights {
            pose: (0.5, 2.0),
            velocity: (0.1, 0.1),
            feet: (0.2, 40.0),
            root: (0.2, 40.0, 5.0),
            kick: (10.0, 6.0, 0.1),
            wrong_foot: 5.0,
            regularisers: [0.005, 0.002, 1e-4, 1e-5],
            fall: 10.0,
            max_tracking_rms: 0.5,
            rest_start_fraction: 0.7,
            late_start_fraction: 0.2,
            late_start_frames: 20,
            speed_limit: 1.0,
            stance_slip: 0.0,
            sidespin: 0.0,
            centring: 0.0,
            approach: (0.0, 5),
            square: (0.0, 5),
            loft: (0.0, 20.0, 8.0),
        }
    }
}

/// The term paid at the first right-foot contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum KickObjective {
    /// The prior's straight kick: [`ImitationWeights::kick`].
    Straight,
    /// `scale · r_η(y)` (`eq:objective`), the adaptable terminal response objective.
    Response {
        /// The continuation variable η.
        eta: Eta,
        /// The objective's fixed terms.
        fixed: FixedTerms,
        /// `λ`, the objective's weight against the fixed per-step terms.
        scale: f32,
    },
}

impl KickObjective {
    /// The reward of a right-foot first contact with response `y`.
    pub fn reward(&self, w: &ImitationWeights, y: &Response) -> f32 {
        match self {
            KickObjective::Straight => {
                w.kick.0 * (y.v_ball as f32).min(w.kick.1) / w.kick.1 * y.alignment as f32
                    - w.kick.2 * y.spin_total as f32
                    - w.sidespin * y.spin as f32
            }
            KickObjective::Response { eta, fixed, scale } => scale * fixed.reward(eta, y) as f32,
        }
    }
}

/// The reference's targets per frame, precomputed.
struct Targets {
    /// Feet (left, right) in the pelvis frame, per frame.
    feet: Vec<[Vector3<f64>; 2]>,
    /// Pelvis height per frame (the window start's feet on the ground).
    height: Vec<f64>,
    /// Per frame, whether each foot (left, right) stands in the reference:
    /// within [`STANCE_HEIGHT_M`] of the ground.
    stance: Vec<[bool; 2]>,
}

/// A reference foot this close to the ground (its height above the window
/// start's lowest foot, m) is a stance foot.
pub const STANCE_HEIGHT_M: f64 = 0.02;

/// A batch of kick environments under the imitation reward.
pub struct ImitationEnv {
    task: Arc<KickTask>,
    envs: Vec<KickEnv>,
    weights: ImitationWeights,
    objective: KickObjective,
    targets: Targets,
    rng: SplitMix64,
    context_range: f64,
    randomisation: Randomisation,
    /// Episodes that ended with a first right-foot contact, a left-foot one,
    /// none; falls; and the ball speeds of right-foot kicks (for reports).
    pub tally: Tally,
}

/// One environment's step: reward, end, whether it failed, the first contact
/// (right foot?, ball speed).
type StepOutcome = (f32, Option<Termination>, bool, Option<(bool, f64)>);

/// Counts for the training log.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// Episodes ended.
    pub episodes: u64,
    /// First contact by the right foot.
    pub right: u64,
    /// First contact by the left foot.
    pub left: u64,
    /// Falls or tracking failures.
    pub falls: u64,
    /// Sum of ball speeds of right-foot first contacts, m/s.
    pub right_speed_sum: f64,
}

/// Policy steps of standing after the return to the stance: 2 s. With 0.5 s
/// the prior learned to last until the episode ended and fell soon after on
/// the runtime, which keeps the policy running on the held pose; 2 s makes the
/// stand a balance the policy must hold, not a fall it may postpone.
pub const STAND_STEPS: usize = 100;

/// The kick task on the embedded reference with the table's PD gains (the
/// runtime's) on the robot's actuators: a window from 0.5 s before the
/// reference strike to 0.9 s after (the kicking foot back on the ground), a
/// 0.4 s return to the default stance ([`KickTask::return_to`]), then
/// [`STAND_STEPS`] standing in it.
pub fn default_task() -> Arc<KickTask> {
    task(ContactPreset::Legacy, ReferenceFeet::Retargeted)
}

/// [`default_task`] with the foot–ball contact set `contact` (`--contact`)
/// and the reference's feet `feet` (`--feet`).
pub fn task(contact: ContactPreset, feet: ReferenceFeet) -> Arc<KickTask> {
    task_at(contact, feet, crate::sim::Strike::Ours)
}

/// [`task`] with the kicks asked to strike at `strike` (`--strike`).
pub fn task_at(
    contact: ContactPreset,
    feet: ReferenceFeet,
    strike: crate::sim::Strike,
) -> Arc<KickTask> {
    task_from(&Motion::embedded_kick(), contact, feet, strike)
}

/// [`task`] on the reference motion `reference` (a G1 kick reference such as
/// `bk-train retarget` writes) instead of the embedded `kick_level2`.
pub fn task_from(
    reference: &Motion,
    contact: ContactPreset,
    feet: ReferenceFeet,
    strike: crate::sim::Strike,
) -> Arc<KickTask> {
    let stance = bk_shared::joints::DEFAULT_POSE.map(f64::from);
    let mut task = KickTask::new(
        Model::builtin_g1(),
        WorldConfig::default(),
        contact.ball_setup(),
        reference,
        0.5,
        0.9,
    )
    .return_to(&stance, RETURN_STEPS);
    if feet == ReferenceFeet::Planted {
        task = task.plant_feet(RETURN_STEPS, &stance);
    }
    task.stand_steps = STAND_STEPS;
    Arc::new(task.with_strike(strike))
}

/// The task whose reference the policy file `bytes` carries (contact set
/// `contact`): the planted-feet task if the file's reference is that task's
/// window, the retargeted one otherwise (also for a file without a reference
/// or one that does not parse). Where the ball goes and which way the kick
/// aims follow the reference, so a plant must place the ball by this task.
pub fn task_for_policy(bytes: &[u8], contact: ContactPreset) -> Arc<KickTask> {
    let planted = task(contact, ReferenceFeet::Planted);
    let matches = bk_shared::policy::PolicyView::parse(bytes)
        .ok()
        .and_then(|v| v.reference)
        .is_some_and(|(_, frames)| {
            let want = planted.window_reference().concat();
            frames.len() == want.len()
                && frames.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-5)
        });
    if matches {
        planted
    } else {
        task(contact, ReferenceFeet::Retargeted)
    }
}

/// Policy steps of the return to the stance after the kick window: 0.4 s.
pub const RETURN_STEPS: usize = 20;

impl ImitationEnv {
    /// `n` environments on `task`, contexts within ±`context_range` m, seeded,
    /// with the default domain randomisation.
    pub fn new(task: Arc<KickTask>, n: usize, seed: u64, context_range: f64) -> ImitationEnv {
        Self::with_randomisation(task, n, seed, context_range, Randomisation::default())
    }

    /// As [`ImitationEnv::new`] with the given randomisation ranges
    /// ([`Randomisation::off`]: the nominal robot).
    pub fn with_randomisation(
        task: Arc<KickTask>,
        n: usize,
        seed: u64,
        context_range: f64,
        randomisation: Randomisation,
    ) -> ImitationEnv {
        Self::with_settings(
            task,
            n,
            seed,
            context_range,
            randomisation,
            ImitationWeights::default(),
        )
    }

    /// As [`ImitationEnv::with_randomisation`] with the given reward weights
    /// (which also set the episodes' start mix).
    pub fn with_settings(
        task: Arc<KickTask>,
        n: usize,
        seed: u64,
        context_range: f64,
        randomisation: Randomisation,
        weights: ImitationWeights,
    ) -> ImitationEnv {
        let mut rng = SplitMix64::new(seed);
        let envs = (0..n)
            .map(|_| reset(&task, &mut rng, context_range, &weights, &randomisation))
            .collect();
        let targets = targets(&task);
        ImitationEnv {
            task,
            envs,
            weights,
            objective: KickObjective::Straight,
            targets,
            rng,
            context_range,
            randomisation,
            tally: Tally::default(),
        }
    }

    /// Pays `objective` at the first right-foot contact from now on.
    pub fn set_objective(&mut self, objective: KickObjective) {
        self.objective = objective;
    }

    /// The term paid at the first right-foot contact.
    pub fn objective(&self) -> &KickObjective {
        &self.objective
    }

    /// The environments.
    pub fn envs(&self) -> &[KickEnv] {
        &self.envs
    }
}

/// A reset: a context, at rest or with the reference's velocities, and this
/// episode's randomisation.
fn reset(
    task: &Arc<KickTask>,
    rng: &mut SplitMix64,
    range: f64,
    w: &ImitationWeights,
    randomisation: &Randomisation,
) -> KickEnv {
    let ctx = Context::sample(rng, range);
    let scale = if rng.uniform() < w.rest_start_fraction {
        0.0
    } else {
        1.0
    };
    let steps = task.episode_end() - task.window.0;
    let v = randomisation.sample(rng, task.model.bodies.len(), &task.ball, steps);
    let late = rng.uniform() < w.late_start_fraction;
    let frame = if late {
        let n = w.late_start_frames.max(1);
        task.window.1 - (rng.next_u64() % n as u64) as usize
    } else {
        task.window.0
    };
    // A late start keeps the reference's velocities (it starts mid-motion).
    let scale = if late { 1.0 } else { scale };
    KickEnv::reset_at(task.clone(), ctx, scale, v, frame)
}

fn targets(task: &KickTask) -> Targets {
    let model = &task.model;
    let frames = &task.motion.frames;
    let feet_frames = FEET.map(|name| model.frame(name).expect("the G1 has feet"));
    let mut feet = Vec::with_capacity(frames.len());
    let mut height = Vec::with_capacity(frames.len());
    let mut stance = Vec::with_capacity(frames.len());
    // Heights relative to the lowest foot of the window start's pose.
    let f0 = &frames[task.window.0];
    let base0 = f0.root_pose();
    let poses0 = model.body_poses(&base0, &model.q_from_table(&f0.q).expect("G1"));
    let ground = feet_frames
        .iter()
        .map(|f| (model.frame_pose(&poses0, f) * Point3::origin()).z)
        .fold(f64::INFINITY, f64::min);
    for f in frames {
        let base = f.root_pose();
        let poses = model.body_poses(&base, &model.q_from_table(&f.q).expect("G1"));
        let world = feet_frames.map(|f| model.frame_pose(&poses, f) * Point3::origin());
        feet.push(world.map(|p| base.inverse_transform_point(&p).coords));
        height.push(f.root_pos.z - ground);
        stance.push(world.map(|p| p.z - ground < STANCE_HEIGHT_M));
    }
    Targets {
        feet,
        height,
        stance,
    }
}

/// The reward of one step of `env` that took `action` after `prev_action`, and
/// whether the tracking failed.
#[allow(clippy::too_many_arguments)]
fn reward(
    env: &KickEnv,
    task: &KickTask,
    t: &Targets,
    w: &ImitationWeights,
    objective: &KickObjective,
    action: &[f32; ACTION_DIM],
    prev_action: &[f32; ACTION_DIM],
    impacts_before: usize,
) -> (f32, bool) {
    let k = task.reference_frame(env.frame);
    // Standing after the window: the held pose, at rest.
    let standing = env.frame > task.window.1;
    let f = &task.motion.frames[k];
    let q = env.world.joint_positions();
    let dq = env.world.joint_velocities();
    let mut e_q = 0.0f32;
    let mut e_v = 0.0f32;
    for j in 0..NUM_JOINTS {
        e_q += (q[j] - f.q[j] as f32).powi(2);
        let v_ref = if standing { 0.0 } else { f.dq[j] as f32 };
        e_v += (dq[j] - v_ref).powi(2);
    }
    let base = env.world.base_pose();
    let b = crate::sim::world::isometry(&base);
    let mut e_feet = 0.0f64;
    for (i, joint) in [5usize, 11].into_iter().enumerate() {
        let p = env.world.link_pose(joint).translation;
        let rel = b.inverse_transform_point(&Point3::new(p.x as f64, p.y as f64, p.z as f64));
        e_feet += (rel.coords - t.feet[k][i]).norm_squared();
    }
    let (h, tilt) = crate::sim::world::base_height_and_tilt(&base);
    let ref_tilt = {
        let up = f.root_rot * Vector3::z();
        up.z.clamp(-1.0, 1.0).acos() as f32
    };
    let e_h = (h as f64 - t.height[k]) as f32;
    let e_t = tilt - ref_tilt;
    let mut r = w.pose.0 * (-w.pose.1 * e_q).exp()
        + w.velocity.0 * (-w.velocity.1 * e_v).exp()
        + w.feet.0 * (-(w.feet.1 as f64) * e_feet).exp() as f32
        + w.root.0 * (-w.root.1 * e_h * e_h - w.root.2 * e_t * e_t).exp();
    if w.approach.0 != 0.0
        && impacts_before == 0
        && env.first_impact().is_none()
        && *objective == KickObjective::Straight
    {
        r -= w.approach_penalty(k, task.strike_frame, env.instep_lateral().unwrap_or(0.0));
    }
    if w.square.0 != 0.0
        && impacts_before == 0
        && env.first_impact().is_none()
        && *objective == KickObjective::Straight
    {
        r -= w.square_penalty(
            k,
            task.strike_frame,
            env.right_sole_normal_yaw().unwrap_or(0.0),
        );
    }
    // The first foot contact, if this step made it.
    if impacts_before == 0
        && let Some(resp) = env.response()
    {
        if resp.correct_foot {
            r += objective.reward(w, &resp) + w.loft_bonus(env.launch_elevation().unwrap_or(0.0));
            if *objective == KickObjective::Straight {
                r -= w.centring_penalty(env.lateral_offset().unwrap_or(0.0));
            }
        } else {
            r -= w.wrong_foot;
        }
    }
    let (_, omega) = env.world.base_velocity();
    let mut rate = 0.0f32;
    for j in 0..ACTION_DIM {
        rate += (action[j] - prev_action[j]).powi(2);
    }
    // What the actuators applied in the last physics step.
    let tau: f32 = env.world.applied_torques().iter().map(|t| t * t).sum();
    let dq2: f32 = dq.iter().map(|v| v * v).sum();
    let over = speed_over_limit(&dq);
    let slip = if w.stance_slip > 0.0 {
        // Left, then right, as the targets' feet.
        let feet = [Foot::Left, Foot::Right];
        stance_slip(
            std::array::from_fn(|i| env.world.foot_on_ground(feet[i]) || t.stance[k][i]),
            feet.map(|f| env.world.foot_velocity(f)),
        )
    } else {
        0.0
    };
    let [c_w, c_a, c_v, c_t] = w.regularisers;
    r -= c_w * omega.length_squared()
        + c_a * rate
        + c_v * dq2
        + c_t * tau
        + w.speed_limit * over
        + w.stance_slip * slip;
    let failed = (e_q / NUM_JOINTS as f32).sqrt() > w.max_tracking_rms;
    (r, failed)
}

/// The stance slip: the summed horizontal speed (m/s) of the feet that touch
/// the ground (`on[i]` for foot `i`, its velocity `v[i]`, world frame).
pub fn stance_slip(on: [bool; 2], v: [Vec3; 2]) -> f32 {
    on.iter()
        .zip(&v)
        .filter(|(on, _)| **on)
        .map(|(_, v)| (v.x * v.x + v.y * v.y).sqrt())
        .sum()
}

/// The soft joint-speed limit: per joint 0 below 90 % of its velocity limit,
/// rising linearly to 1 at the limit (and staying 1 past it), summed.
pub fn speed_over_limit(dq: &[f32; NUM_JOINTS]) -> f32 {
    dq.iter()
        .zip(&JOINTS)
        .map(|(v, j)| ((v.abs() / j.velocity_limit - 0.9) / 0.1).clamp(0.0, 1.0))
        .sum()
}

impl VecEnv for ImitationEnv {
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    fn act_dim(&self) -> usize {
        ACTION_DIM
    }

    fn observe(&self, out: &mut [f32]) {
        out.par_chunks_exact_mut(OBS_DIM)
            .zip(self.envs.par_iter())
            .for_each(|(o, e)| o.copy_from_slice(&e.noisy_observation()));
    }

    fn step(
        &mut self,
        actions: &[f32],
        rewards: &mut [f32],
        done: &mut [bool],
        timeout: &mut [bool],
    ) {
        let task = self.task.clone();
        let (t, w, objective) = (&self.targets, &self.weights, &self.objective);
        let results: Vec<StepOutcome> = self
            .envs
            .par_iter_mut()
            .zip(actions.par_chunks_exact(ACTION_DIM))
            .map(|(env, a)| {
                let a: [f32; ACTION_DIM] = a.try_into().expect("ACTION_DIM values");
                let prev = env.prev_action();
                let before = env.world.ball.as_ref().map_or(0, |b| b.impacts.len());
                let end = env.step(&a);
                if matches!(
                    end,
                    Some(Termination::NonFiniteAction | Termination::NonFiniteState)
                ) {
                    return (-w.fall, end, true, None);
                }
                let (r, failed) = reward(env, &task, t, w, objective, &a, &prev, before);
                let fell =
                    matches!(end, Some(Termination::Fall | Termination::JointSpeed)) || failed;
                let first = env.response().map(|x| (x.correct_foot, x.v_ball));
                let r = if fell { r - w.fall } else { r };
                let end = if failed && end.is_none() {
                    Some(Termination::Fall)
                } else {
                    end
                };
                (r, end, fell, first)
            })
            .collect();
        for (i, (r, end, fell, first)) in results.into_iter().enumerate() {
            rewards[i] = if r.is_finite() { r } else { -w.fall };
            done[i] = end.is_some();
            timeout[i] = matches!(end, Some(Termination::WindowEnd));
            if end.is_some() {
                self.tally.episodes += 1;
                self.tally.falls += fell as u64;
                match first {
                    Some((true, v)) => {
                        self.tally.right += 1;
                        self.tally.right_speed_sum += v;
                    }
                    Some((false, _)) => self.tally.left += 1,
                    None => {}
                }
                self.envs[i] = reset(
                    &self.task,
                    &mut self.rng,
                    self.context_range,
                    &self.weights,
                    &self.randomisation,
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kick_objectives_hand_computed() {
        let w = ImitationWeights::default();
        let y = Response::new(0.02, 12.0, 15.0, 3.0, 0.5, true);
        // Straight: 10 · min(3, 6)/6 · 0.5 − 0.1 · 15 = 2.5 − 1.5 = 1.0
        assert!((KickObjective::Straight.reward(&w, &y) - 1.0).abs() < 1e-6);
        // Response, η_0, λ = 10: bell(0.02; 0, 0.02) = e^-1, bell(12; 12, 3) = 1,
        // sat(15; 15) = 1 − e^-1, sat(3; 15) = 1 − e^-0.04.
        let e1 = (-1.0f64).exp();
        let r = e1 + 1.0 + (1.0 - e1) + (1.0 - (-0.04f64).exp());
        let o = KickObjective::Response {
            eta: Eta::initial(),
            fixed: FixedTerms::default(),
            scale: 10.0,
        };
        assert!((o.reward(&w, &y) as f64 - 10.0 * r).abs() < 1e-4);
        // The environment pays the objective it is given.
        let mut env = ImitationEnv::new(default_task(), 1, 1, 0.0);
        assert_eq!(env.objective(), &KickObjective::Straight);
        env.set_objective(o);
        assert_eq!(env.objective(), &o);
    }

    #[test]
    fn the_reference_stands_on_its_left_foot_through_the_kick() {
        let task = default_task();
        let t = targets(&task);
        assert_eq!(t.stance[task.window.0], [true, true]);
        assert_eq!(t.stance[task.strike_frame], [true, false]);
        assert!(t.stance[task.window.0..=task.window.1].iter().all(|s| s[0]));
    }

    #[test]
    fn the_straight_kick_term_hand_computed() {
        // ball 3 m/s (half the 6 m/s cap), alignment 0.8, |ω| 10, sidespin 4:
        // 10 · 0.5 · 0.8 − 0.1 · 10 = 3.0; with a sidespin penalty of 0.5 per
        // rad/s: 3.0 − 0.5 · 4 = 1.0
        let mut y = Response::new(0.05, 1.0, 4.0, 3.0, 0.8, true);
        y.spin_total = 10.0;
        let mut w = ImitationWeights::default();
        assert!((KickObjective::Straight.reward(&w, &y) - 3.0).abs() < 1e-5);
        w.sidespin = 0.5;
        assert!((KickObjective::Straight.reward(&w, &y) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn the_squareness_penalty_hand_computed() {
        // Off by default.
        let mut w = ImitationWeights::default();
        assert_eq!(w.square_penalty(64, 65, 0.2), 0.0);
        // 10 per rad over the 3 frames to the strike at 65: frames 63, 64, 65.
        w.square = (10.0, 3);
        assert!((w.square_penalty(65, 65, -0.15) - 1.5).abs() < 1e-6);
        assert!((w.square_penalty(63, 65, 0.15) - 1.5).abs() < 1e-6);
        assert_eq!(w.square_penalty(62, 65, 0.15), 0.0);
        assert_eq!(w.square_penalty(66, 65, 0.15), 0.0);
        // The yaw it is given: a sole pointing along (cos 10°, sin 10°) seen
        // against a kick along +y is 80° to its right, −1.396 rad.
        let x = Vector3::new(10f64.to_radians().cos(), 10f64.to_radians().sin(), 0.3);
        let yaw = crate::sim::env::foot_yaw(&x, &Vector3::y());
        assert!((yaw + 80f64.to_radians()).abs() < 1e-12, "{yaw}");
        // Wrapped into (−π, π]: along −x against a kick along −y+ε.
        let yaw = crate::sim::env::foot_yaw(&-Vector3::x(), &Vector3::new(0.01, -1.0, 0.0));
        assert!(
            (yaw + (90f64.to_radians() + 0.01f64.atan())).abs() < 1e-9,
            "{yaw}"
        );
    }

    #[test]
    fn the_centring_penalty_hand_computed() {
        // Off by default.
        let mut w = ImitationWeights::default();
        assert_eq!(w.centring_penalty(0.03), 0.0);
        // 100 per m: a contact 3 cm to either side costs 3.
        w.centring = 100.0;
        assert!((w.centring_penalty(0.03) - 3.0).abs() < 1e-5);
        assert!((w.centring_penalty(-0.03) - 3.0).abs() < 1e-5);
        // The offset it is given: a contact at the ball's back-right, 30°
        // round from the back of a ball of radius 0.11 m kicked along +x, lies
        // 0.11 · sin 30° = 5.5 cm to the right (−y); one kicked along +y, at
        // its back (−y), lies on the centre line.
        let back_right = Vector3::new(-0.11 * 30f64.to_radians().cos(), -0.055, 0.0);
        let lateral = crate::sim::env::lateral_offset(&back_right, &Vector3::x());
        assert!((lateral - 0.055).abs() < 1e-12);
        let back = Vector3::new(0.0, -0.11, -0.02);
        assert!(crate::sim::env::lateral_offset(&back, &Vector3::y()).abs() < 1e-12);
        // The approach's: 50 per m over the 3 frames up to the strike at 40,
        // an instep 2 cm to the side: 1 at frames 38, 39, 40; nothing at 37
        // or after the strike.
        w.approach = (50.0, 3);
        assert_eq!(w.approach_penalty(37, 40, 0.02), 0.0);
        for k in 38..=40 {
            assert!((w.approach_penalty(k, 40, -0.02) - 1.0).abs() < 1e-6);
        }
        assert_eq!(w.approach_penalty(41, 40, 0.02), 0.0);
        assert_eq!(
            ImitationWeights::default().approach_penalty(40, 40, 0.02),
            0.0
        );
    }

    #[test]
    fn the_loft_bonus_hand_computed() {
        // Off by default: nothing whatever the elevation.
        let mut w = ImitationWeights::default();
        assert_eq!(w.loft_bonus(0.4), 0.0);
        // Weight 5 peaking at 20° with width 8°: 5 at 20°; at 12° and 28°
        // (one width off) 5 e^-0.5 = 3.0327; at 0°, 5 e^-3.125 = 0.2197.
        w.loft = (5.0, 20.0, 8.0);
        assert!((w.loft_bonus(20f64.to_radians()) - 5.0).abs() < 1e-5);
        assert!((w.loft_bonus(12f64.to_radians()) - 3.0327).abs() < 1e-3);
        assert!((w.loft_bonus(28f64.to_radians()) - 3.0327).abs() < 1e-3);
        assert!((w.loft_bonus(0.0) - 0.2197).abs() < 1e-3);
    }

    #[test]
    fn the_stance_slip_hand_computed() {
        let v = [Vec3::new(0.3, -0.4, 2.0), Vec3::new(1.0, 0.0, -1.0)];
        // Only grounded feet count, and only their horizontal speed: 0.5 and 1.
        assert_eq!(stance_slip([false, false], v), 0.0);
        assert!((stance_slip([true, false], v) - 0.5).abs() < 1e-6);
        assert!((stance_slip([true, true], v) - 1.5).abs() < 1e-6);
        // Off by default: the earlier priors' reward is unchanged.
        assert_eq!(ImitationWeights::default().stance_slip, 0.0);
    }

    #[test]
    fn the_soft_speed_limit_hand_computed() {
        let mut dq = [0.0f32; NUM_JOINTS];
        assert_eq!(speed_over_limit(&dq), 0.0);
        dq[9] = -19.0; // right knee, limit 20: (0.95 − 0.9) / 0.1 = 0.5
        dq[22] = 40.0; // right elbow, limit 37: past it, 1
        dq[0] = 28.0; // left hip pitch, limit 32: 0.875 < 0.9, 0
        assert!((speed_over_limit(&dq) - 1.5).abs() < 1e-5);
    }

    #[test]
    fn the_reference_itself_earns_high_tracking_reward() {
        let task = default_task();
        let mut env = ImitationEnv::new(task.clone(), 2, 1, 0.0);
        let mut obs = vec![0.0; 2 * OBS_DIM];
        env.observe(&mut obs);
        assert!(obs.iter().all(|x| x.is_finite()));
        let (mut rew, mut done, mut to) = (vec![0.0; 2], vec![false; 2], vec![false; 2]);
        // zero residuals: the reference through PD for a few steps
        env.step(&[0.0; 2 * ACTION_DIM], &mut rew, &mut done, &mut to);
        let tracking_max = 0.5 + 0.1 + 0.2 + 0.2;
        assert!(
            rew[0] > 0.5 * tracking_max && rew[0] <= tracking_max + 1e-3,
            "{rew:?}"
        );
        // a wild action is punished by the regularisers and the tracking terms
        let mut env2 = ImitationEnv::new(task, 2, 1, 0.0);
        let wild: Vec<f32> = (0..2 * ACTION_DIM)
            .map(|i| if i % 2 == 0 { 4.0 } else { -4.0 })
            .collect();
        let mut rew2 = vec![0.0; 2];
        env2.step(&wild, &mut rew2, &mut done, &mut to);
        assert!(rew2[0] < rew[0], "{rew2:?} vs {rew:?}");
    }

    #[test]
    fn the_weights_a_run_gives_are_the_ones_its_reward_pays() {
        // The same episodes (seed) and actions; only the root term's weight
        // differs: w_r e^{..} with w_r 0.2 → 1.2 adds up to 1.0 per step.
        let task = default_task();
        let step = |weights: ImitationWeights| {
            let mut env =
                ImitationEnv::with_settings(task.clone(), 2, 1, 0.0, Randomisation::off(), weights);
            let (mut rew, mut done, mut to) = (vec![0.0; 2], vec![false; 2], vec![false; 2]);
            env.step(&[0.0; 2 * ACTION_DIM], &mut rew, &mut done, &mut to);
            rew
        };
        let base = step(ImitationWeights::default());
        let heavier = step(ImitationWeights {
            root: (1.2, 40.0, 5.0),
            ..ImitationWeights::default()
        });
        for (a, b) in base.iter().zip(&heavier) {
            let gain = b - a;
            assert!(gain > 0.3 && gain <= 1.0 + 1e-4, "{base:?} -> {heavier:?}");
        }
        // A JSON file names only what changes.
        let w: ImitationWeights = serde_json::from_str(r#"{"fall": 12.0}"#).unwrap();
        assert_eq!(w.fall, 12.0);
        assert_eq!(w.root, ImitationWeights::default().root);
        assert!(serde_json::from_str::<ImitationWeights>(r#"{"fal": 1}"#).is_err());
    }
}
