//! Domain randomisation, as ASAP and unitree_rl_gym do it: per episode, the
//! ground's friction, the links' masses and the pelvis's and torso's centres of
//! mass, the drivers' gain and the motors' strength scales, action latency of
//! zero to one policy step, pushes, the ball's mass, radius and restitution; per policy
//! step, observation noise. Every range is in [`Randomisation`] (part of a
//! run's config), each can be switched off, and every draw comes from the
//! environment's seeded generator: same seed, same episodes.
//!
//! Default ranges and where they come from:
//!
//! | what | range | source |
//! |---|---|---|
//! | ground friction | 0.5–1.25 | ASAP `domain_rand_base.yaml` |
//! | link mass | ×0.9–1.1 per link | ASAP ×0.8–1.2 on the base; narrower here on all links |
//! | pelvis / torso CoM | ±2 cm per axis | ASAP ±10 cm; narrower (the kick is on one foot) |
//! | kp, kd | ×0.75–1.25 per joint | ASAP |
//! | motor strength | ×0.9–1.1 per joint | unitree_rl_gym / legged_gym `motor_strength` |
//! | action latency | 0–4 physics steps (0–20 ms, one policy step), uniform | ASAP 0–2 steps; a policy trained on 0 or 20 ms only learnt to rely on the 20 ms and fell without it |
//! | push | one base-velocity kick ≤ 0.3 m/s (horizontal) at a random step, in half the episodes | ASAP ≤ 1 m/s every 5–10 s |
//! | push window (off by default) | the policy steps a push falls in, e.g. 10–60: the swing, strike and follow-through | where rapier and MuJoCo part on the kicks (`bk-sim2sim --trace`) |
//! | ball mass, radius | 0.41–0.45 kg, 0.108–0.111 m | IFAB Law 2 (`../shared/data/kick-calibration`) |
//! | ball restitution | e₀ ± 0.05 | within the boot–ball COR spread of the calibration data |
//! | observation noise | uniform: q 0.01 rad, q̇ 0.5 rad/s, ω 0.2 rad/s, g 0.05, ball 1 cm / 0.1 m/s | ASAP's noise model (added before scaling), smaller |
//! | ground contact stiffness | natural frequency 100–240 Hz (rapier's static-contact softness) | our 240 Hz is stiffer than MuJoCo's default soft contact, in which the policies fell after the kick; below ~60 Hz the soles rock and the stand fails |
//! | solver iterations (off by default) | rapier substeps per 5 ms step, uniform in a range, e.g. 1–3 | the prior trained at 1 stood there and fell at 4 or 8 in rapier (3.2–3.6 s after release) and in MuJoCo |
//! | drive armature (off by default) | ×0.5–2 per joint, log-uniform, e.g. | the rotor inertia MuJoCo models of the G1 give (unitree_mujoco 0.01 kg·m² on every joint, ASAP's MJCF none) against ours (0.0036–0.025 kg·m² a motor, reflected) |
//! | start pose (rest starts) | each joint ±0.05 rad from the window's first pose, the drivers' targets on that pose | the gantry hands the policy the legs' sag under the soft start's gains: 0.06 rad (rapier), 0.08 rad (MuJoCo), `bk-sim2sim`'s hold gap |

use super::BallSetup;
use crate::rng::SplitMix64;
use bk_shared::joints::NUM_JOINTS;
use bk_shared::observation::{
    BALL_POS, BALL_VEL, BALL_VEL_SCALE, BASE_ANG_VEL, BASE_ANG_VEL_SCALE, JOINT_POS, JOINT_VEL,
    JOINT_VEL_SCALE, OBS_DIM, PROJECTED_GRAVITY,
};
use serde::{Deserialize, Serialize};

/// A closed interval to draw from uniformly.
pub type Range = (f64, f64);

