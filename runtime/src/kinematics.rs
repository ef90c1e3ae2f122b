//! Inverse kinematics of the compliant 3-RPR stage, with analytic first and second time
//! derivatives.
//!
//! Each chain `i` runs from a base joint `A_i` through the first hinge (length `l1`), the
//! flexible link (length `L`) and the second hinge (length `l2`) to a platform joint `P_i`.
//! The first hinge is a revolute joint (angle `α_i + β_i`) plus a prismatic one (extension
//! `u_i`), so loop closure reads
//!
//! ```text
//! P_i = A_i + (u_i + l1 + L + l2) · e_i,    e_i = (cos(α_i + β_i), sin(α_i + β_i)).
//! ```
//!
//! This is the corrected form of the paper's (5.1) (`docs/errata.md` §5.1: the printed one sets a
//! length equal to a sum of squares and has a cosine where a sine belongs).
//!
//! **Geometry** ([`StageGeometry`]; the paper omits the radii, so this is flexdyn's documented
//! default, `docs/errata.md` §"Choices the paper leaves open"): `A_i = (C1, C2) + R_b (cos θ_i, sin θ_i)`, θ_i = 90°, 210°, 330°, R_b = 0.08 m;
//! `P_i = (x_p, y_p) + r_p (cos(θ_i + θ_p), sin(θ_i + θ_p))` with `r_p = R_b − (l1 + L + l2)`,
//! so that at the home pose `(C1, C2, 0)` every leg is at its rest length and `u_i = 0`.
//!
//! **Derivatives.** With `d = P_i − A_i = s e`, `n = (−sin, cos)` the normal, φ = α + β:
//!
//! ```text
//! ḋ = ṗ + θ̇ J ρ,                 d̈ = p̈ + θ̈ J ρ − θ̇² ρ,     ρ = P_i − p, J = rotation by 90°
//! u̇ = e·ḋ,                        β̇ = n·ḋ / s,
//! ü = e·d̈ + s β̇²,                 β̈ = (n·d̈ − 2 u̇ β̇) / s.
//! ```
//!
//! For θ = const these are the paper's (5.2), `u̇ = cos φ ẋ_p + sin φ ẏ_p`, and the corrected
//! (5.3), `β̇ = (−sin φ ẋ_p + cos φ ẏ_p)/(u + l1 + L + l2)` — the printed (5.3) has a minus
//! sign in the denominator and omits `l2` (docs/errata.md §5.3); see [`fixed_orientation_rates`].

use nalgebra::Vector2;
use std::f64::consts::PI;

/// Why the inverse kinematics could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// A geometry parameter is outside its valid range.
    #[error("stage geometry parameter {name} = {value} is invalid: it must be {range}")]
    InvalidGeometry {
        /// The field's name, e.g. `base_radius`.
        name: &'static str,
        /// The offending value (SI units).
        value: f64,
        /// The valid range, in words.
        range: &'static str,
    },
    /// A pose, rate or acceleration component is NaN or infinite.
    #[error("{what} = {value} is not finite; poses and their derivatives must be finite")]
    NonFinite {
        /// Which input, e.g. `platform rate ẏ_p`.
        what: &'static str,
        /// The value found.
        value: f64,
    },
    /// A leg's length vanishes, so its direction (and β) is undefined.
    #[error(
        "chain {chain}: the leg from base joint to platform joint has length {length:e} m \
         (below {minimum:e} m), so its direction is undefined; the pose is singular"
    )]
    DegenerateLeg {
        /// Chain number, 1 to 3 as in the paper.
        chain: usize,
        /// The leg length |P_i − A_i| found, metres.
        length: f64,
        /// The smallest accepted length, metres.
        minimum: f64,
    },
}

/// A platform pose: position of its centre (m) and orientation θ_p (rad).
///
/// The same type carries rates (m/s, rad/s) and accelerations (m/s², rad/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// x_p.
    pub x: f64,
    /// y_p.
    pub y: f64,
    /// θ_p.
    pub theta: f64,
}

impl Pose {
    /// A pose (or rate, or acceleration) from its three components.
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    fn check(&self, names: [&'static str; 3]) -> Result<(), KinematicsError> {
        for (what, value) in names.into_iter().zip([self.x, self.y, self.theta]) {
            if !value.is_finite() {
                return Err(KinematicsError::NonFinite { what, value });
            }
        }
        Ok(())
    }
}

/// A platform pose with its first and second time derivatives at one instant: what a
/// trajectory provides and the inverse kinematics consumes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlatformMotion {
    /// (x_p, y_p, θ_p).
    pub pose: Pose,
    /// (ẋ_p, ẏ_p, θ̇_p).
    pub rate: Pose,
    /// (ẍ_p, ÿ_p, θ̈_p).
    pub accel: Pose,
}

