//! Gmsh MSH 4.1 import: 2-D triangles; physical groups of lines become named boundaries,
//! physical groups of surfaces become material regions.
//!
//! - 3-node triangles (type 2) are the elements; triangles of a physical surface group form the
//!   region of that group (named from `$PhysicalNames`, else `physical_<tag>`; an entity in
//!   several surface groups takes the first); triangles in no surface group form region `rock`.
//! - 2-node lines (type 1) of physical curve groups form the named boundaries (same naming);
//!   each line must be an edge of exactly one triangle. Lines in no group are ignored.
//!   Boundary edges are stored oriented as in their triangle.
//! - Points are ignored; any other element type (quadrangles, second-order, 3-D) is an error.
//! - Only nodes used by triangles are kept, numbered by first use; `z` must be ~0.
//! - Clockwise triangles are flipped to counter-clockwise; zero-area ones are kept for
//!   `quality::check` to reject.
//!
//! `$Entities` and `$Elements` are parsed by the `mshio` crate (ASCII and binary); a panic in it
//! is caught and becomes one error line. `$PhysicalNames`, which mshio does not read, is read
//! here (Gmsh writes it as text in binary files too), and so is `$Nodes` (`msh_scan`): mshio
//! drops node tags when they are dense, and nodes must be found by their tags, listed in any
//! order. Before mshio runs, every count in the `$Nodes` and `$Elements` headers is checked
//! against the file's size and the blocks; refused are: tag 0 or negative, duplicate node tags,
//! counts that do not add up, non-finite coordinates, elements referring to undefined nodes,
//! line and triangle blocks of an entity that `$Entities` does not define (such as tag -1), and
//! names with control characters.

use super::msh_scan::{self, Format};
use super::quality::{edge_key, find_edge, sorted_edges};
use super::{Boundary, Mesh, MeshError};
use mshio::ElementType;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

/// Reads a Gmsh MSH 4.1 file (ASCII or binary).
pub fn read_msh(path: &Path) -> Result<Mesh, MeshError> {
    let ferr = |msg: String| MeshError::File {
        path: path.display().to_string(),
        msg,
    };
    let bytes = std::fs::read(path).map_err(|e| ferr(format!("cannot read the file: {e}")))?;
    read_msh_bytes(&bytes).map_err(ferr)
}

