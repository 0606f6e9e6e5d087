//! A database laid out densely against an MLN: per-type constant domains (the MLN's own
//! constants first, so their indices are the same in every database), and one byte per
//! ground atom of every predicate. This is what grounding and the compiled query read;
//! it borrows all names, so building it allocates no strings.

use super::database::Database;
use super::error::MlnError;
use super::model::{GroundAtom, Mln};
use rustc_hash::FxHashMap;

/// A ground atom's truth as the grounder sees it, one byte per atom.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
#[repr(u8)]
pub(crate) enum Truth {
    False,
    True,
    /// An open-world query atom.
    Unknown,
}

impl Truth {
    /// The evidence value `b`.
    pub(crate) fn of(b: bool) -> Truth {
        if b { Truth::True } else { Truth::False }
    }

    /// Whether a literal of sign `pos` on an atom of this truth is true by evidence (the
    /// atom known, and of that sign).
    pub(crate) fn satisfies(self, pos: bool) -> bool {
        self == Truth::of(pos)
    }
}

/// How query (open) predicates are read from the database.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Mode {
    /// Inference: listed atoms of open predicates are fixed evidence, the rest unknown.
    Infer,
    /// Learning: every atom of an open predicate is unknown to the grounder; its observed
    /// (closed-world) value is kept in `obs`.
    Train,
}

pub(crate) struct Dense<'a> {
    pub consts: Vec<Vec<&'a str>>,
    pub offset: Vec<usize>,
    pub strides: Vec<Vec<usize>>,
    pub total: usize,
    /// Truth per atom as the grounder sees it.
    pub val: Vec<Truth>,
    /// Observed truth per atom (closed world), used in training.
    pub obs: Vec<bool>,
}

const MAX_ATOMS: usize = 50_000_000;

/// Up to this many constants a type's domain is searched by a scan, past it by a map.
const SCAN_MAX: usize = 16;

/// A type's constants as `Dense::build` grows them, each with its index (its place in
/// `names`). A state's types have a handful of constants, and hashing every argument of
/// every atom into a map was most of a query; a scan is found faster, and the map is built
/// only past `SCAN_MAX` constants, so large domains stay linear.
struct Domain<'a> {
    names: Vec<&'a str>,
    /// Empty until `names` outgrows a scan.
    index: FxHashMap<&'a str, u32>,
}

