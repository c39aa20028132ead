//! `fdemtm convert`: a finished field file to VTK's XML formats for tools that do not read
//! XDMF: one UnstructuredGrid (`.vtu`, ASCII) per output step with every node and cell field
//! of the step (vectors with 3 components) and the region id, a ParaView collection (`.pvd`)
//! that orders them by time, and the crack events as a PolyData of lines (`.vtp`: the broken
//! joints at their initial position, with the `/cracks` columns as cell data). Serial (one
//! process reads the file); every file is written atomically.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::atomic::write_bytes_atomic;
use super::xdmf::xml_escape;
use super::OutputError;

/// What [`convert`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Converted {
    pub pvd: PathBuf,
    pub steps: Vec<PathBuf>,
    /// The crack lines (absent when the file has no `/cracks`).
    pub cracks: Option<PathBuf>,
}

/// One data array of a piece.
struct Array {
    name: String,
    components: usize,
    values: Vec<f64>,
}

/// Converts the field file `h5` into `<dir>/<stem>.pvd`, `<dir>/<stem>_vtu/<stem>_<k>.vtu`
/// and `<dir>/<stem>_cracks.vtp`.
pub fn convert(h5: &Path, dir: &Path) -> Result<Converted, OutputError> {
    let err = |what: String| {
        move |source| OutputError::Hdf5 {
            path: h5.to_path_buf(),
            what,
            source,
        }
    };
    let file = hdf5::File::open(h5).map_err(err("opening the field file".into()))?;
    let read = |name: &str| -> Result<(Vec<usize>, Vec<f64>), OutputError> {
        let d = file
            .dataset(name)
            .map_err(err(format!("opening /{name}")))?;
        let v = d
            .read_raw::<f64>()
            .map_err(err(format!("reading /{name}")))?;
        Ok((d.shape(), v))
    };
    let (_, points) = read("mesh/points")?;
    let n_points = points.len() / 2;
    let n_cells = n_points / 3;
    let region: Vec<f64> = file
        .dataset("mesh/region")
        .and_then(|d| d.read_raw::<u32>())
        .map_err(err("reading /mesh/region".into()))?
        .into_iter()
        .map(f64::from)
        .collect();
    let stem = h5
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "fields".into());
    let sub = format!("{stem}_vtu");
    let steps_group = file.group("steps").map_err(err("opening /steps".into()))?;
    let mut names = steps_group
        .member_names()
        .map_err(err("listing /steps".into()))?;
    names.sort_by_key(|n| n.parse::<usize>().unwrap_or(usize::MAX));
    if names.is_empty() {
        return Err(OutputError::Invalid {
            path: h5.to_path_buf(),
            what: "it has no output steps (a checkpoint? convert takes the <prefix>.h5 of a run)"
                .into(),
        });
    }
    let mut written = Vec::new();
    let mut collection = Vec::new();
    for k in &names {
        let g = steps_group
            .group(k)
            .map_err(err(format!("opening /steps/{k}")))?;
        let time: f64 = g
            .attr("time")
            .and_then(|a| a.read_scalar())
            .map_err(err(format!("reading /steps/{k} time")))?;
        let mut point_data = Vec::new();
        let mut cell_data = vec![Array {
            name: "region".into(),
            components: 1,
            values: region.clone(),
        }];
        let mut fields = g
            .member_names()
            .map_err(err(format!("listing /steps/{k}")))?;
        fields.sort();
        for f in fields {
            let (shape, values) = read(&format!("steps/{k}/{f}"))?;
            match shape.as_slice() {
                [m] if *m == n_points => point_data.push(Array {
                    name: f,
                    components: 1,
                    values,
                }),
                [m] if *m == n_cells => cell_data.push(Array {
                    name: f,
                    components: 1,
                    values,
                }),
                [m, c] if *m == n_points => point_data.push(Array {
                    name: f,
                    components: 3,
                    values: pad3(&values, *c),
                }),
                _ => {}
            }
        }
        let name = format!("{stem}_{k}.vtu");
        let path = dir.join(&sub).join(&name);
        std::fs::create_dir_all(dir.join(&sub)).map_err(|source| OutputError::Io {
            path: dir.join(&sub),
            what: "creating the VTU folder".into(),
            source,
        })?;
        let text = unstructured_grid(&points, &point_data, &cell_data);
        write_bytes_atomic(&path, text.as_bytes())?;
        collection.push((time, format!("{sub}/{name}")));
        written.push(path);
    }
    let pvd = dir.join(format!("{stem}.pvd"));
    write_bytes_atomic(&pvd, pvd_text(&collection).as_bytes())?;
    let cracks = match file.dataset("cracks") {
        Ok(d) => {
            let columns: Vec<String> = d
                .attr("columns")
                .and_then(|a| a.read_raw::<hdf5::types::VarLenUnicode>())
                .map_err(err("reading /cracks columns".into()))?
                .iter()
                .map(|s| s.as_str().to_string())
                .collect();
            let rows = d.read_raw::<f64>().map_err(err("reading /cracks".into()))?;
            let path = dir.join(format!("{stem}_cracks.vtp"));
            let text = crack_lines(&columns, &rows).ok_or_else(|| OutputError::Invalid {
                path: h5.to_path_buf(),
                what: "/cracks has no x0, y0, x1, y1 columns".into(),
            })?;
            write_bytes_atomic(&path, text.as_bytes())?;
            Some(path)
        }
        Err(_) => None,
    };
    Ok(Converted {
        pvd,
        steps: written,
        cracks,
    })
}

