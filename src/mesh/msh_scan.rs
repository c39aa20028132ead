//! Our own reading of the `$Nodes` section of an MSH 4.1 file (ASCII and binary), and a check
//! of the `$Elements` section's counts, both done before `mshio` parses the file.
//!
//! - Nodes are kept with their tags, in any order (mshio drops the tags when they are dense).
//! - Every count in a header is checked against the bytes left in the file before anything is
//!   allocated for it, so a header that claims 10^12 nodes is refused at once.
//! - Refused: tag 0 or negative, duplicate tags, tags outside the header's range, block counts
//!   that do not add up to the header's, non-finite coordinates, parametric nodes, a section
//!   that does not end where its header says.
//!
//! Every error is one line naming the section and the line (ASCII) or byte offset (binary).

use std::collections::HashMap;

/// How the file is written (from `$MeshFormat`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Format {
    pub binary: bool,
    pub little_endian: bool,
    /// Bytes of a `size_t` (binary).
    pub size_t: usize,
}

/// The nodes of the file in file order, with their tags.
pub(super) struct Nodes {
    pub tags: Vec<u64>,
    pub coords: Vec<[f64; 3]>,
    /// Tag -> index into `tags` and `coords`.
    pub index: HashMap<u64, usize>,
}

/// Where the element blocks' headers are (byte offsets): all of them, or up to the first of an
/// element type whose node count the scan does not know (which the reader then refuses).
pub(super) struct ElementBlocks {
    pub blocks: Vec<usize>,
    /// How many blocks the header declares.
    pub declared: u64,
}

impl ElementBlocks {
    /// "element block 2 of 5 (line 40)".
    pub fn describe(&self, bytes: &[u8], fmt: Format, i: usize) -> String {
        let s = Scanner {
            bytes,
            pos: 0,
            fmt,
            section: "$Elements",
        };
        format!(
            "element block {} of {} ({})",
            i + 1,
            self.declared,
            s.place(self.blocks[i])
        )
    }
}

/// Where the body of the section `$name` starts (after its header line), searching from `from`.
pub(super) fn find_section(bytes: &[u8], name: &[u8], from: usize) -> Option<usize> {
    let mut i = from;
    while i + name.len() <= bytes.len() {
        let rel = bytes[i..].windows(name.len()).position(|w| w == name)?;
        let at = i + rel;
        let after = &bytes[at + name.len()..];
        let line_start = at == 0 || bytes[at - 1] == b'\n';
        if line_start && after.starts_with(b"\n") {
            return Some(at + name.len() + 1);
        }
        if line_start && after.starts_with(b"\r\n") {
            return Some(at + name.len() + 2);
        }
        i = at + 1;
    }
    None
}

struct Scanner<'a> {
    bytes: &'a [u8],
    pos: usize,
    fmt: Format,
    section: &'static str,
}

/// Fewest bytes one number takes in an ASCII file (a digit and a separator).
const ASCII_NUMBER: usize = 2;

