//! The XDMF (version 3 XML) index of an HDF5 field file: pure text building, no I/O. One
//! Temporal collection with one Uniform grid per output step; every step grid carries its own
//! Topology (Triangle) and Geometry (XY) referencing the same `/mesh` datasets, its Time and its
//! Attributes (Node or Cell centred, scalar or 3-component vector). Read by ParaView (Xdmf3
//! reader) and by `meshio.xdmf.TimeSeriesReader`. Beside it, [`single_grid_xdmf`]: one
//! Uniform grid (the mesh and one step's fields) for `meshio.read`, which takes a domain of
//! exactly one grid and no collection.

use std::fmt::Write as _;

/// Where an attribute lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Center {
    /// One value per point (3 per triangle).
    Node,
    /// One value per triangle.
    Cell,
}

/// HDF5 element type of a referenced dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NumberType {
    Float64,
    Int64,
    UInt32,
}

impl NumberType {
    fn xdmf(self) -> (&'static str, u32) {
        match self {
            NumberType::Float64 => ("Float", 8),
            NumberType::Int64 => ("Int", 8),
            NumberType::UInt32 => ("UInt", 4),
        }
    }
}

/// One attribute of a grid: `components` is 1 (Scalar) or 2/3 (Vector).
#[derive(Debug, Clone, PartialEq)]
pub struct XdmfAttribute {
    pub name: String,
    pub center: Center,
    pub components: usize,
    pub number_type: NumberType,
    /// Absolute path of the dataset inside the HDF5 file, e.g. `/steps/3/temperature`.
    pub h5_path: String,
}

/// The static mesh description shared by all steps.
#[derive(Debug, Clone, PartialEq)]
pub struct XdmfMesh {
    /// HDF5 file name relative to the XDMF file (normally just the file name).
    pub h5_file: String,
    pub n_points: u64,
    pub n_cells: u64,
    /// `n_points x 2` f64 dataset.
    pub points_path: String,
    /// `n_cells x 3` connectivity dataset.
    pub triangles_path: String,
    pub triangles_type: NumberType,
    /// Attributes repeated in every step grid (e.g. the region id).
    pub static_attributes: Vec<XdmfAttribute>,
}

/// One output time.
#[derive(Debug, Clone, PartialEq)]
pub struct XdmfStep {
    pub time: f64,
    pub attributes: Vec<XdmfAttribute>,
}

/// Escapes the five XML special characters.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Round-trip text of a time value (shortest representation that parses back exactly).
fn time_text(t: f64) -> String {
    format!("{t:?}")
}

fn data_item(out: &mut String, indent: &str, dims: &str, nt: NumberType, file: &str, path: &str) {
    let (name, precision) = nt.xdmf();
    let _ = writeln!(
        out,
        "{indent}<DataItem Dimensions=\"{dims}\" NumberType=\"{name}\" Precision=\"{precision}\" \
         Format=\"HDF\">{}:{}</DataItem>",
        xml_escape(file),
        xml_escape(path)
    );
}

fn attribute(out: &mut String, indent: &str, mesh: &XdmfMesh, a: &XdmfAttribute) {
    let n = match a.center {
        Center::Node => mesh.n_points,
        Center::Cell => mesh.n_cells,
    };
    let (kind, dims) = if a.components <= 1 {
        ("Scalar", format!("{n}"))
    } else {
        ("Vector", format!("{n} {}", a.components))
    };
    let center = match a.center {
        Center::Node => "Node",
        Center::Cell => "Cell",
    };
    let _ = writeln!(
        out,
        "{indent}<Attribute Name=\"{}\" AttributeType=\"{kind}\" Center=\"{center}\">",
        xml_escape(&a.name)
    );
    data_item(
        out,
        &format!("{indent}  "),
        &dims,
        a.number_type,
        &mesh.h5_file,
        &a.h5_path,
    );
    let _ = writeln!(out, "{indent}</Attribute>");
}

