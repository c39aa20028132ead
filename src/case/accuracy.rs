//! Accuracy targets (`[accuracy]`): a case may give the error it needs instead of the knobs
//! that buy it, and the case is completed, before it is validated, from the measured
//! speed-accuracy front of its kind of scene (the study tables of `docs/studies/`, built in):
//!
//! - `temperature = E`: the relative L2 error of a transient temperature field. The front is
//!   the transient strip's (`cases/verify/transient_strip.toml`: a sharp jump at its ends); the
//!   fastest point whose largest error is at most `E` gives `thermal.scheme`,
//!   `thermal.time_step` and `mesh.element_size`, scaled to this scene by the heat's
//!   penetration depth over the run, `l = sqrt(kappa t_end)` (the element size with `l`, the
//!   step with `t_end`: the strip's own errors are the same for every scene similar to it).
//! - `stress = E`: the thermal stress's largest band error over its peak. The front is the
//!   hollow cylinder's (`cases/verify/hollow_cylinder_stress.toml`); its fastest point at most
//!   `E` gives `fracture.joints`, the joint penalty (as a multiple of each material's Young
//!   modulus) and `mesh.element_size`, scaled by the square root of the domain's area.
//!
//! Knobs the case sets by hand are kept (a point of the front is then picked among those of
//! that setting, or the case's value replaces the point's, with a note when it is coarser).
//! Every choice comes back as a sentence saying what was chosen and why (`fdemtm run` prints
//! them). What does not transfer: other boundary conditions, sources or geometry change the
//! error; check the picked setting with a verification case where the scene matters.

use crate::study::{describe, keys, StudyPoint, StudyTable};
use toml::{Table, Value};

const HEAT_TABLE: &str = include_str!("../../docs/studies/transient_strip_study.json");
const HEAT_CASE: &str = include_str!("../../cases/verify/transient_strip.toml");
const STRESS_TABLE: &str = include_str!("../../docs/studies/hollow_cylinder_stress_study.json");
const STRESS_CASE: &str = include_str!("../../cases/verify/hollow_cylinder_stress.toml");

/// Completes `doc` from its `[accuracy]` table (removed); returns what was chosen, one
/// sentence per target. `Ok(empty)` without the table.
pub fn apply(doc: &mut Table) -> Result<Vec<String>, String> {
    let Some(acc) = doc.remove("accuracy") else {
        return Ok(Vec::new());
    };
    let err = |key: &str, what: &str| format!("accuracy.{key}: {what}");
    let Value::Table(acc) = acc else {
        return Err("`accuracy` must be a table".into());
    };
    let mut notes = Vec::new();
    for (key, v) in &acc {
        let target = match v {
            Value::Float(x) if *x > 0.0 && x.is_finite() => *x,
            Value::Integer(i) if *i > 0 => *i as f64,
            _ => {
                return Err(err(
                    key,
                    "must be a positive number (the largest error allowed)",
                ))
            }
        };
        match key.as_str() {
            "temperature" => notes.push(heat(doc, target).map_err(|e| err(key, &e))?),
            "stress" => notes.push(stress(doc, target).map_err(|e| err(key, &e))?),
            _ => return Err(err(key, "unknown target (temperature, stress)")),
        }
    }
    Ok(notes)
}

fn front(table: &str, case: &str) -> (StudyTable, Table) {
    let t: StudyTable = serde_json::from_str(table).expect("the built-in study table parses");
    let c: Table = toml::from_str(case).expect("the built-in study case parses");
    (t, c)
}

