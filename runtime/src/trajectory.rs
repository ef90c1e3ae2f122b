//! Platform trajectories, and the drive that turns one into per-chain prescribed motion.
//!
//! A [`Trajectory`] gives the platform pose and its first two derivatives at any time. The
//! paper's (5.4) is [`Paper54`]. A [`Drive`] joins a trajectory to the stage's inverse
//! kinematics and yields, at time `t`, every chain's `u_i`, `β_i` with rates and
//! accelerations. [`Drive::prescription_named`] maps a model's prescribed names (`u_1`,
//! `beta_2`, `xp`, …) onto the drive's [`Channel`]s once, and gives the [`Prescription`] the
//! solvers read; [`DriveState::prescribed`] lays one instant out in any order.
//!
//! ```
//! use flexdyn_runtime::Prescription;
//! use flexdyn_runtime::kinematics::StageGeometry;
//! use flexdyn_runtime::trajectory::{Channel::{Beta, U}, Drive, Paper54};
//!
//! let drive = Drive::new(Paper54::default(), StageGeometry::default())?;
//! let state = drive.at(0.5e-3)?; // half-way through the 1 ms move
//! assert!(state.chains[0].beta_dot != 0.0);
//! // The order a model declares its prescribed coordinates in, e.g. `u[i], beta[i]`:
//! let prescription = drive.prescription([U(1), U(2), U(3), Beta(1), Beta(2), Beta(3)])?;
//! let p = prescription.at(0.5e-3);
//! assert_eq!(p.rate[3], state.chains[0].beta_dot);
//! // The same by the names a generated model declares.
//! let named = drive.prescription_named(&["u_1", "u_2", "u_3", "beta_1", "beta_2", "beta_3"])?;
//! assert_eq!(named.at(0.5e-3), p);
//! # Ok::<(), flexdyn_runtime::trajectory::DriveError>(())
//! ```

use crate::kinematics::{
    ChainState, InverseKinematics, KinematicsError, PlatformMotion, Pose, StageGeometry,
};
use crate::nalgebra::SVector;
use crate::{Prescribed, PrescribedUse, Prescription};
use std::f64::consts::PI;

/// A platform trajectory: pose, rate and acceleration as functions of time (seconds).
pub trait Trajectory {
    /// The platform motion at time `t`. A non-finite `t` gives non-finite values, which the
    /// inverse kinematics rejects with a typed error.
    fn motion(&self, t: f64) -> PlatformMotion;

    /// The pose at `t = 0`, where the drive fixes α_i so that β_i(0) = 0.
    fn start(&self) -> Pose {
        self.motion(0.0).pose
    }

    /// Checks the trajectory's parameters; [`Drive::new`] calls it. The default accepts.
    fn validate(&self) -> Result<(), TrajectoryError> {
        Ok(())
    }
}

/// Why a trajectory's parameters are unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// A parameter is outside its valid range.
    #[error("trajectory parameter {name} = {value} is invalid: it must be {range}")]
    InvalidParameter {
        /// The parameter's name as the paper writes it, e.g. `t_f`.
        name: &'static str,
        /// The offending value (SI units).
        value: f64,
        /// The valid range, in words.
        range: &'static str,
    },
}

/// The paper's trajectory (5.4), a cycloidal ramp in x and y at constant orientation:
///
/// ```text
/// x_p = C1 + (x_f/t_f) t − (x_f/2π) sin(2πt/t_f)
/// y_p = C2 + (y_f/t_f) t − (y_f/2π) sin(2πt/t_f)
/// θ_p = θ_p (constant)
/// ```
///
/// for `0 ≤ t ≤ t_f`. The paper uses the same stroke for x and y (`y_f = x_f`).
///
/// **Outside [0, t_f]** the pose is held: the start pose for `t < 0`, the final pose
/// `(C1 + x_f, C2 + y_f, θ_p)` for `t > t_f`, with zero rate and acceleration. (5.4) itself
/// has zero velocity and zero acceleration at both ends (ẋ = (x_f/t_f)(1 − cos 2πt/t_f),
/// ẍ = (2πx_f/t_f²) sin 2πt/t_f), so the held motion is continuous in pose, rate and
/// acceleration: smooth to second order (the jerk jumps).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paper54 {
    /// C1, m: x of the start pose.
    pub c1: f64,
    /// C2, m: y of the start pose.
    pub c2: f64,
    /// x_f, m: stroke in x.
    pub x_f: f64,
    /// y_f, m: stroke in y (the paper's (5.4) uses x_f for both).
    pub y_f: f64,
    /// t_f, s: duration of the move, > 0.
    pub t_f: f64,
    /// θ_p, rad: the constant orientation.
    pub theta_p: f64,
}

