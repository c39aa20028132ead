//! Checkpoints of a coupled run and what a restart reads back. Owns the checkpoint file layout
//! and the check that a restart runs the case that wrote it; the coupled loop decides when to
//! write one and what its loop variables are.
//!
//! A checkpoint is one HDF5 file written collectively by [`FieldWriter`] (temporary name,
//! exclusive create, rename when complete); the last two are kept, `<prefix>.checkpoint.h5`
//! and `<prefix>.checkpoint.prev.h5`. State is stored by global id, so a restart may use
//! another rank count:
//!
//! ```text
//! /mesh/...            the mesh (as in a field file): a restart checks its own against it
//! /x /y /vx /vy        f64 [3N] node positions and velocities
//! /temperature         f64 [3N] corner temperatures (heat runs)
//! /joint_damage        f64 [3N] damage of the joint on edge e of triangle t at 3t + e (0: none)
//! /joint_broken        f64 [3N] 1 where that joint is broken
//! /newton_load         f64 [N] the Newton path's last equilibrium temperature rise (if any)
//! /events              f64 [n, 16] every crack event so far (`coupled::event_row`; 8 columns
//!                      in checkpoints without `summary.event_columns`)
//! /contact_history     f64 [n, 4] candidate pairs with friction history (gid a, gid b, h0, h1)
//! /scalars             u8 JSON: [`Scalars`] (time, counters, ledgers, the run summary so far)
//! /case                u8 the case file's text
//! ```

use crate::case::Scene;
use crate::comm::Comm;
use crate::coupled::CoupledSummary;
use crate::io::{FieldReader, FieldWriter, WriteStrategy};
use crate::subdomain::Subdomain;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the layout above; a restart refuses other versions.
pub const FORMAT: u32 = 1;

/// When a run writes checkpoints (`[output] checkpoint_interval`, `checkpoint_wall`).
#[derive(Clone, Debug, Default)]
pub struct CheckpointPlan {
    /// `<directory>/<prefix>`: the files are `<base>.checkpoint.h5` and `.checkpoint.prev.h5`.
    pub base: PathBuf,
    /// Simulated time between checkpoints (s).
    pub interval: Option<f64>,
    /// Wall-clock time between checkpoints (s).
    pub wall: Option<f64>,
}

impl CheckpointPlan {
    /// The newest checkpoint.
    pub fn latest(&self) -> PathBuf {
        with_suffix(&self.base, ".checkpoint.h5")
    }

    /// The one before it.
    pub fn previous(&self) -> PathBuf {
        with_suffix(&self.base, ".checkpoint.prev.h5")
    }
}

fn with_suffix(base: &Path, suffix: &str) -> PathBuf {
    let mut s = base.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// The loop's scalars at the checkpoint (the same on every rank).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scalars {
    pub format: u32,
    pub n_triangles: u64,
    pub ranks: usize,
    /// Simulated time (the outputs up to it are written; a restart finds the next one in its
    /// schedule, which may differ).
    pub time: f64,
    /// The heat step (it shrinks where the thermal topology changes, explicit heat).
    pub dt: f64,
    /// Mechanical step counter (orders crack events).
    pub mechanical_steps: u64,
    /// External, damping and contact work so far (global sums).
    pub work: [f64; 3],
    /// Heat ledger: stored at the start, in through boundaries, in at fixed nodes.
    pub ledger: [f64; 3],
    /// The energy guard's baseline.
    pub guard_initial: Option<f64>,
    /// Wall seconds of the run before this checkpoint (all earlier segments).
    pub wall_s: f64,
    pub has_temperature: bool,
    pub has_newton_load: bool,
    /// Adaptive joints: the activated joints' offsets are stored (`joint_offset_n`, `_s`).
    #[serde(default)]
    pub has_ties: bool,
    /// Times of the adaptive heat step's history (`CheckpointState::heat_history`).
    #[serde(default)]
    pub heat_history_times: Vec<f64>,
    /// The run's counters so far.
    pub summary: CoupledSummary,
}

/// One rank's part of a checkpoint (owned triangles in owned order; tables whole).
pub struct CheckpointState {
    pub scalars: Scalars,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub temperature: Option<Vec<f64>>,
    pub joint_damage: Vec<f64>,
    pub joint_broken: Vec<f64>,
    pub newton_load: Option<Vec<f64>>,
    /// Adaptive joints: per triangle edge the opening and slip its activated joint's law
    /// starts from, NaN where the joint is tied (or there is none).
    pub joint_offset: Option<[Vec<f64>; 2]>,
    /// The adaptive heat step's accepted states (corner temperatures, oldest first).
    pub heat_history: Vec<Vec<f64>>,
    /// The estimates each node is still left out of (corner values), with the history.
    pub heat_blind: Option<Vec<f64>>,
    /// Rows of 8 (rank 0's rows are written; every rank reads all).
    pub events: Vec<f64>,
    /// Rows of 4.
    pub contact_history: Vec<f64>,
}

