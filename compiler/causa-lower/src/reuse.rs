//! Incremental lowering: after an edit, the elements, equations and
//! statements whose text the edit left alone are taken from the previous
//! lowering (cloned, their spans moved) instead of being lowered again.
//!
//! Lowering an item reads only its own syntax subtree and its own text,
//! so its AST is a function of those (plus the nesting depth, for the
//! `MAX_DEPTH` limit). An item of the new tree is reused when:
//! - its text lies entirely before the first changed byte or entirely
//!   after the last one (common prefix and suffix of the two texts), so
//!   the old text had the same bytes at the mapped range;
//! - the previous lowering recorded an item of the same node kind over
//!   exactly that range, with the same number of descendants, and neither
//!   subtree has an error (the grammar resolves every conflict the same way
//!   on the same text: an error-free node of one kind over one text has one
//!   shape; error recovery depends on context, so erroneous nodes are
//!   always lowered afresh);
//! - reusing it cannot nest deeper than `MAX_DEPTH` at its new depth.
//!
//! The lowering diagnostics the item produced are replayed (moved too), and
//! its nested records carried over, so the next edit can reuse them again.

use crate::shift::Shift;
use causa_base::Diagnostic;
use causa_ir::ast;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};

/// What can be reused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Cat {
    Element,
    Equation,
    Statement,
}

/// One lowered item: where it was, what it was, and what its lowering
/// produced.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    pub(crate) start: u32,
    pub(crate) end: u32,
    pub(crate) cat: Cat,
    pub(crate) kind: u16,
    pub(crate) descendants: u32,
    /// Whether lowering gave an AST item (it may give none).
    pub(crate) produced: bool,
    /// How much deeper than its own depth its lowering went.
    pub(crate) rel_depth: u32,
    /// Its lowering diagnostics, as a range of [`Reuse::diagnostics`].
    pub(crate) diags: (u32, u32),
    /// The index past its nested entries (entries are in pre-order).
    pub(crate) end_index: u32,
}

/// What one lowering recorded for the next lowering of an edited version
/// of the same file ([`crate::lower_incremental`]).
#[derive(Clone, Debug, Default)]
pub struct Reuse {
    pub(crate) entries: Vec<Entry>,
    pub(crate) by_range: HashMap<(u32, u32, Cat), u32>,
    /// The lowering diagnostics, in the order lowering made them.
    pub(crate) diagnostics: Vec<Diagnostic>,
    /// The lowering hit `MAX_DEPTH`: its one EP006 is per file, so nothing
    /// of it is reused.
    pub(crate) too_deep: bool,
    /// How many items this lowering took from the previous one.
    pub(crate) reused: usize,
}

impl Reuse {
    pub(crate) fn finish(
        entries: Vec<Entry>,
        diagnostics: Vec<Diagnostic>,
        too_deep: bool,
        reused: usize,
    ) -> Reuse {
        let by_range = entries
            .iter()
            .enumerate()
            .map(|(i, e)| ((e.start, e.end, e.cat), i as u32))
            .collect();
        Reuse {
            entries,
            by_range,
            diagnostics,
            too_deep,
            reused,
        }
    }

    /// How many elements, equations and statements this lowering took
    /// from the previous one (outermost ones; what they hold came along).
    pub fn reused(&self) -> usize {
        self.reused
    }

    /// How many items were recorded (for tests and benchmarks).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// The previous lowering of the file: its text, AST and record. The
/// items reused are moved out of `ast` when it is owned (the caller is
/// done with it), cloned when it is borrowed.
pub struct Previous<'a> {
    pub text: &'a str,
    pub ast: Cow<'a, ast::StoredDefinition>,
    pub reuse: &'a Reuse,
}

/// An item of the previous AST.
pub(crate) enum Item {
    Element(ast::Element),
    Equation(ast::Equation),
    Statement(ast::Statement),
}

impl Item {
    fn span(&self) -> (u32, u32, Cat) {
        let (span, cat) = match self {
            Item::Element(e) => (e.span(), Cat::Element),
            Item::Equation(e) => (e.span, Cat::Equation),
            Item::Statement(s) => (s.span, Cat::Statement),
        };
        (span.start, span.end, cat)
    }
}

/// The previous lowering, prepared for lookups from the new text.
pub(crate) struct Prev<'a> {
    pub(crate) reuse: &'a Reuse,
    /// Items of the previous AST not taken yet, by start, none inside
    /// another: at first those of its outermost classes; an item that
    /// holds a wanted one is split into the items it holds (it is not
    /// reused itself: the lowering only looks inside what it lowers).
    pool: BTreeMap<u32, (u32, Cat, usize)>,
    /// The items the pool holds, by the index it gives (an item is moved
    /// once in and once out, not each time the map rebalances).
    items: Vec<Option<Item>>,
    /// Bytes `..prefix` are the same in both texts, and so are the new
    /// bytes `suffix..` (the old ones at `suffix - delta..`).
    prefix: usize,
    suffix: usize,
    delta: i64,
}

