//! Calculus on canonical expressions: derivatives, expansion, substitution, evaluation.

use super::Ctx;

impl Ctx {}