impl PlatformMotion {
    /// A platform at rest at `pose`.
    pub fn at_rest(pose: Pose) -> Self {
        Self {
            pose,
            rate: Pose::default(),
            accel: Pose::default(),
        }
    }

    #[inline]
    fn check(&self) -> Result<(), KinematicsError> {
        // The common case, without walking the names: a sum times zero is zero exactly when
        // every term is finite (an overflowing sum of finite terms takes the slow path, which
        // then finds nothing).
        let (p, r, a) = (&self.pose, &self.rate, &self.accel);
        let sum = ((p.x + p.y) + (p.theta + r.x)) + ((r.y + r.theta) + (a.x + a.y)) + a.theta;
        if sum * 0.0 == 0.0 {
            return Ok(());
        }
        self.pose
            .check(["platform x_p", "platform y_p", "platform θ_p"])?;
        self.rate.check([
            "platform rate ẋ_p",
            "platform rate ẏ_p",
            "platform rate θ̇_p",
        ])?;
        self.accel.check([
            "platform acceleration ẍ_p",
            "platform acceleration ÿ_p",
            "platform acceleration θ̈_p",
        ])
    }
}

/// The geometry of the 3-RPR stage. All lengths in metres, angles in radians.
///
/// `Default` is flexdyn's documented choice, since the paper gives neither radius
/// (`docs/errata.md` §"Choices the paper leaves open"): base centre (C1, C2) = (0.039, 0.041) m,
/// R_b = 0.08 m, θ_i = 90°, 210°, 330°, l1 = l2 = 6 mm (the hinge length), L = 0.05249 m (Table 1); the platform radius follows as
/// `r_p = R_b − (l1 + L + l2)` = 0.01551 m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageGeometry {
    /// Centre of the base joint circle (C1, C2), also the home position of the platform.
    pub base_center: [f64; 2],
    /// Radius R_b of the base joint circle, > 0.
    pub base_radius: f64,
    /// Angular positions θ_i of the base joints (and, at θ_p = 0, of the platform joints).
    pub joint_angles: [f64; 3],
    /// Length l1 of the first (2-DOF) hinge, ≥ 0.
    pub l1: f64,
    /// Length L of the flexible link, > 0.
    pub link_length: f64,
    /// Length l2 of the second (revolute) hinge, ≥ 0.
    pub l2: f64,
}

impl Default for StageGeometry {
    fn default() -> Self {
        Self {
            base_center: [0.039, 0.041],
            base_radius: 0.08,
            joint_angles: [PI / 2.0, 7.0 * PI / 6.0, 11.0 * PI / 6.0],
            l1: 6e-3,
            link_length: 0.05249,
            l2: 6e-3,
        }
    }
}

impl StageGeometry {
    /// Checks every field; `r_p = R_b − (l1 + L + l2)` must be positive too.
    pub fn validate(&self) -> Result<(), KinematicsError> {
        let bad = |name, value, range| Err(KinematicsError::InvalidGeometry { name, value, range });
        for (name, value) in [
            ("base_center[0] (C1)", self.base_center[0]),
            ("base_center[1] (C2)", self.base_center[1]),
        ] {
            if !value.is_finite() {
                return bad(name, value, "finite");
            }
        }
        for (name, value) in [
            ("joint_angles[0]", self.joint_angles[0]),
            ("joint_angles[1]", self.joint_angles[1]),
            ("joint_angles[2]", self.joint_angles[2]),
        ] {
            if !value.is_finite() {
                return bad(name, value, "finite");
            }
        }
        for (name, value, positive) in [
            ("base_radius", self.base_radius, true),
            ("link_length", self.link_length, true),
            ("l1", self.l1, false),
            ("l2", self.l2, false),
        ] {
            let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
            if !ok {
                return bad(
                    name,
                    value,
                    if positive {
                        "finite and > 0"
                    } else {
                        "finite and ≥ 0"
                    },
                );
            }
        }
        let rp = self.platform_radius();
        if rp <= 0.0 {
            return bad(
                "base_radius",
                self.base_radius,
                "greater than l1 + link_length + l2, so that the platform radius is positive",
            );
        }
        Ok(())
    }

    /// Rest length of a leg, `l1 + L + l2`: the leg length at which `u = 0`.
    pub fn rest_length(&self) -> f64 {
        self.l1 + self.link_length + self.l2
    }

    /// Platform joint radius `r_p = R_b − (l1 + L + l2)`.
    pub fn platform_radius(&self) -> f64 {
        self.base_radius - self.rest_length()
    }

