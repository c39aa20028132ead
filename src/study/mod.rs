//! `fdemtm study CASE`: the sweep a case declares in its `[study]` table (`spec.rs`) over the
//! knobs that trade time for accuracy (element size, heat scheme and step, step safety,
//! penalties, tolerances, joint mode, equilibrium path). Every point is the case with the
//! point's dotted keys set (`keys.rs`), run through the case's verification driver
//! (`crate::verify::run_case`) and timed; its error is the largest value of the checks whose
//! text contains the study's `error`. The table (`table.rs`: knobs, checks, wall time,
//! triangles, steps, the Pareto front of error against wall time, the default setting) is
//! written as JSON and drawn as a PNG (`crate::io::study_chart`); with `x` set the chart is a
//! stability map: the error against that knob (no Pareto front). A point whose run fails (a
//! refused step, a guard, a solver) is a row with its failure, not an error of the study.
//!
//! Cost: the sum of the points' runs; the points run one after another, each on all ranks.

pub mod keys;
pub mod spec;
pub mod table;

pub use spec::StudySpec;
pub use table::{mark_pareto, PointCheck, StudyPoint, StudyTable};

use crate::case;
use crate::comm::Comm;
use crate::model::build_mesh;
use crate::step::tally;
use crate::verify::{self, VerifyOptions};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;
use toml::{Table, Value};

/// Runs the study of the case file `path` (collective); `only` keeps the series whose label
/// contains it; each point's wall time is the fastest of `repeat` runs; `progress` prints a
/// line per point on rank 0.
pub fn run(
    comm: &Comm,
    path: &Path,
    only: Option<&str>,
    repeat: usize,
    progress: bool,
) -> Result<StudyTable, String> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{file}: cannot read the case file: {e}"))?;
    let doc: Table = toml::from_str(&text).map_err(|e| format!("{file}: {}", e.message()))?;
    let spec = StudySpec::from_case(&doc, &file)?;
    let base = base_case(&doc, &spec).map_err(|e| format!("{file}: {e}"))?;
    let mut points = Vec::new();
    let mut tolerance: Option<f64> = None;
    let mut name = String::new();
    let all = spec.points();
    let todo: Vec<_> = all
        .iter()
        .filter(|p| only.is_none_or(|o| spec.series[p.series].label.contains(o)))
        .collect();
    if todo.is_empty() {
        return Err(format!(
            "{file}: no study series matches '{}'",
            only.unwrap_or("")
        ));
    }
    for (i, p) in todo.iter().enumerate() {
        let label = &spec.series[p.series].label;
        let mut d = base.clone();
        let removed = &spec.series[p.series].remove;
        for k in removed {
            keys::remove(&mut d, k)
                .map_err(|e| format!("{file}: study series '{label}': remove: {e}"))?;
        }
        for (k, v) in &p.overrides {
            keys::set(&mut d, k, v.clone())
                .map_err(|e| format!("{file}: study series '{label}': {e}"))?;
        }
        let default = removed.is_empty()
            && p.overrides
                .iter()
                .all(|(k, v)| keys::get(&base, k).is_some_and(|b| keys::same(b, v)));
        let point_text = toml::to_string(&d).map_err(|e| format!("{file}: {e}"))?;
        let scene = case::load_str(&point_text, path).map_err(|e| {
            format!(
                "study series '{label}', point {}: {e}",
                describe_point(&p.knobs)
            )
        })?;
        name = scene.name.clone();
        let triangles = build_mesh(&scene)?.quality.n_triangles;
        let [h0, e0] = tally::steps_so_far();
        // the fastest of `repeat` runs (the same result every time: the runs are repeatable)
        let mut wall_s = f64::INFINITY;
        let mut result = Err(String::new());
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            result = verify::run_case(comm, &scene, &VerifyOptions::default());
            wall_s = wall_s.min(comm.max(start.elapsed().as_secs_f64()));
        }
        let [h1, e1] = tally::steps_so_far();
        let runs = repeat.max(1) as u64;
        let (checks, failure) = match result {
            Ok(rows) => (
                rows.into_iter()
                    .map(|r| PointCheck {
                        check: r.check,
                        value: r.value,
                        tolerance: r.tolerance,
                        pass: r.pass,
                    })
                    .collect::<Vec<_>>(),
                None,
            ),
            Err(e) => (Vec::new(), Some(e)),
        };
        let matched: Vec<&PointCheck> = checks
            .iter()
            .filter(|c| c.check.contains(&spec.error))
            .collect();
        let error = matched
            .iter()
            .map(|c| c.value)
            .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
        for c in &matched {
            tolerance = Some(tolerance.map_or(c.tolerance, |t| t.max(c.tolerance)));
        }
        let pass = failure.is_none() && !checks.is_empty() && checks.iter().all(|c| c.pass);
        if progress && comm.is_root() {
            let what = match (&failure, error) {
                (Some(f), _) => format!("failed: {f}"),
                (None, Some(e)) => format!("error {e:.3e}"),
                (None, None) => format!("no check contains '{}'", spec.error),
            };
            eprintln!(
                "study {name}: {}/{} {label} {}: {what}, {wall_s:.2} s{}",
                i + 1,
                todo.len(),
                describe_point(&p.knobs),
                if default { " (default)" } else { "" }
            );
        }
        points.push(StudyPoint {
            series: label.clone(),
            knobs: p
                .knobs
                .iter()
                .map(|(k, v)| (k.clone(), json_of(v)))
                .collect::<BTreeMap<_, _>>(),
            error,
            checks,
            pass,
            failure,
            wall_s,
            triangles,
            heat_steps: (h1 - h0) / runs,
            explicit_steps: (e1 - e0) / runs,
            default,
            pareto: false,
        });
    }
    if spec.x.is_none() && spec.y.as_deref().is_none_or(|y| y == "error") {
        mark_pareto(&mut points);
    }
    Ok(StudyTable {
        case: name,
        title: spec.title.clone(),
        error: spec.error.clone(),
        tolerance,
        x: spec.x.clone(),
        x_label: spec.x_label.clone(),
        y: spec.y.clone(),
        y_label: spec.y_label.clone(),
        ranks: comm.size(),
        points,
    })
}

