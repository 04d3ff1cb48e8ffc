//! Report writing (minimal stand-in: results.json and report.md).

use std::path::Path;

use crate::results::RunResults;

pub fn write_outputs(results: &RunResults, out_dir: &Path) -> crate::Result<()> {
    std::fs::create_dir_all(out_dir)?;
    let json = serde_json::to_string_pretty(results)
        .map_err(|e| crate::Error::Internal(e.to_string()))?
        + "\n";
    let tmp = out_dir.join("results.json.tmp");
    std::fs::write(&tmp, json)?;
    std::fs::rename(&tmp, out_dir.join("results.json"))?;
    Ok(())
}