/// Parses the contents of a Gmsh MSH 4.1 file; errors are plain messages (no path), one line.
pub fn read_msh_bytes(bytes: &[u8]) -> Result<Mesh, String> {
    let fmt = check_header(bytes)?;
    let names = physical_names(bytes)?;
    // Our own reading of the nodes (with their tags) and check of the element counts, before
    // mshio reads the file.
    let nodes = msh_scan::nodes(bytes, fmt)?;
    let blocks = msh_scan::element_blocks(bytes, fmt)?;

    let parsed = crate::guard::catch_quietly(|| match mshio::parse_msh_bytes(bytes) {
        Ok(f) => Ok(f),
        Err(e) => Err(describe_parse_error(bytes, &e)),
    });
    let msh = match parsed {
        Ok(Ok(f)) => f,
        Ok(Err(msg)) => return Err(msg),
        Err(panic) => {
            return Err(format!(
                "the MSH parser failed on this file (garbled or unsupported MSH 4.1): {panic}"
            ))
        }
    };

    // Physical tags of curves and surfaces; the entities that exist, by dimension.
    let mut curve_groups: HashMap<i32, Vec<i32>> = HashMap::new();
    let mut surface_groups: HashMap<i32, Vec<i32>> = HashMap::new();
    let mut entities: HashSet<(i32, i32)> = HashSet::new();
    if let Some(ent) = &msh.data.entities {
        for c in &ent.curves {
            curve_groups.insert(c.tag, c.physical_tags.iter().map(|t| t.abs()).collect());
        }
        for s in &ent.surfaces {
            surface_groups.insert(s.tag, s.physical_tags.iter().map(|t| t.abs()).collect());
        }
        entities.extend(ent.points.iter().map(|p| (0, p.tag)));
        entities.extend(ent.curves.iter().map(|c| (1, c.tag)));
        entities.extend(ent.surfaces.iter().map(|s| (2, s.tag)));
        entities.extend(ent.volumes.iter().map(|v| (3, v.tag)));
    }
    let group_name = |dim: i32, tag: i32| -> String {
        names
            .get(&(dim, tag))
            .cloned()
            .unwrap_or_else(|| format!("physical_{tag}"))
    };

    let node_index = &nodes.index;
    let coords = &nodes.coords;
    let coord_tag = &nodes.tags;

    let elements = msh
        .data
        .elements
        .as_ref()
        .ok_or_else(|| "the file has no $Elements section".to_string())?;
    let listed: u64 = elements
        .element_blocks
        .iter()
        .map(|b| b.elements.len() as u64)
        .sum();
    if listed != elements.num_elements {
        return Err(format!(
            "$Elements: the element blocks list {listed} elements but the header declares {}",
            elements.num_elements
        ));
    }
    for (i, block) in elements.element_blocks.iter().enumerate() {
        // points are ignored, whatever their entity
        let used = !matches!(block.element_type, ElementType::Pnt);
        if used && !entities.contains(&(block.entity_dim, block.entity_tag)) {
            let which = if i < blocks.blocks.len() {
                blocks.describe(bytes, fmt, i)
            } else {
                format!("element block {}", i + 1)
            };
            return Err(format!(
                "$Elements: {which} belongs to entity {} of dimension {}, which $Entities does \
                 not define",
                block.entity_tag, block.entity_dim
            ));
        }
    }

    // Triangles (in file order) and lines.
    let mut tri_nodes: Vec<[usize; 3]> = Vec::new();
    let mut tri_group: Vec<Option<i32>> = Vec::new();
    // Lines: (element tag, node indices, physical curve groups).
    let mut lines: Vec<(u64, [usize; 2], i32)> = Vec::new();
    let lookup = |tag: u64, elem: u64| -> Result<usize, String> {
        node_index
            .get(&tag)
            .copied()
            .ok_or_else(|| format!("element {elem} refers to node {tag}, which is not defined"))
    };
    for block in &elements.element_blocks {
        match block.element_type {
            ElementType::Tri3 => {
                let group = surface_groups
                    .get(&block.entity_tag)
                    .and_then(|g| g.first().copied())
                    .filter(|_| block.entity_dim == 2);
                for e in &block.elements {
                    let mut t = [0usize; 3];
                    for (tk, &n) in t.iter_mut().zip(&e.nodes) {
                        *tk = lookup(n, e.element_tag)?;
                    }
                    tri_nodes.push(t);
                    tri_group.push(group);
                }
            }
            ElementType::Lin2 => {
                let groups = if block.entity_dim == 1 {
                    curve_groups
                        .get(&block.entity_tag)
                        .cloned()
                        .unwrap_or_default()
                } else {
                    Vec::new()
                };
                if groups.is_empty() {
                    continue;
                }
                for e in &block.elements {
                    let p = lookup(e.nodes[0], e.element_tag)?;
                    let q = lookup(e.nodes[1], e.element_tag)?;
                    for &g in &groups {
                        lines.push((e.element_tag, [p, q], g));
                    }
                }
            }
            ElementType::Pnt => {}
            other => {
                let tag = block.elements.first().map(|e| e.element_tag).unwrap_or(0);
                return Err(format!(
                    "unsupported element type {other:?} (element {tag}, entity dimension {}): \
                     only 3-node triangles and 2-node lines are read (use a first-order \
                     triangle mesh)",
                    block.entity_dim
                ));
            }
        }
    }
    if tri_nodes.is_empty() {
        return Err(
            "the file has no 3-node triangles (element type 2): a 2-D mesh is needed \
                    (gmsh -2), and where the .geo defines physical groups Gmsh saves only the \
                    elements in them: add a Physical Surface, or set Mesh.SaveAll = 1"
                .into(),
        );
    }

    // Compact the vertices used by triangles, in first-use order.
    let mut new_id = vec![u32::MAX; coords.len()];
    let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(tri_nodes.len());
    for t in &tri_nodes {
        triangles.push(t.map(|n| {
            if new_id[n] == u32::MAX {
                new_id[n] = x.len() as u32;
                x.push(coords[n][0]);
                y.push(coords[n][1]);
                z.push(coords[n][2]);
            }
            new_id[n]
        }));
    }
    let ext = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                (a.min(c), b.max(c))
            });
        hi - lo
    };
    let size = ext(&x).max(ext(&y));
    let ztol = 1e-9 * size.max(f64::MIN_POSITIVE);
    if let Some(i) = z.iter().position(|z| z.is_nan() || z.abs() > ztol) {
        let n = new_id.iter().position(|&v| v as usize == i).unwrap_or(0);
        let tag = coord_tag[n];
        return Err(format!(
            "node {tag} has z = {} (a 2-D mesh in the plane z = 0 is required)",
            z[i]
        ));
    }

    // Orient counter-clockwise.
    for t in triangles.iter_mut() {
        let [a, b, c] = t.map(|v| v as usize);
        let area2 = (x[b] - x[a]) * (y[c] - y[a]) - (x[c] - x[a]) * (y[b] - y[a]);
        if area2 < 0.0 {
            t.swap(1, 2);
        }
    }

    // Regions.
    let mut regions: Vec<String> = Vec::new();
    let mut region_of_group: BTreeMap<i32, u32> = BTreeMap::new();
    let mut groups: Vec<i32> = tri_group.iter().flatten().copied().collect();
    groups.sort_unstable();
    groups.dedup();
    let region_index = |name: String, regions: &mut Vec<String>| -> u32 {
        match regions.iter().position(|r| *r == name) {
            Some(i) => i as u32,
            None => {
                regions.push(name);
                (regions.len() - 1) as u32
            }
        }
    };
    for g in groups {
        let r = region_index(group_name(2, g), &mut regions);
        region_of_group.insert(g, r);
    }
    let mut rock = None;
    let mut triangle_region = Vec::with_capacity(triangles.len());
    for g in &tri_group {
        triangle_region.push(match g {
            Some(g) => region_of_group[g],
            None => *rock.get_or_insert_with(|| region_index("rock".into(), &mut regions)),
        });
    }

    // Boundaries.
    let sorted = sorted_edges(&triangles);
    let mut by_group: BTreeMap<i32, Vec<[u32; 2]>> = BTreeMap::new();
    for &(tag, [p, q], g) in &lines {
        let (a, b) = (new_id[p], new_id[q]);
        if a == u32::MAX || b == u32::MAX {
            return Err(format!(
                "line element {tag} (physical group '{}') is not an edge of any triangle",
                group_name(1, g)
            ));
        }
        let r = find_edge(&sorted, edge_key(a, b));
        if r.is_empty() {
            return Err(format!(
                "line element {tag} (physical group '{}') is not an edge of any triangle",
                group_name(1, g)
            ));
        }
        if r.len() > 1 {
            return Err(format!(
                "line element {tag} (physical group '{}') is an interior edge shared by {} \
                 triangles; boundary groups must lie on the mesh boundary",
                group_name(1, g),
                r.len()
            ));
        }
        let e = sorted[r.start];
        let t = triangles[e.tri as usize];
        let edge = [t[e.edge as usize], t[(e.edge as usize + 1) % 3]];
        by_group.entry(g).or_default().push(edge);
    }
    let mut boundaries: Vec<Boundary> = Vec::new();
    for (g, mut edges) in by_group {
        // A curve listed twice in one group gives the same edge twice: keep one.
        let mut seen = std::collections::HashSet::new();
        edges.retain(|e| seen.insert(edge_key(e[0], e[1])));
        let name = group_name(1, g);
        match boundaries.iter_mut().find(|b| b.name == name) {
            Some(b) => {
                for e in edges {
                    if seen_in(&b.edges, e) {
                        continue;
                    }
                    b.edges.push(e);
                }
            }
            None => boundaries.push(Boundary { name, edges }),
        }
    }

    Ok(Mesh {
        x,
        y,
        triangles,
        triangle_region,
        regions,
        boundaries,
    })
}