/// The randomisation ranges; `None` switches a term off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Randomisation {
    /// Ground (sole) friction.
    pub ground_friction: Option<Range>,
    /// Scale on every link's mass (each link drawn on its own).
    pub link_mass_scale: Option<Range>,
    /// Offset of the pelvis's and torso's centres of mass per axis, m.
    pub com_offset: Option<f64>,
    /// Scale on the drivers' kp (per joint).
    pub kp_scale: Option<Range>,
    /// Scale on the drivers' kd (per joint).
    pub kd_scale: Option<Range>,
    /// Scale on the torque each motor gives (per joint).
    pub motor_strength: Option<Range>,
    /// Action latency: the physics steps (`WorldConfig::dt`, 5 ms) by
    /// which each new action is late, drawn per episode uniformly from
    /// this inclusive range ([`super::DECIMATION`] steps: one policy step).
    pub action_delay_steps: Option<(usize, usize)>,
    /// Push: fraction of episodes pushed once, largest horizontal base-velocity change, m/s.
    pub push: Option<(f64, f64)>,
    /// The policy steps (from the episode's start, inclusive) the push falls
    /// in; `None`: anywhere in the episode. E.g. `(10, 60)` from rest starts
    /// spans the swing, the strike (step ~25) and the follow-through, where
    /// the engines part.
    #[serde(default)]
    pub push_steps: Option<(usize, usize)>,
    /// Ball mass, kg.
    pub ball_mass: Option<Range>,
    /// Ball radius, m.
    pub ball_radius: Option<Range>,
    /// Offset on the contact's low-speed restitution e₀.
    pub ball_restitution_offset: Option<f64>,
    /// Observation noise amplitudes (uniform ±): q, q̇, ω, g, ball position, ball velocity.
    pub observation_noise: Option<[f64; 6]>,
    /// Rest starts: each joint this far (uniform ±, rad) from the start pose,
    /// with the drivers still targeting the pose (as the gantry hands the
    /// robot over, sagging under the soft start's gains).
    #[serde(default)]
    pub start_pose_noise: Option<f64>,
    /// Natural frequency of the ground contact, Hz (`WorldConfig::ground_contact_hz`).
    #[serde(default)]
    pub ground_contact_hz: Option<Range>,
    /// The physics engine's solver iterations (rapier's substeps of the 5 ms
    /// step, `WorldConfig::solver_iterations`), drawn per episode uniformly
    /// from this inclusive range: one iteration under-resolves contacts and
    /// joint limits, and a policy that leans on that falls on a stiffer,
    /// converged solver (MuJoCo's).
    #[serde(default)]
    pub solver_iterations: Option<(usize, usize)>,
    /// Rest starts set down on the support (left) sole alone, this fraction
    /// of them: the pelvis turned so that sole is flat, as a gantry that
    /// lowers the robot onto its support foot (the others on both feet,
    /// [`super::world::G1World::set_down_on_both_feet`]).
    #[serde(default)]
    pub support_set_down: Option<f64>,
    /// Rest starts dropped from this height, m (uniform): the lowest sole
    /// corner that far above the ground, the robot at rest.
    #[serde(default)]
    pub set_down_drop: Option<Range>,
    /// Episodes whose feet stand on point contacts, this fraction of them:
    /// four 5 mm spheres under each sole, hanging 5 mm below it, where the
    /// G1's published MJCF (ASAP's) puts its foot contacts — a narrower
    /// support than the box sole, which still meets the ball.
    #[serde(default)]
    pub point_feet: Option<f64>,
    /// Scale on each drive's armature (the motor's reflected rotor inertia,
    /// [`super::actuator::Drive::armature`]), per joint, drawn log-uniformly
    /// so that ×0.5–2 is as likely under 1 as over: the rotor inertia a
    /// MuJoCo model of the G1 has (unitree_mujoco's 0.01 on every joint, or
    /// none as published) is not ours (`None`, off: unwritten, so the files
    /// before it read and write the same).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub armature_scale: Option<Range>,
}

impl Default for Randomisation {
    fn default() -> Self {
        Randomisation {
            ground_friction: Some((0.5, 1.25)),
            link_mass_scale: Some((0.9, 1.1)),
            com_offset: Some(0.02),
            kp_scale: Some((0.75, 1.25)),
            kd_scale: Some((0.75, 1.25)),
            motor_strength: Some((0.9, 1.1)),
            action_delay_steps: Some((0, super::DECIMATION)),
            push: Some((0.5, 0.3)),
            push_steps: None,
            ball_mass: Some((0.41, 0.45)),
            ball_radius: Some((0.108, 0.111)),
            ball_restitution_offset: Some(0.05),
            observation_noise: Some([0.01, 0.5, 0.2, 0.05, 0.01, 0.1]),
            start_pose_noise: Some(0.05),
            ground_contact_hz: Some((100.0, 240.0)),
            solver_iterations: None,
            support_set_down: None,
            set_down_drop: None,
            point_feet: None,
            armature_scale: None,
        }
    }
}