/// Collective. Writes `state` as the newest checkpoint of `plan` (the newest before it
/// becomes the previous one; older ones go). `case_text`: the case file as read.
pub fn write(
    comm: &Comm,
    plan: &CheckpointPlan,
    sub: &Subdomain,
    case_text: &str,
    state: &CheckpointState,
) -> Result<PathBuf, String> {
    let world = comm.mpi().ok_or("checkpoints need MPI")?;
    let latest = plan.latest();
    let err = |e: crate::io::OutputError| format!("writing the checkpoint: {e}");
    let mut w = FieldWriter::create_full(
        world,
        &latest,
        sub.n_triangles_global,
        &sub.tri_gid,
        &sub.node_xy,
        &sub.tri_region,
        WriteStrategy::Auto,
        false,
    )
    .map_err(err)?;
    for (name, v) in [
        ("x", &state.x),
        ("y", &state.y),
        ("vx", &state.vx),
        ("vy", &state.vy),
        ("joint_damage", &state.joint_damage),
        ("joint_broken", &state.joint_broken),
    ] {
        w.write_node_dataset(name, v).map_err(err)?;
    }
    if let Some(t) = &state.temperature {
        w.write_node_dataset("temperature", t).map_err(err)?;
    }
    if let Some([n, s]) = &state.joint_offset {
        w.write_node_dataset("joint_offset_n", n).map_err(err)?;
        w.write_node_dataset("joint_offset_s", s).map_err(err)?;
    }
    if let Some(l) = &state.newton_load {
        w.write_cell_dataset("newton_load", l).map_err(err)?;
    }
    if let Some(b) = &state.heat_blind {
        w.write_node_dataset("heat_blind", b).map_err(err)?;
    }
    for (k, h) in state.heat_history.iter().enumerate() {
        w.write_node_dataset(&format!("heat_history_{k}"), h)
            .map_err(err)?;
    }
    let root = comm.is_root();
    let rows = |v: &[f64]| if root { v.to_vec() } else { Vec::new() };
    let width = crate::coupled::EVENT_COLUMNS as u64;
    w.write_root_table("events", width, &rows(&state.events))
        .map_err(err)?;
    w.write_root_table("contact_history", 4, &rows(&state.contact_history))
        .map_err(err)?;
    let json = serde_json::to_vec(&state.scalars).map_err(|e| e.to_string())?;
    let bytes = |b: &[u8]| if root { b.to_vec() } else { Vec::new() };
    w.write_root_bytes("scalars", &bytes(&json)).map_err(err)?;
    w.write_root_bytes("case", &bytes(case_text.as_bytes()))
        .map_err(err)?;
    // the newest becomes the previous one just before the new one is committed: a kill in
    // between leaves the previous one and the complete temporary file
    let rotated = if root {
        match std::fs::rename(&latest, plan.previous()) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(format!(
                "{}: renaming the previous checkpoint: {e}",
                latest.display()
            )),
            _ => Ok(()),
        }
    } else {
        Ok(())
    };
    let ok = !comm.any(rotated.is_err());
    rotated?;
    if !ok {
        return Err("rank 0 failed to rotate the checkpoints".into());
    }
    w.finish().map_err(err)
}

/// Collective. Reads the checkpoint at `path` for this rank's subdomain, after checking that
/// it was written by this case (same case text up to the output settings that may change, and
/// the same mesh).
pub fn read(
    comm: &Comm,
    path: &Path,
    scene: &Scene,
    case_text: &str,
    sub: &Subdomain,
) -> Result<CheckpointState, String> {
    let world = comm.mpi().ok_or("restarts need MPI")?;
    let here = |e: crate::io::OutputError| format!("restart from {}: {e}", path.display());
    let r = FieldReader::open(world, path, sub.n_triangles_global, &sub.tri_gid).map_err(here)?;
    let json = r.bytes("scalars").map_err(here)?;
    let scalars: Scalars = serde_json::from_slice(&json)
        .map_err(|e| format!("restart from {}: /scalars: {e}", path.display()))?;
    if scalars.format != FORMAT {
        return Err(format!(
            "restart from {}: checkpoint format {} (this build reads format {FORMAT})",
            path.display(),
            scalars.format
        ));
    }
    let saved_case = String::from_utf8_lossy(&r.bytes("case").map_err(here)?).into_owned();
    if let Some(d) = case_difference(&saved_case, case_text) {
        return Err(format!(
            "restart from {}: {} differs from the case that wrote the checkpoint: {d}",
            path.display(),
            scene.file.display()
        ));
    }
    let points = r.node_vectors("mesh/points").map_err(here)?;
    let moved = points
        .iter()
        .zip(&sub.node_xy)
        .position(|(a, b)| a != b)
        .map(|k| sub.tri_gid[k / 3]);
    if comm.any(moved.is_some()) {
        let gid = comm.max_u64(moved.map_or(0, |g| g + 1));
        return Err(format!(
            "restart from {}: the mesh differs from the checkpoint's (triangle {} moved): the \
             mesh file or the meshing settings changed",
            path.display(),
            gid - 1
        ));
    }
    let node = |name: &str| r.node(name).map_err(here);
    Ok(CheckpointState {
        x: node("x")?,
        y: node("y")?,
        vx: node("vx")?,
        vy: node("vy")?,
        temperature: match scalars.has_temperature {
            true => Some(node("temperature")?),
            false => None,
        },
        joint_damage: node("joint_damage")?,
        joint_broken: node("joint_broken")?,
        joint_offset: match scalars.has_ties {
            true => Some([node("joint_offset_n")?, node("joint_offset_s")?]),
            false => None,
        },
        newton_load: match scalars.has_newton_load {
            true => Some(r.cell("newton_load").map_err(here)?),
            false => None,
        },
        heat_history: (0..scalars.heat_history_times.len())
            .map(|k| node(&format!("heat_history_{k}")))
            .collect::<Result<_, _>>()?,
        heat_blind: match scalars.heat_history_times.is_empty() {
            true => None,
            false => Some(node("heat_blind")?),
        },
        events: r.table("events").map_err(here)?,
        contact_history: r.table("contact_history").map_err(here)?,
        scalars,
    })
}

