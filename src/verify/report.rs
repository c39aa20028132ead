//! Verification rows: the printed table and the JSON array (`case`, `check`, `value`,
//! `tolerance`, `pass`, `wall_s`).

use serde::Serialize;

/// How a measured value is compared with its tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// Pass when value <= tolerance (errors).
    AtMost,
    /// Pass when value >= tolerance (orders of convergence).
    AtLeast,
}

/// One verification result.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Row {
    pub case: String,
    pub check: String,
    pub value: f64,
    pub tolerance: f64,
    pub pass: bool,
    pub wall_s: f64,
}

impl Row {
    pub fn new(
        case: &str,
        check: &str,
        value: f64,
        tolerance: f64,
        how: Check,
        wall_s: f64,
    ) -> Row {
        // NaN never passes; an infinite value passes an AtLeast check (a divergence, say)
        let pass = !value.is_nan()
            && match how {
                Check::AtMost => value <= tolerance,
                Check::AtLeast => value >= tolerance,
            };
        Row {
            case: case.into(),
            check: check.into(),
            value,
            tolerance,
            pass,
            wall_s,
        }
    }
}

/// The table as text.
pub fn table(rows: &[Row]) -> String {
    let wc = rows.iter().map(|r| r.case.len()).max().unwrap_or(4).max(4);
    let wk = rows.iter().map(|r| r.check.len()).max().unwrap_or(5).max(5);
    let mut s = format!(
        "{:<wc$}  {:<wk$}  {:>12}  {:>12}  {:>4}  {:>8}\n",
        "case", "check", "value", "tolerance", "pass", "wall_s"
    );
    for r in rows {
        s += &format!(
            "{:<wc$}  {:<wk$}  {:>12.4e}  {:>12.4e}  {:>4}  {:>8.2}\n",
            r.case,
            r.check,
            r.value,
            r.tolerance,
            if r.pass { "yes" } else { "NO" },
            r.wall_s
        );
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    s += &format!("{} passed, {} failed\n", rows.len() - failed, failed);
    s
}

/// The rows as a JSON array.
pub fn json(rows: &[Row]) -> String {
    serde_json::to_string_pretty(rows).expect("rows serialise")
}
