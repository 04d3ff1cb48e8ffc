//! (to be written)

use crate::config::RunConfig;
use crate::results::Part;

/// The claims of this area of the paper.
pub fn part(_cfg: &RunConfig) -> crate::Result<Part> {
    Ok(Part::default())
}