    /// The home pose (C1, C2, 0), where every leg is at rest length.
    pub fn home(&self) -> Pose {
        Pose::new(self.base_center[0], self.base_center[1], 0.0)
    }

    /// Base joint `A_i` of chain `i` (0-based: index 0 is the paper's chain 1).
    fn base_joint(&self, i: usize) -> Vector2<f64> {
        let a = self.joint_angles[i];
        Vector2::new(self.base_center[0], self.base_center[1])
            + self.base_radius * Vector2::new(a.cos(), a.sin())
    }

    /// Vector from the platform centre to platform joint `P_i`, at orientation θ_p.
    fn platform_arm(&self, i: usize, theta: f64) -> Vector2<f64> {
        let a = self.joint_angles[i] + theta;
        self.platform_radius() * Vector2::new(a.cos(), a.sin())
    }

    /// Base joints `A_1, A_2, A_3`.
    pub fn base_joints(&self) -> [Vector2<f64>; 3] {
        [0, 1, 2].map(|i| self.base_joint(i))
    }

    /// Platform joints `P_1, P_2, P_3` at a pose.
    pub fn platform_joints(&self, pose: &Pose) -> [Vector2<f64>; 3] {
        let c = Vector2::new(pose.x, pose.y);
        [0, 1, 2].map(|i| c + self.platform_arm(i, pose.theta))
    }
}

/// One chain's prescribed motion at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainState {
    /// Prismatic extension of the first hinge `u_i = |P_i − A_i| − (l1 + L + l2)`, m.
    pub u: f64,
    /// u̇_i, m/s.
    pub u_dot: f64,
    /// ü_i, m/s².
    pub u_ddot: f64,
    /// Rotation of the leg from its start direction, β_i, rad, in (−π, π].
    pub beta: f64,
    /// β̇_i, rad/s.
    pub beta_dot: f64,
    /// β̈_i, rad/s².
    pub beta_ddot: f64,
    /// The fixed offset α_i, rad: the leg's direction at the start pose.
    pub alpha: f64,
    /// Leg length `|P_i − A_i| = u_i + l1 + L + l2`, m.
    pub leg_length: f64,
    /// Unit direction `e_i = (cos(α_i + β_i), sin(α_i + β_i))` from `A_i` towards `P_i`.
    pub direction: Vector2<f64>,
}

/// Inverse kinematics of the stage: platform motion in, per-chain `u`, `β` and their
/// derivatives out.
///
/// α_i is fixed when this is built, as the leg directions at a start pose, so that
/// β_i = 0 there (for the paper's trajectory the start is the home pose and α_i = θ_i + π).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseKinematics {
    geometry: StageGeometry,
    alpha: [f64; 3],
    /// Unit leg directions at the start pose, `(cos α_i, sin α_i)`; β is measured from them,
    /// so that β_i is exactly 0 at the start.
    start_direction: [Vector2<f64>; 3],
    /// Base joints `A_i`, fixed by the geometry: computed once, not per solve.
    base: [Vector2<f64>; 3],
    /// The start orientation θ_p and the platform arms `ρ_i` there; a solve at another
    /// orientation rotates them by the difference with one `sin_cos`, and a trajectory at
    /// constant orientation (such as (5.4)) needs none.
    start_theta: f64,
    start_arm: [Vector2<f64>; 3],
}

/// Legs shorter than this fraction of their rest length are treated as degenerate.
pub const MIN_LEG_FRACTION: f64 = 1e-9;

impl InverseKinematics {
    /// Validates the geometry and fixes α_i so that β_i = 0 at `start`.
    pub fn new(geometry: StageGeometry, start: Pose) -> Result<Self, KinematicsError> {
        geometry.validate()?;
        PlatformMotion::at_rest(start).check()?;
        let mut ik = Self {
            geometry,
            alpha: [0.0; 3],
            start_direction: [Vector2::zeros(); 3],
            base: geometry.base_joints(),
            start_theta: start.theta,
            start_arm: [0, 1, 2].map(|i| geometry.platform_arm(i, start.theta)),
        };
        let joints = geometry.platform_joints(&start);
        for (i, p) in joints.iter().enumerate() {
            let d = p - geometry.base_joint(i);
            ik.check_length(i, d.norm())?;
            ik.alpha[i] = d.y.atan2(d.x);
            ik.start_direction[i] = d / d.norm();
        }
        Ok(ik)
    }

    /// The geometry this was built with.
    pub fn geometry(&self) -> &StageGeometry {
        &self.geometry
    }

    /// The fixed offsets α_i, rad.
    pub fn alpha(&self) -> [f64; 3] {
        self.alpha
    }

