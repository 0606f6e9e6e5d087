//! Evidence and training databases: ground atoms with a truth value, for one world.
//! Closed-world and functional semantics are applied when a database is used with an MLN
//! (see `dense`), not here, so that one database can serve several MLNs.

use super::error::MlnError;
use super::model::{GroundAtom, Mln};
use super::syntax::parse_db;
use rustc_hash::FxHashMap;

/// The end of a `same_hash` chain.
const NONE: u32 = u32::MAX;

/// The most memory the evidence or training databases of one command may take, the text
/// read included, as `Database::atom_bytes` estimates it: some 4 million atoms of two
/// arguments. Past it a database is refused at the line that would cross it.
pub const MAX_DATABASE_BYTES: f64 = 1e9;

/// What the index of a database against an MLN (`dense::Listed` and its domains) holds per
/// listed atom besides its arguments' indices.
const DENSE_BYTES_PER_ATOM: usize = 24 + 2 * 24;

/// Ground atoms listed for one world. Later entries for the same atom replace earlier ones.
#[derive(Debug, Clone, Default)]
pub struct Database {
    pub(crate) atoms: Vec<(String, Vec<String>, bool)>,
    /// FxHash of (predicate, arguments) -> the last position in `atoms` with that hash;
    /// the atoms are not stored twice (building the evidence of a decision is on the hot
    /// path).
    index: FxHashMap<u64, u32>,
    /// For each atom, the previous position with the same hash (`NONE` ends the chain):
    /// collisions chained through one vector rather than a vector per hash, so adding an
    /// atom allocates nothing beyond its own names.
    same_hash: Vec<u32>,
    /// The file it was read from, for the errors of learning.
    source: Option<String>,
    /// For each atom, where it was read: an index into `files` and the line (None when it
    /// was added by code), so that an error can point at the line.
    origin: Vec<Option<(usize, usize)>>,
    files: Vec<String>,
}

/// Two databases are equal when they list the same atoms in the same order, wherever
/// they came from.
impl PartialEq for Database {
    fn eq(&self, other: &Database) -> bool {
        self.atoms == other.atoms
    }
}

impl Database {
    /// An empty database.
    pub fn new() -> Database {
        Database::default()
    }

    /// Parses an Alchemy `.db` file (`Pred(A,B)`, `!Pred(A)`, zero-arity `Pred`), checked
    /// against the MLN's declarations.
    pub fn parse(text: &str, file: &str, mln: &Mln) -> Result<Database, MlnError> {
        Database::parse_within(text, file, mln, MAX_DATABASE_BYTES)
    }

    /// As `parse`, refusing at its line the atom past which the text and the atoms read
    /// would take more than `cap` bytes of memory (`bytes` estimates them as they are
    /// read), before they are taken.
    pub fn parse_within(text: &str, file: &str, mln: &Mln, cap: f64) -> Result<Database, MlnError> {
        let mut db = Database::new();
        let mut bytes = text.len() as f64;
        parse_db(text, file, mln, &mut |(p, a, t, line)| {
            bytes += Database::atom_bytes(&p, &a);
            if bytes > cap {
                return Err(MlnError::DatabasePastMemory {
                    place: format!("{file}:{line}"),
                    atoms: db.len() + 1,
                    bytes,
                    cap,
                });
            }
            db.insert(p, a, t, Some((0, line)));
            Ok(())
        })?;
        db.files.push(file.to_string());
        db.source = Some(file.to_string());
        Ok(db)
    }

    /// The memory one listed atom takes, estimated from its names: its entry, position and
    /// hash link, each at twice its size (a vector doubles as it grows), the hash map's
    /// entry at four times (its load and its growth), and its names each with a
    /// word of allocator overhead, rounded up to a word. The estimate is what the database
    /// and the index built from it (`dense`) hold together: `tests/bad_input` measures a
    /// 50 MB file's peak against it.
    fn atom_bytes(pred: &str, args: &[String]) -> f64 {
        const WORD: usize = 8;
        let name = |s: &str| s.len().div_ceil(WORD) * WORD + WORD;
        let entry = std::mem::size_of::<(String, Vec<String>, bool)>()
            + std::mem::size_of::<Option<(usize, usize)>>()
            + std::mem::size_of::<u32>();
        let heap = name(pred)
            + std::mem::size_of_val(args)
            + WORD
            + args.iter().map(|a| name(a)).sum::<usize>();
        (2 * entry + 4 * 16 + heap + DENSE_BYTES_PER_ATOM + args.len() * 4) as f64
    }

    /// The memory the atoms listed take, as `parse_within` estimates it.
    pub fn memory_estimate(&self) -> f64 {
        self.atoms
            .iter()
            .map(|(p, a, _)| Database::atom_bytes(p, a))
            .sum()
    }

    /// The file the database was read from, if it was.
    pub fn source(&self) -> Option<&str> {
        self.source.as_deref()
    }

    /// How errors name the `i`-th (from 0) of several training databases: its file, or
    /// its place in the list.
    pub(crate) fn names(train: &[Database]) -> Vec<String> {
        train
            .iter()
            .enumerate()
            .map(|(i, d)| {
                d.source()
                    .map_or_else(|| format!("#{}", i + 1), str::to_string)
            })
            .collect()
    }

