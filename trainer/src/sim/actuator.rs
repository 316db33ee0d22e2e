//! The G1's actuators as its motor drivers run them: an explicit PD torque
//! computed every physics step from the newest command and the measured joint
//! state,
//!
//! ```text
//! τ = kp (q* − q) + kd (q̇* − q̇) + τ_ff,   clipped to ±τ_max(q̇, τ)
//! ```
//!
//! (the law of the drivers, of the paper's IsaacSim and of Isaac Gym in ASAP and
//! unitree_rl_gym), with the motors' published torque–speed envelope:
//!
//! ```text
//! τ_max = n · Y2                                   if τ q̇ < 0 (braking)
//!       = n · Y1                                   if |q̇| ≤ X1
//!       = n · Y1 · (X2' − |q̇|) / (X2' − X1), ≥ 0  otherwise
//! X2'   = min(X2, the URDF velocity limit)
//! ```
//!
//! further capped at the joint table's effort limit. `n` is the number of
//! motors driving the joint (2 for the ankles and the waist roll and pitch,
//! which two motors drive through a parallel linkage; taken as 2× in joint space).
//! The no-load speed is cut to the URDF's velocity limit, so no motor drives its
//! joint past that limit (gravity or an impact still can: training penalises
//! speeds above 90 % of the limit and ends an episode past it).
//!
//! Motor figures (Unitree's published actuator data as used by unitree_rl_lab's
//! `UnitreeActuatorCfg`: X1 the speed up to which full torque is available, X2
//! the no-load speed, Y1 / Y2 the peak torques with speed and torque in the same
//! / opposite direction, Fs / Fd static and viscous friction; armature the
//! reflected rotor inertia J_m (N₁N₂)² + J₁ N₂² + J₂ of the two-stage gearbox).
//! Friction and armature are per-DoF terms of the physics engine (rapier's
//! `frictions` / `damping` / `armature`, MuJoCo's `frictionloss` / `damping` /
//! `armature`): both are implicit there, which an explicit `Fs·tanh(q̇/0.01)` at
//! a 5 ms step would not be.

use bk_shared::joints::{JOINTS, NUM_JOINTS};

/// One Unitree motor type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorType {
    /// Unitree's name for it.
    pub name: &'static str,
    /// Speed up to which the peak torque is available (the curve's knee), rad/s.
    pub x1: f32,
    /// No-load speed, rad/s.
    pub x2: f32,
    /// Peak torque, torque and speed in the same direction, N·m.
    pub y1: f32,
    /// Peak torque, torque and speed in opposite directions, N·m.
    pub y2: f32,
    /// Static (Coulomb) friction, N·m.
    pub fs: f32,
    /// Viscous friction, N·m·s/rad.
    pub fd: f32,
    /// Reflected rotor inertia at the joint, kg·m².
    pub armature: f32,
}

/// Reflected inertia of a two-stage planetary gearbox: rotor, first and second
/// stage inertias `j` (kg·m²), stage ratios `n1`, `n2`.
pub const fn reflected_inertia(j: [f32; 3], n1: f32, n2: f32) -> f32 {
    j[0] * (n1 * n2) * (n1 * n2) + j[1] * n2 * n2 + j[2]
}

/// N7520-14.3: hip pitch and yaw, waist yaw.
pub const N7520_14: MotorType = MotorType {
    name: "N7520-14.3",
    x1: 22.63,
    x2: 35.52,
    y1: 71.0,
    y2: 83.3,
    fs: 1.6,
    fd: 0.16,
    armature: reflected_inertia([0.489e-4, 0.098e-4, 0.533e-4], 4.5, 1.0 + 48.0 / 22.0),
};

/// N7520-22.5: hip roll, knee.
pub const N7520_22: MotorType = MotorType {
    name: "N7520-22.5",
    x1: 14.5,
    x2: 22.7,
    y1: 111.0,
    y2: 131.0,
    fs: 2.4,
    fd: 0.24,
    armature: reflected_inertia([0.489e-4, 0.109e-4, 0.738e-4], 4.5, 5.0),
};

/// N5020-16: ankles and waist roll / pitch (two each, parallel), shoulders, elbows.
pub const N5020_16: MotorType = MotorType {
    name: "N5020-16",
    x1: 30.86,
    x2: 40.13,
    y1: 24.8,
    y2: 31.9,
    fs: 0.6,
    fd: 0.06,
    armature: reflected_inertia(
        [0.139e-4, 0.017e-4, 0.169e-4],
        1.0 + 46.0 / 18.0,
        1.0 + 56.0 / 16.0,
    ),
};

/// A joint's drive: its motor type, how many drive it, its limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDrive {
    /// The motor type.
    pub motor: MotorType,
    /// Motors driving the joint (2 through the ankles' and waist's linkages).
    pub count: f32,
    /// The joint table's effort limit, N·m.
    pub effort_limit: f32,
    /// The URDF's velocity limit, rad/s.
    pub velocity_limit: f32,
}

impl JointDrive {
    /// The largest torque the drive gives at joint speed `dq` in the direction
    /// of `tau` (the envelope above), N·m.
    pub fn torque_limit(&self, dq: f32, tau: f32) -> f32 {
        let m = &self.motor;
        if tau * dq < 0.0 {
            // Braking: the opposite-direction peak, no back-EMF falloff.
            return (self.count * m.y2).min(self.effort_limit);
        }
        let peak = self.count * m.y1;
        let x2 = m.x2.min(self.velocity_limit);
        let s = dq.abs();
        let available = if s <= m.x1 {
            peak
        } else if x2 > m.x1 {
            (peak * (x2 - s) / (x2 - m.x1)).max(0.0)
        } else {
            0.0
        };
        available.min(self.effort_limit)
    }

