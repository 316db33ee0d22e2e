//! Ball flight after contact: the ball alone under gravity and aerodynamics
//! (`eq:ball-dynamics` without contact forces), integrated with classical RK4,
//! and the top-view figures of the paper's Fig. `fig:flight`: bow, heading
//! change and lateral error at a target plane.
//!
//! [`path`] follows the ball over the pitch to that plane: flights, the
//! bounces between them ([`bounce`]: restitution and sliding friction at the
//! contact point, the grip–slip model of R. Cross, "Grip-slip behavior of a
//! bouncing ball", Am. J. Phys. 70:1093, 2002, with the ball's own inertia
//! factor), and the roll once a hop is too small to matter.

use crate::ball::BallParams;
use crate::ball::aero::{AeroParams, V3};
use serde::{Deserialize, Serialize};

/// Standard gravity, m/s².
pub const G: f64 = 9.81;

/// Ball state: position, velocity, spin (world frame, z up).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallState {
    /// Centre position, m.
    pub p: V3,
    /// Velocity, m/s.
    pub v: V3,
    /// Angular velocity, rad/s.
    pub w: V3,
}

/// Settings of one flight integration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlightSettings {
    /// RK4 step, s.
    pub dt: f64,
    /// Gravity, m/s² (downwards).
    pub gravity: f64,
    /// Stop when the centre reaches this x (the target plane), m.
    pub target_x: f64,
    /// Stop when the centre comes down to this height (the ball lands), m.
    pub ground_z: f64,
    /// Give up after this long, s.
    pub max_time: f64,
    /// Keep a sample every this many steps.
    pub sample_every: usize,
}

impl Default for FlightSettings {
    fn default() -> Self {
        FlightSettings {
            dt: 1e-3,
            gravity: G,
            target_x: 20.0,
            ground_z: 0.11,
            max_time: 10.0,
            sample_every: 5,
        }
    }
}

/// The flight and its figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Flight {
    /// `[t, x, y, z]` samples, the last one at the end point.
    pub samples: Vec<[f64; 4]>,
    /// The state at the end point.
    pub end: BallState,
    /// Flight time to the end point, s.
    pub flight_time_s: f64,
    /// Largest top-view distance of the path from the chord start → end, m.
    pub bow_m: f64,
    /// Angle from the initial to the final horizontal velocity, degrees
    /// (positive: turned towards +y, left when looking along +x).
    pub heading_change_deg: f64,
    /// y at the end point (the target plane, or the landing point), m.
    pub lateral_m: f64,
    /// True if the ball reached the target plane (false: it landed first or timed out).
    pub reached_target: bool,
    /// Bounces on the way ([`path`]; 0 for [`fly`] and [`roll`]).
    #[serde(default)]
    pub bounces: usize,
    /// The part in the air before the first landing ([`path`] of a lofted
    /// ball; `None` for one launched along the ground, and for [`fly`] and
    /// [`roll`]): how much of the curve is in flight rather than rolling.
    #[serde(default)]
    pub carry: Option<Carry>,
}

/// The first flight of a path, launch to first landing (or to the target
/// plane if it gets there in the air): the paper's "curved flight"
/// (`sec:physical`) as distinct from the bounces and roll after it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Carry {
    /// Time in the air, s.
    pub time_s: f64,
    /// Top-view distance from the launch to the landing, m.
    pub distance_m: f64,
    /// Highest point of the ball's centre above the launch height, m.
    pub apex_m: f64,
    /// Top-view bow of the flight from its own chord, m.
    pub bow_m: f64,
    /// Heading change from the launch to the landing, degrees (positive
    /// towards +y, as [`Flight::heading_change_deg`]).
    pub heading_change_deg: f64,
}

impl Carry {
    /// The figures of one flight leg ([`fly`]) launched from `start`.
    pub fn of(leg: &Flight, start: &BallState) -> Carry {
        let (x0, y0) = (start.p[0], start.p[1]);
        Carry {
            time_s: leg.flight_time_s,
            distance_m: (leg.end.p[0] - x0).hypot(leg.end.p[1] - y0),
            apex_m: leg
                .samples
                .iter()
                .map(|p| p[3] - start.p[2])
                .fold(0.0, f64::max),
            bow_m: leg.bow_m,
            heading_change_deg: leg.heading_change_deg,
        }
    }
}

/// Time limit of a path over the pitch, s: a ball that rolls to a plane 20 m
/// ahead at a few m/s takes longer than the 10 s a flight is given.
pub const PATH_MAX_TIME_S: f64 = 30.0;