/// `[x, y]` or `[x, y, z]` rows as `[x, y, z]` rows.
fn pad3(values: &[f64], c: usize) -> Vec<f64> {
    values
        .chunks_exact(c.max(1))
        .flat_map(|r| {
            [
                r[0],
                r.get(1).copied().unwrap_or(0.0),
                r.get(2).copied().unwrap_or(0.0),
            ]
        })
        .collect()
}

fn data_array(out: &mut String, a: &Array) {
    let _ = write!(
        out,
        "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">",
        xml_escape(&a.name),
        a.components
    );
    numbers(out, &a.values);
    out.push_str("</DataArray>\n");
}

/// Values separated by spaces, round-trip precision, NaN as VTK reads it.
fn numbers(out: &mut String, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.push(' ');
        }
        if v.is_nan() {
            out.push_str("nan");
        } else {
            let _ = write!(out, "{v:?}");
        }
    }
}

/// A VTU of triangles whose points are `points` (`[x, y]` pairs, 3 per triangle).
fn unstructured_grid(points: &[f64], point_data: &[Array], cell_data: &[Array]) -> String {
    let n_points = points.len() / 2;
    let n_cells = n_points / 3;
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n  <UnstructuredGrid>\n",
    );
    let _ = writeln!(
        out,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">"
    );
    out.push_str("      <Points>\n");
    data_array(
        &mut out,
        &Array {
            name: "Points".into(),
            components: 3,
            values: pad3(points, 2),
        },
    );
    out.push_str("      </Points>\n      <Cells>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    let ids: Vec<String> = (0..n_points).map(|i| i.to_string()).collect();
    out.push_str(&ids.join(" "));
    out.push_str("</DataArray>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    let offsets: Vec<String> = (1..=n_cells).map(|c| (3 * c).to_string()).collect();
    out.push_str(&offsets.join(" "));
    out.push_str("</DataArray>\n");
    out.push_str("        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
    out.push_str(&vec!["5"; n_cells].join(" "));
    out.push_str("</DataArray>\n      </Cells>\n");
    for (tag, arrays) in [("PointData", point_data), ("CellData", cell_data)] {
        let _ = writeln!(out, "      <{tag}>");
        for a in arrays {
            data_array(&mut out, a);
        }
        let _ = writeln!(out, "      </{tag}>");
    }
    out.push_str("    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out
}

/// The ParaView collection of `(time, relative file)` steps.
fn pvd_text(steps: &[(f64, String)]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" \
         byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in steps {
        let _ = writeln!(
            out,
            "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(f)
        );
    }
    out.push_str("  </Collection>\n</VTKFile>\n");
    out
}

/// The crack events as a VTP of lines (one per event, from `(x0, y0)` to `(x1, y1)`), every
/// column of the table as cell data; `None` without those columns.
fn crack_lines(columns: &[String], rows: &[f64]) -> Option<String> {
    let ncol = columns.len().max(1);
    let col = |name: &str| columns.iter().position(|c| c == name);
    let (x0, y0, x1, y1) = (col("x0")?, col("y0")?, col("x1")?, col("y1")?);
    let events: Vec<&[f64]> = rows.chunks_exact(ncol).collect();
    let n = events.len();
    let mut pts = Vec::with_capacity(6 * n);
    for r in &events {
        pts.extend([r[x0], r[y0], 0.0, r[x1], r[y1], 0.0]);
    }
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n  <PolyData>\n",
    );
    let _ = writeln!(
        out,
        "    <Piece NumberOfPoints=\"{}\" NumberOfLines=\"{n}\">",
        2 * n
    );
    out.push_str("      <Points>\n");
    data_array(
        &mut out,
        &Array {
            name: "Points".into(),
            components: 3,
            values: pts,
        },
    );
    out.push_str("      </Points>\n      <Lines>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    out.push_str(
        &(0..2 * n)
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(" "),
    );
    out.push_str("</DataArray>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    out.push_str(
        &(1..=n)
            .map(|i| (2 * i).to_string())
            .collect::<Vec<_>>()
            .join(" "),
    );
    out.push_str("</DataArray>\n      </Lines>\n      <CellData>\n");
    for (c, name) in columns.iter().enumerate() {
        let values: Vec<f64> = events.iter().map(|r| r[c]).collect();
        data_array(
            &mut out,
            &Array {
                name: name.clone(),
                components: 1,
                values,
            },
        );
    }
    out.push_str("      </CellData>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_lists_its_triangles_and_fields() {
        let points = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0];
        let t = unstructured_grid(
            &points,
            &[Array {
                name: "temperature".into(),
                components: 1,
                values: vec![300.0, 301.0, 302.5],
            }],
            &[],
        );
        assert!(t.contains("NumberOfPoints=\"3\" NumberOfCells=\"1\""));
        assert!(t.contains(">0.0 0.0 0.0 1.0 0.0 0.0 0.0 1.0 0.0</DataArray>"));
        assert!(t.contains(
            "Name=\"temperature\" NumberOfComponents=\"1\" format=\"ascii\">300.0 301.0 302.5<"
        ));
        assert!(t.contains("Name=\"types\" format=\"ascii\">5<"));
    }

    #[test]
    fn cracks_need_their_end_columns() {
        let cols: Vec<String> = ["time", "x0", "y0", "x1", "y1"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let t = crack_lines(&cols, &[1.0, 0.0, 0.0, 1.0, 1.0]).unwrap();
        assert!(t.contains("NumberOfLines=\"1\""));
        assert!(crack_lines(&cols[..2], &[1.0, 0.0]).is_none());
    }
}
