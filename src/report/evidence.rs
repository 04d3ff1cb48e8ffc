//! Evidence JSON as a readable two-column table: nested keys flattened, numbers at a sensible
//! precision, short arrays inline and long arrays summarized.

use serde_json::Value;

/// Arrays of at most this many numbers are shown in full; longer ones are summarized
/// (count, range, first entries). Eight fits one table line at report width.
const INLINE_ARRAY_MAX: usize = 8;
/// Matrices (arrays of equal-length number arrays) up to this many rows and columns are shown
/// in full: the 6x6 matrices of the paper's six-dimensional state fit.
const INLINE_MATRIX_MAX: usize = 6;
/// Arrays of objects with more entries than this are summarized instead of flattened.
const FLATTEN_OBJECTS_MAX: usize = 12;
/// Significant digits of a floating-point number in the report (results.json keeps all):
/// enough to show a residual such as 2.0000001 as different from 2, few enough to hide the
/// round-off of decimal constants (0.30000000000000004 shows as 0.3).
const SIG_DIGITS: usize = 8;

/// One row of an evidence table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EvidenceRow {
    /// Dotted path of the value, e.g. `brackets.f2_f1_f0.norm` or `runs[2].eps`.
    pub key: String,
    /// The formatted value.
    pub value: String,
}

/// Arrays of at most this many objects with plain values become a table of their own (one
/// row per entry): forty rows still fit a page.
const TABLE_ROWS_MAX: usize = 40;

/// An array of records (objects with the same plain fields) shown as a table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EvidenceTable {
    /// Dotted path of the array.
    pub key: String,
    /// Field names: text fields first (they name the row), then the others in key order.
    pub columns: Vec<String>,
    /// Formatted values, one row per entry (empty where an entry lacks the field).
    pub rows: Vec<Vec<String>>,
}

/// The evidence as the report shows it: a key/value table plus record tables.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EvidenceView {
    pub rows: Vec<EvidenceRow>,
    pub tables: Vec<EvidenceTable>,
}

/// Flattens an evidence object into rows, in the object's key order (serde_json keeps keys
/// sorted, so the order is deterministic). Arrays of records stay flattened here (`a[0].b`);
/// [`evidence_view`] turns them into tables.
pub fn evidence_rows(evidence: &Value) -> Vec<EvidenceRow> {
    view_of(evidence, false).rows
}

/// The evidence split into a key/value table and one table per array of records.
pub fn evidence_view(evidence: &Value) -> EvidenceView {
    view_of(evidence, true)
}

fn view_of(evidence: &Value, tables: bool) -> EvidenceView {
    let mut view = EvidenceView::default();
    match evidence {
        Value::Object(_) => flatten("", evidence, &mut view, tables),
        Value::Null => {}
        other => view.rows.push(EvidenceRow {
            key: "value".into(),
            value: format_value(other),
        }),
    }
    view
}

fn is_plain(v: &Value) -> bool {
    match v {
        Value::Object(_) => false,
        Value::Array(a) => {
            a.iter().all(|x| !x.is_object() && !x.is_array()) && a.len() <= INLINE_ARRAY_MAX
        }
        _ => true,
    }
}

fn record_table(key: &str, items: &[Value]) -> Option<EvidenceTable> {
    if items.is_empty() || items.len() > TABLE_ROWS_MAX {
        return None;
    }
    let mut columns: Vec<String> = Vec::new();
    for it in items {
        let obj = it.as_object()?;
        for (k, v) in obj {
            if !is_plain(v) {
                return None;
            }
            if !columns.contains(k) {
                columns.push(k.clone());
            }
        }
    }
    let texty = |c: &String| {
        items
            .iter()
            .all(|it| it.get(c).is_none_or(Value::is_string))
    };
    let (mut cols, rest): (Vec<String>, Vec<String>) = columns.into_iter().partition(texty);
    cols.extend(rest);
    let rows = items
        .iter()
        .map(|it| {
            cols.iter()
                .map(|c| it.get(c).map(format_value).unwrap_or_default())
                .collect()
        })
        .collect();
    Some(EvidenceTable {
        key: key.to_string(),
        columns: cols,
        rows,
    })
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn flatten(prefix: &str, v: &Value, view: &mut EvidenceView, tables: bool) {
    match v {
        Value::Object(map) => {
            if map.is_empty() {
                view.rows.push(EvidenceRow {
                    key: prefix.to_string(),
                    value: "{}".into(),
                });
            }
            for (k, x) in map {
                flatten(&join(prefix, k), x, view, tables);
            }
        }
        Value::Array(items) if tables && items.iter().all(Value::is_object) => {
            match record_table(prefix, items) {
                Some(t) => view.tables.push(t),
                None => flatten(prefix, v, view, false),
            }
        }
        Value::Array(items)
            if !items.is_empty()
                && items.len() <= FLATTEN_OBJECTS_MAX
                && items.iter().all(|x| x.is_object()) =>
        {
            for (i, x) in items.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), x, view, tables);
            }
        }
        other => view.rows.push(EvidenceRow {
            key: prefix.to_string(),
            value: format_value(other),
        }),
    }
}

/// Formats a number: integers exactly, others with `SIG_DIGITS` significant digits, in
/// scientific notation outside `[1e-3, 1e6)`.
pub fn format_number(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if x.fract() == 0.0 && a < 1e15 {
        return format!("{x:.0}");
    }
    if (1e-3..1e6).contains(&a) {
        let decimals = (SIG_DIGITS as i64 - 1 - a.log10().floor() as i64).max(0) as usize;
        let s = format!("{x:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return s;
    }
    let s = format!("{:.*e}", SIG_DIGITS - 1, x);
    // 1.234500e-7 -> 1.2345e-7
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            format!("{m}e{e}")
        }
        None => s,
    }
}