impl<'a> Domain<'a> {
    fn new(names: Vec<&'a str>) -> Domain<'a> {
        let mut d = Domain {
            names,
            index: FxHashMap::default(),
        };
        if d.names.len() > SCAN_MAX {
            d.index_all();
        }
        d
    }

    fn index_all(&mut self) {
        self.index = (self.names.iter().enumerate())
            .map(|(i, s)| (*s, i as u32))
            .collect();
    }

    /// The index of `name`, added at the end when it is new.
    fn id(&mut self, name: &'a str) -> u32 {
        let next = self.names.len() as u32;
        if self.index.is_empty() {
            if let Some(i) = self.names.iter().position(|n| *n == name) {
                return i as u32;
            }
            self.names.push(name);
            if self.names.len() > SCAN_MAX {
                self.index_all();
            }
            return next;
        }
        *self.index.entry(name).or_insert_with(|| {
            self.names.push(name);
            next
        })
    }
}

/// What `Dense::build` needs from the declarations, computed once per MLN.
#[derive(Debug, Clone)]
pub(crate) struct Schema {
    pred_ix: FxHashMap<String, usize>,
    type_of: Vec<Vec<usize>>,
}

impl Schema {
    pub fn new(mln: &Mln) -> Schema {
        Schema {
            pred_ix: mln
                .preds
                .iter()
                .enumerate()
                .map(|(i, p)| (p.name.clone(), i))
                .collect(),
            type_of: mln
                .preds
                .iter()
                .map(|p| {
                    p.args
                        .iter()
                        .map(|a| mln.type_index(a).unwrap_or(usize::MAX))
                        .collect()
                })
                .collect(),
        }
    }
}

/// A database's atoms with their constants as indices: (predicate, where its arguments
/// start in `args`, truth).
struct Listed {
    atoms: Vec<(usize, usize, bool)>,
    args: Vec<u32>,
}

/// Each type's constants (the MLN's own first, then the database's in order of first
/// appearance) and the database's atoms by index; an error names what is undeclared.
fn resolve<'a>(
    schema: &Schema,
    mln: &'a Mln,
    db: &'a Database,
) -> Result<(Vec<Vec<&'a str>>, Listed), MlnError> {
    let nt = mln.types.len();
    let mut domains: Vec<Domain<'a>> = mln
        .types
        .iter()
        .map(|t| Domain::new(t.constants.iter().map(|s| s.as_str()).collect()))
        .collect();
    let type_of = &schema.type_of;
    let mut listed = Listed {
        atoms: Vec::with_capacity(db.atoms.len()),
        args: Vec::with_capacity(2 * db.atoms.len()),
    };
    for (p, args, t) in &db.atoms {
        let Some(&pi) = schema.pred_ix.get(p.as_str()) else {
            return Err(MlnError::Evidence {
                expected: "a declared predicate".into(),
                found: format!("'{p}'"),
            });
        };
        if args.len() != type_of[pi].len() {
            return Err(MlnError::Evidence {
                expected: format!("{} argument(s) for '{p}'", type_of[pi].len()),
                found: format!("{}", args.len()),
            });
        }
        let start = listed.args.len();
        for (k, a) in args.iter().enumerate() {
            let ty = type_of[pi][k];
            if ty >= nt {
                return Err(MlnError::Evidence {
                    expected: "a declared type".into(),
                    found: mln.preds[pi].args[k].clone(),
                });
            }
            listed.args.push(domains[ty].id(a.as_str()));
        }
        listed.atoms.push((pi, start, *t));
    }
    let consts = domains.into_iter().map(|d| d.names).collect();
    Ok((consts, listed))
}

/// Evidence given by constant indices rather than names, in a vocabulary of predicates
/// and types the caller fixes: a decision's state holds its world as numbers, and naming
/// it, then finding the names again in every MLN, was most of a query. Every listed atom
/// is true; every other atom of a closed predicate is false.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IndexedEvidence {
    /// Each vocabulary type's constants by index, in the order a database listing the
    /// same atoms would first name them (so that both lay the atoms out alike).
    pub consts: Vec<Vec<String>>,
    /// The true atoms: (vocabulary predicate, where its arguments start in `args`).
    pub atoms: Vec<(usize, usize)>,
    /// The atoms' arguments, indices into their types' `consts`, one atom after another.
    pub args: Vec<u32>,
}

/// The predicates (name, argument types as indices into `types`) and types (names) that
/// an `IndexedEvidence` speaks of.
#[derive(Clone, Debug, PartialEq)]
pub struct Vocabulary {
    pub preds: Vec<(String, Vec<usize>)>,
    pub types: Vec<String>,
}

/// How one MLN reads a vocabulary: its index of each vocabulary predicate, and for each of
/// its types the vocabulary type it is (if any), with its predicates' argument types.
#[derive(Clone, Debug)]
pub struct VocabularyMap {
    pred: Vec<usize>,
    vocabulary_type: Vec<Option<usize>>,
    type_of: Vec<Vec<usize>>,
    /// The compiled query it was made by (`CompiledQuery::vocabulary_map`; 0: none), the
    /// only one that reads it: a check made at every query, so a number, not declarations.
    pub(crate) query: u64,
}

