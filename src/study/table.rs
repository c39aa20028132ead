//! A study's results: one row per point (knobs, error per check, wall time, triangles, steps),
//! the Pareto front of error against wall time, the default setting; as JSON (the table the
//! charts are drawn from, and read back by `fdemtm study --replot`).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One check of a point: the verification row's text, value, tolerance and verdict.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PointCheck {
    pub check: String,
    #[serde(with = "text_f64")]
    pub value: f64,
    #[serde(with = "text_f64")]
    pub tolerance: f64,
    pub pass: bool,
}

/// One point of a study.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StudyPoint {
    pub series: String,
    /// The knobs' values (dotted key -> value) that tell this point from its series' others.
    pub knobs: BTreeMap<String, serde_json::Value>,
    /// The largest value of the checks that contain the study's `error` text (None: the run
    /// failed, or no check matched; infinite: diverged).
    #[serde(with = "text_opt_f64")]
    pub error: Option<f64>,
    pub checks: Vec<PointCheck>,
    /// Every check passed its tolerance.
    pub pass: bool,
    /// Why the run stopped, where it failed (a refused step, a guard, a solver).
    pub failure: Option<String>,
    pub wall_s: f64,
    pub triangles: usize,
    /// Heat steps and explicit mechanical steps of the runs the point made that finished (a
    /// failed run does not reach its summary), per repeat.
    pub heat_steps: u64,
    pub explicit_steps: u64,
    /// The point's settings are the case's own (after the study's `remove` and `set`).
    pub default: bool,
    /// It passed every check and no other such point is both faster and at most as wrong (or
    /// as fast and less wrong).
    pub pareto: bool,
}

/// A study's table.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StudyTable {
    pub case: String,
    pub title: String,
    /// The text of the checks whose largest value is a point's error.
    pub error: String,
    /// The tolerance of those checks (the largest over the points), if any matched.
    #[serde(with = "text_opt_f64")]
    pub tolerance: Option<f64>,
    /// The knob the chart's x axis shows (a stability map); None: the wall time.
    #[serde(default)]
    pub x: Option<String>,
    #[serde(default)]
    pub x_label: Option<String>,
    /// What the chart's y axis shows (`error` when None, `explicit_steps`, `heat_steps`).
    #[serde(default)]
    pub y: Option<String>,
    #[serde(default)]
    pub y_label: Option<String>,
    pub ranks: usize,
    pub points: Vec<StudyPoint>,
}

/// JSON has no infinities or NaN: they are written as the strings "inf", "-inf", "nan" (a
/// diverged point's error, an open verdict's tolerance) and read back.
mod text_f64 {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    pub(super) enum Num {
        Number(f64),
        Text(String),
    }

    pub(super) fn to_num(v: f64) -> Num {
        match v {
            v if v.is_finite() => Num::Number(v),
            v if v.is_nan() => Num::Text("nan".into()),
            v if v > 0.0 => Num::Text("inf".into()),
            _ => Num::Text("-inf".into()),
        }
    }

    pub(super) fn from_num<E: serde::de::Error>(n: Num) -> Result<f64, E> {
        match n {
            Num::Number(v) => Ok(v),
            Num::Text(t) => match t.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "nan" => Ok(f64::NAN),
                _ => Err(E::custom(format!(
                    "'{t}' is not a number, inf, -inf or nan"
                ))),
            },
        }
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        to_num(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        from_num(Num::deserialize(d)?)
    }
}

/// [`text_f64`] for optional values (None: `null`).
mod text_opt_f64 {
    use super::text_f64::{from_num, to_num, Num};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.map(to_num).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<Num>::deserialize(d)?.map(from_num).transpose()
    }
}

/// Marks the Pareto front of (wall time, error) among the points that passed every check and
/// have a positive finite error (a setting that misses a check is no choice, however fast).
pub fn mark_pareto(points: &mut [StudyPoint]) {
    let keys: Vec<Option<(f64, f64)>> = points
        .iter()
        .map(|p| {
            p.error
                .filter(|e| p.pass && e.is_finite() && *e > 0.0)
                .map(|e| (p.wall_s, e))
        })
        .collect();
    for (i, p) in points.iter_mut().enumerate() {
        p.pareto = match keys[i] {
            None => false,
            Some((w, e)) => !keys.iter().enumerate().any(|(j, k)| {
                j != i && k.is_some_and(|(wj, ej)| wj <= w && ej <= e && (wj < w || ej < e))
            }),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(wall: f64, error: Option<f64>) -> StudyPoint {
        StudyPoint {
            series: "s".into(),
            knobs: BTreeMap::new(),
            error,
            checks: Vec::new(),
            pass: true,
            failure: None,
            wall_s: wall,
            triangles: 1,
            heat_steps: 0,
            explicit_steps: 0,
            default: false,
            pareto: false,
        }
    }

    #[test]
    fn infinities_survive_json() {
        let mut p = point(1.0, Some(f64::INFINITY));
        p.checks.push(PointCheck {
            check: "c".into(),
            value: f64::NAN,
            tolerance: f64::INFINITY,
            pass: false,
        });
        let text = serde_json::to_string(&p).unwrap();
        assert!(text.contains("\"error\":\"inf\""), "{text}");
        let back: StudyPoint = serde_json::from_str(&text).unwrap();
        assert_eq!(back.error, Some(f64::INFINITY));
        assert!(back.checks[0].value.is_nan());
        assert_eq!(back.checks[0].tolerance, f64::INFINITY);
        let none: StudyPoint =
            serde_json::from_str(&serde_json::to_string(&point(1.0, None)).unwrap()).unwrap();
        assert_eq!(none.error, None);
    }

    #[test]
    fn front_is_the_undominated_points() {
        let mut p = vec![
            point(1.0, Some(1e-1)),
            point(2.0, Some(1e-2)),
            point(3.0, Some(5e-2)), // dominated by the second
            point(4.0, Some(1e-3)),
            point(0.5, None),       // failed: never on the front
            point(2.0, Some(1e-2)), // equal to the second: both stay
            point(0.1, Some(1e-4)), // fastest and best, but a check failed: not a choice
        ];
        p[6].pass = false;
        mark_pareto(&mut p);
        let front: Vec<bool> = p.iter().map(|q| q.pareto).collect();
        assert_eq!(front, [true, true, false, true, false, true, false]);
    }
}