fn number_of(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn numbers(items: &[Value]) -> Option<Vec<f64>> {
    items.iter().map(number_of).collect()
}

fn format_list(xs: &[f64]) -> String {
    let parts: Vec<String> = xs.iter().map(|&x| format_number(x)).collect();
    format!("[{}]", parts.join(", "))
}

/// Formats any JSON value for a table cell.
pub fn format_value(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(u) = n.as_u64() {
                u.to_string()
            } else {
                format_number(n.as_f64().unwrap_or(0.0))
            }
        }
        Value::String(s) => s.clone(),
        Value::Array(items) => format_array(items),
        Value::Object(map) => {
            let parts: Vec<String> = map
                .iter()
                .map(|(k, x)| format!("{k}: {}", format_value(x)))
                .collect();
            format!("{{{}}}", parts.join(", "))
        }
    }
}

fn format_array(items: &[Value]) -> String {
    if items.is_empty() {
        return "[]".into();
    }
    if let Some(xs) = numbers(items) {
        if xs.len() <= INLINE_ARRAY_MAX {
            return format_list(&xs);
        }
        let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let head: Vec<String> = xs.iter().take(3).map(|&x| format_number(x)).collect();
        return format!(
            "{} numbers in [{}, {}]: {}, ...",
            xs.len(),
            format_number(min),
            format_number(max),
            head.join(", ")
        );
    }
    // A matrix: rows of numbers of equal length.
    let rows: Option<Vec<Vec<f64>>> = items
        .iter()
        .map(|r| r.as_array().and_then(|r| numbers(r)))
        .collect();
    if let Some(rows) = rows {
        let cols = rows[0].len();
        if rows.iter().all(|r| r.len() == cols) {
            if rows.len() <= INLINE_MATRIX_MAX && cols <= INLINE_MATRIX_MAX {
                let parts: Vec<String> = rows.iter().map(|r| format_list(r)).collect();
                return format!("[{}]", parts.join(", "));
            }
            return format!("{}x{} matrix", rows.len(), cols);
        }
        return format!("{} arrays of numbers", rows.len());
    }
    if items.iter().all(|x| x.is_string()) && items.len() <= INLINE_ARRAY_MAX {
        let parts: Vec<String> = items.iter().map(format_value).collect();
        return parts.join(", ");
    }
    if items.len() <= INLINE_ARRAY_MAX {
        let parts: Vec<String> = items.iter().map(format_value).collect();
        return format!("[{}]", parts.join(", "));
    }
    format!("{} entries", items.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn numbers_have_sensible_precision() {
        assert_eq!(format_number(6.0), "6");
        assert_eq!(format_number(0.1234567891), "0.12345679");
        assert_eq!(format_number(0.1 + 0.2), "0.3");
        assert_eq!(format_number(2.0000001), "2.0000001");
        assert_eq!(format_number(123.456789), "123.45679");
        assert_eq!(format_number(1.5e-9), "1.5e-9");
        assert_eq!(format_number(-0.00123456789), "-0.0012345679");
        assert_eq!(format_number(2.5e7), "25000000");
        assert_eq!(format_number(2.5e7 + 0.5), "2.5e7");
        assert_eq!(format_number(0.0), "0");
    }

    #[test]
    fn nested_keys_are_flattened_and_arrays_summarized() {
        let ev = json!({
            "samples": 100000,
            "brackets": { "f1_f0": { "norm": 0.5 } },
            "w": [1.0, 0.0, 0.0],
            "long": (0..20).map(f64::from).collect::<Vec<_>>(),
            "runs": [{ "eps": 0.1 }, { "eps": 0.2 }],
            "A": [[0.0, 1.0], [-2.0, -2.0]],
            "none": null,
        });
        let rows = evidence_rows(&ev);
        let get = |k: &str| rows.iter().find(|r| r.key == k).map(|r| r.value.clone());
        assert_eq!(get("samples").as_deref(), Some("100000"));
        assert_eq!(get("brackets.f1_f0.norm").as_deref(), Some("0.5"));
        assert_eq!(get("w").as_deref(), Some("[1, 0, 0]"));
        assert_eq!(
            get("long").as_deref(),
            Some("20 numbers in [0, 19]: 0, 1, 2, ...")
        );
        assert_eq!(get("runs[1].eps").as_deref(), Some("0.2"));
        assert_eq!(get("A").as_deref(), Some("[[0, 1], [-2, -2]]"));
        assert_eq!(get("none").as_deref(), Some("null"));
    }

    #[test]
    fn arrays_of_records_become_tables() {
        let ev = json!({
            "samples": 3,
            "brackets": [
                { "bracket": "[f1,f0]", "residual": 0.0, "agrees": true },
                { "bracket": "[f2,[f1,f0]]", "residual": 1.5, "agrees": false },
            ],
        });
        let v = evidence_view(&ev);
        assert_eq!(
            v.rows,
            vec![EvidenceRow {
                key: "samples".into(),
                value: "3".into()
            }]
        );
        assert_eq!(v.tables.len(), 1);
        let t = &v.tables[0];
        assert_eq!(t.key, "brackets");
        assert_eq!(t.columns, vec!["bracket", "agrees", "residual"]);
        assert_eq!(t.rows[1], vec!["[f2,[f1,f0]]", "false", "1.5"]);
    }
}
