//! Text and LaTeX printers.

use super::Ctx;

impl Ctx {}
