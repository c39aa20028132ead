//! Where a key of a case file is: line, column and text of its value (or of its key, or of
//! its table's header), found from the TOML parser's spans (`toml_edit`), not by searching the
//! text, so that the second of two `[[thermal.boundary]]` tables, an inline table or a dotted
//! key is found where it is.

use std::ops::Range;
use toml_edit::{ImDocument, Item};

/// A place in the case text (1-based line and column, in characters).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Place {
    pub line: usize,
    pub column: usize,
    /// The text of that line, without its end of line.
    pub text: String,
}

/// The place of byte `offset` of `text`.
pub fn place_at(text: &str, offset: usize) -> Place {
    let offset = offset.min(text.len());
    let offset = (0..=offset)
        .rev()
        .find(|&o| text.is_char_boundary(o))
        .unwrap_or(0);
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    Place {
        line: text[..offset].matches('\n').count() + 1,
        column: text[start..offset].chars().count() + 1,
        text: text[start..end].trim_end_matches('\r').to_string(),
    }
}

/// A step of a path: a key of a table or an index of an array (of tables).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// `a.b.c` as keys.
pub fn keys(dotted: &str) -> Vec<Seg<'_>> {
    dotted.split('.').map(Seg::Key).collect()
}

/// The parsed case text, for span look-ups.
pub struct Spans<'t> {
    text: &'t str,
    doc: ImDocument<&'t str>,
}

impl<'t> Spans<'t> {
    /// `None` where the text does not parse (its error has its own span).
    pub fn parse(text: &'t str) -> Option<Spans<'t>> {
        ImDocument::parse(text).ok().map(|doc| Spans { text, doc })
    }

    fn item(&self, path: &[Seg<'_>]) -> Option<&Item> {
        let mut it = self.doc.as_item();
        for s in path {
            it = match s {
                Seg::Key(k) => it.get(*k)?,
                Seg::Index(i) => it.get(*i)?,
            };
        }
        Some(it)
    }

    /// The span of the value at `path` (else of its key), or `None` where nothing is there.
    fn span(&self, path: &[Seg<'_>]) -> Option<Range<usize>> {
        let it = self.item(path)?;
        if let Some(s) = it.span() {
            return Some(s);
        }
        // a table has no span of its own where it is implicit: its key's
        let (Seg::Key(k), parent) = path.split_last()? else {
            return None;
        };
        self.item(parent)?.as_table_like()?.key(k)?.span()
    }

    /// Where the value at `path` is.
    pub fn at(&self, path: &[Seg<'_>]) -> Option<Place> {
        self.span(path).map(|s| place_at(self.text, s.start))
    }

    /// The first place (in document order) of a key `leaf` anywhere in the file.
    pub fn first_leaf(&self, leaf: &str) -> Option<Place> {
        fn walk(it: &Item, leaf: &str, best: &mut Option<Range<usize>>) {
            let mut visit = |child: &Item, key_span: Option<Range<usize>>, name: &str| {
                if name == leaf {
                    if let Some(s) = child.span().or(key_span) {
                        if best.as_ref().is_none_or(|b| s.start < b.start) {
                            *best = Some(s);
                        }
                    }
                }
                walk(child, leaf, best);
            };
            if let Some(t) = it.as_table_like() {
                for (k, child) in t.iter() {
                    let ks = t.key(k).and_then(|k| k.span());
                    visit(child, ks, k);
                }
            } else if let Some(a) = it.as_array_of_tables() {
                for t in a.iter() {
                    for (k, child) in t.iter() {
                        let ks = t.key(k).and_then(|k| k.span());
                        visit(child, ks, k);
                    }
                }
            } else if let Some(a) = it.as_array() {
                for v in a.iter() {
                    if let Some(t) = v.as_inline_table() {
                        for (k, child) in t.iter() {
                            let ks = t.key(k).and_then(|k| k.span());
                            let child = Item::Value(child.clone());
                            visit(&child, ks, k);
                        }
                    }
                }
            }
        }
        let mut best = None;
        walk(self.doc.as_item(), leaf, &mut best);
        best.map(|s| place_at(self.text, s.start))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n[thermal]\nscheme = \"explicit\"\n\
                        [[thermal.boundary]]\nname = \"left\"\nvalue = 1.0\n\
                        [[thermal.boundary]]\nname = \"right\"\n  value = -2.0\n\
                        [mesh]\npatch = [{ region = \"a\", x = 1 }, { region = \"b\" }]\n";

    #[test]
    fn the_second_table_of_an_array_is_found() {
        let s = Spans::parse(TEXT).unwrap();
        let at = |p: &[Seg]| s.at(p).map(|p| (p.line, p.column));
        let b = |i| {
            vec![
                Seg::Key("thermal"),
                Seg::Key("boundary"),
                Seg::Index(i),
                Seg::Key("value"),
            ]
        };
        assert_eq!(at(&b(0)), Some((6, 9)));
        assert_eq!(at(&b(1)), Some((9, 11)));
        assert_eq!(s.at(&b(1)).unwrap().text, "  value = -2.0");
        assert_eq!(at(&keys("name")), Some((1, 8)));
        let patch = [
            Seg::Key("mesh"),
            Seg::Key("patch"),
            Seg::Index(1),
            Seg::Key("region"),
        ];
        assert_eq!(at(&patch), Some((11, 46)));
        assert_eq!(at(&keys("thermal.nothing")), None);
        assert_eq!(s.first_leaf("scheme").map(|p| p.line), Some(3));
        assert_eq!(s.first_leaf("x").map(|p| p.line), Some(11));
        assert_eq!(s.first_leaf("absent"), None);
    }

    #[test]
    fn places_of_offsets() {
        assert_eq!(place_at("ab\ncd", 4).line, 2);
        assert_eq!(place_at("ab\ncd", 4).column, 2);
        assert_eq!(place_at("ab\r\ncd", 0).text, "ab");
        assert_eq!(place_at("é\nx", 1).column, 1);
        assert_eq!(place_at("", 10).line, 1);
    }
}
