//! Partition files: plain text, header `# fdemtm partition: <n_elements> elements, <n_parts>
//! parts`, then one part id per line (line `t + 2` holds triangle `t`). Pure text functions
//! ([`format_partition`], [`parse_partition`]) and thin file wrappers around them.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{FileProblem, PartitionError};
use crate::validate::validate_partition;

const HEADER_PREFIX: &str = "# fdemtm partition:";

/// The file text for `part` (no checks; see [`write_partition_file`]).
pub fn format_partition(part: &[u32], n_parts: u32) -> String {
    let mut s = String::with_capacity(48 + part.len() * 3);
    // Writing into a String cannot fail.
    let _ = writeln!(
        s,
        "{HEADER_PREFIX} {} elements, {n_parts} parts",
        part.len()
    );
    for p in part {
        let _ = writeln!(s, "{p}");
    }
    s
}

/// Parses partition text and checks it against the mesh: the header must announce
/// `n_elements` elements and `n_parts` parts, there must be exactly one part id `< n_parts`
/// per triangle, and no part may be empty. `source` names the text in errors (the path).
/// Trailing blank lines are allowed; Windows line ends too.
pub fn parse_partition(
    text: &str,
    source: &str,
    n_elements: usize,
    n_parts: u32,
) -> Result<Vec<u32>, PartitionError> {
    let err = |line: Option<usize>, problem| PartitionError::File {
        file: source.to_string(),
        line,
        problem,
    };
    let mut lines = text.lines();
    let first = lines.next().unwrap_or("");
    let (h_elements, h_parts) = parse_header(first).ok_or_else(|| {
        err(
            Some(1),
            FileProblem::BadHeader {
                found: first.to_string(),
            },
        )
    })?;
    if h_elements != n_elements {
        return Err(err(
            Some(1),
            FileProblem::ElementCountMismatch {
                header: h_elements,
                mesh: n_elements,
            },
        ));
    }
    if h_parts != n_parts {
        return Err(err(
            Some(1),
            FileProblem::PartCountMismatch {
                header: h_parts,
                expected: n_parts,
            },
        ));
    }

    let mut part = Vec::with_capacity(n_elements);
    let mut trailing_blank_from = None;
    for (i, raw) in lines.enumerate() {
        let line_no = i + 2;
        let text = raw.trim();
        if text.is_empty() {
            trailing_blank_from.get_or_insert(line_no);
            continue;
        }
        if let Some(blank) = trailing_blank_from {
            // A blank line followed by more content: the blank line is the error.
            return Err(err(
                Some(blank),
                FileProblem::NotAPartId {
                    text: String::new(),
                },
            ));
        }
        if part.len() == n_elements {
            return Err(err(
                Some(line_no),
                FileProblem::TooManyLines {
                    expected: n_elements,
                },
            ));
        }
        let p: u32 = text.parse().map_err(|_| {
            err(
                Some(line_no),
                FileProblem::NotAPartId {
                    text: text.to_string(),
                },
            )
        })?;
        if p >= n_parts {
            return Err(err(
                Some(line_no),
                FileProblem::PartOutOfRange { part: p, n_parts },
            ));
        }
        part.push(p);
    }
    if part.len() < n_elements {
        return Err(err(
            Some(part.len() + 2),
            FileProblem::TooFewLines {
                found: part.len(),
                expected: n_elements,
            },
        ));
    }
    match validate_partition(&part, n_elements, n_parts) {
        Err(PartitionError::EmptyPart { part: p, .. }) => {
            Err(err(None, FileProblem::EmptyPart { part: p }))
        }
        Err(other) => Err(other),
        Ok(()) => Ok(part),
    }
}

/// `(n_elements, n_parts)` from a header line, `None` if it is not one.
fn parse_header(line: &str) -> Option<(usize, u32)> {
    let rest = line.trim().strip_prefix(HEADER_PREFIX)?;
    let (elements, parts) = rest.split_once(',')?;
    let count = |s: &str, plural: &str, singular: &str| {
        let s = s.trim();
        let s = s
            .strip_suffix(plural)
            .or_else(|| s.strip_suffix(singular))?;
        Some(s.trim().to_string())
    };
    let n_elements = count(elements, "elements", "element")?.parse().ok()?;
    let n_parts = count(parts, "parts", "part")?.parse().ok()?;
    Some((n_elements, n_parts))
}

/// Reads and checks a partition file (see [`parse_partition`]); errors name the path.
pub fn read_partition_file(
    path: impl AsRef<Path>,
    n_elements: usize,
    n_parts: u32,
) -> Result<Vec<u32>, PartitionError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| PartitionError::Io {
        file: name.clone(),
        source,
    })?;
    parse_partition(&text, &name, n_elements, n_parts)
}

/// Checks `part` ([`validate_partition`] with `part.len()` elements) and writes it to `path`.
pub fn write_partition_file(
    path: impl AsRef<Path>,
    part: &[u32],
    n_parts: u32,
) -> Result<(), PartitionError> {
    validate_partition(part, part.len(), n_parts)?;
    let path = path.as_ref();
    std::fs::write(path, format_partition(part, n_parts)).map_err(|source| PartitionError::Io {
        file: path.display().to_string(),
        source,
    })
}