fn num(doc: &Table, key: &str) -> Option<f64> {
    match keys::get(doc, key)? {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn need(doc: &Table, key: &str) -> Result<f64, String> {
    num(doc, key).ok_or_else(|| format!("needs `{key}` (a number) to scale the front"))
}

/// The heat diffusivity of the first material (m^2/s).
fn diffusivity(doc: &Table) -> Result<f64, String> {
    let k = need(doc, "material.0.conductivity")?;
    let rho = need(doc, "material.0.density")?;
    let c = need(doc, "material.0.specific_heat")?;
    Ok(k / (rho * c))
}

/// The area of a generated mesh's domain (m^2).
fn area(doc: &Table) -> Result<f64, String> {
    let g = match keys::get(doc, "mesh.generator") {
        Some(Value::String(g)) => g.as_str(),
        _ => {
            return Err("needs a generated mesh (mesh.generator) to scale the element size".into())
        }
    };
    let pi = std::f64::consts::PI;
    Ok(match g {
        "rectangle" | "block" => need(doc, "mesh.width")? * need(doc, "mesh.height")?,
        "annulus" => {
            pi * (need(doc, "mesh.outer_radius")?.powi(2) - need(doc, "mesh.inner_radius")?.powi(2))
        }
        "disk" => pi * need(doc, "mesh.radius")?.powi(2),
        "plate_with_hole" => {
            need(doc, "mesh.width")? * need(doc, "mesh.height")?
                - pi * need(doc, "mesh.radius")?.powi(2)
        }
        other => return Err(format!("cannot scale the front to the '{other}' generator")),
    })
}

/// The fastest point meeting `target` among those `keep` accepts.
fn fastest<'a>(
    t: &'a StudyTable,
    target: f64,
    keep: &dyn Fn(&StudyPoint) -> bool,
) -> Option<&'a StudyPoint> {
    t.points
        .iter()
        .filter(|p| p.pass && p.error.is_some_and(|e| e <= target) && keep(p))
        .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
}