    fn check_length(&self, i: usize, length: f64) -> Result<(), KinematicsError> {
        let minimum = MIN_LEG_FRACTION * self.geometry.rest_length();
        if length.is_finite() && length >= minimum {
            Ok(())
        } else {
            Err(KinematicsError::DegenerateLeg {
                chain: i + 1,
                length,
                minimum,
            })
        }
    }

    /// Every chain's state for a platform motion, analytically (see the module docs).
    #[inline]
    pub fn solve(&self, motion: &PlatformMotion) -> Result<[ChainState; 3], KinematicsError> {
        self.solve_used(motion, true)
    }

    /// [`solve`](Self::solve), with the angle β_i itself (one `atan` per chain) computed only
    /// when `beta` is true; otherwise every `beta` is NaN. Its rates, `u` and the directions
    /// are always computed: a model that reads only β̇, β̈ (as the 3-RPR stage's equations do)
    /// saves the `atan`s.
    #[inline(always)]
    pub fn solve_used(
        &self,
        motion: &PlatformMotion,
        beta: bool,
    ) -> Result<[ChainState; 3], KinematicsError> {
        motion.check()?;
        let rest = self.geometry.rest_length();
        let (pose, rate, accel) = (motion.pose, motion.rate, motion.accel);
        let centre = Vector2::new(pose.x, pose.y);
        let v = Vector2::new(rate.x, rate.y);
        let a = Vector2::new(accel.x, accel.y);
        // ρ_i = R(θ_p − θ_start) ρ_i(θ_start): one sin/cos for all three chains, none at the
        // start orientation.
        let rotation =
            (pose.theta != self.start_theta).then(|| (pose.theta - self.start_theta).sin_cos());
        let mut out = [ChainState {
            u: 0.0,
            u_dot: 0.0,
            u_ddot: 0.0,
            beta: 0.0,
            beta_dot: 0.0,
            beta_ddot: 0.0,
            alpha: 0.0,
            leg_length: 0.0,
            direction: Vector2::zeros(),
        }; 3];
        for (i, chain) in out.iter_mut().enumerate() {
            let r0 = self.start_arm[i];
            let rho = match rotation {
                Some((s, c)) => Vector2::new(c * r0.x - s * r0.y, s * r0.x + c * r0.y),
                None => r0,
            };
            let j_rho = Vector2::new(-rho.y, rho.x);
            let d = centre + rho - self.base[i];
            let s = d.norm();
            self.check_length(i, s)?;
            let inv_s = 1.0 / s;
            let e = d * inv_s;
            let n = Vector2::new(-e.y, e.x);
            let d_dot = v + rate.theta * j_rho;
            let d_ddot = a + accel.theta * j_rho - rate.theta * rate.theta * rho;
            let u_dot = e.dot(&d_dot);
            let beta_dot = n.dot(&d_dot) * inv_s;
            let u_ddot = e.dot(&d_ddot) + s * beta_dot * beta_dot;
            let beta_ddot = (n.dot(&d_ddot) - 2.0 * u_dot * beta_dot) * inv_s;
            let alpha = self.alpha[i];
            // β as the angle from e_α to e: continuous through 0 and in (−π, π]. Within a
            // quarter turn of the start (always, in practice) `atan` of the ratio is the same
            // angle at half the cost of `atan2`.
            let ea = self.start_direction[i];
            let (cross, dot) = (ea.x * e.y - ea.y * e.x, ea.dot(&e));
            let beta = if !beta {
                f64::NAN
            } else if dot > 0.0 {
                (cross / dot).atan()
            } else {
                cross.atan2(dot)
            };
            *chain = ChainState {
                u: s - rest,
                u_dot,
                u_ddot,
                beta,
                beta_dot,
                beta_ddot,
                alpha,
                leg_length: s,
                direction: e,
            };
        }
        Ok(out)
    }
}

/// The leg rates for a platform that translates without rotating (θ̇_p = 0): the paper's
/// (5.2) `u̇ = cos φ ẋ_p + sin φ ẏ_p` and the corrected (5.3)
/// `β̇ = (−sin φ ẋ_p + cos φ ẏ_p) / (u + l1 + L + l2)`, φ = α + β, returned as `(u̇, β̇)`.
///
/// `leg_length` is the full `u + l1 + L + l2`; the printed (5.3) divides by
/// `−(u + L + l1)`, which has the wrong sign and omits `l2` (docs/errata.md §5.3).
pub fn fixed_orientation_rates(phi: f64, leg_length: f64, x_dot: f64, y_dot: f64) -> (f64, f64) {
    let (s, c) = phi.sin_cos();
    (c * x_dot + s * y_dot, (-s * x_dot + c * y_dot) / leg_length)
}