impl Randomisation {
    /// Everything off: the nominal robot, ball and sensors.
    pub fn off() -> Randomisation {
        Randomisation {
            ground_friction: None,
            link_mass_scale: None,
            com_offset: None,
            kp_scale: None,
            kd_scale: None,
            motor_strength: None,
            action_delay_steps: None,
            push: None,
            push_steps: None,
            ball_mass: None,
            ball_radius: None,
            ball_restitution_offset: None,
            observation_noise: None,
            start_pose_noise: None,
            ground_contact_hz: None,
            solver_iterations: None,
            support_set_down: None,
            set_down_drop: None,
            point_feet: None,
            armature_scale: None,
        }
    }

    /// Every range's name as a file writes it, those left unwritten when off
    /// included (what a `--randomisation` file may name).
    pub fn names() -> Vec<String> {
        let every = Randomisation {
            armature_scale: Some((1.0, 1.0)),
            ..Randomisation::off()
        };
        match serde_json::to_value(every) {
            Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
            _ => Vec::new(),
        }
    }

    /// `off` for the nominal robot ([`Randomisation::off`]), `on` for any ranges.
    pub fn label(&self) -> &'static str {
        if *self == Randomisation::off() {
            "off"
        } else {
            "on"
        }
    }

    /// Draws one episode's variation for a robot of `links` bodies, a ball
    /// `ball` and episodes of `steps` policy steps.
    pub fn sample(
        &self,
        rng: &mut SplitMix64,
        links: usize,
        ball: &BallSetup,
        steps: usize,
    ) -> Variation {
        let mut u = |r: Option<Range>, nominal: f64| match r {
            Some((a, b)) => a + (b - a) * rng.uniform(),
            None => nominal,
        };
        let ground_friction = u(self.ground_friction, 1.0) as f32;
        let link_mass_scale = (0..links)
            .map(|_| u(self.link_mass_scale, 1.0) as f32)
            .collect();
        let c = self.com_offset.unwrap_or(0.0);
        let com = |u: &mut dyn FnMut(Option<Range>, f64) -> f64| {
            std::array::from_fn(|_| u(Some((-c, c)), 0.0) as f32)
        };
        let com_offset = [com(&mut u), com(&mut u)];
        let kp: [f32; NUM_JOINTS] = std::array::from_fn(|_| u(self.kp_scale, 1.0) as f32);
        let kd: [f32; NUM_JOINTS] = std::array::from_fn(|_| u(self.kd_scale, 1.0) as f32);
        let strength: [f32; NUM_JOINTS] =
            std::array::from_fn(|_| u(self.motor_strength, 1.0) as f32);
        let action_delay = match self.action_delay_steps {
            Some((a, b)) if b > a => {
                (a + (u(Some((0.0, (b - a + 1) as f64)), 0.0) as usize)).min(b)
            }
            Some((a, _)) => a,
            None => 0,
        };
        let push = match self.push {
            Some((fraction, max)) if u(Some((0.0, 1.0)), 0.0) < fraction => {
                let step = match self.push_steps {
                    // Uniform over the window's steps, inclusive, within the episode.
                    Some((a, b)) => {
                        let last = b.min(steps);
                        let first = a.min(last);
                        let n = (last - first + 1) as f64;
                        (first + u(Some((0.0, n)), 0.0) as usize).min(last)
                    }
                    None => (u(Some((0.0, steps as f64)), 0.0) as usize).min(steps),
                };
                let angle = u(Some((0.0, std::f64::consts::TAU)), 0.0);
                let speed = u(Some((0.0, max)), 0.0);
                Some((
                    step,
                    [(speed * angle.cos()) as f32, (speed * angle.sin()) as f32],
                ))
            }
            _ => None,
        };
        let mut ball = *ball;
        ball.ball.mass = u(self.ball_mass, ball.ball.mass);
        ball.ball.radius = u(self.ball_radius, ball.ball.radius);
        if let Some(e) = self.ball_restitution_offset {
            ball.contact.restitution =
                (ball.contact.restitution + u(Some((-e, e)), 0.0)).clamp(0.0, 1.0);
        }
        let noise_seed = rng.next_u64();
        // Drawn after everything else, and only when on: runs without these
        // draw what they drew before.
        let start_offset = match self.start_pose_noise {
            Some(a) => std::array::from_fn(|_| ((2.0 * rng.uniform() - 1.0) * a) as f32),
            None => [0.0; NUM_JOINTS],
        };
        let ground_contact_hz = self
            .ground_contact_hz
            .map(|(a, b)| (a + (b - a) * rng.uniform()) as f32);
        let solver_iterations = self.solver_iterations.map(|(a, b)| {
            let (a, b) = (a.max(1), b.max(a.max(1)));
            (a + (rng.uniform() * (b - a + 1) as f64) as usize).min(b)
        });
        // Drawn last, and only when on (earlier files draw as they did).
        let on_support_sole = self
            .support_set_down
            .is_some_and(|fraction| rng.uniform() < fraction);
        let drop_m = self
            .set_down_drop
            .map_or(0.0, |(a, b)| (a + (b - a) * rng.uniform()) as f32);
        let point_feet = self
            .point_feet
            .is_some_and(|fraction| rng.uniform() < fraction);
        // After that, and only when on.
        let armature = match self.armature_scale {
            Some((a, b)) if a > 0.0 && b > 0.0 => {
                let (la, lb) = (a.ln(), b.ln());
                std::array::from_fn(|_| (la + (lb - la) * rng.uniform()).exp() as f32)
            }
            _ => [1.0; NUM_JOINTS],
        };
        Variation {
            ground_friction,
            link_mass_scale,
            com_offset,
            kp,
            kd,
            strength,
            action_delay,
            push,
            ball,
            noise: self.observation_noise,
            noise_seed,
            start_offset,
            ground_contact_hz,
            solver_iterations,
            on_support_sole,
            drop_m,
            point_feet,
            armature,
        }
    }
}

