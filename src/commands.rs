//! The commands of the binary: each reads its inputs, calls the library, and prints on rank 0.

use crate::cli::{Command, ConvertArgs, MeshArgs, PartitionArgs, RunArgs, StudyArgs, VerifyArgs};
use crate::run_outputs;
use fdemtm::case;
use fdemtm::comm::Comm;
use fdemtm::guard::print_line;
use fdemtm::io::{cracks, remove_if_present, run_files, write_bytes_atomic, FieldWriter};
use fdemtm::model::{build_mesh, distribute, partition};
use fdemtm::solver::{run_thermal, Overrides};
use fdemtm::verify::{self, report, VerifyOptions};
use std::path::Path;

/// Runs a command; `Ok` holds the exit status (0, or [`EXIT_INTERRUPTED`] for a run stopped
/// by a signal after its checkpoint).
///
/// [`EXIT_INTERRUPTED`]: fdemtm::signals::EXIT_INTERRUPTED
pub fn dispatch(comm: &Comm, cmd: &Command) -> Result<i32, String> {
    let done = match cmd {
        Command::Run(a) => return run(comm, a),
        Command::Verify(a) => verify_cmd(comm, a),
        Command::Study(a) => study_cmd(comm, a),
        Command::Mesh(a) => mesh(comm, a),
        Command::Partition(a) => partition_cmd(comm, a),
        Command::Convert(a) => convert(comm, a),
        Command::Bench(a) if a.contact => fdemtm::bench::run_contact(
            comm,
            a.triangles,
            a.steps,
            a.rebuilds,
            a.settle_steps,
            a.json.as_deref(),
        )
        .map(|_| ()),
        Command::Bench(a) if a.mechanics_only => fdemtm::bench::run_mechanics_only(
            comm,
            a.triangles,
            a.steps,
            a.adaptive,
            a.json.as_deref(),
        )
        .map(|_| ()),
        Command::Bench(a) if a.mechanics => {
            fdemtm::bench::run_mechanics(comm, a.triangles, a.steps, a.json.as_deref()).map(|_| ())
        }
        Command::Bench(a) => fdemtm::bench::run(
            comm,
            a.triangles,
            a.steps,
            a.implicit_steps,
            a.json.as_deref(),
        )
        .map(|_| ()),
    };
    done.map(|()| 0)
}

fn say(comm: &Comm, s: impl AsRef<str>) {
    if comm.is_root() {
        print_line(s.as_ref());
    }
}