fn seen_in(edges: &[[u32; 2]], e: [u32; 2]) -> bool {
    let k = edge_key(e[0], e[1]);
    edges.iter().any(|f| edge_key(f[0], f[1]) == k)
}

/// Checks the `$MeshFormat` header for version 4.1 (before mshio, for a clear message) and
/// returns how the file is written.
fn check_header(bytes: &[u8]) -> Result<Format, String> {
    let start = bytes
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    let rest = &bytes[start..];
    if !rest.starts_with(b"$MeshFormat") {
        return Err("not a Gmsh MSH file (it does not start with $MeshFormat)".into());
    }
    let body = &rest[b"$MeshFormat".len()..];
    let body = &body[body.iter().take_while(|c| c.is_ascii_whitespace()).count()..];
    let line_len = body.iter().position(|&c| c == b'\n').unwrap_or(body.len());
    let line = String::from_utf8_lossy(&body[..line_len])
        .trim()
        .to_string();
    let mut words = line.split_whitespace();
    let version = words.next().unwrap_or("");
    if version.parse::<f64>().ok() != Some(4.1) {
        return Err(format!(
            "MSH format version '{}' is not supported: only version 4.1 is read (in Gmsh: \
             -format msh41, or Mesh.MshFileVersion = 4.1)",
            version.escape_debug()
        ));
    }
    let bad = || {
        format!(
            "$MeshFormat: cannot read the line '{}'",
            line.escape_debug()
        )
    };
    let file_type: u32 = words.next().and_then(|w| w.parse().ok()).ok_or_else(bad)?;
    let size_t: usize = words.next().and_then(|w| w.parse().ok()).ok_or_else(bad)?;
    if file_type > 1 || !(size_t == 4 || size_t == 8) {
        return Err(format!(
            "$MeshFormat: file type {file_type} with data size {size_t} is not supported \
             (expected 0 for ASCII or 1 for binary, and 4 or 8)"
        ));
    }
    let mut little_endian = true;
    if file_type == 1 {
        let one = body.get(line_len + 1..line_len + 5).unwrap_or(&[]);
        if one == 1i32.to_be_bytes() {
            little_endian = false;
        } else if one != 1i32.to_le_bytes() {
            return Err(
                "$MeshFormat: a binary file must have the integer 1 after the header line".into(),
            );
        }
    }
    Ok(Format {
        binary: file_type == 1,
        little_endian,
        size_t,
    })
}

