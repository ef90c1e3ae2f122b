//! How an FMU turns its parameter values into mode shapes and a prescribed motion.
//!
//! A model's modal integrals need mode shapes; which shapes fit a model is physics the
//! generator does not know. flexdyn knows one recipe, the 3-RPR stage's: clamped–clamped
//! beam modes of the flexible link, Timoshenko for the bases `phi, psi` and Euler–Bernoulli
//! for `phi` alone, from the link parameters `L`, `rho1` (ρA), `rhoI` (ρI), `EI`, `KAG` —
//! the same shapes the application builds (max |φ| = 1). These combinations are all the
//! shapes depend on, so the FMU computes them from the model's own parameters when
//! initialization ends, and changing `L`, `EI` or `KAG` in the importing tool changes the
//! dynamics. A model with bases but without these parameters is refused with a message.
//!
//! The drive is the application's too: the platform trajectory (5.4) through the stage's
//! inverse kinematics, mapped onto the prescribed names `u_i`, `beta_i`, `xp`, `yp`, `thp`.

use flexdyn_runtime::basis::{Basis, LinkProperties, Normalisation, Theory};
use flexdyn_runtime::kinematics::StageGeometry;
use flexdyn_runtime::trajectory::{Drive, DriveState, Paper54};

use crate::layout::{DriveKind, ModelInfo};

/// Which mode shapes a model's integrals are computed with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recipe {
    /// The model has no bases (a lumped model): no shapes, no deflection outputs.
    Lumped,
    /// The 3-RPR stage: link modes of the given theory, deflection outputs `w{i}_mid`,
    /// `w{i}_l5`.
    Stage3Rpr {
        /// Timoshenko (`phi, psi`) or Euler–Bernoulli (`phi`).
        theory: Theory,
    },
}

/// The prescribed names the 3-RPR drive provides.
pub const DRIVE_NAMES: [&str; 9] = [
    "u_1", "u_2", "u_3", "beta_1", "beta_2", "beta_3", "xp", "yp", "thp",
];

/// `(chain, mode)` of a coordinate name `delta_i_j`, both from 1.
pub fn chain_mode(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix("delta_")?;
    let (i, j) = rest.split_once('_')?;
    Some((i.parse().ok()?, j.parse().ok()?))
}

impl Recipe {
    /// The recipe of a model, checking that the drive fits it.
    ///
    /// # Errors
    /// Bases without the link parameters; the trajectory drive for a model whose prescribed
    /// names it does not provide.
    pub fn detect(info: &ModelInfo, drive: Option<DriveKind>) -> Result<Self, String> {
        let has = |n: &str| info.params.iter().any(|p| p.name == n);
        let families: Vec<&str> = info.families.iter().map(String::as_str).collect();
        // The bases name the theory (the rule the application follows too); the link
        // parameters the shapes are computed from must be there.
        let theory = Theory::of_bases(&families).filter(|t| match t {
            Theory::Timoshenko => ["L", "rho1", "rhoI", "EI", "KAG"].iter().all(|n| has(n)),
            Theory::EulerBernoulli => ["L", "rho1", "EI"].iter().all(|n| has(n)),
        });
        let recipe = match (families.as_slice(), theory) {
            ([], _) => Recipe::Lumped,
            (_, Some(theory)) => Recipe::Stage3Rpr { theory },
            _ => {
                return Err(format!(
                    "model `{}` has basis functions ({}) but flexdyn knows no recipe for their \
                     mode shapes: an FMU computes modal integrals only for the 3-RPR link \
                     (bases `phi, psi` with parameters L, rho1, rhoI, EI, KAG for Timoshenko \
                     modes, or `phi` with L, rho1, EI for Euler–Bernoulli modes); rename the \
                     bases and parameters to these if they mean the same, or use the model \
                     from Rust with your own `ModeShapes`",
                    info.name,
                    families.join(", ")
                ));
            }
        };
        if drive == Some(DriveKind::Trajectory) {
            let unknown: Vec<&str> = info
                .prescribed
                .iter()
                .map(|p| p.name.as_str())
                .filter(|n| !DRIVE_NAMES.contains(n))
                .collect();
            let missing_lf = !has("Lf") || !has("L");
            if !unknown.is_empty() || missing_lf {
                let why = if unknown.is_empty() {
                    "it has no parameters `L` and `Lf` (link and hinge lengths) for the geometry"
                        .to_string()
                } else {
                    format!(
                        "its prescribed coordinate(s) {} are not among those the drive \
                         provides ({})",
                        unknown.join(", "),
                        DRIVE_NAMES.join(", ")
                    )
                };
                return Err(format!(
                    "`--drive trajectory` (the 3-RPR stage's inverse kinematics) does not fit \
                     model `{}`: {why}; use `--drive inputs` to give the prescribed motion as \
                     FMU inputs",
                    info.name
                ));
            }
        }
        Ok(recipe)
    }