/// One episode's draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Variation {
    /// Ground (sole) friction.
    pub ground_friction: f32,
    /// Scale on each model body's mass (model body order).
    pub link_mass_scale: Vec<f32>,
    /// Offsets of the pelvis's and the torso's centres of mass, m.
    pub com_offset: [[f32; 3]; 2],
    /// Per-joint kp scales.
    pub kp: [f32; NUM_JOINTS],
    /// Per-joint kd scales.
    pub kd: [f32; NUM_JOINTS],
    /// Per-joint motor strength.
    pub strength: [f32; NUM_JOINTS],
    /// Physics steps by which each new action is late (at most
    /// [`super::DECIMATION`]: one policy step).
    pub action_delay: usize,
    /// The push: at which policy step, the horizontal base-velocity change (m/s).
    pub push: Option<(usize, [f32; 2])>,
    /// The ball.
    pub ball: BallSetup,
    /// Observation noise amplitudes, if any.
    pub noise: Option<[f64; 6]>,
    /// Seed of the episode's observation noise.
    pub noise_seed: u64,
    /// A rest start's joint offsets from the start pose, rad (joint-table order).
    pub start_offset: [f32; NUM_JOINTS],
    /// The ground contact's natural frequency, Hz, if drawn (else the world's).
    pub ground_contact_hz: Option<f32>,
    /// The solver iterations, if drawn (else the world's).
    pub solver_iterations: Option<usize>,
    /// A rest start set down on the support (left) sole alone.
    pub on_support_sole: bool,
    /// A rest start's drop: the lowest sole corner this high, m.
    pub drop_m: f32,
    /// The feet stand on the four point contacts of [`super::world::POINT_FEET`].
    pub point_feet: bool,
    /// Per-joint scale on the drive's armature (1: the model's).
    pub armature: [f32; NUM_JOINTS],
}

impl Variation {
    /// The nominal robot: no variation at all.
    pub fn nominal(links: usize, ball: &BallSetup) -> Variation {
        Randomisation::off().sample(&mut SplitMix64::new(0), links, ball, 1)
    }