/// Reads the `$PhysicalNames` section: (dimension, tag) -> name.
fn physical_names(bytes: &[u8]) -> Result<HashMap<(i32, i32), String>, String> {
    let mut out = HashMap::new();
    let key = b"$PhysicalNames";
    let Some(pos) = bytes
        .windows(key.len() + 1)
        .position(|w| w[0] == b'\n' && &w[1..] == key)
    else {
        return Ok(out);
    };
    let text_start = pos + 1 + key.len();
    let end = bytes[text_start..]
        .windows(b"$EndPhysicalNames".len())
        .position(|w| w == b"$EndPhysicalNames")
        .ok_or_else(|| "$PhysicalNames section has no $EndPhysicalNames".to_string())?;
    let text = String::from_utf8_lossy(&bytes[text_start..text_start + end]);
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let count: usize = lines
        .next()
        .and_then(|l| l.parse().ok())
        .ok_or_else(|| "$PhysicalNames: the first line must be the number of names".to_string())?;
    for _ in 0..count {
        let line = lines
            .next()
            .ok_or_else(|| format!("$PhysicalNames: expected {count} names"))?;
        let bad = || {
            format!(
                "$PhysicalNames: cannot read the line '{}'",
                line.escape_debug()
            )
        };
        let mut it = line.splitn(3, char::is_whitespace);
        let dim: i32 = it.next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
        let tag: i32 = it
            .next()
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(bad)?;
        let rest = it.next().ok_or_else(bad)?.trim();
        let (a, b) = (rest.find('"'), rest.rfind('"'));
        let name = match (a, b) {
            (Some(a), Some(b)) if b > a => rest[a + 1..b].to_string(),
            _ => return Err(bad()),
        };
        if name.chars().any(char::is_control) {
            return Err(format!(
                "$PhysicalNames: the name '{}' has a control character",
                name.escape_debug()
            ));
        }
        out.insert((dim, tag), name);
    }
    Ok(out)
}

/// The first `$Section` not closed by its `$EndSection` (a hint when mshio gives no details).
fn section_mismatch(bytes: &[u8]) -> Option<String> {
    let mut open: Option<(String, usize)> = None;
    for (i, line) in bytes.split(|&c| c == b'\n').enumerate() {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.len() < 2 || line[0] != b'$' || !line[1..].iter().all(u8::is_ascii_alphanumeric) {
            continue;
        }
        let name = String::from_utf8_lossy(&line[1..]).to_string();
        match (&open, name.strip_prefix("End")) {
            (None, None) => open = Some((name, i + 1)),
            (Some((o, _)), Some(e)) if e == o => open = None,
            (Some((o, l)), _) => {
                return Some(format!(
                    "section ${o} (line {l}) is not closed by $End{o} (found ${name} at line {})",
                    i + 1
                ))
            }
            (None, Some(_)) => {
                return Some(format!("${name} at line {} closes no open section", i + 1))
            }
        }
    }
    open.map(|(o, l)| format!("section ${o} (line {l}) is not closed by $End{o}"))
}

