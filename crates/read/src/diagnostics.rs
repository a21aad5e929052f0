//! Problems a run survives: each one names the file, the line or object id,
//! and what was wrong. Counted per kind; the first examples of each kind are
//! kept, so a city with a million broken rings costs no memory for them.

use std::collections::BTreeMap;

use serde::Serialize;

/// How many examples of each kind are kept.
pub const EXAMPLES_PER_KIND: usize = 5;

/// How serious a diagnostic is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// Something deliberately skipped (an ADE element, an unsupported texture kind).
    Info,
    /// Input that was repaired or partly used.
    Warning,
    /// Input that could not be used (a broken polygon, a malformed object).
    Error,
}

/// One problem, with its place.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostic {
    /// Severity.
    pub level: Level,
    /// A stable, short kind name such as `ring-too-few-points`; counts group by it.
    pub kind: &'static str,
    /// The file.
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<u32>,
    /// 1-based column, when known.
    pub column: Option<u32>,
    /// The city object (or surface / polygon) id, when known.
    pub object: Option<String>,
    /// What was found.
    pub message: String,
}

impl std::fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        if let Some(obj) = &self.object {
            write!(f, ": object {obj}")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// Count and first examples of one kind.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KindSummary {
    /// Severity of this kind (the highest seen).
    pub level: Level,
    /// How many times it occurred.
    pub count: u64,
    /// The first few occurrences.
    pub examples: Vec<Diagnostic>,
}

/// All diagnostics of a run, grouped by kind.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Diagnostics {
    kinds: BTreeMap<&'static str, KindSummary>,
}

impl Diagnostics {
    /// Records one diagnostic.
    pub fn push(&mut self, d: Diagnostic) {
        let entry = self.kinds.entry(d.kind).or_insert(KindSummary {
            level: d.level,
            count: 0,
            examples: Vec::new(),
        });
        entry.count += 1;
        entry.level = entry.level.max(d.level);
        if entry.examples.len() < EXAMPLES_PER_KIND {
            entry.examples.push(d);
        }
    }

    /// Adds `n` occurrences of a kind that needs no example (skip counts).
    pub fn count(
        &mut self,
        level: Level,
        kind: &'static str,
        n: u64,
        example: impl FnOnce() -> Diagnostic,
    ) {
        if n == 0 {
            return;
        }
        let entry = self.kinds.entry(kind).or_insert_with(|| KindSummary {
            level,
            count: 0,
            examples: vec![example()],
        });
        entry.count += n;
    }

    /// Takes over everything `other` recorded.
    pub fn merge(&mut self, other: Diagnostics) {
        for (kind, s) in other.kinds {
            match self.kinds.get_mut(kind) {
                Some(e) => {
                    e.count += s.count;
                    e.level = e.level.max(s.level);
                    let room = EXAMPLES_PER_KIND.saturating_sub(e.examples.len());
                    e.examples.extend(s.examples.into_iter().take(room));
                }
                None => {
                    self.kinds.insert(kind, s);
                }
            }
        }
    }

    /// Kinds with their counts and examples, sorted by kind name.
    pub fn kinds(&self) -> impl Iterator<Item = (&'static str, &KindSummary)> {
        self.kinds.iter().map(|(k, v)| (*k, v))
    }

    /// Total count at `level`.
    pub fn count_at(&self, level: Level) -> u64 {
        self.kinds
            .values()
            .filter(|s| s.level == level)
            .map(|s| s.count)
            .sum()
    }

    /// Count of one kind.
    pub fn count_of(&self, kind: &str) -> u64 {
        self.kinds.get(kind).map_or(0, |s| s.count)
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.kinds.is_empty()
    }
}
