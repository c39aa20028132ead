//! Partition files: round trip through a real file, and each format/consistency error with
//! the file name and line it reports.

use std::path::PathBuf;

use fdemtm_partition::{
    format_partition, parse_partition, read_partition_file, write_partition_file, FileProblem,
    PartitionError,
};

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "fdemtm-partition-test-{}-{name}",
        std::process::id()
    ))
}

/// The (line, problem) of a file error; panics on any other result.
fn file_error(r: Result<Vec<u32>, PartitionError>) -> (Option<usize>, FileProblem) {
    match r {
        Err(PartitionError::File {
            file,
            line,
            problem,
        }) => {
            assert_eq!(file, "case.part");
            (line, problem)
        }
        other => panic!("expected a file error, got {other:?}"),
    }
}

#[test]
fn round_trip_through_a_file() {
    let part = vec![0, 2, 1, 1, 0, 2, 2];
    let path = temp_path("round-trip.part");
    write_partition_file(&path, &part, 3).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text,
        "# fdemtm partition: 7 elements, 3 parts\n0\n2\n1\n1\n0\n2\n2\n"
    );
    assert_eq!(read_partition_file(&path, 7, 3).unwrap(), part);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn lenient_about_line_ends_and_trailing_blank_lines() {
    let text = "# fdemtm partition: 3 elements, 2 parts\r\n1\r\n0 \r\n1\r\n\r\n\n";
    assert_eq!(
        parse_partition(text, "case.part", 3, 2).unwrap(),
        vec![1, 0, 1]
    );
}

#[test]
fn write_refuses_an_invalid_partition() {
    let path = temp_path("never-written.part");
    assert!(matches!(
        write_partition_file(&path, &[0, 0], 2),
        Err(PartitionError::EmptyPart {
            part: 1,
            n_parts: 2
        })
    ));
    assert!(matches!(
        write_partition_file(&path, &[0, 5], 2),
        Err(PartitionError::PartOutOfRange {
            element: 1,
            part: 5,
            ..
        })
    ));
    assert!(!path.exists());
}

#[test]
fn header_errors() {
    let (line, p) = file_error(parse_partition("", "case.part", 3, 2));
    assert_eq!(line, Some(1));
    assert!(matches!(p, FileProblem::BadHeader { .. }));

    let (line, p) = file_error(parse_partition("0\n1\n0\n", "case.part", 3, 2));
    assert_eq!(line, Some(1));
    assert_eq!(p, FileProblem::BadHeader { found: "0".into() });

    let text = format_partition(&[0, 1, 0, 1], 2);
    let (line, p) = file_error(parse_partition(&text, "case.part", 3, 2));
    assert_eq!(line, Some(1));
    assert_eq!(p, FileProblem::ElementCountMismatch { header: 4, mesh: 3 });

    let text = format_partition(&[0, 1, 2], 3);
    let (line, p) = file_error(parse_partition(&text, "case.part", 3, 2));
    assert_eq!(line, Some(1));
    assert_eq!(
        p,
        FileProblem::PartCountMismatch {
            header: 3,
            expected: 2
        }
    );
}

#[test]
fn body_errors_name_the_line() {
    let h = "# fdemtm partition: 3 elements, 2 parts\n";

    let e = parse_partition(&format!("{h}0\n7\n1\n"), "case.part", 3, 2).unwrap_err();
    assert_eq!(
        e.to_string(),
        "case.part:3: part id 7 out of range (parts are 0..2)"
    );
    let (line, p) = file_error(Err(e));
    assert_eq!(
        (line, p),
        (
            Some(3),
            FileProblem::PartOutOfRange {
                part: 7,
                n_parts: 2
            }
        )
    );

    let (line, p) = file_error(parse_partition(
        &format!("{h}0\n1\nx1\n"),
        "case.part",
        3,
        2,
    ));
    assert_eq!(
        (line, p),
        (Some(4), FileProblem::NotAPartId { text: "x1".into() })
    );

    let (line, p) = file_error(parse_partition(
        &format!("{h}0\n-1\n1\n"),
        "case.part",
        3,
        2,
    ));
    assert_eq!(
        (line, p),
        (Some(3), FileProblem::NotAPartId { text: "-1".into() })
    );

    let (line, p) = file_error(parse_partition(
        &format!("{h}0\n\n1\n0\n"),
        "case.part",
        3,
        2,
    ));
    assert_eq!(
        (line, p),
        (
            Some(3),
            FileProblem::NotAPartId {
                text: String::new()
            }
        )
    );

    let (line, p) = file_error(parse_partition(&format!("{h}0\n1\n"), "case.part", 3, 2));
    assert_eq!(
        (line, p),
        (
            Some(4),
            FileProblem::TooFewLines {
                found: 2,
                expected: 3
            }
        )
    );

    let (line, p) = file_error(parse_partition(
        &format!("{h}0\n1\n1\n0\n"),
        "case.part",
        3,
        2,
    ));
    assert_eq!(
        (line, p),
        (Some(5), FileProblem::TooManyLines { expected: 3 })
    );

    let e = parse_partition(&format!("{h}1\n1\n1\n"), "case.part", 3, 2).unwrap_err();
    assert_eq!(
        e.to_string(),
        "case.part: no triangle is assigned to part 0"
    );
    let (line, p) = file_error(Err(e));
    assert_eq!((line, p), (None, FileProblem::EmptyPart { part: 0 }));
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let path = temp_path("does-not-exist.part");
    let e = read_partition_file(&path, 3, 2).unwrap_err();
    assert!(matches!(e, PartitionError::Io { .. }));
    assert!(e.to_string().contains("does-not-exist.part"), "{e}");
}