impl<'a> Scanner<'a> {
    /// A scanner at the start of the body of `section` (such as `$Nodes`).
    fn open(bytes: &'a [u8], fmt: Format, section: &'static str) -> Result<Self, String> {
        let pos = find_section(bytes, section.as_bytes(), 0)
            .ok_or_else(|| format!("the file has no {section} section"))?;
        Ok(Scanner {
            bytes,
            pos,
            fmt,
            section,
        })
    }
    fn place(&self, pos: usize) -> String {
        if self.fmt.binary {
            format!("byte {pos}")
        } else {
            // the line of the next word
            let skip = self.bytes[pos.min(self.bytes.len())..]
                .iter()
                .take_while(|c| c.is_ascii_whitespace())
                .count();
            let line = self.bytes[..pos + skip]
                .iter()
                .filter(|&&c| c == b'\n')
                .count()
                + 1;
            format!("line {line}")
        }
    }
    fn left(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }
    fn ended(&self, what: &str) -> String {
        format!(
            "the file ends inside the {} section (expected {what})",
            self.section
        )
    }
    fn skip_space(&mut self) {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }
    /// The next whitespace-separated word (ASCII) and where it starts.
    fn word(&mut self, what: &str) -> Result<(usize, &'a [u8]), String> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.ended(what));
        }
        Ok((start, &self.bytes[start..self.pos]))
    }
    /// The next `n` bytes (binary).
    fn take(&mut self, n: usize, what: &str) -> Result<(usize, &'a [u8]), String> {
        if self.left() < n {
            return Err(self.ended(what));
        }
        let start = self.pos;
        self.pos += n;
        Ok((start, &self.bytes[start..self.pos]))
    }
    fn bad(&self, pos: usize, what: &str, word: &[u8]) -> String {
        let w: String = String::from_utf8_lossy(word).chars().take(24).collect();
        format!(
            "{}: expected {what} at {}, found '{}'",
            self.section,
            self.place(pos),
            w.escape_debug()
        )
    }
    fn uint(&self, b: &[u8]) -> u64 {
        let mut a = [0u8; 8];
        if self.fmt.little_endian {
            a[..b.len()].copy_from_slice(b);
            u64::from_le_bytes(a)
        } else {
            a[8 - b.len()..].copy_from_slice(b);
            u64::from_be_bytes(a)
        }
    }
    /// A `size_t` (a count or a tag): a whole number >= 0.
    fn size(&mut self, what: &str) -> Result<(usize, u64), String> {
        if self.fmt.binary {
            let (p, b) = self.take(self.fmt.size_t, what)?;
            return Ok((p, self.uint(b)));
        }
        let (p, w) = self.word(what)?;
        let s = std::str::from_utf8(w).unwrap_or("");
        match s.parse::<u64>() {
            Ok(v) => Ok((p, v)),
            Err(_) if s.parse::<i64>().is_ok() => Err(format!(
                "{}: {what} at {} is negative ({s})",
                self.section,
                self.place(p)
            )),
            Err(_) => Err(self.bad(p, what, w)),
        }
    }
    /// An `int` (a dimension, an entity tag, a flag, an element type).
    fn int(&mut self, what: &str) -> Result<i64, String> {
        if self.fmt.binary {
            let (_, b) = self.take(4, what)?;
            return Ok(self.uint(b) as u32 as i32 as i64);
        }
        let (p, w) = self.word(what)?;
        std::str::from_utf8(w)
            .ok()
            .and_then(|s| s.parse::<i32>().ok())
            .map(i64::from)
            .ok_or_else(|| self.bad(p, what, w))
    }
    fn float(&mut self, what: &str) -> Result<f64, String> {
        if self.fmt.binary {
            let (_, b) = self.take(8, what)?;
            return Ok(f64::from_bits(self.uint(b)));
        }
        let (p, w) = self.word(what)?;
        std::str::from_utf8(w)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or_else(|| self.bad(p, what, w))
    }
    /// Fewest bytes `n` numbers of which `sizes` are `size_t`s and `ints` are ints take.
    fn min_bytes(&self, sizes: usize, ints: usize, floats: usize) -> usize {
        if self.fmt.binary {
            sizes * self.fmt.size_t + ints * 4 + floats * 8
        } else {
            (sizes + ints + floats) * ASCII_NUMBER
        }
    }
    /// Refuses a declared count of items, each at least `each` bytes, that the rest of the file
    /// cannot hold.
    fn fits(&self, count: u64, each: usize, what: &str, header: &str) -> Result<(), String> {
        if count > (self.left() / each.max(1)) as u64 {
            return Err(format!(
                "{}: {header} declares {count} {what}, more than the rest of the file ({} bytes) \
                 can hold",
                self.section,
                self.left()
            ));
        }
        Ok(())
    }
    fn end(&mut self, end: &str, after: &str) -> Result<(), String> {
        self.skip_space();
        if self.bytes[self.pos..].starts_with(end.as_bytes()) {
            return Ok(());
        }
        let here = self.pos;
        let w: Vec<u8> = self.bytes[here..]
            .iter()
            .take_while(|c| !c.is_ascii_whitespace())
            .copied()
            .collect();
        if w.is_empty() {
            return Err(format!(
                "{}: the file ends before {end} ({after})",
                self.section
            ));
        }
        Err(self.bad(here, &format!("{end} ({after})"), &w))
    }
}

/// The header of a `$Nodes` or `$Elements` section: blocks, items, smallest and largest tag.
struct Header {
    at: String,
    blocks: u64,
    items: u64,
}

fn header(s: &mut Scanner<'_>, item: &str) -> Result<Header, String> {
    let at = format!("the {} header ({})", s.section, s.place(s.pos));
    let blocks = s.size(&format!("the number of {item} blocks"))?.1;
    let items = s.size(&format!("the number of {item}s"))?.1;
    let min = s.size(&format!("the smallest {item} tag"))?.1;
    let max = s.size(&format!("the largest {item} tag"))?.1;
    if items == 0 {
        return Err(format!("{}: {at} declares no {item}s", s.section));
    }
    // a block header: entity dimension, entity tag, parametric flag or type (ints), count
    s.fits(blocks, s.min_bytes(1, 3, 0), &format!("{item} blocks"), &at)?;
    if min == 0 || max < min || max - min < items - 1 {
        return Err(format!(
            "{}: {at} declares {items} {item}s with tags {min} to {max}: not a valid range \
             (tags start at 1 and the range must hold every tag)",
            s.section
        ));
    }
    Ok(Header { at, blocks, items })
}