/// Keys a restart may change: where and how often outputs and checkpoints go, the end time,
/// and the description.
const RESTART_MAY_CHANGE: [&str; 4] = ["output", "time.end", "name", "description"];

/// The first difference between two case texts that matters for a restart (`None`: same),
/// as `key: 'old' in the checkpoint, 'new' now`.
pub fn case_difference(saved: &str, now: &str) -> Option<String> {
    let parse = |s: &str| s.parse::<toml::Table>().map_err(|e| e.to_string());
    let (a, b) = match (parse(saved), parse(now)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) => return Some(format!("the checkpoint's case does not parse: {e}")),
        (_, Err(e)) => return Some(format!("the case does not parse: {e}")),
    };
    let mut a = toml::Value::Table(a);
    let mut b = toml::Value::Table(b);
    for v in [&mut a, &mut b] {
        for k in RESTART_MAY_CHANGE {
            remove_dotted(v, k);
        }
    }
    first_difference("", &a, &b)
}

/// Removes `a.b.c` from nested tables (nothing where a part is missing).
fn remove_dotted(v: &mut toml::Value, key: &str) {
    match key.split_once('.') {
        Some((head, rest)) => {
            if let Some(inner) = v.get_mut(head) {
                remove_dotted(inner, rest);
            }
        }
        None => {
            if let toml::Value::Table(t) = v {
                t.remove(key);
            }
        }
    }
}

fn first_difference(key: &str, a: &toml::Value, b: &toml::Value) -> Option<String> {
    use toml::Value::{Array, Table};
    let sub = |k: &str| match key {
        "" => k.to_string(),
        _ => format!("{key}.{k}"),
    };
    match (a, b) {
        (Table(x), Table(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(p), Some(q)) => first_difference(&sub(k), p, q),
                (Some(p), None) => Some(format!("{}: {p} in the checkpoint, absent now", sub(k))),
                (None, Some(q)) => Some(format!("{}: absent in the checkpoint, {q} now", sub(k))),
                (None, None) => None,
            })
        }
        (Array(x), Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (p, q))| first_difference(&format!("{key}[{i}]"), p, q)),
        _ if a == b => None,
        _ => Some(format!("{key}: {a} in the checkpoint, {b} now")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_differences_name_the_key() {
        let a =
            "name = \"a\"\n[time]\nend = 10.0\n[mechanics]\nsafety = 0.5\n[[material]]\nyoung = 1e9\n";
        assert_eq!(case_difference(a, a), None);
        // the end, the name and the output settings may change
        let b = a.replace("end = 10.0", "end = 20.0\n[output]\ninterval = 1.0");
        assert_eq!(case_difference(a, &b.replace("\"a\"", "\"b\"")), None);
        let c = a.replace("safety = 0.5", "safety = 0.25");
        assert_eq!(
            case_difference(a, &c).unwrap(),
            "mechanics.safety: 0.5 in the checkpoint, 0.25 now"
        );
        let d = a.replace("young = 1e9", "young = 2e9");
        assert!(case_difference(a, &d)
            .unwrap()
            .starts_with("material[0].young"));
        let e = a.replace("[mechanics]\n", "[mechanics]\nresidual_tolerance = 1e-6\n");
        assert!(case_difference(a, &e)
            .unwrap()
            .starts_with("mechanics.residual_tolerance: absent in the checkpoint"));
    }

    #[test]
    fn checkpoint_names() {
        let p = CheckpointPlan {
            base: PathBuf::from("out/run"),
            ..Default::default()
        };
        assert_eq!(p.latest(), PathBuf::from("out/run.checkpoint.h5"));
        assert_eq!(p.previous(), PathBuf::from("out/run.checkpoint.prev.h5"));
    }
}