impl VocabularyMap {
    /// None unless the vocabulary's evidence means for `mln` what a database naming it
    /// would: every vocabulary predicate declared alike and closed (`open` false), and no
    /// constants of the MLN's own, which a database's would follow.
    pub fn new(mln: &Mln, vocabulary: &Vocabulary, open: &[bool]) -> Option<VocabularyMap> {
        if mln.types.iter().any(|t| !t.constants.is_empty()) {
            return None;
        }
        let mut vocabulary_type = vec![None; mln.types.len()];
        let mut pred = Vec::with_capacity(vocabulary.preds.len());
        for (name, args) in &vocabulary.preds {
            let pi = mln.pred_index(name)?;
            let decl = &mln.preds[pi];
            if open[pi] || decl.args.len() != args.len() {
                return None;
            }
            for (t, &v) in decl.args.iter().zip(args) {
                let u = mln.type_index(t)?;
                if mln.types[u].name != vocabulary.types[v] {
                    return None;
                }
                vocabulary_type[u] = Some(v);
            }
            pred.push(pi);
        }
        for (u, slot) in vocabulary_type.iter_mut().enumerate() {
            if slot.is_none() {
                *slot = vocabulary
                    .types
                    .iter()
                    .position(|t| *t == mln.types[u].name);
            }
        }
        Some(VocabularyMap {
            pred,
            vocabulary_type,
            type_of: Schema::new(mln).type_of,
            query: 0,
        })
    }
}