fn grid(out: &mut String, indent: &str, name: &str, mesh: &XdmfMesh, step: Option<&XdmfStep>) {
    let _ = writeln!(
        out,
        "{indent}<Grid Name=\"{}\" GridType=\"Uniform\">",
        xml_escape(name)
    );
    let inner = format!("{indent}  ");
    let item = format!("{indent}    ");
    if let Some(s) = step {
        let _ = writeln!(out, "{inner}<Time Value=\"{}\"/>", time_text(s.time));
    }
    let _ = writeln!(
        out,
        "{inner}<Topology TopologyType=\"Triangle\" NumberOfElements=\"{}\">",
        mesh.n_cells
    );
    data_item(
        out,
        &item,
        &format!("{} 3", mesh.n_cells),
        mesh.triangles_type,
        &mesh.h5_file,
        &mesh.triangles_path,
    );
    let _ = writeln!(out, "{inner}</Topology>");
    let _ = writeln!(out, "{inner}<Geometry GeometryType=\"XY\">");
    data_item(
        out,
        &item,
        &format!("{} 2", mesh.n_points),
        NumberType::Float64,
        &mesh.h5_file,
        &mesh.points_path,
    );
    let _ = writeln!(out, "{inner}</Geometry>");
    for a in &mesh.static_attributes {
        attribute(out, &inner, mesh, a);
    }
    if let Some(s) = step {
        for a in &s.attributes {
            attribute(out, &inner, mesh, a);
        }
    }
    let _ = writeln!(out, "{indent}</Grid>");
}

/// The complete XDMF 3 document: a Temporal collection with one grid per step. With no steps
/// the collection is empty and a domain-level Uniform grid holds the mesh alone (so readers
/// still find the mesh).
pub fn temporal_xdmf(mesh: &XdmfMesh, steps: &[XdmfStep]) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    out.push_str("<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n");
    out.push_str("<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n");
    out.push_str("  <Domain>\n");
    if steps.is_empty() {
        grid(&mut out, "    ", "mesh", mesh, None);
    }
    out.push_str(
        "    <Grid Name=\"TimeSeries\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
    );
    for (k, s) in steps.iter().enumerate() {
        grid(&mut out, "      ", &format!("step_{k}"), mesh, Some(s));
    }
    out.push_str("    </Grid>\n");
    out.push_str("  </Domain>\n");
    out.push_str("</Xdmf>\n");
    out
}