    /// The default drive of a model: the trajectory for a 3-RPR model whose prescribed
    /// names the drive provides, inputs otherwise.
    pub fn default_drive(info: &ModelInfo) -> DriveKind {
        match Self::detect(info, Some(DriveKind::Trajectory)) {
            Ok(Recipe::Stage3Rpr { .. }) => DriveKind::Trajectory,
            _ => DriveKind::Inputs,
        }
    }

    /// The mode shapes of this recipe from parameter values by name (`None` when lumped).
    ///
    /// # Errors
    /// Invalid link values (the basis says which).
    pub fn shapes(
        &self,
        param: impl Fn(&str) -> f64,
        modes: usize,
    ) -> Result<Option<Basis>, String> {
        let Recipe::Stage3Rpr { theory } = *self else {
            return Ok(None);
        };
        let (l, rho_a, ei) = (param("L"), param("rho1"), param("EI"));
        // Only EI, KAG, ρA, ρI and L enter the shapes and frequencies: the link is described
        // by them with density 1, so that area = ρA and second moment = ρI.
        let link = match theory {
            Theory::Timoshenko => {
                let (rho_i, kag) = (param("rhoI"), param("KAG"));
                LinkProperties {
                    length: l,
                    youngs_modulus: ei / rho_i,
                    shear_modulus: kag / rho_a,
                    shear_coefficient: 1.0,
                    area: rho_a,
                    second_moment: rho_i,
                    density: 1.0,
                }
            }
            Theory::EulerBernoulli => LinkProperties {
                length: l,
                youngs_modulus: ei,
                shear_modulus: 1.0,
                shear_coefficient: 1.0,
                area: rho_a,
                second_moment: 1.0,
                density: 1.0,
            },
        };
        Basis::new(&link, theory, modes.max(1), Normalisation::MaxPhi)
            .map(Some)
            .map_err(|e| format!("mode shapes: {e}"))
    }
}

/// The values of the trajectory drive's settings, and the geometry lengths from the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveSettings {
    /// `trajectory.C1`, m.
    pub c1: f64,
    /// `trajectory.C2`, m.
    pub c2: f64,
    /// `trajectory.xf`, m.
    pub xf: f64,
    /// `trajectory.tf`, s.
    pub tf: f64,
    /// `trajectory.thp`, rad.
    pub thp: f64,
    /// `geometry.Rb`, m.
    pub rb: f64,
    /// The hinge length `Lf`, m (the model parameter).
    pub lf: f64,
    /// The link length `L`, m (the model parameter).
    pub l: f64,
}

/// The 3-RPR drive of the application, from its settings.
///
/// # Errors
/// An invalid trajectory or geometry, or a singular start pose.
pub fn drive(s: &DriveSettings) -> Result<Drive<Paper54>, String> {
    let geometry = StageGeometry {
        base_center: [s.c1, s.c2],
        base_radius: s.rb,
        l1: s.lf,
        l2: s.lf,
        link_length: s.l,
        ..StageGeometry::default()
    };
    let traj = Paper54 {
        c1: s.c1,
        c2: s.c2,
        x_f: s.xf,
        y_f: s.xf,
        t_f: s.tf,
        theta_p: s.thp,
    };
    Drive::new(traj, geometry).map_err(|e| format!("prescribed motion: {e}"))
}

/// The value, rate and acceleration of drive channel `name` (one of [`DRIVE_NAMES`]).
pub fn channel(s: &DriveState, name: &str) -> Option<[f64; 3]> {
    let chain = |rest: &str| {
        rest.parse::<usize>()
            .ok()
            .filter(|c| (1..=3).contains(c))
            .map(|c| &s.chains[c - 1])
    };
    let m = &s.platform;
    if let Some(c) = name.strip_prefix("u_").and_then(chain) {
        return Some([c.u, c.u_dot, c.u_ddot]);
    }
    if let Some(c) = name.strip_prefix("beta_").and_then(chain) {
        return Some([c.beta, c.beta_dot, c.beta_ddot]);
    }
    match name {
        "xp" => Some([m.pose.x, m.rate.x, m.accel.x]),
        "yp" => Some([m.pose.y, m.rate.y, m.accel.y]),
        "thp" => Some([m.pose.theta, m.rate.theta, m.accel.theta]),
        _ => None,
    }
}