/// Reads the `$Nodes` section.
pub(super) fn nodes(bytes: &[u8], fmt: Format) -> Result<Nodes, String> {
    let mut s = Scanner::open(bytes, fmt, "$Nodes")?;
    let h = header(&mut s, "node")?;
    let per_node = s.min_bytes(1, 0, 3);
    s.fits(h.items, per_node, "nodes", &h.at)?;
    let n = h.items as usize;
    let mut tags: Vec<u64> = Vec::with_capacity(n);
    let mut places: Vec<usize> = Vec::with_capacity(n);
    let mut coords: Vec<[f64; 3]> = Vec::with_capacity(n);
    let mut index: HashMap<u64, usize> = HashMap::with_capacity(n);
    for b in 1..=h.blocks {
        let at = s.pos;
        let block = |s: &Scanner| format!("node block {b} of {} ({})", h.blocks, s.place(at));
        s.int("the entity dimension of a node block")?;
        s.int("the entity tag of a node block")?;
        let parametric = s.int("the parametric flag of a node block")?;
        let count = s.size("the number of nodes of a node block")?.1;
        if parametric != 0 {
            return Err(format!(
                "$Nodes: {} has parametric coordinates, which are not read",
                block(&s)
            ));
        }
        if count > h.items - tags.len() as u64 {
            return Err(format!(
                "$Nodes: {} lists {count} nodes, which brings the total above the {} that {} \
                 declares",
                block(&s),
                h.items,
                h.at
            ));
        }
        let first = tags.len();
        for _ in 0..count {
            let (p, tag) = s.size("a node tag")?;
            if tag == 0 {
                return Err(format!(
                    "$Nodes: node tag 0 at {} (tag 0 is reserved: tags start at 1)",
                    s.place(p)
                ));
            }
            if let Some(&i) = index.get(&tag) {
                return Err(format!(
                    "$Nodes: node tag {tag} is defined twice (at {} and at {})",
                    s.place(places[i]),
                    s.place(p)
                ));
            }
            index.insert(tag, tags.len());
            tags.push(tag);
            places.push(p);
        }
        for &tag in &tags[first..] {
            let mut c = [0.0; 3];
            for (v, what) in c.iter_mut().zip(["an x", "a y", "a z"]) {
                *v = s.float(&format!("{what} coordinate (node {tag})"))?;
            }
            if !c.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "$Nodes: node {tag} ({}) has a coordinate that is not a finite number: {:?}",
                    s.place(places[index[&tag]]),
                    c
                ));
            }
            coords.push(c);
        }
    }
    if tags.len() as u64 != h.items {
        return Err(format!(
            "$Nodes: the node blocks list {} nodes but {} declares {}",
            tags.len(),
            h.at,
            h.items
        ));
    }
    s.end(
        "$EndNodes",
        &format!("after the {} node blocks that {} declares", h.blocks, h.at),
    )?;
    Ok(Nodes {
        tags,
        coords,
        index,
    })
}

/// Nodes per element of the types the reader knows (point, line, triangle).
fn nodes_per_element(element_type: i64) -> Option<usize> {
    match element_type {
        15 => Some(1),
        1 => Some(2),
        2 => Some(3),
        _ => None,
    }
}

/// Checks the `$Elements` section's counts (and that every tag is a whole number >= 1).
pub(super) fn element_blocks(bytes: &[u8], fmt: Format) -> Result<ElementBlocks, String> {
    let mut s = Scanner::open(bytes, fmt, "$Elements")?;
    let h = header(&mut s, "element")?;
    s.fits(h.items, s.min_bytes(2, 0, 0), "elements", &h.at)?;
    let mut blocks = Vec::new();
    let mut total = 0u64;
    for b in 1..=h.blocks {
        let at = s.pos;
        let block = |s: &Scanner| format!("element block {b} of {} ({})", h.blocks, s.place(at));
        s.int("the entity dimension of an element block")?;
        s.int("the entity tag of an element block")?;
        let element_type = s.int("the element type of an element block")?;
        let count = s.size("the number of elements of an element block")?.1;
        blocks.push(at);
        let Some(nodes) = nodes_per_element(element_type) else {
            return Ok(ElementBlocks {
                blocks,
                declared: h.blocks,
            });
        };
        if count > h.items - total {
            return Err(format!(
                "$Elements: {} lists {count} elements, which brings the total above the {} \
                 that {} declares",
                block(&s),
                h.items,
                h.at
            ));
        }
        s.fits(count, s.min_bytes(1 + nodes, 0, 0), "elements", &block(&s))?;
        total += count;
        for _ in 0..count * (1 + nodes) as u64 {
            let (p, tag) = s.size("an element or node tag")?;
            if tag == 0 {
                return Err(format!(
                    "$Elements: tag 0 at {} (tag 0 is reserved: tags start at 1)",
                    s.place(p)
                ));
            }
        }
    }
    if total != h.items {
        return Err(format!(
            "$Elements: the element blocks list {total} elements but {} declares {}",
            h.at, h.items
        ));
    }
    s.end(
        "$EndElements",
        &format!(
            "after the {} element blocks that {} declares",
            h.blocks, h.at
        ),
    )?;
    Ok(ElementBlocks {
        blocks,
        declared: h.blocks,
    })
}