impl<'a> Prev<'a> {
    pub(crate) fn new(previous: Previous<'a>, new_text: &str) -> Option<Prev<'a>> {
        if previous.reuse.too_deep || previous.reuse.entries.is_empty() {
            return None;
        }
        let (old, new) = (previous.text.as_bytes(), new_text.as_bytes());
        let prefix = common_prefix(old, new);
        let room = old.len().min(new.len()) - prefix;
        let suffix_len = old
            .iter()
            .rev()
            .zip(new.iter().rev())
            .take(room)
            .take_while(|(a, b)| a == b)
            .count();
        let mut prev = Prev {
            reuse: previous.reuse,
            pool: BTreeMap::new(),
            items: Vec::with_capacity(previous.reuse.entries.len()),
            prefix,
            suffix: new.len() - suffix_len,
            delta: new.len() as i64 - old.len() as i64,
        };
        for class in previous.ast.into_owned().classes {
            prev.insert_class(class.class);
        }
        Some(prev)
    }

    /// The old range holding the same bytes as the new `start..end`, if the
    /// edit left them alone.
    pub(crate) fn old_range(&self, start: usize, end: usize) -> Option<(u32, u32)> {
        if end <= self.prefix {
            Some((start as u32, end as u32))
        } else if start >= self.suffix {
            let map = |x: usize| (x as i64 - self.delta) as u32;
            Some((map(start), map(end)))
        } else {
            None
        }
    }

    /// Takes the item of `entry` out of the previous AST.
    pub(crate) fn take(&mut self, entry: &Entry) -> Option<Item> {
        loop {
            let (&start, &(end, cat, index)) = self.pool.range(..=entry.start).next_back()?;
            if start == entry.start && end == entry.end {
                if cat != entry.cat {
                    return None;
                }
                self.pool.remove(&start);
                return self.items[index].take();
            }
            if end < entry.end {
                return None;
            }
            self.pool.remove(&start);
            let holder = self.items[index].take()?;
            self.split(holder);
        }
    }

    fn insert(&mut self, item: Item) {
        let (start, end, cat) = item.span();
        self.pool.insert(start, (end, cat, self.items.len()));
        self.items.push(Some(item));
    }

    fn insert_class(&mut self, class: ast::ClassDef) {
        let ast::ClassBody::Long(long) = class.body else {
            return;
        };
        let comp = long.composition;
        for e in comp.elements {
            self.insert(Item::Element(e));
        }
        for section in comp.sections {
            match section {
                ast::Section::Public { elements, .. }
                | ast::Section::Protected { elements, .. } => {
                    for e in elements {
                        self.insert(Item::Element(e));
                    }
                }
                ast::Section::Equation { equations, .. } => {
                    for e in equations {
                        self.insert(Item::Equation(e));
                    }
                }
                ast::Section::Algorithm { statements, .. } => {
                    for s in statements {
                        self.insert(Item::Statement(s));
                    }
                }
            }
        }
    }

    /// Puts the items `item` holds into the pool (where lowering records
    /// them: nested classes, the bodies of equations and statements).
    fn split(&mut self, item: Item) {
        match item {
            Item::Element(ast::Element::Class(c)) => self.insert_class(*c.class),
            Item::Element(_) => {}
            Item::Equation(eq) => {
                let bodies: Vec<Vec<ast::Equation>> = match eq.kind {
                    ast::EquationKind::If {
                        branches,
                        else_branch,
                    } => branches
                        .into_iter()
                        .map(|b| b.body)
                        .chain(else_branch)
                        .collect(),
                    ast::EquationKind::When { branches } => {
                        branches.into_iter().map(|b| b.body).collect()
                    }
                    ast::EquationKind::For { body, .. } => vec![body],
                    ast::EquationKind::Simple { .. }
                    | ast::EquationKind::Connect { .. }
                    | ast::EquationKind::Call { .. } => Vec::new(),
                };
                for e in bodies.into_iter().flatten() {
                    self.insert(Item::Equation(e));
                }
            }
            Item::Statement(st) => {
                let bodies: Vec<Vec<ast::Statement>> = match st.kind {
                    ast::StatementKind::If {
                        branches,
                        else_branch,
                    } => branches
                        .into_iter()
                        .map(|b| b.body)
                        .chain(else_branch)
                        .collect(),
                    ast::StatementKind::When { branches } => {
                        branches.into_iter().map(|b| b.body).collect()
                    }
                    ast::StatementKind::For { body, .. }
                    | ast::StatementKind::While { body, .. } => vec![body],
                    ast::StatementKind::Assignment { .. }
                    | ast::StatementKind::Call { .. }
                    | ast::StatementKind::MultiAssignment { .. }
                    | ast::StatementKind::Break
                    | ast::StatementKind::Return => Vec::new(),
                };
                for s in bodies.into_iter().flatten() {
                    self.insert(Item::Statement(s));
                }
            }
        }
    }
}

/// The length of the common prefix of `a` and `b`, compared a word at a
/// time (this runs on every keystroke over the whole buffer).
fn common_prefix(a: &[u8], b: &[u8]) -> usize {
    const W: usize = 32;
    let n = a.len().min(b.len());
    let mut i = 0;
    while i + W <= n && a[i..i + W] == b[i..i + W] {
        i += W;
    }
    while i < n && a[i] == b[i] {
        i += 1;
    }
    i
}

/// `item` moved by `delta` bytes.
pub(crate) fn moved<T: Shift>(mut item: T, delta: i64) -> T {
    if delta != 0 {
        item.shift(delta);
    }
    item
}
