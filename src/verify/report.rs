//! Verification rows: the printed table and the JSON array (`case`, `check`, `value`,
//! `tolerance`, `pass`, `wall_s`, and `accepted` where the case file records the value it
//! gave when it was last accepted); the rows that drifted from their accepted values.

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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accepted: Option<f64>,
    /// Passes at or above the tolerance.
    pub at_least: bool,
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
            accepted: None,
            at_least: how == Check::AtLeast,
        }
    }

    /// The row with the value its case accepted last.
    pub fn with_accepted(mut self, accepted: Option<f64>) -> Row {
        self.accepted = accepted;
        self
    }

    /// Whether the value moved from the accepted one by more than 5% of it plus 1% of the
    /// tolerance (round-off-level values move freely below that).
    pub fn drifted(&self) -> bool {
        self.accepted.is_some_and(|a| {
            let both_inf = a.is_infinite() && self.value == a;
            let d = (self.value - a).abs();
            !both_inf && (d.is_nan() || d > 0.05 * a.abs() + 0.01 * self.tolerance.abs())
        })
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
    let recorded = |case: &str| rows.iter().any(|r| r.case == case && r.accepted.is_some());
    let missing = rows
        .iter()
        .filter(|r| r.accepted.is_none() && recorded(&r.case))
        .count();
    if missing > 0 {
        s += &format!(
            "warning: {missing} checks of cases that record accepted values have none (new or changed checks): \
             record them with scripts/accept-verification\n"
        );
    }
    let drifted: Vec<&Row> = rows.iter().filter(|r| r.drifted()).collect();
    if !drifted.is_empty() {
        s += &format!(
            "warning: {} checks drifted from the values their case files accepted (update `accepted` once the change is understood):\n",
            drifted.len()
        );
        for r in drifted {
            s += &format!(
                "  {}: {}: {:.4e} (accepted {:.4e})\n",
                r.case,
                r.check,
                r.value,
                r.accepted.unwrap_or(f64::NAN)
            );
        }
    }
    s
}

/// The rows as a JSON array.
pub fn json(rows: &[Row]) -> String {
    serde_json::to_string_pretty(rows).expect("rows serialise")
}

/// The group of the README's verification tables a case belongs to.
pub fn group_of(case: &str) -> &'static str {
    if ["steady_", "transient_", "heat_"]
        .iter()
        .any(|p| case.starts_with(p))
    {
        "heat"
    } else if case.starts_with("contact_") {
        "contact"
    } else {
        "mechanics"
    }
}

/// A number in three significant digits: plain between 1e-3 and 1e4, else in e-notation.
fn sig3(x: f64) -> String {
    match x.abs() {
        a if !a.is_finite() || a == 0.0 || (x.fract() == 0.0 && a < 1e6) => format!("{x}"),
        a if (1e-2..1e4).contains(&a) => {
            let d = (2 - a.log10().floor() as i32).max(0) as usize;
            let s = format!("{x:.d$}");
            match s.contains('.') {
                true => s.trim_end_matches('0').trim_end_matches('.').to_string(),
                false => s,
            }
        }
        _ => {
            let s = format!("{x:.2e}");
            let (m, e) = s.split_once('e').expect("e-notation");
            format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
        }
    }
}

/// A check's text without its parenthesised counts and measured figures (steps, breakages,
/// triangles: they may differ on other rank counts), so the tables do not depend on them.
fn stable_text(check: &str) -> String {
    let mut out = String::new();
    let mut rest = check;
    while let Some(a) = rest.find(" (") {
        // the balanced group from the " ("
        let mut depth = 0;
        let end = rest[a + 1..].char_indices().find_map(|(i, c)| {
            depth += (c == '(') as i32 - (c == ')') as i32;
            (depth == 0).then_some(a + 1 + i + 1)
        });
        let Some(end) = end else { break };
        out += &rest[..a];
        if !rest[a..end].chars().any(|c| c.is_ascii_digit()) {
            out += &rest[a..end];
        }
        rest = &rest[end..];
    }
    out + rest
}

/// The markdown table of one group: every check of its cases, with the value the case file
/// accepted (the measured one where none is recorded) and the tolerance.
pub fn readme_table(rows: &[Row], group: &str) -> String {
    let mut s = String::from("| case | check | value | tolerance |\n|---|---|---|---|\n");
    for r in rows.iter().filter(|r| group_of(&r.case) == group) {
        let how = if r.at_least { ">=" } else { "<=" };
        s += &format!(
            "| {} | {} | {} | {how} {} |\n",
            r.case,
            stable_text(&r.check).replace('|', "\\|"),
            sig3(r.accepted.unwrap_or(r.value)),
            sig3(r.tolerance)
        );
    }
    s
}

/// `text` (the README) with every table between `<!-- verification table: GROUP -->` and
/// `<!-- end of verification table -->` generated from `rows`.
pub fn with_tables(text: &str, rows: &[Row]) -> Result<String, String> {
    const OPEN: &str = "<!-- verification table: ";
    const CLOSE: &str = "<!-- end of verification table -->";
    let (mut out, mut rest, mut n) = (String::new(), text, 0);
    while let Some(a) = rest.find(OPEN) {
        let head_end = a
            + rest[a..]
                .find("-->")
                .ok_or("an unclosed verification table marker")?
            + 3;
        let group = rest[a + OPEN.len()..head_end - 3].trim();
        let b = head_end
            + rest[head_end..]
                .find(CLOSE)
                .ok_or_else(|| format!("the {group} verification table has no end marker"))?;
        out += &rest[..head_end];
        out += "\n";
        out += &readme_table(rows, group);
        rest = &rest[b..];
        n += 1;
    }
    if n == 0 {
        return Err("no verification table markers ('<!-- verification table: heat -->' ... '<!-- end of verification table -->')".into());
    }
    Ok(out + rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_drop_measured_figures_and_keep_formulas() {
        assert_eq!(
            stable_text(
                "r8 (448 triangles): 2 P / (pi D) vs f_t (a (1+nu) b) (1 = yes; 37 breakages)"
            ),
            "r8: 2 P / (pi D) vs f_t"
        );
        assert_eq!(sig3(2.2559e-14), "2.26e-14");
        assert_eq!(sig3(1e-9), "1e-9");
        assert_eq!(sig3(0.0124), "0.0124");
        assert_eq!(sig3(137.0), "137");
        assert_eq!(sig3(f64::INFINITY), "inf");
        let r = Row::new("steady_strip", "max |e|", 1.0, 2.0, Check::AtMost, 0.0)
            .with_accepted(Some(1.04));
        assert!(!r.drifted() && r.clone().with_accepted(Some(1.2)).drifted());
        let md = "a\n<!-- verification table: heat -->\nold\n<!-- end of verification table -->\nb";
        let t = with_tables(md, &[r]).unwrap();
        assert!(
            t.contains("| steady_strip | max \\|e\\| | 1.04 | <= 2 |\n<!-- end"),
            "{t}"
        );
        assert!(with_tables("no markers", &[]).is_err());
    }
}
