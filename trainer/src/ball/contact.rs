//! The calibrated foot–ball impact, `F_c(x, a; ψ̂_c)` of `eq:ball-dynamics`.
//!
//! At 200 Hz a physics engine resolves a kick in one step, while a real contact
//! lasts 9–14 ms (Ball et al., ISBS, citing Tsaousidis & Zatsiorsky 1996 and
//! Nunome et al. 2006), so spin from the engine's friction alone is not
//! credible. The impact is therefore resolved explicitly, as one impulse at the
//! contact point, with the rigid-body oblique-impact model Cross uses for
//! bouncing balls (R. Cross, "Grip-slip behavior of a bouncing ball", Am. J.
//! Phys. 70:1093, 2002):
//!
//! - normal: `v_n' = −e_n v_n`, with `e_n = clamp(e_0 − e_slope · |v_n|, e_min, 1)`;
//! - tangential, at the contact point: the ball grips and the tangential
//!   velocity of the contact point reverses with the tangential coefficient of
//!   restitution, `v_t' = −e_t v_t` (`e_t = 0`: it leaves rolling; `e_t > 0`:
//!   overspin, as Cross measured), unless that needs more than the friction
//!   limit `|J_t| ≤ μ J_n`, in which case it slides (`|J_t| = μ J_n`);
//! - the foot receives the equal and opposite impulse at the same point.
//!
//! Effective masses include the ball's hollow-shell inertia and the foot's mass
//! and rotational inertia at the contact point.

use crate::ball::aero::V3;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The contact parameters ψ_c.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// Normal coefficient of restitution at low impact speed, `e_0`.
    pub restitution: f64,
    /// Its decrease per m/s of normal impact speed, `e_slope`.
    pub restitution_slope: f64,
    /// Its floor, `e_min`.
    pub restitution_min: f64,
    /// Foot–ball friction coefficient μ.
    pub friction: f64,
    /// Tangential coefficient of restitution `e_t` ∈ [−1, 1] of the contact point.
    pub tangential_restitution: f64,
}

impl Default for ContactParams {
    /// Uncalibrated starting values: e_0 0.7 falling 0.005 per m/s (≈ 0.55 at
    /// 30 m/s), floor 0.4, μ 0.5, e_t 0.1. `bk-train calibrate` fits them.
    fn default() -> Self {
        ContactParams {
            restitution: 0.7,
            restitution_slope: 0.005,
            restitution_min: 0.4,
            friction: 0.5,
            tangential_restitution: 0.1,
        }
    }
}

impl ContactParams {
    /// `e_n` at normal impact speed `speed` (≥ 0).
    pub fn normal_restitution(&self, speed: f64) -> f64 {
        (self.restitution - self.restitution_slope * speed).clamp(self.restitution_min, 1.0)
    }
}

/// One rigid body at the moment of impact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactBody {
    /// 1 / mass (0 for a body that cannot be moved, e.g. a kinematic foot).
    pub inv_mass: f64,
    /// Inverse inertia tensor in the world frame.
    pub inv_inertia: Matrix3<f64>,
    /// Centre of mass, world.
    pub com: Vector3<f64>,
    /// Linear velocity of the centre of mass.
    pub velocity: Vector3<f64>,
    /// Angular velocity.
    pub angular_velocity: Vector3<f64>,
}

impl ImpactBody {
    /// Velocity of the material point at `p`.
    pub fn point_velocity(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.angular_velocity.cross(&(p - self.com))
    }

    /// `1 / m_eff` along the unit direction `d` for an impulse at `p`:
    /// `1/m + d · ((I⁻¹ (r × d)) × r)`.
    pub fn inverse_effective_mass(&self, p: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
        let r = p - self.com;
        self.inv_mass + d.dot(&(self.inv_inertia * r.cross(d)).cross(&r))
    }

    /// Applies the impulse `j` at `p`.
    pub fn apply(&mut self, j: &Vector3<f64>, p: &Vector3<f64>) {
        self.velocity += j * self.inv_mass;
        self.angular_velocity += self.inv_inertia * (p - self.com).cross(j);
    }

    /// A sphere: mass, radius, inertia factor (I = factor · m r²).
    pub fn sphere(
        mass: f64,
        radius: f64,
        inertia_factor: f64,
        com: V3,
        velocity: V3,
        angular_velocity: V3,
    ) -> ImpactBody {
        ImpactBody {
            inv_mass: 1.0 / mass,
            inv_inertia: Matrix3::identity() / (inertia_factor * mass * radius * radius),
            com: com.into(),
            velocity: velocity.into(),
            angular_velocity: angular_velocity.into(),
        }
    }
}