    /// Adds a ground atom. Names are checked to be identifiers here; predicate, arity and
    /// types are checked against the MLN when the database is used.
    pub fn add(&mut self, pred: &str, args: &[&str], truth: bool) -> Result<(), MlnError> {
        self.add_owned(pred, args.iter().map(|s| s.to_string()).collect(), truth)
    }

    /// As `add`, taking the arguments it stores.
    pub fn add_owned(
        &mut self,
        pred: &str,
        args: Vec<String>,
        truth: bool,
    ) -> Result<(), MlnError> {
        let ok_name = |s: &str| {
            !s.is_empty()
                && s.bytes()
                    .all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'-')
        };
        if !ok_name(pred) {
            return Err(MlnError::Evidence {
                expected: "a predicate name".into(),
                found: format!("'{pred}'"),
            });
        }
        for a in &args {
            if !ok_name(a)
                || !a
                    .bytes()
                    .next()
                    .is_some_and(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
            {
                return Err(MlnError::Evidence {
                    expected: "a capitalised constant".into(),
                    found: format!("'{a}'"),
                });
            }
        }
        self.insert(pred.to_string(), args, truth, None);
        Ok(())
    }

    /// Adds every atom of `other` (a later one overrides an earlier), keeping where each
    /// was read: the evidence of several `.db` files in one.
    pub fn merge(&mut self, other: &Database) {
        self.absorb(other.clone());
    }

    /// As `merge`, taking `other`'s atoms rather than copying them: evidence read from
    /// several files is held once. An empty database takes `other` whole.
    pub fn absorb(&mut self, other: Database) {
        if self.atoms.is_empty() && self.files.is_empty() {
            let source = self.source.take();
            *self = other;
            self.source = source;
            return;
        }
        let base = self.files.len();
        self.files.extend(other.files);
        for ((p, a, t), origin) in other.atoms.into_iter().zip(other.origin) {
            let origin = origin.map(|(f, line)| (base + f, line));
            self.insert(p, a, t, origin);
        }
    }

    fn key_hash<S: AsRef<str>>(pred: &str, args: &[S]) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = rustc_hash::FxHasher::default();
        pred.hash(&mut h);
        for a in args {
            a.as_ref().hash(&mut h);
        }
        h.finish()
    }

    fn position<S: AsRef<str>>(&self, pred: &str, args: &[S]) -> Option<usize> {
        let mut i = *self.index.get(&Self::key_hash(pred, args))?;
        while i != NONE {
            let (p, a, _) = &self.atoms[i as usize];
            if p == pred
                && a.len() == args.len()
                && a.iter().zip(args).all(|(x, y)| x == y.as_ref())
            {
                return Some(i as usize);
            }
            i = self.same_hash[i as usize];
        }
        None
    }

    /// Reserves room for `n` more atoms (the evidence of a state is built at every
    /// decision, and its size is known).
    pub fn reserve(&mut self, n: usize) {
        self.atoms.reserve(n);
        self.index.reserve(n);
        self.same_hash.reserve(n);
        self.origin.reserve(n);
    }

    fn insert(
        &mut self,
        pred: String,
        args: Vec<String>,
        truth: bool,
        origin: Option<(usize, usize)>,
    ) {
        if let Some(i) = self.position(&pred, &args) {
            self.atoms[i].2 = truth;
            self.origin[i] = origin;
        } else {
            let h = Self::key_hash(&pred, &args);
            let i = u32::try_from(self.atoms.len()).expect("fewer than 2^32 - 1 atoms");
            self.same_hash.push(self.index.insert(h, i).unwrap_or(NONE));
            self.atoms.push((pred, args, truth));
            self.origin.push(origin);
        }
    }

    /// Where an atom was read, `file:line`, if it was read from a file.
    pub(crate) fn place_of(&self, pred: &str, args: &[String]) -> Option<String> {
        let (f, line) = self.origin[self.position(pred, args)?]?;
        Some(format!("{}:{line}", self.files[f]))
    }

    /// The files the atoms were read from, for an error about atoms none of them lists.
    pub(crate) fn files(&self) -> &[String] {
        &self.files
    }

    /// Number of listed atoms.
    pub fn len(&self) -> usize {
        self.atoms.len()
    }
    /// Whether no atom is listed.
    pub fn is_empty(&self) -> bool {
        self.atoms.is_empty()
    }
    /// The listed truth value of an atom, if listed.
    pub fn get(&self, pred: &str, args: &[&str]) -> Option<bool> {
        self.position(pred, args).map(|i| self.atoms[i].2)
    }
    /// The listed atoms with their truth values.
    pub fn atoms(&self) -> impl Iterator<Item = (GroundAtom, bool)> + '_ {
        self.atoms.iter().map(|(p, a, t)| {
            (
                GroundAtom {
                    pred: p.clone(),
                    args: a.clone(),
                },
                *t,
            )
        })
    }
    /// Prints the database in `.db` syntax.
    pub fn to_db(&self) -> String {
        let mut s = String::new();
        for (p, a, t) in &self.atoms {
            if !t {
                s.push('!');
            }
            s.push_str(
                &GroundAtom {
                    pred: p.clone(),
                    args: a.clone(),
                }
                .to_string(),
            );
            s.push('\n');
        }
        s
    }
}
