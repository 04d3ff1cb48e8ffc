//! The report as a product: `results.json`, `report.md`, `report.pdf` and `figures/*.{png,svg}`
//! from one [`RunResults`].
//!
//! Everything is rendered in memory first ([`render_outputs`]); [`write_outputs`] then writes
//! the files into a temporary sibling of the output folder and moves them into place, so a
//! failed run never leaves a half-written report.
//!
//! - Mathematics is written in a LaTeX subset ([`latex`]): the Markdown keeps it as `$...$`,
//!   the PDF typesets it with Typst ([`latex_to_typst`]).
//! - Figures are data ([`crate::results::Figure`]) drawn by [`plot`] with plotters and the
//!   embedded DejaVu Sans, as SVG (vector graphics in the PDF) and PNG.
//! - Output is deterministic: the same results give the same bytes of every file, the PDF
//!   included (no date, a fixed document identifier, fonts embedded from the build).
//! - [`progress`] draws progress bars on stderr for long work.
//!
//! # Writing report text (for the checks)
//!
//! - A claim's section shows, in this order: the statement as printed, the verdict, the method,
//!   the evidence (flattened into a key/value table; arrays of records such as
//!   `[{"bracket": .., "residual": ..}, ..]` become a table of their own), then the claim's
//!   `details` blocks, then the correction for a failed claim. The summary table quotes the
//!   first sentence of `method`, so make that sentence say what was done.
//! - Formulas: see [`latex`] for the subset (`\frac`, scripts, Greek, `\dot`/`\ddot`,
//!   `pmatrix`, `aligned` with `\\` and `&`, `\left( \right)`, `\text`, `\mathbb`, ...).
//!   An unsupported command makes that formula appear as LaTeX source in the PDF (the run
//!   still succeeds); call [`check_report_text`] in a test to catch it.
//! - Figures: add a [`crate::results::Figure`] to the part and reference it by name with
//!   `Block::Figure(name)` where it belongs; unreferenced figures go to "Further figures".
//!   Names are file stems (`[A-Za-z0-9._-]`). Axis labels carry units in brackets (`t [s]`,
//!   `[1]` if dimensionless); [`check_report_text`] checks that too.

pub mod doc;
pub mod evidence;
pub mod latex;
pub mod markdown;
pub mod pdf;
pub mod plot;
pub mod progress;
pub mod summary;

use std::path::{Path, PathBuf};

pub use latex::{LatexError, latex_to_typst};
pub use plot::{render_figure_png, render_figure_svg};

use crate::results::{Block, Inline, RunResults};
use crate::{Error, Result};

/// One rendered file: its path relative to the output folder and its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputFile {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
}

/// `results.json`: the serialisable part of the results, pretty-printed, with a final newline.
///
/// # Errors
/// [`Error::Internal`] if serialisation fails (it cannot for finite evidence).
pub fn results_json(results: &RunResults) -> Result<String> {
    let mut s = serde_json::to_string_pretty(results)
        .map_err(|e| Error::Internal(format!("serialising results.json: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// `report.md`.
pub fn render_markdown(results: &RunResults) -> String {
    markdown::render(results)
}

/// The Typst source of `report.pdf` (for inspection; [`render_pdf`] compiles it).
pub fn typst_source(results: &RunResults) -> String {
    pdf::source(results, pdf::MathMode::Typeset)
}

/// `report.pdf`, given the figures' SVGs as `(name, svg)`.
///
/// # Errors
/// [`Error::Internal`] if Typst cannot typeset the report.
pub fn render_pdf(results: &RunResults, figure_svgs: &[(String, String)]) -> Result<Vec<u8>> {
    pdf::render(results, figure_svgs)
}

fn check_figure_name(name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(Error::Internal(format!(
            "figure name `{name}` is not a plain file stem (letters, digits, - _ .)"
        )))
    }
}

/// Renders every output file in memory: `results.json`, `report.md`, `figures/NAME.svg` and
/// `figures/NAME.png` for every figure, and `report.pdf`.
///
/// # Errors
/// [`Error::Internal`] on a rendering failure or a figure name that is not a file stem.
pub fn render_outputs(results: &RunResults) -> Result<Vec<OutputFile>> {
    let mut names = std::collections::BTreeSet::new();
    for f in &results.figures {
        check_figure_name(&f.name)?;
        if !names.insert(f.name.as_str()) {
            return Err(Error::Internal(format!(
                "two figures are named `{}`",
                f.name
            )));
        }
    }
    let mut out = vec![
        OutputFile {
            path: "results.json".into(),
            bytes: results_json(results)?.into_bytes(),
        },
        OutputFile {
            path: "report.md".into(),
            bytes: render_markdown(results).into_bytes(),
        },
    ];
    let drawn = crate::parallel::map(results.figures.len(), |i| {
        let f = &results.figures[i];
        Ok::<_, Error>((render_figure_svg(f)?, render_figure_png(f)?))
    });
    let mut svgs = Vec::with_capacity(drawn.len());
    for (f, d) in results.figures.iter().zip(drawn) {
        let (svg, png) = d?;
        out.push(OutputFile {
            path: Path::new("figures").join(format!("{}.png", f.name)),
            bytes: png,
        });
        out.push(OutputFile {
            path: Path::new("figures").join(format!("{}.svg", f.name)),
            bytes: svg.clone().into_bytes(),
        });
        svgs.push((f.name.clone(), svg));
    }
    out.push(OutputFile {
        path: "report.pdf".into(),
        bytes: render_pdf(results, &svgs)?,
    });
    Ok(out)
}

/// Checks, before any long computation, that `out_dir` can be a report folder: it is a folder
/// or does not exist yet, and its nearest existing ancestor is a folder. Nothing is created.
///
/// # Errors
/// [`Error::Path`] (exit status 2) naming the offending path.
pub fn check_out_dir(out_dir: &Path) -> Result<()> {
    let not_dir = |p: &Path| {
        Error::path(
            "use as the output folder",
            p,
            std::io::Error::new(
                std::io::ErrorKind::NotADirectory,
                "it is a file, not a folder",
            ),
        )
    };
    if out_dir.file_name().is_none() {
        return Err(Error::Input(format!(
            "output folder `{}` has no name",
            out_dir.display()
        )));
    }
    let mut p = Some(out_dir);
    while let Some(q) = p {
        let q = if q.as_os_str().is_empty() {
            Path::new(".")
        } else {
            q
        };
        match std::fs::metadata(q) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) => return Err(not_dir(q)),
            // a missing component, or one that is a file (found when we reach it)
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
                ) =>
            {
                p = q.parent()
            }
            Err(e) => return Err(Error::path("inspect", q, e)),
        }
    }
    Ok(())
}

