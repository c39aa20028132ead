//! The `[study]` table of a case file: which knobs a sweep turns, grouped into series (one per
//! method), and how a point's error is read from the verification checks.
//!
//! ```toml
//! [study]
//! title = "transient strip: error against wall time"
//! error = "relative L2 error"          # a point's error: the largest check containing this
//! remove = ["thermal.adaptive"]        # dotted keys taken out of the case for every point
//! set = { "verify.tolerance" = 1.0 }   # and set for every point
//! x = "verify.params.step_factor"      # optional: chart against this knob, not wall time
//! x_label = "step / stable limit"
//! y = "explicit_steps"                  # optional: chart this (error, explicit_steps, heat_steps)
//! y_label = "..."                       # optional: the chart's y axis (default: the error text)
//!
//! [[study.series]]
//! label = "backward Euler"
//! remove = ["thermal.adaptive"]       # optional: dotted keys taken out for this series
//! set = { "thermal.scheme" = "backward_euler" }
//! knobs = { "mesh.element_size" = [0.01, 0.005], "thermal.time_step" = [8.0, 2.0] }
//! ```
//!
//! A series runs every combination of its knobs (the first knob varies slowest).

use toml::{Table, Value};

/// One series: a label, the keys it sets, and the knobs whose combinations it runs.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesSpec {
    pub label: String,
    /// Dotted keys taken out of the case for this series' points (before its `set`).
    pub remove: Vec<String>,
    pub set: Vec<(String, Value)>,
    pub knobs: Vec<(String, Vec<Value>)>,
}

/// The parsed `[study]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct StudySpec {
    pub title: String,
    pub error: String,
    pub remove: Vec<String>,
    pub set: Vec<(String, Value)>,
    pub series: Vec<SeriesSpec>,
    /// Chart against this knob (a stability map) instead of the wall time.
    pub x: Option<String>,
    pub x_label: Option<String>,
    /// What the chart's y axis shows: `error` (default), `explicit_steps` or `heat_steps`.
    pub y: Option<String>,
    pub y_label: Option<String>,
}

/// One point of a series: its overrides in order (series keys, then knobs).
#[derive(Clone, Debug, PartialEq)]
pub struct PointSpec {
    pub series: usize,
    pub overrides: Vec<(String, Value)>,
    /// The knobs' values alone (what tells the series' points apart).
    pub knobs: Vec<(String, Value)>,
}

impl StudySpec {
    /// Reads `[study]` from a case document; every error names the key (`file` for context).
    pub fn from_case(doc: &Table, file: &str) -> Result<StudySpec, String> {
        let err = |key: &str, what: &str| format!("{file}: study.{key}: {what}");
        let st = match doc.get("study") {
            Some(Value::Table(t)) => t,
            Some(_) => return Err(format!("{file}: `study` must be a table")),
            None => {
                return Err(format!(
                "{file}: no [study] table: this case declares no sweep (see `fdemtm study --help`)"
            ))
            }
        };
        for k in st.keys() {
            if ![
                "title", "error", "remove", "set", "series", "x", "x_label", "y", "y_label",
            ]
            .contains(&k.as_str())
            {
                return Err(err(
                    k,
                    "unknown key (title, error, remove, set, series, x, x_label, y, y_label)",
                ));
            }
        }
        let text = |key: &str, t: &Table| -> Result<Option<String>, String> {
            match t.get(key) {
                None => Ok(None),
                Some(Value::String(s)) if !s.is_empty() => Ok(Some(s.clone())),
                Some(_) => Err(err(key, "must be a non-empty string")),
            }
        };
        let error = text("error", st)?.ok_or_else(|| {
            err(
                "error",
                "is required: the text of the checks whose largest value is a point's error",
            )
        })?;
        let title =
            text("title", st)?.unwrap_or_else(|| format!("{file}: error against wall time"));
        let remove = match st.get("remove") {
            None => Vec::new(),
            Some(Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    Value::String(s) => Ok(s.clone()),
                    _ => Err(err("remove", "must be an array of dotted keys")),
                })
                .collect::<Result<_, _>>()?,
            Some(_) => return Err(err("remove", "must be an array of dotted keys")),
        };
        let set = pairs(st.get("set"), &|w| err("set", w))?;
        let series_v = match st.get("series") {
            Some(Value::Array(a)) if !a.is_empty() => a,
            _ => {
                return Err(err(
                    "series",
                    "is required: one [[study.series]] per method",
                ))
            }
        };
        let mut series = Vec::new();
        for (i, s) in series_v.iter().enumerate() {
            let e = |k: &str, w: &str| err(&format!("series.{i}.{k}"), w);
            let Value::Table(t) = s else {
                return Err(e("", "must be a table"));
            };
            for k in t.keys() {
                if !["label", "remove", "set", "knobs"].contains(&k.as_str()) {
                    return Err(e(k, "unknown key (label, remove, set, knobs)"));
                }
            }
            let label = match t.get("label") {
                Some(Value::String(s)) if !s.is_empty() => s.clone(),
                _ => return Err(e("label", "is required (a non-empty string)")),
            };
            let remove = match t.get("remove") {
                None => Vec::new(),
                Some(Value::Array(a)) => a
                    .iter()
                    .map(|v| {
                        v.as_str()
                            .map(String::from)
                            .ok_or_else(|| e("remove", "must be an array of dotted keys"))
                    })
                    .collect::<Result<_, _>>()?,
                Some(_) => return Err(e("remove", "must be an array of dotted keys")),
            };
            let set = pairs(t.get("set"), &|w| e("set", w))?;
            let knobs = match t.get("knobs") {
                None => Vec::new(),
                Some(Value::Table(k)) => k
                    .iter()
                    .map(|(key, v)| match v {
                        Value::Array(a) if !a.is_empty() => Ok((key.clone(), a.clone())),
                        _ => Err(e(
                            &format!("knobs.{key}"),
                            "must be a non-empty array of values",
                        )),
                    })
                    .collect::<Result<_, _>>()?,
                Some(_) => return Err(e("knobs", "must be a table of arrays")),
            };
            series.push(SeriesSpec {
                label,
                remove,
                set,
                knobs,
            });
        }
        let mut labels: Vec<&str> = series.iter().map(|s| s.label.as_str()).collect();
        labels.sort_unstable();
        if let Some(w) = labels.windows(2).find(|w| w[0] == w[1]) {
            return Err(err(
                "series",
                &format!("the label '{}' is used twice", w[0]),
            ));
        }
        let x = text("x", st)?;
        if let Some(x) = &x {
            if let Some(s) = series.iter().find(|s| !s.knobs.iter().any(|(k, _)| k == x)) {
                return Err(err(
                    "x",
                    &format!("'{x}' is not a knob of the series '{}'", s.label),
                ));
            }
        }
        let x_label = text("x_label", st)?;
        let y_label = text("y_label", st)?;
        let y = text("y", st)?;
        if let Some(y) = &y {
            if !["error", "explicit_steps", "heat_steps"].contains(&y.as_str()) {
                return Err(err(
                    "y",
                    &format!("'{y}' is none of error, explicit_steps, heat_steps"),
                ));
            }
        }
        Ok(StudySpec {
            title,
            error,
            remove,
            set,
            series,
            x,
            x_label,
            y,
            y_label,
        })
    }

    /// Every point of every series, in order.
    pub fn points(&self) -> Vec<PointSpec> {
        let mut out = Vec::new();
        for (si, s) in self.series.iter().enumerate() {
            let mut combos: Vec<Vec<(String, Value)>> = vec![Vec::new()];
            for (key, values) in &s.knobs {
                combos = combos
                    .into_iter()
                    .flat_map(|c| {
                        values.iter().map(move |v| {
                            let mut c = c.clone();
                            c.push((key.clone(), v.clone()));
                            c
                        })
                    })
                    .collect();
            }
            for knobs in combos {
                let mut overrides = s.set.clone();
                overrides.extend(knobs.iter().cloned());
                out.push(PointSpec {
                    series: si,
                    overrides,
                    knobs,
                });
            }
        }
        out
    }
}

