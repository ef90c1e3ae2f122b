//! How an FMU turns its parameter values into mode shapes and a prescribed motion.
//!
//! The shapes follow the runtime's recipe ([`ShapeRecipe`]: the 3-RPR link's Timoshenko or
//! Euler–Bernoulli modes from `L, rho1, rhoI, EI, KAG`), computed when initialization ends,
//! so changing `L`, `EI` or `KAG` in the importing tool changes the dynamics. The drive is
//! the application's too: the platform trajectory (5.4) through the stage's inverse
//! kinematics, onto the prescribed names [`Channel::from_name`] knows (`u_i`, `beta_i`, `xp`,
//! `yp`, `thp`).

use flexdyn_runtime::basis::recipe::ShapeRecipe;
use flexdyn_runtime::kinematics::StageGeometry;
use flexdyn_runtime::trajectory::{Channel, Drive, Paper54};

use crate::layout::{DriveKind, ModelInfo};

/// The shape recipe of a model, checking that the drive fits it.
///
/// # Errors
/// Bases without a recipe; the trajectory drive for a model whose prescribed names it does
/// not provide.
pub fn detect(info: &ModelInfo, drive: Option<DriveKind>) -> Result<ShapeRecipe, String> {
    let has = |n: &str| info.params.iter().any(|p| p.name == n);
    let families: Vec<&str> = info.families.iter().map(String::as_str).collect();
    let recipe = ShapeRecipe::detect(&info.name, &families, has).map_err(|e| e.to_string())?;
    if drive == Some(DriveKind::Trajectory) {
        let unknown: Vec<&str> = info
            .prescribed
            .iter()
            .map(|p| p.name.as_str())
            .filter(|n| Channel::from_name(n).is_none())
            .collect();
        let missing_lf = !has("Lf") || !has("L");
        if !unknown.is_empty() || missing_lf {
            let why = if unknown.is_empty() {
                "it has no parameters `L` and `Lf` (link and hinge lengths) for the geometry"
                    .to_string()
            } else {
                format!(
                    "its prescribed coordinate(s) {} are not among those the drive provides \
                     ({})",
                    unknown.join(", "),
                    Channel::KNOWN_NAMES
                )
            };
            return Err(format!(
                "`--drive trajectory` (the 3-RPR stage's inverse kinematics) does not fit \
                 model `{}`: {why}; use `--drive inputs` to give the prescribed motion as FMU \
                 inputs",
                info.name
            ));
        }
    }
    Ok(recipe)
}

/// The default drive of a model: the trajectory for a 3-RPR model whose prescribed names
/// the drive provides, inputs otherwise.
pub fn default_drive(info: &ModelInfo) -> DriveKind {
    match detect(info, Some(DriveKind::Trajectory)) {
        Ok(ShapeRecipe::Link { .. }) => DriveKind::Trajectory,
        _ => DriveKind::Inputs,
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