fn run(comm: &Comm, a: &RunArgs) -> Result<i32, String> {
    let mut scene = case::load(&a.case).map_err(|e| e.to_string())?;
    for c in &scene.choices {
        say(comm, c.clone());
    }
    if let Some(d) = &a.output_dir {
        scene.output.directory = d.clone();
    }
    let (sub, mut info) = distribute(comm, &scene, a.partition.as_deref())?;
    if let Some(i) = &info {
        say(
            comm,
            format!(
                "case {}: {} triangles, {} joints, {} vertices; min angle {:.1} deg, edges {:.3e}..{:.3e} m; {} rank(s), {} thread(s) each",
                scene.name,
                i.n_triangles,
                i.n_joints,
                i.n_vertices,
                i.quality.min_angle_deg,
                i.quality.h_min,
                i.quality.h_max,
                comm.size(),
                rayon::current_num_threads()
            ),
        );
    }
    let world = comm.mpi().ok_or("run needs MPI")?;
    let dir = &scene.output.directory;
    if comm.is_root() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("{}: cannot create the output directory: {e}", dir.display()))?;
    }
    comm.barrier();
    let restart = match (&a.restart, scene.mechanics.is_some()) {
        (Some(p), true) => Some(fdemtm::checkpoint::read(
            comm,
            p,
            &scene,
            &scene.text,
            &sub,
        )?),
        (Some(p), false) => {
            return Err(format!(
                "--restart {}: {} has no mechanics; heat-only runs write no checkpoints (run \
                 them again)",
                p.display(),
                a.case.display()
            ))
        }
        (None, _) => None,
    };
    let h5 = dir.join(format!("{}.h5", scene.output.prefix));
    let mut writer = match (scene.output.fields, &restart) {
        (false, _) => None,
        (true, Some(ck)) => Some(
            FieldWriter::reopen(
                world,
                &h5,
                sub.n_triangles_global,
                &sub.tri_gid,
                ck.scalars.summary.outputs,
            )
            .map_err(|e| format!("restart: {e}"))?,
        ),
        (true, None) => {
            let mut w = FieldWriter::create(
                world,
                &h5,
                sub.n_triangles_global,
                &sub.tri_gid,
                &sub.node_xy,
                &sub.tri_region,
            )
            .map_err(|e| e.to_string())?;
            let (joints, edges) = match info.as_mut() {
                Some(i) => (i.joint_rows.take().unwrap_or_default(), &i.outline[..]),
                None => (Vec::new(), &[][..]),
            };
            run_files::write_mesh_tables(&mut w, comm.is_root(), &joints, edges)
                .map_err(|e| e.to_string())?;
            let fractures = fdemtm::joint_sets::initial_crack_rows(&scene);
            run_files::write_fracture_table(&mut w, comm.is_root(), &fractures)
                .map_err(|e| e.to_string())?;
            Some(w)
        }
    };
    // the joint table is the field file's (or nobody's): rank 0 holds no mesh from here on
    if let Some(i) = info.as_mut() {
        i.joint_rows = None;
    }
    if let Some(w) = writer.as_mut() {
        run_files::write_file_attributes(w, &scene.text, &sub.region_names, &sub.boundary_names)
            .map_err(|e| e.to_string())?;
    }
    let summary_paths = SummaryPaths {
        beside: dir.join(format!("{}_summary.json", scene.output.prefix)),
        extra: a.summary_json.clone(),
    };
    let progress = !a.quiet;
    if scene.mechanics.is_some() {
        return run_mechanics(
            comm,
            &scene,
            &sub,
            info.as_ref(),
            writer,
            progress,
            &summary_paths,
            !a.no_plots,
            restart,
        );
    }
    let (summary, _) = run_thermal(
        comm,
        &scene,
        &sub,
        &Overrides::default(),
        &[],
        progress,
        &mut |t, p| {
            if let Some(w) = writer.as_mut() {
                let temps = p.corner_temperatures();
                w.write_step(t, &[("temperature", &temps)], &[], &[])
                    .map_err(|e| e.to_string())?;
            }
            Ok(())
        },
    )?;
    let written = match writer {
        Some(w) => Some(w.finish().map_err(|e| e.to_string())?),
        None => None,
    };
    say(
        comm,
        format!(
            "{} scheme: {} steps to t = {:.6e} s (dt = {:.4e} s{}), {} CG iterations\n\
             wall {:.3} s, {:.3e} s per step; halo {:.3} s, {} bytes\n\
             heat: stored change {:.6e} J, in {:.6e} J, relative imbalance {:.2e}",
            summary.scheme,
            summary.steps,
            summary.end_time,
            summary.time_step,
            summary
                .stable_limit
                .map(|l| format!(", stable limit {l:.4e} s"))
                .unwrap_or_default(),
            summary.cg_iterations,
            summary.wall_s,
            summary.time_per_step(),
            summary.halo_seconds,
            summary.halo_bytes,
            summary.stored_heat_change,
            summary.heat_in,
            summary.heat_imbalance
        ),
    );
    if let Some(log) = &summary.adaptive {
        say(comm, describe_steps(log, &scene));
        warn_steps(comm, log, &scene);
    }
    if let Some(p) = written {
        say(
            comm,
            format!(
                "fields: {} ({} outputs; open it in ParaView), data in {}",
                p.display(),
                summary.outputs,
                p.with_extension("h5").display()
            ),
        );
    }
    if comm.is_root() {
        // a heat-only run: no equilibria, no cracks (and no plots)
        let v = serde_json::json!({
            "triangles": sub.n_triangles_global,
            "ranks": comm.size(),
            "threads_per_rank": rayon::current_num_threads(),
            "coupling": "none",
            "equilibrium": "none",
            "heat_steps": summary.steps,
            "cg_iterations": summary.cg_iterations,
            "equilibria": 0,
            "newton_iterations": 0,
            "linear_iterations": 0,
            "explicit_steps": 0,
            "fallbacks": 0,
            "unconverged": 0,
            "crack_events": 0,
            "first_crack_time": null,
            "end_time": summary.end_time,
            "wall_s": summary.wall_s,
            "phases_s": { "heat": summary.wall_s, "halo": summary.halo_seconds },
            "heat_step_control": summary.adaptive,
        });
        summary_paths.write(&v)?;
    }
    Ok(0)
}