impl Default for Paper54 {
    /// The paper's values: C1 = 0.039 m, C2 = 0.041 m, x_f = y_f = 0.2 mm, t_f = 1 ms, θ_p = 0.
    fn default() -> Self {
        Self {
            c1: 0.039,
            c2: 0.041,
            x_f: 0.2e-3,
            y_f: 0.2e-3,
            t_f: 1e-3,
            theta_p: 0.0,
        }
    }
}

impl Paper54 {
    /// Checks the parameters: all finite, `t_f > 0`.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        let bad =
            |name, value, range| Err(TrajectoryError::InvalidParameter { name, value, range });
        for (name, value) in [
            ("C1", self.c1),
            ("C2", self.c2),
            ("x_f", self.x_f),
            ("y_f", self.y_f),
            ("θ_p", self.theta_p),
        ] {
            if !value.is_finite() {
                return bad(name, value, "finite");
            }
        }
        if !(self.t_f.is_finite() && self.t_f > 0.0) {
            return bad("t_f", self.t_f, "finite and > 0");
        }
        Ok(())
    }

    /// The final pose, held for `t > t_f`.
    pub fn end(&self) -> Pose {
        Pose::new(self.c1 + self.x_f, self.c2 + self.y_f, self.theta_p)
    }
}

impl Trajectory for Paper54 {
    #[inline]
    fn motion(&self, t: f64) -> PlatformMotion {
        if t < 0.0 {
            return PlatformMotion::at_rest(Pose::new(self.c1, self.c2, self.theta_p));
        }
        if t > self.t_f {
            return PlatformMotion::at_rest(self.end());
        }
        let w = 2.0 * PI / self.t_f;
        let (s, c) = (w * t).sin_cos();
        // Shape of the ramp per unit stroke: value, rate, acceleration.
        let f = t / self.t_f - s / (2.0 * PI);
        let fd = (1.0 - c) / self.t_f;
        let fdd = w * s / self.t_f;
        PlatformMotion {
            pose: Pose::new(self.c1 + self.x_f * f, self.c2 + self.y_f * f, self.theta_p),
            rate: Pose::new(self.x_f * fd, self.y_f * fd, 0.0),
            accel: Pose::new(self.x_f * fdd, self.y_f * fdd, 0.0),
        }
    }

    fn start(&self) -> Pose {
        Pose::new(self.c1, self.c2, self.theta_p)
    }

    fn validate(&self) -> Result<(), TrajectoryError> {
        Paper54::validate(self)
    }
}

/// A platform held at one pose forever.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold(pub Pose);

impl Trajectory for Hold {
    fn motion(&self, _t: f64) -> PlatformMotion {
        PlatformMotion::at_rest(self.0)
    }
}

/// Which quantity of the drive a slot of [`Prescribed`] holds: a chain's `u_i` or `β_i`, or a
/// platform coordinate.
///
/// Chains are numbered 1 to 3 as in the paper (chain 1 at θ_1 = 90°). A model's prescribed
/// names map onto channels with [`Channel::from_name`]: `u_1..u_3`, `beta_1..beta_3`, `xp`,
/// `yp`, `thp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Channel {
    /// The first hinge's extension `u_i` of chain `i`.
    U(usize),
    /// The leg rotation `β_i` of chain `i`.
    Beta(usize),
    /// The platform's x, `xp`.
    X,
    /// The platform's y, `yp`.
    Y,
    /// The platform's orientation θ_p, `thp`.
    Theta,
}

