//! (being written) mechanics verification cases.

use super::report::Row;
use super::VerifyOptions;
use crate::case::{Scene, VerifySpec};
use crate::comm::Comm;

/// Placeholder until the case is written.
pub fn run(
    _comm: &Comm,
    scene: &Scene,
    spec: &VerifySpec,
    _opts: &VerifyOptions,
) -> Result<Vec<Row>, String> {
    Err(format!(
        "{}: verify.kind = '{}' is not written yet",
        scene.file.display(),
        spec.kind
    ))
}