/// The case without its `[study]` table, with the study's `remove` and `set` applied.
fn base_case(doc: &Table, spec: &StudySpec) -> Result<Table, String> {
    let mut base = doc.clone();
    base.remove("study");
    without_accepted(&mut base);
    for k in &spec.remove {
        keys::remove(&mut base, k).map_err(|e| format!("study.remove: {e}"))?;
    }
    for (k, v) in &spec.set {
        keys::set(&mut base, k, v.clone()).map_err(|e| format!("study.set: {e}"))?;
    }
    Ok(base)
}

/// `doc` without the values its verification accepted (`verify.accepted` and every check's,
/// order's and finest check's `accepted`): they are of the case as written, not of a point.
pub fn without_accepted(doc: &mut Table) {
    let Some(Value::Table(v)) = doc.get_mut("verify") else {
        return;
    };
    v.remove("accepted");
    let unset = |t: &mut Table| {
        t.remove("accepted");
    };
    if let Some(Value::Array(a)) = v.get_mut("check") {
        a.iter_mut().filter_map(Value::as_table_mut).for_each(unset);
    }
    if let Some(Value::Table(o)) = v.get_mut("order") {
        o.remove("accepted");
        if let Some(Value::Array(f)) = o.get_mut("finest") {
            f.iter_mut().filter_map(Value::as_table_mut).for_each(unset);
        }
    }
}

/// `key = value, ...` of a point's knobs (the last part of each dotted key): for the knobs of a
/// point to run (`(String, toml::Value)`) and of a point run (`StudyPoint::knobs`) alike.
pub fn describe<'a, V: std::fmt::Display + 'a>(
    knobs: impl IntoIterator<Item = (&'a String, &'a V)>,
) -> String {
    knobs
        .into_iter()
        .map(|(k, v)| format!("{} = {v}", k.rsplit('.').next().unwrap_or(k)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// [`describe`] of a point to run, `(no knobs)` where its series has none.
fn describe_point(knobs: &[(String, Value)]) -> String {
    match knobs.is_empty() {
        true => "(no knobs)".into(),
        false => describe(knobs.iter().map(|(k, v)| (k, v))),
    }
}

fn json_of(v: &Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}