/// Renders everything ([`render_outputs`]) and writes it into `out_dir`: first into a
/// temporary sibling folder, then moved into place. Existing outputs are replaced (an old
/// `figures/` folder as a whole, so no stale figure stays); other files in `out_dir` are left
/// alone. On failure nothing in `out_dir` has changed and no temporary folder is left.
///
/// # Errors
/// [`Error::Internal`] on rendering failures, [`Error::Path`] naming the path and the operation
/// if the files cannot be written (exit status 2 when the cause is the user's: a missing
/// parent, a file in the way, no permission, a full disk or a file-size limit).
pub fn write_outputs(results: &RunResults, out_dir: &Path) -> Result<()> {
    let files = render_outputs(results)?;
    write_files(&files, out_dir)
}

/// Writes rendered files into `out_dir` as [`write_outputs`] does (staged, then moved).
///
/// # Errors
/// As [`write_outputs`].
pub fn write_files(files: &[OutputFile], out_dir: &Path) -> Result<()> {
    check_out_dir(out_dir)?;
    let (parent, tmp) = staging_paths(out_dir)?;
    std::fs::create_dir_all(&parent).map_err(|e| Error::path("create the folder", &parent, e))?;
    // errors name the files as the user knows them (in `out_dir`), not the staging folder
    let result = stage_and_move(files, &tmp, out_dir).map_err(|e| match e {
        Error::Path { op, path, source } => Error::Path {
            op,
            path: path
                .strip_prefix(&tmp)
                .map_or_else(|_| path.clone(), |rel| out_dir.join(rel)),
            source,
        },
        e => e,
    });
    if tmp.exists() {
        // Best effort: the result below already says whether the run succeeded.
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// The parent of `target` and a temporary sibling name, unique per process and call (so
/// concurrent runs never share a staging name).
fn staging_paths(target: &Path) -> Result<(PathBuf, PathBuf)> {
    let name = target
        .file_name()
        .ok_or_else(|| Error::Input(format!("output path `{}` has no name", target.display())))?
        .to_string_lossy()
        .into_owned();
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = parent.join(format!(".{name}.tmp-{}-{n}", std::process::id()));
    Ok((parent, tmp))
}

/// Writes one file atomically: into a temporary sibling, then renamed over `path` (an old file
/// stays intact if anything fails). The parent folder is created if missing.
///
/// # Errors
/// [`Error::Path`] naming the path and the operation.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if path.is_dir() {
        return Err(Error::path(
            "write",
            path,
            std::io::Error::new(std::io::ErrorKind::IsADirectory, "it is a folder"),
        ));
    }
    check_out_dir(
        path.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    )?;
    let (parent, tmp) = staging_paths(path)?;
    std::fs::create_dir_all(&parent).map_err(|e| Error::path("create the folder", &parent, e))?;
    let result = std::fs::write(&tmp, bytes)
        .map_err(|e| Error::path("write", &tmp, e))
        .and_then(|()| {
            std::fs::rename(&tmp, path).map_err(|e| Error::path("move into place", path, e))
        });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn stage_and_move(files: &[OutputFile], tmp: &Path, out_dir: &Path) -> Result<()> {
    let rm = |p: &Path| std::fs::remove_dir_all(p).map_err(|e| Error::path("remove", p, e));
    let mv = |a: &Path, b: &Path| {
        std::fs::rename(a, b).map_err(|e| Error::path("move into place", b, e))
    };
    if tmp.exists() {
        rm(tmp)?;
    }
    let figs = tmp.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| Error::path("create the folder", &figs, e))?;
    for f in files {
        let p = tmp.join(&f.path);
        std::fs::write(&p, &f.bytes).map_err(|e| Error::path("write", &p, e))?;
    }
    if !out_dir.exists() {
        return mv(tmp, out_dir);
    }
    // Replace figures/ as a whole, then the top-level files one by one (each rename is atomic).
    let figures = out_dir.join("figures");
    let old = tmp.with_extension("old-figures");
    if figures.exists() {
        if old.exists() {
            rm(&old)?;
        }
        mv(&figures, &old)?;
    }
    if let Err(e) = mv(&figs, &figures) {
        if old.exists() {
            // put the previous figures back (best effort; the error says what failed)
            let _ = std::fs::rename(&old, &figures);
        }
        return Err(e);
    }
    if old.exists() {
        rm(&old)?;
    }
    for f in files
        .iter()
        .filter(|f| f.path.parent().is_none_or(|p| p.as_os_str().is_empty()))
    {
        mv(&tmp.join(&f.path), &out_dir.join(&f.path))?;
    }
    Ok(())
}

