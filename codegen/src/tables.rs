//! The tables of a model that every pass after checking shares: one [`TableEntry`] per parameter,
//! coordinate, prescribed coordinate and basis family. Lowering fills them; Lagrange's
//! equations, classification, the interpreter, the renderers and emission read them.

/// One entry of a model table (parameter, coordinate, prescribed coordinate, basis family).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TableEntry {
    /// Flat, Rust-safe name: `delta_1_2`, `rho1`.
    pub name: String,
    /// The declared base name: `delta`.
    pub base: String,
    /// Index values, row-major over the declaration's indices: `[1, 2]`.
    pub indices: Vec<i64>,
    /// The declared unit, as written.
    pub unit: Option<String>,
    /// The declared documentation string.
    pub doc: Option<String>,
}