/// An XDMF 3 document of one Uniform grid: the mesh with its static attributes and, if given,
/// one step's attributes (no Time element). The form `meshio.read` accepts.
pub fn single_grid_xdmf(mesh: &XdmfMesh, step: Option<&XdmfStep>) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    out.push_str("<Xdmf Version=\"3.0\">\n");
    out.push_str("  <Domain>\n");
    let untimed = step.map(|s| XdmfStep {
        time: s.time,
        attributes: s.attributes.clone(),
    });
    let mut body = String::new();
    grid(&mut body, "    ", "mesh", mesh, untimed.as_ref());
    // the grid without its Time line
    for line in body
        .lines()
        .filter(|l| !l.trim_start().starts_with("<Time "))
    {
        out.push_str(line);
        out.push('\n');
    }
    out.push_str("  </Domain>\n");
    out.push_str("</Xdmf>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts opening tags `<name ` / `<name>` (a minimal structural parse).
    fn count_open(text: &str, name: &str) -> usize {
        text.matches(&format!("<{name} ")).count() + text.matches(&format!("<{name}>")).count()
    }

    fn count_close(text: &str, name: &str) -> usize {
        text.matches(&format!("</{name}>")).count()
    }

    /// Checks that every element is closed in order (tiny stack parser for our own output).
    fn well_nested(text: &str) -> bool {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = text;
        while let Some(i) = rest.find('<') {
            rest = &rest[i + 1..];
            let end = rest.find('>').unwrap();
            let tag = &rest[..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                if stack.pop().as_deref() != Some(name) {
                    return false;
                }
            } else if !tag.ends_with('/') {
                stack.push(tag.split_whitespace().next().unwrap().to_string());
            }
        }
        stack.is_empty()
    }

    fn mesh() -> XdmfMesh {
        XdmfMesh {
            h5_file: "run.h5".into(),
            n_points: 30,
            n_cells: 10,
            points_path: "/mesh/points".into(),
            triangles_path: "/mesh/triangles".into(),
            triangles_type: NumberType::Int64,
            static_attributes: vec![XdmfAttribute {
                name: "region".into(),
                center: Center::Cell,
                components: 1,
                number_type: NumberType::UInt32,
                h5_path: "/mesh/region".into(),
            }],
        }
    }

    fn steps(n: usize) -> Vec<XdmfStep> {
        (0..n)
            .map(|k| XdmfStep {
                time: 0.1 * k as f64,
                attributes: vec![
                    XdmfAttribute {
                        name: "T".into(),
                        center: Center::Node,
                        components: 1,
                        number_type: NumberType::Float64,
                        h5_path: format!("/steps/{k}/T"),
                    },
                    XdmfAttribute {
                        name: "u".into(),
                        center: Center::Node,
                        components: 3,
                        number_type: NumberType::Float64,
                        h5_path: format!("/steps/{k}/u"),
                    },
                    XdmfAttribute {
                        name: "damage".into(),
                        center: Center::Cell,
                        components: 1,
                        number_type: NumberType::Float64,
                        h5_path: format!("/steps/{k}/damage"),
                    },
                ],
            })
            .collect()
    }

    #[test]
    fn structure_counts() {
        let text = temporal_xdmf(&mesh(), &steps(3));
        assert!(well_nested(&text), "{text}");
        assert_eq!(count_open(&text, "Xdmf"), 1);
        assert_eq!(count_open(&text, "Domain"), 1);
        // 1 collection + 3 step grids.
        assert_eq!(count_open(&text, "Grid"), 4);
        assert_eq!(count_close(&text, "Grid"), 4);
        assert_eq!(text.matches("CollectionType=\"Temporal\"").count(), 1);
        assert_eq!(count_open(&text, "Time"), 3);
        assert_eq!(count_open(&text, "Topology"), 3);
        assert_eq!(count_open(&text, "Geometry"), 3);
        // region + T + u + damage per step.
        assert_eq!(count_open(&text, "Attribute"), 12);
        assert_eq!(text.matches("Center=\"Node\"").count(), 6);
        assert_eq!(text.matches("Center=\"Cell\"").count(), 6);
        assert_eq!(text.matches("AttributeType=\"Vector\"").count(), 3);
        assert_eq!(count_open(&text, "DataItem"), 18);
        assert!(text.contains("Dimensions=\"30 2\""));
        assert!(text.contains("Dimensions=\"30 3\""));
        assert!(text.contains("Dimensions=\"10 3\""));
        assert!(text.contains(">run.h5:/steps/2/u</DataItem>"));
        assert!(text.contains("<Time Value=\"0.2\"/>"));
        assert!(text.contains("NumberOfElements=\"10\""));
    }

    #[test]
    fn no_steps_still_has_mesh() {
        let text = temporal_xdmf(&mesh(), &[]);
        assert!(well_nested(&text), "{text}");
        assert_eq!(count_open(&text, "Grid"), 2);
        assert_eq!(count_open(&text, "Time"), 0);
        assert_eq!(count_open(&text, "Topology"), 1);
    }

    #[test]
    fn times_round_trip_and_names_are_escaped() {
        for t in [0.0, 1e-300, 0.1 + 0.2, 12345.678, 1e20] {
            let s = time_text(t);
            assert_eq!(s.parse::<f64>().unwrap(), t);
        }
        assert_eq!(
            xml_escape("a<b&\"c\">'"),
            "a&lt;b&amp;&quot;c&quot;&gt;&apos;"
        );
    }

    #[test]
    fn a_single_grid_has_no_collection_and_no_time() {
        let mesh = XdmfMesh {
            h5_file: "f.h5".into(),
            n_points: 3,
            n_cells: 1,
            points_path: "/mesh/points".into(),
            triangles_path: "/mesh/triangles".into(),
            triangles_type: NumberType::Int64,
            static_attributes: vec![],
        };
        let step = XdmfStep {
            time: 2.0,
            attributes: vec![XdmfAttribute {
                name: "temperature".into(),
                center: Center::Node,
                components: 1,
                number_type: NumberType::Float64,
                h5_path: "/steps/4/temperature".into(),
            }],
        };
        let t = single_grid_xdmf(&mesh, Some(&step));
        assert_eq!(t.matches("<Grid ").count(), 1, "{t}");
        assert!(!t.contains("Collection") && !t.contains("<Time"), "{t}");
        assert!(t.contains("f.h5:/steps/4/temperature"), "{t}");
    }
}