/// A short message from an mshio error: where (line, byte offset) and what.
fn describe_parse_error(bytes: &[u8], e: &mshio::MshParserError<&[u8]>) -> String {
    let bt = e.filtered_backtrace();
    let Some((at, kind)) = bt.first() else {
        return match section_mismatch(bytes) {
            Some(m) => format!("the file could not be parsed as MSH 4.1: {m}"),
            None => "the file could not be parsed as MSH 4.1".into(),
        };
    };
    let offset = (at.as_ptr() as usize).saturating_sub(bytes.as_ptr() as usize);
    let offset = offset.min(bytes.len());
    let line = bytes[..offset].iter().filter(|&&c| c == b'\n').count() + 1;
    let mut msg = format!("MSH parse error near line {line} (byte {offset}): {kind}");
    let ctx: Vec<String> = bt[1..]
        .iter()
        .rev()
        .map(|(_, k)| match k.context() {
            Some(c) => c.to_string(),
            None => k.to_string(),
        })
        .collect();
    if !ctx.is_empty() {
        msg.push_str(&format!(" (in {})", ctx.join(" > ")));
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::quality::check;
    use std::io::Write;
    use std::path::PathBuf;

    fn data(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name)
    }

    fn boundary<'a>(m: &'a Mesh, name: &str) -> &'a Boundary {
        &m.boundaries[m
            .boundary_index(name)
            .unwrap_or_else(|| panic!("no boundary {name}"))]
    }

    fn file_error(bytes: &[u8]) -> String {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(bytes).unwrap();
        match read_msh(f.path()) {
            Err(MeshError::File { path, msg }) => {
                assert_eq!(path, f.path().display().to_string());
                msg
            }
            other => panic!("expected a file error, got {other:?}"),
        }
    }

    fn check_square(m: &Mesh) {
        assert_eq!(m.n_triangles(), 4);
        assert_eq!(m.n_vertices(), 5);
        assert_eq!(m.regions, vec!["granite".to_string()]);
        assert!(m.triangle_region.iter().all(|&r| r == 0));
        let names: Vec<&str> = m.boundaries.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["bottom", "right", "top", "left"]);
        for b in &m.boundaries {
            assert_eq!(b.edges.len(), 1);
        }
        // Element 6 was clockwise: flipped. All counter-clockwise now.
        for t in 0..4 {
            assert!((m.triangle_area(t) - 0.25).abs() < 1e-15);
        }
        // The right boundary runs from (1,0) to (1,1) (the triangle's way round).
        let [p, q] = boundary(m, "right").edges[0];
        assert_eq!((m.x[p as usize], m.y[p as usize]), (1.0, 0.0));
        assert_eq!((m.x[q as usize], m.y[q as usize]), (1.0, 1.0));
        let r = check(m).unwrap();
        assert!((r.min_angle_deg - 45.0).abs() < 1e-9 && (r.max_angle_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn ascii_square() {
        let m = read_msh(&data("square_4tri.msh")).unwrap();
        check_square(&m);
    }

    #[test]
    fn two_regions_sparse_tags() {
        let m = read_msh(&data("two_regions_sparse.msh")).unwrap();
        assert_eq!(m.n_triangles(), 4);
        assert_eq!(m.n_vertices(), 6);
        assert_eq!(m.regions, vec!["granite".to_string(), "rock".to_string()]);
        assert_eq!(m.triangle_region, vec![0, 0, 1, 1]);
        let names: Vec<&str> = m.boundaries.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["left", "physical_7"]);
        let [p, q] = boundary(&m, "physical_7").edges[0];
        assert_eq!((m.x[p as usize], m.y[p as usize]), (2.0, 0.0));
        assert_eq!((m.x[q as usize], m.y[q as usize]), (2.0, 1.0));
        let [p, q] = boundary(&m, "left").edges[0];
        assert_eq!((m.x[p as usize], m.y[p as usize]), (0.0, 1.0));
        assert_eq!((m.x[q as usize], m.y[q as usize]), (0.0, 0.0));
        let r = check(&m).unwrap();
        assert_eq!(r.n_triangles, 4);
    }

    #[test]
    fn folded_mesh_is_caught_by_check() {
        let m = read_msh(&data("square_folded.msh")).unwrap();
        match check(&m) {
            Err(MeshError::Invalid(msg)) => assert!(msg.contains("same way"), "{msg}"),
            other => panic!("expected a check error, got {other:?}"),
        }
    }

    /// The square of `square_4tri.msh` in binary MSH 4.1 (little endian, 8-byte size_t).
    fn binary_square() -> Vec<u8> {
        binary_square_nodes(&[1, 2, 3, 4, 5])
    }

    /// `binary_square` with its one node block listed in the order of `tags`.
    fn binary_square_nodes(tags: &[u64]) -> Vec<u8> {
        let mut b: Vec<u8> = Vec::new();
        let int = |b: &mut Vec<u8>, v: i32| b.extend_from_slice(&v.to_le_bytes());
        let size = |b: &mut Vec<u8>, v: u64| b.extend_from_slice(&v.to_le_bytes());
        let dbl = |b: &mut Vec<u8>, v: f64| b.extend_from_slice(&v.to_le_bytes());
        b.extend_from_slice(b"$MeshFormat\n4.1 1 8\n");
        int(&mut b, 1);
        b.extend_from_slice(b"\n$EndMeshFormat\n");
        b.extend_from_slice(
            b"$PhysicalNames\n5\n1 1 \"bottom\"\n1 2 \"right\"\n1 3 \"top\"\n1 4 \"left\"\n\
              2 5 \"granite\"\n$EndPhysicalNames\n",
        );
        let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        b.extend_from_slice(b"$Entities\n");
        for n in [4u64, 4, 1, 0] {
            size(&mut b, n);
        }
        for (i, &(x, y)) in corners.iter().enumerate() {
            int(&mut b, i as i32 + 1);
            for v in [x, y, 0.0] {
                dbl(&mut b, v);
            }
            size(&mut b, 0);
        }
        for c in 0..4i32 {
            int(&mut b, c + 1);
            for v in [0.0, 0.0, 0.0, 1.0, 1.0, 0.0] {
                dbl(&mut b, v);
            }
            size(&mut b, 1);
            int(&mut b, c + 1);
            size(&mut b, 2);
            int(&mut b, c + 1);
            int(&mut b, -((c + 1) % 4 + 1));
        }
        int(&mut b, 1);
        for v in [0.0, 0.0, 0.0, 1.0, 1.0, 0.0] {
            dbl(&mut b, v);
        }
        size(&mut b, 1);
        int(&mut b, 5);
        size(&mut b, 4);
        for c in 1..=4 {
            int(&mut b, c);
        }
        b.extend_from_slice(b"\n$EndEntities\n$Nodes\n");
        for n in [1u64, 5, 1, 5] {
            size(&mut b, n);
        }
        int(&mut b, 2);
        int(&mut b, 1);
        int(&mut b, 0);
        size(&mut b, 5);
        for &t in tags {
            size(&mut b, t);
        }
        for &t in tags {
            let (x, y) = SQUARE_NODES[t as usize - 1];
            for v in [x, y, 0.0] {
                dbl(&mut b, v);
            }
        }
        b.extend_from_slice(b"\n$EndNodes\n$Elements\n");
        for n in [5u64, 8, 1, 8] {
            size(&mut b, n);
        }
        for c in 0..4u64 {
            int(&mut b, 1);
            int(&mut b, c as i32 + 1);
            int(&mut b, 1);
            size(&mut b, 1);
            for v in [c + 1, c + 1, (c + 1) % 4 + 1] {
                size(&mut b, v);
            }
        }
        int(&mut b, 2);
        int(&mut b, 1);
        int(&mut b, 2);
        size(&mut b, 4);
        for (t, [p, q]) in [(5u64, [1u64, 2]), (6, [3, 2]), (7, [3, 4]), (8, [4, 1])] {
            for v in [t, p, q, 5] {
                size(&mut b, v);
            }
        }
        b.extend_from_slice(b"\n$EndElements\n");
        b
    }

    /// The coordinates of the nodes 1 to 5 of `square_4tri.msh`.
    const SQUARE_NODES: [(f64, f64); 5] =
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)];

    /// `square_4tri.msh` with its nodes in one block listed in the order of `tags` (the header
    /// as given).
    fn square_nodes(tags: &[&str], header: &str) -> String {
        let text = std::fs::read_to_string(data("square_4tri.msh")).unwrap();
        let a = text.find("$Nodes\n").unwrap();
        let b = text.find("$EndNodes").unwrap();
        let mut nodes = format!("$Nodes\n{header}\n2 1 0 {}\n", tags.len());
        for t in tags {
            nodes.push_str(&format!("{t}\n"));
        }
        for t in tags {
            let (x, y) = t
                .parse::<usize>()
                .ok()
                .and_then(|i| SQUARE_NODES.get(i.wrapping_sub(1)))
                .unwrap_or(&(0.25, 0.25));
            nodes.push_str(&format!("{x} {y} 0\n"));
        }
        format!("{}{nodes}{}", &text[..a], &text[b..])
    }

    fn same_mesh(a: &Mesh, b: &Mesh) {
        assert_eq!(a.x, b.x);
        assert_eq!(a.y, b.y);
        assert_eq!(a.triangles, b.triangles);
        assert_eq!(a.triangle_region, b.triangle_region);
        assert_eq!(a.regions, b.regions);
        let edges = |m: &Mesh| -> Vec<(String, Vec<[u32; 2]>)> {
            m.boundaries
                .iter()
                .map(|b| (b.name.clone(), b.edges.clone()))
                .collect()
        };
        assert_eq!(edges(a), edges(b));
    }

    /// Node tags are honoured in any order: a reversed and a shuffled node block give the
    /// same mesh (the vertices are numbered by first use in the triangles).
    #[test]
    fn node_blocks_in_any_order_read_the_same() {
        let original = read_msh(&data("square_4tri.msh")).unwrap();
        check_square(&original);
        for order in [
            ["1", "2", "3", "4", "5"],
            ["5", "4", "3", "2", "1"],
            ["3", "1", "5", "2", "4"],
        ] {
            let m = read_msh_bytes(square_nodes(&order, "1 5 1 5").as_bytes()).unwrap();
            check_square(&m);
            same_mesh(&m, &original);
        }
        for order in [[5, 4, 3, 2, 1], [2, 5, 1, 4, 3]] {
            let m = read_msh_bytes(&binary_square_nodes(&order)).unwrap();
            check_square(&m);
            same_mesh(&m, &original);
        }
    }

    #[test]
    fn node_tag_and_count_errors() {
        let err = |order: &[&str], header: &str| {
            read_msh_bytes(square_nodes(order, header).as_bytes()).unwrap_err()
        };
        let msg = err(&["1", "2", "4", "4", "5"], "1 5 1 5");
        assert_eq!(
            msg,
            "$Nodes: node tag 4 is defined twice (at line 29 and at line 30)"
        );
        let msg = err(&["1", "2", "0", "4", "5"], "1 5 1 5");
        assert_eq!(
            msg,
            "$Nodes: node tag 0 at line 29 (tag 0 is reserved: tags start at 1)"
        );
        let msg = err(&["1", "2", "-3", "4", "5"], "1 5 1 5");
        assert_eq!(msg, "$Nodes: a node tag at line 29 is negative (-3)");
        let msg = err(&["1", "2", "3", "4", "5"], "1 5 0 4");
        assert!(msg.contains("declares 5 nodes with tags 0 to 4"), "{msg}");
        let msg = err(&["1", "2", "3", "4", "5"], "1 6 1 6");
        assert_eq!(
            msg,
            "$Nodes: the node blocks list 5 nodes but the $Nodes header (line 25) declares 6"
        );
        let msg = err(&["1", "2", "3", "4", "5"], "1 4 1 5");
        assert!(
            msg.contains("node block 1 of 1 (line 26) lists 5 nodes")
                && msg.contains("above the 4 that the $Nodes header (line 25) declares"),
            "{msg}"
        );
        // more blocks in the file than the header says: the section does not end there
        let msg = err(&["1", "2", "3", "4", "5"], "2 5 1 5");
        assert!(
            msg.ends_with(
                "expected the entity dimension of a node block at line 37, found '$EndNodes'"
            ),
            "{msg}"
        );
        // a huge declared count is refused before anything is allocated
        let msg = err(&["1"], "1 1000000000000 1 1000000000000");
        assert!(
            msg.contains("declares 1000000000000 nodes, more than the rest of the file"),
            "{msg}"
        );
        let msg = err(&["1"], "1000000000000 1 1 1");
        assert!(msg.contains("declares 1000000000000 node blocks"), "{msg}");
        let msg = err(&["1", "2", "3", "4", "nan"], "1 5 1 5");
        assert!(
            msg.contains("expected a node tag at line 31, found 'nan'"),
            "{msg}"
        );
        // a node coordinate that is not a number
        let text =
            square_nodes(&["1", "2", "3", "4", "5"], "1 5 1 5").replace("0.5 0.5 0", "0.5 inf 0");
        let msg = read_msh_bytes(text.as_bytes()).unwrap_err();
        assert!(
            msg.contains("node 5 (line 31) has a coordinate that is not a finite number"),
            "{msg}"
        );

        // binary: a huge count
        let mut b = binary_square();
        let at = msh_scan::find_section(&b, b"$Nodes", 0).unwrap() + 8;
        b[at..at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let msg = read_msh_bytes(&b).unwrap_err();
        assert!(msg.contains("declares 1099511627776 nodes"), "{msg}");
        // binary: duplicate tags
        let msg = read_msh_bytes(&binary_square_nodes(&[1, 2, 2, 4, 5])).unwrap_err();
        assert!(
            msg.contains("node tag 2 is defined twice (at byte"),
            "{msg}"
        );
    }

    #[test]
    fn element_block_and_count_errors() {
        let text = std::fs::read_to_string(data("square_4tri.msh")).unwrap();
        let err = |from: &str, to: &str| {
            let t = text.replace(from, to);
            assert_ne!(t, text);
            read_msh_bytes(t.as_bytes()).unwrap_err()
        };
        assert_eq!(
            err("2 1 2 4\n", "2 -1 2 4\n"),
            "$Elements: element block 5 of 5 (line 52) belongs to entity -1 of dimension 2, \
             which $Entities does not define"
        );
        assert!(err("1 3 1 1\n", "1 9 1 1\n")
            .contains("element block 3 of 5 (line 48) belongs to entity 9 of dimension 1"));
        assert_eq!(
            err("5 8 1 8\n", "5 9 1 9\n"),
            "$Elements: the element blocks list 8 elements but the $Elements header (line 43) \
             declares 9"
        );
        let msg = err("2 1 2 4\n", "2 1 2 5\n");
        assert!(
            msg.contains("element block 5 of 5 (line 52) lists 5 elements"),
            "{msg}"
        );
        let msg = err("5 8 1 8\n", "5 80000000000 1 80000000000\n");
        assert!(
            msg.contains("declares 80000000000 elements, more than the rest"),
            "{msg}"
        );
        let msg = err("5 8 1 8\n", "5 0 1 8\n");
        assert!(msg.contains("declares no elements"), "{msg}");
        let msg = err("5 8 1 8\n", "5 8 9 1\n");
        assert!(msg.contains("not a valid range"), "{msg}");
        // the element refers to a node tag that is not defined
        let msg = err("8 4 1 5\n", "8 4 1 6\n");
        assert_eq!(msg, "element 8 refers to node 6, which is not defined");
    }

    #[test]
    fn binary_square_reads() {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(&binary_square()).unwrap();
        let m = read_msh(f.path()).unwrap();
        check_square(&m);
    }

    #[test]
    fn file_errors() {
        match read_msh(Path::new("/nonexistent/mesh.msh")) {
            Err(MeshError::File { path, msg }) => {
                assert_eq!(path, "/nonexistent/mesh.msh");
                assert!(msg.contains("cannot read"), "{msg}");
            }
            other => panic!("{other:?}"),
        }
        let msg = file_error(b"hello world\n");
        assert!(msg.contains("$MeshFormat"), "{msg}");
        let msg = file_error(b"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
        assert!(msg.contains("2.2") && msg.contains("4.1"), "{msg}");

        let good = std::fs::read(data("square_4tri.msh")).unwrap();
        let text = String::from_utf8(good).unwrap();
        // Garbled node section.
        let msg = file_error(text.replace("0.5 0.5 0", "0.5 abc 0").as_bytes());
        assert!(
            msg.contains("expected a y coordinate (node 5) at line 40, found 'abc'"),
            "{msg}"
        );
        // Misspelt section end.
        let msg = file_error(text.replace("$EndNodes", "$EndNodez").as_bytes());
        assert!(msg.contains("$Nodes") && msg.contains("$EndNodez"), "{msg}");
        // Truncated file.
        let msg = file_error(&text.as_bytes()[..text.len() / 2]);
        assert!(!msg.is_empty());
        // No triangles: drop the triangle block.
        let no_tri = text
            .replace("5 8 1 8", "4 4 1 4")
            .replace("2 1 2 4\n5 1 2 5\n6 3 2 5\n7 3 4 5\n8 4 1 5\n", "");
        let msg = file_error(no_tri.as_bytes());
        assert!(msg.contains("no 3-node triangles"), "{msg}");
        // z not 0.
        let msg = file_error(text.replace("0.5 0.5 0", "0.5 0.5 0.1").as_bytes());
        assert!(msg.contains("z = 0.1") && msg.contains("node 5"), "{msg}");
        // A line that is no triangle edge: the bottom line from node 1 to node 3.
        let msg = file_error(
            text.replace("1 1 1 1\n1 1 2\n", "1 1 1 1\n1 1 3\n")
                .as_bytes(),
        );
        assert!(
            msg.contains("line element 1") && msg.contains("bottom"),
            "{msg}"
        );
        // A node that does not exist.
        let msg = file_error(text.replace("8 4 1 5\n", "8 4 1 9\n").as_bytes());
        assert!(msg.contains("element 8") && msg.contains("node 9"), "{msg}");
        // Unsupported element type (quadrangle).
        let quad = text
            .replace("5 8 1 8", "6 9 1 9")
            .replace("$EndElements", "2 1 3 1\n9 1 2 3 4\n$EndElements");
        let msg = file_error(quad.as_bytes());
        assert!(msg.contains("Qua4") && msg.contains("element 9"), "{msg}");
    }

    #[test]
    fn interior_line_is_an_error() {
        // A physical line along the diagonal 1-5, which two triangles share.
        let text = std::fs::read_to_string(data("square_4tri.msh")).unwrap();
        let t = text.replace("1 1 1 1\n1 1 2\n", "1 1 1 1\n1 1 5\n");
        let msg = file_error(t.as_bytes());
        assert!(
            msg.contains("line element 1") && msg.contains("interior"),
            "{msg}"
        );
    }
}