/// The ground the ball lands on: what [`bounce`] and [`path`] need.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ground {
    /// Normal coefficient of restitution of a bounce.
    pub restitution: f64,
    /// Coulomb friction between ball and ground while the contact point slides.
    pub friction: f64,
    /// A bounce leaving the ground slower than this (m/s upwards) ends the
    /// hopping: the ball rolls from there (0.3 m/s: a 5 mm hop).
    pub min_hop_mps: f64,
    /// Most bounces followed before the ball is taken to roll.
    pub max_bounces: usize,
}

impl Ground {
    /// A ground of this restitution and friction, with the hop and bounce
    /// limits above (0.3 m/s, 20 bounces). The G1 world's is
    /// [`crate::sim::BallSetup::ground`].
    pub const fn on(restitution: f64, friction: f64) -> Ground {
        Ground {
            restitution,
            friction,
            min_hop_mps: 0.3,
            max_bounces: 20,
        }
    }
}

fn add(a: V3, b: V3, s: f64) -> V3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// `d(state)/dt`.
fn derivative(ball: &BallParams, aero: &AeroParams, gravity: f64, s: &BallState) -> BallState {
    let f = aero.force(ball.radius, s.v, s.w);
    BallState {
        p: s.v,
        v: [
            f[0] / ball.mass,
            f[1] / ball.mass,
            f[2] / ball.mass - gravity,
        ],
        w: aero.spin_rate(s.w),
    }
}

/// One RK4 step of `dt`.
pub fn rk4_step(
    ball: &BallParams,
    aero: &AeroParams,
    gravity: f64,
    s: &BallState,
    dt: f64,
) -> BallState {
    let comb = |a: &BallState, d: &BallState, h: f64| BallState {
        p: add(a.p, d.p, h),
        v: add(a.v, d.v, h),
        w: add(a.w, d.w, h),
    };
    let k1 = derivative(ball, aero, gravity, s);
    let k2 = derivative(ball, aero, gravity, &comb(s, &k1, dt / 2.0));
    let k3 = derivative(ball, aero, gravity, &comb(s, &k2, dt / 2.0));
    let k4 = derivative(ball, aero, gravity, &comb(s, &k3, dt));
    let mix = |a: V3, b: V3, c: V3, d: V3| -> V3 {
        std::array::from_fn(|i| (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i]) / 6.0)
    };
    BallState {
        p: add(s.p, mix(k1.p, k2.p, k3.p, k4.p), dt),
        v: add(s.v, mix(k1.v, k2.v, k3.v, k4.v), dt),
        w: add(s.w, mix(k1.w, k2.w, k3.w, k4.w), dt),
    }
}

fn lerp(a: &BallState, b: &BallState, t: f64) -> BallState {
    let l = |x: V3, y: V3| -> V3 { std::array::from_fn(|i| x[i] + t * (y[i] - x[i])) };
    BallState {
        p: l(a.p, b.p),
        v: l(a.v, b.v),
        w: l(a.w, b.w),
    }
}

/// Integrates from `start` until the target plane, the ground or the time limit.
pub fn fly(
    ball: &BallParams,
    aero: &AeroParams,
    settings: &FlightSettings,
    start: BallState,
) -> Flight {
    let dt = settings.dt;
    let mut s = start;
    let mut t = 0.0;
    let mut samples = vec![[0.0, s.p[0], s.p[1], s.p[2]]];
    let mut step = 0usize;
    let mut reached = false;
    loop {
        let n = rk4_step(ball, aero, settings.gravity, &s, dt);
        step += 1;
        let crossed_target = n.p[0] >= settings.target_x && s.p[0] < settings.target_x;
        // Coming down through the ground height (a launch along the ground lands at once).
        let landed = n.p[2] < settings.ground_z && n.v[2] < 0.0;
        if crossed_target || landed {
            // Interpolate to the plane or the ground within the step.
            let frac = if crossed_target {
                (settings.target_x - s.p[0]) / (n.p[0] - s.p[0])
            } else {
                ((s.p[2] - settings.ground_z) / (s.p[2] - n.p[2])).max(0.0)
            };
            let frac = frac.clamp(0.0, 1.0);
            s = lerp(&s, &n, frac);
            t += frac * dt;
            reached = crossed_target;
            break;
        }
        s = n;
        t += dt;
        if step.is_multiple_of(settings.sample_every.max(1)) {
            samples.push([t, s.p[0], s.p[1], s.p[2]]);
        }
        if t >= settings.max_time || !s.p.iter().chain(&s.v).all(|x| x.is_finite()) {
            break;
        }
    }
    finish(samples, &start, s, t, reached)
}