impl Channel {
    /// The prescribed names [`from_name`](Self::from_name) knows, in words.
    pub const KNOWN_NAMES: &'static str = "u_1..u_3, beta_1..beta_3, xp, yp, thp";

    /// The channel a model's prescribed coordinate name reads, or `None` for a name the
    /// drive has no source for.
    pub fn from_name(name: &str) -> Option<Self> {
        let chain = |rest: &str| rest.parse::<usize>().ok().filter(|c| (1..=3).contains(c));
        if let Some(r) = name.strip_prefix("u_") {
            return chain(r).map(Channel::U);
        }
        if let Some(r) = name.strip_prefix("beta_") {
            return chain(r).map(Channel::Beta);
        }
        match name {
            "xp" => Some(Channel::X),
            "yp" => Some(Channel::Y),
            "thp" => Some(Channel::Theta),
            _ => None,
        }
    }

    /// The position of this channel among the drive's nine, `u_1..u_3, β_1..β_3, x, y, θ`,
    /// or the chain number when it is not 1 to 3.
    fn index(self) -> Result<usize, usize> {
        let chain = |c: usize| {
            if (1..=3).contains(&c) {
                Ok(c - 1)
            } else {
                Err(c)
            }
        };
        match self {
            Channel::U(c) => chain(c),
            Channel::Beta(c) => chain(c).map(|k| 3 + k),
            Channel::X => Ok(6),
            Channel::Y => Ok(7),
            Channel::Theta => Ok(8),
        }
    }
}

/// The drive's nine channels `u_1..u_3, β_1..β_3, x, y, θ` at one instant: values, rates and
/// accelerations, in `Channel::index` order.
#[inline(always)]
fn channels(platform: &PlatformMotion, chains: &[ChainState; 3]) -> [[f64; 9]; 3] {
    let (m, [c1, c2, c3]) = (platform, chains);
    [
        [
            c1.u,
            c2.u,
            c3.u,
            c1.beta,
            c2.beta,
            c3.beta,
            m.pose.x,
            m.pose.y,
            m.pose.theta,
        ],
        [
            c1.u_dot,
            c2.u_dot,
            c3.u_dot,
            c1.beta_dot,
            c2.beta_dot,
            c3.beta_dot,
            m.rate.x,
            m.rate.y,
            m.rate.theta,
        ],
        [
            c1.u_ddot,
            c2.u_ddot,
            c3.u_ddot,
            c1.beta_ddot,
            c2.beta_ddot,
            c3.beta_ddot,
            m.accel.x,
            m.accel.y,
            m.accel.theta,
        ],
    ]
}

/// Slot `k` of the result reads channel `slots[k]` of `ch`.
#[inline(always)]
fn gather<const P: usize>(ch: &[[f64; 9]; 3], slots: &[usize; P]) -> Prescribed<P> {
    let [value, rate, accel] = ch;
    Prescribed {
        value: SVector::from_fn(|k, _| value[slots[k]]),
        rate: SVector::from_fn(|k, _| rate[slots[k]]),
        accel: SVector::from_fn(|k, _| accel[slots[k]]),
    }
}

/// NaN in every slot: what a [`Prescription`] gives where the drive fails.
fn nan<const P: usize>() -> Prescribed<P> {
    let nan = SVector::<f64, P>::from_element(f64::NAN);
    Prescribed {
        value: nan,
        rate: nan,
        accel: nan,
    }
}

/// The channel index of every slot, or the first slot whose chain does not exist.
fn slots<const P: usize>(order: &[Channel; P]) -> Result<[usize; P], DriveError> {
    let mut out = [0; P];
    for (slot, channel) in order.iter().enumerate() {
        out[slot] = channel
            .index()
            .map_err(|chain| DriveError::NoSuchChain { slot, chain })?;
    }
    Ok(out)
}