/// What the impact did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactOutcome {
    /// The impulse on the ball (the foot got its opposite), N·s.
    pub impulse: Vector3<f64>,
    /// Normal impulse magnitude.
    pub normal_impulse: f64,
    /// Tangential impulse magnitude.
    pub tangential_impulse: f64,
    /// True if the contact slid (friction-limited) rather than gripped.
    pub slipped: bool,
    /// Normal approach speed at the contact point, m/s.
    pub approach_speed: f64,
}

/// Resolves the impact of `foot` on `ball` at world point `contact`, with unit
/// `normal` pointing from the foot into the ball. Returns `None` (and changes
/// nothing) if the bodies are not approaching there.
pub fn resolve(
    params: &ContactParams,
    ball: &mut ImpactBody,
    foot: &mut ImpactBody,
    contact: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> Option<ImpactOutcome> {
    let n = normal.try_normalize(1e-12)?;
    let u = ball.point_velocity(contact) - foot.point_velocity(contact);
    let un = u.dot(&n);
    if un >= 0.0 {
        return None;
    }
    let e_n = params.normal_restitution(-un);
    let w_n = ball.inverse_effective_mass(contact, &n) + foot.inverse_effective_mass(contact, &n);
    let j_n = -(1.0 + e_n) * un / w_n;
    let ut = u - n * un;
    let ut_norm = ut.norm();
    let (j_t, slipped, t) = if ut_norm > 1e-12 {
        let t = ut / ut_norm;
        let w_t =
            ball.inverse_effective_mass(contact, &t) + foot.inverse_effective_mass(contact, &t);
        let grip = (1.0 + params.tangential_restitution) * ut_norm / w_t;
        let limit = params.friction * j_n;
        if grip <= limit {
            (grip, false, t)
        } else {
            (limit, true, t)
        }
    } else {
        (0.0, false, Vector3::zeros())
    };
    let impulse = n * j_n - t * j_t;
    ball.apply(&impulse, contact);
    foot.apply(&(-impulse), contact);
    Some(ImpactOutcome {
        impulse,
        normal_impulse: j_n,
        tangential_impulse: j_t,
        slipped,
        approach_speed: -un,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinematic_foot(v: V3) -> ImpactBody {
        ImpactBody {
            inv_mass: 0.0,
            inv_inertia: Matrix3::zeros(),
            com: Vector3::new(-0.2, 0.0, 0.11),
            velocity: v.into(),
            angular_velocity: Vector3::zeros(),
        }
    }

    fn ball_at_rest() -> ImpactBody {
        ImpactBody::sphere(0.43, 0.11, 2.0 / 3.0, [0.0, 0.0, 0.11], [0.0; 3], [0.0; 3])
    }

    #[test]
    fn head_on_kick_with_an_immovable_foot() {
        // v_ball' = (1 + e) u for an infinitely heavy foot; e at 20 m/s = 0.7 − 0.1 = 0.6.
        let p = ContactParams::default();
        let mut ball = ball_at_rest();
        let mut foot = kinematic_foot([20.0, 0.0, 0.0]);
        let c = Vector3::new(-0.11, 0.0, 0.11);
        let out = resolve(&p, &mut ball, &mut foot, &c, &Vector3::x()).unwrap();
        assert!(
            (ball.velocity.x - 1.6 * 20.0).abs() < 1e-12,
            "{}",
            ball.velocity
        );
        assert!(ball.angular_velocity.norm() < 1e-12);
        assert!(!out.slipped && out.tangential_impulse == 0.0);
        assert_eq!(
            foot.velocity,
            Vector3::new(20.0, 0.0, 0.0),
            "a kinematic foot is unmoved"
        );
    }

    #[test]
    fn a_finite_foot_shares_momentum_like_a_1d_collision() {
        // 1 kg foot (point mass) at 15 m/s on a 0.43 kg ball, e = 0.7 − 0.075 = 0.625:
        // v_ball = m_f (1 + e) u / (m_f + m_b) = 1 · 1.625 · 15 / 1.43 = 17.045455
        let p = ContactParams::default();
        let mut ball = ball_at_rest();
        let mut foot = kinematic_foot([15.0, 0.0, 0.0]);
        foot.inv_mass = 1.0;
        let c = Vector3::new(-0.11, 0.0, 0.11);
        resolve(&p, &mut ball, &mut foot, &c, &Vector3::x()).unwrap();
        assert!(
            (ball.velocity.x - 17.045_455).abs() < 1e-5,
            "{}",
            ball.velocity
        );
        // momentum is conserved: 1 · 15 = 1 · v_f + 0.43 · v_b
        assert!((foot.velocity.x + 0.43 * ball.velocity.x - 15.0).abs() < 1e-9);
    }

    #[test]
    fn oblique_grip_gives_the_predicted_spin_direction_and_size() {
        // Immovable foot moving at 10 m/s, 20° off the normal (+x) towards +y.
        // u_n = −10 cos 20°, u_t = 10 sin 20° along −y relative to the ball
        // (the foot moves +y past the ball's contact point).
        // Grip: 1/m_t = (1/m)(1 + 1/α) = 2.5/m, J_t = (1 + e_t) |u_t| · 0.4 m.
        let p = ContactParams {
            friction: 2.0, // no slip
            ..ContactParams::default()
        };
        let th = 20f64.to_radians();
        let mut ball = ball_at_rest();
        let mut foot = kinematic_foot([10.0 * th.cos(), 10.0 * th.sin(), 0.0]);
        let c = Vector3::new(-0.11, 0.0, 0.11);
        let out = resolve(&p, &mut ball, &mut foot, &c, &Vector3::x()).unwrap();
        assert!(!out.slipped);
        let ut = 10.0 * th.sin();
        let jt = 1.1 * ut * 0.4 * 0.43;
        assert!((out.tangential_impulse - jt).abs() < 1e-12);
        // The ball is dragged towards +y: v_y = J_t / m = 0.44 u_t
        assert!(
            (ball.velocity.y - 0.44 * ut).abs() < 1e-12,
            "{}",
            ball.velocity
        );
        // Spin: r × J with r = −R x̂, J = +J_t ŷ → −R J_t ẑ; ω_z = −R J_t / I = −0.66 u_t / R
        assert!(
            (ball.angular_velocity.z + 0.66 * ut / 0.11).abs() < 1e-9,
            "{}",
            ball.angular_velocity
        );
        assert!(ball.angular_velocity.x.abs() < 1e-12 && ball.angular_velocity.y.abs() < 1e-12);
        // The contact point's tangential velocity relative to the foot reversed by e_t:
        let after = ball.point_velocity(&c) - foot.point_velocity(&c);
        assert!((after.y - (0.1 * ut)).abs() < 1e-9, "{}", after);
    }

    #[test]
    fn low_friction_slides_at_the_coulomb_limit() {
        let p = ContactParams {
            friction: 0.1,
            ..ContactParams::default()
        };
        let th = 40f64.to_radians();
        let mut ball = ball_at_rest();
        let mut foot = kinematic_foot([10.0 * th.cos(), 10.0 * th.sin(), 0.0]);
        let c = Vector3::new(-0.11, 0.0, 0.11);
        let out = resolve(&p, &mut ball, &mut foot, &c, &Vector3::x()).unwrap();
        assert!(out.slipped);
        assert!((out.tangential_impulse - 0.1 * out.normal_impulse).abs() < 1e-12);
    }

    #[test]
    fn separating_bodies_are_left_alone() {
        let p = ContactParams::default();
        let mut ball = ball_at_rest();
        let mut foot = kinematic_foot([-3.0, 0.0, 0.0]);
        let c = Vector3::new(-0.11, 0.0, 0.11);
        assert!(resolve(&p, &mut ball, &mut foot, &c, &Vector3::x()).is_none());
        assert_eq!(ball.velocity, Vector3::zeros());
    }

    #[test]
    fn a_drop_on_the_ground_returns_the_configured_restitution() {
        // Ground = immovable body; ball dropped at 4 m/s: e = 0.7 − 0.02 = 0.68.
        let p = ContactParams::default();
        let mut ball = ImpactBody::sphere(
            0.43,
            0.11,
            2.0 / 3.0,
            [0.0, 0.0, 0.11],
            [0.0, 0.0, -4.0],
            [0.0; 3],
        );
        let mut ground = kinematic_foot([0.0; 3]);
        ground.com = Vector3::zeros();
        let c = Vector3::new(0.0, 0.0, 0.0);
        resolve(&p, &mut ball, &mut ground, &c, &Vector3::z()).unwrap();
        assert!((ball.velocity.z / 4.0 - 0.68).abs() < 1e-12);
    }
}