/// A ball launched along the ground (no upward velocity): it rolls. Integrated
/// on the plane `z = ground_z` under the horizontal part of the aerodynamic
/// force ([`rolling_force`]: drag, and the Magnus force of a rolling ball's
/// spin, its rolling plus its sidespin, as the G1 world applies it) and
/// rolling resistance `c_rr m g` against the motion, until it reaches the target
/// plane, stops (below 0.05 m/s) or the time limit.
pub fn roll(
    ball: &BallParams,
    aero: &AeroParams,
    settings: &FlightSettings,
    start: BallState,
) -> Flight {
    let dt = settings.dt;
    let mut s = start;
    s.p[2] = settings.ground_z;
    s.v[2] = 0.0;
    let mut t = 0.0;
    let mut samples = vec![[0.0, s.p[0], s.p[1], s.p[2]]];
    let mut step = 0usize;
    let mut reached = false;
    loop {
        s.w = rolling_spin(ball, s.v, s.w[2]);
        let f = rolling_force(ball, aero, s.v, s.w[2]);
        let speed = s.v[0].hypot(s.v[1]);
        let rr = ball.rolling_resistance * ball.mass * settings.gravity;
        let mut a = [f[0] / ball.mass, f[1] / ball.mass, 0.0];
        if speed > 1e-9 {
            a[0] -= rr / ball.mass * s.v[0] / speed;
            a[1] -= rr / ball.mass * s.v[1] / speed;
        }
        let w_rate = aero.spin_rate(s.w);
        let n = BallState {
            p: [s.p[0] + s.v[0] * dt, s.p[1] + s.v[1] * dt, s.p[2]],
            v: [s.v[0] + a[0] * dt, s.v[1] + a[1] * dt, 0.0],
            w: add(s.w, w_rate, dt),
        };
        step += 1;
        if n.p[0] >= settings.target_x && s.p[0] < settings.target_x {
            let frac = ((settings.target_x - s.p[0]) / (n.p[0] - s.p[0])).clamp(0.0, 1.0);
            s = lerp(&s, &n, frac);
            t += frac * dt;
            reached = true;
            break;
        }
        s = n;
        t += dt;
        if step.is_multiple_of(settings.sample_every.max(1)) {
            samples.push([t, s.p[0], s.p[1], s.p[2]]);
        }
        if t >= settings.max_time
            || s.v[0].hypot(s.v[1]) < 0.05
            || !s.p.iter().all(|x| x.is_finite())
        {
            break;
        }
    }
    finish(samples, &start, s, t, reached)
}

/// The spin of a ball rolling with velocity `v` on the ground and sidespin
/// `w_z`: no slip at the contact point (`v + ω × (−r ẑ) = 0`, so
/// `ω_x = −v_y / r`, `ω_y = v_x / r`) and `w_z` about the vertical.
pub fn rolling_spin(ball: &BallParams, v: V3, w_z: f64) -> V3 {
    [-v[1] / ball.radius, v[0] / ball.radius, w_z]
}

/// The horizontal aerodynamic force on a ball rolling with velocity `v` and
/// sidespin `w_z` ([`rolling_spin`]): [`AeroParams::force`] of that spin, as
/// the G1 world applies it to its rolling ball, without its vertical part
/// (the ground takes it). Its spin parameter is ≈ 1 (the rolling), and the
/// sideways Magnus part is the sidespin's share `ω_z / |ω|` of the lift: a
/// rolling ball bends less than the same ball in the air.
pub fn rolling_force(ball: &BallParams, aero: &AeroParams, v: V3, w_z: f64) -> [f64; 2] {
    let v = [v[0], v[1], 0.0];
    let f = aero.force(ball.radius, v, rolling_spin(ball, v, w_z));
    [f[0], f[1]]
}

/// The flight ending in `end` at time `t`: the last sample and the figures.
fn finish(
    mut samples: Vec<[f64; 4]>,
    start: &BallState,
    end: BallState,
    t: f64,
    reached: bool,
) -> Flight {
    samples.push([t, end.p[0], end.p[1], end.p[2]]);
    let (bow_m, heading_change_deg) = bow_and_heading(&samples, start.v, end.v);
    Flight {
        samples,
        end,
        flight_time_s: t,
        bow_m,
        heading_change_deg,
        lateral_m: end.p[1],
        reached_target: reached,
        bounces: 0,
        carry: None,
    }
}