/// An inline table of dotted keys and values.
fn pairs(v: Option<&Value>, err: &dyn Fn(&str) -> String) -> Result<Vec<(String, Value)>, String> {
    match v {
        None => Ok(Vec::new()),
        Some(Value::Table(t)) => Ok(t.iter().map(|(k, v)| (k.clone(), v.clone())).collect()),
        Some(_) => Err(err("must be a table of dotted keys and values")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<StudySpec, String> {
        StudySpec::from_case(&toml::from_str(text).unwrap(), "case.toml")
    }

    #[test]
    fn series_expand_to_every_combination() {
        let s = spec(
            "[study]\nerror = \"L2\"\nremove = [\"a.b\"]\n\
             [[study.series]]\nlabel = \"one\"\nset = { \"thermal.scheme\" = \"explicit\" }\n\
             knobs = { \"mesh.element_size\" = [1.0, 2.0], \"thermal.time_step\" = [3, 4, 5] }\n\
             [[study.series]]\nlabel = \"two\"\n",
        )
        .unwrap();
        assert_eq!(s.remove, vec!["a.b".to_string()]);
        let p = s.points();
        assert_eq!(p.len(), 7);
        assert_eq!(p[0].overrides.len(), 3);
        assert_eq!(p[0].overrides[0].0, "thermal.scheme");
        assert_eq!(p[0].knobs.len(), 2);
        assert_eq!(p[6].series, 1);
        assert!(p[6].overrides.is_empty());
        // the first knob varies slowest
        assert_eq!(p[2].knobs[0].1, Value::Float(1.0));
        assert_eq!(p[3].knobs[0].1, Value::Float(2.0));
    }

    #[test]
    fn bad_tables_name_the_key() {
        let e = spec("[study]\nerror = \"x\"\n").unwrap_err();
        assert!(e.contains("study.series"), "{e}");
        let e = spec("[study]\n[[study.series]]\nlabel = \"a\"\n").unwrap_err();
        assert!(e.contains("study.error"), "{e}");
        let e = spec("[study]\nerror = \"x\"\ncolour = 1\n[[study.series]]\nlabel = \"a\"\n")
            .unwrap_err();
        assert!(e.contains("study.colour: unknown key"), "{e}");
        let e = spec(
            "[study]\nerror = \"x\"\n[[study.series]]\nlabel = \"a\"\nknobs = { \"h\" = [] }\n",
        )
        .unwrap_err();
        assert!(e.contains("study.series.0.knobs.h"), "{e}");
        let e = spec(
            "[study]\nerror = \"x\"\n[[study.series]]\nlabel = \"a\"\n[[study.series]]\nlabel = \"a\"\n",
        )
        .unwrap_err();
        assert!(e.contains("used twice"), "{e}");
        let e =
            StudySpec::from_case(&toml::from_str("name = \"x\"").unwrap(), "c.toml").unwrap_err();
        assert!(e.contains("no [study] table"), "{e}");
    }
}