/// Why a drive could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveError {
    /// The time asked for is NaN or infinite.
    #[error("drive evaluated at t = {t}: time must be finite")]
    NonFiniteTime {
        /// The time given.
        t: f64,
    },
    /// The inverse kinematics failed at this time.
    #[error("inverse kinematics at t = {t} s: {source}")]
    Kinematics {
        /// The time, seconds.
        t: f64,
        /// What went wrong.
        #[source]
        source: KinematicsError,
    },
    /// The trajectory's parameters are invalid.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// The geometry is invalid, or the start pose is singular, so α_i cannot be fixed.
    #[error("cannot set up the drive at the trajectory's start pose: {0}")]
    Start(#[source] KinematicsError),
    /// A model's prescribed coordinate has a name the drive has no source for.
    #[error(
        "prescribed coordinate `{name}` has no source in the drive; known: {}",
        Channel::KNOWN_NAMES
    )]
    UnknownName {
        /// Position in the model's order, from 0.
        slot: usize,
        /// The name.
        name: String,
    },
    /// A [`Channel`] names a chain that does not exist.
    #[error("prescribed slot {slot} asks for chain {chain}; chains are numbered 1 to 3")]
    NoSuchChain {
        /// Position in the requested order, from 0.
        slot: usize,
        /// The chain number given.
        chain: usize,
    },
}

/// The drive's output at one instant: the platform motion and every chain's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveState {
    /// Time, seconds.
    pub t: f64,
    /// The platform pose, rate and acceleration.
    pub platform: PlatformMotion,
    /// Chains 1, 2, 3 (indices 0, 1, 2).
    pub chains: [ChainState; 3],
}

impl DriveState {
    /// The prescribed values, rates and accelerations in the order `order` gives, e.g.
    /// `[U(1), U(2), U(3), Beta(1), Beta(2), Beta(3)]` for a model that declares
    /// `prescribed u[i], beta[i]`.
    pub fn prescribed<const P: usize>(
        &self,
        order: &[Channel; P],
    ) -> Result<Prescribed<P>, DriveError> {
        Ok(gather(
            &channels(&self.platform, &self.chains),
            &slots(order)?,
        ))
    }
}

/// A trajectory driven through the stage's inverse kinematics.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive<T> {
    trajectory: T,
    kinematics: InverseKinematics,
}

impl<T: Trajectory> Drive<T> {
    /// Joins a trajectory and a geometry; α_i are fixed at the trajectory's start pose, so
    /// that β_i(0) = 0.
    pub fn new(trajectory: T, geometry: StageGeometry) -> Result<Self, DriveError> {
        trajectory.validate()?;
        let kinematics =
            InverseKinematics::new(geometry, trajectory.start()).map_err(DriveError::Start)?;
        Ok(Self {
            trajectory,
            kinematics,
        })
    }

    /// The trajectory.
    pub fn trajectory(&self) -> &T {
        &self.trajectory
    }

    /// The inverse kinematics (geometry and α_i).
    pub fn kinematics(&self) -> &InverseKinematics {
        &self.kinematics
    }

    /// The platform motion and every chain's prescribed motion at time `t` (seconds).
    #[inline]
    pub fn at(&self, t: f64) -> Result<DriveState, DriveError> {
        self.at_used(t, true)
    }

    /// [`at`](Self::at), with the angles β_i computed only when `beta` is true (NaN
    /// otherwise; see [`InverseKinematics::solve_used`]).
    #[inline]
    pub fn at_used(&self, t: f64, beta: bool) -> Result<DriveState, DriveError> {
        if !t.is_finite() {
            return Err(DriveError::NonFiniteTime { t });
        }
        let platform = self.trajectory.motion(t);
        let chains = self
            .kinematics
            .solve_used(&platform, beta)
            .map_err(|source| DriveError::Kinematics { t, source })?;
        Ok(DriveState {
            t,
            platform,
            chains,
        })
    }

    /// The prescribed motion at `t` in the order `order` (see [`DriveState::prescribed`]).
    pub fn prescribed_at<const P: usize>(
        &self,
        t: f64,
        order: &[Channel; P],
    ) -> Result<Prescribed<P>, DriveError> {
        self.at(t)?.prescribed(order)
    }

