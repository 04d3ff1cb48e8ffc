//! Model files (temporary stand-in until the parser lands).

use crate::expr::Expr;
use crate::system::System;

pub struct RoaSpec {
    pub lyapunov: Option<Expr>,
    pub lyapunov_degree: u32,
    pub multiplier_degree: u32,
}

pub struct ModelFile {
    pub system: System,
    pub roa: Option<RoaSpec>,
    pub path: String,
}

pub fn load(path: &std::path::Path) -> crate::Result<ModelFile> {
    Err(crate::Error::Input(format!(
        "{}: model files are not supported yet",
        path.display()
    )))
}