/// Axis labels of a figure that lack a unit in brackets (`t [s]`, `eps [1]`).
fn axis_problems(f: &crate::results::Figure) -> Vec<String> {
    use crate::results::Plot;
    let mut labels: Vec<(&str, &str)> = Vec::new();
    match &f.plot {
        Plot::Lines(p) => labels.extend([("x", p.x_label.as_str()), ("y", p.y_label.as_str())]),
        Plot::Panels(ps) => {
            for p in ps {
                labels.extend([("x", p.x_label.as_str()), ("y", p.y_label.as_str())]);
            }
        }
        Plot::Heatmap(h) => {
            labels.extend([("x", h.x_label.as_str()), ("y", h.y_label.as_str())]);
            if h.z_label.trim().is_empty() {
                labels.push(("colour-bar", ""));
            }
        }
        Plot::Regions(r) => labels.extend([("x", r.x_label.as_str()), ("y", r.y_label.as_str())]),
    }
    labels
        .into_iter()
        .filter(|(axis, l)| {
            let unit = l
                .find('[')
                .zip(l.rfind(']'))
                .is_some_and(|(a, b)| b > a + 1);
            l.trim().is_empty() || (*axis != "colour-bar" && !unit)
        })
        .map(|(axis, l)| {
            format!(
                "figure {}: {axis} label `{l}` has no unit in brackets (e.g. `t [s]`)",
                f.name
            )
        })
        .collect()
}

/// Checks the report text of a run strictly: every formula is in the supported LaTeX subset,
/// every figure reference names a figure of the run, and every axis label carries a unit in
/// brackets (`t [s]`; `[1]` for dimensionless quantities). [`write_outputs`] is lenient (an
/// unsupported formula is shown as LaTeX source); tests should call this on real runs.
///
/// # Errors
/// [`Error::Internal`] listing every offending formula and reference.
pub fn check_report_text(results: &RunResults) -> Result<()> {
    let names: std::collections::BTreeSet<&str> =
        results.figures.iter().map(|f| f.name.as_str()).collect();
    let mut problems = Vec::new();
    let mut check_math = |owner: &str, m: &str| {
        if let Err(e) = latex_to_typst(m) {
            problems.push(format!("{owner}: {e}"));
        }
    };
    let sections = results
        .claims
        .iter()
        .map(|c| (c.id.as_str(), &c.details))
        .chain(results.analyses.iter().map(|a| (a.id.as_str(), &a.details)));
    let mut missing = Vec::new();
    for (id, blocks) in sections {
        for b in blocks {
            let mut inl: Vec<&Inline> = Vec::new();
            match b {
                Block::Math(m) => check_math(id, &m.0),
                Block::Para(xs) => inl.extend(xs),
                Block::List(items) => inl.extend(items.iter().flatten()),
                Block::Table { rows, .. } => inl.extend(rows.iter().flatten().flatten()),
                Block::Figure(n) if !names.contains(n.as_str()) => {
                    missing.push(format!(
                        "{id}: figure `{n}` is referenced but not in the run"
                    ));
                }
                _ => {}
            }
            for x in inl {
                if let Inline::Math(m) = x {
                    check_math(id, &m.0);
                }
            }
        }
    }
    problems.extend(missing);
    for f in &results.figures {
        problems.extend(axis_problems(f));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(Error::Internal(problems.join("\n")))
    }
}