/// The series' `set` values of a point's series, read back from the built-in case.
fn series_set(case: &Table, label: &str) -> Vec<(String, Value)> {
    let Some(Value::Array(series)) = keys::get(case, "study.series") else {
        return Vec::new();
    };
    series
        .iter()
        .filter_map(|s| s.as_table())
        .find(|s| s.get("label").and_then(|l| l.as_str()) == Some(label))
        .and_then(|s| s.get("set").and_then(|v| v.as_table()))
        .map(|t| t.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
        .unwrap_or_default()
}

fn knob(p: &StudyPoint, key: &str) -> Option<f64> {
    p.knobs.get(key).and_then(|v| v.as_f64())
}

/// Sets `key` unless the case has it; returns the value the scene will have and whether it
/// was chosen.
fn choose(doc: &mut Table, key: &str, v: Value) -> Result<(Value, bool), String> {
    if let Some(mine) = keys::get(doc, key) {
        return Ok((mine.clone(), false));
    }
    keys::set(doc, key, v.clone())?;
    Ok((v, true))
}

fn say(key: &str, (v, chosen): &(Value, bool)) -> String {
    format!(
        "{key} = {v}{}",
        if *chosen {
            ""
        } else {
            " (as the case sets it)"
        }
    )
}

fn heat(doc: &mut Table, target: f64) -> Result<String, String> {
    let (t, case) = front(HEAT_TABLE, HEAT_CASE);
    let l_ref = (diffusivity(&case)? * need(&case, "time.end")?).sqrt();
    let t_end = need(doc, "time.end")?;
    let l = (diffusivity(doc)? * t_end).sqrt();
    let t_ref = need(&case, "time.end")?;
    let scheme_of = |p: &StudyPoint| {
        series_set(&case, &p.series)
            .into_iter()
            .find(|(k, _)| k == "thermal.scheme")
            .and_then(|(_, v)| v.as_str().map(String::from))
    };
    let hand_scheme = keys::get(doc, "thermal.scheme").and_then(|v| v.as_str().map(String::from));
    let p = fastest(&t, target, &|p| {
        hand_scheme.is_none() || scheme_of(p) == hand_scheme
    })
    .ok_or_else(|| {
        format!(
            "no setting of the transient-heat front reaches a temperature error of {target:e}{}",
            hand_scheme
                .as_ref()
                .map_or(String::new(), |s| format!(" with thermal.scheme = \"{s}\""))
        )
    })?;
    let scheme = scheme_of(p).ok_or("the front's point has no scheme")?;
    let s = choose(doc, "thermal.scheme", Value::String(scheme.clone()))?;
    let h_pt =
        knob(p, "mesh.element_size").ok_or("the front's point has no element size")? * l / l_ref;
    let h = choose(doc, "mesh.element_size", Value::Float(round3(h_pt)))?;
    let mut said = vec![say("thermal.scheme", &s), say("mesh.element_size", &h)];
    if let Some(dt) = knob(p, "thermal.time_step") {
        let d = choose(
            doc,
            "thermal.time_step",
            Value::Float(round3(dt * t_end / t_ref)),
        )?;
        said.push(say("thermal.time_step", &d));
    }
    let mut note = format!(
        "accuracy: temperature error <= {target:e}: {} (the fastest point of the transient-heat \
         front that meets it: {} {}, error {:.2e} on the strip, scaled by the heat's \
         penetration depth sqrt(kappa t_end) = {l:.3e} m against the strip's {l_ref:.3e} m)",
        said.join(", "),
        p.series,
        describe(&p.knobs),
        p.error.unwrap_or(f64::NAN)
    );
    if let Some(v) = h.0.as_float().or(h.0.as_integer().map(|i| i as f64)) {
        if !h.1 && v > 1.05 * h_pt {
            note += &format!(
                "; the case's element size is coarser than the point's {h_pt:.3e} m: the error may exceed the target"
            );
        }
    }
    Ok(note)
}

fn stress(doc: &mut Table, target: f64) -> Result<String, String> {
    let (t, case) = front(STRESS_TABLE, STRESS_CASE);
    let e_ref = need(&case, "material.0.young_modulus")?;
    let l_ref = area(&case)?.sqrt();
    let l = area(doc)?.sqrt();
    let hand_joints = keys::get(doc, "fracture.joints").and_then(|v| v.as_str().map(String::from));
    let joints_of = |p: &StudyPoint| {
        series_set(&case, &p.series)
            .into_iter()
            .find(|(k, _)| k == "fracture.joints")
            .and_then(|(_, v)| v.as_str().map(String::from))
            .unwrap_or_else(|| "penalty".into())
    };
    let p = fastest(&t, target, &|p| {
        // the front's Newton points only (the relaxation is never the faster at an error)
        let newton = series_set(&case, &p.series)
            .iter()
            .all(|(k, v)| k != "mechanics.equilibrium" || v.as_str() == Some("newton"));
        newton && hand_joints.as_ref().is_none_or(|j| *j == joints_of(p))
    })
    .ok_or_else(|| {
        format!("no setting of the thermal-stress front reaches a stress error of {target:e}")
    })?;
    let joints = joints_of(p);
    let j = choose(doc, "fracture.joints", Value::String(joints.clone()))?;
    let mut said = vec![say("fracture.joints", &j)];
    if joints == "penalty" {
        // the penalty as a multiple of E, for every material that does not set its own
        let ratio = series_set(&case, &p.series)
            .into_iter()
            .find(|(k, _)| k == "material.0.normal_penalty")
            .and_then(|(_, v)| v.as_float())
            .map_or(100.0, |pn| pn / e_ref);
        let n = match keys::get(doc, "material") {
            Some(Value::Array(a)) => a.len(),
            _ => 0,
        };
        for m in 0..n {
            let e = need(doc, &format!("material.{m}.young_modulus"))?;
            for key in ["normal_penalty", "tangential_penalty"] {
                let k = format!("material.{m}.{key}");
                let c = choose(doc, &k, Value::Float(round3(ratio * e)))?;
                if key == "normal_penalty" {
                    said.push(format!("{} ({ratio} E)", say(&k, &c)));
                }
            }
        }
    }
    let h_pt =
        knob(p, "mesh.element_size").ok_or("the front's point has no element size")? * l / l_ref;
    let h = choose(doc, "mesh.element_size", Value::Float(round3(h_pt)))?;
    said.push(say("mesh.element_size", &h));
    Ok(format!(
        "accuracy: stress error <= {target:e}: {} (the fastest point of the thermal-stress front \
         that meets it: {} {}, error {:.2e} on the hollow cylinder, the element size scaled by \
         the square root of the domain's area, {l:.3e} m against {l_ref:.3e} m)",
        said.join(", "),
        p.series,
        describe(&p.knobs),
        p.error.unwrap_or(f64::NAN)
    ))
}

/// `x` to three significant digits (a readable case value).
fn round3(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32 - 2;
    let s = 10f64.powi(e);
    (x / s).round() * s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strip(extra: &str) -> Table {
        let base = &HEAT_CASE[..HEAT_CASE.find("[study]").unwrap()];
        let mut d: Table = toml::from_str(base).unwrap();
        for k in [
            "thermal.adaptive",
            "thermal.scheme",
            "thermal.time_step",
            "mesh.element_size",
        ] {
            keys::remove(&mut d, k).unwrap();
        }
        let extra: Table = toml::from_str(extra).unwrap();
        d.insert("accuracy".into(), Value::Table(extra));
        d
    }

    #[test]
    fn the_built_in_fronts_parse_and_meet_their_tolerances() {
        for (t, c) in [(HEAT_TABLE, HEAT_CASE), (STRESS_TABLE, STRESS_CASE)] {
            let (t, _) = front(t, c);
            assert!(t.points.iter().any(|p| p.pareto));
        }
    }

    #[test]
    fn the_strip_picks_the_fastest_point_meeting_the_target() {
        let (t, case) = front(HEAT_TABLE, HEAT_CASE);
        let target = 6e-4;
        let p = fastest(&t, target, &|_| true).unwrap();
        let scheme = series_set(&case, &p.series)
            .into_iter()
            .find(|(k, _)| k == "thermal.scheme")
            .unwrap()
            .1;
        let mut d = strip("temperature = 6e-4");
        let notes = apply(&mut d).unwrap();
        assert_eq!(notes.len(), 1);
        assert!(d.get("accuracy").is_none());
        // on the strip itself the scaling is the identity: the point's own settings
        assert_eq!(keys::get(&d, "thermal.scheme"), Some(&scheme));
        assert_eq!(num(&d, "mesh.element_size"), knob(p, "mesh.element_size"));
        assert_eq!(num(&d, "thermal.time_step"), knob(p, "thermal.time_step"));
        assert!(
            p.error.unwrap() <= target && notes[0].contains(&p.series),
            "{}",
            notes[0]
        );
        // no faster point meets it
        assert!(t
            .points
            .iter()
            .all(|q| !(q.pass && q.error.is_some_and(|e| e <= target)) || q.wall_s >= p.wall_s));
        // a hand-set scheme is kept and the point is one of its series
        let mut d = strip("temperature = 1e-3");
        keys::set(
            &mut d,
            "thermal.scheme",
            Value::String("backward_euler".into()),
        )
        .unwrap();
        let notes = apply(&mut d).unwrap();
        assert_eq!(
            keys::get(&d, "thermal.scheme").unwrap().as_str(),
            Some("backward_euler")
        );
        assert!(
            notes[0].contains("as the case sets it") && notes[0].contains("backward Euler"),
            "{}",
            notes[0]
        );
        assert!(num(&d, "thermal.time_step").is_some());
    }

    #[test]
    fn scaling_follows_the_penetration_depth() {
        let mut d = strip("temperature = 6e-4");
        apply(&mut d).unwrap();
        let h = num(&d, "mesh.element_size").unwrap();
        // four times the run: twice the penetration depth, twice the element size, four
        // times the step
        let mut d4 = strip("temperature = 6e-4");
        keys::set(&mut d4, "time.end", Value::Float(12000.0)).unwrap();
        apply(&mut d4).unwrap();
        assert!((num(&d4, "mesh.element_size").unwrap() / h - 2.0).abs() < 1e-2);
        if let (Some(a), Some(b)) = (num(&d, "thermal.time_step"), num(&d4, "thermal.time_step")) {
            assert!((b / a - 4.0).abs() < 1e-2);
        }
    }

    #[test]
    fn bad_targets_are_refused() {
        let e = apply(&mut strip("temperature = -1.0")).unwrap_err();
        assert!(
            e.contains("accuracy.temperature: must be a positive number"),
            "{e}"
        );
        let e = apply(&mut strip("speed = 1.0")).unwrap_err();
        assert!(e.contains("unknown target"), "{e}");
        let e = apply(&mut strip("temperature = 1e-9")).unwrap_err();
        assert!(e.contains("no setting of the transient-heat front"), "{e}");
    }
}
