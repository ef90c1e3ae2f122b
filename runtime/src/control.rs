//! Controllers: [`InputLaw`]s for actuated models.
//!
//! [`PdTracking`] drives the 3-RPR stage with its rigid motion free (three actuator forces
//! `F_i` on the prismatic coordinates `u_i`) along a platform trajectory: the targets
//! `u_i*(t)`, `u̇_i*`, `ü_i*` are the inverse kinematics of the trajectory (a [`Drive`]), and
//!
//! ```text
//! F_i = k_ff u_i* + m_ff ü_i*  +  k_p (u_i* − u_i) + k_d (u̇_i* − u̇_i)
//! ```
//!
//! is feed-forward plus PD feedback. The feed-forward is the first hinge's spring force
//! `k_ff = k_x` and the inertia of the actuated coordinate itself, `m_ff` (for
//! `compliant_3rpr_free`, its mass-matrix entry `ρ0 Lf + ρ1 L`); the platform's and the
//! links' inertia, which reach the actuators through the constraints, are left to the
//! feedback. With stiff gains the free stage follows the prescribed motion of
//! `compliant_3rpr`.
//!
//! Why not the rigid inverse dynamics as feed-forward (the forces that make the model follow
//! the targets with undeflected links, from `[−G_rᵀ B_r] [λ; F] = (M q̈* − f)_r` on the nine
//! rigid rows): at the default geometry every leg's axis passes through the platform centre
//! at home (the legs are radial), a parallel singularity. With the actuators locked, the
//! platform can still turn about its centre to first order (the legs turn with it, their
//! lengths unchanged), so the actuators exert no moment there; the platform's rotation is held
//! by the hinge springs k_θ1, k_θ2 alone. That 9 × 9 system is singular at home and
//! ill-conditioned along (5.4): tried, it had no solution at t = 10 µs and asked for 1.2e8 N
//! at t = 0.2 ms, where the spring feed-forward k_x u_i* is under 400 N.

use nalgebra::SVector;

use crate::constrained::InputLaw;
use crate::trajectory::{Drive, Trajectory};

/// Why a controller could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A gain or feed-forward coefficient is outside its valid range.
    #[error("controller parameter {name} = {value} is invalid: it must be finite and ≥ 0")]
    InvalidParameter {
        /// Its name (`kp`, `kd`, `k_ff`, `m_ff`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The model has no coordinate of an actuated name.
    #[error(
        "the model has no coordinate `{name}`: the 3-RPR tracking controller acts on u_1, u_2, u_3 (coordinates: {known})"
    )]
    MissingCoordinate {
        /// The name looked for.
        name: String,
        /// The model's coordinates.
        known: String,
    },
}

/// Gains and feed-forward coefficients of [`PdTracking`], SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdGains {
    /// Proportional gain k_p, N/m.
    pub kp: f64,
    /// Derivative gain k_d, N s/m.
    pub kd: f64,
    /// Feed-forward stiffness k_ff, N/m (the hinge's k_x).
    pub k_ff: f64,
    /// Feed-forward mass m_ff, kg.
    pub m_ff: f64,
}

impl PdGains {
    /// Checks every entry: finite and ≥ 0.
    pub fn validate(&self) -> Result<(), ControlError> {
        for (name, value) in [
            ("kp", self.kp),
            ("kd", self.kd),
            ("k_ff", self.k_ff),
            ("m_ff", self.m_ff),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControlError::InvalidParameter { name, value });
            }
        }
        Ok(())
    }

    /// The same feed-forward with both feedback gains multiplied: k_p by `factor`, k_d by
    /// `√factor`, so the damping ratio of the loop about the actuated mass stays the same.
    pub fn stiffened(&self, factor: f64) -> Self {
        Self {
            kp: self.kp * factor,
            kd: self.kd * factor.sqrt(),
            ..*self
        }
    }
}

/// PD + feed-forward tracking of `u_i*(t)` from the inverse kinematics of a trajectory (see
/// the module docs). Where the drive fails (a singular pose) the inputs are NaN, which the
/// constrained solver reports as a typed error at that time.
#[derive(Debug)]
pub struct PdTracking<'a, T> {
    drive: &'a Drive<T>,
    /// Indices of u_1, u_2, u_3 among the model's coordinates.
    u: [usize; 3],
    gains: PdGains,
}

impl<'a, T: Trajectory> PdTracking<'a, T> {
    /// The controller of a model whose coordinates are named `coordinates` (a generated
    /// model's `COORDINATES`; `u_1`, `u_2`, `u_3` must be among them).
    pub fn new(
        drive: &'a Drive<T>,
        coordinates: &[&str],
        gains: PdGains,
    ) -> Result<Self, ControlError> {
        gains.validate()?;
        let mut u = [0; 3];
        for (i, slot) in u.iter_mut().enumerate() {
            let name = format!("u_{}", i + 1);
            *slot = coordinates.iter().position(|c| *c == name).ok_or_else(|| {
                ControlError::MissingCoordinate {
                    name,
                    known: coordinates.join(", "),
                }
            })?;
        }
        Ok(Self { drive, u, gains })
    }

    /// The gains.
    pub fn gains(&self) -> &PdGains {
        &self.gains
    }

    /// The targets `(u_i*, u̇_i*, ü_i*)` at `t`, or `None` where the drive fails.
    pub fn targets(&self, t: f64) -> Option<[(f64, f64, f64); 3]> {
        let s = self.drive.at_used(t, false).ok()?;
        Some(s.chains.map(|c| (c.u, c.u_dot, c.u_ddot)))
    }
}

impl<T: Trajectory, const N: usize> InputLaw<N, 3> for PdTracking<'_, T> {
    fn inputs(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> [f64; 3] {
        let Some(targets) = self.targets(t) else {
            return [f64::NAN; 3];
        };
        let g = &self.gains;
        std::array::from_fn(|i| {
            let (u, ud, udd) = targets[i];
            // a state of another model (fewer coordinates) gives NaN, not a panic
            match (q.get(self.u[i]), qd.get(self.u[i])) {
                (Some(&x), Some(&v)) => {
                    g.k_ff * u + g.m_ff * udd + g.kp * (u - x) + g.kd * (ud - v)
                }
                _ => f64::NAN,
            }
        })
    }
}