    /// A [`Prescription`] for a solver, in the order `order`.
    ///
    /// # Errors
    /// A chain other than 1 to 3.
    pub fn prescription<const P: usize>(
        &self,
        order: [Channel; P],
    ) -> Result<DrivePrescription<'_, T, P>, DriveError> {
        let slots = slots(&order)?;
        let beta = order.map(|c| matches!(c, Channel::Beta(_)));
        let identity = slots.iter().enumerate().all(|(k, &s)| k == s);
        Ok(DrivePrescription {
            drive: self,
            slots,
            beta,
            identity,
        })
    }

    /// A [`Prescription`] for a model whose prescribed coordinates are called `names` (a
    /// generated model's `PRESCRIBED`), each mapped by [`Channel::from_name`].
    ///
    /// # Errors
    /// A name with no source in the drive.
    pub fn prescription_named<const P: usize>(
        &self,
        names: &[&str; P],
    ) -> Result<DrivePrescription<'_, T, P>, DriveError> {
        let mut order = [Channel::X; P];
        for (slot, name) in names.iter().enumerate() {
            order[slot] = Channel::from_name(name).ok_or_else(|| DriveError::UnknownName {
                slot,
                name: name.to_string(),
            })?;
        }
        self.prescription(order)
    }
}

/// A drive seen through a model's order of prescribed coordinates: the [`Prescription`] the
/// solvers read, from [`Drive::prescription`] or [`Drive::prescription_named`].
///
/// [`Prescription::at`] gives every slot; [`Prescription::at_used`] (what the solvers call
/// during a solve) skips the β_i angles (one `atan` each) when no slot the model reads needs
/// them, and neither builds a [`DriveState`]. `Prescription::at` cannot return an error, so a
/// time where the drive fails yields NaN in every slot; the solvers report non-finite
/// prescribed values as a typed error at that time. [`try_at`](Self::try_at) says why.
#[derive(Debug)]
pub struct DrivePrescription<'a, T, const P: usize> {
    drive: &'a Drive<T>,
    /// The channel index (`Channel::index`) each slot reads.
    slots: [usize; P],
    /// Which slots are a β_i.
    beta: [bool; P],
    /// Whether slot `k` reads channel `k` for every slot (the 3-RPR models' own order
    /// `u_1..u_3, β_1..β_3, x, y, θ`): the channels are then copied without an index each.
    identity: bool,
}

impl<T, const P: usize> Clone for DrivePrescription<'_, T, P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T, const P: usize> Copy for DrivePrescription<'_, T, P> {}

impl<T: Trajectory, const P: usize> DrivePrescription<'_, T, P> {
    /// The prescribed motion at `t`, or why the drive fails there.
    pub fn try_at(&self, t: f64) -> Result<Prescribed<P>, DriveError> {
        let s = self.drive.at(t)?;
        Ok(gather(&channels(&s.platform, &s.chains), &self.slots))
    }

    #[inline(always)]
    fn eval(&self, t: f64, beta: bool) -> Prescribed<P> {
        if !t.is_finite() {
            return nan();
        }
        let platform = self.drive.trajectory.motion(t);
        match self.drive.kinematics.solve_used(&platform, beta) {
            Ok(chains) if self.identity => {
                let [value, rate, accel] = channels(&platform, &chains);
                Prescribed {
                    value: SVector::from_column_slice(&value[..P]),
                    rate: SVector::from_column_slice(&rate[..P]),
                    accel: SVector::from_column_slice(&accel[..P]),
                }
            }
            Ok(chains) => gather(&channels(&platform, &chains), &self.slots),
            Err(_) => nan(),
        }
    }
}

impl<T: Trajectory, const P: usize> Prescription<P> for DrivePrescription<'_, T, P> {
    fn at(&self, t: f64) -> Prescribed<P> {
        self.eval(t, true)
    }

    /// Always inlined: the solvers pass a model's constant `PRESCRIBED_USE`, so the test for
    /// β folds away and the result is built in the caller's slot.
    #[inline(always)]
    fn at_used(&self, t: f64, used: &PrescribedUse<P>) -> Prescribed<P> {
        let beta = used.value.iter().zip(&self.beta).any(|(&u, &b)| u & b);
        self.eval(t, beta)
    }
}
