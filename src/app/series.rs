//! The perturbation solver of section 4, run on a generated model.
//!
//! A thin adapter over `flexdyn_runtime::perturbation`: the series tolerance follows the
//! configuration's `rtol`, and the solver's ε, orders, truncation estimate, size of every order
//! and interpolation bound are kept for the `--json` summary and the report.

use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_dynamics};
use flexdyn_runtime::{Dynamics, Prescribed};

use super::sim::{SeriesInfo, Settings};

/// Solves `model` by the perturbation series at `times`, from rest.
pub fn solve<const N: usize, const P: usize, M: Dynamics<N, P>>(
    model: &M,
    prescription: &impl Fn(f64) -> Prescribed<P>,
    times: &[f64],
    settings: &Settings,
) -> Result<(Vec<SVector<f64, N>>, SeriesInfo), String> {
    let options = PerturbationOptions {
        tol: settings.rtol.max(1e-14),
        ..PerturbationOptions::default()
    };
    let zero = SVector::<f64, N>::zeros();
    let sol = solve_dynamics(model, prescription, &zero, &zero, times, &options)
        .map_err(|e| format!("perturbation: {e}"))?;
    let info = SeriesInfo {
        epsilon: sol.epsilon,
        orders: sol.order,
        truncation: sol.truncation,
        terms: sol.terms,
        interpolation: sol.interpolation,
    };
    Ok((sol.q, info))
}