/// The ball `s` landing on `ground` (moving down, its lowest point on the
/// ground) as it leaves it: the normal velocity reversed and scaled by the
/// restitution, and a friction impulse at the contact point `−r ẑ` against its
/// sliding velocity `u = v_h + ω × (−r ẑ)`: `μ (1 + e) m |v_z|` at most, and no
/// more than ends the sliding (`m |u| k / (1 + k)` for `I = k m r²`, after
/// which the ball rolls off). The spin about the vertical has no lever arm
/// there and is kept. Cross (2002), Eqs. 1–4, with the slip ending in rolling.
pub fn bounce(ball: &BallParams, ground: &Ground, s: &BallState) -> BallState {
    let (m, r, k) = (ball.mass, ball.radius, ball.inertia_factor);
    let vz = s.v[2].min(0.0);
    // sliding velocity of the contact point (ω × (0, 0, −r) = (−r ω_y, r ω_x, 0))
    let u = [s.v[0] - r * s.w[1], s.v[1] + r * s.w[0]];
    let slip = u[0].hypot(u[1]);
    let normal_impulse = m * (1.0 + ground.restitution) * -vz;
    let stop = m * slip * k / (1.0 + k);
    let jt = (ground.friction * normal_impulse).min(stop);
    let j = if slip > 1e-12 {
        [-jt * u[0] / slip, -jt * u[1] / slip]
    } else {
        [0.0, 0.0]
    };
    let inertia = k * m * r * r;
    BallState {
        p: s.p,
        v: [
            s.v[0] + j[0] / m,
            s.v[1] + j[1] / m,
            -ground.restitution * vz,
        ],
        // (0, 0, −r) × (j_x, j_y, 0) = (r j_y, −r j_x, 0)
        w: [
            s.w[0] + r * j[1] / inertia,
            s.w[1] - r * j[0] / inertia,
            s.w[2],
        ],
    }
}

/// The ball's whole path from `start` over the pitch to the target plane:
/// it flies ([`fly`]) while it goes up, bounces ([`bounce`]) where it lands,
/// and rolls ([`roll`]) once a bounce leaves the ground slower than
/// `ground.min_hop_mps` (or launched along the ground, at once). The figures
/// are the whole path's: bow from its chord, heading change from the launch
/// velocity to the velocity at its end.
pub fn path(
    ball: &BallParams,
    aero: &AeroParams,
    settings: &FlightSettings,
    ground: &Ground,
    start: BallState,
) -> Flight {
    let mut samples: Vec<[f64; 4]> = Vec::new();
    let mut s = start;
    let mut t = 0.0;
    let mut bounces = 0;
    let mut carry = None;
    // each leg starts where the one before ended: its first sample is a repeat
    let append = |leg: &Flight, t0: f64, samples: &mut Vec<[f64; 4]>| {
        let skip = usize::from(!samples.is_empty());
        samples.extend(
            leg.samples
                .iter()
                .skip(skip)
                .map(|p| [t0 + p[0], p[1], p[2], p[3]]),
        );
    };
    let reached = loop {
        let remaining = FlightSettings {
            max_time: settings.max_time - t,
            ..*settings
        };
        if s.v[2] > ground.min_hop_mps && bounces <= ground.max_bounces {
            let leg = fly(ball, aero, &remaining, s);
            if bounces == 0 {
                carry = Some(Carry::of(&leg, &s));
            }
            append(&leg, t, &mut samples);
            t += leg.flight_time_s;
            s = leg.end;
            let landed = (s.p[2] - settings.ground_z).abs() < 1e-9 && s.v[2] < 0.0;
            if leg.reached_target || !landed || t >= settings.max_time {
                break leg.reached_target;
            }
            s = bounce(ball, ground, &s);
            bounces += 1;
        } else {
            let leg = roll(ball, aero, &remaining, s);
            append(&leg, t, &mut samples);
            t += leg.flight_time_s;
            s = leg.end;
            break leg.reached_target;
        }
    };
    // the last leg's samples end on the end point, which `finish` adds again
    samples.pop();
    let mut f = finish(samples, &start, s, t, reached);
    f.bounces = bounces;
    f.carry = carry;
    f
}

/// The top-view figures of a path of `[t, x, y, z]` samples: the bow (largest
/// distance from the chord first → last sample, m) and the heading change from
/// the velocity `v_start` to `v_end` (degrees, positive towards +y).
pub fn bow_and_heading(samples: &[[f64; 4]], v_start: V3, v_end: V3) -> (f64, f64) {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return (0.0, 0.0);
    };
    let (x0, y0) = (first[1], first[2]);
    let (x1, y1) = (last[1], last[2]);
    let chord = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
    let bow = if chord > 1e-12 {
        samples
            .iter()
            .map(|p| ((x1 - x0) * (p[2] - y0) - (y1 - y0) * (p[1] - x0)).abs() / chord)
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    let heading = |v: V3| v[1].atan2(v[0]);
    let mut turn = heading(v_end) - heading(v_start);
    while turn > std::f64::consts::PI {
        turn -= 2.0 * std::f64::consts::PI;
    }
    while turn < -std::f64::consts::PI {
        turn += 2.0 * std::f64::consts::PI;
    }
    (bow, turn.to_degrees())
}