    /// The driver's torque for a command: the PD law clipped to the envelope.
    pub fn torque(&self, c: &MotorCommand, q: f32, dq: f32) -> f32 {
        let tau = c.kp * (c.q - q) + c.kd * (c.dq - dq) + c.tau_ff;
        if !tau.is_finite() {
            return 0.0;
        }
        let lim = self.torque_limit(dq, tau);
        tau.clamp(-lim, lim)
    }

    /// Reflected rotor inertia at the joint, kg·m².
    pub fn armature(&self) -> f32 {
        self.count * self.motor.armature
    }

    /// Static friction at the joint, N·m.
    pub fn static_friction(&self) -> f32 {
        self.count * self.motor.fs
    }

    /// Viscous friction at the joint, N·m·s/rad.
    pub fn viscous_friction(&self) -> f32 {
        self.count * self.motor.fd
    }
}

/// The drives of the 23 joints, joint-table order.
pub fn g1_drives() -> [JointDrive; NUM_JOINTS] {
    std::array::from_fn(|t| {
        let spec = &JOINTS[t];
        let n = spec.name;
        let (motor, count) =
            if n.contains("ankle") || n == "waist_roll_joint" || n == "waist_pitch_joint" {
                (N5020_16, 2.0)
            } else if n.contains("hip_roll") || n.contains("knee") {
                (N7520_22, 1.0)
            } else if n.contains("hip_") || n == "waist_yaw_joint" {
                (N7520_14, 1.0)
            } else {
                (N5020_16, 1.0)
            };
        JointDrive {
            motor,
            count,
            effort_limit: spec.effort_limit,
            velocity_limit: spec.velocity_limit,
        }
    })
}

/// What the driver of one joint is told: target angle and speed, gains,
/// feed-forward torque (the fields of a Unitree `MotorCmd_`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorCommand {
    /// Target angle, rad.
    pub q: f32,
    /// Target speed, rad/s.
    pub dq: f32,
    /// Stiffness, N·m/rad.
    pub kp: f32,
    /// Damping, N·m·s/rad.
    pub kd: f32,
    /// Feed-forward torque, N·m.
    pub tau_ff: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn armatures_hand_computed() {
        // 0.489e-4·(4.5·5)² + 0.109e-4·5² + 0.738e-4 = 0.024755… + 0.0002725 + 0.0000738
        assert!((N7520_22.armature - 0.025_101_925).abs() < 1e-7);
        assert!((N7520_14.armature - 0.010_177_52).abs() < 1e-7);
        assert!((N5020_16.armature - 0.003_609_725).abs() < 1e-7);
        let d = g1_drives();
        assert_eq!(d[4].count, 2.0); // left ankle pitch: two motors
        assert!((d[4].armature() - 2.0 * 0.003_609_725).abs() < 1e-7);
        assert_eq!(d[3].motor.name, "N7520-22.5"); // left knee
        assert_eq!(d[0].motor.name, "N7520-14.3"); // left hip pitch
        assert_eq!(d[22].motor.name, "N5020-16"); // right elbow
    }

    #[test]
    fn the_envelope_hand_computed() {
        let knee = g1_drives()[9];
        // At rest: Y1 = 111 (under the table's 139).
        assert_eq!(knee.torque_limit(0.0, 50.0), 111.0);
        // Braking: Y2 = 131.
        assert_eq!(knee.torque_limit(-5.0, 50.0), 131.0);
        // Past the knee point X1 = 14.5, towards X2' = min(22.7, 20) = 20:
        // 111 · (20 − 17) / (20 − 14.5) = 60.545…
        assert!((knee.torque_limit(17.0, 1.0) - 111.0 * 3.0 / 5.5).abs() < 1e-4);
        // No drive past the URDF velocity limit in the direction of motion.
        assert_eq!(knee.torque_limit(21.0, 1.0), 0.0);
        assert_eq!(knee.torque_limit(-21.0, -1.0), 0.0);
        // ... but full braking.
        assert_eq!(knee.torque_limit(21.0, -1.0), 131.0);
        // Elbow: Y1 24.8 < 25; Y2 31.9 capped at the table's 25.
        let elbow = g1_drives()[22];
        assert_eq!(elbow.torque_limit(1.0, 1.0), 24.8);
        assert_eq!(elbow.torque_limit(1.0, -1.0), 25.0);
        // Ankle: two 5020s, 49.6 under the table's 50.
        assert!((g1_drives()[10].torque_limit(0.0, 1.0) - 49.6).abs() < 1e-5);
    }

    #[test]
    fn the_pd_law_hand_computed() {
        let hip = g1_drives()[0];
        let c = MotorCommand {
            q: 0.5,
            dq: 1.0,
            kp: 100.0,
            kd: 2.5,
            tau_ff: 3.0,
        };
        // 100·(0.5 − 0.3) + 2.5·(1 − 2) + 3 = 20 − 2.5 + 3 = 20.5
        assert!((hip.torque(&c, 0.3, 2.0) - 20.5).abs() < 1e-5);
        // Saturated: 100·2 = 200 → the envelope's 71 at rest.
        let far = MotorCommand { q: 2.3, ..c };
        assert!((hip.torque(&far, 0.3, 0.0) - 71.0 - 0.0).abs() < 1e-4);
        // A non-finite command gives no torque.
        let bad = MotorCommand { q: f32::NAN, ..c };
        assert_eq!(hip.torque(&bad, 0.3, 0.0), 0.0);
    }
}
