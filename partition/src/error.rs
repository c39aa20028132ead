//! The one error type of the crate, [`PartitionError`], and the detail of what went wrong in a
//! partition file ([`FileProblem`]). Every message names the offending quantity (and, for
//! files, the file and the 1-based line) so that it can be shown to a user as is.

use std::fmt;

/// Everything that can go wrong while building, checking, reporting or reading a partition.
#[derive(Debug)]
#[non_exhaustive]
pub enum PartitionError {
    /// `n_parts == 0` was asked for.
    NoParts,
    /// More parts (ranks) than elements (triangles): some rank would own nothing.
    TooManyParts {
        /// Requested number of parts.
        n_parts: u32,
        /// Number of elements in the mesh.
        n_elements: usize,
    },
    /// The mesh has no elements at all.
    NoElements,
    /// The weight slice does not have one entry per element.
    WeightsLength {
        /// Number of elements.
        expected: usize,
        /// Length of the slice that was given.
        got: usize,
    },
    /// METIS needs strictly positive vertex weights.
    NonPositiveWeight {
        /// Element whose weight is bad.
        element: usize,
        /// The weight.
        weight: i32,
    },
    /// A joint names an element id that does not exist.
    AdjacencyOutOfRange {
        /// Index of the joint in the adjacency list.
        joint: usize,
        /// The pair as given.
        pair: [u32; 2],
        /// Number of elements.
        n_elements: usize,
    },
    /// A joint connects an element to itself.
    SelfJoint {
        /// Index of the joint in the adjacency list.
        joint: usize,
        /// The element.
        element: u32,
    },
    /// The same pair of elements appears twice (in either orientation).
    DuplicateJoint {
        /// The pair, lower id first.
        pair: [u32; 2],
    },
    /// The graph does not fit METIS' 32-bit index type.
    TooLarge {
        /// What overflowed.
        what: &'static str,
    },
    /// METIS itself reported an error.
    Metis(String),
    /// An in-memory part vector does not have one entry per element.
    PartLength {
        /// Number of elements.
        expected: usize,
        /// Length of the part vector.
        got: usize,
    },
    /// An in-memory part vector holds a part id `>= n_parts`.
    PartOutOfRange {
        /// Element with the bad part id.
        element: usize,
        /// The part id.
        part: u32,
        /// Number of parts.
        n_parts: u32,
    },
    /// A part owns no element.
    EmptyPart {
        /// The empty part.
        part: u32,
        /// Number of parts.
        n_parts: u32,
    },
    /// Reading or writing a partition file failed at the operating-system level.
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A partition file is malformed or does not match the mesh.
    File {
        /// The file (or another name for the text source).
        file: String,
        /// 1-based line number, when the problem sits on one line.
        line: Option<usize>,
        /// What is wrong.
        problem: FileProblem,
    },
}

/// What is wrong with a partition file (see [`PartitionError::File`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum FileProblem {
    /// The file is empty or its first line is not `# fdemtm partition: N elements, P parts`.
    BadHeader {
        /// The first line as found (empty if the file is empty).
        found: String,
    },
    /// The header's element count is not the mesh's.
    ElementCountMismatch {
        /// Count in the header.
        header: usize,
        /// Count in the mesh.
        mesh: usize,
    },
    /// The header's part count is not the number of parts asked for.
    PartCountMismatch {
        /// Count in the header.
        header: u32,
        /// Count expected by the caller (e.g. the number of MPI ranks).
        expected: u32,
    },
    /// A line is not a non-negative integer.
    NotAPartId {
        /// The line as found.
        text: String,
    },
    /// A part id is `>= n_parts`.
    PartOutOfRange {
        /// The part id.
        part: u32,
        /// Number of parts.
        n_parts: u32,
    },
    /// The file ends before every element has a part id.
    TooFewLines {
        /// Part ids found.
        found: usize,
        /// Part ids expected (one per element).
        expected: usize,
    },
    /// There are more part-id lines than elements.
    TooManyLines {
        /// Part ids expected (one per element).
        expected: usize,
    },
    /// No line assigns an element to this part.
    EmptyPart {
        /// The empty part.
        part: u32,
    },
}

impl fmt::Display for PartitionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use PartitionError as E;
        match self {
            E::NoParts => write!(f, "cannot partition into 0 parts (need at least 1 rank)"),
            E::TooManyParts {
                n_parts,
                n_elements,
            } => write!(
                f,
                "more ranks ({n_parts}) than triangles ({n_elements}): every rank must own at least one triangle"
            ),
            E::NoElements => write!(f, "the mesh has no triangles to partition"),
            E::WeightsLength { expected, got } => write!(
                f,
                "weights have {got} entries but the mesh has {expected} triangles"
            ),
            E::NonPositiveWeight { element, weight } => write!(
                f,
                "weight of triangle {element} is {weight}; weights must be > 0"
            ),
            E::AdjacencyOutOfRange {
                joint,
                pair,
                n_elements,
            } => write!(
                f,
                "joint {joint} connects triangles {} and {}, but only ids 0..{n_elements} exist",
                pair[0], pair[1]
            ),
            E::SelfJoint { joint, element } => {
                write!(f, "joint {joint} connects triangle {element} to itself")
            }
            E::DuplicateJoint { pair } => write!(
                f,
                "triangles {} and {} are joined more than once",
                pair[0], pair[1]
            ),
            E::TooLarge { what } => write!(f, "graph too large for METIS 32-bit indices: {what}"),
            E::Metis(msg) => write!(f, "METIS failed: {msg}"),
            E::PartLength { expected, got } => write!(
                f,
                "partition has {got} entries but the mesh has {expected} triangles"
            ),
            E::PartOutOfRange {
                element,
                part,
                n_parts,
            } => write!(
                f,
                "triangle {element} is in part {part}, but only parts 0..{n_parts} exist"
            ),
            E::EmptyPart { part, n_parts } => {
                write!(f, "part {part} of {n_parts} owns no triangle")
            }
            E::Io { file, source } => write!(f, "{file}: {source}"),
            E::File {
                file,
                line,
                problem,
            } => {
                match line {
                    Some(l) => write!(f, "{file}:{l}: ")?,
                    None => write!(f, "{file}: ")?,
                }
                write!(f, "{problem}")
            }
        }
    }
}

impl fmt::Display for FileProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use FileProblem as P;
        match self {
            P::BadHeader { found } => write!(
                f,
                "expected header `# fdemtm partition: <n_elements> elements, <n_parts> parts`, found `{found}`"
            ),
            P::ElementCountMismatch { header, mesh } => write!(
                f,
                "partition is for {header} elements but the mesh has {mesh} triangles"
            ),
            P::PartCountMismatch { header, expected } => write!(
                f,
                "partition has {header} parts but {expected} ranks are used"
            ),
            P::NotAPartId { text } => write!(f, "expected a part id, found `{text}`"),
            P::PartOutOfRange { part, n_parts } => {
                write!(f, "part id {part} out of range (parts are 0..{n_parts})")
            }
            P::TooFewLines { found, expected } => write!(
                f,
                "file ends after {found} part ids; {expected} expected (one per triangle)"
            ),
            P::TooManyLines { expected } => write!(
                f,
                "more part ids than the {expected} triangles of the mesh"
            ),
            P::EmptyPart { part } => write!(f, "no triangle is assigned to part {part}"),
        }
    }
}

impl std::error::Error for PartitionError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PartitionError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