impl<'a> Dense<'a> {
    /// The database `db` laid out against `mln` (`open`: the query predicates, read per `mode`).
    pub fn build(
        mln: &'a Mln,
        db: &'a Database,
        open: &[bool],
        mode: Mode,
    ) -> Result<Dense<'a>, MlnError> {
        Dense::build_with(&Schema::new(mln), mln, db, open, mode)
    }

    /// Each query predicate's first index among the query atoms (by predicate, of
    /// `npreds`; 0 for the others), and the number of query atoms.
    pub fn query_bases(&self, npreds: usize, qpreds: &[usize]) -> (Vec<usize>, usize) {
        let mut base = vec![0usize; npreds];
        let mut nq = 0;
        for &q in qpreds {
            base[q] = nq;
            nq += self.pred_size(q);
        }
        (base, nq)
    }

    /// As `build`, with the declarations' `Schema` computed once for many databases.
    pub fn build_with(
        schema: &Schema,
        mln: &'a Mln,
        db: &'a Database,
        open: &[bool],
        mode: Mode,
    ) -> Result<Dense<'a>, MlnError> {
        let (consts, listed) = resolve(schema, mln, db)?;
        Dense::lay_out(&schema.type_of, consts, &listed, open, mode)
    }

    /// `ev` laid out against the MLN `map` was made for (see `VocabularyMap`): the same
    /// Dense as `build_with` of the database naming the same atoms, found without a name.
    pub fn from_indexed(
        map: &VocabularyMap,
        ev: &'a IndexedEvidence,
        open: &[bool],
    ) -> Result<Dense<'a>, MlnError> {
        let consts: Vec<Vec<&str>> = (map.vocabulary_type.iter())
            .map(|t| {
                t.and_then(|t| ev.consts.get(t))
                    .map_or_else(Vec::new, |c| c.iter().map(String::as_str).collect())
            })
            .collect();
        let mut listed = Listed {
            atoms: Vec::with_capacity(ev.atoms.len()),
            args: ev.args.clone(),
        };
        for &(p, start) in &ev.atoms {
            let pi = *map.pred.get(p).ok_or_else(|| MlnError::Evidence {
                expected: format!("a predicate of the vocabulary's {}", map.pred.len()),
                found: format!("predicate {p}"),
            })?;
            let tys = &map.type_of[pi];
            let args = ev.args.get(start..start + tys.len());
            let fits = args.is_some_and(|a| {
                a.iter()
                    .zip(tys)
                    .all(|(&i, &t)| (i as usize) < consts[t].len())
            });
            if !fits {
                return Err(MlnError::Evidence {
                    expected: format!("{} constant(s) of its types for predicate {p}", tys.len()),
                    found: format!("{args:?}"),
                });
            }
            listed.atoms.push((pi, start, true));
        }
        Dense::lay_out(&map.type_of, consts, &listed, open, Mode::Infer)
    }

    /// Each predicate's block of atoms (`type_of`: its arguments' types), every atom of a
    /// closed predicate false and of an open one unknown, then the `listed` atoms set.
    fn lay_out(
        type_of: &[Vec<usize>],
        consts: Vec<Vec<&'a str>>,
        listed: &Listed,
        open: &[bool],
        mode: Mode,
    ) -> Result<Dense<'a>, MlnError> {
        let mut offset = Vec::with_capacity(type_of.len());
        let mut strides = Vec::with_capacity(type_of.len());
        let mut total = 0usize;
        for tys in type_of {
            offset.push(total);
            let mut st = vec![0usize; tys.len()];
            let mut size = 1usize;
            for k in (0..tys.len()).rev() {
                st[k] = size;
                size = size.saturating_mul(consts[tys[k]].len());
            }
            strides.push(st);
            total = total.saturating_add(size);
            if total > MAX_ATOMS {
                return Err(MlnError::usage(format!(
                    "more than {MAX_ATOMS} ground atoms; domains too large"
                )));
            }
        }
        let mut val = vec![Truth::False; total];
        let mut obs = vec![false; total];
        for (pi, &o) in open.iter().enumerate() {
            if o {
                let end = offset.get(pi + 1).copied().unwrap_or(total);
                val[offset[pi]..end].fill(Truth::Unknown);
            }
        }
        for &(pi, start, t) in &listed.atoms {
            let ix = &listed.args[start..start + strides[pi].len()];
            let a = offset[pi]
                + ix.iter()
                    .zip(&strides[pi])
                    .map(|(i, s)| *i as usize * s)
                    .sum::<usize>();
            obs[a] = t;
            if !open[pi] || mode == Mode::Infer {
                val[a] = Truth::of(t);
            }
        }
        Ok(Dense {
            consts,
            offset,
            strides,
            total,
            val,
            obs,
        })
    }

    pub fn pred_of(&self, atom: usize) -> usize {
        self.offset.partition_point(|&o| o <= atom) - 1
    }

    pub fn pred_size(&self, pi: usize) -> usize {
        self.offset.get(pi + 1).copied().unwrap_or(self.total) - self.offset[pi]
    }

    pub fn args_of(&self, pi: usize, atom: usize) -> Vec<usize> {
        let mut r = atom - self.offset[pi];
        self.strides[pi]
            .iter()
            .map(|s| {
                let i = r / s;
                r %= s;
                i
            })
            .collect()
    }

    /// The constants of `atom`, an atom of predicate `pi`, into `out` (cleared first):
    /// its arguments' names borrowed, with the types looked up once in `schema`.
    pub fn names_into(&self, schema: &Schema, pi: usize, atom: usize, out: &mut Vec<&'a str>) {
        out.clear();
        let mut r = atom - self.offset[pi];
        for (s, &ty) in self.strides[pi].iter().zip(&schema.type_of[pi]) {
            out.push(self.consts[ty][r / s]);
            r %= s;
        }
    }

    pub fn ground_atom(&self, mln: &Mln, atom: usize) -> GroundAtom {
        let pi = self.pred_of(atom);
        let p = &mln.preds[pi];
        let args = self.args_of(pi, atom);
        GroundAtom {
            pred: p.name.clone(),
            args: args
                .iter()
                .zip(&p.args)
                .map(|(i, t)| self.consts[mln.type_index(t).expect("typed")][*i].to_string())
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vocabulary() -> Vocabulary {
        Vocabulary {
            preds: vec![("Smokes".into(), vec![0]), ("Friends".into(), vec![0, 0])],
            types: vec!["person".into()],
        }
    }

    /// A vocabulary map is made only where indexed evidence means what a database would.
    #[test]
    fn a_vocabulary_is_read_only_where_it_means_what_a_database_would() {
        let mln = |text: &str| Mln::parse(text, "t.mln").unwrap();
        let closed = [false, false, true];
        let plain = mln("Smokes(person)\nFriends(person, person)\nCancer(person)\n");
        let map = VocabularyMap::new(&plain, &vocabulary(), &closed).expect("readable");
        assert_eq!((map.pred, map.vocabulary_type), (vec![0, 1], vec![Some(0)]));
        // constants of its own would come before the evidence's in a database's layout
        let own = mln("person = {Anna}\nSmokes(person)\nFriends(person, person)\nCancer(person)\n");
        assert!(VocabularyMap::new(&own, &vocabulary(), &closed).is_none());
        // a query predicate is not evidence
        assert!(VocabularyMap::new(&plain, &vocabulary(), &[true, false, true]).is_none());
        // nor is a predicate declared otherwise, or missing
        let other = mln("Smokes(person, person)\nFriends(person, person)\nCancer(person)\n");
        assert!(VocabularyMap::new(&other, &vocabulary(), &closed).is_none());
        let missing = mln("Smokes(person)\nCancer(person)\n");
        assert!(VocabularyMap::new(&missing, &vocabulary(), &[false, true]).is_none());
    }

    /// Indexed evidence that names what is not there is an error, not a panic, and a map
    /// is read only by the query it was made for.
    #[test]
    fn bad_indexed_evidence_is_refused() {
        use super::super::compiled::CompiledQuery;
        let text =
            "Smokes(person)\nFriends(person, person)\nCancer(person)\n1 Smokes(x) => Cancer(x)\n";
        let mln = Mln::parse(text, "t.mln").unwrap();
        let q = CompiledQuery::new(&mln, &["Cancer"]).unwrap();
        let map = q.vocabulary_map(&vocabulary()).expect("readable");
        let ev = |atoms: Vec<(usize, usize)>, args: Vec<u32>| IndexedEvidence {
            consts: vec![vec!["Anna".into(), "Bob".into()]],
            atoms,
            args,
        };
        let mut n = 0;
        let good = ev(vec![(0, 0), (1, 1)], vec![0, 0, 1]);
        q.for_each_marginal_indexed(&map, &good, &mut |_, _| n += 1)
            .unwrap();
        assert_eq!(n, 2);
        for bad in [
            ev(vec![(2, 0)], vec![0]),    // no third predicate
            ev(vec![(0, 0)], vec![2]),    // no third person
            ev(vec![(1, 0)], vec![0]),    // Friends with one argument
            ev(vec![(0, 5)], vec![0, 1]), // arguments past the end
        ] {
            let e = q
                .for_each_marginal_indexed(&map, &bad, &mut |_, _| {})
                .unwrap_err();
            assert!(e.to_string().contains("expected"), "{e}");
        }
        let other = Mln::parse(
            "Smokes(person)\nFriends(person, person)\nAsthma(person, person)\n",
            "o.mln",
        )
        .unwrap();
        let q2 = CompiledQuery::new(&other, &["Asthma"]).unwrap();
        assert!(
            q2.for_each_marginal_indexed(&map, &good, &mut |_, _| {})
                .is_err()
        );
    }

    /// Scanned or mapped, a domain gives each constant its place of first appearance.
    #[test]
    fn a_domain_keeps_first_appearance_order_past_the_scan() {
        let names: Vec<String> = (0..3 * SCAN_MAX).map(|i| format!("C{}", i % 40)).collect();
        let mut d = Domain::new(vec!["C5"]);
        let ids: Vec<u32> = names.iter().map(|n| d.id(n)).collect();
        assert!(!d.index.is_empty());
        for (n, i) in names.iter().zip(&ids) {
            assert_eq!(d.names[*i as usize], n.as_str());
        }
        assert_eq!(ids[5], 0);
        assert_eq!((ids[0], ids[6], ids[45]), (1, 6, 0));
        assert_eq!(d.names.len(), 40);
    }
}
