//! The files `fdemtm run` leaves after a coupled run beside its field file (rank 0): the
//! temperature history `<prefix>_history.csv` read back from the finished field file, and
//! the four PNG plots of `fdemtm::io::run_plots` (unless `--no-plots`).

use fdemtm::coupled::CoupledSummary;
use fdemtm::guard::print_line;
use fdemtm::io::run_files::{history_csv, read_history};
use fdemtm::io::run_plots::{write_run_plots, RunPlots};
use fdemtm::io::write_bytes_atomic;
use std::path::Path;

/// Rank 0, after the field file `h5` is finished.
pub fn history_and_plots(
    scene: &fdemtm::case::Scene,
    info: Option<&fdemtm::model::ModelInfo>,
    h5: &Path,
    s: &CoupledSummary,
    plots: bool,
) -> Result<(), String> {
    let out = &scene.output;
    let history = read_history(h5, &s.crack_events).map_err(|e| e.to_string())?;
    let csv = out.directory.join(format!("{}_history.csv", out.prefix));
    write_bytes_atomic(&csv, history_csv(&history).as_bytes()).map_err(|e| e.to_string())?;
    print_line(&format!(
        "history: {} (largest and mean temperature, crack events at every output)",
        csv.display()
    ));
    if !plots {
        return Ok(());
    }
    let outline: Vec<[f64; 4]> = info
        .map_or(&[][..], |i| &i.outline[..])
        .chunks_exact(5)
        .map(|r| [r[1], r[2], r[3], r[4]])
        .collect();
    let start = history.first().map_or(0.0, |h| h.time.min(0.0));
    let paths = write_run_plots(&RunPlots {
        dir: &out.directory,
        prefix: &out.prefix,
        outline: &outline,
        events: &s.crack_events,
        history: &history,
        time_range: (start, s.end_time),
    })
    .map_err(|e| e.to_string())?;
    let names: Vec<String> = paths
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    print_line(&format!(
        "plots: {} in {} (--no-plots skips them)",
        names.join(", "),
        out.directory.display()
    ));
    Ok(())
}