/// A launch from the origin of the top view along +x at `speed` and `elevation`
/// (radians, about y), centre at height `height`, with spin `w`.
pub fn launch(speed: f64, elevation: f64, height: f64, w: V3) -> BallState {
    BallState {
        p: [0.0, 0.0, height],
        v: [speed * elevation.cos(), 0.0, speed * elevation.sin()],
        w,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ball::aero::{DragModel, LiftModel};

    #[test]
    fn a_rolling_ball_stops_where_rolling_resistance_says() {
        // No air (C_D = C_L = 0): v² = 2 c_rr g d, so from 3 m/s with c_rr 0.03
        // the ball stops after 3² / (2 · 0.03 · 9.81) = 15.29 m (minus the last
        // 0.05 m/s: 0.0042 m).
        let ball = BallParams::default();
        let aero = constant(0.0, 0.0);
        let settings = FlightSettings {
            target_x: 100.0,
            ..FlightSettings::default()
        };
        let f = roll(&ball, &aero, &settings, launch(3.0, 0.0, 0.11, [0.0; 3]));
        assert!((f.end.p[0] - 15.29).abs() < 0.02, "{}", f.end.p[0]);
        assert!(f.samples.iter().all(|p| (p[3] - 0.11).abs() < 1e-12));
        assert!(!f.reached_target);
        assert!(f.bow_m < 1e-9);
    }

    #[test]
    fn a_paths_carry_is_its_first_flight_hand_computed() {
        // No air: a launch at 10 m/s, 30° from the ground height lands after
        // t = 2 · 5 / 9.81 = 1.0194 s, 8.660 · t = 8.828 m on, 5² / (2 · 9.81)
        // = 1.274 m up, and a vacuum flight neither bows nor turns.
        let ball = BallParams::default();
        let aero = constant(0.0, 0.0);
        let settings = FlightSettings {
            target_x: 100.0,
            max_time: PATH_MAX_TIME_S,
            ..FlightSettings::default()
        };
        let ground = Ground::on(0.6, 0.5);
        let start = launch(10.0, 30f64.to_radians(), settings.ground_z, [0.0; 3]);
        let f = path(&ball, &aero, &settings, &ground, start);
        let c = f.carry.expect("a lofted ball flies first");
        assert!((c.time_s - 1.0194).abs() < 2e-3, "{c:?}");
        assert!((c.distance_m - 8.828).abs() < 0.01, "{c:?}");
        assert!((c.apex_m - 1.274).abs() < 0.01, "{c:?}");
        assert!(c.bow_m < 1e-9 && c.heading_change_deg.abs() < 1e-9, "{c:?}");
        assert!(
            f.bounces > 0 && f.end.p[0] > c.distance_m,
            "the path goes on"
        );
        // Launched along the ground, the ball has no carry.
        let rolled = path(
            &ball,
            &aero,
            &settings,
            &ground,
            launch(3.0, 0.0, 0.11, [0.0; 3]),
        );
        assert_eq!(rolled.carry, None);
    }

    #[test]
    fn a_bounce_hand_computed() {
        let ball = BallParams::default();
        let ground = Ground::on(0.6, 0.5);
        let r = ball.radius;
        // v = (5, 0, −3), no spin; e 0.6, μ 0.5, k 2/3: the normal impulse is
        // m (1 + 0.6) 3 = 4.8 m, friction allows 2.4 m, sliding stops at
        // m · 5 · (2/3) / (5/3) = 2 m: the ball leaves rolling with v_x 3,
        // v_z 1.8 and ω_y = 2 / (k r) = 3 / r.
        let s = BallState {
            p: [0.0, 0.0, r],
            v: [5.0, 0.0, -3.0],
            w: [0.0, 0.0, 10.0],
        };
        let b = bounce(&ball, &ground, &s);
        assert!((b.v[0] - 3.0).abs() < 1e-12 && b.v[1].abs() < 1e-12);
        assert!((b.v[2] - 1.8).abs() < 1e-12);
        assert!((b.w[1] - 3.0 / r).abs() < 1e-9 && b.w[0].abs() < 1e-12);
        assert_eq!(b.w[2], 10.0, "the sidespin has no lever arm on the ground");
        assert!((b.v[0] - r * b.w[1]).abs() < 1e-9, "it rolls off");
        // A flatter landing, v_z −1: friction (0.5 · 1.6 m = 0.8 m) ends first:
        // v_x 4.2, ω_y = 0.8 / (k r) = 1.2 / r, still sliding.
        let s = BallState {
            v: [5.0, 0.0, -1.0],
            w: [0.0; 3],
            ..s
        };
        let b = bounce(&ball, &ground, &s);
        assert!((b.v[0] - 4.2).abs() < 1e-12, "{:?}", b.v);
        assert!((b.w[1] - 1.2 / r).abs() < 1e-9);
        // Sideways: v_y −2 with topspin already rolling along x: only y slides.
        let s = BallState {
            v: [3.0, -2.0, -3.0],
            w: [0.0, 3.0 / r, 0.0],
            ..s
        };
        let b = bounce(&ball, &ground, &s);
        assert!((b.v[0] - 3.0).abs() < 1e-12);
        // sliding stops: 2 · 2/5 m = 0.8 m of impulse along +y
        assert!((b.v[1] + 1.2).abs() < 1e-12, "{:?}", b.v);
        assert!((b.v[1] + r * b.w[0]).abs() < 1e-9, "rolls along y as well");
    }

    #[test]
    fn a_path_over_the_pitch_hand_computed() {
        // No air: from v = (5, 0, 3) the ball hops with v_z 3, 1.8, 1.08,
        // 0.648, 0.3888 (each bounce × 0.6), then rolls (0.233 < 0.3 m/s). The
        // first bounce leaves it rolling at 3 m/s, so the later ones keep v_x:
        // hops 5 · 2 · 3 / g + 3 · 2 (1.8 + 1.08 + 0.648 + 0.3888) / g
        // = 5.4537 m, then the roll's 3² / (2 · 0.03 · g) = 15.2905 m.
        let ball = BallParams::default();
        let aero = constant(0.0, 0.0);
        let settings = FlightSettings {
            target_x: 100.0,
            ground_z: ball.radius,
            dt: 1e-4,
            max_time: 60.0,
            ..FlightSettings::default()
        };
        let start = BallState {
            p: [0.0, 0.0, ball.radius],
            v: [5.0, 0.0, 3.0],
            w: [0.0; 3],
        };
        let f = path(&ball, &aero, &settings, &Ground::on(0.6, 0.5), start);
        assert_eq!(f.bounces, 5);
        assert!(!f.reached_target);
        let x = 5.4537 + 15.2905;
        assert!((f.end.p[0] - x).abs() < 0.02, "{} vs {x}", f.end.p[0]);
        // time goes on, samples are in order and end at the end point
        assert!(f.samples.windows(2).all(|w| w[1][0] > w[0][0]));
        assert_eq!(f.samples.last().unwrap()[1], f.end.p[0]);
        // to a plane 3 m ahead: inside the first hop, one flight, no bounce
        let near = path(
            &ball,
            &aero,
            &FlightSettings {
                target_x: 3.0,
                ..settings
            },
            &Ground::on(0.6, 0.5),
            start,
        );
        assert!(near.reached_target && near.bounces == 0);
        let direct = fly(
            &ball,
            &aero,
            &FlightSettings {
                target_x: 3.0,
                ..settings
            },
            start,
        );
        assert_eq!(near.carry, Some(Carry::of(&direct, &start)));
        assert_eq!(
            Flight {
                carry: None,
                ..near
            },
            direct,
            "a path that ends in flight is that flight"
        );
    }

    #[test]
    fn a_rolling_balls_force_hand_computed() {
        // v = (7, 0), sidespin 6 rad/s, r 0.11: rolling spin 7 / 0.11 = 63.64
        // about y, |ω| = 63.92, S = 0.11 · 63.92 / 7 = 1.0044, C_L =
        // 0.385 · S^¼ = 0.38542; ½ρA = 0.022808; drag at Re 1.03e5 (C_D 0.47):
        // −0.022808 · 0.47 · 49 = −0.52527 N; sideways ½ρA C_L |v| ω_z v / |ω|
        // = 0.022808 · 0.38542 · 7 · 42 / 63.92 = 0.040432 N.
        let ball = BallParams::default();
        let aero = AeroParams::default();
        let w = rolling_spin(&ball, [7.0, 0.0, 0.0], 6.0);
        assert!((w[1] - 63.636_36).abs() < 1e-4 && w[0] == 0.0 && w[2] == 6.0);
        let f = rolling_force(&ball, &aero, [7.0, 0.0, 0.0], 6.0);
        assert!((f[0] + 0.525_27).abs() < 2e-4, "{f:?}");
        assert!((f[1] - 0.040_432).abs() < 2e-5, "{f:?}");
        // in the air the same sidespin alone: C_L(0.0943) = 0.2137, sideways
        // 0.022808 · 0.2137 · 7 · 42 / 6 = 0.2386 N, six times as much
        let air = aero.force(ball.radius, [7.0, 0.0, 0.0], [0.0, 0.0, 6.0]);
        assert!((air[1] - 0.2386).abs() < 1e-3, "{air:?}");
    }

    #[test]
    fn a_rolling_ball_curves_by_its_sidespin_alone() {
        // Whatever horizontal spin it was launched with, it rolls.
        let ball = BallParams::default();
        let aero = AeroParams::default();
        let settings = FlightSettings {
            target_x: 15.0,
            max_time: PATH_MAX_TIME_S,
            ..FlightSettings::default()
        };
        let side = roll(
            &ball,
            &aero,
            &settings,
            launch(7.0, 0.0, 0.11, [0.0, 0.0, 6.0]),
        );
        let topspin = roll(
            &ball,
            &aero,
            &settings,
            launch(7.0, 0.0, 0.11, [0.0, 30.0, 6.0]),
        );
        assert_eq!(side.samples, topspin.samples);
        assert!(side.heading_change_deg > 0.5, "{}", side.heading_change_deg);
        let clockwise = roll(
            &ball,
            &aero,
            &settings,
            launch(7.0, 0.0, 0.11, [0.0, 0.0, -6.0]),
        );
        assert!((clockwise.heading_change_deg + side.heading_change_deg).abs() < 1e-9);
        let straight = roll(&ball, &aero, &settings, launch(7.0, 0.0, 0.11, [0.0; 3]));
        assert!(straight.heading_change_deg.abs() < 1e-9 && straight.bow_m < 1e-9);
    }

    #[test]
    fn bow_and_heading_of_a_hand_made_path() {
        // chord (0,0) → (10,0); the middle sample 1 m off it
        let path = [
            [0.0, 0.0, 0.0, 0.1],
            [0.5, 5.0, 1.0, 0.1],
            [1.0, 10.0, 0.0, 0.1],
        ];
        let (bow, turn) = bow_and_heading(&path, [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]);
        assert!((bow - 1.0).abs() < 1e-12);
        assert!((turn - 45.0).abs() < 1e-12);
        assert_eq!(
            bow_and_heading(&[], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            (0.0, 0.0)
        );
    }

    fn constant(cd: f64, cl: f64) -> AeroParams {
        AeroParams {
            drag: DragModel::Constant(cd),
            lift: LiftModel::Constant(cl),
            spin_decay_per_s: 0.0,
            ..AeroParams::default()
        }
    }

    #[test]
    fn drag_only_matches_the_closed_form() {
        // 1-D quadratic drag, no gravity: x(t) = ln(1 + k v0 t) / k, k = ρ A C_D / (2 m).
        let ball = BallParams::default();
        let aero = constant(0.25, 0.0);
        let settings = FlightSettings {
            gravity: 0.0,
            target_x: 20.0,
            ground_z: -1.0,
            ..FlightSettings::default()
        };
        let f = fly(&ball, &aero, &settings, launch(20.0, 0.0, 0.0, [0.0; 3]));
        assert!(f.reached_target);
        let k = aero.rho * ball.area() * 0.25 / (2.0 * ball.mass);
        // time to reach x = 20: t = (e^{k x} − 1) / (k v0)
        let t_exact = ((k * 20.0).exp() - 1.0) / (k * 20.0);
        assert!(
            (f.flight_time_s - t_exact).abs() < 1e-6,
            "{} vs {t_exact}",
            f.flight_time_s
        );
        let v_exact = 20.0 / (1.0 + k * 20.0 * t_exact);
        assert!((f.end.v[0] - v_exact).abs() < 1e-6);
        assert!(f.bow_m < 1e-12 && f.heading_change_deg.abs() < 1e-12);
    }

    #[test]
    fn magnus_deflection_against_the_closed_form_and_an_independent_rk4() {
        // The notes' reference: m 0.43, r 0.11, ρ 1.2, v0 8.7 m/s, ω 11.55 rad/s
        // about +z, C_L 0.161, no drag, no gravity: y = κ x² / 2, κ = ρ A C_L / (2 m),
        // 3.83 cm at 3 m (to first order).
        let ball = BallParams::default();
        let aero = constant(0.0, 0.161);
        let s = FlightSettings {
            gravity: 0.0,
            target_x: 3.0,
            ground_z: -1.0,
            ..FlightSettings::default()
        };
        let f = fly(&ball, &aero, &s, launch(8.7, 0.0, 0.0, [0.0, 0.0, 11.55]));
        let kappa = aero.rho * ball.area() * 0.161 / (2.0 * ball.mass);
        let y_closed = kappa * 9.0 / 2.0;
        assert!(f.lateral_m > 0.0, "+z spin curves towards +y");
        assert!(
            (f.lateral_m - y_closed).abs() / y_closed < 0.01,
            "{} vs {y_closed}",
            f.lateral_m
        );
        assert!((f.lateral_m - 0.0383).abs() < 0.0005);

        // With drag and gravity, against a separately written RK4 at 10 µs.
        let aero = constant(0.25, 0.161);
        let s = FlightSettings {
            target_x: 5.0,
            ground_z: -10.0,
            ..FlightSettings::default()
        };
        let f = fly(&ball, &aero, &s, launch(8.7, 0.3, 0.11, [0.0, 0.0, 11.55]));
        let (m, r, rho) = (ball.mass, ball.radius, aero.rho);
        let q = 0.5 * rho * std::f64::consts::PI * r * r;
        let (mut p, mut v) = (
            [0.0, 0.0, 0.11f64],
            [8.7 * 0.3f64.cos(), 0.0, 8.7 * 0.3f64.sin()],
        );
        let w = [0.0, 0.0, 11.55f64];
        let acc = |v: [f64; 3]| {
            let sp = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let wv = [
                w[1] * v[2] - w[2] * v[1],
                w[2] * v[0] - w[0] * v[2],
                w[0] * v[1] - w[1] * v[0],
            ];
            std::array::from_fn::<f64, 3, _>(|i| {
                (-q * 0.25 * sp * v[i] + q * 0.161 * sp * wv[i] / 11.55) / m
                    - if i == 2 { G } else { 0.0 }
            })
        };
        let h = 1e-5;
        while p[0] < 5.0 {
            let k1v = acc(v);
            let k1p = v;
            let v2 = std::array::from_fn(|i| v[i] + 0.5 * h * k1v[i]);
            let k2v = acc(v2);
            let v3 = std::array::from_fn(|i| v[i] + 0.5 * h * k2v[i]);
            let k3v = acc(v3);
            let v4 = std::array::from_fn(|i| v[i] + h * k3v[i]);
            let k4v = acc(v4);
            for i in 0..3 {
                p[i] += h * (k1p[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]) / 6.0;
                v[i] += h * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]) / 6.0;
            }
        }
        assert!(
            (f.lateral_m - p[1]).abs() / p[1] < 0.01,
            "{} vs {}",
            f.lateral_m,
            p[1]
        );
        assert!(f.heading_change_deg > 0.0 && f.bow_m > 0.0);
    }

    #[test]
    fn bow_and_heading_of_a_circular_arc() {
        // A pure Magnus turn without drag or gravity is a circle of radius
        // R = 1/κ; over a chord of length c, bow = R − √(R² − c²/4).
        let ball = BallParams::default();
        let aero = constant(0.0, 0.3);
        let kappa = aero.rho * ball.area() * 0.3 / (2.0 * ball.mass);
        let s = FlightSettings {
            gravity: 0.0,
            target_x: 10.0,
            ground_z: -1.0,
            dt: 1e-4,
            sample_every: 1,
            ..FlightSettings::default()
        };
        let f = fly(&ball, &aero, &s, launch(10.0, 0.0, 0.0, [0.0, 0.0, 30.0]));
        let r = 1.0 / kappa;
        let (x, y) = (f.end.p[0], f.end.p[1]);
        let c = (x * x + y * y).sqrt();
        let bow = r - (r * r - c * c / 4.0).sqrt();
        assert!((f.bow_m - bow).abs() / bow < 1e-3, "{} vs {bow}", f.bow_m);
        // The heading turns by the arc angle 2·asin(c / 2R).
        let turn = (2.0 * (c / (2.0 * r)).asin()).to_degrees();
        assert!(
            (f.heading_change_deg - turn).abs() < 0.05,
            "{} vs {turn}",
            f.heading_change_deg
        );
    }

    #[test]
    fn a_ball_without_enough_speed_lands_before_the_target() {
        let f = fly(
            &BallParams::default(),
            &AeroParams::default(),
            &FlightSettings::default(),
            launch(8.0, 0.3, 0.11, [0.0; 3]),
        );
        assert!(!f.reached_target);
        assert!((f.end.p[2] - 0.11).abs() < 1e-9);
        assert!(f.end.p[0] > 3.0 && f.end.p[0] < 8.0, "{:?}", f.end.p);
    }
}
