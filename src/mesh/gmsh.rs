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
//! Parsing is done by the `mshio` crate (ASCII and binary). `$PhysicalNames`, which mshio does
//! not read, is read here (Gmsh writes it as text in binary files too). mshio drops node tags
//! when they are dense (`max - min + 1 == count`); they are then taken as consecutive from the
//! smallest tag in file order, which is how Gmsh writes them.

use super::quality::{edge_key, find_edge, sorted_edges};
use super::{Boundary, Mesh, MeshError};
use mshio::ElementType;
use std::collections::{BTreeMap, HashMap};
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

/// Parses the contents of a Gmsh MSH 4.1 file; errors are plain messages (no path).
pub fn read_msh_bytes(bytes: &[u8]) -> Result<Mesh, String> {
    check_header(bytes)?;
    let names = physical_names(bytes)?;

    let parsed = std::panic::catch_unwind(|| match mshio::parse_msh_bytes(bytes) {
        Ok(f) => Ok(f),
        Err(e) => Err(describe_parse_error(bytes, &e)),
    });
    let msh = match parsed {
        Ok(Ok(f)) => f,
        Ok(Err(msg)) => return Err(msg),
        Err(_) => return Err("the MSH parser failed on this file (garbled or unsupported)".into()),
    };

    // Physical tags of curves and surfaces.
    let mut curve_groups: HashMap<i32, Vec<i32>> = HashMap::new();
    let mut surface_groups: HashMap<i32, Vec<i32>> = HashMap::new();
    if let Some(ent) = &msh.data.entities {
        for c in &ent.curves {
            curve_groups.insert(c.tag, c.physical_tags.iter().map(|t| t.abs()).collect());
        }
        for s in &ent.surfaces {
            surface_groups.insert(s.tag, s.physical_tags.iter().map(|t| t.abs()).collect());
        }
    }
    let group_name = |dim: i32, tag: i32| -> String {
        names
            .get(&(dim, tag))
            .cloned()
            .unwrap_or_else(|| format!("physical_{tag}"))
    };

    // Nodes: tag -> (x, y, z).
    let nodes = msh
        .data
        .nodes
        .as_ref()
        .ok_or_else(|| "the file has no $Nodes section".to_string())?;
    let mut node_index: HashMap<u64, usize> = HashMap::new();
    let mut coords: Vec<[f64; 3]> = Vec::new();
    let mut coord_tag: Vec<u64> = Vec::new();
    let mut running = nodes.min_node_tag;
    for block in &nodes.node_blocks {
        match &block.node_tags {
            Some(map) => {
                let mut by_index: Vec<(usize, u64)> = map.iter().map(|(&t, &i)| (i, t)).collect();
                by_index.sort_unstable();
                for (i, tag) in by_index {
                    let n = &block.nodes[i];
                    node_index.insert(tag, coords.len());
                    coords.push([n.x, n.y, n.z]);
                    coord_tag.push(tag);
                }
            }
            None => {
                for n in &block.nodes {
                    node_index.insert(running, coords.len());
                    coords.push([n.x, n.y, n.z]);
                    coord_tag.push(running);
                    running += 1;
                }
            }
        }
    }

    let elements = msh
        .data
        .elements
        .as_ref()
        .ok_or_else(|| "the file has no $Elements section".to_string())?;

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
        return Err("the file has no 3-node triangles (element type 2)".into());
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

/// Checks the `$MeshFormat` header for version 4.1 (before mshio, for a clear message).
fn check_header(bytes: &[u8]) -> Result<(), String> {
    let start = bytes
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    let rest = &bytes[start..];
    if !rest.starts_with(b"$MeshFormat") {
        return Err("not a Gmsh MSH file (it does not start with $MeshFormat)".into());
    }
    let line = rest[b"$MeshFormat".len()..]
        .split(|&c| c == b'\n')
        .map(|l| String::from_utf8_lossy(l).trim().to_string())
        .find(|l| !l.is_empty())
        .unwrap_or_default();
    let version = line.split_whitespace().next().unwrap_or("");
    if version.parse::<f64>().ok() != Some(4.1) {
        return Err(format!(
            "MSH format version '{version}' is not supported: only version 4.1 is read (in Gmsh: \
             -format msh41, or Mesh.MshFileVersion = 4.1)"
        ));
    }
    Ok(())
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
        let bad = || format!("$PhysicalNames: cannot read the line '{line}'");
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
        for t in 1..=5 {
            size(&mut b, t);
        }
        for (x, y) in corners.iter().copied().chain([(0.5, 0.5)]) {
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
        assert!(msg.contains("parse error"), "{msg}");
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