/// Where a run's summary JSON goes: `<output>/<prefix>_summary.json` always, and the
/// `--summary-json` path too.
struct SummaryPaths {
    beside: std::path::PathBuf,
    extra: Option<std::path::PathBuf>,
}

impl SummaryPaths {
    /// Rank 0: writes `v` to every path, atomically.
    fn write(&self, v: &serde_json::Value) -> Result<(), String> {
        let text = serde_json::to_string_pretty(v).map_err(|e| e.to_string())? + "\n";
        for p in std::iter::once(&self.beside).chain(self.extra.as_ref()) {
            write_bytes_atomic(p, text.as_bytes()).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

fn verify_cmd(comm: &Comm, a: &VerifyArgs) -> Result<(), String> {
    let opts = VerifyOptions {
        plots: a.plots.clone(),
        only: a.only.clone(),
    };
    let rows = verify::run_all(comm, &a.cases, &opts)?;
    if rows.is_empty() {
        return Err(format!("{}: no verification case ran", a.cases.display()));
    }
    say(comm, report::table(&rows));
    if let (Some(j), true) = (&a.json, comm.is_root()) {
        write_bytes_atomic(j, report::json(&rows).as_bytes()).map_err(|e| e.to_string())?;
    }
    if let (Some(md), true) = (&a.write_tables, comm.is_root()) {
        let text = std::fs::read_to_string(md).map_err(|e| format!("{}: {e}", md.display()))?;
        let new =
            report::with_tables(&text, &rows).map_err(|e| format!("{}: {e}", md.display()))?;
        write_bytes_atomic(md, new.as_bytes()).map_err(|e| e.to_string())?;
        say(
            comm,
            format!("verification tables written into {}", md.display()),
        );
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    if failed > 0 {
        return Err(format!("{failed} verification check(s) failed"));
    }
    Ok(())
}

fn study_cmd(comm: &Comm, a: &StudyArgs) -> Result<(), String> {
    use fdemtm::io::study_chart::plot_study;
    use fdemtm::study::StudyTable;
    if let Some(table_path) = &a.replot {
        let text = std::fs::read_to_string(table_path)
            .map_err(|e| format!("{}: cannot read the study table: {e}", table_path.display()))?;
        let mut table: StudyTable = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a study table: {e}", table_path.display()))?;
        if table.x.is_none() && table.y.as_deref().is_none_or(|y| y == "error") {
            // the front by the current rule (a table may be older than it)
            fdemtm::study::mark_pareto(&mut table.points);
        }
        if comm.is_root() {
            let png = table_path.with_extension("png");
            plot_study(&png, &table).map_err(|e| e.to_string())?;
            say(comm, format!("chart: {}", png.display()));
        }
        return Ok(());
    }
    let case = a
        .case
        .as_ref()
        .expect("clap requires the case without --replot");
    let table = fdemtm::study::run(comm, case, a.only.as_deref(), a.repeat, true)?;
    if comm.is_root() {
        std::fs::create_dir_all(&a.output_dir)
            .map_err(|e| format!("{}: cannot create: {e}", a.output_dir.display()))?;
        let stem = a.output_dir.join(format!("{}_study", table.case));
        let json = stem.with_extension("json");
        let text = serde_json::to_string_pretty(&table).map_err(|e| e.to_string())?;
        write_bytes_atomic(&json, text.as_bytes()).map_err(|e| e.to_string())?;
        let png = stem.with_extension("png");
        let chart = plot_study(&png, &table);
        let failed = table.points.iter().filter(|p| p.failure.is_some()).count();
        let mut on_front: Vec<_> = table.points.iter().filter(|p| p.pareto).collect();
        on_front.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
        let front: Vec<String> = on_front
            .into_iter()
            .map(|p| {
                format!(
                    "  {} {}: error {:.3e} in {:.3} s{}",
                    p.series,
                    fdemtm::study::describe(&p.knobs),
                    p.error.unwrap_or(f64::NAN),
                    p.wall_s,
                    if p.default { " (default)" } else { "" }
                )
            })
            .collect();
        say(
            comm,
            format!(
                "study {}: {} points ({failed} failed), table {}{}",
                table.case,
                table.points.len(),
                json.display(),
                match table.x {
                    Some(_) => String::new(),
                    None => format!(
                        "\nPareto front (fastest first by wall time):\n{}",
                        front.join("\n")
                    ),
                }
            ),
        );
        match chart {
            Ok(()) => say(comm, format!("chart: {}", png.display())),
            Err(e) => {
                return Err(format!(
                    "the study's table is written, its chart is not: {e}"
                ))
            }
        }
    }
    Ok(())
}

fn mesh(comm: &Comm, a: &MeshArgs) -> Result<(), String> {
    let scene = case::load(&a.case).map_err(|e| e.to_string())?;
    if comm.size() > 1 {
        return Err("`fdemtm mesh` runs on one rank".into());
    }
    let g = build_mesh(&scene)?;
    let q = &g.quality;
    say(
        comm,
        format!(
            "mesh of {}: {} vertices, {} triangles\n  min angle {:.2} deg, max angle {:.2} deg\n  edge length {:.4e} .. {:.4e} m (mean {:.4e})\n  area {:.4e} .. {:.4e} m^2\nFDEM mesh: {} nodes, {} joints, {} boundary edges\n  boundaries: {}\n  regions: {}",
            scene.name,
            q.n_vertices,
            q.n_triangles,
            q.min_angle_deg,
            q.max_angle_deg,
            q.h_min,
            q.h_max,
            q.h_mean,
            q.area_min,
            q.area_max,
            g.fdem.n_nodes(),
            g.fdem.joints.len(),
            g.fdem.boundary_edges.len(),
            boundary_summary(&g.fdem),
            g.fdem.region_names.join(", ")
        ),
    );
    if let case::MeshSource::Generated {
        shape,
        element_size,
        features,
    } = &scene.mesh
    {
        let text = fdemtm::mesh::feature_report::report(shape, *element_size, features, &g.mesh)
            .map_err(|e| format!("{}: mesh: {e}", scene.file.display()))?;
        if !text.is_empty() {
            say(comm, text.trim_end());
        }
    }
    if let Some(path) = &a.write {
        let world = comm.mpi().ok_or("mesh --write needs MPI")?;
        let n = g.fdem.n_triangles();
        let ids: Vec<u64> = (0..n as u64).collect();
        let xy: Vec<[f64; 2]> = g
            .fdem
            .node_x
            .iter()
            .zip(&g.fdem.node_y)
            .map(|(&x, &y)| [x, y])
            .collect();
        let mut w = FieldWriter::create(world, path, n as u64, &ids, &xy, &g.fdem.triangle_region)
            .map_err(|e| e.to_string())?;
        let region: Vec<f64> = g.fdem.triangle_region.iter().map(|&r| r as f64).collect();
        w.write_step(0.0, &[], &[("region", &region)], &[])
            .map_err(|e| e.to_string())?;
        let p = w.finish().map_err(|e| e.to_string())?;
        say(comm, format!("wrote {}", p.display()));
    }
    Ok(())
}

fn convert(comm: &Comm, a: &ConvertArgs) -> Result<(), String> {
    if comm.size() > 1 {
        return Err("`fdemtm convert` runs on one rank".into());
    }
    if !a.fields.is_file() {
        return Err(format!(
            "{}: no such field file (convert takes the .h5 a run wrote)",
            a.fields.display()
        ));
    }
    let dir = match &a.output_dir {
        Some(d) => d.clone(),
        None => a.fields.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    std::fs::create_dir_all(&dir)
        .map_err(|e| format!("{}: cannot create the output directory: {e}", dir.display()))?;
    let c = fdemtm::io::vtu::convert(&a.fields, &dir).map_err(|e| e.to_string())?;
    say(
        comm,
        format!(
            "wrote {} ({} steps as .vtu){}",
            c.pvd.display(),
            c.steps.len(),
            c.cracks
                .map(|p| format!(", crack events as lines in {}", p.display()))
                .unwrap_or_default()
        ),
    );
    Ok(())
}

fn boundary_summary(f: &fdemtm::mesh::FdemMesh) -> String {
    f.boundary_names
        .iter()
        .enumerate()
        .map(|(b, n)| {
            let c = f
                .boundary_edges
                .iter()
                .filter(|e| e.boundary as usize == b)
                .count();
            format!("{n} ({c} edges)")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn partition_cmd(comm: &Comm, a: &PartitionArgs) -> Result<(), String> {
    let scene = case::load(&a.case).map_err(|e| e.to_string())?;
    if !comm.is_root() {
        return Ok(());
    }
    let g = build_mesh(&scene)?;
    let part = partition(&g.fdem, a.ranks)?;
    let pairs: Vec<[u32; 2]> = g.fdem.joints.iter().map(|j| j.tri).collect();
    let rep = fdemtm_partition::PartitionReport::new(&part, a.ranks, &pairs, None)
        .map_err(|e| e.to_string())?;
    print_line(&format!(
        "partition of {} into {} parts (METIS k-way, seed {}):\n{rep}",
        scene.name,
        a.ranks,
        fdemtm_partition::METIS_SEED
    ));
    if let Some(p) = &a.write {
        write_partition(p, &part, a.ranks)?;
        print_line(&format!("wrote {}", p.display()));
    }
    Ok(())
}

fn write_partition(p: &Path, part: &[u32], n: u32) -> Result<(), String> {
    let text = fdemtm_partition::format_partition(part, n);
    write_bytes_atomic(p, text.as_bytes())
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// The summary's `fracture_bookkeeping` object: totals of every column of the bookkeeping
/// steps (seconds: rank 0's) and the steps themselves.
fn bookkeeping_json(s: &fdemtm::coupled::CoupledSummary) -> serde_json::Value {
    use fdemtm::coupled::BOOKKEEPING_COLUMNS as COLS;
    let row = |r: &[f64; 7]| -> serde_json::Map<String, serde_json::Value> {
        COLS.iter()
            .zip(r)
            .map(|(&c, &v)| (c.to_string(), serde_json::json!(v)))
            .collect()
    };
    let mut total = serde_json::Map::new();
    total.insert("steps".into(), serde_json::json!(s.bookkeeping_steps.len()));
    total.insert("joints".into(), serde_json::json!(s.split_joints));
    for (k, &c) in COLS.iter().enumerate().skip(2) {
        let sum: f64 = s.bookkeeping_steps.iter().map(|r| r[k]).sum();
        total.insert(c.to_string(), serde_json::json!(sum));
    }
    let steps: Vec<_> = s.bookkeeping_steps.iter().map(row).collect();
    total.insert("per_step".into(), serde_json::json!(steps));
    serde_json::Value::Object(total)
}

/// `fdemtm run` for a scene with mechanics: coupled loop, fields and the crack event list,
/// checkpoints, and a clean stop on a signal. While it runs, `<prefix>.partial.{h5,xdmf}` and
/// `<prefix>_cracks.partial.csv` hold everything up to the last output; the final names
/// appear when the run ends.
#[allow(clippy::too_many_arguments)]
fn run_mechanics(
    comm: &Comm,
    scene: &fdemtm::case::Scene,
    sub: &fdemtm::subdomain::Subdomain,
    info: Option<&fdemtm::model::ModelInfo>,
    mut writer: Option<FieldWriter>,
    progress: bool,
    summary_paths: &SummaryPaths,
    plots: bool,
    restart: Option<fdemtm::checkpoint::CheckpointState>,
) -> Result<i32, String> {
    use fdemtm::coupled::{gather_events, run_coupled, RunControl};
    let out = &scene.output;
    let csv = out.directory.join(format!("{}_cracks.csv", out.prefix));
    let partial_csv = out
        .directory
        .join(format!("{}_cracks.partial.csv", out.prefix));
    fdemtm::signals::install()?;
    let mut control = RunControl {
        checkpoints: Some(fdemtm::checkpoint::CheckpointPlan {
            base: out.directory.join(&out.prefix),
            interval: out.checkpoint_interval,
            wall: out.checkpoint_wall,
        }),
        restart,
        case_text: scene.text.clone(),
        stop_on_signal: true,
    };
    let result = run_coupled(
        comm,
        scene,
        sub,
        &Overrides::default(),
        progress,
        &mut |t, th, m| {
            if let Some(w) = writer.as_mut() {
                m.update_fields();
                let disp = m.displacement();
                let n = disp.len();
                let vel: Vec<[f64; 2]> = (0..n).map(|i| [m.vx[i], m.vy[i]]).collect();
                let damage = m.triangle_damage();
                let temps = th.map(|p| p.corner_temperatures());
                let mut nodes: Vec<(&str, &[f64])> = Vec::new();
                if let Some(tv) = &temps {
                    nodes.push(("temperature", tv));
                }
                w.write_step(
                    t,
                    &nodes,
                    &[
                        ("stress_xx", &m.stress[0]),
                        ("stress_yy", &m.stress[1]),
                        ("stress_xy", &m.stress[2]),
                        ("damage", &damage),
                    ],
                    &[("displacement", &disp), ("velocity", &vel)],
                )
                .map_err(|e| e.to_string())?;
                // the crack events so far, readable while the run goes on
                let events = gather_events(comm, m);
                if comm.is_root() {
                    write_bytes_atomic(&partial_csv, cracks::csv(&events).as_bytes())
                        .map_err(|e| e.to_string())?;
                }
            }
            Ok(())
        },
        &mut control,
    );
    let (summary, failure) = match result {
        Ok(s) => (Some(s), None),
        Err(f) => (None, Some(f)),
    };
    if let Some(f) = &failure {
        if !f.keep_output() {
            return Err(f.to_string());
        }
    }
    if let Some(sig) = summary.as_ref().and_then(|s| s.interrupted) {
        let s = summary.as_ref().expect("summary");
        let kept = match writer {
            Some(w) => Some(w.close_partial().map_err(|e| e.to_string())?),
            None => None,
        };
        if comm.is_root() && out.fields {
            write_bytes_atomic(&partial_csv, cracks::csv(&s.crack_events).as_bytes())
                .map_err(|e| e.to_string())?;
        }
        let ck = s.last_checkpoint.as_deref().unwrap_or(Path::new("?"));
        say(
            comm,
            format!(
                "stopped by {} at t = {:.6e} s after {} steps: checkpoint {}; outputs so far in {} \
                 and {}\ncontinue with: fdemtm run {} --restart {}",
                fdemtm::signals::name(sig),
                s.end_time,
                s.steps,
                ck.display(),
                kept.map(|p| p.display().to_string())
                    .unwrap_or_else(|| "(no fields)".into()),
                partial_csv.display(),
                scene.file.display(),
                ck.display()
            ),
        );
        write_summary_json(comm, summary_paths, sub, s)?;
        warn_unconverged(comm, s);
        return Ok(fdemtm::signals::EXIT_INTERRUPTED);
    }
    // crack events: a table in the HDF5 file and a CSV beside it
    let no_events = Vec::new();
    let events = summary.as_ref().map_or(&no_events, |s| &s.crack_events);
    let mut finished = None;
    if let Some(mut w) = writer {
        run_files::write_crack_table(&mut w, comm.is_root(), events).map_err(|e| e.to_string())?;
        let p = w.finish().map_err(|e| e.to_string())?;
        say(
            comm,
            format!(
                "fields: {} (crack events in /cracks, columns named by its attribute `columns`; \
                 for meshio.read: {})",
                p.display(),
                fdemtm::io::mesh_xdmf_path_for(&p.with_extension("h5")).display()
            ),
        );
        finished = Some(p.with_extension("h5"));
    }
    if let Some(f) = failure {
        return Err(f.to_string());
    }
    let s = summary.expect("summary");
    if comm.is_root() && out.fields {
        write_bytes_atomic(&csv, cracks::csv(&s.crack_events).as_bytes())
            .map_err(|e| e.to_string())?;
        remove_if_present(&partial_csv)
            .map_err(|e| format!("{}: removing: {e}", partial_csv.display()))?;
        say(
            comm,
            format!(
                "crack events: {} ({} events)",
                csv.display(),
                s.crack_events.len()
            ),
        );
    }
    say(
        comm,
        format!(
            "{} coupling: {} steps to t = {:.6e} s, {} mechanical steps (dt = {:.4e} s, stable limit {:.4e} s), {} relaxations not converged\n\
             broken joints {} (thermal topology rebuilt {} times); energy: kinetic {:.4e}, elastic {:.4e}, joints {:.4e}, external work {:.4e}, damping {:.4e} J/m\n\
             wall {:.3} s",
            s.coupling,
            s.steps,
            s.end_time,
            s.mechanical_steps,
            s.mechanical_time_step,
            s.mechanical_stable_limit,
            s.unconverged_relaxations,
            s.broken_joints,
            s.thermal_rebuilds,
            s.energy.kinetic,
            s.energy.elastic,
            s.energy.joint,
            s.energy.external_work,
            s.energy.damping,
            s.wall_s
        ),
    );
    if s.joint_mode == "adaptive" {
        say(
            comm,
            format!(
                "adaptive joints: intact joints tied (one displacement per vertex, no penalty), \
                 {} activated ({} of them already at or above their strength when found)",
                s.activated_joints, s.activated_over_strength
            ),
        );
    }
    if s.equilibrium == "newton" {
        say(
            comm,
            format!(
                "equilibrium: Newton ({}, PETSc): {} equilibria, {} damage passes ({} more \
                 rounds in crack cascades, {} passes stagnating near equilibrium in them, {} \
                 with Anderson-mixed damage), \
                 {} Newton iterations ({:.1} per equilibrium; {} tangents assembled), {} linear \
                 iterations ({:.1} per \
                 Newton iteration; {} direct solves), {} fallbacks to relaxation ({} handed \
                 back to Newton once the cracks arrested); rigid-body modes regularised by a \
                 {:.0e} relative diagonal shift of the tangent\n\
                 seconds: heat {:.3}, equilibrium {:.3} (assembly {:.3}, linear solves {:.3}), \
                 fracture bookkeeping {:.3} ({} thermal rebuilds)",
                if s.linear_solver == "direct" {
                    "sparse LU by MUMPS"
                } else {
                    "GMRES + GAMG, MUMPS where it fails"
                },
                s.equilibria,
                s.damage_passes,
                s.cascade_rounds,
                s.inexact_passes,
                s.mixed_passes,
                s.newton_iterations,
                s.newton_iterations as f64 / s.equilibria.max(1) as f64,
                s.tangent_assemblies,
                s.linear_iterations,
                s.linear_iterations as f64 / s.newton_iterations.max(1) as f64,
                s.direct_solves,
                s.fallbacks,
                s.handbacks,
                fdemtm::mechanics::newton::RIGID_SHIFT,
                s.heat_s,
                s.equilibrium_s,
                s.assembly_s,
                s.linear_s,
                s.bookkeeping_s,
                s.thermal_rebuilds
            ),
        );
    }
    if let Some(log) = &s.adaptive {
        say(comm, describe_steps(log, scene));
    }
    if s.heat_interval > 1 {
        say(
            comm,
            format!(
                "heat: one step of {:.4e} s every {} mechanical steps",
                s.thermal_time_step, s.heat_interval
            ),
        );
    }
    if let Some(c) = &s.contact {
        say(
            comm,
            format!(
                "contact: {} triangles in contact search ({:.1}% of all), {} candidate rebuilds, \
                 {} candidate pairs, {} touching, {} contact ghosts; contact work {:.4e} J/m",
                c.participants,
                100.0 * c.share,
                c.rebuilds,
                c.pairs,
                c.touching,
                c.ghosts,
                c.work
            ),
        );
    }
    if let (Some(h5), true) = (&finished, comm.is_root()) {
        run_outputs::history_and_plots(scene, info, h5, &s, plots)?;
    }
    write_summary_json(comm, summary_paths, sub, &s)?;
    warn_unconverged(comm, &s);
    if let Some(log) = &s.adaptive {
        warn_steps(comm, log, scene);
    }
    Ok(0)
}

/// The adaptive heat steps of a run in one line.
fn describe_steps(log: &fdemtm::thermal::StepLog, scene: &case::Scene) -> String {
    let tol = scene
        .thermal
        .as_ref()
        .and_then(|t| t.adaptive)
        .map_or(f64::NAN, |a| a.tolerance);
    format!(
        "heat steps: adaptive (local error at most {tol:e} K per step): {} accepted, {} taken \
         again shorter for their error, {} for a burst of breakage ({} bursts kept as unstable \
         growth); step {:.4e} to {:.4e} s, largest error estimate {:.3e} K",
        log.accepted,
        log.rejected,
        log.burst_cuts,
        log.unstable_bursts,
        log.smallest,
        log.largest,
        log.max_error
    )
}

/// Warns where adaptive heat steps at their minimum missed the error tolerance.
fn warn_steps(comm: &Comm, log: &fdemtm::thermal::StepLog, scene: &case::Scene) {
    if comm.is_root() && log.at_minimum > 0 {
        let min = scene
            .thermal
            .as_ref()
            .and_then(|t| t.adaptive)
            .and_then(|a| a.min_step)
            .unwrap_or(scene.end_time * 1e-9);
        eprintln!(
            "warning: {} heat steps at thermal.adaptive.min_step ({min:e} s) were accepted with \
             an error estimate above the tolerance (largest {:.3e} K): lower min_step or raise \
             the tolerance",
            log.at_minimum, log.max_error
        );
    }
}

/// Warns at the end of a run about every equilibrium that missed its tolerance and every
/// Newton fallback, naming how many and when.
fn warn_unconverged(comm: &Comm, s: &fdemtm::coupled::CoupledSummary) {
    if !comm.is_root() {
        return;
    }
    let times = |v: &[f64]| {
        let mut t: Vec<String> = v.iter().take(8).map(|t| format!("{t:.4e}")).collect();
        if v.len() > 8 {
            t.push(format!("... ({} more)", v.len() - 8));
        }
        t.join(", ")
    };
    if s.fallbacks > 0 {
        eprintln!(
            "warning: {} of {} Newton equilibria fell back to the damped relaxation (a crack \
                 cascade Newton's damage passes did not settle, or a load step without an \
                 equilibrium), at t = {} s; {} of them handed back to Newton, which converged, \
                 once the cracks had arrested",
            s.fallbacks,
            s.equilibria,
            times(&s.fallback_times),
            s.handbacks
        );
    }
    if s.unconverged_relaxations > 0 {
        eprintln!(
            "warning: {} of {} equilibria stopped at mechanics.max_relaxation_steps before the \
                 residual tolerance, at t = {} s: the fields there are not in equilibrium (raise \
                 max_relaxation_steps, or use equilibrium = \"newton\")",
            s.unconverged_relaxations,
            s.equilibria,
            times(&s.unconverged_times)
        );
    }
}

/// Writes the run's machine-readable summary (rank 0, atomically).
fn write_summary_json(
    comm: &Comm,
    paths: &SummaryPaths,
    sub: &fdemtm::subdomain::Subdomain,
    s: &fdemtm::coupled::CoupledSummary,
) -> Result<(), String> {
    let joints = comm.sum_u64(
        sub.joint_tri
            .iter()
            .filter(|t| (t[0] as usize) < sub.n_triangles())
            .count() as u64,
    );
    if !comm.is_root() {
        return Ok(());
    }
    let mut heat_steps: Vec<u64> = s.crack_events.iter().map(|e| e.at.heat_step).collect();
    heat_steps.dedup();
    let heat_steps_with_cracks = heat_steps.len();
    let mut v = serde_json::json!({
        "triangles": sub.n_triangles_global,
        "joints": joints,
        "ranks": comm.size(),
        "threads_per_rank": rayon::current_num_threads(),
        "coupling": s.coupling,
        "equilibrium": s.equilibrium,
        "heat_steps": s.steps,
        "equilibria": s.equilibria,
        "damage_passes": s.damage_passes,
        "newton_iterations": s.newton_iterations,
        "linear_iterations": s.linear_iterations,
        "direct_solves": s.direct_solves,
        "tangent_assemblies": s.tangent_assemblies,
        "cascade_rounds": s.cascade_rounds,
        "inexact_passes": s.inexact_passes,
        "handbacks": s.handbacks,
        "linear_solver": s.linear_solver,
        "explicit_steps": s.mechanical_steps,
        "fallbacks": s.fallbacks,
        "fallback_times": s.fallback_times,
        "unconverged": s.unconverged_relaxations,
        "unconverged_times": s.unconverged_times,
        "crack_events": s.crack_events.len(),
        "joint_mode": s.joint_mode,
        "activated_joints": s.activated_joints,
        "activated_over_strength": s.activated_over_strength,
        "broken_joints": s.broken_joints,
        "thermal_rebuilds": s.thermal_rebuilds,
        "heat_interval": s.heat_interval,
        "thermal_time_step": s.thermal_time_step,
        "broken_length_m": s.broken_length,
        "first_crack_time": s.crack_events.first().map(|e| e.time),
        "end_time": s.end_time,
        "wall_s": s.wall_s,
        "phases_s": {
            "heat": s.heat_s,
            "equilibrium": s.equilibrium_s,
            "assembly": s.assembly_s,
            "linear_solves": s.linear_s,
            "checkpoints": s.checkpoint_s,
            "fracture_bookkeeping": s.bookkeeping_s,
        },
        "fracture_bookkeeping": bookkeeping_json(s),
        "checkpoints": s.checkpoints,
        "restarts": s.restarts,
        "heat_step_control": s.adaptive,
        "heat_steps_with_cracks": heat_steps_with_cracks,
    });
    // the Newton system's pattern: rebuilt for new contact pairs, grown beyond it (0 expected)
    v["tangent_pattern_rebuilds"] = s.pattern_rebuilds.into();
    v["tangent_pattern_growths"] = s.pattern_growths.into();
    // (beside the literal: one more key there passes serde_json's macro recursion limit)
    v["mixed_passes"] = s.mixed_passes.into();
    paths.write(&v)
}