    /// Adds this episode's observation noise for one step to `obs` (an
    /// assembled observation: noise is scaled as its segment is), drawing from
    /// `rng`.
    pub fn add_noise(&self, rng: &mut SplitMix64, obs: &mut [f32; OBS_DIM]) {
        let Some([q, dq, w, g, bp, bv]) = self.noise else {
            return;
        };
        let mut add = |range: std::ops::Range<usize>, amp: f64, scale: f32| {
            for i in range {
                obs[i] += ((2.0 * rng.uniform() - 1.0) * amp) as f32 * scale;
            }
        };
        add(JOINT_POS, q, 1.0);
        add(JOINT_VEL, dq, JOINT_VEL_SCALE);
        add(BASE_ANG_VEL, w, BASE_ANG_VEL_SCALE);
        add(PROJECTED_GRAVITY, g, 1.0);
        add(BALL_POS, bp, 1.0);
        add(BALL_VEL, bv, BALL_VEL_SCALE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::DECIMATION;

    #[test]
    fn armature_scales_are_log_uniform_drawn_last_and_only_when_on() {
        let ball = BallSetup::default();
        let off = Randomisation::default();
        let on = Randomisation {
            armature_scale: Some((0.5, 2.0)),
            ..Randomisation::default()
        };
        let (mut under, mut n) = (0, 0);
        for seed in 0..200 {
            let a = off.sample(&mut SplitMix64::new(seed), 24, &ball, 100);
            let b = on.sample(&mut SplitMix64::new(seed), 24, &ball, 100);
            assert_eq!(a.armature, [1.0; NUM_JOINTS]);
            // Everything drawn before is the same draw.
            assert_eq!(
                Variation {
                    armature: [1.0; NUM_JOINTS],
                    ..b.clone()
                },
                a
            );
            for k in b.armature {
                assert!((0.5..=2.0).contains(&k), "{k}");
                under += usize::from(k < 1.0);
                n += 1;
            }
        }
        // ln 0.5 .. ln 2 is symmetric about 0: half the draws are under 1
        // (uniform on 0.5..2 would put a third there).
        let f = under as f64 / n as f64;
        assert!((0.45..0.55).contains(&f), "{f}");
        // unwritten when off: the files before it write the same bytes
        let json = serde_json::to_string(&off).unwrap();
        assert!(!json.contains("armature"), "{json}");
        assert!(Randomisation::names().contains(&"armature_scale".to_string()));
        let back: Randomisation =
            serde_json::from_str(&serde_json::to_string(&on).unwrap()).unwrap();
        assert_eq!(back, on);
    }

    #[test]
    fn the_set_down_draws_come_last_and_only_when_on() {
        let ball = BallSetup::default();
        let off = Randomisation::default();
        let on = Randomisation {
            support_set_down: Some(0.5),
            set_down_drop: Some((0.0, 0.02)),
            ..Randomisation::default()
        };
        let mut support = 0;
        for seed in 0..400 {
            let a = off.sample(&mut SplitMix64::new(seed), 24, &ball, 100);
            let b = on.sample(&mut SplitMix64::new(seed), 24, &ball, 100);
            assert!(!a.on_support_sole && a.drop_m == 0.0);
            // Everything drawn before is the same draw.
            assert_eq!(
                Variation {
                    on_support_sole: false,
                    drop_m: 0.0,
                    ..b.clone()
                },
                a
            );
            assert!(!b.point_feet);
            assert!((0.0..=0.02).contains(&b.drop_m));
            support += usize::from(b.on_support_sole);
        }
        assert!(
            (160..240).contains(&support),
            "{support} of 400 on the support sole"
        );
    }

    #[test]
    fn same_seed_same_draw_and_every_draw_inside_its_range() {
        let r = Randomisation::default();
        let ball = BallSetup::default();
        let a = r.sample(&mut SplitMix64::new(7), 24, &ball, 100);
        let b = r.sample(&mut SplitMix64::new(7), 24, &ball, 100);
        assert_eq!(a, b);
        let mut rng = SplitMix64::new(1);
        let mut delays = [0; DECIMATION + 1];
        let mut pushed = 0;
        for _ in 0..500 {
            let v = r.sample(&mut rng, 24, &ball, 100);
            assert!((0.5..=1.25).contains(&v.ground_friction));
            assert!(v.link_mass_scale.iter().all(|s| (0.9..=1.1).contains(s)));
            assert!(v.com_offset.iter().flatten().all(|c| c.abs() <= 0.02));
            assert!(v.kp.iter().chain(&v.kd).all(|s| (0.75..=1.25).contains(s)));
            assert!(v.strength.iter().all(|s| (0.9..=1.1).contains(s)));
            assert!((0.41..=0.45).contains(&v.ball.ball.mass));
            assert!((0.108..=0.111).contains(&v.ball.ball.radius));
            assert!((v.ball.contact.restitution - ball.contact.restitution).abs() <= 0.05);
            assert!(v.action_delay <= DECIMATION);
            assert!(v.start_offset.iter().all(|o| o.abs() <= 0.05));
            assert!(
                v.ground_contact_hz
                    .is_some_and(|f| (100.0..=240.0).contains(&f))
            );
            delays[v.action_delay] += 1;
            if let Some((step, dv)) = v.push {
                pushed += 1;
                assert!(step <= 100 && (dv[0].hypot(dv[1]) as f64) <= 0.3 + 1e-6);
            }
        }
        // each latency about as often (0–20 ms in 5 ms steps), about half pushed
        assert!(delays.iter().all(|n| (70..130).contains(n)), "{delays:?}");
        assert!((200..300).contains(&pushed), "{pushed}");
    }

    #[test]
    fn solver_iterations_cover_their_range_and_leave_the_other_draws_alone() {
        let ball = BallSetup::default();
        let mut r = Randomisation::default();
        let plain = r.sample(&mut SplitMix64::new(5), 24, &ball, 100);
        assert_eq!(plain.solver_iterations, None, "off by default");
        r.solver_iterations = Some((1, 3));
        let mut rng = SplitMix64::new(5);
        let first = r.sample(&mut rng, 24, &ball, 100);
        // drawn last: everything else is what the run without it drew
        assert_eq!(
            Variation {
                solver_iterations: None,
                ..first.clone()
            },
            plain
        );
        let mut seen = [0; 4];
        for _ in 0..300 {
            let n = r
                .sample(&mut rng, 24, &ball, 100)
                .solver_iterations
                .unwrap();
            assert!((1..=3).contains(&n), "{n}");
            seen[n] += 1;
        }
        assert!(seen[1..].iter().all(|k| (70..130).contains(k)), "{seen:?}");
        // a degenerate range is its value; zero iterations is not a solver
        r.solver_iterations = Some((0, 0));
        let v = r.sample(&mut SplitMix64::new(1), 24, &ball, 100);
        assert_eq!(v.solver_iterations, Some(1));
    }

    #[test]
    fn a_push_window_keeps_every_push_inside_it_and_reaches_both_ends() {
        let ball = BallSetup::default();
        let mut r = Randomisation::off();
        r.push = Some((1.0, 0.4));
        r.push_steps = Some((10, 13));
        let mut rng = SplitMix64::new(9);
        let mut seen = [0; 4];
        for _ in 0..400 {
            let (step, dv) = r
                .sample(&mut rng, 24, &ball, 100)
                .push
                .expect("every episode");
            assert!((10..=13).contains(&step), "{step}");
            assert!(dv[0].hypot(dv[1]) <= 0.4 + 1e-6);
            seen[step - 10] += 1;
        }
        // uniform over the four steps: 100 each on average
        assert!(seen.iter().all(|n| (70..130).contains(n)), "{seen:?}");
        // a window past the episode's end is cut to its last step
        r.push_steps = Some((150, 200));
        let v = r.sample(&mut SplitMix64::new(2), 24, &ball, 100);
        assert_eq!(v.push.map(|p| p.0), Some(100));
        // the window draws no extra number: the draws after the push match
        r.push_steps = None;
        let a = r.sample(&mut SplitMix64::new(4), 24, &ball, 100);
        r.push_steps = Some((0, 100));
        let b = r.sample(&mut SplitMix64::new(4), 24, &ball, 100);
        assert_eq!((a.ball, a.noise_seed), (b.ball, b.noise_seed));
    }

    #[test]
    fn off_is_the_nominal_robot() {
        assert_eq!(Randomisation::off().label(), "off");
        assert_eq!(Randomisation::default().label(), "on");
        let ball = BallSetup::default();
        let v = Variation::nominal(24, &ball);
        assert_eq!(v.ground_friction, 1.0);
        assert!(v.link_mass_scale.iter().all(|s| *s == 1.0));
        assert_eq!(v.com_offset, [[0.0; 3]; 2]);
        assert_eq!(
            (v.kp, v.kd, v.strength),
            ([1.0; NUM_JOINTS], [1.0; NUM_JOINTS], [1.0; NUM_JOINTS])
        );
        assert_eq!((v.action_delay, v.push), (0, None));
        assert_eq!(v.ball, ball);
        let mut o = [0.5f32; OBS_DIM];
        v.add_noise(&mut SplitMix64::new(3), &mut o);
        assert!(o.iter().all(|x| *x == 0.5), "no noise when off");
    }

    #[test]
    fn noise_is_scaled_like_its_segment() {
        let mut r = Randomisation::off();
        r.observation_noise = Some([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let v = r.sample(&mut SplitMix64::new(2), 24, &BallSetup::default(), 10);
        let mut o = [0.0f32; OBS_DIM];
        v.add_noise(&mut SplitMix64::new(9), &mut o);
        // q̇ noise ±1 rad/s, scaled by 0.05; nothing elsewhere.
        assert!(o[JOINT_VEL].iter().all(|x| x.abs() <= 0.05 + 1e-7));
        assert!(o[JOINT_VEL].iter().any(|x| x.abs() > 0.01));
        assert!(o[JOINT_POS].iter().all(|x| *x == 0.0));
    }
}
